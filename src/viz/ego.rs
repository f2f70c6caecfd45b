//! The ego's layers: its outline ([`EgoShape`]), the frame the world view follows, the
//! trail, and the field of view (static in the sensor space, moved with the sensor in the
//! world space).

use rerun::{LineStrips2D, Transform3D};

use super::recorder::Recorder;
use super::shapes::{self, Rigid};
use super::widths::{self, ui};
use super::{colours, entities};

/// Longest ego trail drawn, in points.
pub(super) const TRAIL_LENGTH: usize = 300;
/// The trail takes a point (and is logged) every this many scans.
const TRAIL_EVERY: u64 = 5;
/// Radius of the field-of-view wedge, metres (at most the sensor's maximum range).
pub(super) const FOV_RADIUS: f64 = 30.0;

/// The outline of the ego vehicle in its own frame.
#[derive(Clone, Copy, Debug)]
pub(super) enum EgoShape {
    Box { length: f64, width: f64 },
    Disc { radius: f64 },
}

impl EgoShape {
    pub(super) fn of(shape: sim::scenario::Shape) -> EgoShape {
        match shape {
            sim::scenario::Shape::Box { length, width } => EgoShape::Box { length, width },
            sim::scenario::Shape::Circle { radius } => EgoShape::Disc { radius },
        }
    }

    pub(super) fn outline(&self, a_from_vehicle: &Rigid) -> Vec<[f32; 2]> {
        match *self {
            EgoShape::Box { length, width } => shapes::box_outline(a_from_vehicle, length, width),
            EgoShape::Disc { radius } => shapes::disc_outline(a_from_vehicle, radius),
        }
    }
}

impl Recorder {
    /// The field of view: static in the sensor space (logged on the first scan), moved
    /// with the sensor in the world space.
    pub(super) fn log_fov(
        &mut self,
        angle_min: f64,
        angle_max: f64,
        range_max: f64,
        world_from_sensor: &Rigid,
    ) {
        if self.fov_in_sensor.is_empty() {
            let radius = if range_max.is_finite() && range_max > 0.0 {
                range_max.min(FOV_RADIUS)
            } else {
                FOV_RADIUS
            };
            self.fov_in_sensor = shapes::fov_wedge(angle_min, angle_max, radius);
            let strip: Vec<[f32; 2]> = self
                .fov_in_sensor
                .iter()
                .map(|p| Rigid::IDENTITY.point_f32(*p))
                .collect();
            let path = self.sensor.fov.clone();
            self.log_static(
                path,
                &LineStrips2D::new([strip])
                    .with_colors([colours::FIELD_OF_VIEW])
                    .with_radii([ui(widths::FOV)]),
            );
        }
        let strip: Vec<[f32; 2]> = self
            .fov_in_sensor
            .iter()
            .map(|p| world_from_sensor.point_f32(*p))
            .collect();
        let path = self.world.fov.clone();
        self.log(
            path,
            &LineStrips2D::new([strip])
                .with_colors([colours::FIELD_OF_VIEW])
                .with_radii([ui(widths::FOV)]),
        );
    }

    /// The frame the world view follows: the sensor's position, world axes.
    pub(super) fn log_follow(&mut self, world_from_sensor: &Rigid) {
        let [x, y] = world_from_sensor.translation();
        self.log(
            entities::FOLLOW,
            &Transform3D::from_translation([x as f32, y as f32, 0.0]),
        );
    }

    /// The ego trail (world) from the sensor position.
    pub(super) fn log_trail(&mut self, world_from_sensor: &Rigid) {
        if !self.scans.saturating_sub(1).is_multiple_of(TRAIL_EVERY) {
            return;
        }
        let [x, y] = world_from_sensor.translation();
        if self.trail.len() == TRAIL_LENGTH {
            self.trail.pop_front();
        }
        self.trail.push_back([x as f32, y as f32]);
        let strip: Vec<[f32; 2]> = self.trail.iter().copied().collect();
        self.log(
            entities::EGO_TRAIL,
            &LineStrips2D::new([strip])
                .with_colors([colours::EGO])
                .with_radii([ui(widths::TRAIL)]),
        );
    }
}
