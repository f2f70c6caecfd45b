//! Scan-to-scan registration scored against reference relative poses (shared by the
//! real-data test and the `intel_registration` example).

use detector::config::{InitialGuess, RegistrationConfig};
use detector::register::{ReferenceScan, register, register_with_prior};
use detector::scan::{Pose2, wrap_angle};
use urbanscan_io::RecordedScan;

/// Outcome of registering every consecutive pair of a recording.
#[derive(Clone, Debug, Default)]
pub struct PairScores {
    /// Pairs with a reference relative pose.
    pub pairs: usize,
    /// Pairs within the tolerance.
    pub within: usize,
    /// Pairs that reported convergence.
    pub converged: usize,
    /// Mean ICP iterations.
    pub mean_iterations: f64,
    /// Median translation error, metres.
    pub median_translation_error: f64,
    /// Median rotation error, radians.
    pub median_rotation_error: f64,
    /// 95th percentile translation error, metres.
    pub p95_translation_error: f64,
    /// 95th percentile rotation error, radians.
    pub p95_rotation_error: f64,
    /// Pairs whose estimate came from the global alignment.
    pub global_alignments: usize,
    /// Translation error of each scored pair, metres, in order (with the pair's k).
    pub translation_errors: Vec<(usize, f64)>,
}

impl PairScores {
    /// Fraction of pairs within the tolerance.
    pub fn fraction_within(&self) -> f64 {
        self.within as f64 / self.pairs.max(1) as f64
    }
}

/// Registers scan k against scan k − 1 for every k and counts the pairs whose estimate is
/// within `translation_tolerance` (m) and `rotation_tolerance` (rad) of
/// `reference_pose[k−1]⁻¹ ∘ reference_pose[k]`.
///
/// The prior's spread is passed as the pipeline does: unknown (`+inf`, so the global
/// alignment runs when enabled) without a prior, at the first pair and after a failed
/// registration; otherwise three RMS deviations of the converged estimates from their
/// guesses (translation + 10 m × rotation), as the pipeline does. Configurations without
/// the global alignment and failure detection (the paper preset) call [`register`] (the
/// gate starts at the maximum correspondence distance), as before.
pub fn score_pairs(
    scans: &[RecordedScan],
    config: &RegistrationConfig,
    translation_tolerance: f64,
    rotation_tolerance: f64,
) -> PairScores {
    let points: Vec<Vec<[f64; 2]>> = scans
        .iter()
        .map(|s| s.scan.returns().iter().map(|r| r.point_in_sensor).collect())
        .collect();
    let mut scores = PairScores::default();
    let mut translation_errors = Vec::new();
    let mut rotation_errors = Vec::new();
    let mut iterations = 0u64;
    let mut last_motion = Pose2::IDENTITY;
    let mut lost = true;
    let (mut deviation_sq, mut deviations) = (0.0f64, 0u32);
    for k in 1..scans.len() {
        let (previous, current) = (&scans[k - 1], &scans[k]);
        let guess = match config.initial_guess {
            InitialGuess::Identity => Pose2::IDENTITY,
            InitialGuess::ConstantVelocity => last_motion,
            InitialGuess::Odometry => match (previous.scan.odometry, current.scan.odometry) {
                (Some(a), Some(b)) => Pose2::relative(&a, &b),
                _ => last_motion,
            },
        };
        let reference = ReferenceScan::new(&points[k - 1], config);
        let robust = config.global_alignment.enabled || config.failure.enabled;
        let registration = if !robust {
            register(&reference, &points[k], guess, config)
        } else {
            let (guess_used, spread) = match config.initial_guess {
                InitialGuess::Identity => (Pose2::IDENTITY, f64::INFINITY),
                InitialGuess::ConstantVelocity if lost || deviations == 0 => {
                    (Pose2::IDENTITY, f64::INFINITY)
                }
                InitialGuess::ConstantVelocity => {
                    (guess, 3.0 * (deviation_sq / f64::from(deviations)).sqrt())
                }
                InitialGuess::Odometry => (guess, config.max_correspondence_distance),
            };
            let registration =
                register_with_prior(&reference, &points[k], guess_used, spread, config);
            if let Some(r) = registration.filter(|r| r.converged)
                && !lost
                && config.initial_guess != InitialGuess::Identity
            {
                let d = Pose2::relative(&guess_used, &r.previous_from_current);
                let e = d.translation_norm() + 10.0 * d.theta.abs();
                deviation_sq += e * e;
                deviations += 1;
            }
            lost = !registration.is_some_and(|r| r.converged);
            if lost {
                (deviation_sq, deviations) = (0.0, 0);
            }
            registration
        };
        let estimate = registration.map_or(guess, |r| r.previous_from_current);
        last_motion = estimate;
        if let Some(r) = registration {
            iterations += u64::from(r.iterations);
            scores.converged += usize::from(r.converged);
            scores.global_alignments += usize::from(r.global_alignment);
        }
        let (Some(a), Some(b)) = (previous.reference_pose, current.reference_pose) else {
            continue;
        };
        let truth = Pose2::relative(&a, &b);
        let translation_error = (estimate.x - truth.x).hypot(estimate.y - truth.y);
        let rotation_error = wrap_angle(estimate.theta - truth.theta).abs();
        scores.pairs += 1;
        if translation_error < translation_tolerance && rotation_error < rotation_tolerance {
            scores.within += 1;
        }
        translation_errors.push(translation_error);
        scores.translation_errors.push((k, translation_error));
        rotation_errors.push(rotation_error);
    }
    let median = |values: &mut Vec<f64>| {
        values.sort_by(f64::total_cmp);
        values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
    };
    scores.median_translation_error = median(&mut translation_errors);
    scores.median_rotation_error = median(&mut rotation_errors);
    let p95 = |values: &[f64]| {
        values
            .get((values.len() * 95 / 100).min(values.len().saturating_sub(1)))
            .copied()
            .unwrap_or(f64::NAN)
    };
    scores.p95_translation_error = p95(&translation_errors);
    scores.p95_rotation_error = p95(&rotation_errors);
    scores.mean_iterations = iterations as f64 / (scans.len().saturating_sub(1)).max(1) as f64;
    scores
}
