//! Readers (CARMEN, JSON lines) on the Intel Research Lab log, malformed input, and the
//! detections writer.

use std::io::Write;

use detector::{Detector, DetectorConfig};
use urbanscan_io::detections::DetectionsWriter;
use urbanscan_io::{Format, ReadError, read_all, read_str};

// The Intel log is the detector's test data too (`detector/tests/data/`, one copy).
const JSONL: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../detector/tests/data/intel.jsonl.gz"
);
const CARMEN: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../detector/tests/data/intel-corrected.log.gz"
);

#[test]
fn both_intel_files_have_910_scans_of_180_beams_and_agree() {
    let jsonl = read_all(JSONL).unwrap();
    let carmen = read_all(CARMEN).unwrap();
    assert_eq!(jsonl.len(), 910);
    assert_eq!(carmen.len(), 910);
    for (a, b) in jsonl.iter().zip(&carmen) {
        assert_eq!(a.scan.ranges.len(), 180);
        assert_eq!(b.scan.ranges.len(), 180);
        assert_eq!(a.scan.ranges, b.scan.ranges);
        assert!((a.scan.stamp - b.scan.stamp).abs() < 1e-9);
        assert!((a.scan.angle_min - b.scan.angle_min).abs() < 1e-12);
        assert!((a.scan.angle_increment - b.scan.angle_increment).abs() < 1e-12);
        let (ra, rb) = (a.reference_pose.unwrap(), b.reference_pose.unwrap());
        assert!(
            (ra.x - rb.x).abs() < 1e-9
                && (ra.y - rb.y).abs() < 1e-9
                && (ra.theta - rb.theta).abs() < 1e-9
        );
        assert!(a.scan.odometry.is_some());
    }
    // The first scan: first range 1.09 m; "no return" is +inf (null / 81.83 in the files).
    let first = &jsonl[0].scan;
    assert_eq!(first.ranges[0], 1.09);
    assert_eq!(first.ranges[110], f32::INFINITY);
    assert!(first.returns().len() < 180);
    assert!((first.angle_increment - 1f64.to_radians()).abs() < 1e-12);
}

fn parse_error(result: Result<Vec<urbanscan_io::RecordedScan>, ReadError>) -> (usize, String) {
    match result {
        Err(ReadError::Parse { line, message, .. }) => (line, message),
        other => panic!("expected a parse error, got {other:?}"),
    }
}

#[test]
fn malformed_carmen_lines_are_rejected_naming_the_line_and_field() {
    let good = "FLASER 3 1.0 2.0 3.0 0 0 0 0 0 0 12.5 host 12.5";
    let text =
        format!("# comment\nPARAM x 1\n{good}\nFLASER 3 1.0 abc 3.0 0 0 0 0 0 0 12.5 host 12.5\n");
    let (line, message) = parse_error(read_str(&text, "test.log", None));
    assert_eq!(line, 4);
    assert!(
        message.contains("range[1]") && message.contains("abc"),
        "{message}"
    );
    let (line, message) = parse_error(read_str("FLASER 3 1.0 2.0\n", "test.log", None));
    assert_eq!(line, 1);
    assert!(
        message.contains("num_readings") && message.contains("3 fields after FLASER"),
        "{message}"
    );
    let scans = read_str(
        &format!("{good}\nODOM 0 0 0 0 0 0 1 h 1\n{good}\n"),
        "test.log",
        None,
    )
    .unwrap();
    assert_eq!(scans.len(), 2);
    assert_eq!(scans[0].scan.stamp, 12.5);
    // ROBOTLASER1 with two readings, the second beyond the maximum range.
    let robot = "ROBOTLASER1 0 -1.5708 3.1416 0.0175 80.0 0.01 0 2 1.5 80.0 0 1 2 0.5 1 2 0.5 0 0 0 0 0 33.0 host 33.0";
    let scans = read_str(robot, "r.log", Some(Format::Carmen)).unwrap();
    assert_eq!(scans[0].scan.ranges, vec![1.5, f32::INFINITY]);
    assert_eq!(scans[0].scan.stamp, 33.0);
}

#[test]
fn malformed_json_lines_are_rejected_naming_the_line() {
    let good = r#"{"stamp": 1.0, "angle_min": -1.5, "angle_increment": 0.01, "range_min": 0.0, "range_max": 80.0, "ranges": [1.0, null, 2.0], "odom": [1, 2, 0.5]}"#;
    let scans = read_str(&format!("{good}\n\n{good}\n"), "x.jsonl", None).unwrap();
    assert_eq!(scans.len(), 2);
    assert_eq!(scans[0].scan.ranges, vec![1.0, f32::INFINITY, 2.0]);
    assert_eq!(scans[0].scan.odometry.unwrap().theta, 0.5);
    assert!(scans[0].reference_pose.is_none());
    let (line, message) = parse_error(read_str(
        &format!("{good}\n{{\"stamp\": 2.0}}\n"),
        "x.jsonl",
        None,
    ));
    assert_eq!(line, 2);
    assert!(message.contains("angle_min"), "{message}");
    let bad_value = good.replace("[1.0, null, 2.0]", "[1.0, \"far\", 2.0]");
    let (line, _) = parse_error(read_str(
        &format!("{good}\n{good}\n{bad_value}\n"),
        "x.jsonl",
        None,
    ));
    assert_eq!(line, 3);
    let error = read_str(&bad_value, "x.jsonl", None).unwrap_err();
    assert!(error.to_string().starts_with("x.jsonl:1:"), "{error}");
}

/// A FLASER line of `n` readings (1 m each) with `count` as its `num_readings`.
fn flaser(count: usize, n: usize, stamp: &str) -> String {
    let ranges = vec!["1.0"; n].join(" ");
    format!("FLASER {count} {ranges} 0 0 0 0 0 0 {stamp} host {stamp}")
}

/// A JSON line with `beams` ranges of 1 m and the given fields.
fn json_scan(angle_increment: &str, range_min: f64, range_max: f64, beams: usize) -> String {
    format!(
        r#"{{"stamp": 1.0, "angle_min": -1.5, "angle_increment": {angle_increment}, "range_min": {range_min}, "range_max": {range_max}, "ranges": [{}]}}"#,
        vec!["1.0"; beams].join(", ")
    )
}

/// Regression: a FLASER count one short of its ranges shifted the pose into the stamp.
#[test]
fn a_flaser_count_that_does_not_match_its_fields_is_refused() {
    assert_eq!(
        read_str(&flaser(180, 180, "7.5"), "t.log", None).unwrap()[0]
            .scan
            .stamp,
        7.5
    );
    for count in [179, 181] {
        let text = format!(
            "{}\n{}\n",
            flaser(180, 180, "7.5"),
            flaser(count, 180, "8.5")
        );
        let error = read_str(&text, "t.log", None).unwrap_err().to_string();
        assert!(error.starts_with("t.log:2: "), "{error}");
        assert!(
            error.contains(&format!("`num_readings`: {count}"))
                && error.contains("180 range fields"),
            "{error}"
        );
    }
    // ROBOTLASER1: nothing may follow `timestamp host logger_timestamp`.
    let robot = "ROBOTLASER1 0 -1.5708 3.1416 0.0175 80.0 0.01 0 2 1.5 80.0 0 1 2 0.5 1 2 0.5 0 0 0 0 0 33.0 host 33.0";
    assert!(read_str(robot, "r.log", Some(Format::Carmen)).is_ok());
    let (_, message) = parse_error(read_str(
        &format!("{robot} 34.0"),
        "r.log",
        Some(Format::Carmen),
    ));
    assert!(
        message.contains("`num_readings` 2") && message.contains("3 fields follow"),
        "{message}"
    );
}

/// Regression: CARMEN stamps of `inf` or `nan` gave scans without a stamp; JSON lines
/// refused them already.
#[test]
fn a_carmen_stamp_that_is_not_finite_is_refused() {
    for stamp in ["inf", "nan", "-inf"] {
        let (line, message) = parse_error(read_str(&flaser(3, 3, stamp), "t.log", None));
        assert_eq!(line, 1);
        assert!(
            message.contains("ipc_timestamp") && message.contains("not finite"),
            "{message}"
        );
        let robot = format!(
            "ROBOTLASER1 0 -1.5708 3.1416 0.0175 80.0 0.01 0 2 1.5 80.0 0 1 2 0.5 1 2 0.5 0 0 0 0 0 {stamp} host 33.0"
        );
        let (_, message) = parse_error(read_str(&robot, "r.log", Some(Format::Carmen)));
        assert!(
            message.contains("`timestamp`") && message.contains("not finite"),
            "{message}"
        );
    }
}

/// Regression: `range_min` above `range_max` was read, and every return then discarded.
#[test]
fn range_min_above_range_max_is_refused() {
    assert!(read_str(&json_scan("0.01", 1.0, 1.0, 3), "x.jsonl", None).is_ok());
    let (line, message) = parse_error(read_str(&json_scan("0.01", 5.0, 1.0, 3), "x.jsonl", None));
    assert_eq!(line, 1);
    assert!(
        message.contains("range_min") && message.contains('5') && message.contains("range_max"),
        "{message}"
    );
}

/// Regression: a zero `angle_increment` (every beam on one bearing) was read.
#[test]
fn a_zero_angle_increment_is_refused() {
    for increment in ["0", "0.0", "-0.0"] {
        let (line, message) = parse_error(read_str(
            &json_scan(increment, 0.0, 80.0, 3),
            "x.jsonl",
            None,
        ));
        assert_eq!(line, 1);
        assert!(
            message.contains("angle_increment") && message.contains("not zero"),
            "{message}"
        );
    }
    // A clockwise scan (negative increment) is fine.
    assert!(read_str(&json_scan("-0.01", 0.0, 80.0, 3), "x.jsonl", None).is_ok());
    let robot = "ROBOTLASER1 0 -1.5708 3.1416 0 80.0 0.01 0 2 1.5 80.0 0 1 2 0.5 1 2 0.5 0 0 0 0 0 33.0 host 33.0";
    let (_, message) = parse_error(read_str(robot, "r.log", Some(Format::Carmen)));
    assert!(message.contains("angular_resolution"), "{message}");
}

/// Regression: a scan of 10⁶ beams at 1° (17,453 rad) was read, and the detector never
/// finished it. Scans may span a full turn and have up to `MAX_BEAMS` beams.
#[test]
fn scans_beyond_a_full_turn_or_the_beam_limit_are_refused() {
    use urbanscan_io::MAX_BEAMS;
    let degree = 1f64.to_radians().to_string();
    // 361 beams at 1°: exactly a full turn, both ends included.
    assert!(read_str(&json_scan(&degree, 0.0, 80.0, 361), "x.jsonl", None).is_ok());
    let (_, message) = parse_error(read_str(
        &json_scan(&degree, 0.0, 80.0, 400),
        "x.jsonl",
        None,
    ));
    assert!(
        message.contains("400 beams") && message.contains("full turn"),
        "{message}"
    );
    assert!(read_str(&json_scan("1e-5", 0.0, 80.0, MAX_BEAMS), "x.jsonl", None).is_ok());
    for beams in [MAX_BEAMS + 1, 1_000_000] {
        let (_, message) = parse_error(read_str(
            &json_scan(&degree, 0.0, 80.0, beams),
            "x.jsonl",
            None,
        ));
        assert!(
            message.contains(&format!("{beams} beams")) && message.contains("100000"),
            "{message}"
        );
    }
    let (_, message) = parse_error(read_str(
        &flaser(MAX_BEAMS + 1, MAX_BEAMS + 1, "1.0"),
        "t.log",
        None,
    ));
    assert!(
        message.contains("num_readings") && message.contains("100000"),
        "{message}"
    );
}

#[test]
fn plain_files_are_read_too_and_missing_files_are_io_errors() {
    let directory = std::env::temp_dir().join(format!("detector-io-{}", std::process::id()));
    std::fs::create_dir_all(&directory).unwrap();
    let path = directory.join("two.log");
    let mut file = std::fs::File::create(&path).unwrap();
    writeln!(
        file,
        "FLASER 2 1.0 2.0 0 0 0 0 0 0 1.0 h 1.0\nFLASER 2 1.0 2.0 0 0 0 0 0 0 2.0 h 2.0"
    )
    .unwrap();
    drop(file);
    assert_eq!(read_all(&path).unwrap().len(), 2);
    std::fs::remove_dir_all(&directory).unwrap();
    assert!(matches!(
        read_all(directory.join("missing.jsonl")),
        Err(ReadError::Io { .. })
    ));
}

#[test]
fn detections_lines_have_the_documented_keys() {
    let scans = read_all(JSONL).unwrap();
    let mut detector = Detector::new(DetectorConfig::default());
    let mut writer = DetectionsWriter::new(Vec::new());
    for recorded in scans.iter().take(10) {
        writer.write(&detector.process(&recorded.scan)).unwrap();
    }
    let text = String::from_utf8(writer.into_inner().unwrap()).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 10);
    assert!(lines[0].get("registration").is_none());
    assert_eq!(lines[0]["stamp"], scans[0].scan.stamp);
    for key in [
        "x",
        "y",
        "theta",
        "rmse",
        "iterations",
        "converged",
        "covariance",
        "degenerate",
        "degenerate_direction",
        "global_alignment",
    ] {
        assert!(lines[1]["registration"].get(key).is_some(), "{key}");
    }
    // The covariance: 3×3, symmetric, positive variances.
    let covariance = &lines[1]["registration"]["covariance"];
    for i in 0..3 {
        assert!(covariance[i][i].as_f64().unwrap() > 0.0, "{covariance}");
        for j in 0..3 {
            assert_eq!(covariance[i][j], covariance[j][i]);
        }
    }
    let clusters = lines[9]["clusters"].as_array().unwrap();
    assert!(!clusters.is_empty());
    for cluster in clusters {
        for key in [
            "x",
            "y",
            "cov",
            "points",
            "dynamic",
            "nis",
            "displacement",
            "p_occluded",
            "label",
        ] {
            assert!(cluster.get(key).is_some(), "{key}");
        }
        assert!(cluster["points"].as_u64().unwrap() >= 1);
        assert_eq!(cluster["cov"].as_array().unwrap().len(), 2);
    }
    assert!(clusters.iter().any(|c| c["nis"].is_f64()));
}
