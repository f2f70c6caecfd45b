//! Degeneracy-aware solving, global alignment, failure detection and recovery, and the
//! registration covariance, on exactly ray-cast geometry.

mod common;

use common::synthetic::{Segment, cast_scan, room_points, street, street_with_buildings};
use detector::align::{
    Candidates, LikelihoodGrid, align, align_candidates, sample_points, sample_points_by_normal,
};
use detector::config::{GlobalAlignmentConfig, InitialGuess, RegistrationConfig};
use detector::register::{ReferenceScan, register_with_prior};
use detector::scan::{Pose2, wrap_angle};
use detector::{Detector, DetectorConfig, Scan};

fn points_of(scan: &Scan) -> Vec<[f64; 2]> {
    scan.returns().iter().map(|r| r.point_in_sensor).collect()
}

/// The current points: the reference seen from `previous_from_current`.
fn moved(points: &[[f64; 2]], previous_from_current: Pose2) -> Vec<[f64; 2]> {
    let current_from_previous = previous_from_current.inverse();
    points
        .iter()
        .map(|p| current_from_previous.transform_point(*p))
        .collect()
}

fn translation_error(a: &Pose2, b: &Pose2) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

#[test]
fn in_a_bare_street_the_unconstrained_forward_motion_keeps_the_prior() {
    // Two parallel facades 8 m apart, 400 m long: no end within the 80 m range.
    let world = street(4.0, -200.0, 200.0);
    let truth = Pose2::new(0.30, 0.0, 0.0);
    let previous = cast_scan(Pose2::new(0.0, 0.3, 0.0), &world, 361, 80.0, 0.0);
    let current = cast_scan(
        Pose2::new(truth.x, 0.3 + truth.y, truth.theta),
        &world,
        361,
        80.0,
        0.03,
    );
    // A prior 0.05 m short along the street, 0.04 m off across it and 1° off.
    let prior = Pose2::new(0.25, 0.04, 1f64.to_radians());
    let config = RegistrationConfig {
        initial_guess: InitialGuess::ConstantVelocity,
        ..RegistrationConfig::default()
    };
    let reference = ReferenceScan::new(&points_of(&previous), &config);
    let registration =
        register_with_prior(&reference, &points_of(&current), prior, 0.3, &config).unwrap();
    let estimate = registration.previous_from_current;
    // Across the street and in rotation the facades decide; along it, the prior.
    assert!(estimate.y.abs() < 2e-3, "{registration:?}");
    assert!(estimate.theta.abs() < 2e-4, "{registration:?}");
    assert!((estimate.x - prior.x).abs() < 0.02, "{registration:?}");
    assert!(registration.degenerate, "{registration:?}");
    let direction = registration.degenerate_direction.unwrap();
    assert!(direction[0].abs() > 0.99, "{direction:?}");
    // The covariance says so: metres along the street, millimetres across.
    let c = registration.covariance;
    assert!(c[0][0] > 100.0 * c[1][1], "{c:?}");
    assert!(c[1][1] < 1e-5, "{c:?}");
}

#[test]
fn with_building_ends_in_view_the_forward_motion_is_found_without_a_prior_or_from_a_poor_one() {
    let world = street_with_buildings(6.0, -100.0, 300.0, 20.0, 4.0);
    let truth = Pose2::new(0.55, 0.0, 0.0);
    let previous = cast_scan(Pose2::new(0.0, 0.5, 0.0), &world, 361, 80.0, 0.0);
    let current = cast_scan(Pose2::new(0.55, 0.5, 0.0), &world, 361, 80.0, 0.03);
    let config = RegistrationConfig::default();
    let reference = ReferenceScan::new(&points_of(&previous), &config);
    for (prior, spread) in [
        (Pose2::IDENTITY, f64::INFINITY),
        (Pose2::new(0.35, 0.05, 0.01), 0.3),
    ] {
        let registration =
            register_with_prior(&reference, &points_of(&current), prior, spread, &config).unwrap();
        let estimate = registration.previous_from_current;
        assert!(
            translation_error(&estimate, &truth) < 0.01,
            "{prior:?}: {registration:?}"
        );
        assert!(registration.converged);
        assert!(!registration.degenerate, "{registration:?}");
    }
}

#[test]
fn branch_and_bound_finds_the_exhaustive_searchs_optimum() {
    let config = GlobalAlignmentConfig {
        rotation_range: 12f64.to_radians(),
        rotation_step: 1.5f64.to_radians(),
        translation_range: 1.0,
        ..GlobalAlignmentConfig::default()
    };
    let reference_points = room_points(0.05);
    let linked = vec![false; reference_points.len()];
    let grid = LikelihoodGrid::new(&reference_points, &linked, &config).unwrap();
    for truth in [
        Pose2::new(0.7, -0.4, 0.15),
        Pose2::new(-0.9, 0.3, -0.1),
        Pose2::new(0.05, 0.02, 0.0),
    ] {
        let samples = sample_points(&moved(&reference_points, truth), &config);
        let found = align(&grid, &samples, Pose2::IDENTITY, &config).unwrap();
        // Every pose of the lattice, scored on the fine grid.
        let mut best = 0;
        for r in -8..=8 {
            for iy in -10..=10 {
                for ix in -10..=10 {
                    let pose = Pose2::new(
                        f64::from(ix) * 0.1,
                        f64::from(iy) * 0.1,
                        f64::from(r) * config.rotation_step,
                    );
                    best = best.max(grid.score(&samples, &pose));
                }
            }
        }
        assert_eq!(found.score, best, "{truth:?}: {found:?}");
        assert_eq!(grid.score(&samples, &found.previous_from_current), best);
        let estimate = found.previous_from_current;
        assert!(translation_error(&estimate, &truth) < 0.15, "{found:?}");
        assert!(wrap_angle(estimate.theta - truth.theta).abs() < 1.6f64.to_radians());
    }
}

#[test]
fn each_further_candidate_is_the_lattices_optimum_away_from_those_before_it() {
    let config = GlobalAlignmentConfig {
        rotation_range: 12f64.to_radians(),
        rotation_step: 1.5f64.to_radians(),
        translation_range: 1.0,
        ..GlobalAlignmentConfig::default()
    };
    let candidates = Candidates {
        count: 4,
        separation: 0.3,
        rotation_separation: 5f64.to_radians(),
        min_score: 0.0,
    };
    let reference_points = room_points(0.05);
    let linked = vec![false; reference_points.len()];
    let grid = LikelihoodGrid::new(&reference_points, &linked, &config).unwrap();
    let truth = Pose2::new(0.4, -0.3, 0.05);
    let samples = sample_points(&moved(&reference_points, truth), &config);
    let found = align_candidates(&grid, &samples, Pose2::IDENTITY, &config, &candidates);
    assert_eq!(found.len(), 4, "{found:?}");
    // The first is the search's optimum.
    assert_eq!(
        found.first().copied(),
        align(&grid, &samples, Pose2::IDENTITY, &config)
    );
    // Every pose of the lattice (cells of 0.1 m, rotation steps of 1.5°), as indices.
    let lattice: Vec<(i32, i32, i32)> = (-8..=8)
        .flat_map(|r| (-10..=10).flat_map(move |iy| (-10..=10).map(move |ix| (ix, iy, r))))
        .collect();
    let pose = |(ix, iy, r): (i32, i32, i32)| {
        Pose2::new(
            f64::from(ix) * 0.1,
            f64::from(iy) * 0.1,
            f64::from(r) * config.rotation_step,
        )
    };
    let index = |p: &Pose2| {
        (
            (p.x / 0.1).round() as i32,
            (p.y / 0.1).round() as i32,
            (p.theta / config.rotation_step).round() as i32,
        )
    };
    // Apart: 3 cells (0.3 m) in translation, or 4 steps (6° ≥ 5°) in rotation.
    let apart = |a: (i32, i32, i32), b: (i32, i32, i32)| {
        f64::from(a.0 - b.0).hypot(f64::from(a.1 - b.1)) >= 3.0 || (a.2 - b.2).abs() >= 4
    };
    for (k, candidate) in found.iter().enumerate() {
        let before: Vec<_> = found[..k]
            .iter()
            .map(|c| index(&c.previous_from_current))
            .collect();
        let mine = index(&candidate.previous_from_current);
        assert!(before.iter().all(|&b| apart(mine, b)), "{k}: {found:?}");
        let best = lattice
            .iter()
            .filter(|&&p| before.iter().all(|&b| apart(p, b)))
            .map(|&p| grid.score(&samples, &pose(p)))
            .max()
            .unwrap();
        assert_eq!(candidate.score, best, "{k}: {found:?}");
        assert_eq!(grid.score(&samples, &candidate.previous_from_current), best);
    }
    // Scores fall, and a floor on the score cuts the list.
    assert!(found.windows(2).all(|w| w[0].score >= w[1].score));
    let floor = Candidates {
        min_score: 1.0,
        ..candidates
    };
    let top = align_candidates(&grid, &samples, Pose2::IDENTITY, &config, &floor);
    assert!(top.iter().all(|c| c.score == found[0].score), "{top:?}");
}

/// Two scans of a street with two square posts along each kerb and a car ahead in the next
/// lane that moves with the ego between the two scans (so it stands still in the sensor
/// frame). The ego moves 1.0 m forward (67.5 km/h at 18.75 Hz).
fn street_with_a_car_ahead_pacing_the_ego() -> (Scan, Scan, Pose2) {
    let truth = Pose2::new(1.0, 0.0, 0.0);
    let mut statics = street(7.0, -200.0, 200.0);
    for x in [3.0, 9.0] {
        statics.extend(common::synthetic::box_segments([x, -6.2], [0.7, 0.7]));
    }
    let scene = |ego_x: f64, stamp: f64| {
        let mut world = statics.clone();
        world.extend(common::synthetic::box_segments(
            [ego_x + 4.0, 1.2],
            [5.0, 2.2],
        ));
        cast_scan(Pose2::new(ego_x, -1.75, 0.0), &world, 361, 80.0, stamp)
    };
    (scene(0.0, 0.0), scene(truth.x, 1.0 / 18.75), truth)
}

#[test]
fn at_start_up_the_motion_most_objects_support_beats_a_car_ahead_with_more_returns() {
    let (first, second, truth) = street_with_a_car_ahead_pacing_the_ego();
    let estimate = |candidates: usize| {
        let mut config = DetectorConfig::default();
        config.registration.global_alignment.candidates = candidates;
        let mut detector = Detector::new(config);
        detector.process(&first);
        let registration = detector.process(&second).registration.unwrap();
        assert!(registration.global_alignment, "{registration:?}");
        registration.previous_from_current
    };
    // The best correlative score alone follows the car (no motion relative to the
    // sensor) ...
    let by_points = estimate(1);
    assert!(by_points.x.abs() < 0.1, "{by_points:?}");
    // ... the best supported of four candidates is the ego's motion.
    let by_objects = estimate(4);
    assert!(
        translation_error(&by_objects, &truth) < 0.02,
        "{by_objects:?}"
    );
}

#[test]
fn without_a_prior_a_large_motion_is_found_and_refined() {
    let reference_points = room_points(0.05);
    let truth = Pose2::new(1.2, -0.9, 0.6);
    let config = RegistrationConfig::default();
    let reference = ReferenceScan::new(&reference_points, &config);
    let current = moved(&reference_points, truth);
    let registration = register_with_prior(
        &reference,
        &current,
        Pose2::IDENTITY,
        f64::INFINITY,
        &config,
    )
    .unwrap();
    let estimate = registration.previous_from_current;
    assert!(registration.global_alignment);
    assert!(registration.converged);
    assert!(
        translation_error(&estimate, &truth) < 5e-3,
        "{registration:?}"
    );
    assert!(wrap_angle(estimate.theta - truth.theta).abs() < 1e-3);
}

#[test]
fn a_wrong_prior_of_3_m_and_90_degrees_is_detected_and_the_motion_re_acquired() {
    let reference_points = room_points(0.05);
    let truth = Pose2::new(0.4, 0.1, 0.05);
    let config = RegistrationConfig::default();
    let reference = ReferenceScan::new(&reference_points, &config);
    let current = moved(&reference_points, truth);
    let wrong = truth.compose(&Pose2::new(3.0, 0.0, std::f64::consts::FRAC_PI_2));
    let registration = register_with_prior(&reference, &current, wrong, 0.2, &config).unwrap();
    let estimate = registration.previous_from_current;
    assert!(
        translation_error(&estimate, &truth) < 5e-3,
        "{registration:?}"
    );
    assert!(registration.converged && registration.global_alignment);

    // Without failure detection the wrong prior is kept (the check can fail).
    let mut unchecked = config.clone();
    unchecked.failure.enabled = false;
    unchecked.global_alignment.enabled = false;
    let reference = ReferenceScan::new(&reference_points, &unchecked);
    let registration = register_with_prior(&reference, &current, wrong, 0.2, &unchecked).unwrap();
    assert!(translation_error(&registration.previous_from_current, &truth) > 1.0);
}

/// A drive through a street with buildings: `count` scans at `step` metres per scan, the
/// odometry of scan `corrupt` (if any) off by 3 m and 90°.
fn street_drive(count: usize, step: f64, corrupt: Option<usize>) -> (Vec<Scan>, Vec<Pose2>) {
    let world = street_with_buildings(6.0, -100.0, 300.0, 20.0, 4.0);
    let mut scans = Vec::new();
    let mut poses = Vec::new();
    for k in 0..count {
        let pose = Pose2::new(step * k as f64, 0.5 + 0.02 * (k as f64 * 0.3).sin(), 0.0);
        let mut scan = cast_scan(pose, &world, 361, 80.0, k as f64 / 37.5);
        if Some(k) == corrupt {
            scan.odometry = Some(pose.compose(&Pose2::new(3.0, 0.0, std::f64::consts::FRAC_PI_2)));
        }
        scans.push(scan);
        poses.push(pose);
    }
    (scans, poses)
}

#[test]
fn the_detector_regains_lock_within_3_scans_after_a_wrong_prior() {
    let (scans, poses) = street_drive(14, 0.37, Some(6));
    let mut config = DetectorConfig::default();
    config.registration.initial_guess = InitialGuess::Odometry;
    let mut detector = Detector::new(config);
    let mut errors = Vec::new();
    for (k, scan) in scans.iter().enumerate() {
        let result = detector.process(scan);
        if k == 0 {
            continue;
        }
        let truth = Pose2::relative(&poses[k - 1], &poses[k]);
        let r = result.registration.unwrap();
        errors.push((k, translation_error(&r.previous_from_current, &truth), r));
    }
    // The wrong prior affects the pairs (5, 6) and (6, 7); lock is back by scan 9.
    for (k, error, r) in &errors {
        if !(6..9).contains(k) {
            assert!(*error < 0.05, "scan {k}: {error} m, {r:?}");
        }
    }
}

#[test]
fn a_constant_velocity_prior_thrown_off_by_a_bad_scan_recovers_within_3_scans() {
    // Scan 6 sees nothing (a blinded sensor): its registration fails and the velocity
    // prior is reset.
    let (mut scans, poses) = street_drive(14, 0.5, None);
    scans[6].ranges.iter_mut().for_each(|r| *r = f32::INFINITY);
    let mut detector = Detector::new(DetectorConfig::default());
    for (k, scan) in scans.iter().enumerate() {
        let result = detector.process(scan);
        if k == 0 || (6..=9).contains(&k) {
            continue;
        }
        let truth = Pose2::relative(&poses[k - 1], &poses[k]);
        let r = result.registration.unwrap();
        assert!(
            translation_error(&r.previous_from_current, &truth) < 0.05,
            "scan {k}: {r:?}"
        );
    }
}

/// An L-shaped junction: a street along +x that turns left into a street along +y, with
/// buildings on both sides (the inner corner block and the outer facades).
fn corner_world() -> Vec<Segment> {
    let seg = |a: [f64; 2], b: [f64; 2]| Segment { a, b };
    let mut world = vec![
        // Outer facades: y = -6 from x = -100 to 46, x = 46 from y = -6 to 150.
        seg([-100.0, -6.0], [46.0, -6.0]),
        seg([46.0, -6.0], [46.0, 150.0]),
        // Inner block corner at (34, 6).
        seg([-100.0, 6.0], [34.0, 6.0]),
        seg([34.0, 6.0], [34.0, 150.0]),
    ];
    // Doors, poles and parked cars along the facades, for structure along the streets.
    for i in 0..30 {
        let x = -60.0 + 5.0 * f64::from(i);
        if x < 30.0 {
            world.extend(common::synthetic::box_segments([x, -5.5], [0.3, 0.3]));
        }
        let y = 10.0 + 5.0 * f64::from(i);
        world.extend(common::synthetic::box_segments([45.2, y], [0.3, 0.3]));
    }
    world
}

#[test]
fn a_90_degree_corner_at_50_km_h_stays_within_a_decimetre() {
    // 50 km/h at 37.5 Hz: 0.37 m per scan. Straight to x = 30, a quarter circle of
    // radius 10 m around (30, 10), then straight up x = 40.
    let speed = 50.0 / 3.6;
    let step = speed / 37.5;
    let radius = 10.0;
    let pose_at = |s: f64| -> Pose2 {
        let straight = 30.0;
        let arc = 0.5 * std::f64::consts::PI * radius;
        if s < straight {
            Pose2::new(s, 0.0, 0.0)
        } else if s < straight + arc {
            let phi = (s - straight) / radius;
            Pose2::new(30.0 + radius * phi.sin(), radius - radius * phi.cos(), phi)
        } else {
            let d = s - straight - arc;
            Pose2::new(40.0, 10.0 + d, std::f64::consts::FRAC_PI_2)
        }
    };
    let world = corner_world();
    let mut detector = Detector::new(DetectorConfig::default());
    let mut worst: (f64, usize) = (0.0, 0);
    let count = 110;
    let start = 20.0;
    let mut previous = pose_at(start);
    for k in 0..count {
        let pose = pose_at(start + step * k as f64);
        let result = detector.process(&{
            let mut scan = cast_scan(pose, &world, 361, 80.0, k as f64 / 37.5);
            scan.odometry = None;
            scan
        });
        if k > 0 {
            let truth = Pose2::relative(&previous, &pose);
            let r = result.registration.unwrap();
            let error = translation_error(&r.previous_from_current, &truth);
            assert!(
                wrap_angle(r.previous_from_current.theta - truth.theta).abs() < 1f64.to_radians(),
                "scan {k}: {r:?}"
            );
            if error > worst.0 {
                worst = (error, k);
            }
        }
        previous = pose;
    }
    assert!(worst.0 < 0.1, "worst {worst:?}");
}

#[test]
fn normal_space_sampling_keeps_the_few_returns_across_the_street() {
    // 300 facade returns (normal across the street) and 3 pole returns (no normal).
    let mut points: Vec<[f64; 2]> = (0..300).map(|i| [0.1 * f64::from(i), 6.0]).collect();
    let mut normals: Vec<Option<[f64; 2]>> = vec![Some([0.0, 1.0]); 300];
    for x in [5.0, 10.0, 15.0] {
        points.push([x, 1.0]);
        normals.push(None);
    }
    let config = GlobalAlignmentConfig {
        max_points: 50,
        ..GlobalAlignmentConfig::default()
    };
    let samples = sample_points_by_normal(&points, &normals, &config);
    assert_eq!(samples.len(), 50);
    for x in [5.0, 10.0, 15.0] {
        assert!(samples.contains(&[x, 1.0]), "pole at {x} dropped");
    }
    // Even subsampling keeps at most one of them.
    let even = sample_points(&points, &config);
    assert!(even.iter().filter(|p| p[1] == 1.0).count() <= 1);
}

/// A street, a car 15 m ahead in the next lane that moves with the ego between the two
/// scans (so it stands still in the sensor frame), and, optionally, square posts along the
/// kerb, which stand still in the world. The ego moves 0.30 m forward.
fn street_with_car_pacing_the_ego(posts: bool) -> (Vec<[f64; 2]>, Vec<[f64; 2]>, Pose2) {
    let truth = Pose2::new(0.30, 0.0, 0.0);
    let mut statics = street(4.0, -200.0, 200.0);
    if posts {
        for x in [5.0, 8.0, 11.0, 14.0, 17.0] {
            statics.extend(common::synthetic::box_segments([x, 2.5], [0.4, 0.4]));
        }
    }
    let scene = |ego_x: f64| {
        let mut world = statics.clone();
        world.extend(common::synthetic::box_segments(
            [ego_x + 15.0, -2.8],
            [4.5, 1.8],
        ));
        cast_scan(Pose2::new(ego_x, 0.3, 0.0), &world, 361, 80.0, 0.0)
    };
    (points_of(&scene(0.0)), points_of(&scene(truth.x)), truth)
}

/// The default registration with the object consensus off (plain ICP and its checks).
fn without_consensus() -> RegistrationConfig {
    RegistrationConfig {
        consensus: detector::config::ConsensusConfig {
            enabled: false,
            ..Default::default()
        },
        ..RegistrationConfig::default()
    }
}

#[test]
fn one_car_pacing_the_ego_in_a_bare_street_is_not_evidence_enough_to_change_the_speed() {
    let (previous, current, _) = street_with_car_pacing_the_ego(false);
    let on = RegistrationConfig::default();
    let off = without_consensus();
    // A trusted prior 5 cm from the car's motion (none relative to the sensor) and 25 cm
    // from the true one: the car is the only thing that constrains the forward motion.
    let prior = Pose2::new(0.05, 0.0, 0.0);
    let estimate = |config: &RegistrationConfig| {
        let reference = ReferenceScan::new(&previous, config);
        register_with_prior(&reference, &current, prior, 0.1, config)
            .unwrap()
            .previous_from_current
    };
    // One object is not evidence enough: the prior's forward motion is kept ...
    let held = estimate(&on);
    assert!((held.x - prior.x).abs() < 0.005, "{held:?}");
    assert!(held.y.abs() < 0.01, "{held:?}");
    // ... where ICP alone follows the car's many returns.
    let pulled = estimate(&off);
    assert!(pulled.x.abs() < 0.01, "{pulled:?}");
}

#[test]
fn posts_along_the_kerb_outvote_a_car_the_prior_followed() {
    let (previous, current, truth) = street_with_car_pacing_the_ego(true);
    let on = RegistrationConfig::default();
    let off = without_consensus();
    // The prior has followed the car (0.05 m instead of 0.30 m per scan).
    let prior = Pose2::new(0.05, 0.0, 0.0);
    let estimate = |config: &RegistrationConfig| {
        let reference = ReferenceScan::new(&previous, config);
        register_with_prior(&reference, &current, prior, 0.1, config).unwrap()
    };
    let voted = estimate(&on);
    assert!(
        translation_error(&voted.previous_from_current, &truth) < 0.02,
        "{voted:?}"
    );
    let pulled = estimate(&off).previous_from_current;
    assert!(pulled.x < truth.x - 0.1, "{pulled:?}");
}

/// The two scans of `tests/data/head-on-cyclist-cycle.txt` (scans 28 and 29 of
/// `scenarios/head-on-cyclist.ron` under the calibrated sensor: the ego drives 0.112 m
/// between them along a bare alley, a cyclist comes head-on) and the constant-velocity
/// guess the detector registered them from.
fn cycling_pair() -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let text = include_str!("data/head-on-cyclist-cycle.txt");
    let mut lines = text.lines();
    let header: Vec<f64> = lines
        .next()
        .unwrap()
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    let scan = |line: &str| {
        let scan = Scan {
            angle_min: header[0],
            angle_increment: header[1],
            range_min: header[2],
            range_max: header[3],
            ranges: line
                .split_whitespace()
                .map(|v| v.parse().unwrap())
                .collect(),
            ..Scan::default()
        };
        assert_eq!(scan.ranges.len(), 361);
        points_of(&scan)
    };
    let previous = scan(lines.next().unwrap());
    let current = scan(lines.next().unwrap());
    (previous, current)
}

#[test]
fn icp_that_steps_back_and_forth_between_two_pairings_has_converged() {
    let (previous, current) = cycling_pair();
    let truth = Pose2::new(0.112, 0.0, 0.0);
    let guess = Pose2::new(0.101, 0.003, -0.0005);
    let cycling = RegistrationConfig {
        cycle_convergence: false,
        ..RegistrationConfig::default()
    };
    let reference = ReferenceScan::new(&previous, &cycling);
    // ICP alone (no failure check), from the guess with a 0.1 m expected error.
    let icp_alone = |config: &RegistrationConfig| {
        let config = RegistrationConfig {
            failure: detector::config::FailureConfig {
                enabled: false,
                ..Default::default()
            },
            ..config.clone()
        };
        detector::register::register_with_hold(&reference, &current, guess, 0.1, None, &config)
            .unwrap()
    };
    // The paper's stopping rule: a nearest-neighbour pairing flips every iteration, the
    // estimate steps ±0.12 mm (just over the 0.1 mm epsilon) to the iteration cap, and the
    // settled estimate counts as a failure to re-acquire.
    let capped = icp_alone(&cycling);
    assert!(!capped.converged, "{capped:?}");
    assert_eq!(capped.iterations, cycling.max_iterations, "{capped:?}");
    // Back where it was two iterations before: converged, at the midpoint, on the truth.
    let config = RegistrationConfig::default();
    assert!(config.cycle_convergence);
    let settled = icp_alone(&config);
    assert!(settled.converged, "{settled:?}");
    assert!(settled.iterations < config.max_iterations, "{settled:?}");
    let moved = translation_error(
        &settled.previous_from_current,
        &capped.previous_from_current,
    );
    assert!(moved < 2e-4, "{settled:?} against {capped:?}");
    assert!(
        translation_error(&settled.previous_from_current, &truth) < 0.02,
        "{settled:?}"
    );
    // With failure detection (the default), the capped registration is re-acquired by
    // the global alignment (in the detector's run, a 1.4 m jump along the alley); the
    // converged one is kept.
    let reacquired = register_with_prior(&reference, &current, guess, 0.1, &cycling).unwrap();
    assert!(reacquired.global_alignment, "{reacquired:?}");
    let default = register_with_prior(&reference, &current, guess, 0.1, &config).unwrap();
    assert!(
        default.converged && !default.global_alignment,
        "{default:?}"
    );
    assert!(
        translation_error(&default.previous_from_current, &truth) < 0.02,
        "{default:?}"
    );
}
