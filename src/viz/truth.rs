//! The ground-truth layers of simulated runs, in both spaces: the objects' outlines by
//! class, their velocities, and labels on the moving objects within range.

use rerun::{Arrows2D, LineStrips2D, Points2D};
use sim::Frame;

use super::ego::FOV_RADIUS;
use super::observer::RunLogger;
use super::shapes::{self, Rigid};
use super::widths::{self, ui};

impl RunLogger {
    /// Ground-truth boxes and velocities in both spaces.
    pub(super) fn log_truth(&mut self, frame: &Frame) {
        let objects = &frame.truth.objects;
        // Labels only on the moving objects within range (of the drawn field of view).
        let label_range = f64::from(frame.scan.range_max).min(FOV_RADIUS);
        let labelled: Vec<&sim::ObjectTruth> = objects
            .iter()
            .filter(|o| o.moving && o.pose_in_sensor.x.hypot(o.pose_in_sensor.y) <= label_range)
            .collect();
        let labels: Vec<String> = labelled
            .iter()
            .map(|o| format!("{} #{} {:.1} m/s", o.class.name(), o.instance_id, o.speed))
            .collect();
        let class_ids: Vec<u16> = objects.iter().map(|o| u16::from(o.class.id())).collect();
        let outline = |pose: &sim::Pose2, o: &sim::ObjectTruth| {
            let frame_from_object = Rigid::from(*pose);
            if o.class == sim::Class::Pedestrian {
                shapes::disc_outline(&frame_from_object, 0.5 * o.length)
            } else {
                shapes::box_outline(&frame_from_object, o.length, o.width)
            }
        };
        let with_speed: Vec<&sim::ObjectTruth> =
            objects.iter().filter(|o| o.speed > 0.05).collect();
        for world in [false, true] {
            let pose = |o: &sim::ObjectTruth| {
                if world {
                    o.pose_in_world
                } else {
                    o.pose_in_sensor
                }
            };
            let boxes = LineStrips2D::new(objects.iter().map(|o| outline(&pose(o), o)))
                .with_class_ids(class_ids.iter().copied())
                .with_show_labels(false)
                .with_radii([ui(widths::TRUTH)]);
            let names = Points2D::new(labelled.iter().map(|o| {
                let p = pose(o);
                [p.x as f32, p.y as f32]
            }))
            .with_class_ids(labelled.iter().map(|o| u16::from(o.class.id())))
            .with_labels(labels.iter().cloned())
            .with_radii([ui(widths::TRUTH_LABEL_DOT)]);
            let arrows = Arrows2D::from_vectors(with_speed.iter().map(|o| {
                let v = if world {
                    o.velocity_in_world
                } else {
                    o.velocity_in_sensor
                };
                [v[0] as f32, v[1] as f32]
            }))
            .with_origins(with_speed.iter().map(|o| {
                let p = pose(o);
                [p.x as f32, p.y as f32]
            }))
            .with_class_ids(with_speed.iter().map(|o| u16::from(o.class.id())))
            .with_show_labels(false)
            .with_radii([ui(widths::ARROW)]);
            let space = if world {
                &self.recorder.world
            } else {
                &self.recorder.sensor
            };
            let (boxes_path, arrows_path, labels_path) = (
                space.truth_boxes.clone(),
                space.truth_velocity.clone(),
                space.truth_labels.clone(),
            );
            self.recorder.log(boxes_path, &boxes);
            self.recorder.log(arrows_path, &arrows);
            self.recorder.log(labels_path, &names);
        }
    }
}
