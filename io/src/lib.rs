//! # urbanscan-io
//!
//! The recording formats of urbanscan, in and out: readers of recorded scans (adapters to
//! the detector's [`Scan`]) and the writer of detections. The detector
//! (`urbanscan-detector`) knows no file format; this crate turns recordings into its
//! [`Scan`]s and its [`FrameResult`](detector::FrameResult)s into
//! `detections.jsonl`.
//!
//! * [`carmen`]: CARMEN logs (`FLASER`, `ROBOTLASER1`), e.g. the Radish data sets.
//! * [`jsonl`]: one scan per JSON line (`stamp`, `angle_min`, `angle_increment`,
//!   `time_increment`, `range_min`, `range_max`, `ranges` with `null` for no return,
//!   optional `odom` and `reference_pose` as `[x, y, theta]`).
//! * [`mcap`](mod@mcap): MCAP files (ROS 2 bags): `sensor_msgs/msg/LaserScan` messages of one
//!   topic, in CDR ([`cdr`], [`ros2`]).
//! * [`detections`]: writes `detections.jsonl`, one line per processed scan.
//!
//! [`open`] picks the text reader from the file name (`.jsonl`/`.json` or `.log`/`.clf`/
//! `.carmen`, each optionally `.gz`) or, failing that, from the first line; gzip is
//! recognised by its magic bytes. Every error names the file and the line.
//! [`open_recording`] also reads MCAP files (by their magic bytes), with a topic.
//!
//! Every reader refuses a scan whose stamp or `angle_min` is not finite, whose
//! `angle_increment` is zero or not finite, whose `range_min` exceeds its `range_max`,
//! with more than [`MAX_BEAMS`] beams, or whose beams span more than [`MAX_SPAN`] (a full
//! turn, 2π, plus [`SPAN_TOLERANCE`]).
//!
//! ```
//! let text = r#"{"stamp": 1.0, "angle_min": -1.5, "angle_increment": 0.01, "range_min": 0.0, "range_max": 80.0, "ranges": [5.0, 5.5, null]}"#;
//! let scans = urbanscan_io::read_str(text, "inline.jsonl", None)?;
//! assert_eq!(scans.len(), 1);
//! assert_eq!(scans[0].scan.ranges[2], f32::INFINITY); // `null`: no return
//! assert!(scans[0].reference_pose.is_none());
//! # Ok::<(), urbanscan_io::ReadError>(())
//! ```

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]
#![warn(missing_docs)]

pub mod carmen;
pub mod cdr;
pub mod detections;
pub mod jsonl;
pub mod mcap;
pub mod ros2;
pub mod tf;

pub use self::mcap::{DEFAULT_TOPIC, McapScanReader, open_mcap};

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use detector::scan::{Pose2, Scan};

/// The most beams one scan may have: 100,000 (a full turn at 0.0036°, far beyond any
/// planar scanner). Readers refuse scans with more.
pub const MAX_BEAMS: usize = 100_000;

/// How far the beams of a scan may span beyond a full turn, radians (rounding of the
/// increment, e.g. to `float32` in ROS messages).
pub const SPAN_TOLERANCE: f64 = 1e-4;

/// The widest angular span of a scan's beams (`|angle_increment| · (beams − 1)`),
/// radians: a full turn plus [`SPAN_TOLERANCE`]. Readers refuse scans that span more.
pub const MAX_SPAN: f64 = std::f64::consts::TAU + SPAN_TOLERANCE;

/// What a recording format calls the fields [`check_scan`] checks, for its errors.
pub(crate) struct ScanFields {
    pub stamp: &'static str,
    pub angle_min: &'static str,
    pub angle_increment: &'static str,
    pub range_min: &'static str,
    pub range_max: &'static str,
    pub ranges: &'static str,
}

/// The field names of ROS `LaserScan` (JSON lines, MCAP).
pub(crate) const ROS_FIELDS: ScanFields = ScanFields {
    stamp: "stamp",
    angle_min: "angle_min",
    angle_increment: "angle_increment",
    range_min: "range_min",
    range_max: "range_max",
    ranges: "ranges",
};

/// Checks what every reader refuses (see the module documentation); the error names the
/// field (as `fields` calls it) and its value.
pub(crate) fn check_scan(scan: &Scan, fields: &ScanFields) -> Result<(), String> {
    for (field, value) in [
        (fields.stamp, scan.stamp),
        (fields.angle_min, scan.angle_min),
    ] {
        if !value.is_finite() {
            return Err(format!("field `{field}`: {value} is not finite"));
        }
    }
    let increment = scan.angle_increment;
    if !increment.is_finite() || increment == 0.0 {
        return Err(format!(
            "field `{}`: {increment} must be finite and not zero",
            fields.angle_increment
        ));
    }
    if scan.range_min > scan.range_max {
        return Err(format!(
            "field `{}`: {} is above `{}` {}: no range could be valid",
            fields.range_min, scan.range_min, fields.range_max, scan.range_max
        ));
    }
    let beams = scan.ranges.len();
    if beams > MAX_BEAMS {
        return Err(format!(
            "field `{}`: {beams} beams, more than the limit of {MAX_BEAMS} per scan",
            fields.ranges
        ));
    }
    let span = increment.abs() * beams.saturating_sub(1) as f64;
    if span > MAX_SPAN {
        return Err(format!(
            "field `{}`: {beams} beams at `{}` {increment} span {span} rad, more than a full turn (2π + {SPAN_TOLERANCE} rad)",
            fields.ranges, fields.angle_increment
        ));
    }
    Ok(())
}

/// Checks a scan given field by field (as ROS `LaserScan` names them), as every reader
/// checks what it reads: finite stamp and angles, a non-zero increment, `range_min` ≤
/// `range_max`, at most [`MAX_BEAMS`] beams over at most [`MAX_SPAN`]. The Python
/// package's `Detector.process` uses it.
pub fn check_ros_scan(scan: &Scan) -> Result<(), String> {
    check_scan(scan, &ROS_FIELDS)
}

/// A scan read from a recording, with the recording's reference pose when it has one.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedScan {
    /// The scan (with its odometry, when the recording has it).
    pub scan: Scan,
    /// A reference (e.g. SLAM-corrected) pose of the sensor, to score registration against.
    pub reference_pose: Option<Pose2>,
}

/// Reading a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// File name.
        path: String,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A line is malformed.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// File name.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong (field and value).
        message: String,
    },
    /// An MCAP file is malformed, or a message on the topic cannot be decoded.
    #[error("{path}: {message}")]
    Mcap {
        /// File name.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The MCAP file has no channel on the requested topic.
    #[error("{path}: no topic {topic:?} in this recording (topics present: {})", topic_list(.present))]
    MissingTopic {
        /// File name.
        path: String,
        /// The topic asked for.
        topic: String,
        /// The topics the file has.
        present: Vec<String>,
    },
    /// A topic was given for a recording that is not an MCAP file.
    #[error(
        "{path}: a topic ({topic:?}) applies to MCAP recordings only, and this file is not one"
    )]
    NotMcap {
        /// File name.
        path: String,
        /// The topic given.
        topic: String,
    },
}

fn topic_list(topics: &[String]) -> String {
    if topics.is_empty() {
        "none".to_owned()
    } else {
        topics.join(", ")
    }
}

/// A recording format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// CARMEN log.
    Carmen,
    /// JSON lines.
    JsonLines,
}

impl Format {
    /// The format a file name implies (after an optional `.gz`), if any.
    pub fn from_name(name: &str) -> Option<Format> {
        let lower = name.to_ascii_lowercase();
        let stem = lower.strip_suffix(".gz").unwrap_or(&lower);
        if stem.ends_with(".jsonl") || stem.ends_with(".json") {
            Some(Format::JsonLines)
        } else if stem.ends_with(".log") || stem.ends_with(".clf") || stem.ends_with(".carmen") {
            Some(Format::Carmen)
        } else {
            None
        }
    }
}

/// An iterator over the scans of a recording.
pub struct ScanReader {
    lines: std::io::Lines<Box<dyn BufRead>>,
    name: String,
    line: usize,
    format: Option<Format>,
}

impl ScanReader {
    /// Reads scans from any buffered source; `name` is used in errors and, with `format`
    /// `None`, the format is guessed from `name` or the first non-blank line.
    pub fn new(reader: Box<dyn BufRead>, name: &str, format: Option<Format>) -> ScanReader {
        ScanReader {
            lines: reader.lines(),
            name: name.to_owned(),
            line: 0,
            format: format.or_else(|| Format::from_name(name)),
        }
    }
}

impl Iterator for ScanReader {
    type Item = Result<RecordedScan, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let text = match self.lines.next()? {
                Ok(text) => text,
                Err(error) => {
                    self.line += 1;
                    return Some(Err(ReadError::Parse {
                        path: self.name.clone(),
                        line: self.line,
                        message: format!("unreadable line: {error}"),
                    }));
                }
            };
            self.line += 1;
            let trimmed = text.trim();
            if trimmed.is_empty() {
                continue;
            }
            let format = *self.format.get_or_insert(if trimmed.starts_with('{') {
                Format::JsonLines
            } else {
                Format::Carmen
            });
            let parsed = match format {
                Format::Carmen => carmen::parse_line(trimmed),
                Format::JsonLines => jsonl::parse_line(trimmed).map(Some),
            };
            match parsed {
                Ok(Some(scan)) => return Some(Ok(scan)),
                Ok(None) => continue,
                Err(message) => {
                    return Some(Err(ReadError::Parse {
                        path: self.name.clone(),
                        line: self.line,
                        message,
                    }));
                }
            }
        }
    }
}

/// Opens a recording (CARMEN or JSON lines, plain or gzip).
pub fn open(path: impl AsRef<Path>) -> Result<ScanReader, ReadError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let io_error = |source| ReadError::Io {
        path: name.clone(),
        source,
    };
    let file = File::open(path).map_err(io_error)?;
    let mut buffered = BufReader::new(file);
    let is_gzip = buffered
        .fill_buf()
        .map_err(io_error)?
        .starts_with(&[0x1f, 0x8b]);
    let reader: Box<dyn BufRead> = if is_gzip {
        Box::new(BufReader::new(flate2::bufread::MultiGzDecoder::new(
            buffered,
        )))
    } else {
        Box::new(buffered)
    };
    Ok(ScanReader::new(reader, &name, None))
}

/// A recording of any supported format: text logs ([`ScanReader`]) or MCAP
/// ([`McapScanReader`]).
pub enum Recording {
    /// CARMEN or JSON lines.
    Text(ScanReader),
    /// MCAP (ROS 2 LaserScan messages of one topic).
    Mcap(Box<McapScanReader>),
}

impl Iterator for Recording {
    type Item = Result<RecordedScan, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        match self {
            Recording::Text(reader) => reader.next(),
            Recording::Mcap(reader) => reader.next(),
        }
    }
}

/// Opens a recording of any format: an MCAP file (recognised by its magic bytes) is read
/// on `topic` ([`DEFAULT_TOPIC`] when `None`); anything else as [`open`] does, and then a
/// topic is an error ([`ReadError::NotMcap`]).
pub fn open_recording(path: impl AsRef<Path>, topic: Option<&str>) -> Result<Recording, ReadError> {
    let path = path.as_ref();
    let mut magic = [0u8; 8];
    let is_mcap = {
        let mut file = File::open(path).map_err(|source| ReadError::Io {
            path: path.display().to_string(),
            source,
        })?;
        std::io::Read::read_exact(&mut file, &mut magic).is_ok() && &magic == mcap::MAGIC
    };
    match (is_mcap, topic) {
        (true, topic) => Ok(Recording::Mcap(Box::new(open_mcap(
            path,
            topic.unwrap_or(DEFAULT_TOPIC),
        )?))),
        (false, Some(topic)) => Err(ReadError::NotMcap {
            path: path.display().to_string(),
            topic: topic.to_owned(),
        }),
        (false, None) => Ok(Recording::Text(open(path)?)),
    }
}

/// Reads a whole recording; stops at the first malformed line.
pub fn read_all(path: impl AsRef<Path>) -> Result<Vec<RecordedScan>, ReadError> {
    open(path)?.collect()
}

/// Reads scans from text in memory (for tests and small inputs).
pub fn read_str(
    text: &str,
    name: &str,
    format: Option<Format>,
) -> Result<Vec<RecordedScan>, ReadError> {
    let reader: Box<dyn BufRead> = Box::new(BufReader::new(std::io::Cursor::new(
        text.as_bytes().to_vec(),
    )));
    ScanReader::new(reader, name, format).collect()
}

/// Parses a float field, naming it in the error.
fn parse_f64(token: Option<&str>, field: &str) -> Result<f64, String> {
    let token = token.ok_or_else(|| format!("missing field `{field}`"))?;
    token
        .parse::<f64>()
        .map_err(|_| format!("field `{field}`: `{token}` is not a number"))
}

/// Parses a count field, naming it in the error.
fn parse_count(token: Option<&str>, field: &str) -> Result<usize, String> {
    let token = token.ok_or_else(|| format!("missing field `{field}`"))?;
    token
        .parse::<usize>()
        .map_err(|_| format!("field `{field}`: `{token}` is not a count"))
}
