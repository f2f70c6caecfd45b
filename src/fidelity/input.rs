//! Scans for the estimator from any file: a recording (CARMEN, JSON lines, MCAP; plain or
//! gzip, as [`urbanscan_io::open_recording`] reads them) or a simulated `scans.parquet`
//! (recognised by its magic bytes, `PAR1`).

use std::fs::File;
use std::io::Read;
use std::path::Path;

use arrow_array::cast::AsArray;
use arrow_array::types::Float32Type;
use arrow_array::{Array, RecordBatch};
use parquet::arrow::ProjectionMask;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use super::estimate::{Estimator, ScanRanges, SensorStats};

/// Reading scans for the estimator failed.
#[derive(Debug, thiserror::Error)]
pub enum FidelityError {
    /// A recording could not be read.
    #[error(transparent)]
    Recording(#[from] urbanscan_io::ReadError),
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// File name.
        path: String,
        /// Underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A Parquet file could not be read, or is not a `scans.parquet`.
    #[error("{path}: {message}")]
    Parquet {
        /// File name.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The file holds no scan.
    #[error("{path}: no scans in this file")]
    Empty {
        /// File name.
        path: String,
    },
}

/// The columns of `scans.parquet` the estimator reads.
const COLUMNS: [&str; 5] = [
    "angle_min",
    "angle_increment",
    "range_min",
    "range_max",
    "ranges",
];

/// The statistics of every scan of a file: a `scans.parquet` (by its magic bytes) or any
/// recording (`topic`: the LaserScan topic of an MCAP file; `None` for the default).
pub fn stats_of_file(path: &Path, topic: Option<&str>) -> Result<SensorStats, FidelityError> {
    let name = path.display().to_string();
    let io = |source| FidelityError::Io {
        path: name.clone(),
        source,
    };
    let mut magic = [0u8; 4];
    let is_parquet = {
        let mut file = File::open(path).map_err(io)?;
        file.read_exact(&mut magic).is_ok() && &magic == b"PAR1"
    };
    let mut estimator = Estimator::new();
    if is_parquet {
        if let Some(topic) = topic {
            return Err(FidelityError::Parquet {
                path: name,
                message: format!("a topic ({topic:?}) applies to MCAP recordings only"),
            });
        }
        read_parquet(path, &mut estimator)?;
    } else {
        for recorded in urbanscan_io::open_recording(path, topic)? {
            let scan = recorded?.scan;
            estimator.add(&ScanRanges {
                angle_min: scan.angle_min,
                angle_increment: scan.angle_increment,
                range_min: scan.range_min,
                range_max: scan.range_max,
                ranges: &scan.ranges,
            });
        }
    }
    let stats = estimator.finish();
    if stats.scans == 0 {
        return Err(FidelityError::Empty { path: name });
    }
    Ok(stats)
}

/// Adds every scan of a `scans.parquet` to `estimator`.
fn read_parquet(path: &Path, estimator: &mut Estimator) -> Result<(), FidelityError> {
    let name = path.display().to_string();
    let fail = |message: String| FidelityError::Parquet {
        path: name.clone(),
        message,
    };
    let file = File::open(path).map_err(|source| FidelityError::Io {
        path: name.clone(),
        source,
    })?;
    let builder =
        ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| fail(e.to_string()))?;
    let schema = builder.parquet_schema();
    let mut indices = Vec::new();
    for column in COLUMNS {
        let index = (0..schema.num_columns())
            .find(|&i| schema.column(i).path().parts().first().map(String::as_str) == Some(column))
            .ok_or_else(|| {
                fail(format!(
                    "no column {column:?}: not a scans.parquet of `urbanscan simulate`"
                ))
            })?;
        indices.push(index);
    }
    let mask = ProjectionMask::leaves(schema, indices);
    let reader = builder
        .with_projection(mask)
        .build()
        .map_err(|e| fail(e.to_string()))?;
    for batch in reader {
        let batch = batch.map_err(|e| fail(e.to_string()))?;
        add_batch(&batch, estimator).map_err(fail)?;
    }
    Ok(())
}

/// Adds the scans of one record batch.
fn add_batch(batch: &RecordBatch, estimator: &mut Estimator) -> Result<(), String> {
    let scalar = |name: &str| {
        batch
            .column_by_name(name)
            .and_then(|c| c.as_primitive_opt::<Float32Type>())
            .ok_or_else(|| format!("column {name:?} is not float32"))
    };
    let (angle_min, increment, range_min, range_max) = (
        scalar("angle_min")?,
        scalar("angle_increment")?,
        scalar("range_min")?,
        scalar("range_max")?,
    );
    let ranges = batch
        .column_by_name("ranges")
        .and_then(|c| c.as_list_opt::<i32>())
        .ok_or_else(|| "column \"ranges\" is not a list".to_owned())?;
    let mut values: Vec<f32> = Vec::new();
    for row in 0..batch.num_rows() {
        let list = ranges.value(row);
        let list = list
            .as_primitive_opt::<Float32Type>()
            .ok_or_else(|| "column \"ranges\" is not a list of float32".to_owned())?;
        values.clear();
        values.extend((0..list.len()).map(|i| {
            if list.is_null(i) {
                f32::INFINITY
            } else {
                list.value(i)
            }
        }));
        estimator.add(&ScanRanges {
            angle_min: f64::from(angle_min.value(row)),
            angle_increment: f64::from(increment.value(row)),
            range_min: f64::from(range_min.value(row)),
            range_max: f64::from(range_max.value(row)),
            ranges: &values,
        });
    }
    Ok(())
}
