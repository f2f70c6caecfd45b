//! MCAP recordings (ROS 2 bags, `ros2 bag record -s mcap`): the `sensor_msgs/msg/LaserScan`
//! messages of one topic (default [`DEFAULT_TOPIC`]), decoded from CDR, as [`RecordedScan`]s.
//!
//! The file is read as a stream (chunks are decompressed one at a time; zstd or none),
//! so a recording of any length takes little memory. Other topics are skipped. Opening
//! fails when the file's summary lists no channel on the topic, naming the topics it has;
//! a file without a summary (a recording cut short) is read anyway and the same error
//! comes at its end when no message was on the topic. Transforms on `/tf` and `/tf_static`
//! (`tf2_msgs/msg/TFMessage`) give each scan its odometry: the pose of the scan's frame in
//! the root of the transform tree ([`super::tf`]), a prior for `--prior odometry`. Scans
//! carry no reference pose.
//!
//! Every CRC the file carries (chunks, data section, summary) is checked: a chunk whose
//! CRC does not match is refused before any of its messages is read. Scans are checked as
//! every reader checks them ([`super`]).

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};

use super::ros2::{LASER_SCAN_TYPE, LaserScanMsg};
use super::tf::{TF_TYPE, TfTree, decode_tf};
use super::{ROS_FIELDS, ReadError, RecordedScan, check_scan};
use detector::scan::Scan;

/// The topic read when none is given.
pub const DEFAULT_TOPIC: &str = "/scan";

/// The magic bytes that open every MCAP file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// An iterator over the laser scans of one topic of an MCAP file.
pub struct McapScanReader {
    file: File,
    reader: LinearReader,
    name: String,
    topic: String,
    /// Schema id → schema name.
    schemas: BTreeMap<u16, String>,
    /// Every topic seen so far (for the missing-topic error).
    topics: BTreeSet<String>,
    /// Channels on the topic.
    wanted: BTreeSet<u16>,
    /// Channels of transforms (`/tf`: dynamic, `/tf_static`: not).
    tf_channels: BTreeMap<u16, bool>,
    /// The transforms read so far.
    tf: TfTree,
    /// Messages on the topic read so far.
    messages: u64,
    done: bool,
}

/// What one record of the stream means to the reader (owned, so that the reader's
/// buffer is free again).
enum Step {
    Read(usize),
    Schema(u16, String),
    Channel(mcap::records::Channel),
    Message(u16, Vec<u8>),
    Other,
}

/// Opens the scans of `topic` in an MCAP file.
pub fn open_mcap(path: impl AsRef<Path>, topic: &str) -> Result<McapScanReader, ReadError> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let io_error = |source| ReadError::Io {
        path: name.clone(),
        source,
    };
    let mut file = File::open(path).map_err(io_error)?;
    let mut magic = [0u8; 8];
    let is_mcap = file.read_exact(&mut magic).is_ok() && &magic == MAGIC;
    if !is_mcap {
        return Err(ReadError::Mcap {
            path: name,
            message: "not an MCAP file (it does not start with the MCAP magic bytes)".into(),
        });
    }
    file.seek(SeekFrom::Start(0)).map_err(io_error)?;
    // A file whose summary cannot be read (a recording cut short) is streamed anyway.
    if let Ok(Some(present)) = summary_topics(&mut file, &name)
        && !present.contains_key(topic)
    {
        return Err(ReadError::MissingTopic {
            path: name,
            topic: topic.to_owned(),
            present: present.into_keys().collect(),
        });
    }
    file.seek(SeekFrom::Start(0)).map_err(io_error)?;
    Ok(McapScanReader {
        file,
        reader: LinearReader::new_with_options(checked_reading()),
        name,
        topic: topic.to_owned(),
        schemas: BTreeMap::new(),
        topics: BTreeSet::new(),
        wanted: BTreeSet::new(),
        tf_channels: BTreeMap::new(),
        tf: TfTree::default(),
        messages: 0,
        done: false,
    })
}

/// How the stream is read: every CRC the file has is checked (a CRC of 0 means none was
/// written), a chunk's before any of its messages is used.
fn checked_reading() -> LinearReaderOptions {
    LinearReaderOptions::default()
        .with_prevalidate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_record_length_limit(MAX_RECORD_BYTES)
}

/// The longest MCAP record (and chunk, compressed or not) that is read, bytes: 256 MiB,
/// far above any chunk a recorder writes (rosbag2's default is 768 KiB) and a LaserScan
/// of [`super::MAX_BEAMS`] beams. Without a limit, a corrupt length field made the
/// reader allocate what the field said (exabytes) and abort.
pub const MAX_RECORD_BYTES: usize = 256 << 20;

/// Topic → schema name of every channel in the file's summary; `None` when the file has no
/// summary section.
fn summary_topics(
    file: &mut File,
    name: &str,
) -> Result<Option<BTreeMap<String, String>>, ReadError> {
    let mcap_error = |e: mcap::McapError| ReadError::Mcap {
        path: name.to_owned(),
        message: format!("summary: {e}"),
    };
    let io_error = |source| ReadError::Io {
        path: name.to_owned(),
        source,
    };
    let mut options = SummaryReaderOptions::default().with_record_length_limit(MAX_RECORD_BYTES);
    if let Ok(m) = file.metadata() {
        options = options.with_file_size(m.len());
    }
    let mut reader = SummaryReader::new_with_options(options);
    while let Some(event) =
        contained(|| reader.next_event()).map_err(|message| ReadError::Mcap {
            path: name.to_owned(),
            message: format!("summary: malformed MCAP (the reader failed: {message})"),
        })?
    {
        match event.map_err(mcap_error)? {
            SummaryReadEvent::ReadRequest(need) => {
                let n = file.read(reader.insert(need)).map_err(io_error)?;
                reader.notify_read(n);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = file.seek(to).map_err(io_error)?;
                reader.notify_seeked(pos);
            }
        }
    }
    Ok(reader.finish().map(|summary| {
        summary
            .channels
            .values()
            .map(|c| {
                let schema = c
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default();
                (c.topic.clone(), schema)
            })
            .collect()
    }))
}

thread_local! {
    /// Set while [`contained`] runs: its panics are reported as errors, not printed.
    static CONTAINING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` (a call into the `mcap` crate), turning a panic into `Err(its message)`: its
/// sans-io readers have panicked on malformed files (an integer overflow on a record
/// longer than its chunk, found by `fuzz/` target `mcap`). The panic is not printed (the
/// panic hook, wrapped once, stays silent on this thread while `f` runs). Also its record
/// parser: an attachment record shorter than its header sliced out of bounds.
fn contained<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    static QUIET_HOOK: std::sync::Once = std::sync::Once::new();
    QUIET_HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !CONTAINING.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
    let was = CONTAINING.with(|c| c.replace(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    CONTAINING.with(|c| c.set(was));
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| (*s).to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "the MCAP reader panicked".to_string())
    })
}

impl McapScanReader {
    /// The topic being read.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    fn error(&self, message: String) -> ReadError {
        ReadError::Mcap {
            path: self.name.clone(),
            message,
        }
    }

    fn step(&mut self) -> Option<Result<Step, ReadError>> {
        let reader = &mut self.reader;
        let event = match contained(|| reader.next_event()) {
            Ok(event) => event?,
            Err(message) => {
                return Some(Err(ReadError::Mcap {
                    path: self.name.clone(),
                    message: format!("malformed MCAP (the reader failed: {message})"),
                }));
            }
        };
        let event = match event {
            Ok(event) => event,
            Err(e) => {
                let message = match e {
                    mcap::McapError::BadChunkCrc { .. }
                    | mcap::McapError::BadDataCrc { .. }
                    | mcap::McapError::BadSummaryCrc { .. } => {
                        format!("{e}: the file is damaged")
                    }
                    e => e.to_string(),
                };
                return Some(Err(ReadError::Mcap {
                    path: self.name.clone(),
                    message,
                }));
            }
        };
        let step = match event {
            LinearReadEvent::ReadRequest(need) => Step::Read(need),
            LinearReadEvent::Record { opcode, data } => {
                match contained(|| mcap::parse_record(opcode, data).map_err(|e| e.to_string()))
                    .and_then(|parsed| parsed)
                {
                    Ok(Record::Schema { header, .. }) => Step::Schema(header.id, header.name),
                    Ok(Record::Channel(channel)) => Step::Channel(channel),
                    Ok(Record::Message { header, data })
                        if self.wanted.contains(&header.channel_id)
                            || self.tf_channels.contains_key(&header.channel_id) =>
                    {
                        Step::Message(header.channel_id, data.into_owned())
                    }
                    Ok(_) => Step::Other,
                    Err(e) => {
                        return Some(Err(ReadError::Mcap {
                            path: self.name.clone(),
                            message: format!("malformed record (opcode {opcode:#04x}): {e}"),
                        }));
                    }
                }
            }
        };
        Some(Ok(step))
    }

    fn message(&mut self, data: &[u8]) -> Result<RecordedScan, ReadError> {
        let index = self.messages;
        self.messages += 1;
        let msg = LaserScanMsg::decode(data).map_err(|e| {
            self.error(format!(
                "message {index} on {}: cannot decode {LASER_SCAN_TYPE}: {e}",
                self.topic
            ))
        })?;
        let scan = Scan {
            stamp: msg.stamp.as_secs(),
            angle_min: f64::from(msg.angle_min),
            angle_increment: f64::from(msg.angle_increment),
            time_increment: f64::from(msg.time_increment),
            range_min: f64::from(msg.range_min),
            range_max: f64::from(msg.range_max),
            ranges: msg.ranges,
            odometry: self.tf.root_from(&msg.frame_id, msg.stamp.as_secs()),
        };
        check_scan(&scan, &ROS_FIELDS)
            .map_err(|e| self.error(format!("message {index} on {}: {e}", self.topic)))?;
        Ok(RecordedScan {
            scan,
            reference_pose: None,
        })
    }
}

impl Iterator for McapScanReader {
    type Item = Result<RecordedScan, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        loop {
            let step = match self.step() {
                Some(Ok(step)) => step,
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(e));
                }
                None => {
                    self.done = true;
                    if self.messages == 0 && self.wanted.is_empty() {
                        return Some(Err(ReadError::MissingTopic {
                            path: self.name.clone(),
                            topic: self.topic.clone(),
                            present: self.topics.iter().cloned().collect(),
                        }));
                    }
                    return None;
                }
            };
            match step {
                Step::Read(need) => match self.file.read(self.reader.insert(need)) {
                    Ok(n) => self.reader.notify_read(n),
                    Err(source) => {
                        self.done = true;
                        return Some(Err(ReadError::Io {
                            path: self.name.clone(),
                            source,
                        }));
                    }
                },
                Step::Schema(id, name) => {
                    self.schemas.insert(id, name);
                }
                Step::Channel(channel) => {
                    self.topics.insert(channel.topic.clone());
                    let schema = self.schemas.get(&channel.schema_id).cloned();
                    if channel.topic != self.topic {
                        let dynamic = match channel.topic.as_str() {
                            "/tf" => Some(true),
                            "/tf_static" => Some(false),
                            _ => None,
                        };
                        if let Some(dynamic) = dynamic
                            && schema.as_deref() == Some(TF_TYPE)
                            && channel.message_encoding == "cdr"
                        {
                            self.tf_channels.insert(channel.id, dynamic);
                        }
                        continue;
                    }
                    let fits = schema.as_deref() == Some(LASER_SCAN_TYPE)
                        && channel.message_encoding == "cdr";
                    if !fits {
                        self.done = true;
                        return Some(Err(self.error(format!(
                            "topic {} carries {} in encoding {:?}; expected {LASER_SCAN_TYPE} in \"cdr\"",
                            self.topic,
                            schema.unwrap_or_else(|| "no schema".into()),
                            channel.message_encoding
                        ))));
                    }
                    self.wanted.insert(channel.id);
                }
                Step::Message(channel, data) => {
                    if let Some(&dynamic) = self.tf_channels.get(&channel) {
                        match decode_tf(&data) {
                            Ok(transforms) => self.tf.insert(transforms, dynamic),
                            Err(e) => {
                                self.done = true;
                                return Some(Err(self.error(format!(
                                    "a message on {}: cannot decode {TF_TYPE}: {e}",
                                    if dynamic { "/tf" } else { "/tf_static" }
                                ))));
                            }
                        }
                        continue;
                    }
                    let scan = self.message(&data);
                    if scan.is_err() {
                        self.done = true;
                    }
                    return Some(scan);
                }
                Step::Other => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;
    use std::io::Cursor;

    use super::*;
    use crate::ros2::{Time, laser_scan_schema};

    fn scan(i: u32) -> LaserScanMsg {
        LaserScanMsg {
            stamp: Time {
                sec: 10,
                nanosec: i * 1000,
            },
            frame_id: "laser".into(),
            angle_min: -1.0,
            angle_max: 1.0,
            angle_increment: 1.0,
            time_increment: 1e-3,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 30.0,
            ranges: vec![1.0 + i as f32, f32::INFINITY, 2.0],
            intensities: vec![],
        }
    }

    /// A bag with `/scan` (LaserScan), `/chatter` (another type), optionally a summary.
    fn bag(summary: bool) -> Vec<u8> {
        let scans: Vec<LaserScanMsg> = (0..3).map(scan).collect();
        bag_with(summary, mcap::WriteOptions::new().profile("ros2"), &scans)
    }

    fn bag_with(summary: bool, options: mcap::WriteOptions, scans: &[LaserScanMsg]) -> Vec<u8> {
        let mut options = options;
        if !summary {
            options = options
                .emit_summary_records(false)
                .emit_summary_offsets(false)
                .repeat_channels(false)
                .repeat_schemas(false);
        }
        let mut w = options.create(Cursor::new(Vec::new())).unwrap();
        let s = w
            .add_schema(LASER_SCAN_TYPE, "ros2msg", laser_scan_schema().as_bytes())
            .unwrap();
        let scan_channel = w.add_channel(s, "/scan", "cdr", &BTreeMap::new()).unwrap();
        let t = w
            .add_schema("std_msgs/msg/String", "ros2msg", b"string data")
            .unwrap();
        let chatter = w
            .add_channel(t, "/chatter", "cdr", &BTreeMap::new())
            .unwrap();
        for (i, msg) in (0u32..).zip(scans) {
            let header = |channel_id| mcap::records::MessageHeader {
                channel_id,
                sequence: i,
                log_time: u64::from(i),
                publish_time: u64::from(i),
            };
            w.write_to_known_channel(&header(chatter), &[0, 1, 0, 0, 1, 0, 0, 0, 0])
                .unwrap();
            w.write_to_known_channel(&header(scan_channel), &msg.encode())
                .unwrap();
        }
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    fn file(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("detector-mcap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    #[test]
    fn reads_the_scans_of_the_topic_and_skips_the_others() {
        for summary in [true, false] {
            let path = file(&format!("bag-{summary}.mcap"), &bag(summary));
            let scans: Vec<RecordedScan> = open_mcap(&path, DEFAULT_TOPIC)
                .unwrap()
                .collect::<Result<_, _>>()
                .unwrap();
            assert_eq!(scans.len(), 3);
            for (i, s) in scans.iter().enumerate() {
                assert!((s.scan.stamp - (10.0 + i as f64 * 1e-6)).abs() < 1e-12);
                assert_eq!(s.scan.ranges, scan(i as u32).ranges);
                assert_eq!(s.scan.time_increment, f64::from(1e-3f32));
                assert_eq!(s.scan.angle_increment, 1.0);
            }
        }
    }

    #[test]
    fn a_missing_topic_names_the_topics_present() {
        let with = file("with-summary.mcap", &bag(true));
        let e = open_mcap(&with, "/laser").err().unwrap().to_string();
        assert!(
            e.contains("\"/laser\"") && e.contains("/chatter, /scan"),
            "{e}"
        );
        // Without a summary the error comes at the end of the stream.
        let without = file("without-summary.mcap", &bag(false));
        let mut reader = open_mcap(&without, "/laser").unwrap();
        let e = reader.next().unwrap().unwrap_err();
        assert!(
            matches!(&e, ReadError::MissingTopic { present, .. } if present.len() == 2),
            "{e}"
        );
        assert!(reader.next().is_none());
        // A topic of another type.
        let e = open_mcap(&with, "/chatter")
            .unwrap()
            .next()
            .unwrap()
            .unwrap_err()
            .to_string();
        assert!(e.contains("std_msgs/msg/String"), "{e}");
    }

    /// A byte flipped inside a chunk (a range of the second scan, so the file still
    /// decodes) is caught by the chunk's CRC before any of its scans is given back.
    #[test]
    fn a_chunk_with_a_bad_crc_is_refused() {
        let options = mcap::WriteOptions::new().profile("ros2").compression(None);
        let scans: Vec<LaserScanMsg> = (0..3).map(scan).collect();
        let mut bytes = bag_with(true, options, &scans);
        let good = file("crc-good.mcap", &bytes);
        assert_eq!(open_mcap(&good, DEFAULT_TOPIC).unwrap().count(), 3);
        let encoded = scan(1).encode();
        let at = bytes
            .windows(encoded.len())
            .position(|w| w == encoded.as_slice())
            .expect("the message is stored uncompressed");
        bytes[at + encoded.len() - 9] ^= 0x40;
        let bad = file("crc-bad.mcap", &bytes);
        let results: Vec<_> = open_mcap(&bad, DEFAULT_TOPIC).unwrap().collect();
        assert_eq!(results.len(), 1, "{results:?}");
        let e = results[0].as_ref().unwrap_err().to_string();
        assert!(
            e.contains("crc-bad.mcap") && e.contains("Chunk CRC failed") && e.contains("damaged"),
            "{e}"
        );
    }

    /// The checks of every reader: a scan with a zero increment, `range_min` above
    /// `range_max`, or beams beyond a full turn is an error naming the message and field.
    #[test]
    fn scans_every_reader_refuses_are_refused_in_bags_too() {
        type Spoil = fn(&mut LaserScanMsg);
        let cases: [(&str, Spoil); 3] = [
            ("angle_increment", |m| m.angle_increment = 0.0),
            ("range_min", |m| m.range_min = 50.0),
            ("full turn", |m| m.ranges = vec![1.0; 8]),
        ];
        for (k, (field, spoil)) in cases.into_iter().enumerate() {
            let mut scans: Vec<LaserScanMsg> = (0..3).map(scan).collect();
            spoil(&mut scans[1]);
            let bytes = bag_with(true, mcap::WriteOptions::new().profile("ros2"), &scans);
            let path = file(&format!("spoilt-{k}.mcap"), &bytes);
            let results: Vec<_> = open_mcap(&path, DEFAULT_TOPIC).unwrap().collect();
            assert_eq!(results.len(), 2, "{field}: {results:?}");
            assert!(results[0].is_ok());
            let e = results[1].as_ref().unwrap_err().to_string();
            assert!(e.contains("message 1 on /scan") && e.contains(field), "{e}");
        }
    }

    #[test]
    fn damaged_files_are_errors_not_panics() {
        let bytes = bag(true);
        let truncated = file("truncated.mcap", &bytes[..bytes.len() * 2 / 3]);
        // The summary is gone: the stream is read, and ends in an error.
        let results: Vec<_> = open_mcap(&truncated, DEFAULT_TOPIC).unwrap().collect();
        assert!(results.last().is_some_and(|r| r.is_err()), "{results:?}");
        let not_mcap = file("not.mcap", b"{\"stamp\": 0}\n");
        assert!(matches!(
            open_mcap(&not_mcap, DEFAULT_TOPIC),
            Err(ReadError::Mcap { .. })
        ));
        let jsonl = file("scans.jsonl", b"");
        assert!(matches!(
            crate::open_recording(&jsonl, Some("/scan")),
            Err(ReadError::NotMcap { .. })
        ));
        assert!(crate::open_recording(&jsonl, None).is_ok());
        let good = file("good.mcap", &bytes);
        assert_eq!(crate::open_recording(&good, None).unwrap().count(), 3);
    }
}
