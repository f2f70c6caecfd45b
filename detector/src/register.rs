//! Scan registration by the Iterative Closest Point algorithm (Sections II-B and III-A).
//!
//! Scan k (the *current* point set, `P = {bᵢ}` in the paper) is aligned to scan k − 1 (the
//! *reference* `X = {aᵢ}`, held fixed). Each iteration maps the current points into the
//! reference frame with the current estimate, pairs each with its nearest reference point
//! (kiddo k-d tree), rejects outlier pairs and solves for the rigid motion that minimises
//! the squared error of the remaining pairs. Iterations stop when an update moves the
//! estimate by less than the translation and rotation epsilons (converged) or at the
//! iteration cap.
//!
//! * **Point-to-point** (the paper): the closed-form least-squares rotation and translation
//!   of the paired points. The paper uses Horn's unit-quaternion method; for planar motion
//!   the quaternion is a rotation about z and the method reduces to this closed form,
//!   `θ = atan2(Σ q'ᵢ × a'ᵢ, Σ q'ᵢ · a'ᵢ)` over centred pairs and `t = ā − R(θ) q̄`: the
//!   two give the same minimiser.
//! * **Point-to-line** (beyond the paper): Gauss–Newton on the distance of each paired
//!   point to the tangent line of its reference point (normals fitted to neighbouring
//!   returns of the reference scan); a reference point without a normal contributes a
//!   point-to-point residual.
//!
//! Outlier rejection is adaptive: pairs farther apart than
//! `clamp(factor × median distance, floor, max)` are dropped each iteration, the floor
//! starting at the expected error of the initial guess (`max` when unknown) and halving
//! each iteration down to `min`.
//!
//! The initial guess comes from the caller (identity, constant velocity or odometry; see
//! [`crate::config::InitialGuess`]). An optional correlative *coarse search* over a grid of
//! rotations and translations around it finds large motions before ICP refines them.
//!
//! `rmse` is the root mean square of the inlier pairs' errors in the metric minimised:
//! point-to-point distances, or point-to-line distances for point-to-line ICP.
//!
//! The result also reports the geometry's *degeneracy*: the ratio of the smallest to the
//! largest eigenvalue of `Σ nᵢ nᵢᵀ` over the inlier pairs' reference normals, the
//! translational block of the point-to-line Hessian (near 0 in a bare corridor, where
//! motion along the walls is unobservable).
//!
//! Beyond the paper (each behind a [`RegistrationConfig`] field; [`crate::DetectorConfig::paper`]
//! turns them all off and reproduces the registrations above exactly):
//!
//! * **Degeneracy-aware solving** (solution remapping, Zhang, Kaess and Singh, "On
//!   Degeneracy of Optimization-based State Estimation Problems", ICRA 2016): each
//!   Gauss–Newton step is solved in the eigenbasis of the 3×3 Hessian and is zero along
//!   eigenvectors whose eigenvalue is below `degeneracy_eigenvalue_threshold`, so the
//!   estimate keeps the initial guess's component where the geometry says nothing (along a
//!   street's facades), instead of drifting to zero motion.
//! * **Convergence on a two-state cycle** (`cycle_convergence`): when the estimate comes
//!   back to within the epsilons of where it was two iterations before, by steps of at
//!   most three epsilons, a nearest-neighbour pairing is flipping back and forth; the
//!   iteration stops there, converged, at the midpoint of the two states. The paper's rule
//!   ran such a settled estimate to the iteration cap and reported it unconverged.
//! * **Normals of surfaces at grazing angles**: the neighbour distance limit grows with range
//!   (`normal_range_factor`), so that returns metres apart far down a facade still get a
//!   normal (a thin fit only) and are not left to point-to-point residuals, which favour zero
//!   motion along the facade.
//! * **Global alignment and failure detection**: without a prior (an infinite
//!   `prior_spread`) the motion is first searched by multi-resolution correlative matching
//!   ([`crate::align`]) and refined by ICP. At the pipeline's start-up (nothing registered
//!   before, so no motion to hold), the search's few best distinct optima
//!   ([`crate::align::align_candidates`]) are each refined and the one the most objects
//!   support is kept: the search's optimum unless fewer than `min_objects` objects support
//!   it along some direction, in which case the candidate whose least-supported direction
//!   has the most supporting objects (at least `min_objects`), then the most in all, then
//!   the best correlative score. Points alone would favour the many returns of a platoon
//!   ahead over the few poles and building ends, and the constant-velocity prior then
//!   holds that motion for seconds. With a prior, the ICP result is checked
//!   (convergence, inlier fraction, RMSE, plausible motion, jump against the prior's expected
//!   error); a suspicious one is compared, by the correlative score, with global alignments
//!   around the prior and around no motion, and the better kept. A registration still
//!   implausible is reported with `converged = false` (the pipeline then resets its velocity
//!   prior and re-acquires).
//! * **Covariance**: the residual variance times the inverse Hessian at the solution, the
//!   prior's variance along degenerate directions, and the least-constrained direction.
//! * **Object consensus** ([`crate::consensus`]): after ICP each segment of the scan votes
//!   once for the correction it supports, and directions fewer than two objects constrain
//!   keep the prior, so that a car pacing the ego does not carry the estimate with it.

use std::cell::OnceCell;

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use crate::align::{
    Candidates, LikelihoodGrid, align, align_candidates, sample_points, sample_points_by_normal,
};
use crate::config::{CoarseSearchConfig, GlobalAlignmentConfig, IcpMethod, RegistrationConfig};
use crate::consensus;
use crate::result::Registration;
use crate::scan::{Pose2, wrap_angle};
use crate::spatial::PointTree;

/// A scan prepared as the fixed side of a registration: its points, a k-d tree over them
/// and their normals. Built once per scan and reused when the next scan arrives.
pub struct ReferenceScan {
    points: Vec<[f64; 2]>,
    normals: Vec<Option<[f64; 2]>>,
    tree: PointTree,
    /// The settings the likelihood grid is built with (when global alignment is enabled).
    grid_settings: Option<GridSettings>,
    /// The likelihood grid of the global alignment, built on first use: most pairs never
    /// need it (only without a prior, after a failure, or when prior and data disagree).
    grid: OnceCell<Option<LikelihoodGrid>>,
}

/// What [`ReferenceScan::grid`] needs from the configuration to build the grid later.
struct GridSettings {
    normal_max_distance: f64,
    normal_range_factor: f64,
    global_alignment: GlobalAlignmentConfig,
}

impl ReferenceScan {
    /// Prepares `points_in_order` (the returns of one scan, in beam order: normals are
    /// fitted to up to `config.normal_neighbours` returns on each side within
    /// `config.normal_max_distance`).
    pub fn new(points_in_order: &[[f64; 2]], config: &RegistrationConfig) -> ReferenceScan {
        let points: Vec<[f64; 2]> = points_in_order
            .iter()
            .copied()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .collect();
        let normals = fit_normals(
            &points,
            config.normal_neighbours,
            config.normal_max_distance,
            config.normal_range_factor,
        );
        let tree = PointTree::new(&points);
        let grid_settings = config.global_alignment.enabled.then(|| GridSettings {
            normal_max_distance: config.normal_max_distance,
            normal_range_factor: config.normal_range_factor,
            global_alignment: config.global_alignment.clone(),
        });
        ReferenceScan {
            points,
            normals,
            tree,
            grid_settings,
            grid: OnceCell::new(),
        }
    }

    /// The likelihood grid of the global alignment (None when it is disabled or there is
    /// nothing to rasterise), built on first use.
    fn grid(&self) -> Option<&LikelihoodGrid> {
        let settings = self.grid_settings.as_ref()?;
        self.grid
            .get_or_init(|| {
                // Consecutive returns on one surface: both with a normal, the normals
                // within 30°, closer than the normals' neighbour limit.
                let linked: Vec<bool> = self
                    .points
                    .windows(2)
                    .zip(self.normals.windows(2))
                    .map(|(p, n)| match (p, n) {
                        ([a, b], [Some(m), Some(n)]) => {
                            let limit = settings.normal_max_distance.max(
                                settings.normal_range_factor * (a[0] * a[0] + a[1] * a[1]).sqrt(),
                            );
                            (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) <= limit * limit
                                && (m[0] * n[0] + m[1] * n[1]).abs() > 30f64.to_radians().cos()
                        }
                        _ => false,
                    })
                    .collect();
                LikelihoodGrid::new(&self.points, &linked, &settings.global_alignment)
            })
            .as_ref()
    }

    /// Number of reference points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether there is no reference point.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The reference points.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }
}

/// Unit normal of each point from a line fit (principal axis) to its neighbours in order;
/// `None` where fewer than two points are close enough.
fn fit_normals(
    points: &[[f64; 2]],
    neighbours: usize,
    max_distance: f64,
    range_factor: f64,
) -> Vec<Option<[f64; 2]>> {
    (0..points.len())
        .map(|index| {
            let centre = points.get(index)?;
            let range_limit = if range_factor > 0.0 {
                range_factor * (centre[0] * centre[0] + centre[1] * centre[1]).sqrt()
            } else {
                0.0
            };
            let widened = range_limit > max_distance;
            let limit = if widened { range_limit } else { max_distance };
            let max_distance_sq = limit * limit;
            let start = index.saturating_sub(neighbours);
            let end = (index + neighbours + 1).min(points.len());
            let window = points.get(start..end)?;
            let near = || {
                window.iter().filter(|p| {
                    let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
                    dx * dx + dy * dy <= max_distance_sq
                })
            };
            let count = near().count();
            if count < 2 {
                return None;
            }
            let n = count as f64;
            let (sx, sy) = near().fold((0.0, 0.0), |(sx, sy), p| (sx + p[0], sy + p[1]));
            let (mx, my) = (sx / n, sy / n);
            let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
            for p in near() {
                let (dx, dy) = (p[0] - mx, p[1] - my);
                xx += dx * dx;
                xy += dx * dy;
                yy += dy * dy;
            }
            if widened && count >= 3 {
                // A thin fit only: the smallest scatter eigenvalue under 1 % of the
                // largest (perpendicular spread under a tenth of the spread along it).
                let half_trace = 0.5 * (xx + yy);
                let radius = (0.25 * (xx - yy) * (xx - yy) + xy * xy).sqrt();
                if half_trace - radius > 0.01 * (half_trace + radius) {
                    return None;
                }
            }
            let tangent_angle = 0.5 * (2.0 * xy).atan2(xx - yy);
            let (s, c) = tangent_angle.sin_cos();
            Some([-s, c])
        })
        .collect()
}

/// One nearest-neighbour pair: current point (mapped into the reference frame by the
/// current estimate), its reference point and the pair's error (point-to-point distance,
/// or point-to-line distance for the point-to-line method).
#[derive(Clone, Copy)]
struct Pair {
    /// Index of the current point.
    current: usize,
    current_in_reference: [f64; 2],
    reference: usize,
    distance: f64,
}

/// Registers `current` (points of scan k in its sensor frame, any order) against
/// `reference` (scan k − 1) starting from `initial` (a guess of `previous_from_current`).
///
/// Returns `None` when either side has fewer points than `config.min_correspondences`
/// (nothing to register). Otherwise the estimate, with `converged = false` when the
/// iteration cap was reached or too few inliers remained.
pub fn register(
    reference: &ReferenceScan,
    current: &[[f64; 2]],
    initial: Pose2,
    config: &RegistrationConfig,
) -> Option<Registration> {
    register_with_prior(
        reference,
        current,
        initial,
        config.max_correspondence_distance,
        config,
    )
}

/// [`register`] with the expected error of the initial guess, `prior_spread` (metres): the
/// outlier gate's floor starts there (clamped to the correspondence distance bounds)
/// instead of at the maximum correspondence distance. A trusted guess thus never admits
/// the pairs of an object that moves with the sensor (a car ahead), which a wide first
/// gate would let pull the estimate towards its motion.
pub fn register_with_prior(
    reference: &ReferenceScan,
    current: &[[f64; 2]],
    initial: Pose2,
    prior_spread: f64,
    config: &RegistrationConfig,
) -> Option<Registration> {
    let hold = (prior_spread.is_finite() && initial.is_finite()).then_some(initial);
    register_with_hold(reference, current, initial, prior_spread, hold, config)
}

/// [`register_with_prior`] with the motion the object consensus keeps along directions
/// too few objects constrain ([`crate::config::ConsensusConfig::min_objects`]), `hold`:
/// [`register_with_prior`] passes the initial guess when it is trusted (a finite
/// `prior_spread`) and nothing otherwise; after a failure the pipeline passes the last
/// motion registered from a trusted prior, so that a re-acquisition in a corridor does not
/// take an arbitrary speed along it.
pub fn register_with_hold(
    reference: &ReferenceScan,
    current: &[[f64; 2]],
    initial: Pose2,
    prior_spread: f64,
    hold: Option<Pose2>,
    config: &RegistrationConfig,
) -> Option<Registration> {
    register_with_hold_voting(
        reference,
        current,
        initial,
        prior_spread,
        hold,
        Sequence {
            prior_votes: true,
            start_up: false,
        },
        config,
    )
    .map(|(registration, _)| registration)
}

/// What the pipeline knows of the sequence a registration belongs to.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sequence {
    /// A trusted prior also votes in the fine consensus
    /// ([`crate::config::ConsensusConfig::fine_prior_weight`]).
    pub prior_votes: bool,
    /// The first registration of the sequence (nothing registered before, so no motion to
    /// hold): without a prior, the global alignment's candidates
    /// ([`crate::config::GlobalAlignmentConfig::candidates`]) are weighed by their object
    /// support.
    pub start_up: bool,
}

/// [`register_with_hold`] within a sequence ([`Sequence`]). Also returns the fine vote's
/// correction without the prior minus the one with it (metres; zero when they agree or the
/// prior does not vote).
pub(crate) fn register_with_hold_voting(
    reference: &ReferenceScan,
    current: &[[f64; 2]],
    initial: Pose2,
    prior_spread: f64,
    hold: Option<Pose2>,
    sequence: Sequence,
    config: &RegistrationConfig,
) -> Option<(Registration, [f64; 2])> {
    let Sequence {
        prior_votes,
        start_up,
    } = sequence;
    let vote_prior = (prior_votes
        && config.consensus.fine_prior_weight > 0.0
        && prior_spread.is_finite()
        && prior_spread <= config.consensus.hold_max_spread
        && initial.is_finite())
    .then_some((initial, config.consensus.fine_prior_weight));
    let gate_start = if prior_spread.is_finite() {
        prior_spread.clamp(
            config.min_correspondence_distance,
            config
                .max_correspondence_distance
                .max(config.min_correspondence_distance),
        )
    } else {
        config.max_correspondence_distance
    };
    let min_pairs = config.min_correspondences.max(3);
    let current: Vec<[f64; 2]> = current
        .iter()
        .copied()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    if reference.len() < min_pairs || current.len() < min_pairs {
        return None;
    }
    let mut estimate = if initial.is_finite() {
        initial
    } else {
        Pose2::IDENTITY
    };
    // A prior that predicts poorly (a robot turning on the spot, read at 5 Hz) is not
    // held: only one whose recent error is within `hold_max_spread`, or the fallback of a
    // re-acquisition.
    let prior = hold.filter(|hold| {
        hold.is_finite()
            && (prior_spread.is_infinite() || prior_spread <= config.consensus.hold_max_spread)
    });
    if config.coarse_search.enabled {
        estimate = coarse_search(reference, &current, estimate, &config.coarse_search);
    }
    let global = &config.global_alignment;
    if !global.enabled {
        let solved = icp(
            reference,
            &current,
            estimate,
            gate_start,
            prior_spread,
            vote_prior,
            config,
        );
        let mut registration = solved.registration;
        if config.failure.enabled {
            registration.converged &= plausible(&registration, config);
        }
        return Some((
            hold_weak_directions(registration, solved.support, prior, config),
            solved.disagrees,
        ));
    }
    // The grid and the current scan's samples are only built when an alignment or a
    // correlative score is needed (a minority of pairs).
    let samples = OnceCell::new();
    let samples = || {
        samples.get_or_init(|| {
            if global.normal_space_sampling {
                let current_normals = fit_normals(
                    &current,
                    config.normal_neighbours,
                    config.normal_max_distance,
                    config.normal_range_factor,
                );
                sample_points_by_normal(&current, &current_normals, global)
            } else {
                sample_points(&current, global)
            }
        })
    };
    let refine_gate = global.refine_gate.clamp(
        config.min_correspondence_distance,
        config
            .max_correspondence_distance
            .max(config.min_correspondence_distance),
    );
    // An alignment refined by ICP.
    let refine = |alignment: &Pose2| {
        let mut solved = icp(
            reference,
            &current,
            *alignment,
            refine_gate,
            prior_spread,
            vote_prior,
            config,
        );
        solved.registration.global_alignment = true;
        solved
    };
    // Global alignment around `centre`, refined by ICP.
    let acquire = |centre: Pose2| {
        let alignment = align(reference.grid()?, samples(), centre, global)?;
        Some(refine(&alignment.previous_from_current))
    };
    // Only evaluated once an alignment exists, so the grid is there (0 otherwise).
    let score = |solved: &Solved| {
        reference.grid().map_or(0, |grid| {
            grid.score(samples(), &solved.registration.previous_from_current)
        })
    };
    // Without a prior: the search's optimum refined by ICP; at start-up (no motion to
    // hold), its few best distinct optima, each refined, and the one the most objects
    // support kept.
    let acquire_best = |centre: Pose2| -> Option<Solved> {
        let grid = reference.grid()?;
        let found = align_candidates(
            grid,
            samples(),
            centre,
            global,
            &Candidates {
                count: if start_up && prior.is_none() {
                    global.candidates.max(1)
                } else {
                    1
                },
                separation: global.candidate_separation,
                rotation_separation: global.candidate_rotation_separation,
                min_score: global.candidate_min_score,
            },
        );
        // The search's optimum stands unless fewer than `min_objects` objects support it
        // along some direction; then the candidate the most objects support along its
        // least-supported direction (at least `min_objects`), then in all, then by the
        // refined correlative score, replaces it.
        let mut optimum: Option<Solved> = None;
        let mut replacement: Option<(Solved, (u32, u32, u32))> = None;
        for alignment in found {
            let solved = refine(&alignment.previous_from_current);
            let (weakest, objects) = solved
                .support
                .map_or((0.0, 0.0), |m| (consensus::eigen(m)[1].0, m[0] + m[2]));
            let supported = weakest >= config.consensus.min_objects;
            if optimum.is_none() {
                // A supported optimum needs no rival (one ICP, as without candidates).
                if supported {
                    return Some(solved);
                }
                optimum = Some(solved);
                continue;
            }
            if !supported {
                continue;
            }
            let key = (
                weakest.round() as u32,
                objects.round() as u32,
                grid.score(samples(), &solved.registration.previous_from_current),
            );
            if replacement.as_ref().is_none_or(|(_, best)| key > *best) {
                replacement = Some((solved, key));
            }
        }
        replacement.map(|(solved, _)| solved).or(optimum)
    };
    let no_prior = !prior_spread.is_finite();
    let mut best = if no_prior {
        acquire_best(estimate)
    } else {
        None
    };
    let mut best = match best.take() {
        Some(solved) => solved,
        None => icp(
            reference,
            &current,
            estimate,
            gate_start,
            prior_spread,
            vote_prior,
            config,
        ),
    };
    let suspicious = |best: &Registration| {
        !best.converged
            || !plausible(best, config)
            || best.inlier_fraction < config.failure.verify_inlier_fraction
            || (!no_prior && jumped(&estimate, &best.previous_from_current, prior_spread, config))
    };
    let mut reacquired = false;
    if config.failure.enabled && suspicious(&best.registration) {
        reacquired = true;
        // Re-acquire: around the prior, and around no motion (the prior may be wrong).
        let mut best_score = score(&best);
        let mut centres = vec![estimate];
        if estimate.translation_norm() > 0.5 * global.translation_range
            || estimate.theta.abs() > 0.5 * global.rotation_range
        {
            centres.push(Pose2::IDENTITY);
        }
        for centre in centres {
            if no_prior && centre == estimate {
                continue;
            }
            if let Some(candidate) = acquire(centre) {
                let candidate_score = score(&candidate);
                let candidate_ok =
                    candidate.registration.converged && plausible(&candidate.registration, config);
                let best_ok = best.registration.converged && plausible(&best.registration, config);
                // The correlative score is flat along unconstrained directions (a street):
                // an alternative replaces a plausible estimate from the prior only when
                // clearly better.
                let clearly_better = f64::from(candidate_score)
                    > f64::from(best_score) * (1.0 + REPLACE_MARGIN) + 3.0;
                let replace = if best_ok {
                    candidate_ok && clearly_better
                } else {
                    candidate_ok || candidate_score > best_score
                };
                if replace {
                    best = candidate;
                    best_score = candidate_score;
                }
            }
        }
    }
    let mut registration = best.registration;
    if config.failure.enabled {
        registration.converged &= plausible(&registration, config);
    }
    // After a re-acquisition the held motion must still agree with the estimate in
    // rotation (which the geometry nearly always constrains): a prior found wrong by a
    // large turn is not kept along any direction.
    let prior = prior.filter(|prior| {
        !reacquired
            || wrap_angle(registration.previous_from_current.theta - prior.theta).abs()
                <= HOLD_MAX_ROTATION
    });
    Some((
        hold_weak_directions(registration, best.support, prior, config),
        best.disagrees,
    ))
}

/// Largest rotation between a re-acquired estimate and the motion held along weakly
/// constrained directions, radians (5°).
const HOLD_MAX_ROTATION: f64 = 5.0 * std::f64::consts::PI / 180.0;

/// Keeps `prior`'s translation along the directions fewer than
/// [`crate::config::ConsensusConfig::min_objects`] objects support (`support`, the
/// supporters' object information of [`crate::consensus::Ballot::object_information`]).
fn hold_weak_directions(
    mut registration: Registration,
    support: Option<[f64; 3]>,
    prior: Option<Pose2>,
    config: &RegistrationConfig,
) -> Registration {
    let (Some(support), Some(prior)) = (support, prior) else {
        return registration;
    };
    let estimate = registration.previous_from_current;
    let mut deviation = [estimate.x - prior.x, estimate.y - prior.y];
    for (lambda, u) in consensus::eigen(support) {
        if lambda < config.consensus.min_objects {
            let along = u[0] * deviation[0] + u[1] * deviation[1];
            deviation = [deviation[0] - along * u[0], deviation[1] - along * u[1]];
        }
    }
    let held = Pose2::new(
        prior.x + deviation[0],
        prior.y + deviation[1],
        estimate.theta,
    );
    if held.is_finite() {
        registration.previous_from_current = held;
    }
    registration
}

/// Whether a registration is plausible: enough inliers, a small residual, and a motion a
/// vehicle can make between two scans.
fn plausible(registration: &Registration, config: &RegistrationConfig) -> bool {
    let failure = &config.failure;
    let motion = &registration.previous_from_current;
    registration.inlier_fraction >= failure.min_inlier_fraction
        && registration.rmse <= failure.max_rmse
        && motion.translation_norm() <= failure.max_translation
        && motion.theta.abs() <= failure.max_rotation
}

/// Relative margin by which a re-acquired estimate's correlative score must beat a
/// plausible estimate from the prior to replace it.
const REPLACE_MARGIN: f64 = 0.05;

/// Lever arm converting a rotation into metres for the jump test, metres.
const JUMP_LEVER_ARM: f64 = 10.0;

/// Whether the estimate moved farther from the guess than the guess's expected error.
fn jumped(guess: &Pose2, estimate: &Pose2, prior_spread: f64, config: &RegistrationConfig) -> bool {
    let deviation = Pose2::relative(guess, estimate);
    let distance = deviation.translation_norm() + deviation.theta.abs() * JUMP_LEVER_ARM;
    distance > prior_spread + config.failure.jump_margin
}

/// A registration and, with the object consensus, its supporters' object information.
struct Solved {
    registration: Registration,
    support: Option<[f64; 3]>,
    /// The fine vote's correction without the prior minus the one with it, metres.
    disagrees: [f64; 2],
}

/// ICP from `initial` (see the module documentation), then the object consensus
/// ([`crate::consensus`]) when enabled.
fn icp(
    reference: &ReferenceScan,
    current: &[[f64; 2]],
    initial: Pose2,
    gate_start: f64,
    prior_spread: f64,
    vote_prior: Option<(Pose2, f64)>,
    config: &RegistrationConfig,
) -> Solved {
    let (registration, candidates) = icp_pairs(
        reference,
        current,
        initial,
        gate_start,
        prior_spread,
        config,
    );
    if !config.consensus.enabled {
        return Solved {
            registration,
            support: None,
            disagrees: [0.0, 0.0],
        };
    }
    let segments = consensus::segment_ids(current, &config.consensus);
    let count = segments.last().map_or(0, |last| last + 1);
    let rows: Vec<consensus::Row> = candidates
        .iter()
        .filter_map(|pair| {
            let a = reference.points.get(pair.reference)?;
            Some(consensus::Row {
                segment: *segments.get(pair.current)?,
                residual: [
                    pair.current_in_reference[0] - a[0],
                    pair.current_in_reference[1] - a[1],
                ],
                normal: match config.method {
                    IcpMethod::PointToLine => {
                        reference.normals.get(pair.reference).copied().flatten()
                    }
                    IcpMethod::PointToPoint => None,
                },
            })
        })
        .collect();
    let ballot = consensus::Ballot::new(&rows, count, &config.consensus);
    let coarse_prior = vote_prior
        .filter(|_| config.consensus.coarse_prior_weight > 0)
        .map(|(prior, _)| {
            let estimate = registration.previous_from_current;
            (
                [prior.x - estimate.x, prior.y - estimate.y],
                config.consensus.coarse_prior_weight,
            )
        });
    let Some(verdict) = ballot.vote(coarse_prior) else {
        let mut registration = registration;
        let estimate = registration.previous_from_current;
        let data = ballot.fine(None);
        let mut fine = data;
        let mut disagrees = [0.0, 0.0];
        if let Some((prior, weight)) = vote_prior {
            fine = ballot.fine(Some(([prior.x - estimate.x, prior.y - estimate.y], weight)));
            let [a, b] = [data.unwrap_or([0.0, 0.0]), fine.unwrap_or([0.0, 0.0])];
            disagrees = [a[0] - b[0], a[1] - b[1]];
        }
        if let Some([dx, dy]) = fine {
            let corrected = Pose2::new(dx, dy, 0.0).compose(&estimate);
            if corrected.is_finite() {
                registration.previous_from_current = corrected;
            }
        }
        return Solved {
            registration,
            support: Some(ballot.object_information([0.0, 0.0])),
            disagrees,
        };
    };
    let support = Some(ballot.object_information(verdict.correction));
    // ICP again from the corrected estimate, on the supporters' returns, with a tight gate.
    let kept: Vec<[f64; 2]> = current
        .iter()
        .zip(&segments)
        .filter(|(_, segment)| verdict.consistent.get(**segment).copied().unwrap_or(true))
        .map(|(point, _)| *point)
        .collect();
    let [dx, dy] = verdict.correction;
    let corrected = Pose2::new(dx, dy, 0.0).compose(&registration.previous_from_current);
    if kept.len() < config.min_correspondences.max(3) || !corrected.is_finite() {
        return Solved {
            registration,
            support,
            disagrees: [0.0, 0.0],
        };
    }
    let (mut refined, _) = icp_pairs(
        reference,
        &kept,
        corrected,
        config.consensus.tolerance,
        prior_spread,
        config,
    );
    // The inlier fraction stays relative to the whole scan.
    refined.inlier_fraction *= kept.len() as f64 / current.len().max(1) as f64;
    refined.iterations = refined.iterations.saturating_add(registration.iterations);
    Solved {
        registration: refined,
        support,
        disagrees: [0.0, 0.0],
    }
}

/// ICP from `initial`; also returns the last iteration's pairs before the outlier gate.
fn icp_pairs(
    reference: &ReferenceScan,
    current: &[[f64; 2]],
    initial: Pose2,
    gate_start: f64,
    prior_spread: f64,
    config: &RegistrationConfig,
) -> (Registration, Vec<Pair>) {
    let min_pairs = config.min_correspondences.max(3);
    let mut estimate = initial;
    let mut pairs: Vec<Pair> = Vec::with_capacity(current.len());
    let mut distances: Vec<f64> = Vec::with_capacity(current.len());
    let mut converged = false;
    let mut iterations = 0u32;
    let mut statistics = InlierStatistics::default();
    let mut kept: Vec<Pair> = Vec::new();
    let mut candidates: Vec<Pair> = Vec::new();
    // The estimate before the last iteration, for `cycle_convergence`.
    let mut previous: Option<Pose2> = None;
    while iterations < config.max_iterations {
        iterations += 1;
        pairs.clear();
        for (current_index, point) in current.iter().enumerate() {
            let mapped = estimate.transform_point(*point);
            if let Some((index, distance_sq)) = reference.tree.nearest(&mapped) {
                let distance = distance_sq.sqrt();
                if distance <= config.max_correspondence_distance {
                    // The error the method minimises: for point-to-line, the distance to
                    // the reference point's tangent line. Gating on the Euclidean distance
                    // instead would favour zero motion along walls, where a scan
                    // re-sampled after moving has large point-to-point distances at
                    // grazing angles although it lies on the same line.
                    let error = match (
                        config.method,
                        reference.normals.get(index).copied().flatten(),
                    ) {
                        (IcpMethod::PointToLine, Some(normal)) => {
                            reference.points.get(index).map_or(distance, |a| {
                                (normal[0] * (mapped[0] - a[0]) + normal[1] * (mapped[1] - a[1]))
                                    .abs()
                            })
                        }
                        _ => distance,
                    };
                    pairs.push(Pair {
                        current: current_index,
                        current_in_reference: mapped,
                        reference: index,
                        distance: error,
                    });
                }
            }
        }
        let (gate, final_gate) =
            adaptive_gate(&pairs, &mut distances, config, gate_start, iterations);
        if config.consensus.enabled {
            candidates.clone_from(&pairs);
        }
        pairs.retain(|pair| pair.distance <= gate);
        // Whether the gate's schedule still matters: some kept pair would fail the fully
        // tightened gate.
        let gate_settled = pairs.iter().all(|pair| pair.distance <= final_gate);
        if pairs.len() < min_pairs {
            statistics = InlierStatistics::default();
            kept.clear();
            break;
        }
        statistics = InlierStatistics::of(&pairs, reference, current.len());
        kept.clone_from(&pairs);
        let update = match config.method {
            IcpMethod::PointToPoint => point_to_point_update(&pairs, reference),
            IcpMethod::PointToLine => {
                point_to_line_update(&pairs, reference, degeneracy_threshold(config, pairs.len()))
            }
        };
        let Some(update) = update.filter(Pose2::is_finite) else {
            break;
        };
        let two_back = previous;
        previous = Some(estimate);
        estimate = update.compose(&estimate);
        // Converged only once the outlier gate has tightened fully (or tightening would
        // reject nothing): with a wide gate a small update may just be a compromise
        // between good and bad pairs.
        let settled = gate_settled
            || gate_floor(config, gate_start, iterations) <= config.min_correspondence_distance;
        let small = |step: &Pose2| {
            step.translation_norm() < config.translation_epsilon
                && step.theta.abs() < config.rotation_epsilon
        };
        if small(&update) && settled {
            converged = true;
            break;
        }
        // A two-state cycle: back where it was two iterations ago. Its midpoint.
        if config.cycle_convergence
            && settled
            && let (Some(previous), Some(two_back)) = (previous, two_back)
            && small(&Pose2::relative(&two_back, &estimate))
            && update.translation_norm() < CYCLE_MAX_STEP * config.translation_epsilon
            && update.theta.abs() < CYCLE_MAX_STEP * config.rotation_epsilon
        {
            let midpoint = Pose2::new(
                0.5 * (previous.x + estimate.x),
                0.5 * (previous.y + estimate.y),
                previous.theta + 0.5 * wrap_angle(estimate.theta - previous.theta),
            );
            if midpoint.is_finite() {
                estimate = midpoint;
            }
            converged = true;
            break;
        }
    }
    let uncertainty = Uncertainty::of(&kept, reference, config, prior_spread);
    let registration = Registration {
        previous_from_current: estimate,
        rmse: statistics.rmse,
        iterations,
        converged,
        degeneracy: statistics.degeneracy,
        inlier_fraction: statistics.inlier_fraction,
        covariance: uncertainty.covariance,
        degenerate: uncertainty.degenerate_direction.is_some(),
        degenerate_direction: uncertainty.degenerate_direction,
        global_alignment: false,
    };
    (registration, candidates)
}

/// Largest step of a two-state cycle that counts as converged
/// ([`RegistrationConfig::cycle_convergence`]), in translation and rotation epsilons: a
/// cycle of a few epsilons is a settled estimate; a wider one is two pairings of similar
/// cost far apart, which stays a non-convergence for the failure check to examine.
const CYCLE_MAX_STEP: f64 = 3.0;

/// The eigenvalue below which a direction counts as unconstrained, for `pairs` pairs.
fn degeneracy_threshold(config: &RegistrationConfig, pairs: usize) -> f64 {
    config
        .degeneracy_eigenvalue_threshold
        .max(config.degeneracy_relative_threshold * pairs as f64)
}

/// The registration's covariance and least-constrained direction (see
/// [`Registration::covariance`]).
struct Uncertainty {
    covariance: [[f64; 3]; 3],
    degenerate_direction: Option<[f64; 3]>,
}

impl Uncertainty {
    /// Residual variance floor, m² (1 cm: the range noise of a laser scanner).
    const VARIANCE_FLOOR: f64 = 1e-4;

    fn of(
        pairs: &[Pair],
        reference: &ReferenceScan,
        config: &RegistrationConfig,
        prior_spread: f64,
    ) -> Uncertainty {
        // Variance of an unconstrained direction: the prior's (a third of its spread
        // squared), or 1 (m² or rad²) when there is no prior.
        let prior_variance = if prior_spread.is_finite() {
            (prior_spread / 3.0).powi(2).max(Self::VARIANCE_FLOOR)
        } else {
            1.0
        };
        let mut hessian = Matrix3::zeros();
        let mut residual_sq = 0.0;
        let mut rows = 0usize;
        for pair in pairs {
            let Some(a) = reference.points.get(pair.reference) else {
                continue;
            };
            let q = pair.current_in_reference;
            let normal = match config.method {
                IcpMethod::PointToLine => reference.normals.get(pair.reference).copied().flatten(),
                IcpMethod::PointToPoint => None,
            };
            let mut add = |n: [f64; 2]| {
                let residual = n[0] * (q[0] - a[0]) + n[1] * (q[1] - a[1]);
                let jacobian = Vector3::new(n[0], n[1], -n[0] * q[1] + n[1] * q[0]);
                hessian += jacobian * jacobian.transpose();
                residual_sq += residual * residual;
                rows += 1;
            };
            match normal {
                Some(n) => add(n),
                None => {
                    add([1.0, 0.0]);
                    add([0.0, 1.0]);
                }
            }
        }
        if rows < 3 {
            let v = prior_variance;
            return Uncertainty {
                covariance: [[v, 0.0, 0.0], [0.0, v, 0.0], [0.0, 0.0, v]],
                degenerate_direction: None,
            };
        }
        let variance = (residual_sq / (rows - 3).max(1) as f64).max(Self::VARIANCE_FLOOR);
        let threshold = degeneracy_threshold(config, pairs.len());
        let eigen = hessian.symmetric_eigen();
        let mut covariance = Matrix3::zeros();
        let mut smallest: Option<(f64, Vector3<f64>)> = None;
        for (index, &lambda) in eigen.eigenvalues.iter().enumerate() {
            let v: Vector3<f64> = eigen.eigenvectors.column(index).into_owned();
            let c = if lambda >= threshold && lambda > 0.0 {
                variance / lambda
            } else {
                (variance / lambda.max(f64::MIN_POSITIVE))
                    .min(prior_variance.max(variance / threshold.max(f64::MIN_POSITIVE)))
            };
            covariance += v * v.transpose() * c;
            if smallest.is_none_or(|(s, _)| lambda < s) {
                smallest = Some((lambda, v));
            }
        }
        let degenerate_direction = smallest
            .filter(|(lambda, _)| threshold > 0.0 && *lambda < threshold)
            .map(|(_, v)| {
                // Deterministic sign: the largest component positive.
                let largest = v
                    .iter()
                    .copied()
                    .fold(0.0f64, |m, c| if c.abs() > m.abs() { c } else { m });
                let v = if largest < 0.0 { -v } else { v };
                [v.x, v.y, v.z]
            });
        let c = covariance;
        Uncertainty {
            covariance: [
                [c[(0, 0)], c[(0, 1)], c[(0, 2)]],
                [c[(1, 0)], c[(1, 1)], c[(1, 2)]],
                [c[(2, 0)], c[(2, 1)], c[(2, 2)]],
            ],
            degenerate_direction,
        }
    }
}

/// `clamp(factor × median distance, floor, max)` over the pairs, where the floor starts at
/// `gate_start` and halves each iteration down to the minimum: a
/// median-based gate alone would, from a poor initial guess, keep exactly the pairs that
/// agree with the guess (in a street, the walls parallel to the motion) and reject the
/// few that reveal the motion.
///
/// Returns `(gate, final gate)`, the final gate being the one with the floor at the minimum.
fn adaptive_gate(
    pairs: &[Pair],
    distances: &mut Vec<f64>,
    config: &RegistrationConfig,
    gate_start: f64,
    iteration: u32,
) -> (f64, f64) {
    distances.clear();
    distances.extend(pairs.iter().map(|pair| pair.distance));
    if distances.is_empty() {
        return (
            config.max_correspondence_distance,
            config.max_correspondence_distance,
        );
    }
    let middle = distances.len() / 2;
    let (_, median, _) = distances.select_nth_unstable_by(middle, f64::total_cmp);
    let upper = config
        .max_correspondence_distance
        .max(config.min_correspondence_distance);
    let gate = config.outlier_median_factor * *median;
    (
        gate.clamp(gate_floor(config, gate_start, iteration), upper),
        gate.clamp(config.min_correspondence_distance, upper),
    )
}

/// The gate's floor at `iteration` (1-based): `gate_start` halved `iteration − 1` times,
/// never below the minimum correspondence distance.
fn gate_floor(config: &RegistrationConfig, gate_start: f64, iteration: u32) -> f64 {
    let halvings = iteration.saturating_sub(1).min(60) as i32;
    (gate_start * 0.5f64.powi(halvings)).max(config.min_correspondence_distance)
}

/// RMSE, inlier fraction and degeneracy of a set of inlier pairs.
#[derive(Default)]
struct InlierStatistics {
    rmse: f64,
    inlier_fraction: f64,
    degeneracy: f64,
}

impl InlierStatistics {
    fn of(pairs: &[Pair], reference: &ReferenceScan, current_count: usize) -> InlierStatistics {
        let sum_sq: f64 = pairs.iter().map(|pair| pair.distance * pair.distance).sum();
        let mut information = Matrix2::zeros();
        for pair in pairs {
            if let Some(Some(normal)) = reference.normals.get(pair.reference) {
                let n = Vector2::new(normal[0], normal[1]);
                information += n * n.transpose();
            }
        }
        InlierStatistics {
            rmse: (sum_sq / pairs.len().max(1) as f64).sqrt(),
            inlier_fraction: pairs.len() as f64 / current_count.max(1) as f64,
            degeneracy: eigenvalue_ratio(&information),
        }
    }
}

/// Smallest over largest eigenvalue of a symmetric positive semi-definite 2×2 matrix
/// (0 for the zero matrix).
fn eigenvalue_ratio(matrix: &Matrix2<f64>) -> f64 {
    let [(largest, _), (smallest, _)] =
        consensus::eigen([matrix[(0, 0)], matrix[(0, 1)], matrix[(1, 1)]]);
    if largest > 0.0 && largest.is_finite() {
        smallest / largest
    } else {
        0.0
    }
}

/// Closed-form rigid motion minimising `Σ |R qᵢ + t − aᵢ|²` (2-D Horn/Umeyama).
fn point_to_point_update(pairs: &[Pair], reference: &ReferenceScan) -> Option<Pose2> {
    let n = pairs.len() as f64;
    let (mut q_sum, mut a_sum) = (Vector2::zeros(), Vector2::zeros());
    for pair in pairs {
        let a = reference.points.get(pair.reference)?;
        q_sum += Vector2::new(pair.current_in_reference[0], pair.current_in_reference[1]);
        a_sum += Vector2::new(a[0], a[1]);
    }
    let (q_mean, a_mean) = (q_sum / n, a_sum / n);
    let (mut dot, mut cross) = (0.0, 0.0);
    for pair in pairs {
        let a = reference.points.get(pair.reference)?;
        let q = Vector2::new(pair.current_in_reference[0], pair.current_in_reference[1]) - q_mean;
        let a = Vector2::new(a[0], a[1]) - a_mean;
        dot += q.dot(&a);
        cross += q.x * a.y - q.y * a.x;
    }
    let theta = cross.atan2(dot);
    let rotation = Pose2::new(0.0, 0.0, theta);
    let [rx, ry] = rotation.rotate_vector([q_mean.x, q_mean.y]);
    Some(Pose2::new(a_mean.x - rx, a_mean.y - ry, theta))
}

/// Largest translation of one point-to-line step, metres.
const MAX_STEP_TRANSLATION: f64 = 0.5;
/// Largest rotation of one point-to-line step, radians.
const MAX_STEP_ROTATION: f64 = 0.25;

/// One damped Gauss–Newton step on point-to-line residuals `nᵢ · (R qᵢ + t − aᵢ)`,
/// linearised at the identity. With a positive `degeneracy_threshold`, the step is
/// solved in the Hessian's eigenbasis and is zero along eigenvectors whose eigenvalue is
/// below the threshold (solution remapping): the estimate keeps its current (the initial
/// guess's) component in the directions the geometry does not constrain.
fn point_to_line_update(
    pairs: &[Pair],
    reference: &ReferenceScan,
    degeneracy_threshold: f64,
) -> Option<Pose2> {
    let mut hessian = Matrix3::zeros();
    let mut gradient = Vector3::zeros();
    let mut add_row = |normal: [f64; 2], q: [f64; 2], a: [f64; 2]| {
        let residual = normal[0] * (q[0] - a[0]) + normal[1] * (q[1] - a[1]);
        let jacobian = Vector3::new(normal[0], normal[1], -normal[0] * q[1] + normal[1] * q[0]);
        hessian += jacobian * jacobian.transpose();
        gradient += jacobian * residual;
    };
    for pair in pairs {
        let a = *reference.points.get(pair.reference)?;
        let q = pair.current_in_reference;
        match reference.normals.get(pair.reference).copied().flatten() {
            Some(normal) => add_row(normal, q, a),
            None => {
                add_row([1.0, 0.0], q, a);
                add_row([0.0, 1.0], q, a);
            }
        }
    }
    let step = if degeneracy_threshold > 0.0 {
        let eigen = hessian.symmetric_eigen();
        let mut step = Vector3::zeros();
        for (index, &lambda) in eigen.eigenvalues.iter().enumerate() {
            if lambda >= degeneracy_threshold {
                let v = eigen.eigenvectors.column(index);
                step -= v * (v.dot(&gradient) / lambda);
            }
        }
        step
    } else {
        let damping = 1e-9 * hessian.trace() + 1e-12;
        hessian += Matrix3::identity() * damping;
        hessian.cholesky()?.solve(&(-gradient))
    };
    // Trust region: a linearised step is only valid for small motions; a poorly
    // constrained direction must not throw the estimate away.
    let translation = step.x.hypot(step.y);
    let scale = (MAX_STEP_TRANSLATION / translation.max(f64::MIN_POSITIVE))
        .min(MAX_STEP_ROTATION / step.z.abs().max(f64::MIN_POSITIVE))
        .min(1.0);
    Some(Pose2::new(
        scale * step.x,
        scale * step.y,
        wrap_angle(scale * step.z),
    ))
}

/// Correlative search: the pose on a grid of rotations and translations around `initial`
/// under which most (subsampled) current points fall into cells next to a reference point.
/// Returns `initial` when the lookup grid would be too large.
pub fn coarse_search(
    reference: &ReferenceScan,
    current: &[[f64; 2]],
    initial: Pose2,
    config: &CoarseSearchConfig,
) -> Pose2 {
    const MAX_CELLS: usize = 4_000_000;
    let resolution = config.translation_step;
    if reference.is_empty() || current.is_empty() || resolution.is_nan() || resolution <= 0.0 {
        return initial;
    }
    // Lookup grid over the reference's bounding box, each reference point marking its
    // cell and the 8 neighbours.
    let (mut min_x, mut min_y) = (f64::INFINITY, f64::INFINITY);
    let (mut max_x, mut max_y) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in reference.points() {
        min_x = min_x.min(p[0]);
        min_y = min_y.min(p[1]);
        max_x = max_x.max(p[0]);
        max_y = max_y.max(p[1]);
    }
    let origin = [min_x - 2.0 * resolution, min_y - 2.0 * resolution];
    let width_f = ((max_x - min_x) / resolution).ceil() + 5.0;
    let height_f = ((max_y - min_y) / resolution).ceil() + 5.0;
    let cells = width_f * height_f;
    if cells.is_nan() || cells > MAX_CELLS as f64 {
        return initial;
    }
    let (width, height) = (width_f as i64, height_f as i64);
    let mut grid = vec![false; (width * height) as usize];
    for p in reference.points() {
        let cx = ((p[0] - origin[0]) / resolution).floor() as i64;
        let cy = ((p[1] - origin[1]) / resolution).floor() as i64;
        for dy in -1..=1 {
            for dx in -1..=1 {
                let (x, y) = (cx + dx, cy + dy);
                if (0..width).contains(&x)
                    && (0..height).contains(&y)
                    && let Some(cell) = grid.get_mut((y * width + x) as usize)
                {
                    *cell = true;
                }
            }
        }
    }
    let stride = current.len().div_ceil(config.max_points.max(1)).max(1);
    let samples: Vec<[f64; 2]> = current.iter().step_by(stride).copied().collect();
    let rotation_steps = (config.rotation_range / config.rotation_step)
        .floor()
        .max(0.0) as i64;
    let offset_steps = (config.translation_range / resolution).floor().max(0.0) as i64;
    let side = 2 * offset_steps + 1;
    let mut scores = vec![0u32; (side * side) as usize];
    let mut best = (0u32, initial);
    let mut cells: Vec<(i64, i64)> = Vec::with_capacity(samples.len());
    for rotation_index in -rotation_steps..=rotation_steps {
        let theta = initial.theta + rotation_index as f64 * config.rotation_step;
        let candidate = Pose2::new(initial.x, initial.y, theta);
        cells.clear();
        cells.extend(samples.iter().map(|p| {
            let q = candidate.transform_point(*p);
            (
                ((q[0] - origin[0]) / resolution).floor() as i64,
                ((q[1] - origin[1]) / resolution).floor() as i64,
            )
        }));
        scores.iter_mut().for_each(|score| *score = 0);
        for &(cx, cy) in &cells {
            for oy in -offset_steps..=offset_steps {
                let y = cy + oy;
                if !(0..height).contains(&y) {
                    continue;
                }
                let row = (oy + offset_steps) * side;
                for ox in -offset_steps..=offset_steps {
                    let x = cx + ox;
                    if (0..width).contains(&x)
                        && grid.get((y * width + x) as usize) == Some(&true)
                        && let Some(score) = scores.get_mut((row + ox + offset_steps) as usize)
                    {
                        *score += 1;
                    }
                }
            }
        }
        for (index, score) in scores.iter().enumerate() {
            if *score > best.0 {
                let index = index as i64;
                let (oy, ox) = (index / side - offset_steps, index % side - offset_steps);
                best = (
                    *score,
                    Pose2::new(
                        initial.x + ox as f64 * resolution,
                        initial.y + oy as f64 * resolution,
                        wrap_angle(theta),
                    ),
                );
            }
        }
    }
    best.1
}
