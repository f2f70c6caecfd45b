//! The recording of a recorded log processed by `urbanscan detect`: [`DetectRecorder`], the
//! layers of a simulated run without the ground truth and the scores.

use std::time::Instant;

use detector::{DetectorConfig, FrameResult};
use rerun::TextDocument;

use super::entities;
use super::recorder::{Recorder, STAMP_TIMELINE};
use super::session::{Finished, LiveStatus, Sinks, VizError};
use super::shapes::Rigid;

/// Records a recorded log processed by `urbanscan detect`: the same layers as
/// [`RerunObserver`] but no ground truth. The world space is the first scan's sensor
/// frame, chained through the ICP registrations (what the detector believes).
pub struct DetectRecorder {
    recorder: Recorder,
    world_from_sensor: Rigid,
    first: Option<f64>,
}

impl DetectRecorder {
    /// Opens the sinks; `config` is the detector's.
    pub fn new(
        name: &str,
        sinks: &Sinks,
        config: &DetectorConfig,
    ) -> Result<DetectRecorder, VizError> {
        let mut recorder = Recorder::new(name, sinks, config)?;
        recorder.log_static(
            entities::TABLE,
            &TextDocument::from_markdown(
                "A recorded log has no ground truth: no Table I (`urbanscan run` has one).",
            ),
        );
        Ok(DetectRecorder {
            recorder,
            world_from_sensor: Rigid::IDENTITY,
            first: None,
        })
    }

    /// What became of the live viewer.
    pub fn live_status(&self) -> &LiveStatus {
        &self.recorder.live
    }

    /// Logs one scan and what the detector made of it (scans in order, `index` from 0).
    /// The [`STAMP_TIMELINE`] counts seconds from the first scan's stamp (rerun's own
    /// `log_time` timeline is the wall clock of logging).
    pub fn log_scan(
        &mut self,
        index: u64,
        recorded: &urbanscan_io::RecordedScan,
        result: &FrameResult,
    ) {
        let scan = &recorded.scan;
        let first = *self.first.get_or_insert(scan.stamp);
        let secs = if (scan.stamp - first).is_finite() {
            scan.stamp - first
        } else {
            0.0
        };
        self.recorder
            .begin_scan(index, STAMP_TIMELINE, secs, Instant::now());
        if let Some(r) = &result.registration
            && r.previous_from_current.is_finite()
        {
            self.world_from_sensor = self
                .world_from_sensor
                .compose(&Rigid::from(r.previous_from_current));
        }
        let world_from_sensor = self.world_from_sensor;
        self.recorder.log_follow(&world_from_sensor);
        self.recorder.log_trail(&world_from_sensor);
        self.recorder.log_fov(
            scan.angle_min,
            scan.angle_min + scan.angle_increment * (scan.ranges.len().saturating_sub(1)) as f64,
            scan.range_max,
            &world_from_sensor,
        );
        let r = &mut self.recorder;
        r.in_sensor.clear();
        r.in_world.clear();
        for ret in scan.returns() {
            r.in_sensor
                .push([ret.point_in_sensor[0] as f32, ret.point_in_sensor[1] as f32]);
            r.in_world
                .push(world_from_sensor.point_f32(ret.point_in_sensor));
        }
        let empty = r.in_sensor.is_empty();
        r.log_returns(None, None);
        r.note_empty(empty);
        self.recorder.log_detector(result, &world_from_sensor);
        let scan_index = i64::try_from(index).unwrap_or(i64::MAX);
        self.recorder.detector_series(scan_index, secs, result);
        self.recorder.send_series(STAMP_TIMELINE, false);
    }

    /// Sends what is buffered and closes the recording.
    pub fn finish(self) -> Result<Finished, VizError> {
        self.recorder.finish(STAMP_TIMELINE)
    }
}
