//! The recording of a simulated run: [`RerunObserver`], the [`FrameObserver`] that copies
//! each frame into a bounded queue for a logging thread, and that thread's [`RunLogger`],
//! which logs each frame's layers (the ego, the returns, the ground truth, the detector,
//! the outcomes), series and events; [`Tee`], two observers in turn.

use std::time::Instant;

use detector::{DetectorConfig, FrameResult};
use rerun::components::Radius;
use rerun::{LineStrips2D, TextLogLevel};
use sim::{Frame, Simulator};

use super::colours;
use super::ego::EgoShape;
use super::recorder::{Recorder, SIM_TIME_TIMELINE};
use super::scene::Scene;
use super::score::TABLE_EVERY;
use super::series;
use super::session::{Finished, LiveStatus, Sinks, VizError};
use super::shapes::Rigid;
use super::widths::{self, ui};
use crate::run::{FrameObserver, RegistrationError};
use crate::score::{Counts, FrameScore};

/// The logging thread's state: it records each frame of a simulated run that the
/// [`RerunObserver`] queued (see the module documentation).
pub(super) struct RunLogger {
    pub(super) recorder: Recorder,
    pub(super) ego: EgoShape,
    /// `sensor_from_vehicle`.
    pub(super) sensor_from_vehicle: Rigid,
    pub(super) running: Counts,
    pub(super) running_deterministic: Counts,
    pub(super) moving_objects: u64,
    pub(super) class_ids: Vec<u16>,
    pub(super) radii: Vec<Radius>,
    /// Per beam of the current scan, its index among the logged returns (`None`: no return).
    pub(super) beam_return: Vec<Option<usize>>,
}

impl RunLogger {
    pub(super) fn new(recorder: Recorder) -> RunLogger {
        RunLogger {
            recorder,
            ego: EgoShape::Box {
                length: 4.5,
                width: 1.8,
            },
            sensor_from_vehicle: Rigid::new(-1.5, 0.0, 0.0),
            running: Counts::default(),
            running_deterministic: Counts::default(),
            moving_objects: 0,
            class_ids: Vec::new(),
            radii: Vec::new(),
            beam_return: Vec::new(),
        }
    }

    fn frame(&mut self, message: &FrameMessage) {
        let FrameMessage {
            frame,
            result,
            score,
            reg,
            at,
        } = message;
        let reg = reg.as_ref();
        let stamp = frame.scan.stamp;
        self.recorder
            .begin_scan(frame.scan.frame, SIM_TIME_TIMELINE, stamp, *at);
        let scan = i64::try_from(frame.scan.frame).unwrap_or(i64::MAX);
        let world_from_sensor = Rigid::from(frame.truth.world_from_sensor_first);

        // Ego and field of view.
        let world_from_vehicle = world_from_sensor.compose(&self.sensor_from_vehicle.inverse());
        let outline = self.ego.outline(&world_from_vehicle);
        let path = self.recorder.world.ego_outline.clone();
        self.recorder.log(
            path,
            &LineStrips2D::new([outline])
                .with_colors([colours::EGO])
                .with_radii([ui(widths::EGO)]),
        );
        self.recorder.log_follow(&world_from_sensor);
        self.recorder.log_trail(&world_from_sensor);
        self.recorder.log_fov(
            f64::from(frame.scan.angle_min),
            f64::from(frame.scan.angle_max),
            f64::from(frame.scan.range_max),
            &world_from_sensor,
        );

        self.log_returns(frame, &world_from_sensor);
        self.log_truth(frame);
        self.recorder.log_detector(result, &world_from_sensor);
        self.log_outcomes(frame, result, score, &world_from_sensor);

        // Series and events.
        self.recorder.detector_series(scan, stamp, result);
        if let Some(e) = reg {
            self.recorder
                .push(series::TRANSLATION, scan, stamp, e.translation);
            self.recorder
                .push(series::ROTATION, scan, stamp, e.rotation);
        }
        self.running.add(&score.probabilistic);
        self.running_deterministic.add(&score.deterministic);
        self.moving_objects += u64::from(score.moving_objects);
        if self.recorder.scans == 1 || self.recorder.scans.is_multiple_of(TABLE_EVERY) {
            self.log_table();
        }
        if let Some(tpr) = self.running.tpr() {
            self.recorder.push(series::TPR, scan, stamp, tpr);
        }
        if let Some(fpr) = self.running.fpr() {
            self.recorder.push(series::FPR, scan, stamp, fpr);
        }
        for c in &frame.truth.collisions {
            let who = |id: u32| {
                if id == sim::truth::EGO_INSTANCE {
                    "the ego".to_string()
                } else {
                    format!("#{id}")
                }
            };
            self.recorder.text(
                TextLogLevel::WARN,
                format!(
                    "t = {:.2} s: collision between {} and {}",
                    c.time,
                    who(c.a),
                    who(c.b)
                ),
            );
        }
        self.recorder.send_series(SIM_TIME_TIMELINE, false);
    }
}

/// One frame of the loop, copied for the logging thread.
struct FrameMessage {
    frame: Frame,
    result: FrameResult,
    score: FrameScore,
    reg: Option<RegistrationError>,
    at: Instant,
}

/// Messages to the logging thread.
enum Message {
    Scene(Box<Scene>),
    Frame(Box<FrameMessage>),
}

/// Frames queued for the logging thread before the loop waits for it.
const QUEUE: usize = 256;

/// A [`FrameObserver`] that records a simulated run (see the module documentation).
///
/// The loop's thread only copies each frame into a bounded queue; a logging thread builds
/// the arrays and logs them, so logging runs beside the detector rather than in its way.
pub struct RerunObserver {
    queue: Option<std::sync::mpsc::SyncSender<Message>>,
    worker: Option<std::thread::JoinHandle<Result<Finished, VizError>>>,
    live: LiveStatus,
}

impl RerunObserver {
    /// Opens the sinks and starts the logging thread; `config` is the detector's (for the
    /// gate and occlusion thresholds).
    pub fn new(
        name: &str,
        sinks: &Sinks,
        config: &DetectorConfig,
    ) -> Result<RerunObserver, VizError> {
        let recorder = Recorder::new(name, sinks, config)?;
        let live = recorder.live.clone();
        let (queue, inbox) = std::sync::mpsc::sync_channel::<Message>(QUEUE);
        let worker = std::thread::Builder::new()
            .name("rerun-logger".to_string())
            .spawn(move || {
                let mut logger = RunLogger::new(recorder);
                for message in inbox {
                    match message {
                        Message::Scene(scene) => logger.log_scene(&scene),
                        Message::Frame(frame) => logger.frame(&frame),
                    }
                }
                if logger.recorder.scans > 0 {
                    logger.log_table();
                }
                logger.recorder.finish(SIM_TIME_TIMELINE)
            })
            .map_err(|e| VizError::Stream(format!("cannot start the logging thread: {e}")))?;
        Ok(RerunObserver {
            queue: Some(queue),
            worker: Some(worker),
            live,
        })
    }

    /// What became of the live viewer.
    pub fn live_status(&self) -> &LiveStatus {
        &self.live
    }

    fn send(&mut self, message: Message) {
        // A send fails only when the logging thread has stopped; `finish` reports why.
        if let Some(queue) = &self.queue
            && queue.send(message).is_err()
        {
            self.queue = None;
        }
    }

    /// Logs what is queued and closes the recording; the file is complete when this
    /// returns `Ok`.
    pub fn finish(mut self) -> Result<Finished, VizError> {
        self.queue = None;
        match self.worker.take().map(std::thread::JoinHandle::join) {
            Some(Ok(finished)) => finished,
            Some(Err(_)) => Err(VizError::Log("the logging thread panicked".to_string())),
            None => Err(VizError::Log(
                "the recording was already finished".to_string(),
            )),
        }
    }
}

impl Drop for RerunObserver {
    fn drop(&mut self) {
        // Without `finish` (an error elsewhere), still close the file cleanly.
        self.queue = None;
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
    }
}

impl FrameObserver for RerunObserver {
    fn start(&mut self, simulator: &Simulator) {
        let scene = Scene {
            outlines: simulator.static_outlines(),
            scenario: simulator.scenario().clone(),
        };
        self.send(Message::Scene(Box::new(scene)));
    }

    fn frame(
        &mut self,
        frame: &Frame,
        result: &FrameResult,
        score: &FrameScore,
        reg: Option<&RegistrationError>,
    ) {
        let message = FrameMessage {
            frame: frame.clone(),
            result: result.clone(),
            score: score.clone(),
            reg: reg.copied(),
            at: Instant::now(),
        };
        self.send(Message::Frame(Box::new(message)));
    }
}

/// Calls two observers in turn (e.g. a progress bar and a [`RerunObserver`]).
pub struct Tee<'a, 'b>(pub &'a mut dyn FrameObserver, pub &'b mut dyn FrameObserver);

impl FrameObserver for Tee<'_, '_> {
    fn start(&mut self, simulator: &Simulator) {
        self.0.start(simulator);
        self.1.start(simulator);
    }

    fn frame(
        &mut self,
        frame: &Frame,
        result: &FrameResult,
        score: &FrameScore,
        reg: Option<&RegistrationError>,
    ) {
        self.0.frame(frame, result, score, reg);
        self.1.frame(frame, result, score, reg);
    }
}
