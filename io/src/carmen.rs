//! CARMEN log lines (`FLASER`, `ROBOTLASER1`) as [`RecordedScan`]s.
//!
//! * `FLASER n r₀ … rₙ₋₁ x y θ odom_x odom_y odom_θ ipc_timestamp host logger_timestamp`:
//!   a front laser over 180° starting at −90°, at π/n per beam for even n (180 beams:
//!   1°) and π/(n − 1) for odd n (181, 361: both ends included). `x y θ` (the laser pose)
//!   becomes the reference pose and `odom_*` the odometry. Corrected logs (as the Intel
//!   one) write the corrected pose into both triplets, so there the "odometry" is no
//!   independent prior. Ranges of 81 m or more (the SICK "no return" codes, 81.83 in the
//!   Intel log) become `+inf` (REP 117); `range_max` = 81 m.
//! * `ROBOTLASER1 type start_angle fov resolution max_range accuracy remission_mode n r…
//!   n_remissions rem… laser_x laser_y laser_θ robot_x robot_y robot_θ tv rv fwd side
//!   turn_axis timestamp host logger_timestamp`: the laser pose is both the odometry and
//!   the reference pose (the log does not say whether it is raw or corrected); ranges at or
//!   beyond `max_range` become `+inf`.
//!
//! Other messages (`ODOM`, `PARAM`, `NEFF`, `#` comments, …) are skipped.
//!
//! A scan line is refused when its count does not match its fields (a `FLASER` line has
//! exactly `num_readings` + 10 fields after the tag, a `ROBOTLASER1` line ends right after
//! `timestamp host logger_timestamp`), when `num_readings` is 0 or above
//! [`super::MAX_BEAMS`], when a timestamp or pose is not finite, and on what every reader
//! refuses (see [`super`]: a zero `angular_resolution`, a span beyond a full turn, …).

use super::{MAX_BEAMS, RecordedScan, ScanFields, check_scan, parse_count, parse_f64};
use detector::scan::{Pose2, Scan};

/// The fields of a `FLASER` line besides its ranges: `num_readings`, the laser pose and the
/// odometry (6), `ipc_timestamp`, `ipc_hostname`, `logger_timestamp`.
const FLASER_OTHER_FIELDS: usize = 10;

/// What a `FLASER` line calls the fields every reader checks.
const FLASER_FIELDS: ScanFields = ScanFields {
    stamp: "ipc_timestamp",
    angle_min: "angle_min",
    angle_increment: "angle_increment",
    range_min: "range_min",
    range_max: "range_max",
    ranges: "num_readings",
};

/// What a `ROBOTLASER1` line calls the fields every reader checks.
const ROBOTLASER1_FIELDS: ScanFields = ScanFields {
    stamp: "timestamp",
    angle_min: "start_angle",
    angle_increment: "angular_resolution",
    range_min: "range_min",
    range_max: "maximum_range",
    ranges: "num_readings",
};

/// The FLASER "no return" boundary, metres: readings at or beyond it are no return.
pub const FLASER_MAX_RANGE: f64 = 81.0;

/// Parses one line: `Ok(None)` for messages that are not scans.
pub fn parse_line(line: &str) -> Result<Option<RecordedScan>, String> {
    let mut tokens = line.split_whitespace();
    match tokens.next() {
        Some("FLASER") => parse_flaser(&tokens.collect::<Vec<_>>()).map(Some),
        Some("ROBOTLASER1") => parse_robotlaser1(tokens).map(Some),
        _ => Ok(None),
    }
}

/// A count of readings, refused when above [`MAX_BEAMS`].
fn readings<'a>(tokens: &mut impl Iterator<Item = &'a str>) -> Result<usize, String> {
    let count = parse_count(tokens.next(), "num_readings")?;
    if count > MAX_BEAMS {
        return Err(format!(
            "field `num_readings`: {count}, more than the limit of {MAX_BEAMS} beams per scan"
        ));
    }
    Ok(count)
}

fn pose<'a>(tokens: &mut impl Iterator<Item = &'a str>, name: &str) -> Result<Pose2, String> {
    let x = parse_f64(tokens.next(), &format!("{name}_x"))?;
    let y = parse_f64(tokens.next(), &format!("{name}_y"))?;
    let theta = parse_f64(tokens.next(), &format!("{name}_theta"))?;
    let pose = Pose2 { x, y, theta };
    if !pose.is_finite() {
        return Err(format!(
            "fields `{name}_x {name}_y {name}_theta`: {x} {y} {theta} are not all finite"
        ));
    }
    Ok(pose)
}

fn ranges<'a>(
    tokens: &mut impl Iterator<Item = &'a str>,
    count: usize,
    max_range: f64,
) -> Result<Vec<f32>, String> {
    (0..count)
        .map(|index| {
            let field = format!("range[{index}]");
            let range = parse_f64(tokens.next(), &field)?;
            if range.is_nan() {
                return Err(format!("field `{field}`: NaN"));
            }
            Ok(if range >= max_range {
                f32::INFINITY
            } else {
                range as f32
            })
        })
        .collect()
}

fn parse_flaser(fields: &[&str]) -> Result<RecordedScan, String> {
    let mut tokens = fields.iter().copied();
    let count = readings(&mut tokens)?;
    if count == 0 {
        return Err("field `num_readings`: 0".to_owned());
    }
    let found = fields.len();
    if Some(found) != count.checked_add(FLASER_OTHER_FIELDS) {
        let ranges = match found.checked_sub(FLASER_OTHER_FIELDS) {
            Some(ranges) => format!("{ranges} range fields"),
            None => "fewer fields than the pose and timestamps alone need".to_owned(),
        };
        return Err(format!(
            "field `num_readings`: {count}, but the line has {ranges} ({found} fields after FLASER, where {count} readings make {})",
            count.saturating_add(FLASER_OTHER_FIELDS)
        ));
    }
    let ranges = ranges(&mut tokens, count, FLASER_MAX_RANGE)?;
    let laser = pose(&mut tokens, "laser")?;
    let odometry = pose(&mut tokens, "odom")?;
    let stamp = parse_f64(tokens.next(), "ipc_timestamp")?;
    let increment = if count % 2 == 1 && count > 1 {
        std::f64::consts::PI / (count - 1) as f64
    } else {
        std::f64::consts::PI / count as f64
    };
    let scan = Scan {
        stamp,
        angle_min: -std::f64::consts::FRAC_PI_2,
        angle_increment: increment,
        time_increment: 0.0,
        range_min: 0.0,
        range_max: FLASER_MAX_RANGE,
        ranges,
        odometry: Some(odometry),
    };
    check_scan(&scan, &FLASER_FIELDS)?;
    Ok(RecordedScan {
        scan,
        reference_pose: Some(laser),
    })
}

fn parse_robotlaser1<'a>(
    mut tokens: impl Iterator<Item = &'a str>,
) -> Result<RecordedScan, String> {
    let _laser_type = parse_count(tokens.next(), "laser_type")?;
    let start_angle = parse_f64(tokens.next(), "start_angle")?;
    let _field_of_view = parse_f64(tokens.next(), "field_of_view")?;
    let resolution = parse_f64(tokens.next(), "angular_resolution")?;
    let max_range = parse_f64(tokens.next(), "maximum_range")?;
    let _accuracy = parse_f64(tokens.next(), "accuracy")?;
    let _remission_mode = parse_count(tokens.next(), "remission_mode")?;
    let count = readings(&mut tokens)?;
    if !start_angle.is_finite() || !resolution.is_finite() || max_range.is_nan() || max_range <= 0.0
    {
        return Err(format!(
            "start_angle {start_angle}, angular_resolution {resolution} and maximum_range {max_range} must be finite (range positive)"
        ));
    }
    let ranges = ranges(&mut tokens, count, max_range)?;
    let remissions = parse_count(tokens.next(), "num_remissions")?;
    for index in 0..remissions {
        parse_f64(tokens.next(), &format!("remission[{index}]"))?;
    }
    let laser = pose(&mut tokens, "laser_pose")?;
    let _robot = pose(&mut tokens, "robot_pose")?;
    for field in [
        "laser_tv",
        "laser_rv",
        "forward_safety_dist",
        "side_safety_dist",
        "turn_axis",
    ] {
        parse_f64(tokens.next(), field)?;
    }
    let stamp = parse_f64(tokens.next(), "timestamp")?;
    let trailing = tokens.count();
    if trailing != 2 {
        return Err(format!(
            "fields `num_readings` {count} and `num_remissions` {remissions} do not match the line: {trailing} fields follow `timestamp`, where `host logger_timestamp` are 2"
        ));
    }
    let scan = Scan {
        stamp,
        angle_min: start_angle,
        angle_increment: resolution,
        time_increment: 0.0,
        range_min: 0.0,
        range_max: max_range,
        ranges,
        odometry: Some(laser),
    };
    check_scan(&scan, &ROBOTLASER1_FIELDS)?;
    Ok(RecordedScan {
        scan,
        reference_pose: Some(laser),
    })
}
