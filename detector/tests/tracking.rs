//! The multi-object tracker ([`detector::track`]), the shape-aware displacement
//! ([`detector::shape`]) and the Hungarian assignment ([`detector::assignment`]), on
//! synthetic observations whose truth is known.

mod common;

use common::synthetic::{Segment, box_segments, cast_scan};
use detector::assignment::{gated_assignment, min_cost_assignment};
use detector::config::TrackingConfig;
use detector::gaussian::mixture_moments;
use detector::track::{
    ConstantVelocityFilter, Measurement, Observation, ScanVisibility, TrackReport, Tracker,
    Visibility, VisibilityQuery,
};
use detector::{DetectorConfig, Pose2, Scan};
use nalgebra::{Matrix2, Matrix4, Vector2, Vector4};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const RATE: f64 = 37.5;
const DT: f64 = 1.0 / RATE;

fn visible(_: [f64; 2]) -> Visibility {
    Visibility::Visible
}

/// Points with their eq. 2 moments (per-point covariance of 1 cm σ).
struct Cluster {
    points: Vec<[f64; 2]>,
    mean: [f64; 2],
    cov: [[f64; 2]; 2],
}

impl Cluster {
    fn new(points: Vec<[f64; 2]>) -> Cluster {
        let moments: Vec<_> = points
            .iter()
            .map(|p| (Vector2::new(p[0], p[1]), Matrix2::identity() * 1e-4))
            .collect();
        let g = mixture_moments(&moments).unwrap();
        Cluster {
            points,
            mean: g.mean_array(),
            cov: g.cov_array(),
        }
    }

    fn observation(&self) -> Observation<'_> {
        Observation {
            mean_in_world: self.mean,
            cov_in_world: self.cov,
            points_in_world: &self.points,
            size: self.points.len(),
        }
    }
}

struct Noise {
    rng: ChaCha8Rng,
    normal: Normal<f64>,
}

impl Noise {
    fn new(seed: u64) -> Noise {
        Noise {
            rng: ChaCha8Rng::seed_from_u64(seed),
            normal: Normal::new(0.0, 0.01).unwrap(),
        }
    }
    fn jitter(&mut self, p: [f64; 2]) -> [f64; 2] {
        [
            p[0] + self.normal.sample(&mut self.rng),
            p[1] + self.normal.sample(&mut self.rng),
        ]
    }
}

/// The half of a circle (a pedestrian, a pole) facing the sensor at the origin.
fn disc(center: [f64; 2], radius: f64, noise: &mut Noise) -> Cluster {
    let towards_sensor = (-center[1]).atan2(-center[0]);
    let points = (0..9)
        .map(|i| {
            let angle = towards_sensor + (i as f64 - 4.0) * 0.3;
            noise.jitter([
                center[0] + radius * angle.cos(),
                center[1] + radius * angle.sin(),
            ])
        })
        .collect();
    Cluster::new(points)
}

/// An axis-aligned car (4.5 m × 1.8 m) with its centre at `center`, seen from the origin
/// below it: the near long side and the near short side (an L), points every 0.1 m.
fn car(center: [f64; 2], noise: &mut Noise) -> Cluster {
    let (half_length, half_width) = (2.25, 0.9);
    let near_y = center[1] - half_width;
    let mut points: Vec<[f64; 2]> = (0..=45)
        .map(|i| noise.jitter([center[0] - half_length + 0.1 * i as f64, near_y]))
        .collect();
    let end_x = if center[0] > 0.0 {
        center[0] - half_length
    } else {
        center[0] + half_length
    };
    points.extend((1..=18).map(|i| noise.jitter([end_x, near_y + 0.1 * i as f64])));
    Cluster::new(points)
}

fn score_threshold() -> f64 {
    TrackingConfig::default().motion_threshold()
}

// ---------------------------------------------------------------------------------------
// Kalman filter against closed forms.

#[test]
fn prediction_covariance_is_the_closed_form_of_the_cv_model() {
    let (p, w, sigma, dt) = (0.3, 2.0, 0.7, 0.4);
    let q = sigma * sigma;
    let mut filter = ConstantVelocityFilter {
        state: Vector4::new(1.0, 2.0, 3.0, -1.0),
        covariance: Matrix4::from_diagonal(&Vector4::new(p, p, w, w)),
    };
    filter.predict(dt, sigma);
    assert!((filter.state - Vector4::new(1.0 + 3.0 * dt, 2.0 - dt, 3.0, -1.0)).norm() < 1e-12);
    let c = filter.covariance;
    let xx = p + w * dt * dt + q * dt.powi(3) / 3.0;
    let xv = w * dt + q * dt * dt / 2.0;
    let vv = w + q * dt;
    for axis in 0..2 {
        assert!((c[(axis, axis)] - xx).abs() < 1e-12);
        assert!((c[(axis, axis + 2)] - xv).abs() < 1e-12);
        assert!((c[(axis + 2, axis)] - xv).abs() < 1e-12);
        assert!((c[(axis + 2, axis + 2)] - vv).abs() < 1e-12);
    }
    assert!(c[(0, 1)].abs() < 1e-15 && c[(0, 3)].abs() < 1e-15 && c[(2, 3)].abs() < 1e-15);
}

#[test]
fn continuous_white_noise_prediction_does_not_depend_on_the_step() {
    // Two half steps equal one full step (true of continuous white noise acceleration, not
    // of the piecewise-constant discrete model): the tracker behaves the same at any rate.
    let start = ConstantVelocityFilter {
        state: Vector4::new(0.0, 0.0, 1.0, 0.5),
        covariance: Matrix4::new(
            0.5, 0.1, 0.2, 0.0, 0.1, 0.4, 0.0, 0.1, 0.2, 0.0, 1.0, 0.3, 0.0, 0.1, 0.3, 2.0,
        ),
    };
    let mut once = start.clone();
    once.predict(0.2, 1.3);
    let mut twice = start;
    twice.predict(0.1, 1.3);
    twice.predict(0.1, 1.3);
    assert!((once.covariance - twice.covariance).norm() < 1e-12);
    assert!((once.state - twice.state).norm() < 1e-12);
}

#[test]
fn position_update_matches_the_information_form() {
    let prior = Matrix4::new(
        0.5, 0.1, 0.2, 0.0, 0.1, 0.4, 0.0, 0.1, 0.2, 0.0, 1.0, 0.3, 0.0, 0.1, 0.3, 2.0,
    );
    let state = Vector4::new(1.0, 2.0, 0.5, -0.5);
    let mut filter = ConstantVelocityFilter {
        state,
        covariance: prior,
    };
    let r = Matrix2::new(0.2, 0.05, 0.05, 0.1);
    let z = Vector2::new(1.3, 1.8);
    let nis = filter.update_position(z, &r).unwrap();
    // Information form: P⁺⁻¹ = P⁻¹ + Hᵀ R⁻¹ H, x⁺ = P⁺ (P⁻¹ x + Hᵀ R⁻¹ z).
    let mut h = nalgebra::Matrix2x4::zeros();
    h[(0, 0)] = 1.0;
    h[(1, 1)] = 1.0;
    let r_inv = r.try_inverse().unwrap();
    let prior_inv = prior.try_inverse().unwrap();
    let posterior = (prior_inv + h.transpose() * r_inv * h)
        .try_inverse()
        .unwrap();
    let expected = posterior * (prior_inv * state + h.transpose() * r_inv * z);
    assert!((filter.covariance - posterior).norm() < 1e-10);
    assert!((filter.state - expected).norm() < 1e-10);
    let innovation = z - Vector2::new(1.0, 2.0);
    let s = prior.fixed_view::<2, 2>(0, 0) + r;
    let expected_nis = (innovation.transpose() * s.try_inverse().unwrap() * innovation).x;
    assert!((nis - expected_nis).abs() < 1e-10);
}

#[test]
fn projected_updates_along_two_axes_equal_one_position_update() {
    let prior = Matrix4::new(
        0.5, 0.1, 0.2, 0.0, 0.1, 0.4, 0.0, 0.1, 0.2, 0.0, 1.0, 0.3, 0.0, 0.1, 0.3, 2.0,
    );
    let start = ConstantVelocityFilter {
        state: Vector4::new(1.0, 2.0, 0.5, -0.5),
        covariance: prior,
    };
    let angle: f64 = 0.6;
    let axes = [
        Vector2::new(angle.cos(), angle.sin()),
        Vector2::new(-angle.sin(), angle.cos()),
    ];
    let variances = [0.05, 0.3];
    let z = Vector2::new(1.3, 1.8);
    let mut sequential = start.clone();
    for (axis, variance) in axes.iter().zip(variances) {
        sequential
            .update_projected(axis, axis.dot(&z), variance, None)
            .unwrap();
    }
    let r =
        axes[0] * axes[0].transpose() * variances[0] + axes[1] * axes[1].transpose() * variances[1];
    let mut joint = start.clone();
    joint.update_position(z, &r).unwrap();
    assert!((sequential.state - joint.state).norm() < 1e-10);
    assert!((sequential.covariance - joint.covariance).norm() < 1e-10);
    // One axis only: nothing is learnt along the other.
    let mut one = ConstantVelocityFilter {
        state: Vector4::zeros(),
        covariance: Matrix4::identity(),
    };
    one.update_projected(&Vector2::new(0.0, 1.0), 0.5, 1.0, None)
        .unwrap();
    assert_eq!(one.state.x, 0.0);
    assert_eq!(one.covariance[(0, 0)], 1.0);
    assert!((one.state.y - 0.25).abs() < 1e-12 && (one.covariance[(1, 1)] - 0.5).abs() < 1e-12);
    // A tilted axis with a correlated prior leaks into x, unless x is frozen.
    let mut correlated = ConstantVelocityFilter {
        state: Vector4::zeros(),
        covariance: Matrix4::from_diagonal(&Vector4::new(100.0, 0.01, 10.0, 0.01)),
    };
    let tilted = Vector2::new(0.01, 1.0).normalize();
    let mut leaky = correlated.clone();
    leaky.update_projected(&tilted, 0.05, 1e-4, None).unwrap();
    assert!(
        leaky.covariance[(0, 0)] < 60.0,
        "the tilt informs x: {}",
        leaky.covariance[(0, 0)]
    );
    correlated
        .update_projected(&tilted, 0.05, 1e-4, Some(&Vector2::new(1.0, 0.0)))
        .unwrap();
    assert_eq!(correlated.covariance[(0, 0)], 100.0);
    assert_eq!(correlated.covariance[(2, 2)], 10.0);
    assert_eq!(correlated.state.x, 0.0);
    assert!(correlated.state.y > 0.01 && correlated.covariance[(1, 1)] < 0.01);
}

#[test]
fn covariance_cap_scales_only_the_block_that_exceeds_it() {
    let mut filter = ConstantVelocityFilter {
        state: Vector4::zeros(),
        covariance: Matrix4::new(
            4.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 400.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ),
    };
    filter.cap_covariance(1e4, 100.0);
    let c = filter.covariance;
    assert!((c[(2, 2)] - 100.0).abs() < 1e-9 && (c[(3, 3)] - 0.25).abs() < 1e-12);
    assert_eq!(c[(0, 0)], 4.0);
    assert!((c[(0, 2)] - 0.5).abs() < 1e-12 && (c[(2, 0)] - 0.5).abs() < 1e-12);
    let unchanged = filter.clone();
    filter.cap_covariance(1e4, 100.0);
    assert_eq!(filter, unchanged);
}

// ---------------------------------------------------------------------------------------
// Life cycle and motion.

#[test]
fn a_constant_velocity_car_is_confirmed_and_its_velocity_converges() {
    let mut tracker = Tracker::new(TrackingConfig::default());
    let mut noise = Noise::new(1);
    let velocity = [10.0, 0.5];
    let mut ids = Vec::new();
    let mut confirmed_at = None;
    let mut moving_at = None;
    let mut last = None;
    for k in 0..(2.0 * RATE) as usize {
        let t = k as f64 * DT;
        let cluster = car([-10.0 + velocity[0] * t, 8.0 + velocity[1] * t], &mut noise);
        let report = tracker.update(t, &[cluster.observation()], &visible)[0].unwrap();
        ids.push(report.track_id);
        if report.confirmed && confirmed_at.is_none() {
            confirmed_at = Some(k);
        }
        if report.moving && moving_at.is_none() {
            moving_at = Some(k);
        }
        last = Some(report);
    }
    assert!(ids.iter().all(|&id| id == ids[0]), "one track throughout");
    let confirmed_at = confirmed_at.unwrap();
    assert!(confirmed_at <= 4, "confirmed at scan {confirmed_at}");
    assert!(moving_at.unwrap() <= 10, "moving from scan {moving_at:?}");
    let last = last.unwrap();
    let error =
        (last.velocity_in_world[0] - velocity[0]).hypot(last.velocity_in_world[1] - velocity[1]);
    assert!(error < 0.15, "velocity {:?}", last.velocity_in_world);
    assert_eq!(last.measurement, Measurement::Shape);
    // The covariance is consistent with the error (within 4σ per axis).
    for (axis, truth) in velocity.iter().enumerate() {
        let sigma = last.velocity_covariance[axis][axis].sqrt();
        assert!((last.velocity_in_world[axis] - truth).abs() < 4.0 * sigma + 0.02);
    }
    assert_eq!(tracker.tracks().len(), 1);
}

#[test]
fn a_car_that_stops_becomes_static() {
    let mut tracker = Tracker::new(TrackingConfig::default());
    let mut noise = Noise::new(2);
    // 10 m/s for 2 s, braking at 6 m/s² to a stop (t = 2 … 3.67 s), then standing.
    let position = |t: f64| {
        let braking = 10.0 / 6.0;
        if t < 2.0 {
            10.0 * t
        } else if t < 2.0 + braking {
            let s = t - 2.0;
            20.0 + 10.0 * s - 3.0 * s * s
        } else {
            20.0 + 10.0 * braking - 3.0 * braking * braking
        }
    };
    let stop = 2.0 + 10.0 / 6.0;
    let mut reports: Vec<(f64, TrackReport)> = Vec::new();
    for k in 0..(8.0 * RATE) as usize {
        let t = k as f64 * DT;
        let cluster = car([-15.0 + position(t), 9.0], &mut noise);
        let report = tracker.update(t, &[cluster.observation()], &visible)[0].unwrap();
        reports.push((t, report));
    }
    let id = reports[0].1.track_id;
    assert!(reports.iter().all(|(_, r)| r.track_id == id));
    assert!(
        reports
            .iter()
            .filter(|(t, _)| (1.0..2.0).contains(t))
            .all(|(_, r)| r.moving)
    );
    // The constant-velocity filter lags a manoeuvre (its time constant at σ_a = 0.3 and a
    // 5 cm measurement floor is about a second): static within 3 s of the stop, and at
    // rest (under 0.2 m/s) within 4 s.
    let after = reports.iter().filter(|(t, _)| *t > stop + 3.0);
    for (t, report) in after {
        assert!(
            !report.moving && report.motion_score < score_threshold(),
            "t = {t}: score {}",
            report.motion_score
        );
        assert!(
            report.velocity_in_world[0].abs() < 0.6,
            "t = {t}: {:?}",
            report.velocity_in_world
        );
        if *t > stop + 4.0 {
            assert!(
                report.velocity_in_world[0].abs() < 0.2,
                "t = {t}: {:?}",
                report.velocity_in_world
            );
        }
    }
}

#[test]
fn two_crossing_walkers_keep_their_ids() {
    let mut tracker = Tracker::new(TrackingConfig::default());
    let mut noise = Noise::new(3);
    // A walks up-right, B down-right; they meet at (0, 6) at t = 2 s.
    let a = |t: f64| [-2.4 + 1.2 * t, 6.0 - 2.0 + 1.0 * t];
    let b = |t: f64| [-2.4 + 1.2 * t, 6.0 + 2.0 - 1.0 * t];
    let mut first = None;
    for k in 0..(4.0 * RATE) as usize {
        let t = k as f64 * DT;
        let (ca, cb) = (disc(a(t), 0.25, &mut noise), disc(b(t), 0.25, &mut noise));
        let reports = tracker.update(t, &[ca.observation(), cb.observation()], &visible);
        let ids = (reports[0].unwrap().track_id, reports[1].unwrap().track_id);
        let first = *first.get_or_insert(ids);
        assert_eq!(ids, first, "ids swapped or lost at t = {t:.3}");
    }
    assert_eq!(tracker.tracks().len(), 2);
    let [ta, tb] = [first.unwrap().0, first.unwrap().1].map(|id| tracker.track(id).unwrap());
    assert!((ta.velocity()[1] - 1.0).abs() < 0.2 && (tb.velocity()[1] + 1.0).abs() < 0.2);
}

/// A scan (361 beams over 180°, x forward) of a sensor at the world origin seeing an
/// occluder at 5 m over the bearings 90° ± `half_angle` and nothing else.
fn occluder_scan(half_angle: f64) -> Scan {
    let increment = std::f64::consts::PI / 360.0;
    let ranges = (0..361)
        .map(|i| {
            let bearing = -std::f64::consts::FRAC_PI_2 + i as f64 * increment;
            if (bearing - 0.0).abs() <= half_angle {
                5.0
            } else {
                f32::INFINITY
            }
        })
        .collect();
    Scan {
        angle_min: -std::f64::consts::FRAC_PI_2,
        angle_increment: increment,
        range_max: 80.0,
        ranges,
        ..Scan::default()
    }
}

/// A walker crossing behind a pole; returns the id before, the ids after, and the hidden
/// time.
fn walk_behind_occluder(hold: bool) -> (u64, Vec<u64>, f64) {
    let config = TrackingConfig::default();
    let mut tracker = Tracker::new(config.clone());
    let mut noise = Noise::new(4);
    // The sensor sits at the world origin facing +x... expressed through a non-trivial pose:
    // the world is rotated by 90°, so the sensor's x axis is the world's y axis.
    let world_from_sensor = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let half_angle = 3f64.to_radians();
    let scan = occluder_scan(half_angle);
    let scan_visibility = ScanVisibility::new(
        &scan,
        &world_from_sensor,
        config.visibility_margin,
        config.visibility_beams,
    );
    let pole = [0.0, 5.2];
    let walker = |t: f64| [-3.0 + 1.5 * t, 10.0];
    let mut before = None;
    let mut after = Vec::new();
    let mut hidden_time = 0.0;
    let mut seen_hidden = false;
    for k in 0..(4.0 * RATE) as usize {
        let t = k as f64 * DT;
        let centre = walker(t);
        // Hidden when any part of it is behind the occluder's wedge.
        let bearing_offset = centre[0].atan2(centre[1]).abs();
        let hidden = bearing_offset < half_angle + (0.25f64 / 10.0).atan();
        let pole_cluster = disc(pole, 0.2, &mut noise);
        let walker_cluster = disc(centre, 0.25, &mut noise);
        let mut observations = vec![pole_cluster.observation()];
        if !hidden {
            observations.push(walker_cluster.observation());
        }
        let reports = if hold {
            tracker.update(t, &observations, &scan_visibility)
        } else {
            tracker.update(t, &observations, &visible)
        };
        if hidden {
            hidden_time += DT;
            seen_hidden = true;
            if hold {
                let id = before.unwrap();
                let track = tracker.track(id).expect("held while hidden");
                assert!(track.is_held());
            }
        } else if let Some(report) = reports.get(1).copied().flatten() {
            if seen_hidden {
                after.push(report.track_id);
            } else {
                before = Some(report.track_id);
            }
        }
    }
    (before.unwrap(), after, hidden_time)
}

#[test]
fn a_walker_behind_an_occluder_for_a_second_survives_with_its_id() {
    let (before, after, hidden) = walk_behind_occluder(true);
    assert!(hidden >= 1.0, "hidden for {hidden} s only");
    assert!(!after.is_empty());
    assert!(
        after.iter().all(|&id| id == before),
        "{before} then {after:?}"
    );
}

#[test]
fn without_occlusion_reasoning_the_walker_gets_a_new_id() {
    // The control of the test above: the same scene with everything "visible" deletes the
    // track after `deletion_time`.
    let (before, after, _) = walk_behind_occluder(false);
    assert!(after.iter().all(|&id| id != before));
}

#[test]
fn scan_visibility_classifies_points() {
    let scan = occluder_scan(3f64.to_radians());
    let world_from_sensor = Pose2::new(1.0, 2.0, 0.5);
    let query = ScanVisibility::new(&scan, &world_from_sensor, 0.3, 1);
    let in_world = |p: [f64; 2]| world_from_sensor.transform_point(p);
    assert_eq!(
        query.visibility(in_world([10.0, 0.0])),
        Visibility::Occluded
    );
    assert_eq!(query.visibility(in_world([4.0, 0.0])), Visibility::Visible);
    assert_eq!(query.visibility(in_world([5.1, 0.0])), Visibility::Visible); // within the margin
    assert_eq!(query.visibility(in_world([10.0, 3.0])), Visibility::Visible);
    assert_eq!(
        query.visibility(in_world([-3.0, 0.5])),
        Visibility::OutOfView
    );
    assert_eq!(
        query.visibility(in_world([0.0, 90.0])),
        Visibility::OutOfView
    );
    let closure = |p: [f64; 2]| query.visibility(p);
    assert_eq!(
        closure.visibility(in_world([10.0, 0.0])),
        Visibility::Occluded
    );
}

#[test]
fn a_false_cluster_appearing_once_or_twice_never_confirms() {
    let mut tracker = Tracker::new(TrackingConfig::default());
    let mut noise = Noise::new(5);
    let mut false_ids = Vec::new();
    for k in 0..60usize {
        let t = k as f64 * DT;
        let pole = disc([3.0, 7.0], 0.2, &mut noise);
        let mut clusters = vec![pole];
        // Appears once at scan 10, and twice at scans 30 and 32, elsewhere.
        if k == 10 {
            clusters.push(disc([-4.0, 6.0], 0.3, &mut noise));
        }
        if k == 30 || k == 32 {
            clusters.push(disc([-2.0, 12.0], 0.3, &mut noise));
        }
        let observations: Vec<_> = clusters.iter().map(Cluster::observation).collect();
        let reports = tracker.update(t, &observations, &visible);
        for report in reports.iter().skip(1) {
            let report = report.unwrap();
            assert!(!report.confirmed);
            false_ids.push(report.track_id);
        }
    }
    assert_eq!(false_ids.len(), 3);
    for id in false_ids {
        assert!(tracker.track(id).is_none(), "track {id} is still alive");
    }
    assert_eq!(tracker.tracks().len(), 1);
    assert!(tracker.tracks()[0].is_confirmed());
    assert!(!tracker.is_moving(&tracker.tracks()[0]));
}

#[test]
fn a_small_cluster_continues_a_track_but_never_starts_one() {
    let mut tracker = Tracker::new(TrackingConfig::default());
    let mut noise = Noise::new(6);
    let one_point = |p: [f64; 2], noise: &mut Noise| Cluster::new(vec![noise.jitter(p)]);
    // Alone, a two-point cluster starts nothing.
    let lonely = Cluster::new(vec![[1.0, 9.0], [1.1, 9.0]]);
    assert!(tracker.update(0.0, &[lonely.observation()], &visible)[0].is_none());
    assert!(tracker.tracks().is_empty());
    // A walker, then seen as a single return for a few scans: the same track.
    let walker = |t: f64| [-2.0 + 1.2 * t, 8.0];
    let mut ids = Vec::new();
    for k in 1..60usize {
        let t = k as f64 * DT;
        let cluster = if (30..40).contains(&k) {
            one_point(walker(t), &mut noise)
        } else {
            disc(walker(t), 0.25, &mut noise)
        };
        let report = tracker.update(t, &[cluster.observation()], &visible)[0].unwrap();
        if (30..40).contains(&k) {
            assert_eq!(report.measurement, Measurement::Centroid);
        }
        ids.push(report.track_id);
    }
    assert!(ids.iter().all(|&id| id == ids[0]));
}

/// A static wall at y = 6 whose visible part is `[x0 + slide·t, x0 + slide·t + length]`.
fn sliding_wall(t: f64, slide: f64, noise: &mut Noise) -> Cluster {
    let start = -6.0 + slide * t;
    let points = (0..=80)
        .map(|i| noise.jitter([start + 0.1 * i as f64, 6.0]))
        .collect();
    Cluster::new(points)
}

fn wall_and_walker(config: TrackingConfig) -> (Vec<TrackReport>, Vec<(f64, TrackReport)>) {
    let mut tracker = Tracker::new(config);
    let mut noise = Noise::new(7);
    let mut wall_reports = Vec::new();
    let mut walker_reports = Vec::new();
    for k in 0..(6.0 * RATE) as usize {
        let t = k as f64 * DT;
        let wall = sliding_wall(t, 5.0, &mut noise);
        let walker = disc([4.0 - 1.2 * t, 3.0], 0.25, &mut noise);
        let reports = tracker.update(t, &[wall.observation(), walker.observation()], &visible);
        wall_reports.push(reports[0].unwrap());
        walker_reports.push((t, reports[1].unwrap()));
    }
    (wall_reports, walker_reports)
}

#[test]
fn a_static_wall_with_a_sliding_visible_extent_is_never_moving_a_walker_is() {
    let (wall, walker) = wall_and_walker(TrackingConfig::default());
    let id = wall[0].track_id;
    for report in &wall {
        assert_eq!(report.track_id, id);
        assert!(
            !report.moving,
            "wall called moving: score {}",
            report.motion_score
        );
    }
    // Across the wall it is known to be still.
    let last = wall.last().unwrap();
    assert!(last.velocity_in_world[1].abs() < 0.2);
    assert!(last.velocity_covariance[1][1] < 0.1);
    // The walker (1.2 m/s) is moving within one second and stays so.
    let walker_id = walker[0].1.track_id;
    for (t, report) in &walker {
        assert_eq!(report.track_id, walker_id);
        if *t >= 1.0 {
            assert!(
                report.moving,
                "walker not moving at t = {t}: {}",
                report.motion_score
            );
        }
    }
    assert!((walker.last().unwrap().1.velocity_in_world[0] + 1.2).abs() < 0.2);
}

/// Scans until a car moving at `speed` along its length (seen as an L) is called moving.
fn scans_until_moving(config: TrackingConfig, speed: f64) -> Option<usize> {
    let mut tracker = Tracker::new(config);
    let mut noise = Noise::new(10);
    (0..(3.0 * RATE) as usize).find(|&k| {
        let t = k as f64 * DT;
        let cluster = car([-12.0 + speed * t, 7.0], &mut noise);
        tracker.update(t, &[cluster.observation()], &visible)[0]
            .unwrap()
            .moving
    })
}

#[test]
fn the_centroid_alone_is_pulled_by_the_slide_and_slow_on_cars() {
    // The controls of the test above: without the shape-aware measurement (eq. 2 centroid
    // and covariance), the wall's velocity estimate follows its sliding centroid...
    let mut centroid_only = TrackingConfig::default();
    centroid_only.shape.enabled = false;
    let (wall, _) = wall_and_walker(centroid_only.clone());
    let (shaped, _) = wall_and_walker(TrackingConfig::default());
    let (centroid_last, shaped_last) = (wall.last().unwrap(), shaped.last().unwrap());
    assert!(centroid_last.velocity_in_world[0] > 2.0);
    assert!(shaped_last.velocity_in_world[0].abs() < 0.5);
    // ...and a car's extent (eq. 2) makes its velocity uncertain for longer.
    let with_shape = scans_until_moving(TrackingConfig::default(), 1.5);
    let without = scans_until_moving(centroid_only, 1.5);
    assert!(with_shape.unwrap() < 20);
    assert!(without.is_none_or(|k| k > 2 * with_shape.unwrap()));
}

/// Clusters of a scan's returns in the world frame: consecutive returns farther apart
/// than 1 m split (a stand-in for the pipeline's segmentation).
fn scan_clusters(scan: &Scan, world_from_sensor: &Pose2) -> Vec<Cluster> {
    let mut clusters: Vec<Vec<[f64; 2]>> = Vec::new();
    let mut previous: Option<[f64; 2]> = None;
    for r in scan.returns() {
        let p = world_from_sensor.transform_point(r.point_in_sensor);
        match (previous, clusters.last_mut()) {
            (Some(q), Some(last)) if (p[0] - q[0]).hypot(p[1] - q[1]) < 1.0 => last.push(p),
            _ => clusters.push(vec![p]),
        }
        previous = Some(p);
    }
    clusters.into_iter().map(Cluster::new).collect()
}

/// A 12 m bus passing side-on at 6 m/s, 6 m in front of a stopped sensor, in front of a
/// wall 20 m away that runs beyond the 40 m range limit; scans ray cast. Returns, per
/// scan, the bus's report and the wall fragments' reports.
fn bus_passing(config: TrackingConfig) -> Vec<(f64, TrackReport, Vec<TrackReport>)> {
    let mut tracker = Tracker::new(config.clone());
    let world_from_sensor = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let wall = Segment {
        a: [-100.0, 20.0],
        b: [100.0, 20.0],
    };
    (0..(1.0 * RATE) as usize)
        .map(|k| {
            let t = k as f64 * DT;
            let mut world = box_segments([-6.0 + 6.0 * t, 6.0], [12.0, 2.5]);
            world.push(wall);
            let scan = cast_scan(world_from_sensor, &world, 361, 40.0, t);
            let visibility = ScanVisibility::new(
                &scan,
                &world_from_sensor,
                config.visibility_margin,
                config.visibility_beams,
            );
            let clusters = scan_clusters(&scan, &world_from_sensor);
            let observations: Vec<_> = clusters.iter().map(Cluster::observation).collect();
            let reports = tracker.update(t, &observations, &visibility);
            let mut bus = None;
            let mut walls = Vec::new();
            for (cluster, report) in clusters.iter().zip(reports) {
                let Some(report) = report else { continue };
                if cluster.mean[1] < 10.0 {
                    assert!(bus.is_none(), "the bus is one cluster");
                    bus = Some(report);
                } else {
                    walls.push(report);
                }
            }
            (t, bus.unwrap(), walls)
        })
        .collect()
}

#[test]
fn a_side_on_bus_is_measured_by_its_true_ends_a_cut_wall_is_not() {
    let frames = bus_passing(TrackingConfig::default());
    let bus_id = frames[0].1.track_id;
    let mut moving_from = None;
    for (t, bus, walls) in &frames {
        assert_eq!(bus.track_id, bus_id);
        // Only the long side is in view: the alignment alone says nothing along it.
        if bus.moving && moving_from.is_none() {
            moving_from = Some(*t);
        }
        for wall in walls {
            assert!(!wall.moving, "wall fragment moving at t = {t}: {wall:?}");
        }
    }
    let moving_from = moving_from.expect("the bus is called moving");
    assert!(moving_from < 0.5, "moving from t = {moving_from}");
    let last = &frames.last().unwrap().1;
    assert!(
        last.moving && (last.velocity_in_world[0] - 6.0).abs() < 0.5,
        "{last:?}"
    );
    // The wall stays still however the points are subsampled.
    for max_points in [8, 16, 32] {
        for normal_points in [16, 64] {
            let mut config = TrackingConfig::default();
            config.shape.max_points = max_points;
            config.shape.normal_points = normal_points;
            for (t, bus, walls) in bus_passing(config) {
                assert!(
                    walls.iter().all(|w| !w.moving),
                    "{max_points}/{normal_points}: wall moving at t = {t}"
                );
                if t > 0.5 {
                    assert!(bus.moving, "{max_points}/{normal_points}: bus at t = {t}");
                }
            }
        }
    }
    // The control: without the end measurement the bus's motion along its side is unknown.
    let mut no_ends = TrackingConfig::default();
    no_ends.shape.ends = false;
    assert!(bus_passing(no_ends).iter().all(|(_, bus, _)| !bus.moving));
}

// ---------------------------------------------------------------------------------------
// Configuration.

#[test]
fn tracking_config_defaults_presets_and_validation() {
    assert!(DetectorConfig::default().tracking.enabled);
    assert!(!DetectorConfig::paper().tracking.enabled);
    let mut paper_enabled = DetectorConfig::paper().tracking;
    paper_enabled.enabled = true;
    assert_eq!(paper_enabled, TrackingConfig::default());
    let config = DetectorConfig::from_ron_str(
        "(tracking: (acceleration_sigma: 1.5, shape: (max_points: 24)))",
        "t.ron",
    )
    .unwrap();
    assert_eq!(config.tracking.acceleration_sigma, 1.5);
    assert_eq!(config.tracking.shape.max_points, 24);
    assert_eq!(config.tracking.confirmation_hits, 3);
    assert!(DetectorConfig::from_ron_str("(tracking: (acceleration: 1.5))", "t.ron").is_err());
    for bad in [
        "(tracking: (gate_certainty: 1.0))",
        "(tracking: (confirmation_hits: 6, confirmation_window: 5))",
        "(tracking: (confirmation_window: 65, confirmation_hits: 3))",
        "(tracking: (min_measurement_sigma: 0.0))",
        "(tracking: (shape: (min_overlap: 1.5)))",
    ] {
        assert!(DetectorConfig::from_ron_str(bad, "t.ron").is_err(), "{bad}");
    }
    // χ²₂ quantile of 0.99: −2 ln 0.01.
    assert!((TrackingConfig::default().motion_threshold() - 9.2103).abs() < 1e-3);
}

#[test]
fn disabled_tracking_reports_nothing() {
    let mut tracker = Tracker::new(DetectorConfig::paper().tracking);
    let cluster = car([0.0, 8.0], &mut Noise::new(8));
    assert!(tracker.update(0.0, &[cluster.observation()], &visible)[0].is_none());
    assert!(tracker.tracks().is_empty());
}

// ---------------------------------------------------------------------------------------
// Hungarian assignment against brute force.

/// (pairs, cost) of the best assignment by exhaustive search: most pairs, then least cost.
fn brute_force(costs: &[Option<f64>], rows: usize, cols: usize) -> (usize, f64) {
    #[allow(clippy::too_many_arguments)]
    fn search(
        row: usize,
        used: &mut Vec<bool>,
        costs: &[Option<f64>],
        rows: usize,
        cols: usize,
        pairs: usize,
        cost: f64,
        best: &mut (usize, f64),
    ) {
        if row == rows {
            if pairs > best.0 || (pairs == best.0 && cost < best.1) {
                *best = (pairs, cost);
            }
            return;
        }
        search(row + 1, used, costs, rows, cols, pairs, cost, best);
        for c in 0..cols {
            if let Some(value) = costs[row * cols + c]
                && !used[c]
            {
                used[c] = true;
                search(
                    row + 1,
                    used,
                    costs,
                    rows,
                    cols,
                    pairs + 1,
                    cost + value,
                    best,
                );
                used[c] = false;
            }
        }
    }
    let mut best = (0, 0.0);
    search(
        0,
        &mut vec![false; cols],
        costs,
        rows,
        cols,
        0,
        0.0,
        &mut best,
    );
    best
}

fn evaluate(costs: &[Option<f64>], cols: usize, assignment: &[Option<usize>]) -> (usize, f64) {
    let mut used = vec![false; cols];
    let mut total = (0, 0.0);
    for (r, column) in assignment.iter().enumerate() {
        if let Some(c) = column {
            assert!(!used[*c], "column {c} used twice");
            used[*c] = true;
            total.0 += 1;
            total.1 += costs[r * cols + c].expect("a forbidden pair was chosen");
        }
    }
    total
}

fn cost_matrix() -> impl Strategy<Value = (usize, usize, Vec<Option<f64>>)> {
    (0usize..=5, 0usize..=5).prop_flat_map(|(rows, cols)| {
        let entry = prop_oneof![
            1 => Just(None),
            3 => (0u32..20).prop_map(|v| Some(f64::from(v) * 0.5)),
        ];
        (
            Just(rows),
            Just(cols),
            proptest::collection::vec(entry, rows * cols),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn hungarian_equals_brute_force((rows, cols, costs) in cost_matrix()) {
        let (pairs, cost) = brute_force(&costs, rows, cols);
        let dense = min_cost_assignment(&costs, rows, cols);
        prop_assert_eq!(dense.len(), rows);
        let (dense_pairs, dense_cost) = evaluate(&costs, cols, &dense);
        prop_assert_eq!(dense_pairs, pairs);
        prop_assert!((dense_cost - cost).abs() < 1e-9, "{} vs {}", dense_cost, cost);
        // The sparse, per-component form gives the same optimum.
        let sparse: Vec<(usize, usize, f64)> = (0..rows)
            .flat_map(|r| (0..cols).map(move |c| (r, c)))
            .filter_map(|(r, c)| costs[r * cols + c].map(|v| (r, c, v)))
            .collect();
        let chosen = gated_assignment(rows, cols, &sparse);
        let mut as_rows = vec![None; rows];
        for (r, c) in chosen {
            prop_assert!(as_rows[r].is_none());
            as_rows[r] = Some(c);
        }
        let (sparse_pairs, sparse_cost) = evaluate(&costs, cols, &as_rows);
        prop_assert_eq!(sparse_pairs, pairs);
        prop_assert!((sparse_cost - cost).abs() < 1e-9);
        // Deterministic.
        prop_assert_eq!(min_cost_assignment(&costs, rows, cols), dense);
    }
}

// ---------------------------------------------------------------------------------------
// Cost.

#[test]
fn fifty_tracks_and_fifty_observations_update_quickly() {
    let mut tracker = Tracker::new(TrackingConfig::default());
    let mut noise = Noise::new(9);
    let centre = |i: usize, t: f64| {
        let (row, col) = ((i / 10) as f64, (i % 10) as f64);
        [-20.0 + 4.0 * col + 1.0 * t, 5.0 + 4.0 * row]
    };
    let frames = 200usize;
    let mut clusters_per_frame = Vec::new();
    for k in 0..frames {
        let t = k as f64 * DT;
        clusters_per_frame.push(
            (0..50)
                .map(|i| disc(centre(i, t), 0.25, &mut noise))
                .collect::<Vec<_>>(),
        );
    }
    let start = std::time::Instant::now();
    for (k, clusters) in clusters_per_frame.iter().enumerate() {
        let observations: Vec<_> = clusters.iter().map(Cluster::observation).collect();
        let reports = tracker.update(k as f64 * DT, &observations, &visible);
        assert!(reports.iter().all(Option::is_some));
    }
    let per_update = start.elapsed().as_secs_f64() / frames as f64;
    println!(
        "tracker update, 50 tracks × 50 observations: {:.1} µs",
        per_update * 1e6
    );
    assert_eq!(tracker.tracks().len(), 50);
    // Generous: debug-ish test profile on a shared machine (the release figure is in the
    // report).
    assert!(per_update < 5e-3);
}
