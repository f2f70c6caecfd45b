//! JSON lines: one scan per line.
//!
//! Keys: `stamp`, `angle_min`, `angle_increment`, `time_increment` (optional, default 0),
//! `range_min`, `range_max` (seconds, radians, metres), `ranges` (metres, `null` = no
//! return, read as `+inf` per REP 117), optional `odom` and `reference_pose`
//! (`[x, y, theta]`). Unknown keys are ignored. Scans are checked as [`super`] says (finite
//! stamp and angles, a non-zero increment, `range_min` ≤ `range_max`, at most
//! [`super::MAX_BEAMS`] beams over at most [`super::MAX_SPAN`]).

use serde::Deserialize;

use super::{ROS_FIELDS, RecordedScan, check_scan};
use detector::scan::{Pose2, Scan};

#[derive(Deserialize)]
struct JsonScan {
    stamp: f64,
    angle_min: f64,
    angle_increment: f64,
    #[serde(default)]
    time_increment: f64,
    range_min: f64,
    range_max: f64,
    ranges: Vec<Option<f64>>,
    #[serde(default)]
    odom: Option<[f64; 3]>,
    #[serde(default)]
    reference_pose: Option<[f64; 3]>,
}

/// Parses one JSON line.
pub fn parse_line(line: &str) -> Result<RecordedScan, String> {
    let json: JsonScan = serde_json::from_str(line).map_err(|error| error.to_string())?;
    if !json.time_increment.is_finite() {
        return Err(format!(
            "field `time_increment`: {} is not finite",
            json.time_increment
        ));
    }
    let to_pose = |field: &str, value: Option<[f64; 3]>| -> Result<Option<Pose2>, String> {
        match value {
            None => Ok(None),
            Some([x, y, theta]) if x.is_finite() && y.is_finite() && theta.is_finite() => {
                Ok(Some(Pose2 { x, y, theta }))
            }
            Some(value) => Err(format!("field `{field}`: {value:?} is not finite")),
        }
    };
    let scan = Scan {
        stamp: json.stamp,
        angle_min: json.angle_min,
        angle_increment: json.angle_increment,
        time_increment: json.time_increment,
        range_min: json.range_min,
        range_max: json.range_max,
        ranges: json
            .ranges
            .iter()
            .map(|range| range.map_or(f32::INFINITY, |r| r as f32))
            .collect(),
        odometry: to_pose("odom", json.odom)?,
    };
    check_scan(&scan, &ROS_FIELDS)?;
    Ok(RecordedScan {
        scan,
        reference_pose: to_pose("reference_pose", json.reference_pose)?,
    })
}
