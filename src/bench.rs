//! `urbanscan bench`: throughput on the user's machine, one thread per measurement, on the
//! reference city (`sim::reference::reference_city`: ≥ 400 buildings, ≥ 200 moving agents,
//! 361 beams, per-beam timing on).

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
    /// Scans per measurement.
    pub scans: usize,
    /// Beams per scan.
    pub beams: usize,
}

fn rate(n: usize, t: Instant) -> f64 {
    let s = t.elapsed().as_secs_f64();
    if s > 0.0 { n as f64 / s } else { 0.0 }
}

/// Runs the four measurements with `scans` scans each.
pub fn bench(scans: usize) -> Result<BenchFigures, RunError> {
    let scenario = sim::reference::reference_city(1);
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

    Ok(BenchFigures {
        raycast_scans_per_s: raycast_rate,
        sim_scans_per_s: sim_rate,
        detector_frames_per_s: detector_rate,
        loop_scans_per_s: loop_rate,
        scans,
        beams,
    })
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
    let scenario = sim::reference::reference_city(1);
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
