//! Reports of a run or an evaluation: `report.json`, the Table I printout and
//! `summary.md`. The JSON schema is documented in `docs/outputs.md`.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use serde::Serialize;

use crate::mot::MotReport;
use crate::roc::RocAccumulator;
use crate::run::{RegistrationSummary, RunOutcome, Timing};
use crate::score::{Counts, SchemeScore, ScoringConfig, Tally};

/// Rates derived from counts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rates {
    /// True positives.
    pub tp: u64,
    /// False negatives.
    #[serde(rename = "fn")]
    pub fn_: u64,
    /// False positives.
    pub fp: u64,
    /// True negatives.
    pub tn: u64,
    /// TP / (TP + FN).
    pub tpr: Option<f64>,
    /// FP / (FP + TN).
    pub fpr: Option<f64>,
    /// FN / (TP + FN).
    pub fnr: Option<f64>,
    /// TP / (TP + FP).
    pub precision: Option<f64>,
    /// FP / (TP + FP): false positives over detections.
    pub fdr: Option<f64>,
}

impl From<&Counts> for Rates {
    fn from(c: &Counts) -> Self {
        Rates {
            tp: c.tp,
            fn_: c.fn_,
            fp: c.fp,
            tn: c.tn,
            tpr: c.tpr(),
            fpr: c.fpr(),
            fnr: c.fnr(),
            precision: c.precision(),
            fdr: c.fdr(),
        }
    }
}

/// One range band's rates.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BandRates {
    /// Band start, metres.
    pub from_m: f64,
    /// Band end, metres (`null`: open).
    pub to_m: Option<f64>,
    /// The rates.
    #[serde(flatten)]
    pub rates: Rates,
}

/// One scheme's results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SchemeReport {
    /// Working-point threshold: NIS gate `M_d` (probabilistic) or metres (deterministic).
    pub threshold: f64,
    /// Counts and rates at the working point (with occlusion checking as configured).
    #[serde(flatten)]
    pub rates: Rates,
    /// Area under the ROC without occlusion checking (the paper's Fig. 3).
    pub auc: Option<f64>,
    /// Area under the ROC with occlusion checking.
    pub auc_occlusion: Option<f64>,
    /// Area under the ROC of the gate alone (moving objects with an associated cluster
    /// only; no occlusion checking): the classifier the paper's Fig. 3 compares.
    pub auc_associated: Option<f64>,
    /// Ground-truth moving object-frames that an associated cluster represents.
    pub moving_objects_associated: u64,
    /// ROC without occlusion checking: `[fpr, tpr, threshold]`, thresholds ascending.
    pub roc: Vec<[f64; 3]>,
    /// ROC with occlusion checking.
    pub roc_occlusion: Vec<[f64; 3]>,
    /// ROC of the gate alone (see `auc_associated`).
    pub roc_associated: Vec<[f64; 3]>,
    /// Rates per class.
    pub per_class: BTreeMap<String, Rates>,
    /// Rates per range band.
    pub per_range_band: Vec<BandRates>,
}

fn roc_points(acc: &RocAccumulator) -> Vec<[f64; 3]> {
    acc.curve()
        .unwrap_or_default()
        .iter()
        .map(|p| [p.fpr, p.tpr, p.threshold])
        .collect()
}

fn tally_rates(t: &Tally, bands: &[f64]) -> (BTreeMap<String, Rates>, Vec<BandRates>) {
    let per_class = t
        .per_class
        .iter()
        .map(|(k, v)| (k.clone(), Rates::from(v)))
        .collect();
    let per_band = t
        .per_band
        .iter()
        .enumerate()
        .map(|(i, c)| BandRates {
            from_m: if i == 0 {
                0.0
            } else {
                bands.get(i - 1).copied().unwrap_or(0.0)
            },
            to_m: bands.get(i).copied(),
            rates: Rates::from(c),
        })
        .collect();
    (per_class, per_band)
}

impl SchemeReport {
    /// Builds a scheme's report.
    pub fn new(score: &SchemeScore, threshold: f64, bands: &[f64]) -> Self {
        let (per_class, per_range_band) = tally_rates(&score.tally, bands);
        SchemeReport {
            threshold,
            rates: Rates::from(&score.tally.overall),
            auc: score.roc.auc(),
            auc_occlusion: score.roc_occlusion.auc(),
            auc_associated: score.roc_associated.auc(),
            moving_objects_associated: score.roc_associated.totals().0,
            roc: roc_points(&score.roc),
            roc_occlusion: roc_points(&score.roc_occlusion),
            roc_associated: roc_points(&score.roc_associated),
            per_class,
            per_range_band,
        }
    }
}

/// `report.json` of `urbanscan run`.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Format version of this file.
    pub format_version: u32,
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Frames scored.
    pub frames: u64,
    /// Ground-truth moving object-frames.
    pub moving_objects: u64,
    /// Probabilistic gating (eq. 3).
    pub probabilistic: SchemeReport,
    /// Deterministic baseline.
    pub deterministic: SchemeReport,
    /// CLEAR MOT metrics of the detector's confirmed dynamic tracks against the
    /// ground-truth moving objects ([`crate::mot`]); `null` for a detector without
    /// tracking (the paper preset).
    pub mot: Option<MotReport>,
    /// Registration error against the true sensor motion.
    pub registration: RegistrationSummary,
    /// Contacts between bodies.
    pub collisions: u64,
    /// Scoring settings.
    pub scoring: ScoringConfig,
    /// Detector settings.
    pub detector: detector::DetectorConfig,
    /// Throughput (varies between runs; everything else is reproducible).
    pub timing: Timing,
    /// The paper's pipeline (`--config paper`) on the same scenario and seed, when the run's
    /// detector is another one (`urbanscan run` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paper_preset: Option<PresetSummary>,
}

/// The scores of another detector preset on the same run, for comparison.
#[derive(Clone, Debug, Serialize)]
pub struct PresetSummary {
    /// Its primary scheme.
    pub probabilistic: SchemeReport,
    /// Its deterministic baseline.
    pub deterministic: SchemeReport,
    /// Its registration error.
    pub registration: RegistrationSummary,
}

impl PresetSummary {
    /// The summary of a run with detector settings `detector`.
    pub fn new(outcome: &RunOutcome, detector: &detector::DetectorConfig) -> PresetSummary {
        let full = Report::new(outcome, detector);
        PresetSummary {
            probabilistic: full.probabilistic,
            deterministic: full.deterministic,
            registration: full.registration,
        }
    }
}

impl Report {
    /// The report of a run.
    pub fn new(outcome: &RunOutcome, detector: &detector::DetectorConfig) -> Report {
        let bands = &outcome.scorer.config().range_bands;
        Report {
            format_version: crate::output::manifest::FORMAT_VERSION,
            scenario: outcome.scenario.clone(),
            seed: outcome.seed,
            frames: outcome.frames,
            moving_objects: outcome.scorer.moving_objects,
            probabilistic: SchemeReport::new(
                &outcome.scorer.probabilistic,
                detector.decision_threshold(),
                bands,
            ),
            deterministic: SchemeReport::new(
                &outcome.scorer.deterministic,
                detector.deterministic.threshold,
                bands,
            ),
            mot: outcome
                .scorer
                .mot
                .as_ref()
                .map(|m| MotReport::from(&m.counts)),
            registration: outcome.registration.summary(),
            collisions: outcome.collisions,
            scoring: outcome.scorer.config().clone(),
            detector: detector.clone(),
            timing: outcome.timing,
            paper_preset: None,
        }
    }
}

fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "n/a".to_string(), |v| format!("{:.2}", v * 100.0))
}

fn num(v: Option<f64>) -> String {
    v.map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}"))
}

/// The paper's pipeline (the `paper` preset) on the same scenario and options, as
/// `urbanscan run` shows it beside the configured detector; `None` when the configured
/// detector is the paper's.
pub fn paper_preset(
    scenario: &sim::Scenario,
    options: &crate::run::RunOptions,
) -> Result<Option<PresetSummary>, crate::run::RunError> {
    let paper = detector::DetectorConfig::paper();
    if options.detector == paper {
        return Ok(None);
    }
    let paper_options = crate::run::RunOptions {
        detector: paper.clone(),
        ..options.clone()
    };
    let outcome = crate::run::run(scenario, &paper_options, &mut crate::run::NoObserver)?;
    Ok(Some(PresetSummary::new(&outcome, &paper)))
}

/// The paper's Table I for this run, with the paper's own figures beside ours.
pub fn table_one(r: &Report) -> String {
    let p = &r.probabilistic;
    let d = &r.deterministic;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Classification accuracy (%), {} frames, {} moving object-frames ({} with an associated cluster)",
        r.frames, r.moving_objects, r.probabilistic.moving_objects_associated
    );
    let _ = writeln!(
        s,
        "{:<36} {:>13} {:>13} {:>16}",
        "", "Probabilistic", "Deterministic", "paper (P / D)"
    );
    let rows = [
        (
            "True positive (TPR)",
            pct(p.rates.tpr),
            pct(d.rates.tpr),
            "90.02 / 85.2",
        ),
        (
            "False positive (FPR, of static)",
            pct(p.rates.fpr),
            pct(d.rates.fpr),
            "26.81 / 28.73",
        ),
        (
            "False positive (FDR, of detected)",
            pct(p.rates.fdr),
            pct(d.rates.fdr),
            "",
        ),
        (
            "False negative (FNR)",
            pct(p.rates.fnr),
            pct(d.rates.fnr),
            "9.98 / 14.80",
        ),
        (
            "AUC (no occlusion check)",
            num(p.auc),
            num(d.auc),
            "0.855 / 0.825",
        ),
        (
            "AUC (with occlusion check)",
            num(p.auc_occlusion),
            num(d.auc_occlusion),
            "",
        ),
        (
            "AUC (gate only, associated objects)",
            num(p.auc_associated),
            num(d.auc_associated),
            "",
        ),
    ];
    for (name, a, b, paper) in rows {
        let _ = writeln!(s, "{name:<36} {a:>13} {b:>13} {paper:>16}");
    }
    let _ = writeln!(
        s,
        "Working points: decision threshold {:.3} (NIS gate M_d, or the tracker's motion test), displacement {:.2} m",
        p.threshold, d.threshold
    );
    s
}

/// `summary.md`: the table, per-class rates and registration quality, for people.
pub fn summary_markdown(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# urbanscan run: {}\n", r.scenario);
    let _ = writeln!(
        s,
        "Seed {}, {} frames, {} ground-truth moving object-frames, {} collisions.\n",
        r.seed, r.frames, r.moving_objects, r.collisions
    );
    let _ = writeln!(s, "## Table I\n\n```\n{}```\n", table_one(r));
    if let Some(paper) = &r.paper_preset {
        let _ = writeln!(
            s,
            "## This detector beside the paper's pipeline (`--config paper`)\n"
        );
        let _ = writeln!(
            s,
            "| | this run P | paper preset P | this run D | paper preset D |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|");
        let rows = [
            (
                "TPR %",
                pct(r.probabilistic.rates.tpr),
                pct(paper.probabilistic.rates.tpr),
                pct(r.deterministic.rates.tpr),
                pct(paper.deterministic.rates.tpr),
            ),
            (
                "FPR %",
                pct(r.probabilistic.rates.fpr),
                pct(paper.probabilistic.rates.fpr),
                pct(r.deterministic.rates.fpr),
                pct(paper.deterministic.rates.fpr),
            ),
            (
                "AUC",
                num(r.probabilistic.auc),
                num(paper.probabilistic.auc),
                num(r.deterministic.auc),
                num(paper.deterministic.auc),
            ),
            (
                "registration p95 (m)",
                num(r.registration.translation_error.p95),
                num(paper.registration.translation_error.p95),
                String::new(),
                String::new(),
            ),
        ];
        for (name, a, b, c, d) in rows {
            let _ = writeln!(s, "| {name} | {a} | {b} | {c} | {d} |");
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "## Per class (probabilistic / deterministic)\n");
    let _ = writeln!(
        s,
        "| class | TP | FN | FP | TN | TPR P | TPR D | FPR P | FPR D |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for (class, pr) in &r.probabilistic.per_class {
        let dr = r.deterministic.per_class.get(class);
        let _ = writeln!(
            s,
            "| {class} | {} | {} | {} | {} | {} | {} | {} | {} |",
            pr.tp,
            pr.fn_,
            pr.fp,
            pr.tn,
            pct(pr.tpr),
            pct(dr.and_then(|d| d.tpr)),
            pct(pr.fpr),
            pct(dr.and_then(|d| d.fpr)),
        );
    }
    let _ = writeln!(s, "\n## Per range band (probabilistic)\n");
    let _ = writeln!(s, "| range | TP | FN | FP | TN | TPR | FPR |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for b in &r.probabilistic.per_range_band {
        let to = b.to_m.map_or_else(|| "∞".to_string(), |t| format!("{t}"));
        let _ = writeln!(
            s,
            "| {}–{to} m | {} | {} | {} | {} | {} | {} |",
            b.from_m,
            b.rates.tp,
            b.rates.fn_,
            b.rates.fp,
            b.rates.tn,
            pct(b.rates.tpr),
            pct(b.rates.fpr)
        );
    }
    if let Some(m) = &r.mot {
        let _ = writeln!(s, "\n## Tracking (CLEAR MOT)\n");
        let _ = writeln!(
            s,
            "Confirmed dynamic tracks against the ground-truth moving objects, gate {} m (see docs/scoring.md).\n",
            r.scoring.mot_gate
        );
        let _ = writeln!(
            s,
            "| MOTA | MOTP (m) | object-frames | matches | switches | misses | false positives | fragmentations |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
        let c = &m.counts;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            num(m.mota),
            num(m.motp),
            c.object_frames,
            c.matches,
            c.switches,
            c.misses,
            c.false_positives,
            c.fragmentations
        );
    }
    let reg = &r.registration;
    let _ = writeln!(
        s,
        "\n## Registration (ICP against the true sensor motion)\n"
    );
    let _ = writeln!(
        s,
        "Translation error median {} m, 95th percentile {} m; rotation error median {} rad, 95th percentile {} rad; convergence {} %.",
        num(reg.translation_error.median),
        num(reg.translation_error.p95),
        num(reg.rotation_error.median),
        num(reg.rotation_error.p95),
        pct(reg.convergence_rate)
    );
    let _ = writeln!(
        s,
        "\nThroughput: simulator {:.0} scans/s, detector {:.0} frames/s, wall {:.1} s.",
        r.timing.sim_scans_per_s, r.timing.detector_frames_per_s, r.timing.wall_s
    );
    s
}

/// Writes `report.json`, `roc.svg` and `summary.md` into a staging directory.
pub fn write_report_files(
    staging: &crate::output::StagingDir,
    report: &Report,
    roc_svg: &str,
) -> Result<(), crate::output::OutputError> {
    crate::output::manifest::write_json(&staging.path("report.json"), report)?;
    let svg = staging.path("roc.svg");
    std::fs::write(&svg, roc_svg).map_err(|e| crate::output::OutputError::io(&svg, e))?;
    let md = staging.path("summary.md");
    std::fs::write(&md, summary_markdown(report))
        .map_err(|e| crate::output::OutputError::io(&md, e))
}
