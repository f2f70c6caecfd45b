//! The detector's layers in both spaces: the clusters' ellipses (coloured by label), the
//! aligned previous buffer, the associations, the dynamic detections and the occlusion
//! demotions, with the tracker's confirmed tracks ([`super::tracks`]), logged together.

use detector::{FrameResult, Label};
use rerun::{Boxes2D, LineStrips2D, Points2D};

use super::colours;
use super::recorder::Recorder;
use super::shapes::{self, Rigid};
use super::tracks;
use super::widths::{self, ui};

/// Segments of the ellipse of a cluster too small to be associated (always unknown).
const SMALL_CLUSTER_SEGMENTS: usize = 6;
/// Ellipses are drawn at this many standard deviations.
pub(super) const SIGMAS: f64 = 3.0;

impl Recorder {
    /// Whether a cluster was demoted to static by occlusion checking: its NIS passed the
    /// gate, the occlusion probability explained the move.
    pub(super) fn demoted(&self, cluster: &detector::Cluster) -> bool {
        let Some(threshold) = self.occlusion_threshold else {
            return false;
        };
        cluster.label == Label::Static
            && cluster
                .score
                .is_some_and(|score| score > self.nis_threshold)
            && cluster.p_occluded.is_some_and(|p| p > threshold)
    }

    /// The detector's layers in both spaces.
    pub(super) fn log_detector(&mut self, result: &FrameResult, world_from_sensor: &Rigid) {
        for world in [false, true] {
            let xf = if world {
                *world_from_sensor
            } else {
                Rigid::IDENTITY
            };
            let space = if world { &self.world } else { &self.sensor };
            let clusters = &result.clusters;

            let strips = clusters.iter().map(|c| {
                let segments = if c.points.len() >= self.min_points {
                    shapes::SEGMENTS
                } else {
                    SMALL_CLUSTER_SEGMENTS
                };
                shapes::ellipse(c.mean, c.cov, SIGMAS, segments, &xf)
            });
            let cluster_layer = LineStrips2D::new(strips)
                .with_colors(clusters.iter().map(|c| colours::label(c.label)))
                .with_radii([ui(widths::CLUSTER)]);

            let previous = LineStrips2D::new(result.associations.iter().map(|a| {
                shapes::ellipse(
                    a.previous_mean,
                    a.previous_cov,
                    SIGMAS,
                    shapes::SEGMENTS,
                    &xf,
                )
            }))
            .with_colors([colours::PREVIOUS])
            .with_radii([ui(widths::PREVIOUS)]);

            let associations = LineStrips2D::new(result.associations.iter().filter_map(|a| {
                let current = clusters.get(a.current)?;
                Some([xf.point_f32(a.previous_mean), xf.point_f32(current.mean)])
            }))
            .with_colors([colours::ASSOCIATION])
            .with_radii([ui(widths::ASSOCIATION)]);

            let dynamic: Vec<&detector::Cluster> = clusters
                .iter()
                .filter(|c| c.label == Label::Dynamic)
                .collect();
            let boxes = Boxes2D::from_centers_and_half_sizes(
                dynamic.iter().map(|c| xf.point_f32(c.mean)),
                dynamic
                    .iter()
                    .map(|c| shapes::half_extent(c.cov, SIGMAS, &xf)),
            )
            .with_colors([colours::DYNAMIC])
            .with_radii([ui(widths::DYNAMIC)])
            .with_labels(
                dynamic
                    .iter()
                    .map(|c| format!("dynamic, score {:.1}", c.score.unwrap_or(f64::NAN))),
            );

            let demoted: Vec<&detector::Cluster> =
                clusters.iter().filter(|c| self.demoted(c)).collect();
            let occluded = Points2D::new(demoted.iter().map(|c| xf.point_f32(c.mean)))
                .with_colors([colours::OCCLUDED])
                .with_radii([ui(widths::OCCLUDED)])
                .with_labels(
                    demoted
                        .iter()
                        .map(|c| format!("occluded, p {:.2}", c.p_occluded.unwrap_or(f64::NAN))),
                );

            let (velocity, track_labels, covariance) = tracks::layers(clusters, &xf);

            let paths = [
                space.clusters.clone(),
                space.previous.clone(),
                space.associations.clone(),
                space.dynamic.clone(),
                space.occluded.clone(),
                space.track_velocity.clone(),
                space.track_covariance.clone(),
                space.track_labels.clone(),
            ];
            let results = [
                self.rec.log(paths[0].clone(), &cluster_layer),
                self.rec.log(paths[1].clone(), &previous),
                self.rec.log(paths[2].clone(), &associations),
                self.rec.log(paths[3].clone(), &boxes),
                self.rec.log(paths[4].clone(), &occluded),
                self.rec.log(paths[5].clone(), &velocity),
                self.rec.log(paths[6].clone(), &covariance),
                self.rec.log(paths[7].clone(), &track_labels),
            ];
            for r in results {
                self.note(r);
            }
        }
    }
}
