//! From the distance to a surface to the range the LMS200 reports: loss of dark targets,
//! random dropouts, range noise and bias, quantisation to the range mode's unit, and the
//! valid interval. No return is `+inf` (REP 117).
//!
//! Two noise models ([`NoiseModel`]):
//! * **`Gaussian`** ([`RangeModel::measure`]): every beam independently drops with
//!   probability `dropout_probability`, else gets Gaussian noise of 1σ `sigma_range`.
//! * **`Lms`** ([`RangeModel::measure_lms`], parameters [`LmsModel`] from
//!   [`crate::sensor::LmsNoise`]): along the sweep, a beam's noise has the 1σ
//!   `sqrt(sigma² + σ_inc² + σ_fp²)` of its incidence (`σ_inc` growing with `tan α` at any
//!   distance, and the footprint's depth spread `σ_fp`, growing with distance too, on an
//!   oblique surface), is ARMA(1, 1)-correlated with the previous beams' ([`LmsSweep`]
//!   carries the state), sometimes carries an extra tail error (scaled as the beam's noise
//!   is); dropouts follow a two-state Markov chain whose entry probability rises with
//!   distance and next to depth edges; a beam that returns nothing may report a spurious
//!   range instead. (Mixed pixels, kept with `mixed_pixel_probability`, are decided in
//!   [`crate::sensor::lms200`].)
//!
//! Both add the bias and noise to the distance, then quantise.

use crate::sensor::noise::BeamDraws;
use crate::sensor::{NoiseModel, SensorConfig};

/// Reflectivity at which [`SensorConfig::range_at_10pct`] is stated.
const REFERENCE_REFLECTIVITY: f64 = 0.1;

/// The range-measuring part of a sensor configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeModel {
    /// Quantisation step, metres.
    pub quantum: f64,
    /// Largest reportable range, metres.
    pub max_range: f64,
    /// Smallest reported range, metres.
    pub range_min: f64,
    /// Range noise, 1σ, metres.
    pub sigma_range: f64,
    /// Systematic offset, metres.
    pub range_bias: f64,
    /// Probability of a random dropout.
    pub dropout_probability: f64,
    /// Range at which a 10 % target is still seen, metres.
    pub range_at_10pct: f64,
    /// The `Lms` model's parameters; `None` for the `Gaussian` model.
    pub lms: Option<LmsModel>,
}

/// The [`NoiseModel::Lms`] parameters ([`crate::sensor::LmsNoise`]), prepared for the
/// per-beam arithmetic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmsModel {
    /// Core range noise at normal incidence, 1σ, metres.
    pub sigma: f64,
    /// `footprint_scale · beam_divergence / sqrt(12)`: the footprint's depth spread, 1σ,
    /// per metre of distance and unit of `tan α`.
    pub footprint: f64,
    /// Range noise per unit of `tan α` at oblique incidence, whatever the distance, 1σ,
    /// metres.
    pub incidence_sigma: f64,
    /// `tan(max_incidence)`: the largest `tan α` the incidence terms use.
    pub max_tan_incidence: f64,
    /// AR(1) coefficient ρ of the unit noise along the sweep.
    pub correlation: f64,
    /// `sqrt(1 - ρ²)`: the weight of each beam's innovation, keeping the unit noise's
    /// variance at 1.
    pub innovation: f64,
    /// MA(1) coefficient θ of the innovations.
    pub smoothing: f64,
    /// `1 / sqrt(1 + θ²)`: keeps the smoothed innovations' variance at 1.
    pub smoothing_norm: f64,
    /// Probability of an extra tail error.
    pub tail_probability: f64,
    /// 1σ of the tail error, metres.
    pub tail_sigma: f64,
    /// Dropout entry probability at 10 m.
    pub dropout_rate_at_10m: f64,
    /// Exponent of `d / 10` in the entry probability.
    pub dropout_range_exponent: f64,
    /// Probability of a dropout after a dropout.
    pub dropout_persistence: f64,
    /// Factor on the entry probability next to a depth edge.
    pub edge_dropout_factor: f64,
    /// An upper bound of the entry probability at any distance up to the range mode's
    /// maximum: a dropout draw at or above it cannot enter a dropout, and the
    /// probability (a power of the distance) need not be computed.
    pub max_entry_probability: f64,
    /// Probability of a spurious return where there is none.
    pub spurious_probability: f64,
    /// Probability that a footprint straddling a depth edge reports its mixed range.
    pub mixed_pixel_probability: f64,
    /// Smallest spurious range, metres (the sensor's `range_min`).
    pub spurious_min: f64,
    /// Width of the spurious ranges' interval, metres.
    pub spurious_span: f64,
}

impl LmsModel {
    /// The prepared parameters of a configuration.
    pub fn new(config: &SensorConfig) -> LmsModel {
        let noise = &config.noise;
        let correlation = noise.correlation;
        LmsModel {
            sigma: noise.sigma,
            footprint: noise.footprint_scale * config.beam_divergence.abs() / 12.0_f64.sqrt(),
            incidence_sigma: noise.incidence_sigma,
            max_tan_incidence: noise.max_incidence.tan(),
            correlation,
            innovation: (1.0 - correlation * correlation).sqrt(),
            smoothing: noise.smoothing,
            smoothing_norm: 1.0 / (1.0 + noise.smoothing * noise.smoothing).sqrt(),
            tail_probability: noise.tail_probability,
            tail_sigma: noise.tail_sigma,
            dropout_rate_at_10m: noise.dropout_rate_at_10m,
            dropout_range_exponent: noise.dropout_range_exponent,
            dropout_persistence: noise.dropout_persistence,
            edge_dropout_factor: noise.edge_dropout_factor,
            max_entry_probability: {
                let exponent = noise.dropout_range_exponent;
                let law = (config.range_mode.max_range() / 10.0)
                    .powf(exponent)
                    .max(1.0);
                // A relative margin over the rounding of the power at the largest range.
                (noise.dropout_rate_at_10m
                    * law
                    * noise.edge_dropout_factor.max(1.0)
                    * (1.0 + 1e-9))
                    .min(1.0)
            },
            spurious_probability: noise.spurious_probability,
            mixed_pixel_probability: noise.mixed_pixel_probability,
            spurious_min: config.range_min,
            spurious_span: noise.spurious_max_range - config.range_min,
        }
    }

    /// 1σ of the range noise of a beam on a surface `distance` metres away met at the
    /// incidence whose tangent is `tan_incidence`: `sqrt(sigma² + σ_inc² + σ_fp²)` with
    /// `t = min(tan α, tan(max_incidence))`, `σ_inc = incidence_sigma · t` and
    /// `σ_fp = footprint · distance · t`.
    #[inline]
    pub fn sigma_at(&self, distance: f64, tan_incidence: f64) -> f64 {
        let t = tan_incidence.min(self.max_tan_incidence);
        let oblique = self.incidence_sigma * t;
        let spread = self.footprint * distance * t;
        (self.sigma * self.sigma + oblique * oblique + spread * spread).sqrt()
    }

    /// Probability that a beam on a surface `distance` metres away drops when the previous
    /// beam did not: `min(1, rate_at_10m · (distance / 10)^exponent)`, times the edge
    /// factor (before the `min`) when the beam is next to a depth edge.
    #[inline]
    pub fn entry_probability(&self, distance: f64, edge: bool) -> f64 {
        let exponent = self.dropout_range_exponent;
        let ratio = distance / 10.0;
        let law = if exponent == 0.0 {
            1.0
        } else if exponent == 1.0 {
            ratio
        } else {
            ratio.powf(exponent)
        };
        let factor = if edge { self.edge_dropout_factor } else { 1.0 };
        (self.dropout_rate_at_10m * law * factor).min(1.0)
    }
}

/// The `Lms` model's state along one sweep: restart it ([`LmsSweep::default`]) at each
/// scan and pass every beam of the scan through [`RangeModel::measure_lms`] in beam order.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LmsSweep {
    /// Unit noise `e_{i-1}` of the previous beam (`None` before the first beam).
    noise: Option<f64>,
    /// Innovation draw `z_{i-1}` of the previous beam (`None` before the first beam).
    draw: Option<f64>,
    /// Whether the previous beam was a dropout of the model.
    dropped: bool,
}

/// What the `Lms` model made of one beam.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LmsReturn {
    /// The reported range, metres (`+inf`: none).
    pub range: f32,
    /// The range is a spurious return (no surface behind it).
    pub spurious: bool,
}

impl RangeModel {
    /// The model of a configuration.
    pub fn new(config: &SensorConfig) -> RangeModel {
        RangeModel {
            quantum: config.range_mode.quantum(),
            max_range: config.range_mode.max_range(),
            range_min: config.range_min,
            sigma_range: config.sigma_range,
            range_bias: config.range_bias,
            dropout_probability: config.dropout_probability,
            range_at_10pct: config.range_at_10pct,
            lms: match config.noise_model {
                NoiseModel::Gaussian => None,
                NoiseModel::Lms => Some(LmsModel::new(config)),
            },
        }
    }

    /// Farthest distance at which a surface of `reflectivity` still returns, metres.
    pub fn detection_range(&self, reflectivity: f64) -> f64 {
        self.range_at_10pct * (reflectivity / REFERENCE_REFLECTIVITY).sqrt()
    }

    /// Quantises a range to the mode's unit (round to nearest) and applies the valid
    /// interval: `+inf` below `range_min` or above the largest reportable range.
    pub fn quantise(&self, range: f64) -> f32 {
        let steps = round(range / self.quantum);
        let quantised = steps * self.quantum;
        if !(quantised >= self.range_min && quantised <= self.max_range + 0.5 * self.quantum) {
            return f32::INFINITY;
        }
        quantised as f32
    }

    /// The reported range of a surface at `distance` metres of `reflectivity`, given the
    /// beam's standard normal `range_draw` and uniform `dropout_draw`.
    pub fn measure(
        &self,
        distance: f64,
        reflectivity: f64,
        range_draw: f64,
        dropout_draw: f64,
    ) -> f32 {
        if distance.is_nan()
            || distance > self.max_range
            || distance > self.detection_range(reflectivity)
            || dropout_draw < self.dropout_probability
        {
            return f32::INFINITY;
        }
        self.quantise(distance + self.range_bias + self.sigma_range * range_draw)
    }

    /// The `Lms` model's reported range of the next beam of `sweep`: a surface at
    /// `distance` metres (`+inf`: none) of `reflectivity`, met at the incidence whose tangent
    /// is `tan_incidence`, `edge` when the beam is next to a depth edge, with the beam's
    /// `draws` (`draws.range` is the innovation of the correlated noise, `draws.dropout`
    /// the Markov chain's uniform).
    ///
    /// The unit noise and the dropout chain advance on every beam, with or without a
    /// surface.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn measure_lms(
        &self,
        lms: &LmsModel,
        sweep: &mut LmsSweep,
        distance: f64,
        reflectivity: f64,
        tan_incidence: f64,
        edge: bool,
        draws: &BeamDraws,
    ) -> LmsReturn {
        // The smoothed innovation u_i, then the AR(1) unit noise e_i.
        let innovation = match sweep.draw {
            Some(previous) if lms.smoothing != 0.0 => {
                (draws.range + lms.smoothing * previous) * lms.smoothing_norm
            }
            _ => draws.range,
        };
        sweep.draw = Some(draws.range);
        let unit = match sweep.noise {
            None => innovation,
            Some(previous) => lms.correlation * previous + lms.innovation * innovation,
        };
        sweep.noise = Some(unit);
        let previous_dropped = std::mem::replace(&mut sweep.dropped, false);
        if distance.is_nan()
            || distance > self.max_range
            || distance > self.detection_range(reflectivity)
        {
            // Nothing returns: perhaps a spurious return instead.
            let extra = &draws.lms;
            if extra.spurious_select < lms.spurious_probability {
                let range =
                    self.quantise(lms.spurious_min + lms.spurious_span * extra.spurious_range);
                return LmsReturn {
                    range,
                    spurious: range.is_finite(),
                };
            }
            return LmsReturn {
                range: f32::INFINITY,
                spurious: false,
            };
        }
        let dropout = if previous_dropped {
            lms.dropout_persistence
        } else if draws.dropout >= lms.max_entry_probability {
            // No entry probability reaches this draw: the same decision, without the power.
            0.0
        } else {
            lms.entry_probability(distance, edge)
        };
        if draws.dropout < dropout {
            sweep.dropped = true;
            return LmsReturn {
                range: f32::INFINITY,
                spurious: false,
            };
        }
        let sigma = lms.sigma_at(distance, tan_incidence);
        let mut noise = sigma * unit;
        if draws.lms.tail_select < lms.tail_probability {
            // The tail grows at oblique incidence as the core does.
            let growth = if lms.sigma > 0.0 {
                sigma / lms.sigma
            } else {
                1.0
            };
            noise += lms.tail_sigma * growth * draws.lms.tail;
        }
        LmsReturn {
            range: self.quantise(distance + self.range_bias + noise),
            spurious: false,
        }
    }
}

/// `x.round()` (half away from zero), the same bit for bit, without the library call the
/// baseline x86-64 target makes for it: the integer part by truncation, then the exact
/// fractional part decides.
#[inline]
fn round(x: f64) -> f64 {
    // 2^52: from here on every f64 is a whole number.
    if x.abs() < 4_503_599_627_370_496.0 {
        let whole = (x as i64) as f64;
        let fraction = x - whole;
        if fraction >= 0.5 {
            whole + 1.0
        } else if fraction <= -0.5 {
            whole - 1.0
        } else {
            whole.copysign(x)
        }
    } else {
        x.round()
    }
}

#[cfg(test)]
mod tests {
    use super::{LmsModel, LmsSweep, RangeModel, round};
    use crate::sensor::noise::{BeamDraws, LmsDraws};
    use crate::sensor::{LmsNoise, NoiseModel, RangeMode, SensorConfig};

    fn lms_config(noise: LmsNoise) -> SensorConfig {
        SensorConfig {
            noise_model: NoiseModel::Lms,
            noise,
            range_mode: RangeMode::Mm8,
            range_min: 0.1,
            beam_divergence: 0.004,
            ..SensorConfig::default()
        }
    }

    fn draws(range: f64, dropout: f64, lms: LmsDraws) -> BeamDraws {
        BeamDraws {
            bearing: 0.0,
            range,
            dropout,
            lms,
        }
    }

    #[test]
    fn the_lms_sigma_and_entry_probability_follow_their_formulas() {
        let model = LmsModel::new(&lms_config(LmsNoise {
            sigma: 0.01,
            footprint_scale: 2.0,
            incidence_sigma: 0.003,
            max_incidence: 60.0_f64.to_radians(),
            dropout_rate_at_10m: 0.01,
            dropout_range_exponent: 1.5,
            edge_dropout_factor: 4.0,
            correlation: 0.5,
            ..LmsNoise::default()
        }));
        // σ_fp = 2 · 5 m · 0.004 · tan α / sqrt(12) and σ_inc = 0.003 · tan α, tan α
        // clamped to tan 60°.
        let spread = |tan: f64| 2.0 * 5.0 * 0.004 * tan / 12.0_f64.sqrt();
        for (tan, used) in [(0.0, 0.0), (1.0, 1.0), (10.0, 3.0_f64.sqrt())] {
            let expected =
                (0.01_f64.powi(2) + (0.003 * used).powi(2) + spread(used).powi(2)).sqrt();
            assert!((model.sigma_at(5.0, tan) - expected).abs() < 1e-15, "{tan}");
        }
        assert!((model.entry_probability(40.0, false) - 0.08).abs() < 1e-15);
        assert!((model.entry_probability(40.0, true) - 0.32).abs() < 1e-15);
        assert_eq!(model.entry_probability(1000.0, true), 1.0);
        assert_eq!(model.innovation, (1.0 - 0.25_f64).sqrt());
    }

    #[test]
    fn the_lms_smoothing_shares_each_draw_with_the_next_beam() {
        // θ = 0.75, no AR(1): u_0 = z_0, u_i = (z_i + 0.75 z_{i-1}) / 1.25.
        let range = RangeModel::new(&lms_config(LmsNoise {
            sigma: 0.01,
            footprint_scale: 0.0,
            correlation: 0.0,
            smoothing: 0.75,
            tail_probability: 0.0,
            dropout_rate_at_10m: 0.0,
            spurious_probability: 0.0,
            ..LmsNoise::default()
        }));
        let Some(lms) = range.lms else {
            panic!("an Lms model");
        };
        let mut sweep = LmsSweep::default();
        let mut beam = |z: f64| {
            range
                .measure_lms(
                    &lms,
                    &mut sweep,
                    2.0,
                    0.5,
                    0.0,
                    false,
                    &draws(z, 0.5, LmsDraws::default()),
                )
                .range
        };
        // u_0 = 1: 2 m + 10 mm.
        assert_eq!(beam(1.0), 2.01);
        // u_1 = (0 + 0.75) / 1.25 = 0.6: 2.006 m.
        assert_eq!(beam(0.0), 2.006);
        // u_2 = (-1 + 0) / 1.25 = -0.8: 1.992 m.
        assert_eq!(beam(-1.0), 1.992);
        // u_3 = (0.5 - 0.75) / 1.25 = -0.2: 1.998 m.
        assert_eq!(beam(0.5), 1.998);
    }

    #[test]
    fn the_lms_sweep_correlates_noise_and_chains_dropouts() {
        let range = RangeModel::new(&lms_config(LmsNoise {
            sigma: 0.01,
            footprint_scale: 0.0,
            correlation: 0.5,
            tail_probability: 0.0,
            dropout_rate_at_10m: 0.1,
            dropout_range_exponent: 0.0,
            dropout_persistence: 0.4,
            edge_dropout_factor: 1.0,
            spurious_probability: 0.5,
            spurious_max_range: 5.1,
            smoothing: 0.0,
            ..LmsNoise::default()
        }));
        let Some(lms) = range.lms else {
            panic!("an Lms model");
        };
        let mut sweep = LmsSweep::default();
        let quiet = LmsDraws {
            spurious_select: 0.9,
            ..LmsDraws::default()
        };
        let mut beam = |distance: f64, z: f64, u: f64, extra: LmsDraws| {
            range.measure_lms(
                &lms,
                &mut sweep,
                distance,
                0.5,
                0.0,
                false,
                &draws(z, u, extra),
            )
        };
        // e_0 = z_0 = 1: 2 m + 10 mm.
        assert_eq!(beam(2.0, 1.0, 0.5, quiet).range, 2.01);
        // No surface, not spurious: the noise still advances, e_1 = 0.5 + 0.866 · 0 = 0.5.
        assert!(beam(f64::INFINITY, 0.0, 0.5, quiet).range.is_infinite());
        // e_2 = 0.25 + 0.866 · 0 = 0.25: 2.0025 m, quantised to 2.003 (round half away).
        assert_eq!(beam(2.0, 0.0, 0.5, quiet).range, 2.003);
        // Entry (u = 0.05 < 0.1): a dropout; then u = 0.3 < 0.4 persists; then 0.3 ≥ 0.1.
        assert!(beam(2.0, 0.0, 0.05, quiet).range.is_infinite());
        assert!(beam(2.0, 0.0, 0.3, quiet).range.is_infinite());
        assert!(beam(2.0, 0.0, 0.45, quiet).range.is_finite());
        assert!(beam(2.0, 0.0, 0.3, quiet).range.is_finite());
        // Spurious: uniform 0.5 on [0.1, 5.1] is 2.6 m, flagged.
        let spurious = LmsDraws {
            spurious_select: 0.2,
            spurious_range: 0.5,
            ..LmsDraws::default()
        };
        let result = beam(f64::INFINITY, 0.0, 0.0, spurious);
        assert_eq!(result.range, 2.6);
        assert!(result.spurious);
        // A surface out of reach (beyond the 8 m mode and the 67 m detection range of a 0.5
        // target) is lost, so may be spurious too.
        assert!(beam(70.0, 0.0, 0.9, spurious).spurious);
    }

    #[test]
    fn round_is_the_library_round() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            9.007_199_254_740_993e15,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
        ];
        for k in 0..20_000 {
            let x = (k as f64 - 10_000.0) * 0.013_7 + 1e-4 * (k % 7) as f64;
            values.extend([x, x / 0.01, x * 1e6, 0.5 * k as f64, -0.5 * k as f64]);
        }
        for x in values {
            assert_eq!(round(x).to_bits(), x.round().to_bits(), "{x}");
        }
        assert!(round(f64::NAN).is_nan());
    }
}
