//! Simulator throughput on the reference city, one thread: raw static ray casting (the
//! nominal beams against buildings and furniture only) against the full simulator (per-beam
//! timing, every agent moving, noise, mixed pixels, labels, physics), then the peak memory of
//! a long run. Run with `cargo bench -p urbanscan-sim`.
//!
//! Targets: full simulator at least 5,000 scans/s and at least half the raw casting rate;
//! peak resident memory below 200 MB over 3600 s of scans.

use std::hint::black_box;
use std::time::Instant;

use scenegen::reference::reference_city;
use sim::sensor::NoiseModel;
use sim::{SimOptions, Simulator};

/// Peak resident set size of this process, kB (`VmHWM`), if the system tells.
fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn main() {
    let mut scenario = reference_city(1);
    // `URBANSCAN_BENCH_LMS` measures the `Lms` noise model (default parameters) instead of
    // the default `Gaussian` one.
    if std::env::var_os("URBANSCAN_BENCH_LMS").is_some() {
        scenario.sensor.noise_model = NoiseModel::Lms;
    }
    println!(
        "reference city: {} buildings, {} agents, {} parked, {} furniture; {:?} noise",
        scenario.world.buildings.len(),
        scenario.agents.len(),
        scenario.world.parked.len(),
        scenario.world.furniture.len(),
        scenario.sensor.noise_model
    );
    let build = Instant::now();
    let simulator = match Simulator::new(&scenario, &SimOptions::default()) {
        Ok(simulator) => simulator,
        Err(e) => {
            eprintln!("reference city does not simulate: {e}");
            std::process::exit(1);
        }
    };
    println!(
        "build: {:.1} ms; {} beams at {} Hz; {} static leaves",
        build.elapsed().as_secs_f64() * 1e3,
        simulator.beam_count(),
        simulator.scan_rate_hz(),
        simulator.scene().statics.primitive_count()
    );

    // Sensor poses along the ego's own route, as the full simulator sees them.
    // `URBANSCAN_BENCH_SCANS` shortens or lengthens the runs (default 20,000 scans).
    let scans: u64 = std::env::var("URBANSCAN_BENCH_SCANS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20_000);
    let rate = simulator.scan_rate_hz();
    let poses: Vec<_> = (0..scans)
        .map(|k| simulator.scene().world_from_sensor(k as f64 / rate))
        .collect();
    let mut out = Vec::new();
    let start = Instant::now();
    let mut returns = 0usize;
    for pose in &poses {
        simulator.raycast_static(*pose, &mut out);
        returns += out.iter().filter(|r| r.is_finite()).count();
    }
    let raw = scans as f64 / start.elapsed().as_secs_f64();
    black_box(returns);
    println!(
        "raw static ray casting: {raw:.0} scans/s ({:.2} M rays/s)",
        raw * simulator.beam_count() as f64 / 1e6
    );

    // The physics alone (rapier contacts), stepped through the same span, at the
    // scenario's rate or at `URBANSCAN_BENCH_PHYSICS_HZ`.
    let duration = scans as f64 / rate;
    let physics_hz = std::env::var("URBANSCAN_BENCH_PHYSICS_HZ")
        .ok()
        .and_then(|s| s.parse().ok())
        .filter(|hz: &f64| hz.is_finite() && *hz > 0.0)
        .unwrap_or(simulator.scenario().physics.rate_hz);
    let mut physics = sim::world::Physics::new(simulator.scenario(), simulator.scene(), physics_hz);
    let mut contacts = Vec::new();
    let start = Instant::now();
    physics.advance_to(simulator.scene(), duration, &mut contacts);
    let physics_seconds = start.elapsed().as_secs_f64();
    println!(
        "physics alone: {:.1} µs per scan ({} steps, {} contacts started)",
        physics_seconds / scans as f64 * 1e6,
        (duration * physics_hz) as u64,
        contacts.len()
    );
    if std::env::var_os("URBANSCAN_BENCH_PHYSICS_ONLY").is_some() {
        println!(
            "peak RSS {} MB",
            peak_rss_kb().map_or("unknown".to_string(), |kb| format!(
                "{:.1}",
                kb as f64 / 1024.0
            ))
        );
        return;
    }

    let mut full = match Simulator::new(
        &scenario,
        &SimOptions {
            seed: None,
            duration: Some(duration),
        },
    ) {
        Ok(simulator) => simulator,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let start = Instant::now();
    let (mut frames, mut labelled, mut collisions) = (0u64, 0usize, 0usize);
    for frame in full.by_ref() {
        frames += 1;
        labelled += frame.truth.beams.moving.iter().filter(|m| **m).count();
        collisions += frame.truth.collisions.len();
    }
    let full_rate = frames as f64 / start.elapsed().as_secs_f64();
    println!(
        "full simulator: {full_rate:.0} scans/s ({:.0} % of raw); {labelled} moving returns, {collisions} collisions in {frames} scans",
        100.0 * full_rate / raw
    );
    println!(
        "targets: >= 5000 scans/s {}; >= half of raw {}",
        if full_rate >= 5000.0 { "met" } else { "MISSED" },
        if full_rate >= 0.5 * raw {
            "met"
        } else {
            "MISSED"
        }
    );

    if std::env::var_os("URBANSCAN_BENCH_SKIP_HOUR").is_some() {
        return;
    }
    let hour = match Simulator::new(
        &scenario,
        &SimOptions {
            seed: None,
            duration: Some(3600.0),
        },
    ) {
        Ok(simulator) => simulator,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1);
        }
    };
    let start = Instant::now();
    let frames = hour.count();
    println!(
        "3600 s: {frames} scans in {:.1} s; peak RSS {} MB (target < 200 MB)",
        start.elapsed().as_secs_f64(),
        peak_rss_kb().map_or("unknown".to_string(), |kb| format!(
            "{:.1}",
            kb as f64 / 1024.0
        ))
    );
}
