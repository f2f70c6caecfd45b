//! The detector's one configuration struct, grouped by stage, with the paper's defaults.
//!
//! Every group and field has a default, so a RON file only names what it overrides
//! (`#[serde(default, deny_unknown_fields)]`: a misspelt key is an error, not a silent no-op).
//!
//! ```ron
//! (
//!     gating: (certainty: 0.95),
//!     registration: (method: PointToLine, initial_guess: Odometry),
//!     occlusion: (enabled: false),
//! )
//! ```
//!
//! Paper defaults (Section IV): clustering distance 0.3 m, buffer m = 4, deterministic
//! threshold 0.3 m, gate working point "Md = 0.75".
//!
//! **Reading of "Md = 0.75".** Eq. 3 names `Md` the threshold on the NIS
//! (`νᵀ S⁻¹ ν < Md`), and Section IV chooses "a threshold of Md = 0.75": read literally,
//! the working point is a raw NIS threshold of 0.75, and that is the default: the gate's
//! certainty level defaults to 1 − e^(−0.75/2) ≈ 0.3127, whose χ²₂ quantile is 0.75
//! (`gating: (nis_threshold: Some(0.75))` states it as a raw threshold). Fig. 3 sweeps "the
//! certainty level", so the other reading takes 0.75 as a certainty level, an NIS
//! threshold of −2 ln(1 − 0.75) ≈ 2.773: `gating: (certainty: 0.75)`.
//! The ROC curve is the same under both readings; only the working point differs. On the
//! simulated default street the literal reading is also the better working point (the
//! certainty reading detects half as many moving objects; the paper's false positive
//! rate of 26.81 % points to a permissive gate).

use serde::{Deserialize, Serialize};

use crate::gate;

/// The paper's working point "Md = 0.75", read as the NIS threshold of eq. 3.
pub const PAPER_NIS_THRESHOLD: f64 = 0.75;

/// Every setting of the detector. Loadable from RON; any subset may be given (the rest
/// takes [`DetectorConfig::default`]'s values). [`DetectorConfig::paper`] is the paper's
/// pipeline as the project first built it, kept as a preset.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// Euclidean clustering (Section II-A).
    pub segmentation: SegmentationConfig,
    /// ICP scan registration (Sections II-B, III-A).
    pub registration: RegistrationConfig,
    /// Range-bearing noise of the sensor, for the per-return covariance (eq. 1).
    pub noise: NoiseConfig,
    /// Cluster correspondence (Section III-A).
    pub association: AssociationConfig,
    /// Probabilistic NIS gate (Section III-B, eq. 3).
    pub gating: GatingConfig,
    /// Deterministic baseline: centroid displacement threshold (Section IV).
    pub deterministic: DeterministicConfig,
    /// Multiple scan integration (Section III-C).
    pub integration: IntegrationConfig,
    /// Probabilistic occlusion checking (Section III-D, eq. 4–6).
    pub occlusion: OcclusionConfig,
    /// Multi-object tracking with shape-aware motion measurement ([`crate::track`],
    /// beyond the paper).
    pub tracking: TrackingConfig,
    /// Free-space evidence of motion, weighing the tracker's motion score
    /// ([`crate::freespace`]).
    pub free_space: FreeSpaceConfig,
    /// Mixed pixels at depth edges, left out of clustering ([`crate::mixed`], beyond the
    /// paper).
    pub mixed_pixels: MixedPixelConfig,
}

/// Mixed pixels at depth edges ([`crate::mixed`]): the returns found are registered but
/// not clustered.
///
/// Measured with the calibrated sensor (`urbanscan run` on the 15 shipped scenarios,
/// probabilistic detector, off → on): mean AUC 0.9587 → 0.9603, TPR 0.8827 → 0.8848,
/// FPR 0.0214 → 0.0203. `pacing-walkers` gains most (AUC 0.869 → 0.889, TPR 0.753 →
/// 0.790): a phantom return between a walker and the wall behind widened the walker's
/// cluster and moved its mean. The registration p95 moves by at most 0.2 mm (through
/// `registration.exclude_moving`, which uses the clusters). Leaving the returns out of
/// registration as well gains a little more on the scenarios (0.9609), but it costs pairs
/// on the Radish logs (acapulco without a prior 88.3 → 87.7 %, aces 90.9 → 90.4 %).
/// Against the simulator's truth, with the defaults, 75 % of the returns found on the
/// default street are mixed pixels (87 % in `pacing-walkers`, 37 % in `crowded-plaza`,
/// where one leg between another and the background looks the same), and a third of the
/// mixed pixels are found: the rest are not between their neighbours, or have no return
/// on one side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MixedPixelConfig {
    /// Use it. Default on; off in the paper preset.
    pub enabled: bool,
    /// A return is mixed only when at least this far in range from both its neighbours,
    /// metres. Default 0.3 m (well above the LMS200's range noise).
    pub min_gap: f64,
    /// ...and when each neighbour's own step to the next return on its side is at most
    /// this fraction of the smaller gap, in [0, 1]. Default 0.25.
    pub max_neighbour_ratio: f64,
}

impl Default for MixedPixelConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            min_gap: 0.3,
            max_neighbour_ratio: 0.25,
        }
    }
}

/// The named detector presets ([`DetectorConfig::preset`]).
pub const PRESETS: [&str; 2] = ["default", "paper"];

impl DetectorConfig {
    /// The paper's pipeline (Katz, Nieto, Nebot 2008) exactly as the project first built
    /// it: fixed 0.3 m Euclidean clustering, mutual nearest-neighbour association of
    /// cluster centroids, the NIS gate at "Md = 0.75" and the deterministic 0.3 m baseline,
    /// m = p = 4 scan integration, occlusion checking, point-to-line ICP from a
    /// constant-velocity guess. Every value is spelt out here, so that changes of the
    /// defaults never change this preset: it reproduces the Table I of the first release
    /// to the digit.
    pub fn paper() -> DetectorConfig {
        DetectorConfig {
            segmentation: SegmentationConfig {
                distance_threshold: 0.3,
                breakpoint_incidence: None,
            },
            registration: RegistrationConfig {
                method: IcpMethod::PointToLine,
                initial_guess: InitialGuess::ConstantVelocity,
                max_iterations: 50,
                translation_epsilon: 1e-4,
                rotation_epsilon: 1e-4,
                cycle_convergence: false,
                max_correspondence_distance: 1.0,
                min_correspondence_distance: 0.1,
                outlier_median_factor: 3.0,
                min_correspondences: 6,
                normal_neighbours: 2,
                normal_max_distance: 0.5,
                normal_range_factor: 0.0,
                coarse_search: CoarseSearchConfig {
                    enabled: false,
                    rotation_range: 40f64.to_radians(),
                    rotation_step: 1.5f64.to_radians(),
                    translation_range: 1.5,
                    translation_step: 0.1,
                    max_points: 90,
                },
                degeneracy_eigenvalue_threshold: 0.0,
                degeneracy_relative_threshold: 0.0,
                global_alignment: GlobalAlignmentConfig {
                    enabled: false,
                    rotation_range: 45f64.to_radians(),
                    rotation_step: 1.5f64.to_radians(),
                    translation_range: 1.6,
                    resolution: 0.1,
                    block_cells: 3,
                    levels: 3,
                    max_range: 30.0,
                    max_points: 100,
                    normal_space_sampling: false,
                    refine_gate: 0.5,
                    candidates: 1,
                    candidate_separation: 0.3,
                    candidate_rotation_separation: 5f64.to_radians(),
                    candidate_min_score: 0.7,
                },
                failure: FailureConfig {
                    enabled: false,
                    min_inlier_fraction: 0.5,
                    verify_inlier_fraction: 0.0,
                    max_rmse: 0.15,
                    max_translation: 3.0,
                    max_rotation: std::f64::consts::FRAC_PI_2,
                    jump_margin: 0.3,
                },
                exclude_moving: false,
                exclude_min_speed: 2.0,
                keyframe: KeyframeConfig {
                    distance: 0.0,
                    rotation: 5f64.to_radians(),
                    max_scans: 6,
                },
                deskew: false,
                consensus: ConsensusConfig {
                    enabled: false,
                    ..ConsensusConfig::default()
                },
            },
            noise: NoiseConfig {
                range_sigma: 0.01,
                bearing_sigma: 0.0005,
            },
            association: AssociationConfig {
                max_distance: 2.0,
                min_points: 3,
            },
            gating: GatingConfig {
                certainty: gate::certainty_of_nis_threshold(PAPER_NIS_THRESHOLD),
                nis_threshold: None,
                covariance_floor: 1e-6,
            },
            deterministic: DeterministicConfig { threshold: 0.3 },
            integration: IntegrationConfig {
                buffer_size: 4,
                separation: 4,
            },
            occlusion: OcclusionConfig {
                enabled: true,
                target_samples: 32,
                occluder_samples: 32,
                min_shadow_half_angle: 1f64.to_radians(),
                range_margin: 0.3,
                threshold: 0.5,
                seed: 0,
                all_pairs: true,
            },
            tracking: TrackingConfig {
                enabled: false,
                acceleration_sigma: 0.3,
                initial_velocity_sigma: 10.0,
                gate_certainty: 0.9999,
                max_association_distance: 3.0,
                confirmation_hits: 3,
                confirmation_window: 5,
                deletion_time: 0.5,
                occlusion_hold_time: 2.0,
                motion_certainty: 0.99,
                min_measurement_sigma: 0.04,
                measurement_inflation: 0.07,
                min_birth_points: 3,
                visibility_margin: 0.3,
                visibility_beams: 1,
                shape: ShapeConfig {
                    enabled: true,
                    min_points: 3,
                    min_extent: 1.0,
                    max_points: 12,
                    normal_points: 32,
                    normal_radius: 0.5,
                    line_ratio: 0.1,
                    iterations: 5,
                    max_correspondence_distance: 0.5,
                    min_correspondences: 3,
                    min_overlap: 0.5,
                    degeneracy_ratio: 0.02,
                    ends: true,
                    end_probe: 0.3,
                    end_sigma: 0.1,
                },
            },
            free_space: FreeSpaceConfig {
                enabled: false,
                baselines: vec![4, 12, 24],
                margin: 0.2,
                margin_per_metre: 0.02,
                evidence_rate: 0.3,
                min_evidence: 0.2,
            },
            mixed_pixels: MixedPixelConfig {
                enabled: false,
                min_gap: 0.3,
                max_neighbour_ratio: 0.25,
            },
        }
    }

    /// The threshold of the primary (probabilistic) decision: a cluster is dynamic when its
    /// [`crate::Cluster::score`] exceeds it: the tracker's motion-test threshold when
    /// tracking is enabled, else the NIS gate's `M_d` (eq. 3).
    pub fn decision_threshold(&self) -> f64 {
        if self.tracking.enabled {
            self.tracking.motion_threshold()
        } else {
            self.gating.threshold()
        }
    }

    /// A named preset: `"default"` ([`DetectorConfig::default`]) or `"paper"`
    /// ([`DetectorConfig::paper`]); `None` for any other name (see [`PRESETS`]).
    pub fn preset(name: &str) -> Option<DetectorConfig> {
        match name {
            "default" => Some(DetectorConfig::default()),
            "paper" => Some(DetectorConfig::paper()),
            _ => None,
        }
    }
}

/// Euclidean clustering settings (Section II-A).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentationConfig {
    /// Two points closer than this belong to the same cluster (single linkage), metres.
    /// Paper: 0.3 m. With `breakpoint_incidence` it is the floor d₀ of the adaptive
    /// threshold.
    pub distance_threshold: f64,
    /// Range-adaptive threshold (beyond the paper; see [`crate::segment`]): the
    /// shallowest incidence λ between beam and surface whose consecutive returns are
    /// still linked, radians, in `D(r) = max(d₀, r sin Δφ / sin(λ − Δφ) + 3σ_r)` (Borges
    /// and Aldon 2004), Δφ the scan's angle increment and σ_r `noise.range_sigma`.
    /// `None`: the fixed threshold of the paper. Default 30°: far objects stay whole
    /// (D = 0.3 m at 17 m, 0.9 m at 50 m for 0.5° beams) while objects a few decimetres
    /// apart near the sensor stay apart.
    pub breakpoint_incidence: Option<f64>,
}

impl Default for SegmentationConfig {
    fn default() -> Self {
        Self {
            distance_threshold: 0.3,
            breakpoint_incidence: Some(30f64.to_radians()),
        }
    }
}

/// Error metric minimised by ICP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum IcpMethod {
    /// Point-to-point, closed-form least squares each iteration (the paper, Section II-B).
    PointToPoint,
    /// Point-to-line (Gauss–Newton on the distance to the reference point's tangent line;
    /// normals from neighbouring returns). Beyond the paper.
    PointToLine,
}

/// Initial guess for the registration of scan k against scan k − 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum InitialGuess {
    /// No motion.
    Identity,
    /// The previous frame's estimate (constant velocity per scan). The paper assumes no
    /// ego-motion sensor; this is the natural prior then.
    ConstantVelocity,
    /// The scans' odometry, `odom[k−1]⁻¹ ∘ odom[k]`; falls back to constant velocity for a
    /// pair where either scan has none. Beyond the paper.
    Odometry,
}

/// ICP settings (Sections II-B, III-A).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RegistrationConfig {
    /// Error metric. Default: point-to-line (beyond the paper, which uses point-to-point):
    /// on the Intel log it is within 10 cm / 2° on more pairs in fewer iterations, and in
    /// straight streets point-to-point is biased towards zero motion along the walls.
    /// `PointToPoint` reproduces the paper.
    pub method: IcpMethod,
    /// Initial guess. Default: constant velocity (the paper uses no odometry).
    pub initial_guess: InitialGuess,
    /// Iteration cap.
    pub max_iterations: u32,
    /// Converged when an iteration changes the translation by less than this, metres...
    pub translation_epsilon: f64,
    /// ...and the rotation by less than this, radians.
    pub rotation_epsilon: f64,
    /// Also converged when the estimate comes back to within the epsilons of where it was
    /// two iterations before, by steps of at most three epsilons (beyond the paper). A
    /// nearest-neighbour pairing that flips between two sets makes ICP step back and forth
    /// by the same amount until the iteration cap, and the settled estimate was then
    /// reported as a failure. With this rule the estimate is the midpoint of the two states.
    /// Measured on `head-on-cyclist` with the calibrated sensor: without it, ICP from a
    /// good prior cycled by ±0.12 mm to the cap in 19 scans. Each of those scans was
    /// re-acquired as a failure, and one re-acquisition took a 1.4 m jump along the
    /// alley, which the held prior then kept for 3 s (registration p95 0.527 m, 0.037 m
    /// with it). Default on; off in the paper preset.
    pub cycle_convergence: bool,
    /// Correspondences farther apart than this are always rejected, metres.
    pub max_correspondence_distance: f64,
    /// The adaptive outlier gate never goes below this, metres.
    pub min_correspondence_distance: f64,
    /// Adaptive outlier gate: a correspondence is an inlier when its distance is at most
    /// this factor times the median correspondence distance (clamped to the two bounds
    /// above).
    pub outlier_median_factor: f64,
    /// Fewer inlier correspondences than this: the registration is reported as not
    /// converged.
    pub min_correspondences: usize,
    /// Point-to-line normals: neighbouring returns on each side (in beam order) used for
    /// the local line fit.
    pub normal_neighbours: usize,
    /// Point-to-line normals: neighbours farther than this from the point are not used,
    /// metres.
    pub normal_max_distance: f64,
    /// Point-to-line normals: the neighbour distance limit grows with range to this
    /// fraction of the point's range (when larger than `normal_max_distance`), for
    /// surfaces seen at grazing angles, whose returns lie metres apart far down a street;
    /// such a fit must then be thin (perpendicular spread under a tenth of the spread
    /// along it). Without a normal a return contributes a point-to-point residual, which
    /// favours zero motion along a facade (the sampling pattern moves with the sensor).
    /// Default 0.1; 0 (the paper) keeps the fixed limit.
    pub normal_range_factor: f64,
    /// Optional coarse global search before ICP, for large motions without a prior.
    pub coarse_search: CoarseSearchConfig,
    /// Degeneracy-aware solving (solution remapping, Zhang, Kaess and Singh 2016): in each
    /// point-to-line Gauss–Newton step, directions of the Hessian (in x, y metres and θ
    /// radians) whose eigenvalue is below this are not updated, so the estimate keeps the
    /// initial guess's component there (a street's facades then no longer pull the
    /// forward motion to zero). The unit is that of one perfectly informative
    /// point-to-line residual (`n nᵀ` with a unit normal): 4 means "fewer than about four
    /// returns on a surface across the direction". Default 4; 0 disables it (the paper).
    pub degeneracy_eigenvalue_threshold: f64,
    /// The same threshold relative to the number of inlier pairs (the larger of the two
    /// applies): a direction constrained by less than this fraction of the pairs' worth of
    /// information keeps the prior, so that one vehicle's back in a street of facades
    /// cannot set the forward motion. Default 0 (off): 0.03 puts 94 % of the fast
    /// boulevard's pairs within 10 cm with the constant-velocity guess (instead of 13 %),
    /// but in streets whose few informative returns are under 3 % of the pairs a wrong
    /// first acquisition is then kept for good (the bench's synthetic street, the speed
    /// sweep at 50 km/h and 18.75 Hz).
    pub degeneracy_relative_threshold: f64,
    /// Global initial alignment without a prior (multi-resolution correlative scan
    /// matching, [`crate::align`]), used when there is no prior and after a detected
    /// failure. Default on; the paper preset has it off.
    pub global_alignment: GlobalAlignmentConfig,
    /// Failure detection: which registrations are implausible (then re-acquired with the
    /// global alignment and, when still implausible, reported as not converged). Default
    /// on; the paper preset has it off.
    pub failure: FailureConfig,
    /// Moving-object rejection: the returns of the clusters a frame labels dynamic
    /// (confirmed moving tracks, so only with tracking) whose speed over ground is at
    /// least `exclude_min_speed` are left out of the scan when it becomes the reference of
    /// the next registration. A vehicle driving ahead at the ego's speed otherwise pulls
    /// the estimated motion towards its own along a street whose facades leave the
    /// forward direction weakly constrained.
    ///
    /// Alone it did not pay: where registration is already biased, static objects appear
    /// to move and leaving them out lets the bias feed itself (the mean AUC over the 15
    /// scenarios fell from 0.913 to 0.897). With the object consensus (`consensus`), which
    /// removes that bias, it does. Measured (`urbanscan run`, probabilistic AUC, consensus
    /// on, rejection off → on): `stop-and-go` 0.879 → 0.922 (registration median 0.211 →
    /// 0.010 m: a queue of cars moving together no longer outvotes the street), the
    /// default street 0.954 → 0.956 (p95 0.040 → 0.009 m), `featureless-road` median
    /// 0.020 → 0.001 m; `campus` 0.894 → 0.885, `head-on-cyclist` 0.930 → 0.923,
    /// `tree-boulevard` 0.964 → 0.957; the mean 0.944 → 0.946. Default on; the paper
    /// preset has it off.
    pub exclude_moving: bool,
    /// The smallest speed over ground of a dynamic track whose returns are left out of the
    /// reference, m/s. Default 2 (faster than a walker): a biased registration makes
    /// static objects appear to move at the bias (0.02 m per scan at 37.5 Hz is 0.75 m/s).
    /// With 2 instead of 0, `pacing-walkers` keeps 0.735 but `stop-and-go` falls to 0.821.
    pub exclude_min_speed: f64,
    /// Which scan the next one is registered against.
    pub keyframe: KeyframeConfig,
    /// Per-beam de-skewing: each return is moved from the sensor pose at its beam's time to
    /// the pose at the scan's first beam, with the initial guess of the registration
    /// (constant velocity or odometry) spread evenly over the scan period (the LMS200
    /// sweeps 180° in 6.7 ms, 0.19 m at 100 km/h). Needs the scan's `time_increment`.
    /// Off by default: measured on the 15 scenarios (`urbanscan run`, probabilistic AUC)
    /// it changes little (featureless-road 0.851 → 0.865, head-on-cyclist 0.869 → 0.888,
    /// fast-boulevard 0.841 → 0.814) but `bus-passing` falls from 0.986 to 0.913 (FPR 2 →
    /// 20 %: the free-space and visibility tests still cast the raw rays); the speed sweep's
    /// cells flip between good and bad registration either way. The paper preset: off.
    pub deskew: bool,
    /// Object consensus ([`crate::consensus`]): after ICP, the correction most segments
    /// of the scan agree on replaces the one most returns agree on, and directions fewer
    /// than `min_objects` segments constrain keep the prior. Default on; the paper preset
    /// has it off.
    ///
    /// Measured (`urbanscan run` on the 15 scenarios, probabilistic AUC, the session-5
    /// defaults → consensus and moving-object rejection): `fast-boulevard` 0.827 → 0.957
    /// (registration median 0.282 → 0.032 m), `featureless-road` 0.857 → 0.978,
    /// `cyclists-overtaking` 0.903 → 0.974, `head-on-cyclist` 0.912 → 0.932, `stop-and-go`
    /// 0.893 → 0.916, `campus` 0.901 → 0.912, the default street 0.952 → 0.956 (p95 0.046 →
    /// 0.008 m); `crowded-plaza` 0.951 → 0.947, `pacing-walkers` 0.806 → 0.800; the mean
    /// 0.920 → 0.946 (BENCHMARKS.md, session 7).
    pub consensus: ConsensusConfig,
}

/// Object consensus on each registration ([`crate::consensus`]). Beyond the paper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConsensusConfig {
    /// Use it.
    pub enabled: bool,
    /// A segment agrees with a correction when they differ by at most this along each of
    /// the segment's informative directions, metres.
    pub tolerance: f64,
    /// Pairs a segment needs to vote.
    pub min_pairs: usize,
    /// Smallest eigenvalue of a segment's `Σ n nᵀ` along a direction it votes on (about
    /// the number of pairs whose normal points that way).
    pub min_information: f64,
    /// Supporters a correction needs beyond those of no correction.
    pub min_advantage: usize,
    /// With a trusted prior (constant velocity or odometry), a direction of translation
    /// fewer objects than this constrain (the eigenvalue of `Σ u uᵀ` over the segments'
    /// informative directions) keeps the prior's component: one car ahead is not evidence
    /// enough to change the ego's speed. 0 turns this off.
    pub min_objects: f64,
    /// The prior is only held while its expected error (three RMS prediction errors since
    /// the last failure) is at most this, metres: a motion the constant-velocity guess
    /// predicts poorly is left to the data.
    pub hold_max_spread: f64,
    /// Consecutive returns farther apart than this start a new segment, metres (at least).
    pub segment_distance: f64,
    /// The segmentation distance's growth with range (its value is the larger of
    /// `segment_distance` and this times the range).
    pub segment_range_factor: f64,
    /// Fine vote ([`crate::consensus`], "The fine vote"): kernel width for corrections
    /// smaller than `tolerance`, metres; 0 turns the fine vote off.
    ///
    /// The vote above cannot tell hypotheses apart that differ by less than `tolerance`.
    /// At walking pace (0.037 m per scan at 37.5 Hz) the static world and walkers pacing
    /// the ego are that close, and ICP settles between them, nearer the walkers, whose
    /// returns are many (`pacing-walkers`: 0.015 m per scan registered for 0.037 m
    /// driven, every scan). Measured (`urbanscan run` on the 15 scenarios, probabilistic
    /// AUC, the session-8 defaults → the fine vote with these defaults): `pacing-walkers`
    /// 0.810 → 0.919 (registration median 0.022 → 0.009 m), `fast-boulevard` 0.956 →
    /// 0.974 (median 0.030 → 0.005 m), `stop-and-go` 0.917 → 0.922; `campus` 0.914 →
    /// 0.906, `crowded-plaza` 0.957 → 0.951; the mean 0.948 → 0.956 (BENCHMARKS.md,
    /// session 9). Default 0.02.
    pub fine_scale: f64,
    /// Fine vote: the kernel density its mode needs beyond that of no correction (about
    /// the number of objects' informative directions more). Default 2 (1: `pacing-walkers`
    /// 0.896 and `head-on-cyclist` FPR 6.3 %).
    pub fine_margin: f64,
    /// Fine vote: the weight of a trusted prior (constant velocity or odometry, while its
    /// expected error is at most `hold_max_spread`) as one more voter, in objects. It
    /// carries the motion through scans where the objects are evenly split (three walkers
    /// pacing the ego against three static objects). Default 5; 0: the prior does not vote
    /// (`pacing-walkers` 0.853, `fast-boulevard` not helped).
    pub fine_prior_weight: f64,
    /// Fine vote: the prior stops voting while the fine vote without it has disagreed with
    /// the vote with it by more than this, as a vector averaged over about ten scans,
    /// metres. A prior the data keep contradicting in the same direction is wrong (the
    /// ego changed speed); one they contradict now and then, in an ambiguous scene, is
    /// not. Default 0.03. Without it, `campus` 0.917 → 0.855 (the registration stayed at
    /// the speed before the ego accelerated) and `stop-and-go` FPR 4 → 7.5 %.
    pub fine_prior_max_disagreement: f64,
    /// The vote: a trusted prior (while it votes in the fine vote) counts as this many
    /// supporters of every hypothesis within `tolerance` of its correction, so that a
    /// correction away from the motion of the scans before needs that many more objects.
    /// Default 1; 0: the prior does not vote (the behaviour before session 12).
    ///
    /// Measured on the speed sweep (`scenarios/speed-sweep.ron`, its 132 cells, seed 21,
    /// 0 → 1): at 37.5 Hz, 40 km/h ego and 20 km/h targets, two slower cars ahead
    /// outvoted the static world by the minimum advantage in one scan and the
    /// constant-velocity prior carried their motion on (registration p95 0.145 → 0.009 m,
    /// probabilistic TPR 0.853 → 0.916, FPR 6.8 → 0.2 %). 29 cells change, the mean AUC
    /// 0.9535 → 0.9542; the worst change is 30/20 km/h at 37.5 Hz, p95 0.014 → 0.017 m. On
    /// the 15 shipped scenarios and the reference city, no TPR, FPR or registration figure
    /// moves by more than 0.001 (BENCHMARKS.md, session 12).
    pub coarse_prior_weight: usize,
}

impl Default for ConsensusConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            tolerance: 0.05,
            min_pairs: 3,
            min_information: 2.0,
            min_advantage: 2,
            min_objects: 1.9,
            hold_max_spread: 0.1,
            segment_distance: 0.3,
            segment_range_factor: 0.03,
            fine_scale: 0.02,
            fine_margin: 2.0,
            fine_prior_weight: 5.0,
            fine_prior_max_disagreement: 0.03,
            coarse_prior_weight: 1,
        }
    }
}

/// Scan-to-keyframe registration (off by default). Each scan is registered against a
/// *keyframe*, an earlier scan kept until the sensor has moved `distance` or turned
/// `rotation` from it, or for `max_scans` scans; the motion since the previous scan
/// follows from the two estimates. Between consecutive scans of a slow sensor, objects
/// moving with it (walkers pacing it) differ from the static world by less than the noise,
/// so ICP settles between the two; against a keyframe a few decimetres back they are clear
/// outliers. The keyframe's reference leaves out the returns of fast dynamic clusters
/// ([`RegistrationConfig::exclude_moving`]).
///
/// A keyframe is kept only while the registrations against it converge and are not
/// degenerate (a degenerate estimate against an ageing keyframe cannot recover).
///
/// Measured with `distance` 0.3 m and `max_scans` 6, with moving-object rejection
/// (`exclude_min_speed` 2)
/// (`urbanscan run`, probabilistic AUC, against consecutive registration without it):
/// `pacing-walkers` 0.745 → 0.932 (the forward motion's bias −0.022 → −0.000 m per scan),
/// `head-on-cyclist` 0.869 → 0.890, `cyclists-overtaking` 0.889 → 0.943, the default
/// street 0.957 → 0.965; but `featureless-road` 0.851 → 0.545 and `fast-boulevard` 0.841
/// → 0.689: in a corridor whose forward motion rests on a few features, a wrong estimate
/// against a keyframe moves those features out of the correspondence gate as the keyframe
/// ages, and the estimate stays wrong. Hence off by default (`distance` 0: every scan is
/// the next one's reference, as in the paper).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KeyframeConfig {
    /// A new keyframe once the sensor is this far from the current one, metres; 0 makes
    /// every scan the next one's reference (consecutive registration). Default 0.
    pub distance: f64,
    /// A new keyframe once the sensor has turned this much from it, radians. Default 5°.
    pub rotation: f64,
    /// A new keyframe after this many scans at most (bounds how much of the scene has
    /// changed), at least 1. Default 6 (0.16 s at 37.5 Hz).
    pub max_scans: u32,
}

impl Default for KeyframeConfig {
    fn default() -> Self {
        Self {
            distance: 0.0,
            rotation: 5f64.to_radians(),
            max_scans: 6,
        }
    }
}

impl Default for RegistrationConfig {
    fn default() -> Self {
        Self {
            method: IcpMethod::PointToLine,
            initial_guess: InitialGuess::ConstantVelocity,
            max_iterations: 50,
            translation_epsilon: 1e-4,
            rotation_epsilon: 1e-4,
            cycle_convergence: true,
            max_correspondence_distance: 1.0,
            min_correspondence_distance: 0.1,
            outlier_median_factor: 3.0,
            min_correspondences: 6,
            normal_neighbours: 2,
            normal_max_distance: 0.5,
            normal_range_factor: 0.1,
            coarse_search: CoarseSearchConfig::default(),
            degeneracy_eigenvalue_threshold: 4.0,
            degeneracy_relative_threshold: 0.0,
            global_alignment: GlobalAlignmentConfig::default(),
            failure: FailureConfig::default(),
            exclude_moving: true,
            exclude_min_speed: 2.0,
            keyframe: KeyframeConfig::default(),
            deskew: false,
            consensus: ConsensusConfig::default(),
        }
    }
}

/// Multi-resolution correlative scan matching (Olson 2009) over a window of rotations and
/// translations around a centre pose, then refined by ICP. Beyond the paper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GlobalAlignmentConfig {
    /// Use it (without a prior, after a failure, when prior and data disagree).
    pub enabled: bool,
    /// Rotations searched: centre ± this, radians.
    pub rotation_range: f64,
    /// Rotation step, radians.
    pub rotation_step: f64,
    /// Translations searched: centre ± this along x and y, metres.
    pub translation_range: f64,
    /// Cell size of the fine likelihood grid (also the translation step), metres.
    pub resolution: f64,
    /// Branching factor of the grid pyramid: a cell of one level bounds a block of this
    /// many cells squared of the next finer level.
    pub block_cells: usize,
    /// Levels of the pyramid, the fine grid included (2: Olson's low and high resolution).
    pub levels: usize,
    /// Only returns within this range of the sensor are matched, metres (bounds the grid).
    pub max_range: f64,
    /// At most this many current points are scored.
    pub max_points: usize,
    /// Pick them by normal-space sampling (equal shares per normal direction and for
    /// returns without a normal: poles and building ends are kept) instead of evenly in
    /// beam order. Default off: it raises Intel without a prior from 95.3 % to 96.0 % of
    /// pairs within 10 cm / 2° (ACES 91.1 → 92.7 %), but on the bench's synthetic street
    /// the first acquisition of the constant-velocity pipeline then goes wrong and stays
    /// wrong (135 instead of 50 clusters per frame).
    pub normal_space_sampling: bool,
    /// The outlier gate of the ICP refinement starts here, metres (the alignment's error).
    pub refine_gate: f64,
    /// At the pipeline's start-up (no prior and no motion registered before), refine this
    /// many distinct optima of the search ([`crate::align::align_candidates`]) and keep the
    /// one the most objects support ([`crate::register`]); 1: the best-scoring optimum
    /// alone. Default 4: on the speed sweep's street the best-scoring optimum is often the
    /// motion relative to the cars ahead in the second lane (their backs outscore the few
    /// poles and building ends), which the constant-velocity prior then held for up to 5 s.
    /// Not used for registrations without a prior after start-up: pair by pair, on the
    /// ACES log, object support chose worse than the correlative score (86.6 % of pairs
    /// within 10 cm / 2° instead of 90.9 %).
    pub candidates: usize,
    /// Candidates lie at least this far apart in translation, metres...
    pub candidate_separation: f64,
    /// ...or in rotation, radians.
    pub candidate_rotation_separation: f64,
    /// A candidate scores at least this fraction of the best's correlative score.
    pub candidate_min_score: f64,
}

impl Default for GlobalAlignmentConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            rotation_range: 45f64.to_radians(),
            rotation_step: 1.5f64.to_radians(),
            translation_range: 1.6,
            resolution: 0.1,
            block_cells: 3,
            levels: 3,
            max_range: 30.0,
            max_points: 100,
            normal_space_sampling: false,
            refine_gate: 0.5,
            candidates: 4,
            candidate_separation: 0.3,
            candidate_rotation_separation: 5f64.to_radians(),
            candidate_min_score: 0.7,
        }
    }
}

/// When a registration is a failure. Beyond the paper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FailureConfig {
    /// Check registrations (and re-acquire failed ones with the global alignment).
    pub enabled: bool,
    /// A failure below this fraction of current points with an inlier correspondence.
    pub min_inlier_fraction: f64,
    /// Below this inlier fraction a registration from the prior is verified: the global
    /// alignment is consulted and kept when its correlative score is clearly better
    /// (without declaring a failure). Default 0 (off): on the simulated streets it lets
    /// along-street ambiguities replace good estimates (speed sweep at 50 km/h, 18.75 Hz:
    /// 92 % instead of 98 % of pairs within 10 cm), although with 0.9 the Intel log with
    /// the constant-velocity guess improves from 87 % to 95 %.
    pub verify_inlier_fraction: f64,
    /// A failure above this inlier RMSE, metres.
    pub max_rmse: f64,
    /// The largest plausible translation between consecutive scans, metres.
    pub max_translation: f64,
    /// The largest plausible rotation between consecutive scans, radians.
    pub max_rotation: f64,
    /// Prior and data disagree when the estimate moved farther than the prior's expected
    /// error plus this from the initial guess (translation plus 10 m × rotation), metres:
    /// the global alignment is then consulted.
    pub jump_margin: f64,
}

impl Default for FailureConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            min_inlier_fraction: 0.5,
            verify_inlier_fraction: 0.0,
            max_rmse: 0.15,
            max_translation: 3.0,
            max_rotation: std::f64::consts::FRAC_PI_2,
            jump_margin: 0.3,
        }
    }
}

/// Correlative search over a grid of rotations and translations around the initial guess,
/// scoring how many (subsampled) current points land near a reference point; ICP then
/// starts from the best cell. Beyond the paper.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoarseSearchConfig {
    /// Run the search (default off: it costs milliseconds per pair).
    pub enabled: bool,
    /// Rotations searched: initial guess ± this, radians.
    pub rotation_range: f64,
    /// Rotation step, radians.
    pub rotation_step: f64,
    /// Translations searched: initial guess ± this along x and y, metres.
    pub translation_range: f64,
    /// Translation step (also the lookup grid's cell size), metres.
    pub translation_step: f64,
    /// At most this many current points (evenly subsampled) are scored.
    pub max_points: usize,
}

impl Default for CoarseSearchConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            rotation_range: 40f64.to_radians(),
            rotation_step: 1.5f64.to_radians(),
            translation_range: 1.5,
            translation_step: 0.1,
            max_points: 90,
        }
    }
}

/// Range-bearing measurement noise (eq. 1: `R = diag(σ_r², σ_θ²)`). Defaults match the
/// simulated LMS200.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// Range standard deviation σ_r, metres.
    pub range_sigma: f64,
    /// Bearing standard deviation σ_θ, radians.
    pub bearing_sigma: f64,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            range_sigma: 0.01,
            bearing_sigma: 0.0005,
        }
    }
}

/// Cluster correspondence settings (Section III-A).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AssociationConfig {
    /// Mutual nearest neighbours farther apart than this are not associated, metres.
    /// Must exceed the largest displacement a moving object shows between the two compared
    /// windows (p scans apart).
    pub max_distance: f64,
    /// Associations where either cluster has fewer points than this are dropped, after the
    /// association (the paper: small clusters still help avoid wrong associations). With
    /// multiple scan integration a cluster's count is taken in its best-covered scan: one
    /// far return repeated in each of the m merged scans is not "sufficient structure".
    pub min_points: usize,
}

impl Default for AssociationConfig {
    fn default() -> Self {
        Self {
            max_distance: 2.0,
            min_points: 3,
        }
    }
}

/// Probabilistic gate (eq. 3). See the module documentation for the reading of "Md = 0.75".
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GatingConfig {
    /// Certainty level of the gate (probability mass of the χ²₂ distribution inside it).
    /// A cluster is dynamic when its NIS exceeds the χ²₂ quantile of this level.
    /// Default 1 − e^(−0.375) ≈ 0.3127: the certainty level of the paper's "Md = 0.75"
    /// read literally as the NIS threshold (see the module documentation).
    pub certainty: f64,
    /// A raw NIS threshold `M_d`; when set it replaces `certainty`.
    pub nis_threshold: Option<f64>,
    /// Floor added to the diagonal of a singular innovation covariance S (collinear or
    /// single-point clusters), m².
    pub covariance_floor: f64,
}

impl Default for GatingConfig {
    fn default() -> Self {
        Self {
            certainty: gate::certainty_of_nis_threshold(PAPER_NIS_THRESHOLD),
            nis_threshold: None,
            covariance_floor: 1e-6,
        }
    }
}

impl GatingConfig {
    /// The NIS threshold `M_d` in use.
    pub fn threshold(&self) -> f64 {
        self.nis_threshold
            .unwrap_or_else(|| gate::nis_threshold(self.certainty))
    }
}

/// Deterministic baseline (Section IV).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeterministicConfig {
    /// A cluster is dynamic when its mean moved more than this, metres. Paper: 0.3 m.
    pub threshold: f64,
}

impl Default for DeterministicConfig {
    fn default() -> Self {
        Self { threshold: 0.3 }
    }
}

/// Multiple scan integration (Section III-C).
///
/// The last `buffer_size` scans are merged into the current sensor frame; the merged set
/// ending at scan k is compared with the merged set ending at scan k − `separation`.
/// Default `separation = buffer_size = 4`: the two windows do not overlap, so the two
/// cluster estimates share no returns and the independence that eq. 3's `S = P₁ + P₂`
/// assumes holds; it also lets a moving object's displacement grow over m scans instead
/// of one. `buffer_size: 1, separation: 1` is the two-scan scheme.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegrationConfig {
    /// Scans merged per window, m (paper: 4). Values below 1 act as 1.
    pub buffer_size: usize,
    /// Separation p between the two compared windows, in scans. Values below 1 act as 1.
    pub separation: usize,
}

impl Default for IntegrationConfig {
    fn default() -> Self {
        Self {
            buffer_size: 4,
            separation: 4,
        }
    }
}

/// Probabilistic occlusion checking (Section III-D, eq. 4–6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OcclusionConfig {
    /// Compute `p_occluded` and demote dynamic candidates above `threshold` (the paper's
    /// ROC is without it).
    pub enabled: bool,
    /// Samples n drawn from each target's Gaussian.
    pub target_samples: usize,
    /// Samples m drawn from each occluder's Gaussian.
    pub occluder_samples: usize,
    /// Smallest half-angle of the shadow wedge of one occluder sample, radians (the wedge
    /// is otherwise as wide as the occluder's angular spread; see [`crate::occlude`]).
    pub min_shadow_half_angle: f64,
    /// An occluder sample must be nearer to the sensor than the target sample by at least
    /// this, metres (keeps two pieces of one surface from shadowing each other).
    pub range_margin: f64,
    /// A dynamic candidate whose occlusion probability exceeds this is labelled static.
    /// Default 0.5. Lower values remove more false positives (hiding a quarter of a wall
    /// piece already moves its centroid by an eighth of its length) at the price of true
    /// detections: on the benchmark's synthetic street, 0.5 removed all 23 false
    /// detections the gate made in 300 frames and 41 of 114 true ones, 0.25 also all false
    /// ones but 66 true ones.
    pub threshold: f64,
    /// Seed of the sampling (combined with the frame counter and cluster index).
    pub seed: u64,
    /// Evaluate `p_occluded` for every associated pair (the paper), or only for the pairs
    /// one of the gates calls dynamic (NIS above the gate or displacement above the
    /// deterministic threshold): the only pairs whose labels occlusion can change. The
    /// labels are the same either way; without it, `p_occluded` is absent on the other
    /// pairs, so the ROC with occlusion (`roc_occlusion`) cannot demote them at lower
    /// thresholds. Evaluating every pair takes a third of the default detector's time.
    pub all_pairs: bool,
}

impl Default for OcclusionConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            target_samples: 32,
            occluder_samples: 32,
            min_shadow_half_angle: 1f64.to_radians(),
            range_margin: 0.3,
            threshold: 0.5,
            seed: 0,
            all_pairs: false,
        }
    }
}

/// Free-space evidence of motion ([`crate::freespace`]): the tracker's motion score is
/// weighed by how often a track's points appeared in space that earlier rays crossed, or
/// vacated space that the current rays cross. Beyond the paper; off in
/// [`DetectorConfig::paper`] (and without tracking).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FreeSpaceConfig {
    /// Weigh the motion score by the evidence (default true).
    pub enabled: bool,
    /// Test against the scans this many scans back (each from 1 to 64; default 4, 12 and 24).
    pub baselines: Vec<usize>,
    /// A ray crossed a point when it returned beyond it by more than this plus
    /// `margin_per_metre` times the point's range, metres (default 0.2).
    pub margin: f64,
    /// Growth of the margin with range, metres per metre (default 0.02). It covers the
    /// registration chain's rotation error and the bearing quantisation of the test (the
    /// nearest beam is up to half an increment off the point's bearing, and at grazing
    /// incidence on a facade that is metres of range). Measured on the 15 shipped
    /// scenarios (`urbanscan run`): 0.01 → 0.02 lowers the FPR everywhere (head-on-cyclist
    /// 13.8 → 6.0 %, pacing-walkers 19.4 → 13.0 %, intersection 3.2 → 0.7 %: far facade
    /// fragments in narrow streets), the mean probabilistic AUC 0.913 → 0.920 and the
    /// lowest 0.745 → 0.806; 0.03 lowers the mean again (0.914; fast-boulevard 0.83 → 0.71).
    pub margin_per_metre: f64,
    /// Rate of the running mean of a track's violation fractions, in (0, 1] (default 0.3).
    pub evidence_rate: f64,
    /// Evidence at which the motion score counts in full; below it the score is scaled
    /// down in proportion (default 0.2).
    pub min_evidence: f64,
}

impl Default for FreeSpaceConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            baselines: vec![4, 12, 24],
            margin: 0.2,
            margin_per_metre: 0.02,
            evidence_rate: 0.3,
            min_evidence: 0.2,
        }
    }
}

/// Multi-object tracking ([`crate::track`]): constant-velocity Kalman filters in the world
/// frame, gated global (Hungarian) association, M-of-N confirmation, deletion, occlusion
/// hold, and the motion test on the velocity estimate. Beyond the paper; off in
/// [`DetectorConfig::paper`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingConfig {
    /// Run the tracker (default true; the paper preset: false).
    pub enabled: bool,
    /// White-acceleration intensity σ_a of the constant-velocity model: continuous white
    /// noise acceleration of power spectral density q = σ_a² (per second), so the velocity
    /// of a coasting track diffuses by σ_a·√(t / 1 s) m/s over t seconds. Given in m/s²
    /// (the acceleration of a one-second manoeuvre). Default 0.3: measured on the shipped
    /// scenarios, 0.5 left walkers at ~1 m/s hovering at the motion threshold (their
    /// steady-state velocity σ ≈ 0.3 m/s) while 0.3 detects them with no more false
    /// positives; a braking car is followed within about a second.
    pub acceleration_sigma: f64,
    /// Standard deviation of the velocity of a newborn track, per axis, m/s (default 10:
    /// an urban car at 36 km/h is one σ).
    pub initial_velocity_sigma: f64,
    /// Association gate: certainty level of the χ²₂ gate on the Mahalanobis distance
    /// between an observation's centroid and a track's predicted centroid (default
    /// 0.9999, a distance² of 18.4).
    pub gate_certainty: f64,
    /// Pairs farther apart than this are never associated, whatever their covariances,
    /// metres (default 3).
    pub max_association_distance: f64,
    /// Confirmation: a track is confirmed after this many hits (M)...
    pub confirmation_hits: u32,
    /// ...within its last this many scans (N ≤ 64). A tentative track that can no longer
    /// reach M hits within its first N scans is deleted. Default 3 of 5.
    pub confirmation_window: u32,
    /// A track that is visible but not observed for longer than this is deleted, seconds
    /// (default 0.5). Out-of-view tracks (beyond the field of view or range) follow the
    /// same rule.
    pub deletion_time: f64,
    /// A track whose predicted position is occluded (the scan returns nearer along its
    /// bearing) is held, coasting on its prediction, for up to this long since its last
    /// observation, seconds (default 2).
    pub occlusion_hold_time: f64,
    /// Motion test: a confirmed track is moving when `vᵀ P_v⁻¹ v` exceeds the χ²₂
    /// quantile of this certainty (default 0.99: 9.21). The working point only: the ROC
    /// sweeps every threshold. With the free-space margin at 0.02 m/m, 0.99 instead of
    /// 0.999 gains 1–15 points of TPR (pacing-walkers 20 → 35 %, crowded-plaza 71 → 75 %,
    /// the default street 91.0 → 91.3 %) for at most 2 points of FPR.
    pub motion_certainty: f64,
    /// Floor of the measurement standard deviation, added (squared) to every measurement
    /// covariance, metres (default 0.04: consecutive cluster shapes differ by more than
    /// the range noise; see `measurement_inflation`).
    pub min_measurement_sigma: f64,
    /// Factor on the measurement covariances: the observations' eq. 2 covariances (their
    /// extent) and the alignments' (default 0.07). The extent of a cluster is not the
    /// uncertainty of its centroid: with the factor at 1 (and the floor at 0.05 m) the
    /// centroid updates' normalised innovation squared averaged 0.40 per dimension on
    /// `crowded-plaza` and 0.68 on the default street (a consistent filter gives 1), so
    /// the filter trusted its model too much and followed manoeuvres late: a walker who
    /// turned back was called static for 1.5 s. With 0.05–0.1 and 0.04 m the NIS is
    /// 0.84–0.98 and 0.98–1.17, pedestrians within 20 m are found 89–91 % of the time
    /// on `crowded-plaza` (was 84 %) and 93 % on `parked-occlusion` (was 81 %), the mean
    /// AUC of the 15 scenarios goes 0.946 → 0.948 and MOTA rises on 13 of them
    /// (BENCHMARKS.md, session 8). Raise it (to the buffer size m, say) when
    /// observations come from merged windows whose consecutive members share returns.
    pub measurement_inflation: f64,
    /// An unassigned observation starts a track only with at least this many points
    /// ([`crate::track::Observation::size`]; default 3, as `association.min_points`).
    /// Smaller observations may still continue an existing track.
    pub min_birth_points: usize,
    /// [`crate::track::ScanVisibility`]: a point is occluded when a return along its
    /// bearing is nearer than it by more than this, metres (default 0.3).
    pub visibility_margin: f64,
    /// [`crate::track::ScanVisibility`]: beams on each side of the point's bearing that
    /// are consulted (default 1).
    pub visibility_beams: u32,
    /// Shape-aware displacement measurement ([`crate::shape`]).
    pub shape: ShapeConfig,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            acceleration_sigma: 0.3,
            initial_velocity_sigma: 10.0,
            gate_certainty: 0.9999,
            max_association_distance: 3.0,
            confirmation_hits: 3,
            confirmation_window: 5,
            deletion_time: 0.5,
            occlusion_hold_time: 2.0,
            motion_certainty: 0.99,
            min_measurement_sigma: 0.04,
            measurement_inflation: 0.07,
            min_birth_points: 3,
            visibility_margin: 0.3,
            visibility_beams: 1,
            shape: ShapeConfig::default(),
        }
    }
}

impl TrackingConfig {
    /// The association gate on the squared Mahalanobis distance (χ²₂ quantile of
    /// `gate_certainty`).
    pub fn gate_threshold(&self) -> f64 {
        gate::nis_threshold(self.gate_certainty)
    }

    /// The motion-test threshold on `vᵀ P_v⁻¹ v` (χ²₂ quantile of `motion_certainty`).
    pub fn motion_threshold(&self) -> f64 {
        gate::nis_threshold(self.motion_certainty)
    }
}

/// Shape-aware displacement ([`crate::shape`]): translation-only point-to-line alignment of
/// an observation's points to its track's previous points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShapeConfig {
    /// Measure displacements by alignment (default true); otherwise always by centroid.
    pub enabled: bool,
    /// Fewer points than this (in the observation or the template): centroid instead.
    pub min_points: usize,
    /// Observations shorter than this (the length `√(12 λ_max)` of their eq. 2
    /// covariance: a uniform segment of that length) are measured by their centroid,
    /// metres (default 1: walkers and poles by centroid, vehicles and walls by shape; on
    /// the scenarios, aligning walkers' few returns froze their tangential motion).
    pub min_extent: f64,
    /// At most this many points (evenly subsampled) take part in the alignment, on each
    /// side (default 12).
    pub max_points: usize,
    /// At most this many of the template's points (evenly subsampled) are searched for the
    /// neighbours of its normals (default 32).
    pub normal_points: usize,
    /// Neighbours within this radius of a template point fit its tangent line, metres
    /// (default 0.5).
    pub normal_radius: f64,
    /// A neighbourhood is a line when the ratio of its smaller to its larger scatter
    /// eigenvalue is below this (default 0.1); otherwise (a blob, or no neighbour) the
    /// point is matched point-to-point.
    pub line_ratio: f64,
    /// Gauss–Newton iterations, each with new nearest neighbours (default 5).
    pub iterations: u32,
    /// Correspondences farther apart than this are rejected, metres (default 0.5).
    pub max_correspondence_distance: f64,
    /// Fewer correspondences than this: the alignment fails (centroid instead).
    pub min_correspondences: usize,
    /// The alignment fails unless at least this fraction of the observation's (subsampled)
    /// points found a correspondence (default 0.5).
    pub min_overlap: f64,
    /// A direction whose information (eigenvalue of the Gauss–Newton Hessian) is below
    /// this fraction of the largest is unconstrained (default 0.02): along a straight wall.
    pub degeneracy_ratio: f64,
    /// Along an unconstrained direction, measure the displacement of the object's *true
    /// ends* (default true): an end of an elongated observation is true when the scan
    /// sees free space just beyond it ([`crate::track::VisibilityQuery::is_free`]), so
    /// a side-on car or a bus whose both ends are in view is measured along its length,
    /// while a wall cut by the range limit, the field of view or an occluder is not.
    pub ends: bool,
    /// The free-space probe lies this far beyond an end, along the object's axis, metres
    /// (default 0.3).
    pub end_probe: f64,
    /// Standard deviation of an end's position, metres (default 0.1); the point spacing
    /// along the axis is added.
    pub end_sigma: f64,
}

impl Default for ShapeConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            min_points: 3,
            min_extent: 1.0,
            max_points: 12,
            normal_points: 32,
            normal_radius: 0.5,
            line_ratio: 0.1,
            iterations: 5,
            max_correspondence_distance: 0.5,
            min_correspondences: 3,
            min_overlap: 0.5,
            degeneracy_ratio: 0.02,
            ends: true,
            end_probe: 0.3,
            end_sigma: 0.1,
        }
    }
}

/// The 1-based line where the field `path` (dotted, `gating.certainty`) is written in a
/// RON text, or else the nearest enclosing field written there. A small scanner that
/// follows the nesting of parentheses without interpreting values: `name:` inside
/// parentheses is a field; lists, `Some(...)` and tuples add no segment; strings and
/// comments are skipped.
fn field_line(text: &str, path: &str) -> Option<usize> {
    let mut lines = std::collections::HashMap::new();
    let chars: Vec<char> = text.chars().collect();
    // The dotted path of each open bracket; the field the next bracket belongs to.
    let mut stack: Vec<String> = Vec::new();
    let mut pending: Option<String> = None;
    let (mut at, mut line) = (0, 1);
    while let Some(&c) = chars.get(at) {
        let next = chars.get(at + 1).copied();
        match c {
            '\n' => line += 1,
            '/' if next == Some('/') => {
                while chars.get(at + 1).is_some_and(|&c| c != '\n') {
                    at += 1;
                }
            }
            '/' if next == Some('*') => {
                at += 2;
                while let Some(&c) = chars.get(at) {
                    if c == '\n' {
                        line += 1;
                    }
                    if c == '*' && chars.get(at + 1) == Some(&'/') {
                        at += 1;
                        break;
                    }
                    at += 1;
                }
            }
            '"' => {
                at += 1;
                while let Some(&c) = chars.get(at) {
                    match c {
                        '\\' => at += 1,
                        '"' => break,
                        '\n' => line += 1,
                        _ => {}
                    }
                    at += 1;
                }
            }
            '(' | '[' | '{' => {
                let prefix = pending
                    .take()
                    .or_else(|| stack.last().cloned())
                    .unwrap_or_default();
                stack.push(prefix);
            }
            ')' | ']' | '}' => {
                stack.pop();
                pending = None;
            }
            ',' => pending = None,
            c if c.is_alphabetic() || c == '_' => {
                let start = at;
                while chars
                    .get(at + 1)
                    .is_some_and(|c| c.is_alphanumeric() || *c == '_')
                {
                    at += 1;
                }
                let word: String = chars.get(start..=at).unwrap_or_default().iter().collect();
                let mut after = at + 1;
                while chars.get(after).is_some_and(|c| *c == ' ' || *c == '\t') {
                    after += 1;
                }
                if !stack.is_empty() && chars.get(after) == Some(&':') {
                    let field = match stack.last() {
                        Some(prefix) if !prefix.is_empty() => format!("{prefix}.{word}"),
                        _ => word,
                    };
                    lines.entry(field.clone()).or_insert(line);
                    pending = Some(field);
                    at = after;
                }
            }
            _ => {}
        }
        at += 1;
    }
    let mut path = path;
    loop {
        if let Some(&line) = lines.get(path) {
            return Some(line);
        }
        path = &path[..path.rfind('.')?];
    }
}

/// The largest detector configuration file that is read, bytes: 1 MiB (every setting
/// written out takes under 4 KB).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// A configuration that could not be read or does not make sense.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The RON text does not parse into a [`DetectorConfig`].
    #[error("{name}:{line}:{column}: {message}")]
    Parse {
        /// Name of the source (a file name).
        name: String,
        /// 1-based line.
        line: usize,
        /// 1-based column (characters).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A value of a configuration read from a source is out of its valid range:
    /// `location` is `NAME:LINE` (the line of the field, or of the nearest enclosing field
    /// written there) or `NAME` alone.
    #[error("{location}: {error}")]
    InSource {
        /// `NAME:LINE` or `NAME`.
        location: String,
        /// The [`ConfigError::Invalid`] value.
        error: Box<ConfigError>,
    },
    /// A value is out of its valid range.
    #[error("config field `{field}` = {value}: {reason}")]
    Invalid {
        /// Dotted path of the field.
        field: &'static str,
        /// The offending value, as text.
        value: String,
        /// What it must be.
        reason: &'static str,
    },
}

impl DetectorConfig {
    /// Parses a configuration from RON text; `name` (a file name) is used in errors, which
    /// carry the line and column. The result is validated.
    pub fn from_ron_str(text: &str, name: &str) -> Result<DetectorConfig, ConfigError> {
        let config: DetectorConfig = ron::from_str(text).map_err(|error| ConfigError::Parse {
            name: name.to_owned(),
            line: error.span.start.line,
            column: error.span.start.col,
            message: error.code.to_string(),
        })?;
        config.validate().map_err(|error| {
            let location = match &error {
                ConfigError::Invalid { field, .. } => match field_line(text, field) {
                    Some(line) => format!("{name}:{line}"),
                    None => name.to_owned(),
                },
                _ => name.to_owned(),
            };
            ConfigError::InSource {
                location,
                error: Box::new(error),
            }
        })?;
        Ok(config)
    }

    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn positive(field: &'static str, value: f64) -> Result<(), ConfigError> {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(ConfigError::Invalid {
                    field,
                    value: value.to_string(),
                    reason: "must be finite and positive",
                })
            }
        }
        fn non_negative(field: &'static str, value: f64) -> Result<(), ConfigError> {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(ConfigError::Invalid {
                    field,
                    value: value.to_string(),
                    reason: "must be finite and not negative",
                })
            }
        }
        fn probability_open(field: &'static str, value: f64) -> Result<(), ConfigError> {
            if value > 0.0 && value < 1.0 {
                Ok(())
            } else {
                Err(ConfigError::Invalid {
                    field,
                    value: value.to_string(),
                    reason: "must be strictly between 0 and 1",
                })
            }
        }
        fn unit_interval(field: &'static str, value: f64) -> Result<(), ConfigError> {
            if (0.0..=1.0).contains(&value) {
                Ok(())
            } else {
                Err(ConfigError::Invalid {
                    field,
                    value: value.to_string(),
                    reason: "must be between 0 and 1",
                })
            }
        }
        fn at_least_one(field: &'static str, value: usize) -> Result<(), ConfigError> {
            if value >= 1 {
                Ok(())
            } else {
                Err(ConfigError::Invalid {
                    field,
                    value: value.to_string(),
                    reason: "must be at least 1",
                })
            }
        }
        positive(
            "segmentation.distance_threshold",
            self.segmentation.distance_threshold,
        )?;
        non_negative("mixed_pixels.min_gap", self.mixed_pixels.min_gap)?;
        unit_interval(
            "mixed_pixels.max_neighbour_ratio",
            self.mixed_pixels.max_neighbour_ratio,
        )?;
        if let Some(incidence) = self.segmentation.breakpoint_incidence
            && !(incidence > 0.0 && incidence < std::f64::consts::FRAC_PI_2)
        {
            return Err(ConfigError::Invalid {
                field: "segmentation.breakpoint_incidence",
                value: incidence.to_string(),
                reason: "must be an angle strictly between 0 and π/2 radians",
            });
        }
        let registration = &self.registration;
        positive(
            "registration.translation_epsilon",
            registration.translation_epsilon,
        )?;
        positive(
            "registration.rotation_epsilon",
            registration.rotation_epsilon,
        )?;
        positive(
            "registration.max_correspondence_distance",
            registration.max_correspondence_distance,
        )?;
        non_negative(
            "registration.min_correspondence_distance",
            registration.min_correspondence_distance,
        )?;
        positive(
            "registration.outlier_median_factor",
            registration.outlier_median_factor,
        )?;
        positive(
            "registration.normal_max_distance",
            registration.normal_max_distance,
        )?;
        non_negative(
            "registration.normal_range_factor",
            registration.normal_range_factor,
        )?;
        at_least_one(
            "registration.normal_neighbours",
            registration.normal_neighbours,
        )?;
        let coarse = &registration.coarse_search;
        non_negative(
            "registration.coarse_search.rotation_range",
            coarse.rotation_range,
        )?;
        positive(
            "registration.coarse_search.rotation_step",
            coarse.rotation_step,
        )?;
        non_negative(
            "registration.coarse_search.translation_range",
            coarse.translation_range,
        )?;
        positive(
            "registration.coarse_search.translation_step",
            coarse.translation_step,
        )?;
        at_least_one("registration.coarse_search.max_points", coarse.max_points)?;
        non_negative(
            "registration.degeneracy_eigenvalue_threshold",
            registration.degeneracy_eigenvalue_threshold,
        )?;
        non_negative(
            "registration.degeneracy_relative_threshold",
            registration.degeneracy_relative_threshold,
        )?;
        let global = &registration.global_alignment;
        non_negative(
            "registration.global_alignment.rotation_range",
            global.rotation_range,
        )?;
        positive(
            "registration.global_alignment.rotation_step",
            global.rotation_step,
        )?;
        non_negative(
            "registration.global_alignment.translation_range",
            global.translation_range,
        )?;
        positive(
            "registration.global_alignment.resolution",
            global.resolution,
        )?;
        at_least_one(
            "registration.global_alignment.block_cells",
            global.block_cells,
        )?;
        at_least_one("registration.global_alignment.levels", global.levels)?;
        positive("registration.global_alignment.max_range", global.max_range)?;
        at_least_one(
            "registration.global_alignment.max_points",
            global.max_points,
        )?;
        positive(
            "registration.global_alignment.refine_gate",
            global.refine_gate,
        )?;
        at_least_one(
            "registration.global_alignment.candidates",
            global.candidates,
        )?;
        non_negative(
            "registration.global_alignment.candidate_separation",
            global.candidate_separation,
        )?;
        non_negative(
            "registration.global_alignment.candidate_rotation_separation",
            global.candidate_rotation_separation,
        )?;
        unit_interval(
            "registration.global_alignment.candidate_min_score",
            global.candidate_min_score,
        )?;
        let failure = &registration.failure;
        non_negative(
            "registration.failure.min_inlier_fraction",
            failure.min_inlier_fraction,
        )?;
        non_negative(
            "registration.failure.verify_inlier_fraction",
            failure.verify_inlier_fraction,
        )?;
        positive("registration.failure.max_rmse", failure.max_rmse)?;
        positive(
            "registration.failure.max_translation",
            failure.max_translation,
        )?;
        positive("registration.failure.max_rotation", failure.max_rotation)?;
        non_negative("registration.failure.jump_margin", failure.jump_margin)?;
        let keyframe = &self.registration.keyframe;
        non_negative("registration.keyframe.distance", keyframe.distance)?;
        non_negative(
            "registration.exclude_min_speed",
            self.registration.exclude_min_speed,
        )?;
        non_negative("registration.keyframe.rotation", keyframe.rotation)?;
        let consensus = &self.registration.consensus;
        positive("registration.consensus.tolerance", consensus.tolerance)?;
        positive(
            "registration.consensus.min_information",
            consensus.min_information,
        )?;
        non_negative("registration.consensus.min_objects", consensus.min_objects)?;
        non_negative(
            "registration.consensus.hold_max_spread",
            consensus.hold_max_spread,
        )?;
        non_negative(
            "registration.consensus.segment_distance",
            consensus.segment_distance,
        )?;
        non_negative(
            "registration.consensus.segment_range_factor",
            consensus.segment_range_factor,
        )?;
        non_negative("registration.consensus.fine_scale", consensus.fine_scale)?;
        non_negative("registration.consensus.fine_margin", consensus.fine_margin)?;
        non_negative(
            "registration.consensus.fine_prior_weight",
            consensus.fine_prior_weight,
        )?;
        non_negative(
            "registration.consensus.fine_prior_max_disagreement",
            consensus.fine_prior_max_disagreement,
        )?;
        at_least_one(
            "registration.keyframe.max_scans",
            keyframe.max_scans as usize,
        )?;
        non_negative("noise.range_sigma", self.noise.range_sigma)?;
        non_negative("noise.bearing_sigma", self.noise.bearing_sigma)?;
        positive("association.max_distance", self.association.max_distance)?;
        let certainty = self.gating.certainty;
        if !(certainty > 0.0 && certainty < 1.0) {
            return Err(ConfigError::Invalid {
                field: "gating.certainty",
                value: certainty.to_string(),
                reason: "must be strictly between 0 and 1",
            });
        }
        if let Some(threshold) = self.gating.nis_threshold {
            non_negative("gating.nis_threshold", threshold)?;
        }
        positive("gating.covariance_floor", self.gating.covariance_floor)?;
        non_negative("deterministic.threshold", self.deterministic.threshold)?;
        at_least_one("integration.buffer_size", self.integration.buffer_size)?;
        at_least_one("integration.separation", self.integration.separation)?;
        at_least_one("occlusion.target_samples", self.occlusion.target_samples)?;
        at_least_one(
            "occlusion.occluder_samples",
            self.occlusion.occluder_samples,
        )?;
        non_negative(
            "occlusion.min_shadow_half_angle",
            self.occlusion.min_shadow_half_angle,
        )?;
        non_negative("occlusion.range_margin", self.occlusion.range_margin)?;
        let threshold = self.occlusion.threshold;
        if !(0.0..=1.0).contains(&threshold) {
            return Err(ConfigError::Invalid {
                field: "occlusion.threshold",
                value: threshold.to_string(),
                reason: "must be a probability in [0, 1]",
            });
        }
        let free_space = &self.free_space;
        if free_space.baselines.is_empty() || free_space.baselines.iter().any(|&b| b == 0 || b > 64)
        {
            return Err(ConfigError::Invalid {
                field: "free_space.baselines",
                value: format!("{:?}", free_space.baselines),
                reason: "must be a non-empty list of scan counts from 1 to 64",
            });
        }
        non_negative("free_space.margin", free_space.margin)?;
        non_negative("free_space.margin_per_metre", free_space.margin_per_metre)?;
        if !(free_space.evidence_rate > 0.0 && free_space.evidence_rate <= 1.0) {
            return Err(ConfigError::Invalid {
                field: "free_space.evidence_rate",
                value: free_space.evidence_rate.to_string(),
                reason: "must be in (0, 1]",
            });
        }
        non_negative("free_space.min_evidence", free_space.min_evidence)?;
        let tracking = &self.tracking;
        positive("tracking.acceleration_sigma", tracking.acceleration_sigma)?;
        positive(
            "tracking.initial_velocity_sigma",
            tracking.initial_velocity_sigma,
        )?;
        probability_open("tracking.gate_certainty", tracking.gate_certainty)?;
        positive(
            "tracking.max_association_distance",
            tracking.max_association_distance,
        )?;
        let hits = tracking.confirmation_hits;
        let window = tracking.confirmation_window;
        if !(1..=64).contains(&window) || hits < 1 || hits > window {
            return Err(ConfigError::Invalid {
                field: "tracking.confirmation_hits",
                value: format!("{hits} of {window}"),
                reason: "must satisfy 1 <= confirmation_hits <= confirmation_window <= 64",
            });
        }
        non_negative("tracking.deletion_time", tracking.deletion_time)?;
        non_negative("tracking.occlusion_hold_time", tracking.occlusion_hold_time)?;
        probability_open("tracking.motion_certainty", tracking.motion_certainty)?;
        positive(
            "tracking.min_measurement_sigma",
            tracking.min_measurement_sigma,
        )?;
        positive(
            "tracking.measurement_inflation",
            tracking.measurement_inflation,
        )?;
        at_least_one("tracking.min_birth_points", tracking.min_birth_points)?;
        non_negative("tracking.visibility_margin", tracking.visibility_margin)?;
        let shape = &tracking.shape;
        at_least_one("tracking.shape.min_points", shape.min_points)?;
        if shape.max_points < shape.min_points {
            return Err(ConfigError::Invalid {
                field: "tracking.shape.max_points",
                value: shape.max_points.to_string(),
                reason: "must be at least tracking.shape.min_points",
            });
        }
        at_least_one("tracking.shape.normal_points", shape.normal_points)?;
        non_negative("tracking.shape.min_extent", shape.min_extent)?;
        positive("tracking.shape.normal_radius", shape.normal_radius)?;
        probability_open("tracking.shape.line_ratio", shape.line_ratio)?;
        positive(
            "tracking.shape.max_correspondence_distance",
            shape.max_correspondence_distance,
        )?;
        at_least_one(
            "tracking.shape.min_correspondences",
            shape.min_correspondences,
        )?;
        if !(0.0..=1.0).contains(&shape.min_overlap) {
            return Err(ConfigError::Invalid {
                field: "tracking.shape.min_overlap",
                value: shape.min_overlap.to_string(),
                reason: "must be a fraction in [0, 1]",
            });
        }
        probability_open("tracking.shape.degeneracy_ratio", shape.degeneracy_ratio)?;
        positive("tracking.shape.end_probe", shape.end_probe)?;
        positive("tracking.shape.end_sigma", shape.end_sigma)?;
        Ok(())
    }
}
