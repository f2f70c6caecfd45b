//! The whole detector on synthetic scenes with known motion.

mod common;

use common::synthetic::{Segment, box_segments, cast_scan, street_with_buildings};
use detector::{Cluster, Detector, DetectorConfig, FrameResult, Label, Pose2, Scan};

/// The cluster whose mean is nearest to `point` (current sensor frame).
fn nearest_cluster(result: &FrameResult, point: [f64; 2]) -> &Cluster {
    result
        .clusters
        .iter()
        .min_by(|a, b| {
            let da = (a.mean[0] - point[0]).hypot(a.mean[1] - point[1]);
            let db = (b.mean[0] - point[0]).hypot(b.mean[1] - point[1]);
            da.total_cmp(&db)
        })
        .unwrap()
}

fn world_with_box(corner: [f64; 2]) -> Vec<Segment> {
    let mut world = street_with_buildings(6.0, -10.0, 40.0, 8.0, 2.0);
    world.extend(box_segments(corner, [1.0, 1.0]));
    world
}

#[test]
fn two_scans_static_walls_and_a_box_moved_by_one_metre() {
    let mut config = DetectorConfig::paper();
    config.integration.buffer_size = 1;
    config.integration.separation = 1;
    let mut detector = Detector::new(config);
    // The box straight ahead, moving away along the line of sight.
    let first = cast_scan(
        Pose2::IDENTITY,
        &world_with_box([10.0, -0.5]),
        361,
        80.0,
        0.0,
    );
    let second = cast_scan(
        Pose2::IDENTITY,
        &world_with_box([11.0, -0.5]),
        361,
        80.0,
        0.1,
    );
    let before = detector.process(&first);
    assert!(before.registration.is_none());
    assert!(
        before
            .clusters
            .iter()
            .all(|c| c.label == Label::Unknown && c.nis.is_none())
    );
    let after = detector.process(&second);
    let registration = after.registration.unwrap();
    assert!(registration.converged);
    assert!(
        registration.previous_from_current.translation_norm() < 0.01,
        "{registration:?}"
    );

    let moved_box = nearest_cluster(&after, [11.0, 0.0]);
    assert!(moved_box.points.iter().all(|p| p.age == 0));
    assert_eq!(moved_box.label, Label::Dynamic, "{moved_box:?}");
    assert_eq!(moved_box.label_deterministic, Label::Dynamic);
    assert!(
        (moved_box.displacement.unwrap() - 1.0).abs() < 0.25,
        "{moved_box:?}"
    );
    assert!(moved_box.nis.unwrap() > detector::gate::nis_threshold(0.99));
    let walls: Vec<&Cluster> = after
        .clusters
        .iter()
        .filter(|c| (c.mean[0] - 11.0).hypot(c.mean[1]) > 2.0 && c.points.len() >= 3)
        .collect();
    assert!(!walls.is_empty());
    for wall in walls {
        assert_eq!(wall.label, Label::Static, "{wall:?}");
    }
    // Associations index the clusters that carry scores.
    for association in &after.associations {
        assert!(after.clusters[association.current].nis.is_some());
    }
}

/// A sensor driving along a street at 0.25 m per scan and an oncoming box at 0.25 m per
/// scan (world frame); `count` scans.
fn driving_sequence(count: usize) -> (Vec<Scan>, Vec<Pose2>, Vec<[f64; 2]>) {
    let mut scans = Vec::new();
    let mut poses = Vec::new();
    let mut box_centres = Vec::new();
    for k in 0..count {
        let pose = Pose2::new(0.25 * k as f64, 0.0, 0.0);
        let corner = [20.0 - 0.25 * k as f64, 1.5];
        scans.push(cast_scan(
            pose,
            &world_with_box(corner),
            361,
            80.0,
            0.027 * k as f64,
        ));
        poses.push(pose);
        box_centres.push([corner[0] + 0.5, corner[1] + 0.5]);
    }
    (scans, poses, box_centres)
}

#[test]
fn a_moving_sensor_with_m_4_sees_the_oncoming_box_as_dynamic_and_the_walls_as_static() {
    let (scans, poses, box_centres) = driving_sequence(12);
    let config = DetectorConfig::paper();
    let (m, p) = (
        config.integration.buffer_size,
        config.integration.separation,
    );
    let mut detector = Detector::new(config);
    let results: Vec<FrameResult> = scans.iter().map(|s| detector.process(s)).collect();
    for (k, result) in results.iter().enumerate().skip(1) {
        let truth = Pose2::relative(&poses[k - 1], &poses[k]);
        let estimate = result.registration.unwrap().previous_from_current;
        assert!(
            (estimate.x - truth.x).abs() < 0.02 && estimate.y.abs() < 0.02,
            "frame {k}: {estimate:?}"
        );
        assert!(estimate.theta.abs() < 0.002);
        if k < p {
            assert!(result.associations.is_empty());
        }
    }
    let last = results.last().unwrap();
    let k = results.len() - 1;
    let box_in_sensor = poses[k].inverse().transform_point(box_centres[k]);
    let moving = nearest_cluster(last, box_in_sensor);
    // The merged cluster holds returns of all m scans.
    let ages: std::collections::BTreeSet<u16> = moving.points.iter().map(|p| p.age).collect();
    assert_eq!(ages.len(), m);
    assert_eq!(moving.label, Label::Dynamic, "{moving:?}");
    // The box moved 0.25 m per scan for p scans.
    assert!(
        (moving.displacement.unwrap() - 0.25 * p as f64).abs() < 0.3,
        "{moving:?}"
    );
    for cluster in &last.clusters {
        if std::ptr::eq(cluster, moving) || cluster.points.len() < 3 {
            continue;
        }
        assert_ne!(cluster.label, Label::Dynamic, "{cluster:?}");
    }
}

#[test]
fn decisions_at_other_thresholds_recompute_from_the_stored_scores() {
    let (scans, _, _) = driving_sequence(10);
    let base_config = DetectorConfig::paper();
    let mut detector = Detector::new(base_config.clone());
    let base: Vec<FrameResult> = scans.iter().map(|s| detector.process(s)).collect();
    let occlusion_threshold = base_config.occlusion.threshold;
    for nis_threshold in [0.5, 2.0, 5.991, 50.0] {
        for deterministic in [0.05, 0.3, 1.0] {
            let mut config = base_config.clone();
            config.gating.nis_threshold = Some(nis_threshold);
            config.deterministic.threshold = deterministic;
            let mut detector = Detector::new(config);
            for (scan, stored) in scans.iter().zip(&base) {
                let rerun = detector.process(scan);
                assert_eq!(rerun.clusters.len(), stored.clusters.len());
                for (new, old) in rerun.clusters.iter().zip(&stored.clusters) {
                    assert_eq!(
                        (new.nis, new.displacement, new.p_occluded),
                        (old.nis, old.displacement, old.p_occluded)
                    );
                    let recompute = |score: Option<f64>, threshold: f64| match score {
                        None => Label::Unknown,
                        Some(s)
                            if s > threshold
                                && !old.p_occluded.is_some_and(|p| p > occlusion_threshold) =>
                        {
                            Label::Dynamic
                        }
                        Some(_) => Label::Static,
                    };
                    assert_eq!(new.label, recompute(old.nis, nis_threshold));
                    assert_eq!(
                        new.label_deterministic,
                        recompute(old.displacement, deterministic)
                    );
                }
            }
        }
    }
}

#[test]
fn occlusion_on_the_gated_pairs_only_keeps_every_label() {
    let (scans, _, _) = driving_sequence(12);
    let all = DetectorConfig::paper();
    assert!(all.occlusion.all_pairs);
    let mut gated = all.clone();
    gated.occlusion.all_pairs = false;
    // A low displacement threshold so that both kinds of pairs occur.
    for deterministic in [0.05, 0.3] {
        let (mut every, mut some) = (all.clone(), gated.clone());
        every.deterministic.threshold = deterministic;
        some.deterministic.threshold = deterministic;
        let nis_threshold = some.gating.threshold();
        let (mut a, mut b) = (Detector::new(every), Detector::new(some));
        let (mut evaluated, mut skipped) = (0, 0);
        for scan in &scans {
            let (full, partial) = (a.process(scan), b.process(scan));
            assert_eq!(full.clusters.len(), partial.clusters.len());
            for (x, y) in full.clusters.iter().zip(&partial.clusters) {
                assert_eq!(
                    (x.label, x.label_deterministic),
                    (y.label, y.label_deterministic)
                );
                assert_eq!((x.nis, x.displacement), (y.nis, y.displacement));
                let (Some(nis), Some(displacement)) = (x.nis, x.displacement) else {
                    assert!(x.p_occluded.is_none() && y.p_occluded.is_none());
                    continue;
                };
                assert!(x.p_occluded.is_some());
                if nis > nis_threshold || displacement > deterministic {
                    assert_eq!(y.p_occluded, x.p_occluded);
                    evaluated += 1;
                } else {
                    assert_eq!(y.p_occluded, None);
                    skipped += 1;
                }
            }
        }
        assert!(evaluated > 0 && skipped > 0, "{evaluated} {skipped}");
    }
}

#[test]
fn every_associated_cluster_carries_its_scores() {
    let (scans, _, _) = driving_sequence(9);
    let mut detector = Detector::new(DetectorConfig::paper());
    let results: Vec<FrameResult> = scans.iter().map(|s| detector.process(s)).collect();
    let last = results.last().unwrap();
    assert!(!last.associations.is_empty());
    let associated: std::collections::BTreeSet<usize> =
        last.associations.iter().map(|a| a.current).collect();
    for (index, cluster) in last.clusters.iter().enumerate() {
        let has_scores =
            cluster.nis.is_some() && cluster.displacement.is_some() && cluster.p_occluded.is_some();
        assert_eq!(associated.contains(&index), has_scores, "{cluster:?}");
        assert_eq!(cluster.label == Label::Unknown, !has_scores);
    }
    // Without occlusion checking the probability is not computed.
    let mut config = DetectorConfig::paper();
    config.occlusion.enabled = false;
    let mut detector = Detector::new(config);
    let last = scans.iter().map(|s| detector.process(s)).last().unwrap();
    assert!(last.clusters.iter().all(|c| c.p_occluded.is_none()));
}

#[test]
fn same_input_and_seed_give_bit_identical_output() {
    let (scans, _, _) = driving_sequence(9);
    let run = || {
        let mut detector = Detector::new(DetectorConfig::paper());
        scans
            .iter()
            .map(|s| detector.process(s))
            .collect::<Vec<_>>()
    };
    let (a, b) = (run(), run());
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert_eq!(a, b);
}

#[test]
fn an_occluded_false_positive_is_demoted_to_static() {
    // Static sensor, two scans: a wall at x = 12 behind a box that moves sideways. The
    // piece of wall left of the box's shadow grows, its centroid moves: occlusion explains
    // it, so with the deterministic baseline at a small threshold it stays static.
    let wall = Segment {
        a: [12.0, -1.0],
        b: [12.0, 6.0],
    };
    let world = |y: f64| {
        let mut w = vec![wall];
        // Two pillars make the registration well posed (one wall alone lets it slide).
        w.extend(box_segments([8.0, -3.0], [0.4, 0.4]));
        w.extend(box_segments([3.0, 4.0], [0.4, 0.4]));
        w.extend(box_segments([6.0, y], [0.6, 0.6]));
        w
    };
    let mut config = DetectorConfig::paper();
    config.integration.buffer_size = 1;
    config.integration.separation = 1;
    config.deterministic.threshold = 0.05;
    // About a third of the grown wall piece was in the box's earlier shadow.
    config.occlusion.threshold = 0.3;
    let mut detector = Detector::new(config.clone());
    detector.process(&cast_scan(Pose2::IDENTITY, &world(0.5), 361, 80.0, 0.0));
    let after = detector.process(&cast_scan(Pose2::IDENTITY, &world(1.7), 361, 80.0, 0.1));
    // The wall piece below the shadow (y from −1 to about 1).
    let lower_wall = nearest_cluster(&after, [12.0, 0.0]);
    assert!(lower_wall.displacement.unwrap() > 0.1, "{lower_wall:?}");
    assert!(
        lower_wall.p_occluded.unwrap() > config.occlusion.threshold,
        "{lower_wall:?}"
    );
    assert_eq!(lower_wall.label_deterministic, Label::Static);
    // Without occlusion checking it would be a (false) detection.
    config.occlusion.enabled = false;
    let mut detector = Detector::new(config);
    detector.process(&cast_scan(Pose2::IDENTITY, &world(0.5), 361, 80.0, 0.0));
    let after = detector.process(&cast_scan(Pose2::IDENTITY, &world(1.7), 361, 80.0, 0.1));
    assert_eq!(
        nearest_cluster(&after, [12.0, 0.0]).label_deterministic,
        Label::Dynamic
    );
}

// The default detector: range-adaptive segmentation and tracking decide the labels.

#[test]
fn the_default_detector_tracks_the_oncoming_box_as_moving_and_keeps_the_walls_static() {
    // 10 m/s at 40 Hz for 0.8 s (the box is then still 3 m ahead): the box's track is
    // confirmed and its velocity, seen in the sensor frame's axes over ground, is the
    // box's -10 m/s along x.
    let (scans, poses, box_centres) = driving_sequence(32);
    let mut detector = Detector::new(DetectorConfig::default());
    let threshold = DetectorConfig::default().decision_threshold();
    let results: Vec<FrameResult> = scans
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let mut s = s.clone();
            s.stamp = k as f64 * 0.025;
            detector.process(&s)
        })
        .collect();
    let k = results.len() - 1;
    let last = &results[k];
    let box_in_sensor = poses[k].inverse().transform_point(box_centres[k]);
    let moving = nearest_cluster(last, box_in_sensor);
    assert_eq!(moving.label, Label::Dynamic, "{moving:?}");
    let track = moving.track.expect("the box has a track");
    assert!(track.confirmed);
    // Within 10 %: the registration along this corridor of facades and the box's
    // changing visible faces leave the estimate ~6 % short (measured -9.39 m/s).
    assert!((track.velocity[0] + 10.0).abs() < 1.0, "{track:?}");
    assert!(track.velocity[1].abs() < 0.5, "{track:?}");
    assert!(moving.score.unwrap() > threshold);
    // Labels follow scores: dynamic exactly when the score exceeds the threshold.
    for result in &results {
        for cluster in &result.clusters {
            match cluster.score {
                Some(score) => assert_eq!(cluster.label == Label::Dynamic, score > threshold),
                None => assert_eq!(cluster.label, Label::Unknown),
            }
        }
    }
    // The walls: never dynamic in any frame.
    for result in &results {
        for cluster in &result.clusters {
            if cluster.mean[1].abs() > 4.0 {
                assert_ne!(cluster.label, Label::Dynamic, "{cluster:?}");
            }
        }
    }
}

#[test]
fn registration_against_keyframes_gives_the_motion_since_the_previous_scan() {
    // The street of `driving_sequence` at 0.05 m per scan (a keyframe lasts 6 scans).
    let mut config = DetectorConfig::default();
    config.registration.keyframe.distance = 0.3;
    config.registration.keyframe.max_scans = 6;
    config.registration.exclude_moving = true;
    let mut detector = Detector::new(config);
    let mut world_from_sensor = Pose2::IDENTITY;
    for k in 0..40 {
        let pose = Pose2::new(0.05 * k as f64, 0.02 * k as f64, 0.002 * k as f64);
        let scan = cast_scan(
            pose,
            &world_with_box([20.0, 1.5]),
            361,
            80.0,
            0.027 * k as f64,
        );
        let result = detector.process(&scan);
        if k == 0 {
            continue;
        }
        let previous = Pose2::new(
            0.05 * (k - 1) as f64,
            0.02 * (k - 1) as f64,
            0.002 * (k - 1) as f64,
        );
        let truth = Pose2::relative(&previous, &pose);
        let estimate = result.registration.unwrap().previous_from_current;
        assert!(
            (estimate.x - truth.x).abs() < 0.01 && (estimate.y - truth.y).abs() < 0.01,
            "scan {k}: {estimate:?} against {truth:?}"
        );
        assert!((estimate.theta - truth.theta).abs() < 0.001, "scan {k}");
        world_from_sensor = world_from_sensor.compose(&estimate);
    }
    // The chain ends where the sensor is.
    assert!(
        (world_from_sensor.x - 0.05 * 39.0).abs() < 0.05,
        "{world_from_sensor:?}"
    );
    assert!(
        (world_from_sensor.y - 0.02 * 39.0).abs() < 0.05,
        "{world_from_sensor:?}"
    );
}
