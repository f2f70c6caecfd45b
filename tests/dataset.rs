//! `urbanscan dataset` (`urbanscan::dataset`): independent readers (pyarrow for every
//! Parquet shard, `mcap` + `mcap-ros2-support` for the bags, the example loader against the
//! dataset card), crash and resume, sharding, checksums and byte-for-byte determinism.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::*;
use urbanscan::dataset::{
    self, DatasetError, DatasetOption, DatasetOptions, DatasetSummary, Formats, Source, Split,
    build_dataset,
};

/// Three small generated cities, 5 s each, 64 frames per shard, both formats.
fn small(out: &Path) -> DatasetOptions {
    let mut o = DatasetOptions::new(
        Source::Generator {
            seeds: 0..3,
            blocks: (2, 2),
            traffic: scenegen::Traffic::Medium,
        },
        out,
    );
    o.frames_per_shard = 64;
    o.duration = Some(5.0);
    o.formats = Formats {
        parquet: true,
        mcap: true,
    };
    o
}

/// One small city (seed 7, 2x2 blocks, light traffic, 5 s) as an MCAP bag only.
fn one_city_bag(out: &Path) -> DatasetOptions {
    let mut options = small(out);
    options.source = Source::Generator {
        seeds: 7..8,
        blocks: (2, 2),
        traffic: scenegen::Traffic::Light,
    };
    options.formats = Formats {
        parquet: false,
        mcap: true,
    };
    options
}

fn build(options: &DatasetOptions) -> DatasetSummary {
    build_dataset(options, &|_, _| {}).expect("the dataset builds")
}

/// Every file of a directory (but `timing.json`) with its bytes.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n != "timing.json")
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap();
            (n, bytes)
        })
        .collect()
}

fn assert_same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let names_a: Vec<&String> = fa.keys().collect();
    let names_b: Vec<&String> = fb.keys().collect();
    assert_eq!(
        names_a,
        names_b,
        "{} and {} hold different files",
        a.display(),
        b.display()
    );
    for (name, bytes) in &fa {
        assert!(
            fb.get(name) == Some(bytes),
            "{name} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap()
}

fn scenario_manifest(dir: &Path, index: usize) -> dataset::ScenarioManifest {
    serde_json::from_slice(
        &std::fs::read(dir.join(dataset::scenario_manifest_name(index))).unwrap(),
    )
    .unwrap()
}

#[test]
fn pyarrow_reads_every_shard_and_the_loader_matches_the_card() {
    let d = scratch("dataset_pyarrow");
    let out = d.join("ds");
    let summary = build(&small(&out));
    assert_eq!(
        (summary.scenarios, summary.built, summary.skipped),
        (3, 3, 0)
    );
    assert!(summary.complete);
    let m = manifest(&out);
    assert_eq!(m["complete"], true);
    assert_eq!(m["scenarios"].as_array().unwrap().len(), 3);
    assert_eq!(m["licence"], "CC0-1.0 (synthetic data)");

    // pyarrow reads every shard; rows and frame ranges are those of the manifests.
    let read: serde_json::Value =
        serde_json::from_str(&python_script("read_dataset.py", &[&out])).unwrap();
    let mut listed = Vec::new();
    let mut total_frames = 0;
    for i in 0..3 {
        let s = scenario_manifest(&out, i);
        assert!(s.frames >= 187, "5 s at 37.5 Hz: {}", s.frames);
        assert_eq!(s.shards.len() as u64, s.frames.div_ceil(64));
        let mut rows = 0;
        for shard in &s.shards {
            let scans = &read["files"][&shard.scans.file];
            assert_eq!(scans["rows"].as_u64().unwrap(), shard.frames);
            assert_eq!(scans["rows"].as_u64().unwrap(), shard.scans.rows);
            assert_eq!(scans["first_frame"].as_u64().unwrap(), shard.first_frame);
            assert_eq!(
                scans["last_frame"].as_u64().unwrap(),
                shard.first_frame + shard.frames - 1
            );
            assert!(shard.frames <= 64);
            let objects = &read["files"][&shard.objects.file];
            assert_eq!(objects["rows"].as_u64().unwrap(), shard.objects.rows);
            rows += shard.objects.rows;
            // Same schemas as `urbanscan simulate`.
            let columns: Vec<String> = scans["columns"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_str().unwrap().to_owned())
                .collect();
            let expected: Vec<String> = urbanscan::output::parquet::scans_schema()
                .fields()
                .iter()
                .map(|f| f.name().clone())
                .collect();
            assert_eq!(columns, expected);
            listed.push(shard.scans.file.clone());
            listed.push(shard.objects.file.clone());
        }
        assert_eq!(rows, s.object_rows);
        total_frames += s.frames;
    }
    listed.sort();
    let on_disk: Vec<String> = read["parquet_on_disk"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_owned())
        .collect();
    assert_eq!(on_disk, listed, "no Parquet file beyond the manifests'");
    assert_eq!(m["frames"].as_u64().unwrap(), total_frames);

    // The example loader computes the card's statistics from the data alone.
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/load_dataset.py");
    let o = std::process::Command::new(python())
        .arg(&example)
        .arg(&out)
        .arg("--json")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let loaded: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(loaded["frames"].as_u64().unwrap(), total_frames);
    assert_eq!(loaded["stats"], m["stats"], "loader vs manifest statistics");
    let card = std::fs::read_to_string(out.join("README.md")).unwrap();
    let stats = &loaded["stats"];
    let mut moving_seen = false;
    for (id, name) in sim::truth::CLASS_MAP {
        let get = |k: &str| stats[k][name].as_u64().unwrap();
        let (rows, moving) = (get("object_rows"), get("moving_object_rows"));
        moving_seen |= moving > 0;
        let fraction = if rows > 0 {
            format!("{:.4}", moving as f64 / rows as f64)
        } else {
            "-".into()
        };
        let line = format!(
            "| {id} | {name} | {} | {} | {rows} | {moving} | {fraction} |",
            get("beams"),
            get("returns")
        );
        assert!(card.contains(&line), "the card lacks {line:?}:\n{card}");
    }
    assert!(moving_seen, "medium traffic moves");
    assert!(stats["returns"]["building"].as_u64().unwrap() > 0);
    assert!(card.contains("CC0-1.0 (synthetic data)"));
    assert!(
        !card.contains("## Made with"),
        "the command line writes that section, not the library"
    );
    assert!(card.contains("import polars as pl") && card.contains("import pyarrow.parquet"));
    // The human-readable form runs too.
    let o = std::process::Command::new(python())
        .arg(&example)
        .arg(&out)
        .args(["--split", "train"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn mcap_decoded_by_mcap_ros2_matches_the_parquet_rows() {
    let d = scratch("dataset_mcap");
    let out = d.join("ds");
    let mut options = small(&out);
    options.source = Source::Generator {
        seeds: 5..6,
        blocks: (2, 2),
        traffic: scenegen::Traffic::Heavy,
    };
    build(&options);
    let s = scenario_manifest(&out, 0);
    let mcap = out.join(dataset::mcap_name(0));
    let mut args: Vec<PathBuf> = vec![mcap.clone()];
    args.extend(s.shards.iter().map(|sh| out.join(&sh.scans.file)));
    let refs: Vec<&Path> = args.iter().map(PathBuf::as_path).collect();
    let r: serde_json::Value = serde_json::from_str(&python_script("read_mcap.py", &refs)).unwrap();
    assert_eq!(r["profile"], "ros2");
    assert_eq!(r["mismatches"], serde_json::json!([]), "{r}");
    assert_eq!(r["scans"].as_u64().unwrap(), s.frames);
    assert_eq!(r["parquet_rows"].as_u64().unwrap(), s.frames);
    assert_eq!(r["topics"]["/scan"].as_u64().unwrap(), s.frames);
    assert_eq!(r["topics"]["/tf"].as_u64().unwrap(), s.frames);
    assert_eq!(r["topics"]["/tf_static"].as_u64().unwrap(), 1);
    assert_eq!(
        r["topics"]["/ground_truth/objects"].as_u64().unwrap(),
        s.frames
    );
    assert_eq!(
        r["schemas"]["/scan"],
        serde_json::json!(["sensor_msgs/msg/LaserScan", "ros2msg", "cdr"])
    );
    assert_eq!(
        r["schemas"]["/ground_truth/objects"][0],
        "urbanscan_msgs/msg/ObjectArray"
    );
    assert_eq!(r["tf_static"]["parent"], "base_link");
    assert_eq!(r["tf_static"]["child"], "laser");
    assert_eq!(
        r["tf_static"]["x"].as_f64().unwrap(),
        1.5,
        "the default mount"
    );
    let objects: u64 = r["object_counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(objects, s.object_rows);
    assert!(r["first_object"]["class_name"].is_string());
    assert_eq!(s.mcap_topics["/scan"], s.frames);
}

#[test]
fn the_detector_reads_the_mcap_scans_and_names_missing_topics() {
    let d = scratch("dataset_detector_mcap");
    let out = d.join("ds");
    let options = one_city_bag(&out);
    build(&options);
    let path = out.join(dataset::mcap_name(0));
    let scans: Vec<urbanscan_io::RecordedScan> = urbanscan_io::open_recording(&path, None)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    // The same scenario simulated in-process.
    let city = scenegen::generate::generate(&scenegen::generate::CityOptions {
        seed: 7,
        blocks: (2, 2),
        traffic: scenegen::Traffic::Light,
    })
    .unwrap();
    let frames: Vec<sim::Frame> = sim::Simulator::new(
        &city,
        &sim::SimOptions {
            seed: None,
            duration: Some(5.0),
        },
    )
    .unwrap()
    .collect();
    assert_eq!(scans.len(), frames.len());
    for (r, f) in scans.iter().zip(&frames) {
        assert!((r.scan.stamp - f.scan.stamp).abs() < 1e-9);
        assert_eq!(r.scan.ranges, f.scan.ranges);
        assert_eq!(r.scan.time_increment, f64::from(f.scan.time_increment));
        assert_eq!(r.scan.angle_min, f64::from(f.scan.angle_min));
        // Odometry from /tf (map → base_link) and /tf_static (base_link → laser): the
        // sensor's true pose at the first beam.
        let odometry = r.scan.odometry.expect("odometry from /tf");
        let truth = f.truth.world_from_sensor_first;
        assert!(
            (odometry.x - truth.x).abs() < 1e-9
                && (odometry.y - truth.y).abs() < 1e-9
                && detector::scan::wrap_angle(odometry.theta - truth.yaw).abs() < 1e-9,
            "{odometry:?} vs {truth:?}"
        );
    }
    assert!(
        scenario_manifest(&out, 0).shards.is_empty(),
        "no Parquet asked for"
    );

    let e = urbanscan_io::open_mcap(&path, "/points")
        .err()
        .expect("no such topic")
        .to_string();
    for t in [
        "/points",
        "/scan",
        "/tf",
        "/tf_static",
        "/ground_truth/objects",
    ] {
        assert!(e.contains(t), "{e}");
    }
    let e = urbanscan_io::open_mcap(&path, "/tf")
        .unwrap()
        .next()
        .unwrap()
        .unwrap_err()
        .to_string();
    assert!(e.contains("tf2_msgs/msg/TFMessage"), "{e}");
}

#[test]
fn resume_after_a_crash_gives_the_files_of_an_uninterrupted_run() {
    let d = scratch("dataset_resume");
    let reference = d.join("a").join("ds");
    let out = d.join("b").join("ds");
    build(&small(&reference));
    build(&small(&out));

    // A crash in the middle of scenario 1: its manifest not yet written, a shard renamed
    // into place but truncated (as if a later run's rename never happened), a temporary
    // left half-written. And a top-level temporary of a killed run; no manifest.json.
    std::fs::remove_file(out.join(dataset::scenario_manifest_name(1))).unwrap();
    let shard = out.join(dataset::scans_name(1, 1));
    let bytes = std::fs::read(&shard).unwrap();
    std::fs::write(&shard, &bytes[..bytes.len() / 2]).unwrap();
    std::fs::write(
        out.join(format!("{}.partial", dataset::objects_name(1, 2))),
        b"PAR1",
    )
    .unwrap();
    std::fs::write(
        out.join(format!("{}.partial", dataset::mcap_name(1))),
        b"\x89MCAP",
    )
    .unwrap();
    std::fs::write(out.join("manifest.json.4242.partial"), b"{").unwrap();
    std::fs::remove_file(out.join("manifest.json")).unwrap();
    std::fs::remove_file(out.join("README.md")).unwrap();

    let summary = build(&small(&out));
    assert_eq!((summary.built, summary.skipped), (1, 2), "{summary:?}");
    assert!(summary.complete);
    assert_same_files(&reference, &out);
}

#[test]
fn a_corrupted_shard_is_detected_and_regenerated() {
    let d = scratch("dataset_checksum");
    let out = d.join("ds");
    let options = small(&out);
    build(&options);
    let name = dataset::objects_name(2, 0);
    let original = std::fs::read(out.join(&name)).unwrap();
    let mut corrupted = original.clone();
    let middle = corrupted.len() / 2;
    corrupted[middle] ^= 0x40;
    std::fs::write(out.join(&name), &corrupted).unwrap();
    // A missing file is caught the same way.
    std::fs::remove_file(out.join(dataset::mcap_name(0))).unwrap();

    let summary = build(&options);
    assert_eq!((summary.built, summary.skipped), (2, 1), "{summary:?}");
    assert_eq!(std::fs::read(out.join(&name)).unwrap(), original);
    assert!(out.join(dataset::mcap_name(0)).exists());
    // A rerun with nothing to do keeps everything.
    let summary = build(&options);
    assert_eq!((summary.built, summary.skipped), (0, 3));
}

#[test]
fn shard_jobs_into_one_directory_give_the_unsharded_dataset() {
    let d = scratch("dataset_shards");
    let whole = d.join("whole").join("ds");
    let sharded = d.join("sharded").join("ds");
    let mut options = small(&whole);
    options.source = Source::Generator {
        seeds: 10..15,
        blocks: (2, 2),
        traffic: scenegen::Traffic::Light,
    };
    options.duration = Some(2.0);
    options.frames_per_shard = 40;
    build(&options);

    let mut job = options.clone();
    job.out = sharded.clone();
    job.shard = Some((1, 2));
    let first = build(&job);
    assert_eq!((first.assigned, first.built), (2, 2), "indices 1 and 3");
    assert!(!first.complete);
    let m = manifest(&sharded);
    assert_eq!(m["complete"], false);
    assert_eq!(m["missing"], serde_json::json!([0, 2, 4]));
    let card = std::fs::read_to_string(sharded.join("README.md")).unwrap();
    assert!(card.contains("**Incomplete**: 2 of 5 scenarios"), "{card}");

    job.shard = Some((0, 2));
    let second = build(&job);
    assert_eq!((second.assigned, second.built), (3, 3));
    assert!(second.complete);
    assert_same_files(&whole, &sharded);

    // Splits are per scenario: every scenario is in exactly one, as its manifest says.
    let m = manifest(&whole);
    let mut in_splits = 0;
    for split in ["train", "val", "test"] {
        in_splits += m["splits"][split]["scenarios"].as_u64().unwrap();
    }
    assert_eq!(in_splits, 5);
}

#[test]
fn same_options_give_byte_identical_files_whatever_the_thread_count() {
    let d = scratch("dataset_determinism");
    let one = d.join("one").join("ds");
    let two = d.join("two").join("ds");
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    pool(1).install(|| build(&small(&one)));
    pool(3).install(|| build(&small(&two)));
    assert_same_files(&one, &two);
    let timing: serde_json::Value =
        serde_json::from_slice(&std::fs::read(one.join("timing.json")).unwrap()).unwrap();
    assert!(timing["wall_s"].as_f64().unwrap() > 0.0);
    let card = std::fs::read_to_string(one.join("README.md")).unwrap();
    assert!(!card.contains("wall"), "no timings: {card}");
}

#[test]
fn scenario_files_are_split_by_name_and_seed() {
    let d = scratch("dataset_files");
    let out = d.join("ds");
    let street = data("small-street.ron");
    let mut options = DatasetOptions::new(Source::Scenarios(vec![street.clone(), street]), &out);
    options.split = Split {
        train: 0.5,
        val: 0.5,
        test: 0.0,
    };
    let summary = build(&options);
    assert_eq!(summary.scenarios, 2);
    let (a, b) = (scenario_manifest(&out, 0), scenario_manifest(&out, 1));
    assert_eq!(
        a.split, b.split,
        "the same scenario and seed: the same split"
    );
    assert_eq!(a.stats, b.stats);
    assert_eq!(a.shards[0].scans.sha256, b.shards[0].scans.sha256);
    assert_ne!(a.split, dataset::SplitName::Test);
    let m = manifest(&out);
    assert_eq!(
        m["source"]["scenarios"]["files"].as_array().unwrap().len(),
        2
    );
}

#[test]
fn bad_options_and_foreign_directories_are_refused() {
    let d = scratch("dataset_refused");
    let mut options = small(&d.join("ds"));
    options.split = Split {
        train: 0.5,
        val: 0.1,
        test: 0.1,
    };
    let e = build_dataset(&options, &|_, _| {}).unwrap_err();
    assert!(
        matches!(
            e,
            DatasetError::Invalid {
                option: DatasetOption::Split,
                ..
            }
        ),
        "{e}"
    );
    assert!(!d.join("ds").exists());

    let foreign = d.join("mine");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.tex"), "x").unwrap();
    let e = build_dataset(&small(&foreign), &|_, _| {}).unwrap_err();
    assert!(matches!(e, DatasetError::NotADataset { .. }), "{e}");

    let bad = d.join("bad.ron");
    std::fs::write(&bad, "Scenario(").unwrap();
    let e = build_dataset(
        &DatasetOptions::new(Source::Scenarios(vec![bad]), d.join("ds2")),
        &|_, _| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("bad.ron"), "{e}");
}

/// Not a test on its own: the child process of the next test (it builds only when
/// `URBANSCAN_TEST_DATASET_CHILD` names a directory).
#[test]
fn child_process_build() {
    if let Ok(out) = std::env::var("URBANSCAN_TEST_DATASET_CHILD") {
        build(&small(Path::new(&out)));
    }
}

#[test]
fn a_build_killed_after_any_file_resumes_to_the_files_of_an_uninterrupted_run() {
    let d = scratch("dataset_abort");
    let reference = d.join("ref").join("ds");
    build(&small(&reference));
    // 3 scenarios × (3 shards × 2 + bag + manifest) = 24 files, then README.md (25),
    // manifest.json (26), timing.json (27).
    for after in [1usize, 2, 7, 8, 13, 24, 25, 26] {
        let out = d.join(format!("killed-{after}")).join("ds");
        let o = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "child_process_build", "--test-threads=1"])
            .env("URBANSCAN_TEST_DATASET_CHILD", &out)
            .env(dataset::ABORT_AFTER_FILES_ENV, after.to_string())
            .output()
            .unwrap();
        assert!(!o.status.success(), "the child aborts after {after} files");
        let renamed = std::fs::read_dir(&out)
            .unwrap()
            .filter(|e| {
                !e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .ends_with(".partial")
            })
            .count();
        // Another thread may rename one more file before the abort lands.
        assert!(
            (after..after + 3).contains(&renamed),
            "{renamed} files in place when killed after {after}"
        );
        build(&small(&out));
        assert_same_files(&reference, &out);
    }
}

/// The same through the command line.
#[test]
fn a_killed_cli_run_resumes_to_the_files_of_an_uninterrupted_run() {
    let d = scratch("dataset_kill");
    let reference = d.join("ref").join("ds");
    let args = |out: &Path| -> Vec<String> {
        [
            "dataset",
            "--generator",
            "city",
            "--seeds",
            "0..3",
            "--blocks",
            "2x2",
            "--traffic",
            "medium",
            "--out",
            out.to_str().unwrap(),
            "--frames-per-shard",
            "64",
            "--format",
            "parquet,mcap",
            "--split",
            "train=0.8,val=0.1,test=0.1",
            "--duration",
            "5",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let o = urbanscan().args(args(&reference)).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let card = std::fs::read_to_string(reference.join("README.md")).unwrap();
    assert!(
        card.contains(
            "## Made with\n\n```sh\nurbanscan dataset --generator city --seeds 0..3 --blocks 2x2 \
             --traffic medium --out ds --frames-per-shard 64 --format parquet,mcap \
             --split train=0.8,val=0.1,test=0.1 --duration 5\n```\n"
        ),
        "{card}"
    );
    // Through the library, the same files but the card's "Made with" section.
    let library = d.join("lib").join("ds");
    build(&small(&library));
    let without = |dir: &Path| {
        let mut f = files(dir);
        f.remove("README.md");
        f
    };
    assert!(
        without(&reference) == without(&library),
        "the library and the command line make the same files"
    );
    for (k, after) in [3usize, 20, 25].into_iter().enumerate() {
        let out = d.join(format!("killed-{k}")).join("ds");
        let o = urbanscan()
            .args(args(&out))
            .env(dataset::ABORT_AFTER_FILES_ENV, after.to_string())
            .output()
            .unwrap();
        assert!(
            !o.status.success(),
            "the run aborts after {after} files: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let o = urbanscan().args(args(&out)).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_same_files(&reference, &out);
    }
}

/// `urbanscan detect` reads a bag of the dataset: one detection line per scan, on the
/// default topic and on `--topic /scan`; a topic the bag lacks, or a topic for a text log,
/// exits 2 and leaves no output directory.
#[test]
fn detect_reads_an_mcap_bag_from_the_command_line() {
    let d = scratch("dataset_detect_cli");
    let out = d.join("ds");
    let options = one_city_bag(&out);
    let summary = build(&options);
    let bag = out.join(dataset::mcap_name(0));
    for (k, topic) in [None, Some("/scan")].into_iter().enumerate() {
        let detections = d.join(format!("det-{k}"));
        let mut args = vec![
            "detect".to_owned(),
            "--input".to_owned(),
            bag.display().to_string(),
            "--out".to_owned(),
            detections.display().to_string(),
        ];
        if let Some(t) = topic {
            args.extend(["--topic".to_owned(), t.to_owned()]);
        }
        let o = urbanscan().args(&args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(detections.join("detections.jsonl")).unwrap();
        assert_eq!(text.lines().count() as u64, summary.frames, "{topic:?}");
    }
    let missing = d.join("det-missing");
    let o = urbanscan()
        .args(["detect", "--input"])
        .arg(&bag)
        .arg("--out")
        .arg(&missing)
        .args(["--topic", "/points"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("/points") && stderr.contains("/scan"),
        "{stderr}"
    );
    assert!(!missing.exists());

    let log = d.join("log.jsonl");
    std::fs::write(&log, "").unwrap();
    let o = urbanscan()
        .args(["detect", "--input"])
        .arg(&log)
        .arg("--out")
        .arg(&missing)
        .args(["--topic", "/scan"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!missing.exists());
}

/// Runs `urbanscan detect --input INPUT --out OUT`.
fn detect(input: &Path, out: &Path) -> std::process::Output {
    urbanscan()
        .args(["detect", "--input"])
        .arg(input)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// Regression: `detect` on a recording without scans exited 0 with an empty
/// detections.jsonl. Now: exit 2, "no scans in FILE", no output directory.
#[test]
fn detect_refuses_a_recording_without_scans_and_writes_nothing() {
    let d = scratch("detect_empty");
    for (name, text) in [
        ("empty.jsonl", ""),
        ("blank.jsonl", "\n\n"),
        (
            "comments.log",
            "# no scans\nPARAM x 1\nODOM 0 0 0 0 0 0 1 h 1\n",
        ),
    ] {
        let log = d.join(name);
        std::fs::write(&log, text).unwrap();
        let out = d.join(format!("out-{name}"));
        let o = detect(&log, &out);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {stderr}");
        assert!(
            stderr.contains(&format!("no scans in {}", log.display())),
            "{stderr}"
        );
        assert!(!out.exists(), "{name}");
    }
}

/// Regression: a JSON-lines scan of 10⁶ beams at 1° (a 17,453 rad span) was accepted and
/// `detect` never finished. Now refused at once, naming the file, line and limit.
#[test]
fn detect_refuses_a_scan_of_a_million_beams() {
    let d = scratch("detect_huge_scan");
    let beams = |n: usize| vec!["1.0"; n].join(",");
    let line = |n: usize| {
        format!(
            r#"{{"stamp": 1.0, "angle_min": 0.0, "angle_increment": 0.017453292519943295, "range_min": 0.0, "range_max": 80.0, "ranges": [{}]}}"#,
            beams(n)
        )
    };
    let log = d.join("huge.jsonl");
    std::fs::write(&log, format!("{}\n{}\n", line(180), line(1_000_000))).unwrap();
    let out = d.join("out");
    let o = detect(&log, &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&format!("{}:2:", log.display()))
            && stderr.contains("1000000 beams")
            && stderr.contains("100000"),
        "{stderr}"
    );
    assert!(!out.exists());
}

/// Regression: `detect` on an MCAP file with a corrupt chunk CRC exited 0. A byte of a
/// range flipped inside an uncompressed chunk: exit 2 naming the file and the bad CRC,
/// no output directory.
#[test]
fn detect_refuses_a_bag_with_a_bad_chunk_crc() {
    use urbanscan_io::ros2::{LASER_SCAN_TYPE, LaserScanMsg, Time, laser_scan_schema};
    let d = scratch("detect_bad_crc");
    let msg = |i: u32| LaserScanMsg {
        stamp: Time {
            sec: 1,
            nanosec: i * 1_000_000,
        },
        frame_id: "laser".into(),
        angle_min: -1.0,
        angle_max: 1.0,
        angle_increment: 0.5,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.1,
        range_max: 30.0,
        ranges: vec![1.0, 2.0, 3.0 + i as f32, 4.0, 5.0],
        intensities: vec![],
    };
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(None)
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let schema = w
        .add_schema(LASER_SCAN_TYPE, "ros2msg", laser_scan_schema().as_bytes())
        .unwrap();
    let channel = w
        .add_channel(schema, "/scan", "cdr", &BTreeMap::new())
        .unwrap();
    for i in 0..3u32 {
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: i,
            log_time: u64::from(i),
            publish_time: u64::from(i),
        };
        w.write_to_known_channel(&header, &msg(i).encode()).unwrap();
    }
    w.finish().unwrap();
    let mut bytes = w.into_inner().into_inner();
    let good = d.join("good.mcap");
    std::fs::write(&good, &bytes).unwrap();
    let o = detect(&good, &d.join("out-good"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let encoded = msg(1).encode();
    let at = bytes
        .windows(encoded.len())
        .position(|w| w == encoded.as_slice())
        .expect("the message is stored uncompressed");
    // The top byte of message 1's ranges[2] (before ranges[3..5] and the empty intensities):
    // 4.0 becomes 16.0, and the file still decodes.
    bytes[at + encoded.len() - 4 - 8 - 1] ^= 0x01;
    let bad = d.join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let out = d.join("out-bad");
    let o = detect(&bad, &out);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&bad.display().to_string()) && stderr.contains("Chunk CRC failed"),
        "{stderr}"
    );
    assert!(!out.exists());
}

/// Bags urbanscan did not write: `mcap-ros2-support` writes LaserScan messages (the
/// definition as ROS 2 ships it) on `/front/scan`, interleaved with `std_msgs/String` on
/// `/chatter` and transforms on `/tf` and `/tf_static`, zstd-compressed and uncompressed
/// (`tests/python/write_mcap.py`). The reader gives back every scan with its values bit for
/// bit — NaN, +inf and −inf ranges included — and the sensor's odometry from the transforms
/// (none before the first `/tf`), and without a topic names the topics the bag has;
/// `urbanscan detect --prior odometry` runs on it.
#[test]
fn bags_written_by_mcap_ros2_are_read_back_exactly() {
    let d = scratch("dataset_foreign_bags");
    for compression in ["zstd", "none"] {
        let bag = d.join(format!("{compression}.mcap"));
        let written: serde_json::Value = serde_json::from_str(&python_script(
            "write_mcap.py",
            &[&bag, Path::new(compression)],
        ))
        .unwrap();
        let topic = written["topic"].as_str().unwrap();
        let expected = written["scans"].as_array().unwrap();
        let scans: Vec<urbanscan_io::RecordedScan> =
            urbanscan_io::open_recording(&bag, Some(topic))
                .unwrap()
                .collect::<Result<_, _>>()
                .unwrap();
        assert_eq!(scans.len(), expected.len(), "{compression}");
        for (i, (got, want)) in scans.iter().zip(expected).enumerate() {
            let s = &got.scan;
            let stamp = want["stamp_sec"].as_f64().unwrap()
                + want["stamp_nanosec"].as_f64().unwrap() * 1e-9;
            assert!(
                (s.stamp - stamp).abs() < 1e-6,
                "{compression} {i}: {}",
                s.stamp
            );
            for (name, value) in [
                ("angle_min", s.angle_min),
                ("angle_increment", s.angle_increment),
                ("time_increment", s.time_increment),
                ("range_min", s.range_min),
                ("range_max", s.range_max),
            ] {
                assert_eq!(
                    value,
                    want[name].as_f64().unwrap(),
                    "{compression} {i} {name}"
                );
            }
            let ranges = want["ranges"].as_array().unwrap();
            assert_eq!(s.ranges.len(), ranges.len());
            for (k, (r, w)) in s.ranges.iter().zip(ranges).enumerate() {
                let ok = match w.as_str() {
                    Some("nan") => r.is_nan(),
                    Some("inf") => *r == f32::INFINITY,
                    Some("-inf") => *r == f32::NEG_INFINITY,
                    _ => f64::from(*r) == w.as_f64().unwrap(),
                };
                assert!(ok, "{compression} scan {i} beam {k}: {r} vs {w}");
            }
            assert!(got.reference_pose.is_none());
            match (s.odometry, want["odometry"].as_array()) {
                (None, None) => {}
                (Some(o), Some(w)) => {
                    let w: Vec<f64> = w.iter().map(|v| v.as_f64().unwrap()).collect();
                    assert!(
                        (o.x - w[0]).abs() < 1e-12
                            && (o.y - w[1]).abs() < 1e-12
                            && (o.theta - w[2]).abs() < 1e-12,
                        "{compression} scan {i}: odometry {o:?} vs {w:?}"
                    );
                }
                (o, w) => panic!("{compression} scan {i}: odometry {o:?} vs {w:?}"),
            }
        }
        let e = urbanscan_io::open_recording(&bag, None)
            .err()
            .expect("the bag has no /scan")
            .to_string();
        assert!(
            e.contains("/front/scan") && e.contains("/chatter") && e.contains("/tf"),
            "{e}"
        );
    }
    let out = d.join("detections");
    let o = urbanscan()
        .args(["detect", "--input"])
        .arg(d.join("zstd.mcap"))
        .arg("--out")
        .arg(&out)
        .args(["--topic", "/front/scan", "--prior", "odometry"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines = std::fs::read_to_string(out.join("detections.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 6);
}

/// `--set` reaches the scenario files' parameters: recorded in the spec and
/// `manifest.json` (the card's command: `src/cli/dataset.rs`); a rerun with the same values keeps the scenario, other values
/// rebuild it with other scans; an undeclared parameter and `--set` with the generator are
/// refused before anything is written.
#[test]
fn scenario_parameters_are_set_recorded_and_decide_the_files() {
    let d = scratch("dataset_params");
    let out = d.join("ds");
    let template = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/speed-sweep.ron");
    let options = |speed: f64| {
        let mut o = DatasetOptions::new(Source::Scenarios(vec![template.clone()]), &out);
        o.duration = Some(2.0);
        o.params = BTreeMap::from([("ego.speed".to_owned(), speed)]);
        o
    };
    let first = build(&options(5.0));
    assert_eq!((first.built, first.skipped), (1, 0));
    let m = scenario_manifest(&out, 0);
    assert_eq!(m.spec.params.get("ego.speed"), Some(&5.0));
    let scans_at_5 = std::fs::read(out.join(dataset::scans_name(0, 0))).unwrap();
    assert_eq!(manifest(&out)["params"]["ego.speed"], 5.0);

    let again = build(&options(5.0));
    assert_eq!((again.built, again.skipped), (0, 1), "same values: kept");
    let faster = build(&options(10.0));
    assert_eq!(
        (faster.built, faster.skipped),
        (1, 0),
        "other values: rebuilt"
    );
    let scans_at_10 = std::fs::read(out.join(dataset::scans_name(0, 0))).unwrap();
    assert_ne!(
        scans_at_5, scans_at_10,
        "the ego drives faster: other scans"
    );
    assert_eq!(
        scenario_manifest(&out, 0).spec.params.get("ego.speed"),
        Some(&10.0)
    );

    let fresh = d.join("refused");
    let mut unknown = options(5.0);
    unknown.out = fresh.clone();
    unknown.params = BTreeMap::from([("ego.sped".to_owned(), 5.0)]);
    let e = build_dataset(&unknown, &|_, _| {}).unwrap_err().to_string();
    assert!(e.contains("ego.sped") && e.contains("ego.speed"), "{e}");
    let mut generated = small(&fresh);
    generated.params = BTreeMap::from([("ego.speed".to_owned(), 5.0)]);
    let e = build_dataset(&generated, &|_, _| {}).unwrap_err();
    assert!(
        matches!(
            &e,
            DatasetError::Invalid {
                option: DatasetOption::Params,
                ..
            }
        ),
        "{e}"
    );
    assert!(!fresh.exists(), "nothing written, not even the directory");
}
