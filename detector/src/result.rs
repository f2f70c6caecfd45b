//! Output: what the detector found in one frame.

use serde::{Deserialize, Serialize};

use crate::scan::Pose2;

/// Classification of a cluster.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Label {
    /// Associated, and the gate says it moved (and occlusion does not explain it).
    Dynamic,
    /// Associated, and the gate says it did not move (or occlusion explains the move).
    Static,
    /// No correspondence in the earlier scan (new, or too few points).
    Unknown,
}

/// A point of a cluster: which buffered scan (0 = the current one, 1 = the one before, …)
/// and which beam of it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct PointRef {
    /// Age of the scan in the buffer: 0 is the scan just processed.
    pub age: u16,
    /// Beam index in that scan.
    pub beam: u32,
}

/// Scan registration result (ICP), Section II-B.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Registration {
    /// The current scan's pose in the previous scan's frame: `previous_from_current`.
    pub previous_from_current: Pose2,
    /// Root-mean-square distance of the inlier correspondences at convergence, metres.
    pub rmse: f64,
    /// ICP iterations used.
    pub iterations: u32,
    /// Whether the convergence criterion was met before the iteration cap.
    pub converged: bool,
    /// Degeneracy of the geometry: ratio of the smallest to the largest eigenvalue of the
    /// translational information matrix (near 0: a long bare wall constrains motion along it poorly).
    pub degeneracy: f64,
    /// Fraction of current points with an inlier correspondence.
    pub inlier_fraction: f64,
    /// Covariance of `previous_from_current` in (x m, y m, θ rad): the residual variance
    /// times the inverse of the Gauss–Newton Hessian at the solution; along an
    /// unconstrained (degenerate) direction, where the estimate kept the prior, the
    /// prior's variance (1 without a prior).
    #[serde(default)]
    pub covariance: [[f64; 3]; 3],
    /// Whether some direction of the motion is not constrained by the geometry (an
    /// eigenvalue of the Hessian below `degeneracy_eigenvalue_threshold`).
    #[serde(default)]
    pub degenerate: bool,
    /// The least-constrained direction (unit vector in x, y, θ) when degenerate.
    #[serde(default)]
    pub degenerate_direction: Option<[f64; 3]>,
    /// Whether the estimate came from the global alignment (no prior, or a re-acquisition
    /// after the prior failed).
    #[serde(default)]
    pub global_alignment: bool,
}

/// A cluster of the current (merged) point set, in the current scan's sensor frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cluster {
    /// Mean of the points, eq. 2, metres.
    pub mean: [f64; 2],
    /// Mixture covariance, eq. 2, m² (`[[xx, xy], [xy, yy]]`).
    pub cov: [[f64; 2]; 2],
    /// Its points, by scan age and beam.
    pub points: Vec<PointRef>,
    /// The classification after gating and occlusion checking (primary scheme: probabilistic).
    pub label: Label,
    /// Classification by the deterministic baseline (centroid displacement threshold), with
    /// the same occlusion checking.
    pub label_deterministic: Label,
    /// The score `label` is decided on (dynamic when it exceeds the detector's decision
    /// threshold, [`crate::DetectorConfig::decision_threshold`]): the NIS (eq. 3) for the
    /// paper's pipeline; `None` when the cluster was not classified. ROC curves sweep it.
    pub score: Option<f64>,
    /// Normalised innovation squared against its correspondence (eq. 3); `None` without one.
    pub nis: Option<f64>,
    /// Displacement of the mean from its correspondence, metres; `None` without one.
    pub displacement: Option<f64>,
    /// Probability that its apparent motion is explained by occlusion (eq. 6); `None` when
    /// not evaluated.
    pub p_occluded: Option<f64>,
    /// The track the cluster's newest returns went to ([`crate::track`]); `None` without
    /// tracking, or when they went to none.
    pub track: Option<TrackState>,
}

/// A cluster's track, as the tracker left it after this frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackState {
    /// Track id (never reused within a run).
    pub id: u64,
    /// Velocity over ground, m/s, in the current sensor frame's axes.
    pub velocity: [f64; 2],
    /// Its covariance, m²/s², same axes.
    pub velocity_covariance: [[f64; 2]; 2],
    /// Confirmed (M hits of N scans); the label is `Unknown` until then.
    pub confirmed: bool,
}

/// A correspondence between a current cluster and an earlier one (Section III-A).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Association {
    /// Index into [`FrameResult::clusters`].
    pub current: usize,
    /// Mean of the earlier cluster, aligned into the current sensor frame, metres.
    pub previous_mean: [f64; 2],
    /// Covariance of the earlier cluster, rotated into the current sensor frame.
    pub previous_cov: [[f64; 2]; 2],
}

/// Everything the detector found in one frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameResult {
    /// The scan's stamp, seconds.
    pub stamp: f64,
    /// Registration against the previous scan; `None` for the first scan.
    pub registration: Option<Registration>,
    /// Clusters of the current (merged) point set.
    pub clusters: Vec<Cluster>,
    /// Correspondences that survived the minimum-points filter.
    pub associations: Vec<Association>,
}
