//! The entity tree of a recording. Two spaces show the same scan:
//!
//! - `world/…`: world coordinates (the simulator's world frame; for recorded logs, the
//!   first scan's sensor frame chained through the ICP registrations), each sensor-frame
//!   item mapped through `world_from_sensor`;
//! - `sensor/…`: the current scan's sensor frame (x forward, y left), where the detector
//!   works.
//!
//! Under each: `static/` (buildings, furniture, parked cars, routes; world only), `ego/`,
//! `fov`, `scan/returns`, `truth/` (ground-truth boxes and velocities; simulated runs
//! only), `detector/` (clusters, the aligned previous buffer, associations, dynamic
//! detections, occlusion demotions), `tracks/` (the tracker's confirmed tracks: id,
//! velocity, velocity covariance) and `score/outcomes` (TP/FP/FN markers; simulated
//! runs only). Time series live under `metrics/`, text entries under `log`, the Table I
//! so far and the colour legend under `report/`. The default layout is in
//! [`super::blueprint`].

/// The world space.
pub const WORLD: &str = "world";
/// The sensor space.
pub const SENSOR: &str = "sensor";

/// Building footprints (world, static).
pub const BUILDINGS: &str = "world/static/buildings";
/// Street furniture outlines (world, static).
pub const FURNITURE: &str = "world/static/furniture";
/// Parked car outlines (world, static).
pub const PARKED: &str = "world/static/parked";
/// Routes of the agents (world, static).
pub const AGENT_ROUTES: &str = "world/static/routes/agents";
/// Route of the ego vehicle (world, static).
pub const EGO_ROUTE: &str = "world/static/routes/ego";

/// Ego outline, relative to a space root.
pub const EGO_OUTLINE: &str = "ego/outline";
/// Ego trail (world only).
pub const EGO_TRAIL: &str = "world/ego/trail";
/// Field of view of the sensor, relative to a space root.
pub const FOV: &str = "fov";
/// The returns of the scan, relative to a space root.
pub const RETURNS: &str = "scan/returns";
/// Ground-truth object outlines, relative to a space root.
pub const TRUTH_BOXES: &str = "truth/boxes";
/// Ground-truth velocities (1 s arrows), relative to a space root.
pub const TRUTH_VELOCITY: &str = "truth/velocity";
/// Labels of the ground-truth moving objects within range (class, id, speed), as points
/// at their centres, relative to a space root: the only labels of the ground truth.
pub const TRUTH_LABELS: &str = "truth/labels";
/// Clusters' 3σ ellipses (eq. 2), relative to a space root.
pub const CLUSTERS: &str = "detector/clusters";
/// The earlier clusters, ICP-aligned into the current frame, relative to a space root.
pub const PREVIOUS: &str = "detector/previous";
/// Association lines (earlier mean → current mean), relative to a space root.
pub const ASSOCIATIONS: &str = "detector/associations";
/// Dynamic detections as boxes (3σ extent), relative to a space root.
pub const DYNAMIC: &str = "detector/dynamic";
/// Clusters demoted to static by occlusion checking, relative to a space root.
pub const OCCLUDED: &str = "detector/occluded";
/// Confirmed tracks' velocities as 1 s arrows from their cluster's mean, coloured moving /
/// static, relative to a space root: one instance per confirmed track.
pub const TRACK_VELOCITY: &str = "tracks/velocity";
/// The ids (`#id`) of the confirmed tracks whose cluster is dynamic, as labelled points at
/// the cluster's mean, relative to a space root (the static tracks' ids are not shown).
pub const TRACK_LABELS: &str = "tracks/labels";
/// Confirmed tracks' 2σ velocity-covariance ellipses (of the 1 s arrow's tip, centred
/// on it), same order and colours as [`TRACK_VELOCITY`], relative to a space root.
pub const TRACK_COVARIANCE: &str = "tracks/covariance";
/// Scoring outcomes (TP, FP at cluster means; FN at missed objects), relative to a space root.
pub const OUTCOMES: &str = "score/outcomes";

/// The current scan's returns of the scored clusters, coloured by the cluster's outcome
/// (TP, FP, FN, TN; probabilistic scheme), relative to a space root.
pub const OUTCOME_RETURNS: &str = "score/returns";

/// Text log: collisions, runs of failed registrations, runs of empty scans.
pub const LOG: &str = "log";
/// The world view's origin: a frame at the ego's position (translation only, world
/// axes), so that the world view follows the ego.
pub const FOLLOW: &str = "world/follow";
/// Table I so far (Markdown text document, updated as the run goes; simulated runs).
pub const TABLE: &str = "report/table_one";
/// The legend of the colours (static Markdown text document).
pub const LEGEND: &str = "report/legend";

/// ICP root-mean-square error, metres.
pub const ICP_RMSE: &str = "metrics/icp/rmse";
/// ICP iterations.
pub const ICP_ITERATIONS: &str = "metrics/icp/iterations";
/// ICP degeneracy (smallest / largest eigenvalue).
pub const ICP_DEGENERACY: &str = "metrics/icp/degeneracy";
/// Fraction of ICP inliers.
pub const ICP_INLIERS: &str = "metrics/icp/inlier_fraction";
/// Registration translation error against the truth, metres.
pub const REG_TRANSLATION: &str = "metrics/registration/translation_error";
/// Scans whose registration failed (ICP did not converge): a point of value 1 at each,
/// the timeline's marker of failing scans.
pub const REG_FAILED: &str = "metrics/registration/failed";
/// Registration rotation error against the truth, radians.
pub const REG_ROTATION: &str = "metrics/registration/rotation_error";
/// Clusters per frame.
pub const CLUSTERS_TOTAL: &str = "metrics/clusters/total";
/// Dynamic clusters per frame (probabilistic scheme).
pub const CLUSTERS_DYNAMIC: &str = "metrics/clusters/dynamic";
/// Running true positive rate (probabilistic scheme).
pub const RUNNING_TPR: &str = "metrics/rates/tpr";
/// Running false positive rate (probabilistic scheme).
pub const RUNNING_FPR: &str = "metrics/rates/fpr";
/// Frames per second of the loop (wall clock, smoothed).
pub const FRAMES_PER_S: &str = "metrics/frames_per_s";

/// The path of `relative` under the space `root`.
pub fn under(root: &str, relative: &str) -> String {
    format!("{root}/{relative}")
}
