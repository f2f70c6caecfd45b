//! Rerun visualisation of the whole loop, live (a spawned viewer or a running one over
//! gRPC) and recorded (`.rrd` files).
//!
//! [`RerunObserver`] is a [`FrameObserver`](crate::run::FrameObserver): given to [`crate::run::run`], it logs the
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
//!
//! The modules, one concept each: `session.rs` (sinks, the live viewer, opening the
//! stream, errors, what finishing reports); `recorder.rs` (the timelines and the part
//! shared by simulated runs and recorded logs: set-up, logging calls, the start of each
//! scan, the flush); `observer.rs` (a simulated run: [`RerunObserver`], its logging thread,
//! [`Tee`]); `recorded.rs` (`urbanscan detect`: [`DetectRecorder`]); the layers:
//! `scene.rs` (the static scene), `ego.rs` (outline, followed frame, trail, field of view),
//! `returns.rs`, `truth.rs` (ground truth), `detections.rs` (clusters, previous buffer,
//! associations, dynamic detections, occlusion demotions), `tracks.rs` (confirmed tracks),
//! `score.rs` (outcomes and the Table I so far); `series.rs` (the buffered time series),
//! `events.rs` (the text log of runs of problem scans), `widths.rs` (radii and line widths
//! in UI points); and [`blueprint`], [`entities`], [`colours`], [`shapes`].

pub mod blueprint;
pub mod colours;
pub mod entities;
pub mod shapes;

mod detections;
mod ego;
mod events;
mod observer;
mod recorded;
mod recorder;
mod returns;
mod scene;
mod score;
mod series;
mod session;
mod tracks;
mod truth;
mod widths;

pub use observer::{RerunObserver, Tee};
pub use recorded::DetectRecorder;
pub use recorder::{SCAN_TIMELINE, SIM_TIME_TIMELINE, STAMP_TIMELINE};
pub use series::SERIES_BATCH;
pub use session::{
    APPLICATION_ID, DEFAULT_CONNECT_URL, Finished, INSTALL_HINT, Live, LiveStatus, Sinks, VizError,
    find_on_path, url_message, viewer_missing_message,
};
