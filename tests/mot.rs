//! CLEAR MOT of a real run checked against the `motmetrics` Python package
//! (`tests/python/check_mot.py`, `motmetrics==1.4.0` of `tests/python/requirements.txt`;
//! run `bash scripts/test.sh` once to install it): the per-frame ground-truth ids,
//! hypothesis ids and distance matrices that `src/mot.rs` matched go to
//! `MOTAccumulator.update`, and every figure must agree.

mod common;

use std::collections::BTreeMap;
use std::fmt::Write as _;

use detector::FrameResult;
use serde_json::Value;
use sim::Frame;
use urbanscan::mot::{MotFrame, MotReport};
use urbanscan::run::{self, FrameObserver, RegistrationError, RunOptions};
use urbanscan::score::FrameScore;

/// Seconds of the built-in default street: enough traffic for id switches and
/// fragmentations as well as matches, misses and false positives.
const DURATION: f64 = 30.0;

#[derive(Default)]
struct MotFrames(Vec<MotFrame>);

impl FrameObserver for MotFrames {
    fn frame(
        &mut self,
        _frame: &Frame,
        _result: &FrameResult,
        score: &FrameScore,
        _reg: Option<&RegistrationError>,
    ) {
        self.0.push(
            score
                .mot
                .clone()
                .expect("the default detector's scorer computes MOT"),
        );
    }
}

fn default_street() -> sim::Scenario {
    urbanscan::defaults::load_scenario(None, &BTreeMap::new())
        .expect("the built-in scenario loads")
        .0
}

fn options(duration: f64) -> RunOptions {
    let mut o = RunOptions::default();
    o.sim.duration = Some(duration);
    o
}

#[test]
fn clear_mot_of_a_run_equals_motmetrics() {
    let scenario = default_street();
    let mut frames = MotFrames::default();
    let outcome = run::run(&scenario, &options(DURATION), &mut frames).unwrap();
    let counts = outcome.scorer.mot.as_ref().unwrap().counts;

    // The run must exercise the metric: objects, tracks, matches and errors.
    assert_eq!(frames.0.len() as u64, outcome.frames);
    assert_eq!(counts.frames, outcome.frames);
    assert_eq!(counts.object_frames, outcome.scorer.moving_objects);
    assert!(counts.object_frames > 100, "{counts:?}");
    assert!(counts.matches > 50, "{counts:?}");
    assert!(
        counts.misses > 0 && counts.false_positives > 0,
        "{counts:?}"
    );
    assert!(
        counts.switches > 0 && counts.fragmentations > 0,
        "the run should contain id switches and fragmentations: {counts:?}"
    );

    let dir = common::scratch("mot-motmetrics");
    let path = dir.join("mot-frames.jsonl");
    let mut text = String::new();
    for f in &frames.0 {
        writeln!(text, "{}", serde_json::to_string(f).unwrap()).unwrap();
    }
    std::fs::write(&path, text).unwrap();
    let py: Value = serde_json::from_str(&common::python_script("check_mot.py", &[&path]))
        .expect("check_mot.py prints JSON");
    eprintln!("motmetrics on {DURATION} s of the default street: {py}");

    let int = |k: &str| {
        py[k]
            .as_u64()
            .unwrap_or_else(|| panic!("motmetrics {k}: {py}"))
    };
    assert_eq!(int("num_frames"), counts.frames, "{py}");
    assert_eq!(int("num_objects"), counts.object_frames, "{py}");
    assert_eq!(int("num_predictions"), counts.hypotheses, "{py}");
    assert_eq!(int("num_matches"), counts.matches, "{py}");
    assert_eq!(int("num_switches"), counts.switches, "{py}");
    assert_eq!(int("num_misses"), counts.misses, "{py}");
    assert_eq!(int("num_false_positives"), counts.false_positives, "{py}");
    assert_eq!(int("num_fragmentations"), counts.fragmentations, "{py}");
    let close = |k: &str, ours: Option<f64>| {
        let theirs = py[k].as_f64().unwrap_or_else(|| panic!("{k}: {py}"));
        let ours = ours.unwrap_or_else(|| panic!("{k} undefined"));
        assert!(
            (theirs - ours).abs() < 1e-9,
            "{k}: motmetrics {theirs}, urbanscan {ours}"
        );
    };
    close("mota", counts.mota());
    close("motp", counts.motp());
}

#[test]
fn report_json_carries_the_runs_clear_mot_and_null_for_the_paper_preset() {
    let dir = common::scratch("mot-report");
    let out = dir.join("out");
    let file = common::data("small-street.ron");
    let o = common::run(&[
        "run",
        file.to_str().unwrap(),
        "--no-rerun",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("CLEAR MOT (gate 3 m): MOTA"));
    let rep: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(rep["scoring"]["mot_gate"].as_f64(), Some(3.0));
    // The same run in process: the report's figures are the accumulator's.
    let text = std::fs::read_to_string(&file).unwrap();
    let scenario = sim::scenario::parse(&text, "small-street.ron").unwrap();
    let outcome = run::run(&scenario, &RunOptions::default(), &mut run::NoObserver).unwrap();
    let ours = MotReport::from(&outcome.scorer.mot.as_ref().unwrap().counts);
    assert_eq!(rep["mot"], serde_json::to_value(&ours).unwrap());
    for key in [
        "mota",
        "motp",
        "frames",
        "object_frames",
        "hypotheses",
        "matches",
        "switches",
        "misses",
        "false_positives",
        "fragmentations",
        "distance_sum",
    ] {
        assert!(!rep["mot"][key].is_null(), "mot.{key} in {}", rep["mot"]);
    }
    assert_eq!(
        rep["mot"]["object_frames"].as_u64(),
        rep["moving_objects"].as_u64()
    );
    assert!(rep["mot"]["matches"].as_u64().unwrap() > 0);
    // The paper preset beside it has no tracks: no `mot` there.
    assert!(rep["paper_preset"].get("mot").is_none());
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(summary.contains("## Tracking (CLEAR MOT)"), "{summary}");

    // A run of the paper preset itself: `mot` is null.
    let paper = dir.join("paper");
    let o = common::run(&[
        "run",
        "--config",
        "paper",
        file.to_str().unwrap(),
        "--duration",
        "1",
        "--no-rerun",
        "--out",
        paper.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep: Value =
        serde_json::from_str(&std::fs::read_to_string(paper.join("report.json")).unwrap()).unwrap();
    assert!(rep.as_object().unwrap().contains_key("mot"));
    assert!(rep["mot"].is_null(), "{}", rep["mot"]);
}

#[test]
fn eval_adds_up_the_runs_clear_mot_counts() {
    let text = std::fs::read_to_string(common::data("small-street.ron")).unwrap();
    let scenario = sim::scenario::parse(&text, "small-street.ron").unwrap();
    let options = RunOptions::default();
    let e = urbanscan::eval::eval(std::slice::from_ref(&scenario), Some(0..3), &options).unwrap();
    let mut sum = urbanscan::mot::MotCounts::default();
    for seed in 0..3 {
        let mut o = options.clone();
        o.sim.seed = Some(seed);
        let outcome = run::run(&scenario, &o, &mut run::NoObserver).unwrap();
        sum.add(&outcome.scorer.mot.as_ref().unwrap().counts);
    }
    assert!(sum.matches > 0, "{sum:?}");
    let overall = e.overall.as_ref().unwrap().mot.as_ref().unwrap();
    assert_eq!(overall.counts, sum);
    assert_eq!(overall.mota, sum.mota());
    assert_eq!(e.rows[0].report.mot.as_ref().unwrap().counts, sum);
    // The paper preset has no tracks: no figures.
    let paper = RunOptions {
        detector: detector::DetectorConfig::paper(),
        ..RunOptions::default()
    };
    let e = urbanscan::eval::eval(std::slice::from_ref(&scenario), Some(0..1), &paper).unwrap();
    assert!(e.overall.as_ref().unwrap().mot.is_none());
}
