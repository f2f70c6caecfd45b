//! Euclidean clustering of unordered points (Section II-A).

mod common;

use common::synthetic::{box_segments, cast_scan, street};
use detector::PointRef;
use detector::Pose2;
use detector::segment::{Breakpoint, adaptive_clusters, euclidean_clusters};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

fn key_sets(points: &[[f64; 2]], keys: &[PointRef], threshold: f64) -> Vec<Vec<PointRef>> {
    euclidean_clusters(points, keys, threshold)
        .into_iter()
        .map(|members| members.into_iter().map(|i| keys[i]).collect())
        .collect()
}

#[test]
fn a_shuffled_merged_scan_clusters_identically_to_the_ordered_one() {
    let mut world = street(6.0, -5.0, 40.0);
    world.extend(box_segments([10.0, 1.0], [1.0, 1.0]));
    world.extend(box_segments([20.0, -3.0], [4.0, 1.8]));
    let mut points = Vec::new();
    let mut keys = Vec::new();
    for age in 0..4u16 {
        let scan = cast_scan(
            Pose2::new(0.3 * f64::from(age), 0.0, 0.0),
            &world,
            361,
            80.0,
            0.0,
        );
        for r in scan.returns() {
            points.push(r.point_in_sensor);
            keys.push(PointRef { age, beam: r.beam });
        }
    }
    let ordered = key_sets(&points, &keys, 0.3);
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(7));
    let shuffled_points: Vec<[f64; 2]> = order.iter().map(|&i| points[i]).collect();
    let shuffled_keys: Vec<PointRef> = order.iter().map(|&i| keys[i]).collect();
    let shuffled = key_sets(&shuffled_points, &shuffled_keys, 0.3);
    assert_eq!(ordered, shuffled);
    assert!(ordered.len() >= 3, "{} clusters", ordered.len());
    // Canonical order: clusters by their smallest key, points by key.
    for cluster in &ordered {
        assert!(cluster.windows(2).all(|w| w[0] < w[1]));
    }
    assert!(ordered.windows(2).all(|w| w[0][0] < w[1][0]));
}

#[test]
fn single_linkage_chains_and_separates_at_the_threshold() {
    // A chain with 0.25 m steps is one cluster although it is 1 m long; a gap of 0.35 m
    // splits it.
    let points = [
        [0.0, 0.0],
        [0.25, 0.0],
        [0.5, 0.0],
        [0.75, 0.0],
        [1.0, 0.0],
        [1.35, 0.0],
        [1.6, 0.0],
    ];
    let keys: Vec<PointRef> = (0..points.len() as u32)
        .map(|beam| PointRef { age: 0, beam })
        .collect();
    let clusters = euclidean_clusters(&points, &keys, 0.3);
    assert_eq!(clusters, vec![vec![0, 1, 2, 3, 4], vec![5, 6]]);
    // Points are ordered by key, not by input position.
    let reversed_keys: Vec<PointRef> = keys.iter().rev().copied().collect();
    let clusters = euclidean_clusters(&points, &reversed_keys, 0.3);
    assert_eq!(clusters, vec![vec![6, 5], vec![4, 3, 2, 1, 0]]);
}

#[test]
fn empty_and_single_point_inputs() {
    assert!(euclidean_clusters(&[], &[], 0.3).is_empty());
    let one = euclidean_clusters(&[[1.0, 2.0]], &[PointRef { age: 0, beam: 3 }], 0.3);
    assert_eq!(one, vec![vec![0]]);
}

/// Single linkage by the definition: all pairs, then connected components.
fn brute_force(points: &[[f64; 2]], threshold: f64) -> Vec<Vec<usize>> {
    brute_force_linked(points, |a, b| (a[0] - b[0]).hypot(a[1] - b[1]) <= threshold)
}

/// The connected components of the relation `linked`, over all pairs, each sorted, in
/// order of their smallest index.
fn brute_force_linked(
    points: &[[f64; 2]],
    linked: impl Fn(&[f64; 2], &[f64; 2]) -> bool,
) -> Vec<Vec<usize>> {
    let n = points.len();
    let mut label: Vec<usize> = (0..n).collect();
    let mut changed = true;
    while changed {
        changed = false;
        for i in 0..n {
            for j in 0..n {
                if linked(&points[i], &points[j]) && label[j] < label[i] {
                    label[i] = label[j];
                    changed = true;
                }
            }
        }
    }
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    for root in 0..n {
        let members: Vec<usize> = (0..n).filter(|&i| label[i] == root).collect();
        if !members.is_empty() {
            clusters.push(members);
        }
    }
    clusters
}

#[test]
fn clusters_equal_the_all_pairs_definition_on_random_points() {
    use rand::RngExt;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for trial in 0..20 {
        let count = 50 + 20 * trial;
        let extent = 2.0 + trial as f64;
        let points: Vec<[f64; 2]> = (0..count)
            .map(|_| {
                [
                    rng.random_range(-extent..extent),
                    rng.random_range(-extent..extent),
                ]
            })
            .collect();
        let keys: Vec<PointRef> = (0..count as u32)
            .map(|beam| PointRef { age: 0, beam })
            .collect();
        let mut expected = brute_force(&points, 0.3);
        expected.sort();
        assert_eq!(
            euclidean_clusters(&points, &keys, 0.3),
            expected,
            "trial {trial}"
        );
    }
}

/// The adaptive rule by its definition: every pair against the larger of the two
/// thresholds, computed here from the formula itself.
fn brute_force_adaptive(
    points: &[[f64; 2]],
    floor: f64,
    spacing: f64,
    incidence: f64,
    sigma: f64,
) -> Vec<Vec<usize>> {
    let threshold = |p: &[f64; 2]| {
        let r = p[0].hypot(p[1]);
        (r * spacing.sin() / (incidence - spacing).sin() + 3.0 * sigma).max(floor)
    };
    let mut clusters = brute_force_linked(points, |a, b| {
        (a[0] - b[0]).hypot(a[1] - b[1]) <= threshold(a).max(threshold(b))
    });
    clusters.sort();
    clusters
}

fn breakpoint(incidence_degrees: f64) -> Breakpoint {
    Breakpoint {
        floor: 0.3,
        angle_increment: 0.5f64.to_radians(),
        incidence: incidence_degrees.to_radians(),
        range_sigma: 0.01,
    }
}

#[test]
fn adaptive_clusters_equal_the_all_pairs_definition_on_random_points() {
    use rand::RngExt;
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for trial in 0..20 {
        let count = 40 + 15 * trial;
        // Points out to 80 m from the sensor, where the threshold is several cells wide.
        let extent = 3.0 + 4.0 * trial as f64;
        let centre = [rng.random_range(0.0..60.0), rng.random_range(-20.0..20.0)];
        let points: Vec<[f64; 2]> = (0..count)
            .map(|_| {
                [
                    centre[0] + rng.random_range(-extent..extent),
                    centre[1] + rng.random_range(-extent..extent),
                ]
            })
            .collect();
        let keys: Vec<PointRef> = (0..count as u32)
            .map(|beam| PointRef { age: 0, beam })
            .collect();
        let bp = breakpoint(10.0 + trial as f64);
        let expected = brute_force_adaptive(
            &points,
            bp.floor,
            bp.angle_increment,
            bp.incidence,
            bp.range_sigma,
        );
        assert_eq!(
            adaptive_clusters(&points, &keys, &bp),
            expected,
            "trial {trial}"
        );
    }
}

#[test]
fn the_adaptive_threshold_follows_the_breakpoint_formula() {
    let bp = breakpoint(30.0);
    // r sin(0.5°) / sin(29.5°) + 0.03: 0.3 m (the floor) up to ~15.5 m, then linear.
    assert_eq!(bp.threshold(5.0), 0.3);
    let at_50 = 50.0 * 0.5f64.to_radians().sin() / 29.5f64.to_radians().sin() + 0.03;
    assert!((bp.threshold(50.0) - at_50).abs() < 1e-12);
    assert!((at_50 - 0.916).abs() < 0.01, "{at_50}");
    // λ no larger than Δφ: the floor alone.
    let degenerate = Breakpoint {
        incidence: 0.4f64.to_radians(),
        ..bp
    };
    assert_eq!(degenerate.threshold(50.0), 0.3);
}

#[test]
fn a_far_side_on_car_is_one_cluster_with_the_adaptive_rule_and_fragments_without() {
    // A car 4.5 m long, side-on 39 m ahead, seen by 0.5° beams: consecutive returns
    // ~0.34 m apart along its side, beyond the paper's fixed 0.3 m; D(39 m) ≈ 0.72 m.
    let world = box_segments([39.0, -2.25], [1.8, 4.5]);
    let scan = cast_scan(Pose2::IDENTITY, &world, 361, 80.0, 0.0);
    let returns = scan.returns();
    let points: Vec<[f64; 2]> = returns.iter().map(|r| r.point_in_sensor).collect();
    let keys: Vec<PointRef> = returns
        .iter()
        .map(|r| PointRef {
            age: 0,
            beam: r.beam,
        })
        .collect();
    assert!(points.len() >= 10, "{} returns", points.len());
    assert!(euclidean_clusters(&points, &keys, 0.3).len() > 1);
    assert_eq!(
        adaptive_clusters(&points, &keys, &breakpoint(30.0)).len(),
        1
    );
}

#[test]
fn near_objects_half_a_metre_apart_stay_apart_with_the_adaptive_rule() {
    // Two walkers (0.4 m boxes) 0.5 m apart at 6 m: D(6 m) is the 0.3 m floor.
    let mut world = box_segments([6.0, -0.45], [0.4, 0.4]);
    world.extend(box_segments([6.0, 0.45], [0.4, 0.4]));
    let scan = cast_scan(Pose2::IDENTITY, &world, 361, 80.0, 0.0);
    let returns = scan.returns();
    let points: Vec<[f64; 2]> = returns.iter().map(|r| r.point_in_sensor).collect();
    let keys: Vec<PointRef> = returns
        .iter()
        .map(|r| PointRef {
            age: 0,
            beam: r.beam,
        })
        .collect();
    assert_eq!(
        adaptive_clusters(&points, &keys, &breakpoint(30.0)).len(),
        2
    );
}

#[test]
fn a_shuffled_merged_scan_clusters_identically_with_the_adaptive_rule() {
    let mut world = street(6.0, -5.0, 60.0);
    world.extend(box_segments([30.0, 1.0], [4.5, 1.8]));
    let mut points = Vec::new();
    let mut keys = Vec::new();
    for age in 0..4u16 {
        let scan = cast_scan(
            Pose2::new(0.4 * f64::from(age), 0.0, 0.0),
            &world,
            361,
            80.0,
            0.0,
        );
        for r in scan.returns() {
            points.push(r.point_in_sensor);
            keys.push(PointRef { age, beam: r.beam });
        }
    }
    let bp = breakpoint(30.0);
    let ordered = adaptive_clusters(&points, &keys, &bp)
        .into_iter()
        .map(|c| c.into_iter().map(|i| keys[i]).collect::<Vec<_>>())
        .collect::<Vec<_>>();
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(8));
    let shuffled_points: Vec<[f64; 2]> = order.iter().map(|&i| points[i]).collect();
    let shuffled_keys: Vec<PointRef> = order.iter().map(|&i| keys[i]).collect();
    let shuffled = adaptive_clusters(&shuffled_points, &shuffled_keys, &bp)
        .into_iter()
        .map(|c| c.into_iter().map(|i| shuffled_keys[i]).collect::<Vec<_>>())
        .collect::<Vec<_>>();
    assert_eq!(ordered, shuffled);
}
