//! The tracker's confirmed tracks, in one space: the velocity arrow from the cluster's
//! mean (coloured moving or static), the id of the tracks of dynamic clusters, and the
//! 2σ ellipse of the arrow's tip (the velocity covariance).

use detector::Label;
use rerun::{Arrows2D, LineStrips2D, Points2D};

use super::colours;
use super::shapes::{self, Rigid};
use super::widths::{self, ui};

/// Track velocity-covariance ellipses are drawn at this many standard deviations.
const TRACK_SIGMAS: f64 = 2.0;
/// Track velocity arrows show this many seconds of motion.
const TRACK_ARROW_S: f64 = 1.0;

/// The layers of the confirmed tracks of `clusters` mapped through `xf`: the velocity
/// arrows, the ids, the velocity-covariance ellipses.
pub(super) fn layers(
    clusters: &[detector::Cluster],
    xf: &Rigid,
) -> (Arrows2D, Points2D, LineStrips2D) {
    // Confirmed tracks: the 1 s velocity arrow from the cluster's mean, labelled
    // with the id, and the 2σ ellipse of the arrow's tip (velocity covariance).
    let tracks: Vec<(&detector::Cluster, detector::result::TrackState)> = clusters
        .iter()
        .filter_map(|c| c.track.filter(|t| t.confirmed).map(|t| (c, t)))
        .collect();
    let track_colour = |c: &detector::Cluster| {
        if c.label == Label::Dynamic {
            colours::TRACK_MOVING
        } else {
            colours::TRACK_STATIC
        }
    };
    let arrow = |t: &detector::result::TrackState| {
        let [vx, vy] = t.velocity;
        [vx * TRACK_ARROW_S, vy * TRACK_ARROW_S]
    };
    let velocity = Arrows2D::from_vectors(tracks.iter().map(|(_, t)| {
        let [x, y] = xf.vector(arrow(t));
        [x as f32, y as f32]
    }))
    .with_origins(tracks.iter().map(|(c, _)| xf.point_f32(c.mean)))
    .with_colors(tracks.iter().map(|(c, _)| track_colour(c)))
    .with_radii([ui(widths::TRACK_ARROW)]);
    // Ids only on the tracks of dynamic clusters (detections): the static tracks'
    // ids would cover the scene.
    let moving: Vec<&(&detector::Cluster, detector::result::TrackState)> = tracks
        .iter()
        .filter(|(c, _)| c.label == Label::Dynamic)
        .collect();
    let track_labels = Points2D::new(moving.iter().map(|(c, _)| xf.point_f32(c.mean)))
        .with_colors([colours::TRACK_MOVING])
        .with_labels(moving.iter().map(|(_, t)| format!("#{}", t.id)))
        .with_radii([ui(widths::TRACK_LABEL_DOT)]);
    let covariance = LineStrips2D::new(tracks.iter().map(|(c, t)| {
        let [dx, dy] = arrow(t);
        let scale = TRACK_ARROW_S * TRACK_ARROW_S;
        let cov = t.velocity_covariance.map(|row| row.map(|v| v * scale));
        shapes::ellipse(
            [c.mean[0] + dx, c.mean[1] + dy],
            cov,
            TRACK_SIGMAS,
            shapes::SEGMENTS,
            xf,
        )
    }))
    .with_colors(tracks.iter().map(|(c, _)| track_colour(c)))
    .with_radii([ui(widths::TRACK_ELLIPSE)]);
    (velocity, track_labels, covariance)
}
