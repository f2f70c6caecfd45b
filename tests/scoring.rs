//! Scoring on hand-made frames whose TP / FP / FN / TN are known by construction.

use detector::{Cluster, FrameResult, Label, PointRef};
use sim::truth::{BeamTruth, Class, ObjectTruth};
use sim::{Pose2, ScanTruth};
use urbanscan::score::{Counts, Outcome, Scorer, ScoringConfig};

/// A frame of 20 beams: beams 0..5 hit moving car 1, 5..10 hit pedestrian 2 (moving),
/// 10..15 hit building 9, 15..18 hit parked car 3, 18..20 nothing.
fn truth() -> ScanTruth {
    let mut beams = BeamTruth::default();
    for b in 0..20u32 {
        let (inst, class, moving) = match b {
            0..5 => (1, Class::Car, true),
            5..10 => (2, Class::Pedestrian, true),
            10..15 => (9, Class::Building, false),
            15..18 => (3, Class::Car, false),
            _ => (0, Class::None, false),
        };
        beams.instance_id.push(inst);
        beams.class_id.push(class.id());
        beams.moving.push(moving);
        beams
            .true_range
            .push(if inst == 0 { f32::INFINITY } else { 10.0 });
        beams.time_offset.push(0.0);
        beams.velocity.push([0.0, 0.0]);
        beams.mixed.push(false);
    }
    let object = |id, class, speed: f64, beams, x| ObjectTruth {
        instance_id: id,
        class,
        pose_in_sensor: Pose2::new(x, 0.0, 0.0),
        pose_in_world: Pose2::new(x, 0.0, 0.0),
        length: 1.0,
        width: 1.0,
        velocity_in_world: [speed, 0.0],
        velocity_in_sensor: [speed, 0.0],
        speed,
        moving: speed >= 0.5,
        beams,
        visible_fraction: 1.0,
    };
    ScanTruth {
        beams,
        objects: vec![
            object(1, Class::Car, 10.0, 5, 5.0),
            object(2, Class::Pedestrian, 1.4, 5, 15.0),
            object(3, Class::Car, 0.0, 3, 25.0),
        ],
        ..ScanTruth::default()
    }
}

fn cluster(beams: std::ops::Range<u32>, label: Label, nis: f64, displacement: f64) -> Cluster {
    Cluster {
        mean: [5.0, 0.0],
        cov: [[0.01, 0.0], [0.0, 0.01]],
        points: beams.map(|beam| PointRef { age: 0, beam }).collect(),
        label,
        label_deterministic: label,
        score: (label != Label::Unknown).then_some(nis),
        nis: (label != Label::Unknown).then_some(nis),
        displacement: (label != Label::Unknown).then_some(displacement),
        p_occluded: Some(0.0),
        track: None,
    }
}

fn scorer() -> Scorer {
    Scorer::new(ScoringConfig::default(), Some(0.5), 2.77, 0.3)
}

#[test]
fn known_counts() {
    // Car detected (TP), pedestrian missed (FN), building called dynamic (FP), parked car
    // static (TN), a cluster of nothing called dynamic (FP is impossible: no points of
    // "nothing" exist, so use a second building cluster called static: TN).
    let result = FrameResult {
        clusters: vec![
            cluster(0..5, Label::Dynamic, 50.0, 1.0),
            cluster(5..10, Label::Static, 1.0, 0.05),
            cluster(10..13, Label::Dynamic, 9.0, 0.4),
            cluster(15..18, Label::Static, 0.5, 0.02),
            cluster(13..15, Label::Static, 0.1, 0.01),
        ],
        ..FrameResult::default()
    };
    let mut s = scorer();
    let f = s.score_frame(&truth(), &result);
    assert_eq!(f.moving_objects, 2);
    assert_eq!(
        f.probabilistic,
        Counts {
            tp: 1,
            fn_: 1,
            fp: 1,
            tn: 2
        }
    );
    assert_eq!(
        f.outcomes_probabilistic,
        vec![
            Outcome::TruePositive,
            Outcome::Missed,
            Outcome::FalsePositive,
            Outcome::TrueNegative,
            Outcome::TrueNegative
        ]
    );
    assert_eq!(f.missed_probabilistic, vec![2]);
    let c = s.probabilistic.tally.overall;
    assert_eq!(c.tpr(), Some(0.5));
    assert_eq!(c.fpr(), Some(1.0 / 3.0));
    assert_eq!(c.precision(), Some(0.5));
    assert_eq!(s.probabilistic.tally.per_class["pedestrian"].fn_, 1);
    assert_eq!(s.probabilistic.tally.per_class["building"].fp, 1);
    assert_eq!(s.probabilistic.tally.per_class["car"].tn, 1);
    // Range bands: the car at 5 m is in 0–10, the pedestrian at 15 m in 10–20.
    assert_eq!(s.probabilistic.tally.per_band[0].tp, 1);
    assert_eq!(s.probabilistic.tally.per_band[1].fn_, 1);
}

#[test]
fn an_object_is_matched_once_and_majority_decides_identity() {
    // Two dynamic clusters on the car: one TP, the other ignored. A cluster with 3 beams
    // of the building and 2 of the pedestrian is the building's.
    let mut mixed = cluster(8..13, Label::Dynamic, 20.0, 0.5);
    mixed.points = (8..13).map(|beam| PointRef { age: 0, beam }).collect();
    let result = FrameResult {
        clusters: vec![
            cluster(0..3, Label::Dynamic, 50.0, 1.0),
            cluster(3..5, Label::Dynamic, 50.0, 1.0),
            mixed,
        ],
        ..FrameResult::default()
    };
    let mut s = scorer();
    let f = s.score_frame(&truth(), &result);
    assert_eq!(f.identities[2].instance, 9);
    assert_eq!(
        f.probabilistic,
        Counts {
            tp: 1,
            fn_: 1,
            fp: 1,
            tn: 0
        }
    );
    assert_eq!(f.outcomes_probabilistic[1], Outcome::Ignored);
}

#[test]
fn unknown_clusters_are_not_counted_as_negatives_and_dont_care_is_ignored() {
    let mut t = truth();
    // The pedestrian slows to 0.3 m/s: don't care.
    t.objects[1].speed = 0.3;
    t.objects[1].moving = false;
    let result = FrameResult {
        clusters: vec![
            cluster(5..10, Label::Dynamic, 50.0, 1.0),
            cluster(10..15, Label::Unknown, 0.0, 0.0),
        ],
        ..FrameResult::default()
    };
    let mut s = scorer();
    let f = s.score_frame(&t, &result);
    assert_eq!(f.moving_objects, 1);
    assert_eq!(
        f.probabilistic,
        Counts {
            tp: 0,
            fn_: 1,
            fp: 0,
            tn: 0
        }
    );
    assert_eq!(s.probabilistic.roc.totals(), (1, 0));
}

#[test]
fn points_of_older_scans_use_their_own_labels() {
    // Frame 1: beams 0..5 hit the car. Frame 2: the car moved; beams 0..5 now hit the
    // building. A cluster of frame-1 points (age 1) is still the car's.
    let mut s = scorer();
    s.score_frame(&truth(), &FrameResult::default());
    let mut t2 = truth();
    for b in 0..5 {
        t2.beams.instance_id[b] = 9;
        t2.beams.class_id[b] = Class::Building.id();
    }
    let mut c = cluster(0..5, Label::Dynamic, 50.0, 1.0);
    c.points = (0..5).map(|beam| PointRef { age: 1, beam }).collect();
    let f = s.score_frame(
        &t2,
        &FrameResult {
            clusters: vec![c],
            ..FrameResult::default()
        },
    );
    assert_eq!(f.identities[0].instance, 1);
    assert_eq!(f.probabilistic.tp, 1);
}

#[test]
fn perfect_scores_give_auc_one_and_roc_matches_the_working_point() {
    let mut s = scorer();
    for _ in 0..10 {
        let result = FrameResult {
            clusters: vec![
                cluster(0..5, Label::Dynamic, 100.0, 2.0),
                cluster(5..10, Label::Dynamic, 80.0, 1.5),
                cluster(10..15, Label::Static, 0.5, 0.05),
                cluster(15..18, Label::Static, 0.2, 0.01),
            ],
            ..FrameResult::default()
        };
        s.score_frame(&truth(), &result);
    }
    assert_eq!(s.probabilistic.roc.auc(), Some(1.0));
    assert_eq!(s.deterministic.roc.auc(), Some(1.0));
    // At the working threshold the ROC counts equal the label counts.
    let grid = s.probabilistic.roc.thresholds();
    let j = grid.iter().position(|t| *t == 2.77).unwrap();
    let (tp, fp) = s.probabilistic.roc_occlusion.counts_above(j);
    let c = s.probabilistic.tally.overall;
    assert_eq!((tp, fp), (c.tp, c.fp));
}

#[test]
fn occlusion_demotes_in_the_occlusion_roc_only() {
    let mut c = cluster(10..15, Label::Static, 9.0, 0.5);
    c.p_occluded = Some(0.9);
    let mut s = scorer();
    s.score_frame(
        &truth(),
        &FrameResult {
            clusters: vec![cluster(0..5, Label::Dynamic, 50.0, 1.0), c],
            ..FrameResult::default()
        },
    );
    let grid = s.probabilistic.roc.thresholds();
    let j = grid.iter().position(|t| *t == 2.77).unwrap();
    assert_eq!(s.probabilistic.roc.counts_above(j), (1, 1));
    assert_eq!(s.probabilistic.roc_occlusion.counts_above(j), (1, 0));
}
