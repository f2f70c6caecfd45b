//! The LMS200's settings as a scenario file states them. Defaults follow
//! `../shared/reference/lms200.md`; figures marked unverified there are configurable here.
//!
//! Two range-noise models ([`NoiseModel`]): [`NoiseModel::Lms`] (the noise of real LMS
//! logs, parameters in [`LmsNoise`]; the default since issue 21) and
//! [`NoiseModel::Gaussian`] (independent Gaussian noise `sigma_range` and independent
//! dropouts `dropout_probability`: the model before it, for scenarios that ask for it
//! with `noise_model: Gaussian`).

use serde::{Deserialize, Serialize};

/// Range measuring mode of the LMS 2xx.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum RangeMode {
    /// 8 m mode, millimetre units: 1 mm quantisation, ranges up to 8.191 m.
    Mm8,
    /// 80 m mode, centimetre units: 10 mm quantisation, ranges up to 81.91 m.
    Cm80,
}

impl RangeMode {
    /// Quantisation step, metres.
    pub fn quantum(self) -> f64 {
        match self {
            RangeMode::Mm8 => 0.001,
            RangeMode::Cm80 => 0.01,
        }
    }

    /// Largest reportable range, metres (the 13-bit range word times the quantum).
    pub fn max_range(self) -> f64 {
        match self {
            RangeMode::Mm8 => 8.191,
            RangeMode::Cm80 => 81.91,
        }
    }
}

/// Which range-noise model the sensor uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum NoiseModel {
    /// Independent Gaussian range noise ([`SensorConfig::sigma_range`]) and independent
    /// dropouts ([`SensorConfig::dropout_probability`]) on every beam. [`LmsNoise`] is
    /// ignored.
    Gaussian,
    /// The noise of real LMS logs ([`LmsNoise`]): range noise that grows at oblique
    /// incidence, correlated from beam to beam, with heavy tails; bursty dropouts that rise
    /// with range and near depth edges; spurious returns in free space.
    /// [`SensorConfig::sigma_range`] and [`SensorConfig::dropout_probability`] are ignored.
    /// The default since issue 21, its parameters calibrated against the Intel and
    /// Freiburg 079 logs (`docs/sensor-fidelity.md`).
    #[default]
    Lms,
}

/// Parameters of the [`NoiseModel::Lms`] range-noise model (ignored by
/// [`NoiseModel::Gaussian`]).
///
/// For beam `i` of a scan, on a surface at distance `d` (the distance the beam measures:
/// its cast ray's, or its mixed-pixel range) met at incidence `α`:
/// * **Range noise.** `σ_i = sqrt(sigma² + σ_inc² + σ_fp²)` with the oblique term
///   `σ_inc = incidence_sigma · tan(min(α, max_incidence))`, the same at any distance, and
///   the footprint's depth spread
///   `σ_fp = footprint_scale · d · beam_divergence · tan(min(α, max_incidence)) / sqrt(12)`;
///   innovations `u_i = (z_i + smoothing · z_{i-1}) / sqrt(1 + smoothing²)` (`u_0 = z_0`;
///   an MA(1) smoothing of the standard normal draws `z_i`), unit noise `e_0 = u_0`,
///   `e_i = correlation · e_{i-1} + sqrt(1 - correlation²) · u_i` over every beam of the
///   scan in beam order (an AR(1) process over them, restarted at each scan);
///   with probability `tail_probability` a beam also gets an independent tail error
///   `tail_sigma · (σ_i / sigma) · z'`. The range is `d + range_bias + σ_i · e_i (+ tail)`, then quantised.
/// * **Dropouts**, a two-state Markov chain along the sweep: a beam drops with probability
///   `min(1, dropout_rate_at_10m · (d / 10)^dropout_range_exponent)` (times
///   `edge_dropout_factor` next to a depth edge) when the previous beam did not drop, and
///   with probability `dropout_persistence` when it did.
/// * **Spurious returns**: a beam with no surface in range (or lost beyond its detection
///   range) reports, with probability `spurious_probability`, a range uniform in
///   `[range_min, spurious_max_range]`.
///
/// The incidence comes from the beam's and its neighbours' true (nominal) distances on the
/// same surface: `tan α = (dd/dθ) / d` exactly for any surface in polar coordinates (for a
/// plane, `d(θ) = p / cos(θ - θn)` and `(dd/dθ) / d = tan(θ - θn)`), estimated by the central
/// difference `|d_{i+1} - d_{i-1}| / (2 d_i Δθ)`, one-sided `|d_{i±1} - d_i| / (d_i Δθ)`
/// when only one neighbour is on the same surface, and `α = 0` when none is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LmsNoise {
    /// Core range noise, 1σ at normal incidence, metres (≥ 0).
    pub sigma: f64,
    /// Scale of the footprint's depth spread on an oblique surface, dimensionless (≥ 0):
    /// its 1σ along the range is `footprint_scale · d · beam_divergence · tan(α) / sqrt(12)`
    /// (`d` the distance in metres, `α` the incidence clamped to `max_incidence`; a uniform
    /// spread over the footprint's depth `d · beam_divergence · tan(α)`). 0 turns it off.
    pub footprint_scale: f64,
    /// Range noise at oblique incidence, whatever the distance, metres per unit of
    /// `tan α` (finite, ≥ 0): its 1σ along the range is `incidence_sigma · tan(α)` (`α`
    /// clamped to `max_incidence`). Across a surface it is `incidence_sigma · sin α`: flat
    /// at oblique incidence, as in the Intel and Freiburg 079 logs, whose residuals at
    /// 60–80° do not grow from 1 m to 16 m (`docs/sensor-fidelity.md`). 0 turns it off.
    pub incidence_sigma: f64,
    /// Largest incidence angle the incidence terms use, radians, in `[0, π/2)`.
    pub max_incidence: f64,
    /// Beam-to-beam correlation of the range noise, in `[0, 1)`: the AR(1) coefficient of
    /// the unit noise along the sweep (the lag-1 autocorrelation of the noise on one
    /// surface at constant `σ`).
    pub correlation: f64,
    /// Beam-to-beam smoothing of the range noise, in `[0, 1]`: the MA(1) coefficient θ of
    /// the innovations, `u_i = (z_i + θ z_{i-1}) / sqrt(1 + θ²)`, which the AR(1) above
    /// then filters. Alone (`correlation` 0) it gives neighbouring beams a lag-1
    /// autocorrelation of `θ / (1 + θ²)` (at most 0.5) and none beyond: noise shared by
    /// neighbouring beams only, as in real LMS logs, where a line fit to a few beams
    /// absorbs a smooth AR(1) component but not this one. 0 turns it off.
    pub smoothing: f64,
    /// Probability, in `[0, 1]`, that a beam also gets an independent tail error
    /// `tail_sigma · (σ_i / sigma) · z'` (a Gaussian mixture: heavy tails, growing at
    /// oblique incidence as the core noise does; `σ_i / sigma` is 1 when `sigma` is 0).
    pub tail_probability: f64,
    /// 1σ of the tail error, metres (≥ 0).
    pub tail_sigma: f64,
    /// Probability, in `[0, 1]`, that a beam on a surface 10 m away drops when the previous
    /// beam did not; at distance `d` metres it is
    /// `min(1, dropout_rate_at_10m · (d / 10)^dropout_range_exponent)`.
    pub dropout_rate_at_10m: f64,
    /// Exponent of the distance in the dropout entry probability, dimensionless (finite,
    /// ≥ 0; 0: the same at every distance).
    pub dropout_range_exponent: f64,
    /// Probability, in `[0, 1)`, that a beam drops when the previous beam was a dropout of
    /// this model: runs of dropouts have geometric lengths, `P(length = k) =
    /// persistence^(k-1) · (1 - persistence)`.
    pub dropout_persistence: f64,
    /// Factor (finite, ≥ 1) on the entry probability of a beam next to a depth edge: a
    /// neighbour's true distance differs from the beam's by more than
    /// [`SensorConfig::mixed_pixel_min_depth`], or a neighbour has no surface.
    pub edge_dropout_factor: f64,
    /// Probability, in `[0, 1]`, that a beam with no surface in range, or lost beyond its
    /// detection range, reports a spurious return instead of none.
    pub spurious_probability: f64,
    /// Probability, in `[0, 1]`, that a beam whose footprint straddles a depth edge
    /// reports the mixed range between the two surfaces ([`crate::sensor::mixed_pixel`];
    /// with `mixed_pixels` on); otherwise it reports the surface its ray hit. Real LMS
    /// logs have fewer mixed points per depth edge than a footprint of the nominal
    /// divergence straddles.
    pub mixed_pixel_probability: f64,
    /// Spurious ranges are uniform in `[range_min, spurious_max_range]`, metres (finite,
    /// above `range_min`), and quantised like any range.
    pub spurious_max_range: f64,
}

impl Default for LmsNoise {
    /// Calibrated on `scenarios/sensor-hall.ron` at the default 0.5° against the
    /// geometric means of the Intel and Freiburg 079 logs' statistics (Intel's dropout
    /// rise with range), by the method of `urbanscan calibrate-sensor`
    /// (`docs/sensor-fidelity.md`); `footprint_scale`, `max_incidence`, `correlation`,
    /// `tail_sigma`, `edge_dropout_factor` and `spurious_max_range` are set, not fitted.
    fn default() -> Self {
        Self {
            sigma: 0.0056,
            incidence_sigma: 0.0093,
            footprint_scale: 0.0,
            max_incidence: 85.0_f64.to_radians(),
            correlation: 0.5,
            smoothing: 0.45,
            tail_probability: 0.057,
            tail_sigma: 0.04,
            dropout_rate_at_10m: 0.0006,
            dropout_range_exponent: 0.93,
            dropout_persistence: 0.29,
            edge_dropout_factor: 3.0,
            spurious_probability: 0.012,
            mixed_pixel_probability: 0.33,
            spurious_max_range: 10.0,
        }
    }
}

/// Every setting of the virtual LMS200.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Field of view, degrees: 180 or 100. Centred on the sensor's x axis.
    pub fov_deg: f64,
    /// Angular resolution, degrees: 1, 0.5 or 0.25 (0.25 only with the 100° field of view).
    pub resolution_deg: f64,
    /// Serial link rate, baud: 9600, 19200, 38400 or 500000. With the resolution it sets
    /// the scan rate (the largest 75/k Hz the link can carry).
    pub baud: u32,
    /// Override of the derived scan rate, Hz (must be 75/k for a whole k, at most the
    /// mirror rate divided by the number of interlaced partial scans).
    pub scan_rate_hz: Option<f64>,
    /// Assemble 0.5° scans from two interlaced 1° partial scans (one per mirror turn), as
    /// some units do. 0.25° scans are always assembled from four partial scans.
    pub interlaced: bool,
    /// Range mode and units.
    pub range_mode: RangeMode,
    /// Smallest reported range, metres; nearer surfaces give no return.
    pub range_min: f64,
    /// Range noise, 1σ, metres (Gaussian, added before quantisation). Used by
    /// [`NoiseModel::Gaussian`] only.
    pub sigma_range: f64,
    /// Bearing noise, 1σ, radians: perturbs the direction of the cast ray itself.
    pub sigma_bearing: f64,
    /// Systematic range offset, metres (0 by default; ±0.015 typical, unverified).
    pub range_bias: f64,
    /// Probability that a beam returns nothing at random. Used by [`NoiseModel::Gaussian`]
    /// only.
    pub dropout_probability: f64,
    /// Range at which a 10 % remission target is still seen, metres; a target of
    /// reflectivity ρ is lost beyond `range_at_10pct · sqrt(ρ / 0.1)` (inverse-square power).
    pub range_at_10pct: f64,
    /// Simulate mixed pixels at depth edges.
    pub mixed_pixels: bool,
    /// Full beam divergence, radians: the footprint whose straddling of a depth edge makes
    /// a mixed pixel.
    pub beam_divergence: f64,
    /// Depth difference, metres, under which two surfaces in one footprint are one return.
    pub mixed_pixel_min_depth: f64,
    /// When true, every beam of a scan is cast at the scan's first-beam time (an idealised
    /// scanner, for comparison); the LMS200 is false.
    pub simultaneous_beams: bool,
    /// Which range-noise model the sensor uses: `Lms` by default; `Gaussian` for the
    /// model of urbanscan before issue 21 (with every other default unchanged, the same
    /// scans as then, bit for bit).
    pub noise_model: NoiseModel,
    /// Parameters of the `Lms` model (ignored by `Gaussian`).
    pub noise: LmsNoise,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            fov_deg: 180.0,
            resolution_deg: 0.5,
            baud: 500_000,
            scan_rate_hz: None,
            interlaced: false,
            range_mode: RangeMode::Cm80,
            range_min: 0.1,
            sigma_range: 0.01,
            sigma_bearing: 0.0005,
            range_bias: 0.0,
            dropout_probability: 0.002,
            range_at_10pct: 30.0,
            mixed_pixels: true,
            beam_divergence: 0.0044,
            mixed_pixel_min_depth: 0.1,
            simultaneous_beams: false,
            noise_model: NoiseModel::Lms,
            noise: LmsNoise::default(),
        }
    }
}
