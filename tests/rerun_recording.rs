//! The rerun recordings of `urbanscan run` and `urbanscan detect`, checked with rerun's
//! own tooling: the `rerun` CLI of `rerun-sdk==0.36.3` (`rrd verify`, `rrd print -v`)
//! and its Python reader (`tests/python/read_rrd.py`). Run `bash scripts/test.sh` once to
//! install them; these tests fail without them.

mod common;

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::Path;

use serde_json::Value;

/// `rerun rrd verify` must say so in words: it exits 0 on files that are not recordings.
fn assert_verified(rrd: &Path) {
    let (ok, text) =
        common::rerun_cli_run(&[OsStr::new("rrd"), OsStr::new("verify"), rrd.as_os_str()]);
    assert!(ok, "rerun rrd verify failed:\n{text}");
    assert!(
        text.contains("1 file verified without error."),
        "rerun rrd verify did not verify {}:\n{text}",
        rrd.display()
    );
}

/// Rows per entity path from `rerun rrd print -v` (summed over chunks).
fn printed_rows(rrd: &Path) -> BTreeMap<String, u64> {
    let (ok, text) = common::rerun_cli_run(&[
        OsStr::new("rrd"),
        OsStr::new("print"),
        OsStr::new("-v"),
        rrd.as_os_str(),
    ]);
    assert!(ok, "rerun rrd print failed:\n{text}");
    let mut rows = BTreeMap::new();
    for line in text.lines().filter(|l| l.starts_with("Chunk(")) {
        // Chunk(chunk_…) with N rows (S) - /entity/path - data columns: [...]
        let n: u64 = line
            .split(" with ")
            .nth(1)
            .and_then(|rest| rest.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("unexpected line: {line}"));
        let path = line
            .split(" - ")
            .nth(1)
            .unwrap_or_else(|| panic!("unexpected line: {line}"))
            .trim()
            .to_string();
        *rows.entry(path).or_default() += n;
    }
    assert!(
        !rows.is_empty(),
        "rerun rrd print showed no chunks:\n{text}"
    );
    rows
}

/// The Python reader's summary of a recording.
fn summary(rrd: &Path) -> Value {
    let text = common::python_script("read_rrd.py", &[rrd]);
    serde_json::from_str(&text).expect("read_rrd.py prints JSON")
}

fn instances(s: &Value, entity: &str, component: &str) -> u64 {
    s[entity]["instances"][component].as_u64().unwrap_or(0)
}

fn label_count(s: &Value, entity: &str, label: &str) -> u64 {
    s[entity]["labels"][label].as_u64().unwrap_or(0)
}

fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap()
}

#[test]
fn a_run_records_the_whole_loop_in_run_rrd() {
    let scratch = common::scratch("rerun-run");
    let out = scratch.join("out");
    let scenario = common::data("small-street.ron");
    let o = common::run(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "run failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rrd = out.join("run.rrd");
    assert!(rrd.is_file(), "no run.rrd in {}", out.display());
    assert!(String::from_utf8_lossy(&o.stdout).contains("run.rrd"));
    let rep = report(&out);
    let frames = rep["frames"].as_u64().unwrap();
    assert!(frames > 10, "a 1 s run has tens of scans, got {frames}");

    assert_verified(&rrd);

    // The CLI's view: one row per scan on every per-scan layer, in both spaces.
    let rows = printed_rows(&rrd);
    let per_scan = [
        "scan/returns",
        "fov",
        "ego/outline",
        "truth/boxes",
        "truth/velocity",
        "detector/clusters",
        "detector/previous",
        "detector/associations",
        "detector/dynamic",
        "detector/occluded",
        "tracks/velocity",
        "tracks/covariance",
        "score/outcomes",
    ];
    for layer in per_scan {
        assert_eq!(
            rows.get(&format!("/world/{layer}")),
            Some(&frames),
            "/world/{layer} in {rows:?}"
        );
        if layer != "fov" && layer != "ego/outline" {
            assert_eq!(
                rows.get(&format!("/sensor/{layer}")),
                Some(&frames),
                "/sensor/{layer} in {rows:?}"
            );
        }
    }
    // The trail takes a point every fifth scan.
    assert_eq!(rows.get("/world/ego/trail"), Some(&frames.div_ceil(5)));
    for static_layer in [
        "/",
        "/sensor/fov",
        "/sensor/ego/outline",
        "/world/static/buildings",
        "/world/static/furniture",
        "/world/static/parked",
        "/world/static/routes/agents",
        "/world/static/routes/ego",
    ] {
        assert_eq!(
            rows.get(static_layer),
            Some(&1),
            "{static_layer} logged once, in {rows:?}"
        );
    }
    // Registration exists from the second scan on; cluster counts and rates every scan.
    assert_eq!(rows.get("/metrics/icp/rmse"), Some(&(frames - 1)));
    // (plus one static row: the series' name, for the blueprint's time series view)
    assert_eq!(rows.get("/metrics/icp/iterations"), Some(&frames));
    assert_eq!(rows.get("/metrics/icp/degeneracy"), Some(&(frames - 1)));
    assert_eq!(rows.get("/metrics/clusters/total"), Some(&frames));
    assert_eq!(rows.get("/metrics/frames_per_s"), Some(&(frames - 1)));
    assert!(rows.contains_key("/metrics/rates/tpr") || rep["probabilistic"]["tpr"].is_null());

    // The reader's view: contents match the scenario and the report.
    let s = summary(&rrd);
    assert!(
        s["/"]["instances"]["AnnotationContext:context"]
            .as_u64()
            .unwrap()
            >= 1
    );
    assert_eq!(
        instances(&s, "/world/static/buildings", "LineStrips2D:strips"),
        2
    );
    assert_eq!(
        instances(&s, "/world/static/furniture", "LineStrips2D:strips"),
        2
    );
    assert_eq!(
        instances(&s, "/world/static/parked", "LineStrips2D:strips"),
        1
    );
    assert_eq!(
        instances(&s, "/world/static/routes/agents", "LineStrips2D:strips"),
        2
    );
    assert_eq!(s["/world/scan/returns"]["scans"].as_u64(), Some(frames));
    let returns = instances(&s, "/world/scan/returns", "Points2D:positions");
    assert!(returns > 50 * frames, "returns logged: {returns}");
    assert_eq!(
        instances(&s, "/world/scan/returns", "Points2D:class_ids"),
        returns
    );
    assert_eq!(
        instances(&s, "/sensor/scan/returns", "Points2D:positions"),
        returns
    );
    // Buildings, and the oncoming car or the parked one, are seen.
    assert!(
        s["/world/scan/returns"]["class_ids"]["1"]
            .as_u64()
            .unwrap_or(0)
            > 0
    );
    assert!(
        s["/world/scan/returns"]["class_ids"]["6"]
            .as_u64()
            .unwrap_or(0)
            > 0
    );
    let clusters = instances(&s, "/sensor/detector/clusters", "LineStrips2D:strips");
    assert!(clusters >= frames, "clusters: {clusters}");
    assert_eq!(
        instances(&s, "/world/detector/clusters", "LineStrips2D:strips"),
        clusters
    );
    let boxes = instances(&s, "/world/truth/boxes", "LineStrips2D:strips");
    assert!(boxes >= frames, "ground-truth boxes: {boxes}");
    // The scoring markers are the report's TP, FP and FN.
    let counts = &rep["probabilistic"];
    for (label, key) in [("TP", "tp"), ("FP", "fp"), ("FN", "fn")] {
        assert_eq!(
            label_count(&s, "/world/score/outcomes", label),
            counts[key].as_u64().unwrap(),
            "{label} markers vs report"
        );
        assert_eq!(
            label_count(&s, "/sensor/score/outcomes", label),
            counts[key].as_u64().unwrap()
        );
    }
    // Every dynamic detection is drawn as a box.
    let dynamic_boxes = instances(&s, "/sensor/detector/dynamic", "Boxes2D:half_sizes");
    assert_eq!(
        instances(&s, "/world/detector/dynamic", "Boxes2D:half_sizes"),
        dynamic_boxes
    );
    assert!(
        dynamic_boxes >= counts["tp"].as_u64().unwrap() + counts["fp"].as_u64().unwrap(),
        "every TP or FP is a dynamic cluster"
    );

    // The confirmed tracks of every scan, as the same run in process has them.
    let expected = confirmed_tracks(&scenario, 1.0);
    assert_eq!(expected.len() as u64, frames);
    assert!(
        expected.iter().any(|ids| !ids.is_empty()),
        "the run confirms tracks: {expected:?}"
    );
    // The ids are shown on the tracks of dynamic clusters only (`tracks/labels`).
    let mut labels: BTreeMap<String, u64> = BTreeMap::new();
    for (scan, ids) in expected.iter().enumerate() {
        for (id, _) in ids.iter().filter(|(_, dynamic)| *dynamic) {
            *labels.entry(format!("#{id}")).or_default() += 1;
        }
        let moving = ids.iter().filter(|(_, dynamic)| *dynamic).count() as u64;
        for space in ["world", "sensor"] {
            let per_scan = |entity: &str, component: &str| {
                s[format!("/{space}/{entity}")]["per_scan"][scan.to_string()][component]
                    .as_u64()
                    .unwrap_or(0)
            };
            let n = ids.len() as u64;
            assert_eq!(
                per_scan("tracks/velocity", "Arrows2D:vectors"),
                n,
                "/{space}/tracks/velocity, scan {scan}"
            );
            assert_eq!(per_scan("tracks/velocity", "Arrows2D:origins"), n);
            assert_eq!(per_scan("tracks/velocity", "Arrows2D:labels"), 0);
            assert_eq!(
                per_scan("tracks/labels", "Points2D:labels"),
                moving,
                "/{space}/tracks/labels, scan {scan}"
            );
            assert_eq!(
                per_scan("tracks/covariance", "LineStrips2D:strips"),
                n,
                "/{space}/tracks/covariance, scan {scan}"
            );
        }
    }
    for space in ["world", "sensor"] {
        let recorded: BTreeMap<String, u64> = s[format!("/{space}/tracks/labels")]["labels"]
            .as_object()
            .map(|m| {
                m.iter()
                    .map(|(k, v)| (k.clone(), v.as_u64().unwrap()))
                    .collect()
            })
            .unwrap_or_default();
        assert_eq!(recorded, labels, "track ids of /{space}/tracks/labels");
    }
}

/// The output of `rerun rrd print` at `verbosity` (`-v`, `-vvv`, …).
fn printed(rrd: &Path, verbosity: &str) -> String {
    let (ok, text) = common::rerun_cli_run(&[
        OsStr::new("rrd"),
        OsStr::new("print"),
        OsStr::new(verbosity),
        rrd.as_os_str(),
    ]);
    assert!(ok, "rerun rrd print {verbosity} failed:\n{text}");
    text
}

/// Per entity path, the components of its chunks (`Archetype:component`), from the
/// `data columns: [/path@Archetype:component …]` of `rerun rrd print -v`.
fn printed_components(text: &str) -> BTreeMap<String, Vec<String>> {
    let mut components: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for line in text.lines().filter(|l| l.starts_with("Chunk(")) {
        let mut parts = line.split(" - ");
        let path = parts.nth(1).unwrap_or_default().trim().to_string();
        let columns = line
            .split("data columns: [")
            .nth(1)
            .unwrap_or_default()
            .trim_end_matches(']');
        let entry = components.entry(path).or_default();
        for column in columns.split_whitespace() {
            if let Some((_, component)) = column.split_once('@') {
                entry.push(component.to_string());
            }
        }
    }
    components
}

#[test]
fn the_recording_carries_the_default_blueprint_and_static_geometry_no_labels() {
    let scratch = common::scratch("rerun-blueprint");
    let out = scratch.join("out");
    let scenario = common::data("small-street.ron");
    let o = common::run(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        "0.3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "run failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rrd = out.join("run.rrd");
    assert_verified(&rrd);

    // The blueprint store: its views by name, class and origin, and its activation.
    let text = printed(&rrd, "-vvv");
    assert!(
        text.contains("StoreId(\n        Blueprint,\n        \"urbanscan\""),
        "no blueprint store for the urbanscan application in the recording"
    );
    assert!(
        text.lines()
            .any(|l| l.starts_with("BlueprintActivationCommand(")
                && l.contains("make_active: true")
                && l.contains("make_default: true")),
        "the blueprint is not activated"
    );
    let views: Vec<Vec<String>> = text
        .lines()
        .filter(|l| l.contains("┆ [") && l.contains("row_"))
        .map(|l| {
            l.split('┆')
                .map(|cell| {
                    cell.trim_matches(|c: char| c == '│' || c.is_whitespace())
                        .to_string()
                })
                .collect()
        })
        .collect();
    let view = |class: &str, name: &str, origin: &str| {
        views.iter().any(|cells| {
            cells.iter().any(|c| c == &format!("[{class}]"))
                && cells.iter().any(|c| c == &format!("[{name}]"))
                && cells.iter().any(|c| c == &format!("[{origin}]"))
        })
    };
    for (class, name, origin) in [
        ("2D", "Sensor", "/sensor"),
        ("2D", "World (following the ego)", "/world/follow"),
        ("TimeSeries", "Rates and registration", "/"),
        ("TimeSeries", "ICP iterations", "/"),
        ("TextDocument", "Table I so far", "/report/table_one"),
        ("TextDocument", "Legend", "/report/legend"),
        ("TextLog", "Log", "/log"),
    ] {
        assert!(
            view(class, name, origin),
            "no {class} view {name:?} at {origin} in the blueprint"
        );
    }
    let components = printed_components(&printed(&rrd, "-v"));
    let has = |path: &str, component: &str| {
        components
            .get(path)
            .is_some_and(|c| c.iter().any(|x| x == component))
    };
    assert!(has("/viewport", "ViewportBlueprint:root_container"));
    // Both 2D views open at set bounds (the world view's around the ego).
    let bounded = components
        .iter()
        .filter(|(p, c)| {
            p.starts_with("/view/")
                && p.ends_with("/VisualBounds2D")
                && c.iter().any(|x| x == "VisualBounds2D:range")
        })
        .count();
    assert_eq!(bounded, 2, "visual bounds of the two 2D views");
    assert!(has("/report/legend", "TextDocument:text"));
    assert!(has("/report/table_one", "TextDocument:text"));
    assert!(has("/world/follow", "Transform3D:translation"));

    // Labels: none on the static geometry nor on the ground-truth outlines; on the
    // moving objects' label points and on the detections.
    let statics: Vec<&String> = components
        .keys()
        .filter(|p| p.starts_with("/world/static/"))
        .collect();
    assert_eq!(statics.len(), 5, "static layers: {statics:?}");
    for path in statics.iter().map(|p| p.as_str()).chain([
        "/world/truth/boxes",
        "/sensor/truth/boxes",
        "/sensor/fov",
    ]) {
        let c = &components[path];
        assert!(
            c.iter().any(|x| x.ends_with(":strips")),
            "{path} has its geometry: {c:?}"
        );
        assert!(
            !c.iter()
                .any(|x| x.ends_with(":labels") || x.starts_with("TextDocument")),
            "{path} carries labels: {c:?}"
        );
        // Nor the class names of the annotation context, which rerun would show.
        if path != "/sensor/fov" {
            assert!(
                c.iter().any(|x| x.ends_with(":show_labels")),
                "{path} does not hide its class labels: {c:?}"
            );
        }
    }
    for (path, component) in [
        ("/world/truth/labels", "Points2D:labels"),
        ("/sensor/truth/labels", "Points2D:labels"),
        ("/sensor/detector/dynamic", "Boxes2D:labels"),
        ("/sensor/tracks/labels", "Points2D:labels"),
        ("/sensor/score/outcomes", "Points2D:labels"),
    ] {
        assert!(
            has(path, component),
            "{path} has no {component}: {:?}",
            components.get(path)
        );
    }
    // Returns by outcome in the sensor view.
    assert!(has("/sensor/score/returns", "Points2D:positions"));
}

/// Per frame, the ids of the confirmed tracks of a run of `path` (the binary's defaults),
/// each with whether its cluster is labelled dynamic.
fn confirmed_tracks(path: &Path, duration: f64) -> Vec<Vec<(u64, bool)>> {
    struct Tracks(Vec<Vec<(u64, bool)>>);
    impl urbanscan::run::FrameObserver for Tracks {
        fn frame(
            &mut self,
            _frame: &sim::Frame,
            result: &detector::FrameResult,
            _score: &urbanscan::score::FrameScore,
            _reg: Option<&urbanscan::run::RegistrationError>,
        ) {
            self.0.push(
                result
                    .clusters
                    .iter()
                    .filter_map(|c| {
                        c.track
                            .filter(|t| t.confirmed)
                            .map(|t| (t.id, c.label == detector::Label::Dynamic))
                    })
                    .collect(),
            );
        }
    }
    let text = std::fs::read_to_string(path).unwrap();
    let scenario = sim::scenario::parse(&text, "small-street.ron").unwrap();
    let mut options = urbanscan::run::RunOptions::default();
    options.sim.duration = Some(duration);
    let mut tracks = Tracks(Vec::new());
    urbanscan::run::run(&scenario, &options, &mut tracks).unwrap();
    tracks.0
}

#[test]
fn no_rerun_writes_no_recording() {
    let scratch = common::scratch("rerun-off");
    let out = scratch.join("out");
    let scenario = common::data("small-street.ron");
    let o = common::run(&[
        "run",
        scenario.to_str().unwrap(),
        "--duration",
        "0.2",
        "--no-rerun",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "run failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.join("report.json").is_file());
    assert!(!out.join("run.rrd").exists(), "--no-rerun wrote run.rrd");
    let leftovers: Vec<_> = std::fs::read_dir(&scratch)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(leftovers, ["out"], "nothing else is left beside the output");
}

#[test]
fn rerun_without_a_viewer_on_path_says_how_to_install_it_and_still_records() {
    let scratch = common::scratch("rerun-no-viewer");
    let out = scratch.join("out");
    let empty_path = scratch.join("empty-path");
    std::fs::create_dir_all(&empty_path).unwrap();
    let scenario = common::data("small-street.ron");
    let o = common::urbanscan()
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--duration",
            "0.2",
            "--rerun",
            "--out",
            out.to_str().unwrap(),
        ])
        .env("PATH", &empty_path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "run failed:\n{stderr}");
    assert!(stderr.contains("pip install rerun-sdk==0.36.3"), "{stderr}");
    let rrd = out.join("run.rrd");
    assert!(
        stderr.contains(&rrd.display().to_string()),
        "says where the recording is: {stderr}"
    );
    assert_verified(&rrd);
}

#[test]
fn a_rejected_flag_combination_is_an_error() {
    let o = common::run(&[
        "run",
        "--no-rerun",
        "--rerun",
        "--duration",
        "0.1",
        "--out",
        "/nonexistent/x",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--no-rerun"));
}

/// A JSON-lines log of a room seen from a sensor that moves forwards, with a box that
/// moves across it.
fn synthetic_log(path: &Path, scans: usize) {
    let mut text = String::new();
    let beams = 181;
    let (angle_min, inc) = (-std::f64::consts::FRAC_PI_2, std::f64::consts::PI / 180.0);
    for k in 0..scans {
        let t = k as f64 * 0.1;
        let sensor_x = 0.2 * k as f64;
        let box_y = -3.0 + 0.6 * k as f64;
        let ranges: Vec<String> = (0..beams)
            .map(|i| {
                let a = angle_min + i as f64 * inc;
                let (s, c) = a.sin_cos();
                // Walls: x = 20 (ahead), y = ±6 (sides), relative to the sensor.
                let mut r = f64::INFINITY;
                if c > 1e-9 {
                    r = r.min((20.0 - sensor_x) / c);
                }
                if s.abs() > 1e-9 {
                    r = r.min(6.0 / s.abs());
                }
                // A 1 m box at (10 - sensor_x, box_y).
                let (bx, by) = (10.0 - sensor_x, box_y);
                let along = bx * c + by * s;
                let across = (-bx * s + by * c).abs();
                if along > 0.0 && across < 0.5 {
                    r = r.min(along - 0.5);
                }
                if r.is_finite() && r < 30.0 {
                    format!("{r:.3}")
                } else {
                    "null".to_string()
                }
            })
            .collect();
        text.push_str(&format!(
            "{{\"stamp\": {t}, \"angle_min\": {angle_min}, \"angle_increment\": {inc}, \"time_increment\": 0.0, \"range_min\": 0.1, \"range_max\": 30.0, \"ranges\": [{}]}}\n",
            ranges.join(", ")
        ));
    }
    std::fs::write(path, text).unwrap();
}

#[test]
fn detect_saves_a_recording_without_ground_truth() {
    let scratch = common::scratch("rerun-detect");
    let log = scratch.join("room.jsonl");
    synthetic_log(&log, 12);
    let out = scratch.join("out");
    let rrd = scratch.join("room.rrd");
    let o = common::run(&[
        "detect",
        "--input",
        log.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--save",
        rrd.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "detect failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.join("detections.jsonl").is_file());
    assert_verified(&rrd);
    let rows = printed_rows(&rrd);
    for layer in [
        "scan/returns",
        "detector/clusters",
        "detector/associations",
        "detector/dynamic",
        "tracks/velocity",
        "tracks/covariance",
    ] {
        assert_eq!(
            rows.get(&format!("/sensor/{layer}")),
            Some(&12),
            "/sensor/{layer} in {rows:?}"
        );
        assert_eq!(
            rows.get(&format!("/world/{layer}")),
            Some(&12),
            "/world/{layer} in {rows:?}"
        );
    }
    assert_eq!(rows.get("/metrics/icp/rmse"), Some(&11));
    assert!(
        !rows
            .keys()
            .any(|k| k.contains("/truth/") || k.contains("/score/") || k.contains("/static/")),
        "no ground-truth layers in a recorded log: {rows:?}"
    );
    let s = summary(&rrd);
    assert!(instances(&s, "/sensor/detector/clusters", "LineStrips2D:strips") >= 12);
    assert!(instances(&s, "/sensor/scan/returns", "Points2D:positions") > 12 * 100);
}
