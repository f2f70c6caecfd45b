//! Radii and half line widths, in UI points (rerun draws them at this size at any zoom, so
//! that returns, outlines and ellipses stay visible), and [`ui`], the radius of so many
//! points.

use rerun::components::Radius;

/// A static return.
pub(super) const RETURN: f32 = 1.5;
/// A return on a moving object.
pub(super) const MOVING_RETURN: f32 = 2.5;
/// A return of a scored cluster, coloured by outcome (over the return).
pub(super) const OUTCOME_RETURN: f32 = 2.5;
/// Static outlines (buildings, furniture, parked cars).
pub(super) const STATIC: f32 = 0.75;
/// Agent routes.
pub(super) const ROUTE: f32 = 0.5;
/// The ego's route.
pub(super) const EGO_ROUTE: f32 = 0.75;
/// The ego outline.
pub(super) const EGO: f32 = 1.25;
/// The ego trail.
pub(super) const TRAIL: f32 = 1.0;
/// The field of view.
pub(super) const FOV: f32 = 0.75;
/// Ground-truth outlines.
pub(super) const TRUTH: f32 = 1.0;
/// The dot a ground-truth label hangs on.
pub(super) const TRUTH_LABEL_DOT: f32 = 1.5;
/// Velocity arrows.
pub(super) const ARROW: f32 = 1.0;
/// Cluster ellipses.
pub(super) const CLUSTER: f32 = 1.25;
/// Previous (aligned) cluster ellipses.
pub(super) const PREVIOUS: f32 = 0.75;
/// Association lines.
pub(super) const ASSOCIATION: f32 = 1.0;
/// Dynamic detection boxes.
pub(super) const DYNAMIC: f32 = 1.5;
/// Occlusion demotion markers.
pub(super) const OCCLUDED: f32 = 4.0;
/// Track velocity arrows.
pub(super) const TRACK_ARROW: f32 = 1.5;
/// The dot a moving track's id hangs on.
pub(super) const TRACK_LABEL_DOT: f32 = 1.0;
/// Track velocity-covariance ellipses.
pub(super) const TRACK_ELLIPSE: f32 = 0.75;
/// Scoring outcome markers (TP, FP at cluster means, FN at missed objects).
pub(super) const OUTCOME: f32 = 5.0;

/// A radius (or half line width) of `points` UI points.
pub(super) fn ui(points: f32) -> Radius {
    Radius::new_ui_points(points)
}
