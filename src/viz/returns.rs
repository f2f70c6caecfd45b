//! The scan's returns in both spaces: coloured by ground-truth class, moving returns drawn
//! larger (simulated runs), or plain (recorded logs).

use rerun::Points2D;
use rerun::components::Radius;
use sim::Frame;

use super::observer::RunLogger;
use super::recorder::Recorder;
use super::shapes::Rigid;
use super::widths::{self, ui};

impl Recorder {
    /// Logs the returns held in `in_sensor` / `in_world` with optional class ids and radii.
    pub(super) fn log_returns(&mut self, class_ids: Option<&[u16]>, radii: Option<&[Radius]>) {
        for world in [false, true] {
            let (path, points) = if world {
                (self.world.returns.clone(), &self.in_world)
            } else {
                (self.sensor.returns.clone(), &self.in_sensor)
            };
            let mut archetype = Points2D::new(points.iter().copied());
            archetype = match class_ids {
                Some(ids) => archetype
                    .with_class_ids(ids.iter().copied())
                    .with_show_labels(false),
                None => archetype.with_colors([[230u8, 230, 230, 255]]),
            };
            archetype = match radii {
                Some(r) => archetype.with_radii(r.iter().copied()),
                None => archetype.with_radii([ui(widths::RETURN)]),
            };
            let result = self.rec.log(path, &archetype);
            self.note(result);
        }
    }
}

impl RunLogger {
    /// Returns with their ground-truth class, moving returns drawn larger.
    pub(super) fn log_returns(&mut self, frame: &Frame, world_from_sensor_first: &Rigid) {
        let scan = &frame.scan;
        let beams = &frame.truth.beams;
        let world_from_sensor_last = Rigid::from(frame.truth.world_from_sensor_last);
        let sweep = beams.time_offset.iter().copied().fold(0.0f32, f32::max);
        let r = &mut self.recorder;
        r.in_sensor.clear();
        r.in_world.clear();
        self.class_ids.clear();
        self.radii.clear();
        self.beam_return.clear();
        self.beam_return.resize(scan.ranges.len(), None);
        let (range_min, range_max) = (scan.range_min, scan.range_max);
        for (i, &range) in scan.ranges.iter().enumerate() {
            if !(range.is_finite() && range > 0.0)
                || (range_min.is_finite() && range < range_min)
                || (range_max.is_finite() && range > range_max)
            {
                continue;
            }
            let bearing = f64::from(scan.angle_min) + i as f64 * f64::from(scan.angle_increment);
            let (s, c) = bearing.sin_cos();
            let point_in_sensor = [f64::from(range) * c, f64::from(range) * s];
            // The beam's own pose: the sensor moves during the sweep.
            let t = beams.time_offset.get(i).copied().unwrap_or(0.0);
            let world_from_beam = if sweep > 0.0 {
                world_from_sensor_first.lerp(&world_from_sensor_last, f64::from(t / sweep))
            } else {
                *world_from_sensor_first
            };
            if let Some(slot) = self.beam_return.get_mut(i) {
                *slot = Some(r.in_sensor.len());
            }
            r.in_sensor
                .push([point_in_sensor[0] as f32, point_in_sensor[1] as f32]);
            r.in_world.push(world_from_beam.point_f32(point_in_sensor));
            self.class_ids
                .push(u16::from(beams.class_id.get(i).copied().unwrap_or(0)));
            let moving = beams.moving.get(i).copied().unwrap_or(false);
            self.radii.push(ui(if moving {
                widths::MOVING_RETURN
            } else {
                widths::RETURN
            }));
        }
        let empty = r.in_sensor.is_empty();
        r.log_returns(Some(&self.class_ids), Some(&self.radii));
        r.note_empty(empty);
    }
}
