//! Issue 21: the sensor statistics of real LMS logs and of the simulated LMS200, one
//! estimator for both (`urbanscan sensor-stats`), the default sensor against the real
//! logs, and `urbanscan calibrate-sensor`.

mod common;

use std::path::PathBuf;

use common::*;
use urbanscan::fidelity::calibrate::{self, CalibrateOptions};
use urbanscan::fidelity::{SensorStats, stats_of_file};

/// A real log of `detector/tests/data`.
fn log(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("detector/tests/data")
        .join(name)
}

fn intel() -> SensorStats {
    stats_of_file(&log("intel.jsonl.gz"), None).unwrap()
}

fn freiburg() -> SensorStats {
    stats_of_file(&log("freiburg-079-head.jsonl.gz"), None).unwrap()
}

/// The statistics of issue 21's table, by name.
fn table(s: &SensorStats) -> Vec<(&'static str, Option<f64>)> {
    vec![
        ("std at 60-80 deg over 0-30 deg", s.residuals.oblique_ratio),
        ("tail beyond 3 cm", s.residuals.tail_fraction),
        ("kurtosis", s.residuals.kurtosis),
        (
            "lag-1 autocorrelation",
            s.residuals.autocorrelation.first().copied().flatten(),
        ),
        ("2-beam dropout runs per 1-beam run", s.dropouts.pair_ratio),
        ("isolated returns per 1000 beams", s.isolated.per_1000_beams),
    ]
}

/// With the default sensor, on the built-in indoor floor (`scenarios/sensor-hall.ron`),
/// every statistic of issue 21's table lies within the spread of the Intel and Freiburg
/// 079 logs, give or take 25 % (from 0.75 × the smaller to 1.25 × the larger); the
/// dropout rate at 8–16 m over 1–2 m, which the table gives for Intel only, within 25 %
/// of Intel's.
#[test]
fn the_default_sensor_falls_within_the_spread_of_the_real_logs() {
    let (intel, freiburg) = (intel(), freiburg());
    let scene = urbanscan::defaults::load_sensor_scene(None).unwrap();
    assert_eq!(scene.sensor, sim::SensorConfig::default());
    let simulated = calibrate::simulated_stats(&scene, &scene.sensor, 60.0, 1).unwrap();
    let mut failures = Vec::new();
    for (((name, a), (_, b)), (_, s)) in table(&intel)
        .into_iter()
        .zip(table(&freiburg))
        .zip(table(&simulated))
    {
        let (a, b, s) = (a.unwrap(), b.unwrap(), s.unwrap());
        let (lo, hi) = (0.75 * a.min(b), 1.25 * a.max(b));
        println!(
            "{name}: simulated {s:.4}, Intel {a:.4}, Freiburg {b:.4}, allowed [{lo:.4}, {hi:.4}]"
        );
        if !(lo..=hi).contains(&s) {
            failures.push(name);
        }
    }
    let (a, s) = (
        intel.dropouts.far_over_near.unwrap(),
        simulated.dropouts.far_over_near.unwrap(),
    );
    println!("dropout rate 8-16 m over 1-2 m: simulated {s:.2}, Intel {a:.2}");
    if !(0.75 * a..=1.25 * a).contains(&s) {
        failures.push("dropout rate 8-16 m over 1-2 m");
    }
    assert!(
        failures.is_empty(),
        "out of the real logs' spread: {failures:?}"
    );
}

/// `calibrate-sensor` on Intel, then simulated: the residual std, the tail fraction,
/// the autocorrelation and the dropout pair ratio each within 15 % of Intel's own, with
/// the calibration's seed and with another.
#[test]
fn calibrating_on_intel_matches_intel_within_15_percent() {
    let intel = intel();
    let scene = urbanscan::defaults::load_sensor_scene(None).unwrap();
    let options = CalibrateOptions::default();
    let fit = calibrate::calibrate(&intel, &scene, &options).unwrap();
    assert_eq!(fit.sensor.resolution_deg, 1.0, "Intel scans at 1°");
    // Another seed, and five times as long: Intel's 33 in-surface dropout pairs and
    // singles are matched by a few hundred simulated ones, whose ratio has a sampling
    // error of its own.
    let fresh = calibrate::simulated_stats(&scene, &fit.sensor, 5.0 * options.duration, 2).unwrap();
    for simulated in [&fit.simulated, &fresh] {
        for row in calibrate::comparison(&intel, simulated) {
            if matches!(
                row.name,
                "residual std" | "tail fraction" | "lag-1 autocorrelation" | "dropout pair ratio"
            ) {
                let mismatch = row.mismatch().unwrap();
                println!("{}: {:+.1} %", row.name, 100.0 * mismatch);
                assert!(mismatch.abs() <= 0.15, "{row:?}");
            }
        }
    }
}

/// One estimator for both kinds of file: a simulated `scans.parquet` and the same scans
/// written as JSON lines by an independent reader (pyarrow) give the same statistics.
#[test]
fn a_simulated_parquet_and_its_scans_as_json_lines_give_the_same_statistics() {
    let d = scratch("sensor_stats_parquet");
    let out = d.join("sim");
    let o = run(&[
        "simulate",
        "scenarios/sensor-hall.ron",
        "--duration",
        "10",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let parquet = out.join("scans.parquet");
    let jsonl = d.join("scans.jsonl");
    let written = python_script("parquet_to_jsonl.py", &[&parquet, &jsonl]);
    assert_eq!(written.trim(), "375", "10 s at 37.5 Hz");
    let (a, b) = (d.join("a.json"), d.join("b.json"));
    for (input, json) in [(&parquet, &a), (&jsonl, &b)] {
        let o = run(&[
            "sensor-stats",
            input.to_str().unwrap(),
            "--out",
            json.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(text.contains("375 scans"), "{text}");
    }
    let read = |p: &PathBuf| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (a, b) = (read(&a), read(&b));
    assert_eq!(a, b);
    assert_eq!(a["scans"], 375);
    assert_eq!(a["beams"], 375 * 361);
    assert_eq!(a["quantum"], 0.01);
}

/// The MCAP bag of a dataset (ROS 2 LaserScan messages) gives the statistics of the same
/// scans in the dataset's Parquet shard.
#[test]
fn an_mcap_bag_gives_the_statistics_of_its_parquet_shard() {
    let d = scratch("sensor_stats_mcap");
    let out = d.join("ds");
    let o = run(&[
        "dataset",
        "--scenarios",
        "scenarios/sensor-hall.ron",
        "--format",
        "parquet,mcap",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bag = stats_of_file(&out.join("scan-00000.mcap"), None).unwrap();
    let shard = stats_of_file(&out.join("scans-00000-0000.parquet"), None).unwrap();
    assert_eq!(bag.scans, 4500, "120 s at 37.5 Hz");
    assert_eq!(bag, shard);
}

/// Several files: one JSON array, each object naming its file, and the two pictures.
#[test]
fn several_files_give_an_array_and_the_pictures() {
    let d = scratch("sensor_stats_several");
    let json = d.join("stats.json");
    let (a, b) = (log("intel.jsonl.gz"), log("aces.jsonl.gz"));
    let o = run(&[
        "sensor-stats",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--out",
        json.to_str().unwrap(),
        "--svg",
        d.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let files = value.as_array().unwrap();
    assert_eq!(files.len(), 2);
    assert_eq!(files[0]["file"], a.to_str().unwrap());
    assert_eq!(files[0]["scans"], 910);
    assert_eq!(files[1]["scans"], 440);
    for svg in ["residuals.svg", "autocorrelation.svg"] {
        let text = std::fs::read_to_string(d.join(svg)).unwrap();
        assert!(text.starts_with("<svg"), "{svg}");
        // One line per file.
        assert!(text.matches("<polyline").count() >= 2, "{svg}");
    }
}

/// Bad input: a missing file, a Parquet file that is not a `scans.parquet`, a recording
/// with no planar segments, a bad flag value: exit 2, the file named, nothing written.
#[test]
fn bad_input_exits_2_and_names_the_file() {
    let d = scratch("sensor_stats_bad");
    let json = d.join("out.json");
    let missing = d.join("missing.jsonl");
    let o = run(&[
        "sensor-stats",
        missing.to_str().unwrap(),
        "--out",
        json.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.jsonl"));
    assert!(!json.exists());

    // objects.parquet of a simulation: Parquet, but not scans.
    let out = d.join("sim");
    let o = run(&[
        "simulate",
        "scenarios/sensor-hall.ron",
        "--duration",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let objects = out.join("objects.parquet");
    let o = run(&["sensor-stats", objects.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("objects.parquet") && err.contains("no column \"angle_min\""),
        "{err}"
    );

    // A recording with no planar segment: every beam without a return.
    let empty = d.join("empty.jsonl");
    let line = format!(
        "{{\"stamp\": 0.0, \"angle_min\": -1.57, \"angle_increment\": 0.0174533, \"range_min\": 0.0, \"range_max\": 80.0, \"ranges\": [{}]}}\n",
        vec!["null"; 181].join(", ")
    );
    std::fs::write(&empty, line.repeat(3)).unwrap();
    let sensor = d.join("sensor.ron");
    let o = run(&[
        "calibrate-sensor",
        empty.to_str().unwrap(),
        "--out",
        sensor.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no planar segments"));
    assert!(!sensor.exists());

    let o = run(&[
        "calibrate-sensor",
        log("intel.jsonl.gz").to_str().unwrap(),
        "--out",
        sensor.to_str().unwrap(),
        "--duration",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--duration"));
    assert!(!sensor.exists());
}

/// `calibrate-sensor` writes a `sensor` block that a scenario takes as it is.
#[test]
fn the_calibrated_sensor_block_loads_in_a_scenario() {
    let d = scratch("calibrate_sensor_block");
    let sensor = d.join("sensor.ron");
    let o = run(&[
        "calibrate-sensor",
        log("intel.jsonl.gz").to_str().unwrap(),
        "--out",
        sensor.to_str().unwrap(),
        "--rounds",
        "2",
        "--duration",
        "5",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("lag-1 autocorrelation"), "{table}");
    let block = std::fs::read_to_string(&sensor).unwrap();
    let scenario = std::fs::read_to_string("scenarios/sensor-hall.ron")
        .unwrap()
        .replacen(
            "    ego: (",
            &format!("    sensor: {block},\n    ego: ("),
            1,
        );
    let file = d.join("calibrated.ron");
    std::fs::write(&file, scenario).unwrap();
    let loaded = sim::scenario::load_and_validate(&file).unwrap();
    assert_eq!(loaded.sensor.noise_model, sim::sensor::NoiseModel::Lms);
    assert_eq!(loaded.sensor.resolution_deg, 1.0);
    assert_eq!(loaded.sensor.range_mode, sim::sensor::RangeMode::Cm80);
    // Intel's own lag-1 autocorrelation, recorded, in the printed comparison.
    let intel = intel();
    let recorded = intel.residuals.autocorrelation[0].unwrap();
    assert!(table.contains(&format!("{recorded:.4}")), "{table}");
}
