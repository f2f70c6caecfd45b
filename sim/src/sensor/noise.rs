//! The sensor's random draws: one ChaCha8 stream per purpose, all derived from the
//! scenario seed, so that switching one effect on or off never shifts another's draws.
//!
//! Every beam draws exactly one value from each stream, in beam order, whatever happens
//! to it: a scan's draws depend only on the seed and the scan number.
//!
//! Both noise models ([`crate::sensor::NoiseModel`]) share the three streams of
//! [`BeamDraws`]: the bearing normal, the range normal (for the `Lms` model, the
//! innovation `z_i` of its correlated noise) and the dropout uniform (for `Lms`, the draw
//! of its Markov dropout chain). The `Lms` model draws five more values per beam from
//! streams of its own ([`LmsDraws`]: tail selection and tail size, spurious selection and
//! spurious range, mixed-pixel selection); the `Gaussian` model never creates them, so its draws are exactly
//! what they were before the `Lms` model existed.

use rand::RngExt;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// Stream numbers of the purposes (ChaCha stream ids).
mod stream {
    pub const BEARING: u64 = 1;
    pub const RANGE: u64 = 2;
    pub const DROPOUT: u64 = 3;
    pub const TAIL_SELECT: u64 = 4;
    pub const TAIL: u64 = 5;
    pub const SPURIOUS_SELECT: u64 = 6;
    pub const SPURIOUS_RANGE: u64 = 7;
    pub const MIXED_SELECT: u64 = 8;
}

/// The random streams of a sensor: three for every model, four more for the `Lms` model.
#[derive(Clone, Debug)]
pub struct NoiseStreams {
    bearing: ChaCha8Rng,
    range: ChaCha8Rng,
    dropout: ChaCha8Rng,
    lms: Option<LmsStreams>,
}

/// The streams only the `Lms` model draws from.
#[derive(Clone, Debug)]
struct LmsStreams {
    tail_select: ChaCha8Rng,
    tail: ChaCha8Rng,
    spurious_select: ChaCha8Rng,
    spurious_range: ChaCha8Rng,
    mixed_select: ChaCha8Rng,
}

/// One beam's draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamDraws {
    /// Standard normal deviate for the bearing.
    pub bearing: f64,
    /// Standard normal deviate for the range.
    pub range: f64,
    /// Uniform in [0, 1) for the dropout.
    pub dropout: f64,
    /// The `Lms` model's draws (all zero for a sensor without its streams).
    pub lms: LmsDraws,
}

/// One beam's draws for the `Lms` model only.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LmsDraws {
    /// Uniform in [0, 1): does the beam get a tail error?
    pub tail_select: f64,
    /// Standard normal deviate of the tail error.
    pub tail: f64,
    /// Uniform in [0, 1): does a beam without a return report a spurious one?
    pub spurious_select: f64,
    /// Uniform in [0, 1): where in its interval the spurious range lies.
    pub spurious_range: f64,
    /// Uniform in [0, 1): does a footprint that straddles a depth edge report its mixed
    /// range?
    pub mixed_select: f64,
}

/// The stream `id` of `seed`.
fn stream_of(seed: u64, id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    rng
}

impl NoiseStreams {
    /// The three streams of `seed` every model draws from.
    pub fn new(seed: u64) -> NoiseStreams {
        NoiseStreams {
            bearing: stream_of(seed, stream::BEARING),
            range: stream_of(seed, stream::RANGE),
            dropout: stream_of(seed, stream::DROPOUT),
            lms: None,
        }
    }

    /// The streams of `seed` for the `Lms` model: the three of [`NoiseStreams::new`],
    /// drawing exactly the same values, and four more.
    pub fn with_lms(seed: u64) -> NoiseStreams {
        NoiseStreams {
            lms: Some(LmsStreams {
                tail_select: stream_of(seed, stream::TAIL_SELECT),
                tail: stream_of(seed, stream::TAIL),
                spurious_select: stream_of(seed, stream::SPURIOUS_SELECT),
                spurious_range: stream_of(seed, stream::SPURIOUS_RANGE),
                mixed_select: stream_of(seed, stream::MIXED_SELECT),
            }),
            ..NoiseStreams::new(seed)
        }
    }

    /// The next beam's draws.
    #[inline]
    pub fn next_beam(&mut self) -> BeamDraws {
        BeamDraws {
            bearing: self.bearing.sample(StandardNormal),
            range: self.range.sample(StandardNormal),
            dropout: self.dropout.random::<f64>(),
            lms: match &mut self.lms {
                None => LmsDraws::default(),
                Some(lms) => LmsDraws {
                    tail_select: lms.tail_select.random::<f64>(),
                    tail: lms.tail.sample(StandardNormal),
                    spurious_select: lms.spurious_select.random::<f64>(),
                    spurious_range: lms.spurious_range.random::<f64>(),
                    mixed_select: lms.mixed_select.random::<f64>(),
                },
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lms_streams_leave_the_shared_draws_alone() {
        let (mut plain, mut lms) = (NoiseStreams::new(11), NoiseStreams::with_lms(11));
        let mut tails = Vec::new();
        for _ in 0..1000 {
            let (a, b) = (plain.next_beam(), lms.next_beam());
            assert_eq!(a.bearing.to_bits(), b.bearing.to_bits());
            assert_eq!(a.range.to_bits(), b.range.to_bits());
            assert_eq!(a.dropout.to_bits(), b.dropout.to_bits());
            assert_eq!(a.lms, LmsDraws::default());
            for u in [
                b.lms.tail_select,
                b.lms.spurious_select,
                b.lms.spurious_range,
                b.lms.mixed_select,
            ] {
                assert!((0.0..1.0).contains(&u));
            }
            tails.push(b.lms.tail);
        }
        // The four streams differ from each other and from the shared ones.
        let b = lms.next_beam();
        let values = [
            b.bearing,
            b.range,
            b.dropout,
            b.lms.tail_select,
            b.lms.tail,
            b.lms.spurious_select,
            b.lms.spurious_range,
            b.lms.mixed_select,
        ];
        for (i, x) in values.iter().enumerate() {
            for y in &values[i + 1..] {
                assert_ne!(x.to_bits(), y.to_bits());
            }
        }
        let mean = tails.iter().sum::<f64>() / 1000.0;
        // Standard error of the mean of 1000 standard normals: 0.032.
        assert!(mean.abs() < 0.13, "{mean}");
    }
}
