//! `urbanscan bench`: throughput on the user's machine, one thread per measurement, on the
//! reference city (`scenegen::reference::reference_city`: ≥ 400 buildings, ≥ 200 moving agents,
//! 361 beams, per-beam timing on), and `urbanscan simulate` end to end on a generated
//! 9×9 city (`generate --seed 1 --blocks 9x9 --traffic medium`: 284 IDM and social-force
//! agents), beside the simulator alone on that city.

use std::time::Instant;

use detector::{Detector, DetectorConfig};
use serde::Serialize;
use sim::{Frame, SimOptions, Simulator};

use crate::convert;
use crate::run::{RunError, scorer_for};
use crate::score::ScoringConfig;

/// The figures of one bench run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BenchFigures {
    /// Nominal beams cast against the static scene only, scans per second.
    pub raycast_scans_per_s: f64,
    /// The full simulator (moving agents, per-beam timing, noise, labels), scans per second.
    pub sim_scans_per_s: f64,
    /// The detector alone (m = 4), frames per second.
    pub detector_frames_per_s: f64,
    /// Simulate, detect and score on one thread, scans per second.
    pub loop_scans_per_s: f64,
    /// The full simulator alone on the generated 9×9 city, scans per second (its 600 s,
    /// whatever `scans`).
    pub city_sim_scans_per_s: f64,
    /// `urbanscan simulate` on the generated 9×9 city, Parquet and manifest written
    /// (to the system's temporary directory, removed after), scans per second.
    pub simulate_scans_per_s: f64,
    /// Scans per measurement.
    pub scans: usize,
    /// Beams per scan.
    pub beams: usize,
}

fn rate(n: usize, t: Instant) -> f64 {
    let s = t.elapsed().as_secs_f64();
    if s > 0.0 { n as f64 / s } else { 0.0 }
}

/// Why a bench run failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// A run failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The simulator could not start.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    /// The city could not be generated (a bug: its options are fixed).
    #[error(transparent)]
    Generate(#[from] scenegen::generate::GenerateError),
    /// `simulate` failed (writing to the temporary directory).
    #[error(transparent)]
    Simulate(#[from] crate::simulate::SimulateError),
}

/// Runs the reference-city measurements with `scans` scans each, then the city ones.
pub fn bench(scans: usize) -> Result<BenchFigures, BenchError> {
    let scenario = scenegen::reference::reference_city(1);
    let options = SimOptions::default();

    // Full simulator.
    let mut simulator = Simulator::new(&scenario, &options)?;
    let beams = simulator.sensor().beam_count();
    let t = Instant::now();
    let frames: Vec<Frame> = simulator.by_ref().take(scans).collect();
    let sim_rate = rate(frames.len(), t);

    // Raw ray casting against the static scene, from the same sensor poses.
    let mut out = Vec::with_capacity(beams);
    let t = Instant::now();
    for f in &frames {
        simulator.raycast_static(f.truth.world_from_sensor_first, &mut out);
        std::hint::black_box(&out);
    }
    let raycast_rate = rate(frames.len(), t);

    // Detector alone.
    let config = DetectorConfig::default();
    let scans_in: Vec<detector::Scan> = frames
        .iter()
        .map(|f| convert::detector_scan(&f.scan))
        .collect();
    let mut det = Detector::new(config.clone());
    let t = Instant::now();
    for s in &scans_in {
        std::hint::black_box(det.process(s));
    }
    let detector_rate = rate(scans_in.len(), t);
    drop(frames);

    // The whole loop on one thread.
    let mut simulator = Simulator::new(&scenario, &options)?;
    let mut det = Detector::new(config.clone());
    let mut scorer = scorer_for(&config, &ScoringConfig::default());
    let t = Instant::now();
    let mut n = 0;
    while n < scans {
        let Some(frame) = simulator.next_frame() else {
            break;
        };
        let result = det.process(&convert::detector_scan(&frame.scan));
        std::hint::black_box(scorer.score_frame(&frame.truth, &result));
        n += 1;
    }
    let loop_rate = rate(n, t);

    let (city_sim_rate, simulate_rate) = city()?;

    Ok(BenchFigures {
        raycast_scans_per_s: raycast_rate,
        sim_scans_per_s: sim_rate,
        detector_frames_per_s: detector_rate,
        loop_scans_per_s: loop_rate,
        city_sim_scans_per_s: city_sim_rate,
        simulate_scans_per_s: simulate_rate,
        scans,
        beams,
    })
}

/// The simulated duration of the city measurements, seconds: issue 20's `simulate city.ron
/// --duration 600` (22,500 scans at 37.5 Hz), long enough that starting the simulator and
/// closing the files weigh little.
const CITY_DURATION: f64 = 600.0;

/// The simulator alone and `simulate` end to end on the generated 9×9 city, scans per
/// second.
fn city() -> Result<(f64, f64), BenchError> {
    let city = scenegen::generate::generate(&scenegen::generate::CityOptions {
        seed: 1,
        blocks: (9, 9),
        traffic: scenegen::Traffic::Medium,
    })?;
    let text = scenegen::to_ron(&city);
    let options = SimOptions {
        seed: None,
        duration: Some(CITY_DURATION),
    };

    let mut simulator = Simulator::new(&city, &options)?;
    let t = Instant::now();
    let n = simulator.by_ref().map(std::hint::black_box).count();
    let sim_rate = rate(n, t);

    let out = std::env::temp_dir().join(format!("urbanscan-bench-{}", std::process::id()));
    let t = Instant::now();
    let written = crate::simulate::simulate_to_dir(&city, &text, &options, &out, |_, _| {});
    let elapsed = t.elapsed().as_secs_f64();
    // Best effort: the figures stand even if the temporary directory stays behind.
    let _ = std::fs::remove_dir_all(&out);
    let (_, manifest) = written?;
    let simulate_rate = if elapsed > 0.0 {
        manifest.frames as f64 / elapsed
    } else {
        0.0
    };
    Ok((sim_rate, simulate_rate))
}

/// The figures of the ten-minute drive: the whole reference city's 600 s run through the
/// streaming pipeline (simulator and detector on their own threads), scored.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DriveFigures {
    /// Scans simulated, detected and scored.
    pub scans: u64,
    /// Wall time of the whole run, seconds.
    pub wall_s: f64,
    /// Scans per second of wall time.
    pub loop_scans_per_s: f64,
}

/// Runs the reference city's whole drive (600 s at 37.5 Hz: 22,500 scans) as
/// `urbanscan run` would, and times it.
pub fn drive() -> Result<DriveFigures, RunError> {
    let scenario = scenegen::reference::reference_city(1);
    let start = Instant::now();
    let outcome = crate::run::run(
        &scenario,
        &crate::run::RunOptions::default(),
        &mut crate::run::NoObserver,
    )?;
    let wall_s = start.elapsed().as_secs_f64();
    Ok(DriveFigures {
        scans: outcome.frames,
        wall_s,
        loop_scans_per_s: if wall_s > 0.0 {
            outcome.frames as f64 / wall_s
        } else {
            0.0
        },
    })
}
