//! The main job: simulate → detect → score, as a streaming pipeline. The simulator runs
//! on its own thread and hands frames through a bounded channel to the detector and the
//! scorer, so memory does not depend on the duration and both stages run at once.

use std::sync::mpsc::sync_channel;
use std::time::{Duration, Instant};

use detector::{Detector, DetectorConfig, FrameResult};
use serde::{Deserialize, Serialize};
use sim::{Frame, Scenario, SimOptions, Simulator};

use crate::convert;
use crate::score::{FrameScore, Scorer, ScoringConfig};
use crate::stats::{Histogram, Summary};

/// What a run is asked to do beyond its scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Seed and duration overrides.
    pub sim: SimOptions,
    /// Detector settings.
    pub detector: DetectorConfig,
    /// Scoring settings.
    pub scoring: ScoringConfig,
}

/// Something that watches every frame of a run (a progress bar, a recorder).
pub trait FrameObserver {
    /// Called once before the first frame with the simulator (for the static scene).
    fn start(&mut self, _simulator: &Simulator) {}
    /// Called for every frame, in order.
    fn frame(
        &mut self,
        _frame: &Frame,
        _result: &FrameResult,
        _score: &FrameScore,
        _reg: Option<&RegistrationError>,
    ) {
    }
}

/// An observer that does nothing.
pub struct NoObserver;
impl FrameObserver for NoObserver {}

/// Error of one frame's registration against the true sensor motion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RegistrationError {
    /// Translation error, metres.
    pub translation: f64,
    /// Rotation error, radians (absolute).
    pub rotation: f64,
    /// Whether ICP reported convergence.
    pub converged: bool,
}

/// Registration quality over a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RegistrationStats {
    /// Translation errors, metres.
    pub translation: Histogram,
    /// Rotation errors, radians.
    pub rotation: Histogram,
    /// Frames whose ICP converged.
    pub converged: u64,
    /// Frames registered.
    pub registered: u64,
    /// Motion of the sensor during one sweep (first to last beam), metres: the scan's
    /// motion distortion.
    pub sweep_motion: Histogram,
}

impl Default for RegistrationStats {
    fn default() -> Self {
        Self {
            translation: Histogram::new(5.0, 50_000),
            rotation: Histogram::new(0.5, 50_000),
            converged: 0,
            registered: 0,
            sweep_motion: Histogram::new(5.0, 50_000),
        }
    }
}

/// The registration part of a report.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RegistrationSummary {
    /// Translation error, metres.
    pub translation_error: Summary,
    /// Rotation error, radians.
    pub rotation_error: Summary,
    /// Fraction of registrations that converged.
    pub convergence_rate: Option<f64>,
    /// Sensor motion during one sweep, metres.
    pub sweep_motion: Summary,
}

impl RegistrationStats {
    /// Adds another run's statistics.
    pub fn merge(&mut self, o: &RegistrationStats) {
        self.translation.merge(&o.translation);
        self.rotation.merge(&o.rotation);
        self.sweep_motion.merge(&o.sweep_motion);
        self.converged += o.converged;
        self.registered += o.registered;
    }

    /// Summary for reports.
    pub fn summary(&self) -> RegistrationSummary {
        RegistrationSummary {
            translation_error: self.translation.summary(),
            rotation_error: self.rotation.summary(),
            convergence_rate: (self.registered > 0)
                .then(|| self.converged as f64 / self.registered as f64),
            sweep_motion: self.sweep_motion.summary(),
        }
    }
}

/// Throughput of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Scans simulated per second of simulator thread time.
    pub sim_scans_per_s: f64,
    /// Frames detected per second of detector time.
    pub detector_frames_per_s: f64,
    /// Wall-clock time of the whole run, seconds.
    pub wall_s: f64,
}

/// Everything a run measured; stored by `urbanscan eval` as the record of one scenario
/// and seed, merged later ([`crate::eval::merge_outcomes`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunOutcome {
    /// Scenario name.
    pub scenario: String,
    /// Seed used.
    pub seed: u64,
    /// Frames processed.
    pub frames: u64,
    /// Scores of both schemes.
    pub scorer: Scorer,
    /// Registration quality.
    pub registration: RegistrationStats,
    /// Contacts reported by the simulator.
    pub collisions: u64,
    /// Throughput.
    pub timing: Timing,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulator could not start.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    /// The simulator thread panicked (a bug).
    #[error("the simulator thread stopped unexpectedly")]
    SimulatorPanicked,
}

/// A scorer set up for a detector configuration.
pub fn scorer_for(config: &DetectorConfig, scoring: &ScoringConfig) -> Scorer {
    let scorer = Scorer::new(
        scoring.clone(),
        config
            .occlusion
            .enabled
            .then_some(config.occlusion.threshold),
        config.decision_threshold(),
        config.deterministic.threshold,
    );
    if config.tracking.enabled {
        scorer.probabilistic_without_occlusion().with_mot()
    } else {
        scorer
    }
}

/// Runs a scenario through the whole loop, calling `observer` for every frame.
pub fn run(
    scenario: &Scenario,
    options: &RunOptions,
    observer: &mut dyn FrameObserver,
) -> Result<RunOutcome, RunError> {
    let wall = Instant::now();
    let mut simulator = Simulator::new(scenario, &options.sim)?;
    observer.start(&simulator);
    let seed = simulator.seed();
    let mut detector = Detector::new(options.detector.clone());
    let mut scorer = scorer_for(&options.detector, &options.scoring);
    let mut registration = RegistrationStats::default();
    let mut collisions = 0u64;
    let mut frames = 0u64;
    let mut detect_time = Duration::ZERO;

    let (tx, rx) = sync_channel::<Frame>(64);
    let sim_time = std::thread::scope(|s| {
        let producer = s.spawn(move || {
            let mut busy = Duration::ZERO;
            loop {
                let t = Instant::now();
                let Some(frame) = simulator.next_frame() else {
                    break;
                };
                busy += t.elapsed();
                if tx.send(frame).is_err() {
                    break;
                }
            }
            busy
        });
        let mut previous: Option<Frame> = None;
        for frame in rx {
            let t = Instant::now();
            let result = detector.process(&convert::detector_scan(&frame.scan));
            detect_time += t.elapsed();
            let score = scorer.score_frame(&frame.truth, &result);
            let reg_error = match (&previous, &result.registration) {
                (Some(prev), Some(r)) => {
                    let truth = convert::true_previous_from_current(&prev.truth, &frame.truth);
                    let est = r.previous_from_current;
                    let e = RegistrationError {
                        translation: (est.x - truth.x).hypot(est.y - truth.y),
                        rotation: sim::geometry::wrap_angle(est.theta - truth.yaw).abs(),
                        converged: r.converged,
                    };
                    registration.translation.add(e.translation);
                    registration.rotation.add(e.rotation);
                    registration.registered += 1;
                    registration.converged += u64::from(r.converged);
                    Some(e)
                }
                _ => None,
            };
            let a = frame.truth.world_from_sensor_first;
            let b = frame.truth.world_from_sensor_last;
            registration.sweep_motion.add((b.x - a.x).hypot(b.y - a.y));
            collisions += frame.truth.collisions.len() as u64;
            observer.frame(&frame, &result, &score, reg_error.as_ref());
            frames += 1;
            previous = Some(frame);
        }
        producer.join().map_err(|_| RunError::SimulatorPanicked)
    })?;

    let per_s = |n: u64, d: Duration| {
        if d.as_secs_f64() > 0.0 {
            n as f64 / d.as_secs_f64()
        } else {
            0.0
        }
    };
    Ok(RunOutcome {
        scenario: scenario.name.clone(),
        seed,
        frames,
        scorer,
        registration,
        collisions,
        timing: Timing {
            sim_scans_per_s: per_s(frames, sim_time),
            detector_frames_per_s: per_s(frames, detect_time),
            wall_s: wall.elapsed().as_secs_f64(),
        },
    })
}
