//! The closed loop: reports are reproducible, the ROC swept from one pass equals re-runs
//! at fixed thresholds, and the commands report bad input with status 2.

mod common;

use common::*;
use urbanscan::run::{self, NoObserver, RunOptions};

fn small_street() -> sim::Scenario {
    let text = std::fs::read_to_string(data("small-street.ron")).unwrap();
    sim::scenario::parse(&text, "small-street.ron").unwrap()
}

#[test]
fn default_run_report_is_identical_across_runs_apart_from_timing() {
    let d = scratch("default_run_twice");
    let mut reports = Vec::new();
    for name in ["a", "b"] {
        let out = d.join(name);
        let o = run(&["run", "--out", out.to_str().unwrap(), "--duration", "20"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.contains("True positive"), "{stdout}");
        for f in ["report.json", "roc.svg", "summary.md"] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap())
                .unwrap();
        let obj = v.as_object_mut().unwrap();
        assert!(obj.remove("timing").is_some());
        reports.push(v);
    }
    assert_eq!(reports[0], reports[1]);
    let r = &reports[0];
    assert!(r["frames"].as_u64().unwrap() >= 700, "20 s at 37.5 Hz");
    assert!(r["moving_objects"].as_u64().unwrap() > 0);
    assert!(r["probabilistic"]["roc"].as_array().unwrap().len() >= 50);
    assert!(r["deterministic"]["roc"].as_array().unwrap().len() >= 50);
    let auc = r["probabilistic"]["auc"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&auc));
}

#[test]
fn roc_from_one_pass_equals_rerunning_at_a_threshold() {
    for preset in ["default", "paper"] {
        roc_from_one_pass_equals_rerunning_at_a_threshold_with(preset);
    }
}

fn roc_from_one_pass_equals_rerunning_at_a_threshold_with(preset: &str) {
    let scenario = small_street();
    let base = RunOptions {
        detector: detector::DetectorConfig::preset(preset).unwrap(),
        ..RunOptions::default()
    };
    let one_pass = run::run(&scenario, &base, &mut NoObserver).unwrap();

    // Probabilistic: pick grid thresholds on either side of the working point.
    let grid = one_pass.scorer.probabilistic.roc.thresholds().to_vec();
    for &t in [grid[grid.len() / 3], grid[grid.len() / 2]].iter() {
        let j = grid.iter().position(|g| *g == t).unwrap();
        let (tp, fp) = one_pass.scorer.probabilistic.roc_occlusion.counts_above(j);
        let mut opts = base.clone();
        if opts.detector.tracking.enabled {
            // The tracker's motion test at the certainty whose χ²₂ quantile is `t`.
            opts.detector.tracking.motion_certainty = detector::gate::certainty_of_nis_threshold(t);
        } else {
            opts.detector.gating.nis_threshold = Some(t);
        }
        let rerun = run::run(&scenario, &opts, &mut NoObserver).unwrap();
        let c = rerun.scorer.probabilistic.tally.overall;
        assert_eq!((c.tp, c.fp), (tp, fp), "{preset}: score threshold {t}");
        let (p, n) = one_pass.scorer.probabilistic.roc_occlusion.totals();
        assert_eq!(c.tp + c.fn_, p);
        assert_eq!(c.fp + c.tn, n);
    }
    // Deterministic, with occlusion evaluated on every pair: any threshold.
    let mut every_pair = base.clone();
    every_pair.detector.occlusion.all_pairs = true;
    let one_pass_every_pair = run::run(&scenario, &every_pair, &mut NoObserver).unwrap();
    deterministic_roc_equals_rerunning_at(&scenario, &every_pair, &one_pass_every_pair, 0.15);
    // With occlusion only on the pairs a gate calls dynamic (the default), thresholds above
    // the working point still agree (every pair above them is evaluated); below it they
    // need not (see docs/scoring.md).
    if !base.detector.occlusion.all_pairs {
        let working = base.detector.deterministic.threshold;
        let grid = one_pass.scorer.deterministic.roc.thresholds().to_vec();
        let above = grid.iter().copied().find(|&g| g > working).unwrap();
        deterministic_roc_equals_rerunning_at(&scenario, &base, &one_pass, above);
    }
}

/// The deterministic ROC-with-occlusion point of `one_pass` at grid threshold `t` equals
/// the working point of a run at `t`.
fn deterministic_roc_equals_rerunning_at(
    scenario: &sim::Scenario,
    base: &RunOptions,
    one_pass: &run::RunOutcome,
    t: f64,
) {
    let grid = one_pass.scorer.deterministic.roc.thresholds().to_vec();
    let j = grid.iter().position(|g| *g == t).unwrap();
    let (tp, fp) = one_pass.scorer.deterministic.roc_occlusion.counts_above(j);
    let mut opts = base.clone();
    opts.detector.deterministic.threshold = t;
    let rerun = run::run(scenario, &opts, &mut NoObserver).unwrap();
    let c = rerun.scorer.deterministic.tally.overall;
    assert_eq!((c.tp, c.fp), (tp, fp), "distance threshold {t}");
}

#[test]
fn every_shipped_scenario_passes_check() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .map(|p| p.display().to_string())
        .collect();
    files.sort();
    assert!(!files.is_empty());
    let mut args = vec!["check"];
    args.extend(files.iter().map(String::as_str));
    let o = run(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn bad_detector_config_exits_2_and_leaves_no_output() {
    let d = scratch("bad_config");
    let cfg = d.join("bad.ron");
    std::fs::write(&cfg, "(gating: (certainty: \"high\"))").unwrap();
    let out = d.join("out");
    let o = run(&[
        "run",
        data("small-street.ron").to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.ron:1:"), "{err}");
    assert!(!out.exists());
}

#[test]
fn refuses_to_replace_a_directory_that_is_not_ours() {
    let d = scratch("not_ours");
    let out = d.join("precious");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("thesis.tex"), "do not delete").unwrap();
    let o = run(&[
        "simulate",
        data("small-street.ron").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "0.2",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(out.join("thesis.tex").is_file());
    assert!(String::from_utf8_lossy(&o.stderr).contains("refusing"));
}

/// `urbanscan eval --seeds A..B`: one row per scenario over exactly the seeds A … B−1 (B
/// excluded); an empty or malformed range exits 2 and writes nothing.
#[test]
fn eval_scores_the_seed_range_and_refuses_an_empty_one() {
    let d = scratch("eval_seeds");
    let street = data("small-street.ron");
    let out = d.join("ok");
    let o = run(&[
        "eval",
        street.to_str().unwrap(),
        "--seeds",
        "3..5",
        "--duration",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("eval.json")).unwrap()).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["seeds"], serde_json::json!([3, 4]));
    for bad in ["5..5", "5..3", "a..4", "3-5"] {
        let out = d.join(format!("bad-{bad}"));
        let o = run(&[
            "eval",
            street.to_str().unwrap(),
            "--seeds",
            bad,
            "--out",
            out.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bad}: {stderr}");
        assert!(stderr.contains(&format!("{bad:?}")), "{bad}: {stderr}");
        assert!(!out.exists(), "{bad}");
    }
}
