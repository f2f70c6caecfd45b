//! The Parquet datasets of `urbanscan simulate`: `scans.parquet` (one row per scan) and
//! `objects.parquet` (one row per object per scan), written as scans stream in, a row
//! group at a time. Column by column documentation: `docs/outputs.md`.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::builder::{
    BooleanBuilder, Float32Builder, Float64Builder, ListBuilder, StringBuilder, UInt8Builder,
    UInt32Builder, UInt64Builder,
};
use arrow_array::{ArrayRef, RecordBatch};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use sim::Frame;

use super::OutputError;

/// Scans buffered before a record batch is written.
const BATCH: usize = 512;

fn list_of(name: &str, item: DataType) -> Field {
    Field::new_list(name, Field::new("item", item, true), false)
}

/// Schema of `scans.parquet`.
pub fn scans_schema() -> SchemaRef {
    use DataType::*;
    let f = |n: &str, t: DataType| Field::new(n, t, false);
    Arc::new(Schema::new(vec![
        f("frame", UInt64),
        f("stamp", Float64),
        f("angle_min", Float32),
        f("angle_max", Float32),
        f("angle_increment", Float32),
        f("time_increment", Float32),
        f("scan_time", Float32),
        f("range_min", Float32),
        f("range_max", Float32),
        list_of("ranges", Float32),
        list_of("true_ranges", Float32),
        list_of("beam_time", Float32),
        list_of("class_id", UInt8),
        list_of("instance_id", UInt32),
        list_of("moving", Boolean),
        list_of("mixed", Boolean),
        list_of("hit_vx", Float32),
        list_of("hit_vy", Float32),
        f("sensor_x", Float64),
        f("sensor_y", Float64),
        f("sensor_yaw", Float64),
        f("sensor_x_last", Float64),
        f("sensor_y_last", Float64),
        f("sensor_yaw_last", Float64),
        f("ego_vx", Float64),
        f("ego_vy", Float64),
        f("ego_yaw_rate", Float64),
    ]))
}

/// Schema of `objects.parquet`.
pub fn objects_schema() -> SchemaRef {
    use DataType::*;
    let f = |n: &str, t: DataType| Field::new(n, t, false);
    Arc::new(Schema::new(vec![
        f("frame", UInt64),
        f("stamp", Float64),
        f("instance_id", UInt32),
        f("class_id", UInt8),
        f("class", Utf8),
        f("x", Float64),
        f("y", Float64),
        f("yaw", Float64),
        f("length", Float64),
        f("width", Float64),
        f("vx", Float64),
        f("vy", Float64),
        f("speed", Float64),
        f("moving", Boolean),
        f("beams", UInt32),
        f("visible_fraction", Float64),
        f("world_x", Float64),
        f("world_y", Float64),
        f("world_yaw", Float64),
        f("world_vx", Float64),
        f("world_vy", Float64),
    ]))
}

#[derive(Default)]
struct ScanColumns {
    frame: UInt64Builder,
    stamp: Float64Builder,
    angle_min: Float32Builder,
    angle_max: Float32Builder,
    angle_increment: Float32Builder,
    time_increment: Float32Builder,
    scan_time: Float32Builder,
    range_min: Float32Builder,
    range_max: Float32Builder,
    ranges: ListBuilder<Float32Builder>,
    true_ranges: ListBuilder<Float32Builder>,
    beam_time: ListBuilder<Float32Builder>,
    class_id: ListBuilder<UInt8Builder>,
    instance_id: ListBuilder<UInt32Builder>,
    moving: ListBuilder<BooleanBuilder>,
    mixed: ListBuilder<BooleanBuilder>,
    hit_vx: ListBuilder<Float32Builder>,
    hit_vy: ListBuilder<Float32Builder>,
    pose: [Float64Builder; 9],
}

#[derive(Default)]
struct ObjectColumns {
    frame: UInt64Builder,
    stamp: Float64Builder,
    instance_id: UInt32Builder,
    class_id: UInt8Builder,
    class: StringBuilder,
    f64s: [Float64Builder; 8],
    moving: BooleanBuilder,
    beams: UInt32Builder,
    visible_fraction: Float64Builder,
    world: [Float64Builder; 5],
}

/// Streams frames into `scans.parquet` and `objects.parquet`.
pub struct DatasetWriter {
    scans_path: PathBuf,
    objects_path: PathBuf,
    scans: ArrowWriter<File>,
    objects: ArrowWriter<File>,
    scan_cols: ScanColumns,
    object_cols: ObjectColumns,
    buffered: usize,
    frames: u64,
    object_rows: u64,
}

fn parquet_err(path: &Path, e: impl std::fmt::Display) -> OutputError {
    OutputError::Parquet {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// A Parquet writer: zstd level 3, row groups of 4,096 rows, no dictionaries, statistics
/// per column chunk only. Measured on generated cities (`benches/dataset.rs`): about 40 %
/// less writing time than with dictionaries and page statistics, and 15 % smaller files
/// (the per-beam floats never repeat, and zstd finds the patterns of the others without a
/// dictionary). `urbanscan simulate` used dictionaries until session 12.
fn writer(path: &Path, schema: SchemaRef) -> Result<ArrowWriter<File>, OutputError> {
    let file = File::create(path).map_err(|e| OutputError::io(path, e))?;
    let level = ZstdLevel::try_new(3).map_err(|e| parquet_err(path, e))?;
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(level))
        .set_max_row_group_row_count(Some(4096))
        .set_dictionary_enabled(false)
        .set_statistics_enabled(EnabledStatistics::Chunk);
    ArrowWriter::try_new(file, schema, Some(props.build())).map_err(|e| parquet_err(path, e))
}

impl DatasetWriter {
    /// Creates both files in `dir` (`scans.parquet` and `objects.parquet`).
    pub fn create(dir: &Path) -> Result<DatasetWriter, OutputError> {
        DatasetWriter::create_files(&dir.join("scans.parquet"), &dir.join("objects.parquet"))
    }

    /// Creates the two files under any names (the shards of `urbanscan dataset`): the same
    /// schemas (`scans_path` one row per scan, `objects_path` one row per object per
    /// scan).
    pub fn create_files(
        scans_path: &Path,
        objects_path: &Path,
    ) -> Result<DatasetWriter, OutputError> {
        let scans_path = scans_path.to_path_buf();
        let objects_path = objects_path.to_path_buf();
        Ok(DatasetWriter {
            scans: writer(&scans_path, scans_schema())?,
            objects: writer(&objects_path, objects_schema())?,
            scans_path,
            objects_path,
            scan_cols: ScanColumns::default(),
            object_cols: ObjectColumns::default(),
            buffered: 0,
            frames: 0,
            object_rows: 0,
        })
    }

    /// Appends one frame.
    pub fn write(&mut self, frame: &Frame) -> Result<(), OutputError> {
        let s = &frame.scan;
        let t = &frame.truth;
        let c = &mut self.scan_cols;
        c.frame.append_value(s.frame);
        c.stamp.append_value(s.stamp);
        c.angle_min.append_value(s.angle_min);
        c.angle_max.append_value(s.angle_max);
        c.angle_increment.append_value(s.angle_increment);
        c.time_increment.append_value(s.time_increment);
        c.scan_time.append_value(s.scan_time);
        c.range_min.append_value(s.range_min);
        c.range_max.append_value(s.range_max);
        c.ranges.values().append_slice(&s.ranges);
        c.ranges.append(true);
        c.true_ranges.values().append_slice(&t.beams.true_range);
        c.true_ranges.append(true);
        c.beam_time.values().append_slice(&t.beams.time_offset);
        c.beam_time.append(true);
        c.class_id.values().append_slice(&t.beams.class_id);
        c.class_id.append(true);
        c.instance_id.values().append_slice(&t.beams.instance_id);
        c.instance_id.append(true);
        c.moving.values().append_slice(&t.beams.moving);
        c.moving.append(true);
        c.mixed.values().append_slice(&t.beams.mixed);
        c.mixed.append(true);
        for v in &t.beams.velocity {
            c.hit_vx.values().append_value(v[0]);
            c.hit_vy.values().append_value(v[1]);
        }
        c.hit_vx.append(true);
        c.hit_vy.append(true);
        let first = &t.world_from_sensor_first;
        let last = &t.world_from_sensor_last;
        let pose = [
            first.x,
            first.y,
            first.yaw,
            last.x,
            last.y,
            last.yaw,
            t.ego_velocity[0],
            t.ego_velocity[1],
            t.ego_yaw_rate,
        ];
        for (b, v) in c.pose.iter_mut().zip(pose) {
            b.append_value(v);
        }

        let o = &mut self.object_cols;
        for obj in &t.objects {
            o.frame.append_value(s.frame);
            o.stamp.append_value(s.stamp);
            o.instance_id.append_value(obj.instance_id);
            o.class_id.append_value(obj.class.id());
            o.class.append_value(obj.class.name());
            let vals = [
                obj.pose_in_sensor.x,
                obj.pose_in_sensor.y,
                obj.pose_in_sensor.yaw,
                obj.length,
                obj.width,
                obj.velocity_in_sensor[0],
                obj.velocity_in_sensor[1],
                obj.speed,
            ];
            for (b, v) in o.f64s.iter_mut().zip(vals) {
                b.append_value(v);
            }
            o.moving.append_value(obj.moving);
            o.beams.append_value(obj.beams);
            o.visible_fraction.append_value(obj.visible_fraction);
            let world = [
                obj.pose_in_world.x,
                obj.pose_in_world.y,
                obj.pose_in_world.yaw,
                obj.velocity_in_world[0],
                obj.velocity_in_world[1],
            ];
            for (b, v) in o.world.iter_mut().zip(world) {
                b.append_value(v);
            }
            self.object_rows += 1;
        }
        self.frames += 1;
        self.buffered += 1;
        if self.buffered >= BATCH {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), OutputError> {
        if self.buffered == 0 {
            return Ok(());
        }
        let c = &mut self.scan_cols;
        let mut cols: Vec<ArrayRef> = vec![
            Arc::new(c.frame.finish()),
            Arc::new(c.stamp.finish()),
            Arc::new(c.angle_min.finish()),
            Arc::new(c.angle_max.finish()),
            Arc::new(c.angle_increment.finish()),
            Arc::new(c.time_increment.finish()),
            Arc::new(c.scan_time.finish()),
            Arc::new(c.range_min.finish()),
            Arc::new(c.range_max.finish()),
            Arc::new(c.ranges.finish()),
            Arc::new(c.true_ranges.finish()),
            Arc::new(c.beam_time.finish()),
            Arc::new(c.class_id.finish()),
            Arc::new(c.instance_id.finish()),
            Arc::new(c.moving.finish()),
            Arc::new(c.mixed.finish()),
            Arc::new(c.hit_vx.finish()),
            Arc::new(c.hit_vy.finish()),
        ];
        cols.extend(c.pose.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
        let batch = RecordBatch::try_new(scans_schema(), cols)
            .map_err(|e| parquet_err(&self.scans_path, e))?;
        self.scans
            .write(&batch)
            .map_err(|e| parquet_err(&self.scans_path, e))?;

        let o = &mut self.object_cols;
        let mut cols: Vec<ArrayRef> = vec![
            Arc::new(o.frame.finish()),
            Arc::new(o.stamp.finish()),
            Arc::new(o.instance_id.finish()),
            Arc::new(o.class_id.finish()),
            Arc::new(o.class.finish()),
        ];
        cols.extend(o.f64s.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
        cols.push(Arc::new(o.moving.finish()));
        cols.push(Arc::new(o.beams.finish()));
        cols.push(Arc::new(o.visible_fraction.finish()));
        cols.extend(o.world.iter_mut().map(|b| Arc::new(b.finish()) as ArrayRef));
        let batch = RecordBatch::try_new(objects_schema(), cols)
            .map_err(|e| parquet_err(&self.objects_path, e))?;
        self.objects
            .write(&batch)
            .map_err(|e| parquet_err(&self.objects_path, e))?;
        self.buffered = 0;
        Ok(())
    }

    /// Writes what is buffered and closes both files; returns (scan rows, object rows).
    pub fn finish(mut self) -> Result<(u64, u64), OutputError> {
        self.flush()?;
        self.scans
            .close()
            .map_err(|e| parquet_err(&self.scans_path, e))?;
        self.objects
            .close()
            .map_err(|e| parquet_err(&self.objects_path, e))?;
        Ok((self.frames, self.object_rows))
    }

    /// Scans written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Like [`DatasetWriter::finish`], and flushes both files to the disk (`fsync`) before
    /// returning, so that they can be renamed into place crash-safely. Same bytes.
    pub fn finish_synced(mut self) -> Result<(u64, u64), OutputError> {
        self.flush()?;
        let scans = self
            .scans
            .into_inner()
            .map_err(|e| parquet_err(&self.scans_path, e))?;
        scans
            .sync_all()
            .map_err(|e| OutputError::io(&self.scans_path, e))?;
        let objects = self
            .objects
            .into_inner()
            .map_err(|e| parquet_err(&self.objects_path, e))?;
        objects
            .sync_all()
            .map_err(|e| OutputError::io(&self.objects_path, e))?;
        Ok((self.frames, self.object_rows))
    }
}
