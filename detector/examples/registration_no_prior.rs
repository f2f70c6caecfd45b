//! Registration without a prior (global alignment and ICP every pair) on synthetic urban
//! scans of 361 beams: pairs/s, reference preparation included.
//!
//! ```text
//! cargo run --release -p urbanscan-detector --example registration_no_prior
//! ```

#[path = "../tests/common/synthetic.rs"]
mod synthetic;

use std::time::Instant;

use detector::Pose2;
use detector::config::{InitialGuess, RegistrationConfig};
use detector::register::{ReferenceScan, register_with_prior};
use synthetic::{box_segments, cast_scan, street_with_buildings};

fn main() {
    let buildings = street_with_buildings(7.0, -20.0, 120.0, 12.0, 3.0);
    let points: Vec<Vec<[f64; 2]>> = (0..300)
        .map(|k| {
            let t = k as f64 / 37.5;
            let pose = Pose2::new(10.0 * t, 0.3 * (0.5 * t).sin(), 0.02 * (0.3 * t).sin());
            let mut world = buildings.clone();
            world.extend(box_segments([60.0 - 12.0 * t, 2.0], [4.2, 1.8]));
            let scan = cast_scan(pose, &world, 361, 80.0, t);
            scan.returns().iter().map(|r| r.point_in_sensor).collect()
        })
        .collect();
    let config = RegistrationConfig {
        initial_guess: InitialGuess::Identity,
        ..RegistrationConfig::default()
    };
    for _ in 0..3 {
        let start = Instant::now();
        let mut reference = ReferenceScan::new(&points[0], &config);
        let (mut converged, mut iterations) = (0usize, 0u64);
        for current in points.iter().skip(1) {
            if let Some(r) =
                register_with_prior(&reference, current, Pose2::IDENTITY, f64::INFINITY, &config)
            {
                converged += usize::from(r.converged);
                iterations += u64::from(r.iterations);
            }
            reference = ReferenceScan::new(current, &config);
        }
        let pairs = (points.len() - 1) as f64;
        let elapsed = start.elapsed().as_secs_f64();
        println!(
            "{:.0} pairs/s ({:.3} ms/pair), {converged} converged, {:.1} iterations/pair",
            pairs / elapsed,
            1e3 * elapsed / pairs,
            iterations as f64 / pairs
        );
    }
}
