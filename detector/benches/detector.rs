//! Throughput on one core: frames/s of the whole detector (361 beams, m = 4) on synthetic
//! urban scans (a street lined with buildings, a driving sensor, a few moving boxes), and
//! ICP pairs/s.
//!
//! ```text
//! cargo bench -p urbanscan-detector --bench detector
//! ```

#[path = "../tests/common/synthetic.rs"]
mod synthetic;

use std::hint::black_box;
use std::time::Instant;

use detector::config::{IcpMethod, InitialGuess, RegistrationConfig};
use detector::register::{ReferenceScan, register, register_with_prior};
use detector::result::PointRef;
use detector::segment::euclidean_clusters;
use detector::track::{Observation, Tracker, Visibility};
use detector::{Detector, DetectorConfig, Pose2, Scan};
use synthetic::{box_segments, cast_scan, street_with_buildings};

const BEAMS: usize = 361;
const SCAN_RATE: f64 = 37.5;

/// `count` scans of a sensor driving at 10 m/s down a street with four moving boxes.
fn urban_scans(count: usize) -> Vec<Scan> {
    let dt = 1.0 / SCAN_RATE;
    let buildings = street_with_buildings(7.0, -20.0, 120.0, 12.0, 3.0);
    (0..count)
        .map(|k| {
            let t = k as f64 * dt;
            let pose = Pose2::new(10.0 * t, 0.3 * (0.5 * t).sin(), 0.02 * (0.3 * t).sin());
            let mut world = buildings.clone();
            // Oncoming car, car ahead, crossing pedestrian, parked-then-moving van.
            world.extend(box_segments([60.0 - 12.0 * t, 2.0], [4.2, 1.8]));
            world.extend(box_segments([15.0 + 8.0 * t, -3.5], [4.5, 1.9]));
            world.extend(box_segments([25.0, -5.0 + 1.4 * (t % 7.0)], [0.5, 0.5]));
            world.extend(box_segments([40.0 + 2.0 * t, 4.0], [6.0, 2.2]));
            let mut scan = cast_scan(pose, &world, BEAMS, 80.0, t);
            scan.time_increment = dt / 2.0 / (BEAMS - 1) as f64;
            scan
        })
        .collect()
}

/// CPU time of this thread, seconds (`/proc/thread-self/schedstat`; falls back to 0):
/// less sensitive than wall time to other processes sharing the cores.
fn thread_cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|text| {
            text.split_whitespace()
                .next()
                .and_then(|ns| ns.parse::<f64>().ok())
        })
        .map_or(0.0, |ns| ns * 1e-9)
}

fn frames_per_second(name: &str, scans: &[Scan], config: DetectorConfig, repeats: usize) {
    let mut clusters = 0usize;
    let mut dynamic = 0usize;
    let mut dynamic_deterministic = 0usize;
    let start = Instant::now();
    let cpu_start = thread_cpu_seconds();
    for _ in 0..repeats {
        let mut detector = Detector::new(config.clone());
        for scan in scans {
            let result = detector.process(black_box(scan));
            clusters += result.clusters.len();
            dynamic += result
                .clusters
                .iter()
                .filter(|c| c.label == detector::Label::Dynamic)
                .count();
            dynamic_deterministic += result
                .clusters
                .iter()
                .filter(|c| c.label_deterministic == detector::Label::Dynamic)
                .count();
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    let cpu = thread_cpu_seconds() - cpu_start;
    let frames = (scans.len() * repeats) as f64;
    println!(
        "{name:<44} {:>7.0} frames/s wall, {:>7.0} frames/s CPU ({:.3} ms CPU/frame, {:.1} clusters/frame, dynamic/frame {:.2} probabilistic, {:.2} deterministic)",
        frames / elapsed,
        frames / cpu,
        1e3 * cpu / frames,
        clusters as f64 / frames,
        dynamic as f64 / frames,
        dynamic_deterministic as f64 / frames
    );
}

fn main() {
    if std::env::var_os("TRACKER_ONLY").is_some() {
        let mut no_shape = detector::config::TrackingConfig::default();
        no_shape.shape.enabled = false;
        tracker_updates("defaults", detector::config::TrackingConfig::default());
        tracker_updates("centroid only", no_shape);
        shape_costs();
        return;
    }
    let scans = urban_scans(300);
    let points: Vec<Vec<[f64; 2]>> = scans
        .iter()
        .map(|s| s.returns().iter().map(|r| r.point_in_sensor).collect())
        .collect();
    println!(
        "{} synthetic scans, {} beams, {:.0} valid returns/scan",
        scans.len(),
        BEAMS,
        points.iter().map(Vec::len).sum::<usize>() as f64 / points.len() as f64
    );

    frames_per_second(
        "detector, defaults (m = 4, p = 4, occlusion)",
        &scans,
        DetectorConfig::default(),
        3,
    );
    frames_per_second("detector, paper preset", &scans, DetectorConfig::paper(), 3);
    let mut no_prior = DetectorConfig::default();
    no_prior.registration.initial_guess = InitialGuess::Identity;
    frames_per_second("detector, no prior (global alignment)", &scans, no_prior, 3);
    let mut no_occlusion = DetectorConfig::default();
    no_occlusion.occlusion.enabled = false;
    frames_per_second("detector, no occlusion checking", &scans, no_occlusion, 3);
    let mut point_to_point = DetectorConfig::default();
    point_to_point.registration.method = IcpMethod::PointToPoint;
    frames_per_second("detector, point-to-point ICP", &scans, point_to_point, 3);
    let mut two_scan = DetectorConfig::default();
    two_scan.integration.buffer_size = 1;
    two_scan.integration.separation = 1;
    frames_per_second(
        "detector, two-scan scheme (m = 1, p = 1)",
        &scans,
        two_scan,
        3,
    );

    // ICP alone: consecutive pairs with a constant-velocity guess.
    for method in [IcpMethod::PointToLine, IcpMethod::PointToPoint] {
        let config = RegistrationConfig {
            method,
            initial_guess: InitialGuess::ConstantVelocity,
            ..RegistrationConfig::default()
        };
        let references: Vec<ReferenceScan> = points
            .iter()
            .map(|p| ReferenceScan::new(p, &config))
            .collect();
        let mut iterations = 0u64;
        let start = Instant::now();
        let mut guess = Pose2::IDENTITY;
        for k in 1..points.len() {
            if let Some(r) = register(&references[k - 1], black_box(&points[k]), guess, &config) {
                guess = r.previous_from_current;
                iterations += u64::from(r.iterations);
            }
        }
        let elapsed = start.elapsed().as_secs_f64();
        let pairs = (points.len() - 1) as f64;
        println!(
            "ICP {method:?}{:<28} {:>8.0} pairs/s   ({:.3} ms/pair, {:.1} iterations/pair)",
            "",
            pairs / elapsed,
            1e3 * elapsed / pairs,
            iterations as f64 / pairs
        );
    }

    // Registration without a prior: global alignment (branch and bound) and ICP every
    // pair, reference preparation (normals, k-d tree, likelihood grid) included.
    {
        let config = RegistrationConfig {
            initial_guess: InitialGuess::Identity,
            ..RegistrationConfig::default()
        };
        let start = Instant::now();
        let mut reference = ReferenceScan::new(&points[0], &config);
        let mut converged = 0usize;
        for current in points.iter().skip(1) {
            if let Some(r) = register_with_prior(
                &reference,
                black_box(current),
                Pose2::IDENTITY,
                f64::INFINITY,
                &config,
            ) {
                converged += usize::from(r.converged);
            }
            reference = ReferenceScan::new(current, &config);
        }
        let elapsed = start.elapsed().as_secs_f64();
        let pairs = (points.len() - 1) as f64;
        println!(
            "registration without prior (global + ICP){:<4} {:>8.0} pairs/s   ({:.3} ms/pair, {converged} converged)",
            "",
            pairs / elapsed,
            1e3 * elapsed / pairs,
        );
    }

    let mut no_shape = detector::config::TrackingConfig::default();
    no_shape.shape.enabled = false;
    let mut small = detector::config::TrackingConfig::default();
    small.shape.max_points = 8;
    small.shape.normal_points = 24;
    for (name, config) in [
        ("defaults", detector::config::TrackingConfig::default()),
        ("centroid only", no_shape),
        ("8 points, 24 for normals", small),
    ] {
        tracker_updates(name, config);
    }

    // Clustering a merged window of 4 scans.
    let mut merged = Vec::new();
    let mut keys = Vec::new();
    for (age, p) in points.iter().take(4).enumerate() {
        for (beam, point) in p.iter().enumerate() {
            merged.push(*point);
            keys.push(PointRef {
                age: age as u16,
                beam: beam as u32,
            });
        }
    }
    let repeats = 300;
    let start = Instant::now();
    let mut count = 0;
    for _ in 0..repeats {
        count += euclidean_clusters(black_box(&merged), &keys, 0.3).len();
    }
    let elapsed = start.elapsed().as_secs_f64();
    println!(
        "clustering {} merged points{:<22} {:>8.0} windows/s ({:.3} ms, {} clusters)",
        merged.len(),
        "",
        repeats as f64 / elapsed,
        1e3 * elapsed / repeats as f64,
        count / repeats
    );
}

/// A cluster of the tracker benchmark: points, mean, covariance (world frame).
type BenchCluster = (Vec<[f64; 2]>, [f64; 2], [[f64; 2]; 2]);

/// The tracker alone: 50 tracks × 50 observations per frame (25 walkers of 9 points, 25
/// cars of 64 points, on a grid 4 m apart, all moving), µs per update.
fn tracker_updates(name: &str, config: detector::config::TrackingConfig) {
    let frames = 400usize;
    let dt = 1.0 / SCAN_RATE;
    let clusters: Vec<Vec<BenchCluster>> = (0..frames)
        .map(|k| {
            let t = k as f64 * dt;
            (0..50usize)
                .map(|i| {
                    let (row, col) = ((i / 10) as f64, (i % 10) as f64);
                    let centre = [-30.0 + 6.0 * col + 1.2 * t, 5.0 + 6.0 * row];
                    let points: Vec<[f64; 2]> = if i % 2 == 0 {
                        (0..9)
                            .map(|j| {
                                let a = -std::f64::consts::FRAC_PI_2 + (j as f64 - 4.0) * 0.3;
                                [centre[0] + 0.25 * a.cos(), centre[1] + 0.25 * a.sin()]
                            })
                            .collect()
                    } else {
                        let mut p: Vec<[f64; 2]> = (0..=45)
                            .map(|j| [centre[0] - 2.25 + 0.1 * j as f64, centre[1] - 0.9])
                            .collect();
                        p.extend(
                            (1..=18).map(|j| [centre[0] - 2.25, centre[1] - 0.9 + 0.1 * j as f64]),
                        );
                        p
                    };
                    let n = points.len() as f64;
                    let mean = points
                        .iter()
                        .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
                    let mut cov = [[1e-4, 0.0], [0.0, 1e-4]];
                    for p in &points {
                        let d = [p[0] - mean[0], p[1] - mean[1]];
                        cov[0][0] += d[0] * d[0] / n;
                        cov[0][1] += d[0] * d[1] / n;
                        cov[1][0] += d[0] * d[1] / n;
                        cov[1][1] += d[1] * d[1] / n;
                    }
                    (points, mean, cov)
                })
                .collect()
        })
        .collect();
    let visible = |_: [f64; 2]| Visibility::Visible;
    // The fastest of five runs (the machine is shared).
    let mut best = f64::INFINITY;
    let mut tracks = 0;
    let mut moving = 0usize;
    for _ in 0..5 {
        let mut tracker = Tracker::new(config.clone());
        moving = 0;
        let cpu_start = thread_cpu_seconds();
        for (k, frame) in clusters.iter().enumerate() {
            let observations: Vec<Observation> = frame
                .iter()
                .map(|(points, mean, cov)| Observation {
                    mean_in_world: *mean,
                    cov_in_world: *cov,
                    points_in_world: points,
                    size: points.len(),
                })
                .collect();
            let reports = tracker.update(k as f64 * dt, black_box(&observations), &visible);
            moving += reports.iter().flatten().filter(|r| r.moving).count();
        }
        best = best.min(thread_cpu_seconds() - cpu_start);
        tracks = tracker.tracks().len();
    }
    let elapsed = best;
    println!(
        "tracker, 50 tracks x 50 observations, {name:<24} {:>8.1} µs/update (CPU) ({} tracks, {:.1} moving/frame)",
        1e6 * elapsed / frames as f64,
        tracks,
        moving as f64 / frames as f64
    );
}

/// Cost of one template and one alignment for a car-sized cluster (64 points).
fn shape_costs() {
    use detector::shape::{ShapeTemplate, align_translation};
    let config = detector::config::ShapeConfig::default();
    let car = |x: f64| {
        let mut p: Vec<[f64; 2]> = (0..=45).map(|j| [x - 2.25 + 0.1 * j as f64, 5.0]).collect();
        p.extend((1..=18).map(|j| [x - 2.25, 5.0 + 0.1 * j as f64]));
        p
    };
    let (a, b) = (car(0.0), car(0.05));
    let repeats = 2000;
    let start = Instant::now();
    let mut n = 0;
    for _ in 0..repeats {
        n += ShapeTemplate::new(black_box(&a), &config).len();
    }
    let template_us = 1e6 * start.elapsed().as_secs_f64() / f64::from(repeats);
    let template = ShapeTemplate::new(&a, &config);
    let start = Instant::now();
    for _ in 0..repeats {
        n += align_translation(
            &template,
            black_box(&b),
            nalgebra::Vector2::new(0.04, 0.0),
            &config,
        )
        .map_or(0, |al| al.correspondences);
    }
    let align_us = 1e6 * start.elapsed().as_secs_f64() / f64::from(repeats);
    println!("shape, 64-point car: template {template_us:.2} µs, alignment {align_us:.2} µs ({n})");
}
