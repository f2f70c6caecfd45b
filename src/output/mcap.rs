//! One scenario's frames as a ROS 2 bag in MCAP (profile `ros2`, messages in CDR, schemas
//! `ros2msg`, zstd chunks), written as frames stream in. Topics (`docs/datasets.md`):
//!
//! | topic | type | per scan |
//! |---|---|---|
//! | `/scan` | `sensor_msgs/msg/LaserScan` | the scan, frame `laser` |
//! | `/tf` | `tf2_msgs/msg/TFMessage` | `map` → `base_link` at the first beam |
//! | `/tf_static` | `tf2_msgs/msg/TFMessage` | `base_link` → `laser` (the sensor mount), once |
//! | `/ground_truth/objects` | `urbanscan_msgs/msg/ObjectArray` | every object within range, frame `laser` |
//!
//! Log and publish times are the scan's stamp (simulated time from 0) in nanoseconds.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use mcap::{WriteOptions, Writer};
use sim::{Frame, Pose2};
use urbanscan_io::ros2::{LASER_SCAN_TYPE, Time, laser_scan_schema};

use super::OutputError;
use super::ros2::{
    OBJECTS_TYPE, PlanarTransform, TF_TYPE, encode_objects, encode_tf, laser_scan, objects_schema,
    tf_schema,
};

/// The sensor's frame id.
pub const LASER_FRAME: &str = "laser";
/// The vehicle's frame id.
pub const BASE_FRAME: &str = "base_link";
/// The world frame id.
pub const MAP_FRAME: &str = "map";
/// Topic of the scans.
pub const SCAN_TOPIC: &str = "/scan";
/// Topic of the ego poses.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the sensor mount.
pub const TF_STATIC_TOPIC: &str = "/tf_static";
/// Topic of the ground-truth objects.
pub const OBJECTS_TOPIC: &str = "/ground_truth/objects";

/// Streams frames into an MCAP file.
pub struct McapWriter {
    path: PathBuf,
    writer: Writer<BufWriter<File>>,
    /// Channel ids of `/scan`, `/tf`, `/tf_static`, `/ground_truth/objects`.
    channels: [u16; 4],
    sequences: [u32; 4],
    vehicle_from_sensor: Pose2,
    messages: BTreeMap<&'static str, u64>,
}

fn mcap_err(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Mcap {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

const TOPICS: [&str; 4] = [SCAN_TOPIC, TF_TOPIC, TF_STATIC_TOPIC, OBJECTS_TOPIC];

impl McapWriter {
    /// Creates `path`; `vehicle_from_sensor` is the sensor mount (the scenario's
    /// `ego.mount`), published on `/tf_static` as `base_link` → `laser`.
    pub fn create(path: &Path, vehicle_from_sensor: Pose2) -> Result<McapWriter, OutputError> {
        let file = File::create(path).map_err(|e| OutputError::io(path, e))?;
        let options = WriteOptions::new()
            .profile("ros2")
            .compression(Some(mcap::Compression::Zstd))
            // One thread per file: datasets run files in parallel, and the bytes stay the
            // same whatever the machine.
            .compression_threads(0);
        let mut writer = options
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| mcap_err(path, e))?;
        let mut add = |name: &str, schema: String, topic: &str| -> Result<u16, OutputError> {
            let schema_id = writer
                .add_schema(name, "ros2msg", schema.as_bytes())
                .map_err(|e| mcap_err(path, e))?;
            writer
                .add_channel(schema_id, topic, "cdr", &BTreeMap::new())
                .map_err(|e| mcap_err(path, e))
        };
        let scan = add(LASER_SCAN_TYPE, laser_scan_schema(), SCAN_TOPIC)?;
        let tf = add(TF_TYPE, tf_schema(), TF_TOPIC)?;
        let tf_static = add(TF_TYPE, tf_schema(), TF_STATIC_TOPIC)?;
        let objects = add(OBJECTS_TYPE, objects_schema(), OBJECTS_TOPIC)?;
        Ok(McapWriter {
            path: path.to_path_buf(),
            writer,
            channels: [scan, tf, tf_static, objects],
            sequences: [0; 4],
            vehicle_from_sensor,
            messages: TOPICS.iter().map(|t| (*t, 0)).collect(),
        })
    }

    fn put(&mut self, which: usize, stamp: Time, data: &[u8]) -> Result<(), OutputError> {
        let (Some(&channel_id), Some(sequence), Some(&topic)) = (
            self.channels.get(which),
            self.sequences.get_mut(which),
            TOPICS.get(which),
        ) else {
            return Ok(());
        };
        let header = MessageHeader {
            channel_id,
            sequence: *sequence,
            log_time: stamp.as_nanos(),
            publish_time: stamp.as_nanos(),
        };
        *sequence += 1;
        *self.messages.entry(topic).or_default() += 1;
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| mcap_err(&self.path, e))
    }

    /// Appends one frame's messages (and, before the first, the static transform).
    pub fn write(&mut self, frame: &Frame) -> Result<(), OutputError> {
        let stamp = Time::from_secs(frame.scan.stamp);
        if self.sequences[2] == 0 {
            let mount = encode_tf(&[PlanarTransform {
                stamp,
                parent: BASE_FRAME,
                child: LASER_FRAME,
                parent_from_child: self.vehicle_from_sensor,
            }]);
            self.put(2, stamp, &mount)?;
        }
        let world_from_vehicle = frame
            .truth
            .world_from_sensor_first
            .compose(&self.vehicle_from_sensor.inverse());
        let tf = encode_tf(&[PlanarTransform {
            stamp,
            parent: MAP_FRAME,
            child: BASE_FRAME,
            parent_from_child: world_from_vehicle,
        }]);
        self.put(1, stamp, &tf)?;
        let scan = laser_scan(&frame.scan, LASER_FRAME).encode();
        self.put(0, stamp, &scan)?;
        let objects = encode_objects(stamp, LASER_FRAME, &frame.truth.objects);
        self.put(3, stamp, &objects)
    }

    /// Writes the summary, closes the file and flushes it to the disk (`fsync`); returns
    /// the messages written per topic.
    pub fn finish(mut self) -> Result<BTreeMap<&'static str, u64>, OutputError> {
        self.writer.finish().map_err(|e| mcap_err(&self.path, e))?;
        let file = self
            .writer
            .into_inner()
            .into_inner()
            .map_err(|e| mcap_err(&self.path, e.error()))?;
        file.sync_all()
            .map_err(|e| OutputError::io(&self.path, e))?;
        Ok(self.messages)
    }
}
