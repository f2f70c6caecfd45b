//! The recording session: where a recording goes ([`Sinks`]: an `.rrd` file, a live
//! viewer spawned or connected to), opening the stream on them (with the default layout of
//! [`super::blueprint`]), what became of the live part ([`LiveStatus`]), the errors
//! ([`VizError`]) and what finishing reports ([`Finished`]).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use rerun::RecordingStream;
use rerun::sink::LogSink;

use super::blueprint;

/// Application id of every recording.
pub const APPLICATION_ID: &str = "urbanscan";
/// The `pip` command that installs the matching viewer.
pub const INSTALL_HINT: &str = "pip install rerun-sdk==0.36.3";
/// How long [`super::RerunObserver::finish`] waits for a live viewer to take the data.
pub(super) const LIVE_FLUSH_TIMEOUT: Duration = Duration::from_secs(20);
/// How long a spawned viewer may take to listen.
const VIEWER_START_TIMEOUT: Duration = Duration::from_secs(15);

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
pub(super) fn open(name: &str, sinks: &Sinks) -> Result<(RecordingStream, LiveStatus), VizError> {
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
