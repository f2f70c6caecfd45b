//! Probabilistic occlusion checking (Section III-D, eq. 4–6).
//!
//! A dynamic candidate may be a static object whose visible part changed because something
//! moved in front of it (Fig. 2, boxes A and B): its centroid then shifts although nothing
//! of it moved. The probability that a target T is occluded by an occluder Q from the
//! sensor position R is estimated from samples of the clusters' Gaussians (eq. 2):
//!
//! `P_oc(T, Q | R) ≈ 1/(n·m) Σ_{p ∈ δT} Σ_{o ∈ δQ} P_oc(p, o | R)`   (eq. 6)
//!
//! **Visibility test `P_oc(p, o | R)`.** 1 when the occluder sample `o` is nearer to R than
//! the target sample `p` by at least `range_margin` and lies within the *shadow wedge* of
//! half-angle `α_Q` around the line of sight R→p, else 0. A sample of the mixture Gaussian
//! stands for a piece of the occluder's body, not for the whole body, so the wedge is as
//! wide as the occluder's own angular spread: `α_Q = max(min_shadow_half_angle, √3 σ_β(Q))`
//! with `σ_β(Q)` the standard deviation of its samples' bearings (for a body of uniform
//! angular extent W, √3 σ_β = W/2). A target sample behind the middle of an occluder then
//! scores ≈ 1, one at the occluder's edge ≈ ½, one in the open 0. The margin keeps two
//! pieces of one wall from shadowing each other.
//!
//! **Several occluders.** Each target sample takes the largest `P_oc(p, Q | R)` over the
//! occluders before averaging over `p` (eq. 4): two cars hiding two halves of a wall hide
//! all of it. With one occluder this is exactly eq. 6.
//!
//! **Which representations.** The apparent motion of an associated pair (current cluster
//! c, earlier cluster e) is explained by occlusion when either
//! (a) where e was seen is now hidden: e's Gaussian, seen from the current sensor
//!     position, against the current clusters; or
//! (b) where c is seen was hidden before: c's Gaussian, seen from the earlier sensor
//!     position, against the earlier clusters.
//!
//! The pair's own clusters never count as occluders (an object moving straight towards the
//! sensor would otherwise hide its own earlier position). `p_occluded = max(a, b)`.
//!
//! Sampling uses a `ChaCha8Rng` per (seed, frame, view, cluster), so the value of one pair
//! does not depend on which other pairs were evaluated: same input and seed, same output.

use nalgebra::Vector2;
use rand::RngExt;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use crate::config::OcclusionConfig;
use crate::gaussian::Gaussian2;

/// Wraps an angle difference of two bearings in (−π, π] to the same interval without
/// trigonometry (the inner loop's hot path).
#[inline]
fn bearing_difference(a: f64, b: f64) -> f64 {
    let mut d = a - b;
    if d > std::f64::consts::PI {
        d -= std::f64::consts::TAU;
    } else if d <= -std::f64::consts::PI {
        d += std::f64::consts::TAU;
    }
    d
}

/// Samples of one cluster's Gaussian in polar form around a sensor position.
#[derive(Clone, Debug)]
pub struct PolarSamples {
    /// `(range, bearing)` of each sample, metres and radians, sorted by bearing.
    pub samples: Vec<(f64, f64)>,
    /// Circular mean bearing of the samples, radians.
    pub mean_bearing: f64,
    /// Largest bearing deviation of a sample from the mean bearing, radians.
    pub half_width: f64,
    /// Half-angle of the shadow wedge of one sample when this cluster occludes, radians.
    pub shadow_half_angle: f64,
    /// Smallest sample range, metres.
    pub min_range: f64,
    /// Largest sample range, metres.
    pub max_range: f64,
}

/// Draws `count` samples of `gaussian` and expresses them in polar form around
/// `sensor` (both in the same frame).
pub fn draw_samples(
    gaussian: &Gaussian2,
    sensor: [f64; 2],
    count: usize,
    min_shadow_half_angle: f64,
    rng: &mut ChaCha8Rng,
) -> PolarSamples {
    // Cholesky factor of the covariance, clamped so an indefinite input still samples.
    let (a, b, c) = (
        gaussian.cov[(0, 0)],
        gaussian.cov[(0, 1)],
        gaussian.cov[(1, 1)],
    );
    let l11 = if a.is_finite() && a > 0.0 {
        a.sqrt()
    } else {
        0.0
    };
    let l21 = if l11 > 0.0 && b.is_finite() {
        b / l11
    } else {
        0.0
    };
    let rest = c - l21 * l21;
    let l22 = if rest.is_finite() && rest > 0.0 {
        rest.sqrt()
    } else {
        0.0
    };
    // The unit vectors' sums give the circular mean bearing (sin and cos of a bearing
    // are the offset over its range).
    let (mut sin_sum, mut cos_sum) = (0.0, 0.0);
    let mut samples: Vec<(f64, f64)> = (0..count)
        .map(|_| {
            let u: f64 = rng.sample(StandardNormal);
            let v: f64 = rng.sample(StandardNormal);
            let x = gaussian.mean.x + l11 * u - sensor[0];
            let y = gaussian.mean.y + l21 * u + l22 * v - sensor[1];
            let range = (x * x + y * y).sqrt();
            if range > 0.0 {
                sin_sum += y / range;
                cos_sum += x / range;
            } else {
                cos_sum += 1.0;
            }
            (range, y.atan2(x))
        })
        .collect();
    let mean_bearing = sin_sum.atan2(cos_sum);
    let mut half_width = 0.0f64;
    let mut deviation_sq = 0.0;
    let (mut min_range, mut max_range) = (f64::INFINITY, 0.0f64);
    for (range, bearing) in &samples {
        let deviation = bearing_difference(*bearing, mean_bearing);
        half_width = half_width.max(deviation.abs());
        deviation_sq += deviation * deviation;
        min_range = min_range.min(*range);
        max_range = max_range.max(*range);
    }
    let sigma_bearing = (deviation_sq / samples.len().max(1) as f64).sqrt();
    // Sorted by bearing for the windowed visibility test.
    samples.sort_unstable_by(|a, b| a.1.total_cmp(&b.1));
    PolarSamples {
        samples,
        mean_bearing,
        half_width,
        shadow_half_angle: min_shadow_half_angle.max(3f64.sqrt() * sigma_bearing),
        min_range,
        max_range,
    }
}

/// Eq. 4–6 with several occluders: `1/n Σ_p max_Q 1/m Σ_o P_oc(p, o | R)`, the samples
/// all around the same sensor position R. 0 without occluders or samples.
pub fn occlusion_probability(
    target: &PolarSamples,
    occluders: &[&PolarSamples],
    range_margin: f64,
) -> f64 {
    if target.samples.is_empty() || occluders.is_empty() {
        return 0.0;
    }
    let total: f64 = target
        .samples
        .iter()
        .map(|&(target_range, target_bearing)| {
            let mut largest = 0.0f64;
            for occluder in occluders {
                if largest >= 1.0 {
                    break;
                }
                let fraction =
                    shadow_fraction(occluder, target_range, target_bearing, range_margin);
                largest = largest.max(fraction);
            }
            largest
        })
        .sum();
    total / target.samples.len() as f64
}

/// `1/m Σ_o P_oc(p, o | R)` for one target sample `p = (range, bearing)`: the fraction of
/// the occluder's samples nearer than `p` (by the margin) inside `p`'s shadow wedge.
fn shadow_fraction(
    occluder: &PolarSamples,
    target_range: f64,
    target_bearing: f64,
    range_margin: f64,
) -> f64 {
    let samples = &occluder.samples;
    if samples.is_empty() {
        return 0.0;
    }
    let half_angle = occluder.shadow_half_angle;
    let count_between = |low: f64, high: f64| {
        let start = samples.partition_point(|&(_, bearing)| bearing < low);
        samples
            .get(start..)
            .unwrap_or_default()
            .iter()
            .take_while(|&&(_, bearing)| bearing <= high)
            .filter(|&&(range, _)| range + range_margin < target_range)
            .count()
    };
    let (low, high) = (target_bearing - half_angle, target_bearing + half_angle);
    let mut hidden = count_between(low, high);
    // The wedge may cross the ±π seam behind the sensor.
    if low < -std::f64::consts::PI {
        hidden += count_between(low + std::f64::consts::TAU, std::f64::consts::PI);
    }
    if high > std::f64::consts::PI {
        hidden += count_between(-std::f64::consts::PI, high - std::f64::consts::TAU);
    }
    (hidden.min(samples.len())) as f64 / samples.len() as f64
}

/// Whether `occluder` can shadow any part of `target` (conservative bound on the samples'
/// bearings and ranges): used to skip pairs before the sample-by-sample test.
fn may_occlude(target: &PolarSamples, occluder: &PolarSamples, range_margin: f64) -> bool {
    let separation = bearing_difference(target.mean_bearing, occluder.mean_bearing).abs();
    separation <= target.half_width + occluder.half_width + occluder.shadow_half_angle
        && occluder.min_range + range_margin < target.max_range
}

/// A cheap bound on a Gaussian's angular and radial extent around a sensor (4σ disc):
/// `(mean bearing, half width, min range, max range)`.
fn gaussian_extent(gaussian: &Gaussian2, sensor: [f64; 2]) -> (f64, f64, f64, f64) {
    let (a, b, c) = (
        gaussian.cov[(0, 0)],
        gaussian.cov[(0, 1)],
        gaussian.cov[(1, 1)],
    );
    let largest = 0.5 * (a + c) + (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let radius = 4.0 * largest.max(0.0).sqrt();
    let offset = Vector2::new(gaussian.mean.x - sensor[0], gaussian.mean.y - sensor[1]);
    let distance = offset.norm();
    let half_width = if distance > radius {
        (radius / distance).asin()
    } else {
        std::f64::consts::PI
    };
    (
        offset.y.atan2(offset.x),
        half_width,
        (distance - radius).max(0.0),
        distance + radius,
    )
}

/// Which set and sensor position a sample cache belongs to (part of the RNG stream key).
#[derive(Clone, Copy)]
enum View {
    EarlierTargetsFromCurrent = 1,
    CurrentOccludersFromCurrent = 2,
    CurrentTargetsFromEarlier = 3,
    EarlierOccludersFromEarlier = 4,
}

/// Lazily drawn samples of one cluster set from one sensor position.
struct SampleCache<'a> {
    clusters: &'a [Gaussian2],
    /// [`gaussian_extent`] of each cluster.
    extents: Vec<(f64, f64, f64, f64)>,
    sensor: [f64; 2],
    count: usize,
    view: View,
    samples: Vec<Option<PolarSamples>>,
}

impl<'a> SampleCache<'a> {
    fn new(clusters: &'a [Gaussian2], sensor: [f64; 2], count: usize, view: View) -> Self {
        SampleCache {
            clusters,
            extents: clusters
                .iter()
                .map(|g| gaussian_extent(g, sensor))
                .collect(),
            sensor,
            count,
            view,
            samples: vec![None; clusters.len()],
        }
    }

    fn get(&mut self, index: usize, config: &OcclusionConfig, frame: u64) -> Option<&PolarSamples> {
        let gaussian = self.clusters.get(index)?;
        let slot = self.samples.get_mut(index)?;
        if slot.is_none() {
            let key = stream_key(config.seed, frame, self.view as u64, index as u64);
            let mut rng = ChaCha8Rng::seed_from_u64(key);
            *slot = Some(draw_samples(
                gaussian,
                self.sensor,
                self.count,
                config.min_shadow_half_angle,
                &mut rng,
            ));
        }
        slot.as_ref()
    }
}

/// SplitMix64-style mixing of the stream coordinates into one seed.
fn stream_key(seed: u64, frame: u64, view: u64, index: u64) -> u64 {
    let mut state = seed;
    for value in [frame, view, index] {
        state = state
            .wrapping_add(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(value);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        state = z ^ (z >> 31);
    }
    state
}

/// One side of the check: `target` (index into `targets`) against every cluster of
/// `occluders` except `excluded`.
fn one_view(
    target: usize,
    targets: &mut SampleCache,
    occluders: &mut SampleCache,
    excluded: usize,
    config: &OcclusionConfig,
    frame: u64,
) -> f64 {
    let range_margin = config.range_margin;
    let Some(&(t_bearing, t_half, _, t_max)) = targets.extents.get(target) else {
        return 0.0;
    };
    // Candidate occluders by the cheap Gaussian bound first.
    let candidates: Vec<usize> = occluders
        .extents
        .iter()
        .enumerate()
        .filter(|&(index, &(bearing, half, min_range, _))| {
            index != excluded
                && bearing_difference(t_bearing, bearing).abs()
                    <= t_half + half * (1.0 + 3f64.sqrt()) + config.min_shadow_half_angle
                && min_range + range_margin < t_max
        })
        .map(|(index, _)| index)
        .collect();
    if candidates.is_empty() {
        return 0.0;
    }
    if targets.get(target, config, frame).is_none() {
        return 0.0;
    }
    for &index in &candidates {
        occluders.get(index, config, frame);
    }
    let Some(Some(target_samples)) = targets.samples.get(target) else {
        return 0.0;
    };
    let shadowing: Vec<&PolarSamples> = candidates
        .iter()
        .filter_map(|&index| occluders.samples.get(index).and_then(Option::as_ref))
        .filter(|samples| may_occlude(target_samples, samples, range_margin))
        .collect();
    occlusion_probability(target_samples, &shadowing, range_margin)
}

/// Occlusion probability of each associated pair `(current index, earlier index)`:
/// `max(a, b)` as described in the module documentation.
///
/// `current` and `earlier` are the two cluster sets in the current sensor frame;
/// `earlier_sensor` is the earlier window's sensor position in that frame. `frame` (a
/// counter) selects the random streams.
pub fn pair_occlusion_probabilities(
    pairs: &[(usize, usize)],
    current: &[Gaussian2],
    earlier: &[Gaussian2],
    earlier_sensor: [f64; 2],
    config: &OcclusionConfig,
    frame: u64,
) -> Vec<f64> {
    let origin = [0.0, 0.0];
    let mut earlier_targets = SampleCache::new(
        earlier,
        origin,
        config.target_samples,
        View::EarlierTargetsFromCurrent,
    );
    let mut current_occluders = SampleCache::new(
        current,
        origin,
        config.occluder_samples,
        View::CurrentOccludersFromCurrent,
    );
    let mut current_targets = SampleCache::new(
        current,
        earlier_sensor,
        config.target_samples,
        View::CurrentTargetsFromEarlier,
    );
    let mut earlier_occluders = SampleCache::new(
        earlier,
        earlier_sensor,
        config.occluder_samples,
        View::EarlierOccludersFromEarlier,
    );
    pairs
        .iter()
        .map(|&(current_index, earlier_index)| {
            let now_hidden = one_view(
                earlier_index,
                &mut earlier_targets,
                &mut current_occluders,
                current_index,
                config,
                frame,
            );
            let was_hidden = one_view(
                current_index,
                &mut current_targets,
                &mut earlier_occluders,
                earlier_index,
                config,
                frame,
            );
            now_hidden.max(was_hidden)
        })
        .collect()
}
