//! Fitting the LMS noise model ([`sim::sensor::LmsNoise`]) to a recording, by matching
//! the estimator's statistics ([`super::estimate`]) on a simulated scene
//! (`urbanscan calibrate-sensor`).
//!
//! **Method.** Each statistic is governed mostly by one parameter, so the fit is a
//! fixed-point iteration: simulate the scene with the current parameters, measure it
//! with the same estimator as the recording, and move each parameter by the mismatch of
//! its statistic (full steps for four rounds, half steps after), for
//! [`CalibrateOptions::rounds`] rounds. The rounds' last is
//! kept unless an earlier one matched better (the sum of the relative mismatches).
//!
//! | parameter | statistic | update |
//! |---|---|---|
//! | `sigma` | core residual std (within ±3 cm) at 0–30° incidence | × target / simulated |
//! | `incidence_sigma` | core residual std at 60–80° incidence | × target / simulated |
//! | `smoothing` | lag-1 autocorrelation | + 2 · (target − simulated) |
//! | `tail_probability` | fraction beyond 3 cm | × target / simulated |
//! | `dropout_rate_at_10m` | in-surface dropout rate | × target / simulated |
//! | `dropout_range_exponent` | dropout rate at 8–16 m over 1–2 m | + ln(target / simulated) / ln 8 |
//! | `dropout_persistence` | 2-beam runs per 1-beam run | × target / simulated |
//! | `spurious_probability` | isolated returns per 1,000 beams | × target / simulated |
//! | `mixed_pixel_probability` | mixed points per depth edge | × target / simulated |
//!
//! `correlation` (the AR(1) coefficient), `tail_sigma` (the tail's size trades off
//! against its frequency: a wide tail, mostly beyond 3 cm, keeps the core's
//! correlation as the real logs have it), `footprint_scale` (0 by default: the real logs'
//! oblique residuals do not grow with distance), `max_incidence`,
//! `edge_dropout_factor` and `spurious_max_range` keep the scene's values: the
//! statistics do not pin them down apart from the others (a smooth AR(1) component is
//! absorbed by the line fits).
//!
//! A statistic the recording does not have (no dropouts at all, say) leaves its
//! parameter where it is. The scan geometry comes from the recording: its angular
//! resolution (1°, 0.5° or 0.25°) and range mode (by the quantum: 1 mm is `Mm8`).
//!
//! **Limits.** Residuals measure the scene as well as the sensor: clutter, furniture
//! and walls that are not quite flat all add to a real log's residuals and tails, and the
//! simulated scene has none of them, so the fitted noise takes the clutter in. The fit
//! is as good as the scene resembles the recording's (the default scene,
//! `scenarios/sensor-hall.ron`, is an indoor floor like the Radish logs'). Dropouts and
//! isolated returns of a short log are few (Intel: 40 in-surface dropout runs), and
//! their parameters are then as uncertain as those counts.

use sim::sensor::{LmsNoise, NoiseModel, RangeMode, SensorConfig};
use sim::{Scenario, SimOptions, Simulator};

use super::estimate::{Estimator, ScanRanges, SensorStats};

/// Rounds of full steps before the fit halves them.
const FULL_STEPS: usize = 4;

/// Settings of a calibration.
#[derive(Clone, Debug)]
pub struct CalibrateOptions {
    /// Fixed-point rounds.
    pub rounds: usize,
    /// Simulated seconds of the scene per round.
    pub duration: f64,
    /// Seed of the simulation.
    pub seed: u64,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions {
            rounds: 16,
            duration: 120.0,
            seed: 1,
        }
    }
}

/// The result of a calibration.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Calibration {
    /// The sensor fitted: the scene's sensor with the recording's resolution and range
    /// mode and the fitted `Lms` noise.
    pub sensor: SensorConfig,
    /// The statistics of the scene simulated with it.
    pub simulated: SensorStats,
    /// The summed absolute mismatch of each round.
    pub rounds: Vec<f64>,
}

/// Calibrating failed.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    /// The scene cannot be simulated with the sensor.
    #[error("the calibration scene: {0}")]
    Simulation(#[from] sim::SimError),
    /// The recording's scans are not of a resolution the LMS200 has.
    #[error("the recording's beams are {0:.4}° apart: the LMS200 scans at 1°, 0.5° or 0.25°")]
    Resolution(f64),
    /// The recording has no planar residuals to fit.
    #[error("the recording has no planar segments: nothing to fit the noise to")]
    NoResiduals,
}

/// The statistics of `scenario` simulated with `sensor` for `duration` seconds.
pub fn simulated_stats(
    scenario: &Scenario,
    sensor: &SensorConfig,
    duration: f64,
    seed: u64,
) -> Result<SensorStats, sim::SimError> {
    let mut scenario = scenario.clone();
    scenario.sensor = sensor.clone();
    let options = SimOptions {
        seed: Some(seed),
        duration: Some(duration),
    };
    let mut simulator = Simulator::new(&scenario, &options)?;
    let mut estimator = Estimator::new();
    while let Some(frame) = simulator.next_frame() {
        let scan = &frame.scan;
        estimator.add(&ScanRanges {
            angle_min: f64::from(scan.angle_min),
            angle_increment: f64::from(scan.angle_increment),
            range_min: f64::from(scan.range_min),
            range_max: f64::from(scan.range_max),
            ranges: &scan.ranges,
        });
    }
    Ok(estimator.finish())
}

/// One statistic, recorded and simulated.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Row {
    /// What it is.
    pub name: &'static str,
    /// Its value in the recording.
    pub recorded: Option<f64>,
    /// Its value in the simulated scene.
    pub simulated: Option<f64>,
    /// Whether the calibration fits it (the others are shown for comparison).
    pub fitted: bool,
}

impl Row {
    /// Simulated over recorded, minus 1 (`None` when either is missing or the recorded
    /// value is 0).
    pub fn mismatch(&self) -> Option<f64> {
        let (r, s) = self.recorded.zip(self.simulated)?;
        (r != 0.0).then(|| s / r - 1.0)
    }
}

/// The statistics of the fit, and two more for comparison, recorded against simulated.
pub fn comparison(recorded: &SensorStats, simulated: &SensorStats) -> Vec<Row> {
    let of = |s: &SensorStats| {
        [
            (
                "core std 0-30 deg",
                s.residuals.by_incidence.first().and_then(|b| b.core_std),
                true,
            ),
            (
                "core std 60-80 deg",
                s.residuals.by_incidence.get(2).and_then(|b| b.core_std),
                true,
            ),
            ("oblique ratio", s.residuals.oblique_ratio, false),
            (
                "lag-1 autocorrelation",
                s.residuals.autocorrelation.first().copied().flatten(),
                true,
            ),
            ("tail fraction", s.residuals.tail_fraction, true),
            ("dropout rate", s.dropouts.rate, true),
            ("dropout far over near", s.dropouts.far_over_near, true),
            ("dropout pair ratio", s.dropouts.pair_ratio, true),
            ("isolated per 1000 beams", s.isolated.per_1000_beams, true),
            ("mixed points per edge", s.edges.mixed_per_edge, true),
            ("residual std", s.residuals.std, false),
            ("kurtosis", s.residuals.kurtosis, false),
        ]
    };
    of(recorded)
        .into_iter()
        .zip(of(simulated))
        .map(|((name, recorded, fitted), (_, simulated, _))| Row {
            name,
            recorded,
            simulated,
            fitted,
        })
        .collect()
}

/// A fitted sensor as the RON of a scenario's `sensor` field, with a comment naming the
/// recording it was fitted to.
pub fn sensor_ron(sensor: &SensorConfig, recording: &str) -> Result<String, ron::Error> {
    let body = ron::ser::to_string_pretty(sensor, ron::ser::PrettyConfig::default())?;
    Ok(format!(
        "// The LMS200 fitted to {recording} by `urbanscan calibrate-sensor`: paste it as a\n\
         // scenario's `sensor: ...` field.\n{body}\n"
    ))
}

/// Fits the `Lms` noise of `scene`'s sensor to `target`, the statistics of a recording.
pub fn calibrate(
    target: &SensorStats,
    scene: &Scenario,
    options: &CalibrateOptions,
) -> Result<Calibration, CalibrateError> {
    if target
        .residuals
        .by_incidence
        .first()
        .and_then(|b| b.core_std)
        .is_none()
    {
        return Err(CalibrateError::NoResiduals);
    }
    let mut sensor = scene.sensor.clone();
    if let Some(increment) = target.resolution_deg {
        let resolution = [1.0, 0.5, 0.25]
            .into_iter()
            .find(|r: &f64| (increment - r).abs() < 0.01)
            .ok_or(CalibrateError::Resolution(increment))?;
        sensor.resolution_deg = resolution;
        if resolution == 0.25 {
            sensor.fov_deg = 100.0;
        }
    }
    sensor.range_mode = match target.quantum {
        Some(q) if q < 0.005 => RangeMode::Mm8,
        _ => RangeMode::Cm80,
    };
    sensor.noise_model = NoiseModel::Lms;
    let mut best: Option<(f64, SensorConfig, SensorStats)> = None;
    let mut rounds = Vec::new();
    for round in 0..options.rounds.max(1) {
        let sim = simulated_stats(scene, &sensor, options.duration, options.seed)?;
        let rows = comparison(target, &sim);
        let score: f64 = rows
            .iter()
            .filter(|row| row.fitted)
            .filter_map(|row| row.mismatch().map(|m| m.abs().min(1.0)))
            .sum();
        rounds.push(score);
        // Full steps first, then half steps (in log space for the ratios), which settle
        // where full steps would oscillate between statistics that pull on one another.
        let gain = if round < FULL_STEPS { 1.0 } else { 0.5 };
        let next = step(&sensor, &rows, gain);
        if best.as_ref().is_none_or(|(b, _, _)| score < *b) {
            best = Some((score, sensor, sim));
        }
        sensor = next;
    }
    let (_, sensor, simulated) = best.ok_or(CalibrateError::NoResiduals)?;
    Ok(Calibration {
        sensor,
        simulated,
        rounds,
    })
}

/// One fixed-point step of every parameter.
fn step(sensor: &SensorConfig, rows: &[Row], gain: f64) -> SensorConfig {
    let mut next = sensor.clone();
    next.noise = step_noise(&sensor.noise, rows, gain);
    next
}

/// One step of the `Lms` noise's parameters.
fn step_noise(noise: &LmsNoise, rows: &[Row], gain: f64) -> LmsNoise {
    let get = |name: &str| {
        rows.iter()
            .find(|row| row.name == name)
            .and_then(|row| row.recorded.zip(row.simulated))
    };
    // A ratio of target to simulated, kept within [1/4, 4] per step.
    let ratio = |name: &str| {
        get(name)
            .filter(|(t, s)| *t > 0.0 && *s > 0.0)
            .map(|(t, s)| (t / s).clamp(0.25, 4.0).powf(gain))
    };
    let mut next = noise.clone();
    if let Some(r) = ratio("core std 0-30 deg") {
        next.sigma = (noise.sigma * r).clamp(1e-4, 0.2);
    }
    if let Some(r) = ratio("core std 60-80 deg") {
        next.incidence_sigma = (noise.incidence_sigma.max(1e-4) * r).clamp(0.0, 0.2);
    }
    if let Some((t, s)) = get("lag-1 autocorrelation") {
        next.smoothing = (noise.smoothing + 2.0 * gain * (t - s)).clamp(0.0, 1.0);
    }
    if let Some(r) = ratio("tail fraction") {
        next.tail_probability = (noise.tail_probability.max(1e-4) * r).clamp(0.0, 0.5);
    }
    if get("dropout rate").is_some_and(|(t, _)| t == 0.0) {
        next.dropout_rate_at_10m = 0.0;
    } else if let Some(r) = ratio("dropout rate") {
        next.dropout_rate_at_10m = (noise.dropout_rate_at_10m.max(1e-5) * r).clamp(0.0, 1.0);
    }
    if let Some(r) = ratio("dropout far over near") {
        next.dropout_range_exponent =
            (noise.dropout_range_exponent + r.ln() / 8f64.ln()).clamp(0.0, 4.0);
    }
    if get("dropout pair ratio").is_some_and(|(t, _)| t == 0.0) {
        next.dropout_persistence = 0.0;
    } else if let Some(r) = ratio("dropout pair ratio") {
        next.dropout_persistence = (noise.dropout_persistence.max(0.01) * r).clamp(0.0, 0.95);
    }
    if let Some(r) = ratio("mixed points per edge") {
        next.mixed_pixel_probability =
            (noise.mixed_pixel_probability.max(0.01) * r).clamp(0.0, 1.0);
    }
    if get("isolated per 1000 beams").is_some_and(|(t, _)| t == 0.0) {
        next.spurious_probability = 0.0;
    } else if let Some(r) = ratio("isolated per 1000 beams") {
        next.spurious_probability = (noise.spurious_probability.max(1e-5) * r).clamp(0.0, 0.5);
    }
    next
}
