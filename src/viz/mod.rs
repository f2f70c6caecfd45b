//! Rerun visualisation of the whole loop, live (a spawned viewer or a running one over
//! gRPC) and recorded (`.rrd` files).
//!
//! [`RerunObserver`] is a [`FrameObserver`]: given to [`crate::run::run`], it logs the
//! static scene once, then per scan — on a `scan` sequence timeline and a `sim_time`
//! timeline — the ego, the field of view, the returns coloured by ground-truth class, the
//! ground-truth boxes and velocities, the detector's clusters, previous buffer,
//! associations, dynamic detections and occlusion demotions, the tracker's confirmed
//! tracks (id, velocity arrow, 2σ velocity-covariance ellipse), and the scoring outcomes;
//! time series (ICP, clusters, running TPR/FPR, frames/s, failed registrations), the
//! Table I so far, and a text log of notable events (one row per run of consecutive
//! failing scans, not one per scan). [`DetectRecorder`] does the same for recorded logs (`urbanscan detect`), without the
//! ground-truth layers. The entity tree is described in [`entities`]; class colours come
//! from an annotation context keyed by the simulator's class ids ([`colours`]).
//!
//! What a person sees: every recording carries the default layout of [`blueprint`] (the
//! sensor view large, the world view following the ego, the series, the Table I, the
//! legend and, behind it, the log). Labels are kept for what they help with: moving
//! objects within range and detections; static geometry carries none (its class shows
//! by colour, explained in the legend). Radii and line widths are in UI points, so that
//! returns, outlines and ellipses stay visible at any zoom.
//!
//! Logging stays cheap: every layer is one entity holding one batch per scan (no entity
//! per point), the static scene is logged once, and the time series are buffered and
//! sent as columns every [`SERIES_BATCH`] scans.

pub mod blueprint;
pub mod colours;
pub mod entities;
pub mod shapes;

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use detector::{DetectorConfig, FrameResult, Label};
use rerun::sink::LogSink;
use rerun::{
    Arrows2D, Boxes2D, EntityPath, LineStrips2D, Points2D, RecordingStream, Scalars, SeriesLines,
    SeriesPoints, TextDocument, TextLog, TextLogLevel, TimeColumn, Transform3D,
    components::{MarkerShape, Radius},
};
use sim::{Frame, Simulator};

use crate::run::{FrameObserver, RegistrationError};
use crate::score::{Counts, FrameScore, Outcome};
use shapes::Rigid;

/// The sequence timeline: the scan number.
pub const SCAN_TIMELINE: &str = "scan";
/// The duration timeline of simulated runs: simulated seconds (the scan's stamp).
pub const SIM_TIME_TIMELINE: &str = "sim_time";
/// The duration timeline of recorded logs: seconds since the first scan's stamp.
pub const STAMP_TIMELINE: &str = "stamp";
/// Application id of every recording.
pub const APPLICATION_ID: &str = "urbanscan";
/// Scans between two sends of the buffered time series.
pub const SERIES_BATCH: usize = 64;
/// The `pip` command that installs the matching viewer.
pub const INSTALL_HINT: &str = "pip install rerun-sdk==0.36.3";
/// How long [`RerunObserver::finish`] waits for a live viewer to take the data.
const LIVE_FLUSH_TIMEOUT: Duration = Duration::from_secs(20);
/// How long a spawned viewer may take to listen.
const VIEWER_START_TIMEOUT: Duration = Duration::from_secs(15);
/// Longest ego trail drawn, in points.
const TRAIL_LENGTH: usize = 300;
/// The trail takes a point (and is logged) every this many scans.
const TRAIL_EVERY: u64 = 5;
/// Segments of the ellipse of a cluster too small to be associated (always unknown).
const SMALL_CLUSTER_SEGMENTS: usize = 6;
/// Radius of the field-of-view wedge, metres (at most the sensor's maximum range).
const FOV_RADIUS: f64 = 30.0;
/// Ellipses are drawn at this many standard deviations.
const SIGMAS: f64 = 3.0;
/// Track velocity-covariance ellipses are drawn at this many standard deviations.
const TRACK_SIGMAS: f64 = 2.0;
/// Track velocity arrows show this many seconds of motion.
const TRACK_ARROW_S: f64 = 1.0;
/// Radii and half line widths, in UI points (rerun draws them at this size at any zoom).
mod widths {
    /// A static return.
    pub const RETURN: f32 = 1.5;
    /// A return on a moving object.
    pub const MOVING_RETURN: f32 = 2.5;
    /// A return of a scored cluster, coloured by outcome (over the return).
    pub const OUTCOME_RETURN: f32 = 2.5;
    /// Static outlines (buildings, furniture, parked cars).
    pub const STATIC: f32 = 0.75;
    /// Agent routes.
    pub const ROUTE: f32 = 0.5;
    /// The ego's route.
    pub const EGO_ROUTE: f32 = 0.75;
    /// The ego outline.
    pub const EGO: f32 = 1.25;
    /// The ego trail.
    pub const TRAIL: f32 = 1.0;
    /// The field of view.
    pub const FOV: f32 = 0.75;
    /// Ground-truth outlines.
    pub const TRUTH: f32 = 1.0;
    /// The dot a ground-truth label hangs on.
    pub const TRUTH_LABEL_DOT: f32 = 1.5;
    /// Velocity arrows.
    pub const ARROW: f32 = 1.0;
    /// Cluster ellipses.
    pub const CLUSTER: f32 = 1.25;
    /// Previous (aligned) cluster ellipses.
    pub const PREVIOUS: f32 = 0.75;
    /// Association lines.
    pub const ASSOCIATION: f32 = 1.0;
    /// Dynamic detection boxes.
    pub const DYNAMIC: f32 = 1.5;
    /// Occlusion demotion markers.
    pub const OCCLUDED: f32 = 4.0;
    /// Track velocity arrows.
    pub const TRACK_ARROW: f32 = 1.5;
    /// The dot a moving track's id hangs on.
    pub const TRACK_LABEL_DOT: f32 = 1.0;
    /// Track velocity-covariance ellipses.
    pub const TRACK_ELLIPSE: f32 = 0.75;
    /// Scoring outcome markers (TP, FP at cluster means, FN at missed objects).
    pub const OUTCOME: f32 = 5.0;
}

/// A radius (or half line width) of `points` UI points.
fn ui(points: f32) -> Radius {
    Radius::new_ui_points(points)
}

/// The Table I so far is logged on the first scan and every this many scans after.
const TABLE_EVERY: u64 = 25;

/// Where a recording goes.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Sinks {
    /// An `.rrd` file to write.
    pub file: Option<PathBuf>,
    /// A live viewer to stream to.
    pub live: Option<Live>,
}

/// A live viewer.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Live {
    /// Spawn the `rerun` executable found on `PATH` (when there is one).
    Spawn,
    /// Stream to a running viewer at this gRPC URL (e.g. `rerun+http://127.0.0.1:9876/proxy`).
    Connect(String),
}

/// The default gRPC URL of a local viewer.
pub const DEFAULT_CONNECT_URL: &str = rerun::DEFAULT_CONNECT_URL;

/// What became of the live part of the recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LiveStatus {
    /// No live viewer was asked for.
    Off,
    /// A viewer was spawned (or found already listening) on this port.
    Spawned(u16),
    /// Streaming to this URL.
    Connected(String),
    /// `--rerun` was asked for but no `rerun` executable is on `PATH`: file only.
    ViewerNotFound,
    /// A viewer was spawned but did not listen in time (e.g. no display): file only.
    ViewerDidNotStart,
}

/// Whether something listens on `127.0.0.1:port` within `timeout`.
fn wait_for_port(port: u16, timeout: Duration) -> bool {
    let address = std::net::SocketAddr::from(([127, 0, 0, 1], port));
    let start = Instant::now();
    while start.elapsed() < timeout {
        if std::net::TcpStream::connect_timeout(&address, Duration::from_millis(500)).is_ok() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    false
}

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// The `.rrd` file could not be created.
    #[error("cannot create the recording {path}: {message}")]
    File {
        /// The file.
        path: String,
        /// The cause.
        message: String,
    },
    /// The viewer URL is not a rerun proxy URL.
    #[error("{}", url_message("viewer URL", url, message))]
    Url {
        /// The URL given.
        url: String,
        /// The cause.
        message: String,
    },
    /// The viewer could not be started.
    #[error("cannot start the rerun viewer: {0}")]
    Spawn(String),
    /// The recording stream could not be created.
    #[error("cannot create the rerun recording stream: {0}")]
    Stream(String),
    /// Logging failed (the data could not be serialised).
    #[error("rerun logging failed: {0}")]
    Log(String),
    /// The data could not be flushed to the file.
    #[error("cannot finish the recording: {0}")]
    Flush(String),
}

/// The message of [`VizError::Url`] with `what` naming the URL (as the library does, or by
/// the option that gave it).
pub fn url_message(what: &str, url: &str, message: &str) -> String {
    format!("{what} {url}: {message} (expected e.g. rerun+http://127.0.0.1:9876/proxy)")
}

/// What [`RerunObserver::finish`] reports.
#[derive(Clone, Debug, PartialEq)]
pub struct Finished {
    /// The `.rrd` file written, if any.
    pub file: Option<PathBuf>,
    /// The live part.
    pub live: LiveStatus,
    /// Scans logged.
    pub scans: u64,
    /// Problems that did not spoil the file (e.g. the live viewer did not take all data).
    pub warnings: Vec<String>,
}

/// Finds an executable on `PATH`.
pub fn find_on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|candidate| is_executable(candidate))
}

#[cfg(unix)]
fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt as _;
    path.metadata()
        .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

#[cfg(not(unix))]
fn is_executable(path: &Path) -> bool {
    path.is_file() || path.with_extension("exe").is_file()
}

/// The message for `--rerun` without a viewer on `PATH`.
pub fn viewer_missing_message(file: Option<&Path>) -> String {
    let saved = match file {
        Some(f) => format!(
            "the recording is saved to {} (open it later with `rerun {}`)",
            f.display(),
            f.display()
        ),
        None => "nothing is recorded".to_string(),
    };
    format!(
        "no `rerun` viewer on PATH, so none was spawned; install it with `{INSTALL_HINT}`; {saved}"
    )
}

/// Opens a recording stream on the sinks.
fn open(name: &str, sinks: &Sinks) -> Result<(RecordingStream, LiveStatus), VizError> {
    let mut list: Vec<Box<dyn LogSink>> = Vec::new();
    if let Some(path) = &sinks.file {
        let sink = rerun::sink::FileSink::new(path).map_err(|e| VizError::File {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        list.push(Box::new(sink));
    }
    let proxy = |url: &str| -> Result<rerun::sink::GrpcSink, VizError> {
        let bad = |message: String| VizError::Url {
            url: url.to_string(),
            message,
        };
        match url.parse::<rerun::external::re_uri::RedapUri>() {
            Ok(rerun::external::re_uri::RedapUri::Proxy(uri)) => {
                Ok(rerun::sink::GrpcSink::new(uri))
            }
            Ok(_) => Err(bad("not a /proxy endpoint".to_string())),
            Err(e) => Err(bad(e.to_string())),
        }
    };
    let status = match &sinks.live {
        None => LiveStatus::Off,
        Some(Live::Connect(url)) => {
            list.push(Box::new(proxy(url)?));
            LiveStatus::Connected(url.clone())
        }
        Some(Live::Spawn) => {
            if find_on_path("rerun").is_none() {
                LiveStatus::ViewerNotFound
            } else {
                // We wait for the viewer ourselves: the SDK's own wait asserts in debug builds.
                let options = rerun::SpawnOptions {
                    wait_for_bind: false,
                    ..Default::default()
                };
                match rerun::spawn(&options) {
                    Ok(info) if wait_for_port(info.port, VIEWER_START_TIMEOUT) => {
                        list.push(Box::new(proxy(&format!(
                            "rerun+http://127.0.0.1:{}/proxy",
                            info.port
                        ))?));
                        LiveStatus::Spawned(info.port)
                    }
                    Ok(_) => LiveStatus::ViewerDidNotStart,
                    Err(rerun::SpawnError::ExecutableNotFoundInPath { .. }) => {
                        LiveStatus::ViewerNotFound
                    }
                    Err(e) => return Err(VizError::Spawn(e.to_string())),
                }
            }
        }
    };
    let builder = rerun::RecordingStreamBuilder::new(APPLICATION_ID).recording_name(name);
    let rec = if list.is_empty() {
        // Nowhere to send to (no file, no viewer): a disabled stream costs nothing.
        RecordingStream::disabled()
    } else {
        let rec = builder
            .set_sinks(list)
            .map_err(|e| VizError::Stream(e.to_string()))?;
        // The default layout travels with the recording: into the file, to the live viewer.
        blueprint::send_default(&rec).map_err(|e| VizError::Stream(e.to_string()))?;
        rec
    };
    Ok((rec, status))
}

/// One time series, buffered and sent as columns.
struct Series {
    path: &'static str,
    scans: Vec<i64>,
    secs: Vec<f64>,
    values: Vec<f64>,
}

impl Series {
    fn new(path: &'static str) -> Series {
        Series {
            path,
            scans: Vec::with_capacity(SERIES_BATCH),
            secs: Vec::with_capacity(SERIES_BATCH),
            values: Vec::with_capacity(SERIES_BATCH),
        }
    }
}

/// The pre-built paths of one space (`world` or `sensor`).
struct Space {
    ego_outline: EntityPath,
    fov: EntityPath,
    returns: EntityPath,
    truth_boxes: EntityPath,
    truth_velocity: EntityPath,
    truth_labels: EntityPath,
    clusters: EntityPath,
    previous: EntityPath,
    associations: EntityPath,
    dynamic: EntityPath,
    occluded: EntityPath,
    track_velocity: EntityPath,
    track_covariance: EntityPath,
    track_labels: EntityPath,
    outcomes: EntityPath,
    outcome_returns: EntityPath,
}

impl Space {
    fn new(root: &str) -> Space {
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

/// The outline of the ego vehicle in its own frame.
#[derive(Clone, Copy, Debug)]
enum EgoShape {
    Box { length: f64, width: f64 },
    Disc { radius: f64 },
}

impl EgoShape {
    fn of(shape: sim::scenario::Shape) -> EgoShape {
        match shape {
            sim::scenario::Shape::Box { length, width } => EgoShape::Box { length, width },
            sim::scenario::Shape::Circle { radius } => EgoShape::Disc { radius },
        }
    }

    fn outline(&self, a_from_vehicle: &Rigid) -> Vec<[f32; 2]> {
        match *self {
            EgoShape::Box { length, width } => shapes::box_outline(a_from_vehicle, length, width),
            EgoShape::Disc { radius } => shapes::disc_outline(a_from_vehicle, radius),
        }
    }
}

/// What a run of consecutive problem scans is about.
#[derive(Clone, Copy, Debug)]
enum Problem {
    /// ICP did not converge.
    Registration,
    /// The scan had no returns.
    Empty,
}

/// A run of consecutive problem scans, reported as one log row when it ends.
#[derive(Clone, Copy, Debug)]
struct Streak {
    first: i64,
    first_secs: f64,
    last: i64,
    count: u64,
    worst_rmse: f64,
    max_iterations: u32,
}

impl Streak {
    /// Adds the scan `scan` (a problem scan when `failing`) to the open run in `slot`;
    /// returns the run that ended, if one did (a good scan, or a gap in the scans).
    fn step(
        slot: &mut Option<Streak>,
        failing: bool,
        scan: i64,
        secs: f64,
        rmse: f64,
        iterations: u32,
    ) -> Option<Streak> {
        let mut ended = None;
        if let Some(open) = slot.as_mut() {
            if failing && scan == open.last.saturating_add(1) {
                open.last = scan;
                open.count += 1;
                if rmse.is_finite() {
                    open.worst_rmse = if open.worst_rmse.is_finite() {
                        open.worst_rmse.max(rmse)
                    } else {
                        rmse
                    };
                }
                open.max_iterations = open.max_iterations.max(iterations);
                return None;
            }
            ended = slot.take();
        }
        if failing {
            *slot = Some(Streak {
                first: scan,
                first_secs: secs,
                last: scan,
                count: 1,
                worst_rmse: rmse,
                max_iterations: iterations,
            });
        }
        ended
    }
}

/// The part shared by simulated runs and recorded logs: the stream, the spaces, the
/// buffered series, the ego trail and the detector layers.
struct Recorder {
    rec: RecordingStream,
    file: Option<PathBuf>,
    live: LiveStatus,
    world: Space,
    sensor: Space,
    series: Vec<Series>,
    trail: VecDeque<[f32; 2]>,
    fov_in_sensor: Vec<[f64; 2]>,
    nis_threshold: f64,
    /// Clusters smaller than this are never associated (drawn coarser).
    min_points: usize,
    occlusion_threshold: Option<f64>,
    last_frame: Option<Instant>,
    frame_period: Option<f64>,
    scans: u64,
    error: Option<String>,
    /// The current scan and its time (on the run's duration timeline `time_name`).
    now: (i64, f64),
    time_name: &'static str,
    /// The scans whose registration failed, not yet reported (consecutive).
    failed: Option<Streak>,
    /// The empty scans, not yet reported (consecutive).
    empty: Option<Streak>,
    /// Reused per scan: the returns in the sensor frame and in the world frame.
    in_sensor: Vec<[f32; 2]>,
    in_world: Vec<[f32; 2]>,
}

/// Indices into [`Recorder::series`].
mod series {
    pub const RMSE: usize = 0;
    pub const ITERATIONS: usize = 1;
    pub const DEGENERACY: usize = 2;
    pub const INLIERS: usize = 3;
    pub const CLUSTERS: usize = 4;
    pub const DYNAMIC: usize = 5;
    pub const FRAMES_PER_S: usize = 6;
    pub const TRANSLATION: usize = 7;
    pub const ROTATION: usize = 8;
    pub const TPR: usize = 9;
    pub const FPR: usize = 10;
    pub const FAILED: usize = 11;
}

impl Recorder {
    fn new(name: &str, sinks: &Sinks, config: &DetectorConfig) -> Result<Recorder, VizError> {
        let (rec, live) = open(name, sinks)?;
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

    fn note<T, E: std::fmt::Display>(&mut self, result: Result<T, E>) {
        if let Err(e) = result
            && self.error.is_none()
        {
            self.error = Some(e.to_string());
        }
    }

    fn log(&mut self, path: impl Into<EntityPath>, data: &impl rerun::AsComponents) {
        let result = self.rec.log(path, data);
        self.note(result);
    }

    fn log_static(&mut self, path: impl Into<EntityPath>, data: &impl rerun::AsComponents) {
        let result = self.rec.log_static(path, data);
        self.note(result);
    }

    fn text(&mut self, level: &'static str, text: String) {
        let entry = TextLog::new(text).with_level(TextLogLevel::from(level));
        self.log(entities::LOG, &entry);
    }

    /// Starts a scan: sets the timelines, measures the loop's rate.
    /// `now` is when the loop delivered the scan.
    fn begin_scan(&mut self, scan: u64, time_name: &'static str, secs: f64, now: Instant) {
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

    fn push(&mut self, index: usize, scan: i64, secs: f64, value: f64) {
        if !value.is_finite() {
            return;
        }
        if let Some(s) = self.series.get_mut(index) {
            s.scans.push(scan);
            s.secs.push(secs);
            s.values.push(value);
        }
    }

    /// Sends the buffered series when `force` or when a batch is full.
    fn send_series(&mut self, time_name: &'static str, force: bool) {
        let mut errors = Vec::new();
        for s in &mut self.series {
            if s.values.is_empty() || (!force && s.values.len() < SERIES_BATCH) {
                continue;
            }
            let scans = TimeColumn::new_sequence(SCAN_TIMELINE, s.scans.drain(..));
            let secs = TimeColumn::new_duration_secs(time_name, s.secs.drain(..));
            let result = Scalars::new(s.values.drain(..))
                .columns_of_unit_batches()
                .map_err(|e| e.to_string())
                .and_then(|columns| {
                    self.rec
                        .send_columns(s.path, [scans, secs], columns)
                        .map_err(|e| e.to_string())
                });
            if let Err(e) = result {
                errors.push(e);
            }
        }
        for e in errors {
            self.note::<(), _>(Err(e));
        }
    }

    /// The field of view: static in the sensor space (logged on the first scan), moved
    /// with the sensor in the world space.
    fn log_fov(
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
    fn log_follow(&mut self, world_from_sensor: &Rigid) {
        let [x, y] = world_from_sensor.translation();
        self.log(
            entities::FOLLOW,
            &Transform3D::from_translation([x as f32, y as f32, 0.0]),
        );
    }

    /// The ego trail (world) from the sensor position.
    fn log_trail(&mut self, world_from_sensor: &Rigid) {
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

    /// Logs the returns held in `in_sensor` / `in_world` with optional class ids and radii.
    fn log_returns(&mut self, class_ids: Option<&[u16]>, radii: Option<&[Radius]>) {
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

    /// Notes whether the current scan is empty; reports a run of empty scans when it ends.
    fn note_empty(&mut self, empty: bool) {
        let (scan, secs) = self.now;
        if let Some(streak) = Streak::step(&mut self.empty, empty, scan, secs, f64::NAN, 0) {
            self.report_streak(Problem::Empty, &streak);
        }
    }

    /// One log row for a run of consecutive problem scans, at the time of its first scan.
    fn report_streak(&mut self, problem: Problem, streak: &Streak) {
        let scans = if streak.first == streak.last {
            format!("scan {}", streak.first)
        } else {
            format!(
                "scans {}\u{2013}{} ({} scans)",
                streak.first, streak.last, streak.count
            )
        };
        let text = match problem {
            Problem::Registration => format!(
                "registration failed on {scans}: ICP did not converge (worst RMSE {:.3} m, up to {} iterations)",
                streak.worst_rmse, streak.max_iterations
            ),
            Problem::Empty => format!("no returns on {scans} (empty scans)"),
        };
        self.rec.set_time_sequence(SCAN_TIMELINE, streak.first);
        self.rec
            .set_duration_secs(self.time_name, streak.first_secs);
        self.text(TextLogLevel::WARN, text);
        self.rec.set_time_sequence(SCAN_TIMELINE, self.now.0);
        self.rec.set_duration_secs(self.time_name, self.now.1);
    }

    /// Reports the runs of problem scans still open (at the end of the recording).
    fn report_open_streaks(&mut self) {
        if let Some(streak) = self.failed.take() {
            self.report_streak(Problem::Registration, &streak);
        }
        if let Some(streak) = self.empty.take() {
            self.report_streak(Problem::Empty, &streak);
        }
    }

    /// Per-frame series and events of the detector.
    fn detector_series(&mut self, scan: i64, secs: f64, result: &FrameResult) {
        if let Some(r) = &result.registration {
            self.push(series::RMSE, scan, secs, r.rmse);
            self.push(series::ITERATIONS, scan, secs, f64::from(r.iterations));
            self.push(series::DEGENERACY, scan, secs, r.degeneracy);
            self.push(series::INLIERS, scan, secs, r.inlier_fraction);
            if !r.converged {
                self.push(series::FAILED, scan, secs, 1.0);
            }
            let done = Streak::step(
                &mut self.failed,
                !r.converged,
                scan,
                secs,
                r.rmse,
                r.iterations,
            );
            if let Some(streak) = done {
                self.report_streak(Problem::Registration, &streak);
            }
        }
        let dynamic = result
            .clusters
            .iter()
            .filter(|c| c.label == Label::Dynamic)
            .count();
        self.push(series::CLUSTERS, scan, secs, result.clusters.len() as f64);
        self.push(series::DYNAMIC, scan, secs, dynamic as f64);
    }

    /// Whether a cluster was demoted to static by occlusion checking: its NIS passed the
    /// gate, the occlusion probability explained the move.
    fn demoted(&self, cluster: &detector::Cluster) -> bool {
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
    fn log_detector(&mut self, result: &FrameResult, world_from_sensor: &Rigid) {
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
                    &xf,
                )
            }))
            .with_colors(tracks.iter().map(|(c, _)| track_colour(c)))
            .with_radii([ui(widths::TRACK_ELLIPSE)]);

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

    /// Flushes everything and closes the stream (the file is complete afterwards).
    fn finish(mut self, time_name: &'static str) -> Result<Finished, VizError> {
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

/// A [`FrameObserver`] that records a simulated run (see the module documentation).
struct RunLogger {
    recorder: Recorder,
    ego: EgoShape,
    /// `sensor_from_vehicle`.
    sensor_from_vehicle: Rigid,
    running: Counts,
    running_deterministic: Counts,
    moving_objects: u64,
    class_ids: Vec<u16>,
    radii: Vec<Radius>,
    /// Per beam of the current scan, its index among the logged returns (`None`: no return).
    beam_return: Vec<Option<usize>>,
}

impl RunLogger {
    fn new(recorder: Recorder) -> RunLogger {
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

    /// The static scene: outlines by class, routes.
    fn log_scene(&mut self, scene: &Scene) {
        let outlines = &scene.outlines;
        let layers = [
            (entities::BUILDINGS, &[sim::Class::Building][..]),
            (
                entities::FURNITURE,
                &[
                    sim::Class::Pole,
                    sim::Class::Tree,
                    sim::Class::Bin,
                    sim::Class::BusShelter,
                ][..],
            ),
            (entities::PARKED, &[sim::Class::Car][..]),
        ];
        for (path, classes) in layers {
            let chosen: Vec<&(sim::Class, u32, Vec<sim::Vec2>)> = outlines
                .iter()
                .filter(|(class, _, _)| classes.contains(class))
                .collect();
            // No labels: the class shows by colour (the legend), and on hover.
            let strips =
                LineStrips2D::new(chosen.iter().map(|(_, _, polygon)| shapes::closed(polygon)))
                    .with_class_ids(chosen.iter().map(|(class, _, _)| u16::from(class.id())))
                    .with_show_labels(false)
                    .with_radii([ui(widths::STATIC)]);
            self.recorder.log_static(path, &strips);
        }
        let scenario = &scene.scenario;
        let to_f32 = |route: &[sim::Vec2]| -> Vec<[f32; 2]> {
            route.iter().map(|p| [p[0] as f32, p[1] as f32]).collect()
        };
        let agents = LineStrips2D::new(scenario.agents.iter().map(|a| {
            let mut route = to_f32(&a.route);
            if a.looping
                && let Some(first) = route.first().copied()
            {
                route.push(first);
            }
            route
        }))
        .with_colors([colours::ROUTE])
        .with_show_labels(false)
        .with_radii([ui(widths::ROUTE)]);
        self.recorder.log_static(entities::AGENT_ROUTES, &agents);
        let ego_route = LineStrips2D::new([to_f32(&scenario.ego.route)])
            .with_colors([colours::ROUTE])
            .with_show_labels(false)
            .with_radii([ui(widths::EGO_ROUTE)]);
        self.recorder.log_static(entities::EGO_ROUTE, &ego_route);

        self.ego = EgoShape::of(scenario.ego.outline_shape());
        self.sensor_from_vehicle = Rigid::from(scenario.ego.mount).inverse();
        let outline = self.ego.outline(&self.sensor_from_vehicle);
        let path = self.recorder.sensor.ego_outline.clone();
        self.recorder.log_static(
            path,
            &LineStrips2D::new([outline])
                .with_colors([colours::EGO])
                .with_radii([ui(widths::EGO)]),
        );
    }

    /// Returns with their ground-truth class, moving returns drawn larger.
    fn log_returns(&mut self, frame: &Frame, world_from_sensor_first: &Rigid) {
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

    /// Ground-truth boxes and velocities in both spaces.
    fn log_truth(&mut self, frame: &Frame) {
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

    /// TP and FP at the cluster means, FN at the missed objects (probabilistic scheme).
    fn log_outcomes(
        &mut self,
        frame: &Frame,
        result: &FrameResult,
        score: &FrameScore,
        world_from_sensor: &Rigid,
    ) {
        let mut in_sensor: Vec<[f64; 2]> = Vec::new();
        let mut marks: Vec<(&'static str, [u8; 4])> = Vec::new();
        for (cluster, outcome) in result.clusters.iter().zip(&score.outcomes_probabilistic) {
            let mark = match outcome {
                Outcome::TruePositive => ("TP", colours::TRUE_POSITIVE),
                Outcome::FalsePositive => ("FP", colours::FALSE_POSITIVE),
                _ => continue,
            };
            in_sensor.push(cluster.mean);
            marks.push(mark);
        }
        for id in &score.missed_probabilistic {
            if let Some(o) = frame.truth.objects.iter().find(|o| o.instance_id == *id) {
                in_sensor.push([o.pose_in_sensor.x, o.pose_in_sensor.y]);
                marks.push(("FN", colours::FALSE_NEGATIVE));
            }
        }
        // The current scan's returns of each scored cluster, coloured by its outcome.
        let mut returns: Vec<usize> = Vec::new();
        let mut return_colours: Vec<[u8; 4]> = Vec::new();
        for (cluster, outcome) in result.clusters.iter().zip(&score.outcomes_probabilistic) {
            let colour = match outcome {
                Outcome::TruePositive => colours::TRUE_POSITIVE,
                Outcome::FalsePositive => colours::FALSE_POSITIVE,
                Outcome::Missed => colours::FALSE_NEGATIVE,
                Outcome::TrueNegative => colours::TRUE_NEGATIVE,
                Outcome::Ignored => continue,
            };
            for point in cluster.points.iter().filter(|p| p.age == 0) {
                let index = usize::try_from(point.beam)
                    .ok()
                    .and_then(|beam| self.beam_return.get(beam).copied().flatten());
                if let Some(index) = index {
                    returns.push(index);
                    return_colours.push(colour);
                }
            }
        }
        for world in [false, true] {
            let (path, points) = if world {
                (
                    self.recorder.world.outcome_returns.clone(),
                    &self.recorder.in_world,
                )
            } else {
                (
                    self.recorder.sensor.outcome_returns.clone(),
                    &self.recorder.in_sensor,
                )
            };
            let layer = Points2D::new(returns.iter().filter_map(|i| points.get(*i).copied()))
                .with_colors(return_colours.iter().copied())
                .with_radii([ui(widths::OUTCOME_RETURN)]);
            self.recorder.log(path, &layer);
        }
        for world in [false, true] {
            let xf = if world {
                *world_from_sensor
            } else {
                Rigid::IDENTITY
            };
            let points = Points2D::new(in_sensor.iter().map(|p| xf.point_f32(*p)))
                .with_colors(marks.iter().map(|(_, c)| *c))
                .with_labels(marks.iter().map(|(l, _)| *l))
                .with_radii([ui(widths::OUTCOME)]);
            let path = if world {
                self.recorder.world.outcomes.clone()
            } else {
                self.recorder.sensor.outcomes.clone()
            };
            self.recorder.log(path, &points);
        }
    }
}

impl RunLogger {
    /// Table I so far, as a Markdown document (logged at the current scan).
    fn log_table(&mut self) {
        let text = table_markdown(
            self.recorder.scans,
            self.moving_objects,
            &self.running,
            &self.running_deterministic,
        );
        self.recorder
            .log(entities::TABLE, &TextDocument::from_markdown(text));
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

/// Table I so far: the confusion counts and rates of both schemes over the first `scans`.
fn table_markdown(scans: u64, moving_objects: u64, p: &Counts, d: &Counts) -> String {
    use std::fmt::Write as _;
    let pct = |v: Option<f64>| v.map_or_else(|| "n/a".to_string(), |v| format!("{:.2}", v * 100.0));
    let mut s = String::new();
    let _ = writeln!(
        s,
        "**Table I so far**: {scans} scans, {moving_objects} moving object-frames\n"
    );
    let _ = writeln!(s, "| % | Probabilistic | Deterministic |");
    let _ = writeln!(s, "|---|---:|---:|");
    let rows = [
        ("True positive (TPR)", p.tpr(), d.tpr()),
        ("False positive (FPR, of static)", p.fpr(), d.fpr()),
        ("False positive (FDR, of detected)", p.fdr(), d.fdr()),
        ("False negative (FNR)", p.fnr(), d.fnr()),
    ];
    for (name, a, b) in rows {
        let _ = writeln!(s, "| {name} | {} | {} |", pct(a), pct(b));
    }
    let _ = writeln!(
        s,
        "\n| counts | TP | FP | FN | TN |\n|---|---:|---:|---:|---:|\n| Probabilistic | {} | {} | {} | {} |\n| Deterministic | {} | {} | {} | {} |",
        p.tp, p.fp, p.fn_, p.tn, d.tp, d.fp, d.fn_, d.tn
    );
    let _ = writeln!(
        s,
        "\nThe paper (P / D): TPR 90.02 / 85.2, FPR 26.81 / 28.73, FNR 9.98 / 14.80. The final table, with the AUCs, is in `summary.md`."
    );
    s
}

/// What the logging thread needs of the simulator, taken once at the start.
struct Scene {
    outlines: Vec<(sim::Class, u32, Vec<sim::Vec2>)>,
    scenario: sim::Scenario,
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

#[cfg(test)]
mod tests {
    use super::Streak;

    /// Feeds `failing` per scan from 0; returns the runs reported, as (first, last, count).
    fn runs(failing: &[bool]) -> Vec<(i64, i64, u64)> {
        let mut open = None;
        let mut out = Vec::new();
        for (scan, &f) in failing.iter().enumerate() {
            let scan = scan as i64;
            if let Some(s) = Streak::step(&mut open, f, scan, scan as f64 * 0.1, 0.1, 30) {
                out.push((s.first, s.last, s.count));
            }
        }
        if let Some(s) = open {
            out.push((s.first, s.last, s.count));
        }
        out
    }

    #[test]
    fn consecutive_failing_scans_are_one_run() {
        assert_eq!(runs(&[false, false]), []);
        assert_eq!(runs(&[true]), [(0, 0, 1)]);
        assert_eq!(
            runs(&[false, true, true, true, false, true, false]),
            [(1, 3, 3), (5, 5, 1)]
        );
        assert_eq!(
            runs(&[true, true, false, true, true]),
            [(0, 1, 2), (3, 4, 2)]
        );
    }

    #[test]
    fn a_gap_in_the_scans_ends_a_run() {
        let mut open = None;
        assert!(Streak::step(&mut open, true, 10, 1.0, 0.2, 5).is_none());
        assert!(Streak::step(&mut open, true, 11, 1.1, 0.4, 7).is_none());
        let ended = Streak::step(&mut open, true, 20, 2.0, 0.1, 3).expect("the run ends");
        assert_eq!((ended.first, ended.last, ended.count), (10, 11, 2));
        assert_eq!(ended.max_iterations, 7);
        assert!((ended.worst_rmse - 0.4).abs() < 1e-12);
        assert_eq!(open.map(|s| s.first), Some(20));
    }
}
