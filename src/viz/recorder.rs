//! The part of a recording shared by simulated runs and recorded logs: the timelines, the
//! [`Recorder`] (the stream, the pre-built paths of the two spaces, the buffered series, the
//! ego trail and the state of the detector layers), its set-up (the annotation context,
//! the legend, the series styles), its logging calls, the start of each scan and the
//! flush at the end. The layers it logs are in the sibling modules.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::time::Instant;

use detector::DetectorConfig;
use rerun::{
    EntityPath, RecordingStream, SeriesLines, SeriesPoints, TextDocument, TextLog, TextLogLevel,
    components::MarkerShape,
};

use super::ego::TRAIL_LENGTH;
use super::events::Streak;
use super::series::{self, Series};
use super::session::{self, Finished, LIVE_FLUSH_TIMEOUT, LiveStatus, Sinks, VizError};
use super::{colours, entities};

/// The sequence timeline: the scan number.
pub const SCAN_TIMELINE: &str = "scan";
/// The duration timeline of simulated runs: simulated seconds (the scan's stamp).
pub const SIM_TIME_TIMELINE: &str = "sim_time";
/// The duration timeline of recorded logs: seconds since the first scan's stamp.
pub const STAMP_TIMELINE: &str = "stamp";

/// The pre-built paths of one space (`world` or `sensor`).
pub(super) struct Space {
    pub(super) ego_outline: EntityPath,
    pub(super) fov: EntityPath,
    pub(super) returns: EntityPath,
    pub(super) truth_boxes: EntityPath,
    pub(super) truth_velocity: EntityPath,
    pub(super) truth_labels: EntityPath,
    pub(super) clusters: EntityPath,
    pub(super) previous: EntityPath,
    pub(super) associations: EntityPath,
    pub(super) dynamic: EntityPath,
    pub(super) occluded: EntityPath,
    pub(super) track_velocity: EntityPath,
    pub(super) track_covariance: EntityPath,
    pub(super) track_labels: EntityPath,
    pub(super) outcomes: EntityPath,
    pub(super) outcome_returns: EntityPath,
}

impl Space {
    pub(super) fn new(root: &str) -> Space {
        let p = |relative: &str| EntityPath::from(entities::under(root, relative));
        Space {
            ego_outline: p(entities::EGO_OUTLINE),
            fov: p(entities::FOV),
            returns: p(entities::RETURNS),
            truth_boxes: p(entities::TRUTH_BOXES),
            truth_velocity: p(entities::TRUTH_VELOCITY),
            truth_labels: p(entities::TRUTH_LABELS),
            clusters: p(entities::CLUSTERS),
            previous: p(entities::PREVIOUS),
            associations: p(entities::ASSOCIATIONS),
            dynamic: p(entities::DYNAMIC),
            occluded: p(entities::OCCLUDED),
            track_velocity: p(entities::TRACK_VELOCITY),
            track_covariance: p(entities::TRACK_COVARIANCE),
            track_labels: p(entities::TRACK_LABELS),
            outcomes: p(entities::OUTCOMES),
            outcome_returns: p(entities::OUTCOME_RETURNS),
        }
    }
}

/// The part shared by simulated runs and recorded logs: the stream, the spaces, the
/// buffered series, the ego trail and the detector layers.
pub(super) struct Recorder {
    pub(super) rec: RecordingStream,
    file: Option<PathBuf>,
    pub(super) live: LiveStatus,
    pub(super) world: Space,
    pub(super) sensor: Space,
    pub(super) series: Vec<Series>,
    pub(super) trail: VecDeque<[f32; 2]>,
    pub(super) fov_in_sensor: Vec<[f64; 2]>,
    pub(super) nis_threshold: f64,
    /// Clusters smaller than this are never associated (drawn coarser).
    pub(super) min_points: usize,
    pub(super) occlusion_threshold: Option<f64>,
    last_frame: Option<Instant>,
    frame_period: Option<f64>,
    pub(super) scans: u64,
    error: Option<String>,
    /// The current scan and its time (on the run's duration timeline `time_name`).
    pub(super) now: (i64, f64),
    pub(super) time_name: &'static str,
    /// The scans whose registration failed, not yet reported (consecutive).
    pub(super) failed: Option<Streak>,
    /// The empty scans, not yet reported (consecutive).
    pub(super) empty: Option<Streak>,
    /// Reused per scan: the returns in the sensor frame and in the world frame.
    pub(super) in_sensor: Vec<[f32; 2]>,
    pub(super) in_world: Vec<[f32; 2]>,
}

impl Recorder {
    pub(super) fn new(
        name: &str,
        sinks: &Sinks,
        config: &DetectorConfig,
    ) -> Result<Recorder, VizError> {
        let (rec, live) = session::open(name, sinks)?;
        let file = sinks.file.clone();
        let series = [
            entities::ICP_RMSE,
            entities::ICP_ITERATIONS,
            entities::ICP_DEGENERACY,
            entities::ICP_INLIERS,
            entities::CLUSTERS_TOTAL,
            entities::CLUSTERS_DYNAMIC,
            entities::FRAMES_PER_S,
            entities::REG_TRANSLATION,
            entities::REG_ROTATION,
            entities::RUNNING_TPR,
            entities::RUNNING_FPR,
            entities::REG_FAILED,
        ]
        .into_iter()
        .map(Series::new)
        .collect();
        let mut recorder = Recorder {
            rec,
            file,
            live,
            world: Space::new(entities::WORLD),
            sensor: Space::new(entities::SENSOR),
            series,
            trail: VecDeque::with_capacity(TRAIL_LENGTH),
            fov_in_sensor: Vec::new(),
            nis_threshold: config.decision_threshold(),
            min_points: config.association.min_points,
            occlusion_threshold: config
                .occlusion
                .enabled
                .then_some(config.occlusion.threshold),
            last_frame: None,
            frame_period: None,
            scans: 0,
            error: None,
            now: (0, 0.0),
            time_name: SIM_TIME_TIMELINE,
            failed: None,
            empty: None,
            in_sensor: Vec::new(),
            in_world: Vec::new(),
        };
        let context = colours::annotation_context();
        recorder.log_static("/", &context);
        let legend = TextDocument::from_markdown(colours::legend_markdown());
        recorder.log_static(entities::LEGEND, &legend);
        // Series names and styles; failed registrations are red crosses on the timeline.
        for (path, name) in [
            (entities::RUNNING_TPR, "TPR so far"),
            (entities::RUNNING_FPR, "FPR so far"),
            (entities::REG_TRANSLATION, "registration error (m)"),
            (entities::ICP_ITERATIONS, "ICP iterations"),
        ] {
            recorder.log_static(path, &SeriesLines::new().with_names([name]));
        }
        recorder.log_static(
            entities::REG_FAILED,
            &SeriesPoints::new()
                .with_names(["registration failed"])
                .with_colors([colours::REGISTRATION_FAILED])
                .with_markers([MarkerShape::Cross])
                .with_marker_sizes([4.0]),
        );
        Ok(recorder)
    }

    pub(super) fn note<T, E: std::fmt::Display>(&mut self, result: Result<T, E>) {
        if let Err(e) = result
            && self.error.is_none()
        {
            self.error = Some(e.to_string());
        }
    }

    pub(super) fn log(&mut self, path: impl Into<EntityPath>, data: &impl rerun::AsComponents) {
        let result = self.rec.log(path, data);
        self.note(result);
    }

    pub(super) fn log_static(
        &mut self,
        path: impl Into<EntityPath>,
        data: &impl rerun::AsComponents,
    ) {
        let result = self.rec.log_static(path, data);
        self.note(result);
    }

    pub(super) fn text(&mut self, level: &'static str, text: String) {
        let entry = TextLog::new(text).with_level(TextLogLevel::from(level));
        self.log(entities::LOG, &entry);
    }

    /// Starts a scan: sets the timelines, measures the loop's rate.
    /// `now` is when the loop delivered the scan.
    pub(super) fn begin_scan(
        &mut self,
        scan: u64,
        time_name: &'static str,
        secs: f64,
        now: Instant,
    ) {
        let scan = i64::try_from(scan).unwrap_or(i64::MAX);
        self.rec.set_time_sequence(SCAN_TIMELINE, scan);
        self.rec.set_duration_secs(time_name, secs);
        self.now = (scan, secs);
        self.time_name = time_name;
        if let Some(last) = self.last_frame {
            let dt = now.duration_since(last).as_secs_f64();
            let smoothed = match self.frame_period {
                Some(p) => 0.9 * p + 0.1 * dt,
                None => dt,
            };
            self.frame_period = Some(smoothed);
            if smoothed > 0.0 {
                self.push(series::FRAMES_PER_S, scan, secs, 1.0 / smoothed);
            }
        }
        self.last_frame = Some(now);
        self.scans += 1;
    }

    /// Flushes everything and closes the stream (the file is complete afterwards).
    pub(super) fn finish(mut self, time_name: &'static str) -> Result<Finished, VizError> {
        self.report_open_streaks();
        self.send_series(time_name, true);
        let mut warnings = Vec::new();
        let live = matches!(self.live, LiveStatus::Spawned(_) | LiveStatus::Connected(_));
        let flushed = if live {
            self.rec.flush_with_timeout(LIVE_FLUSH_TIMEOUT)
        } else {
            self.rec.flush_blocking()
        };
        if let Err(e) = flushed {
            if live {
                warnings.push(format!(
                    "the live viewer may not have received everything: {e}"
                ));
            } else {
                return Err(VizError::Flush(e.to_string()));
            }
        }
        let Recorder {
            rec,
            file,
            live,
            scans,
            error,
            ..
        } = self;
        // Dropping the last handle shuts the pipeline down and closes the file (footer).
        drop(rec);
        if let Some(e) = error {
            return Err(VizError::Log(e));
        }
        Ok(Finished {
            file,
            live,
            scans,
            warnings,
        })
    }
}
