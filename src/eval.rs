//! `urbanscan eval`: the scoring of [`crate::run`] aggregated over several scenarios and
//! seeds, run in parallel (rayon). Every (scenario, seed) job is independent and the
//! results are merged in a fixed order, so the figures do not depend on the thread count.

use std::ops::Range;

use rayon::prelude::*;
use serde::Serialize;
use sim::{Scenario, SimOptions};

use crate::report::{Report, SchemeReport};
use crate::run::{self, NoObserver, RegistrationStats, RunError, RunOptions, RunOutcome, Timing};

/// One row of an evaluation: a scenario over all its seeds.
#[derive(Clone, Debug, Serialize)]
pub struct EvalRow {
    /// Scenario name.
    pub scenario: String,
    /// Seeds run.
    pub seeds: Vec<u64>,
    /// The aggregated report of this scenario.
    pub report: Report,
}

/// `eval.json`.
#[derive(Clone, Debug, Serialize)]
pub struct EvalReport {
    /// Per-scenario rows, in the order given.
    pub rows: Vec<EvalRow>,
    /// All scenarios and seeds together.
    pub overall: Report,
}

pub fn merge_outcomes(name: &str, outcomes: &[RunOutcome]) -> Option<RunOutcome> {
    let first = outcomes.first()?;
    let mut acc = first.clone();
    acc.scenario = name.to_string();
    let mut reg = RegistrationStats::default();
    reg.merge(&first.registration);
    for o in outcomes.iter().skip(1) {
        acc.scorer.merge(&o.scorer);
        reg.merge(&o.registration);
        acc.frames += o.frames;
        acc.collisions += o.collisions;
        acc.timing.wall_s += o.timing.wall_s;
    }
    acc.registration = reg;
    acc.timing = Timing {
        sim_scans_per_s: 0.0,
        detector_frames_per_s: 0.0,
        wall_s: acc.timing.wall_s,
    };
    Some(acc)
}

/// Runs every scenario with every seed of `seeds` (scenario seeds when `seeds` is None)
/// and aggregates the scores.
pub fn eval(
    scenarios: &[Scenario],
    seeds: Option<Range<u64>>,
    options: &RunOptions,
) -> Result<EvalReport, RunError> {
    let jobs: Vec<(usize, u64)> = scenarios
        .iter()
        .enumerate()
        .flat_map(|(i, s)| {
            let seeds: Vec<u64> = match &seeds {
                Some(r) => r.clone().collect(),
                None => vec![s.seed],
            };
            seeds.into_iter().map(move |seed| (i, seed))
        })
        .collect();
    let outcomes: Vec<Result<(usize, RunOutcome), RunError>> = jobs
        .par_iter()
        .map(|&(i, seed)| {
            let scenario = scenarios.get(i).ok_or(RunError::SimulatorPanicked)?;
            let opts = RunOptions {
                sim: SimOptions {
                    seed: Some(seed),
                    ..options.sim.clone()
                },
                ..options.clone()
            };
            run::run(scenario, &opts, &mut NoObserver).map(|o| (i, o))
        })
        .collect();
    let mut per: Vec<Vec<RunOutcome>> = vec![Vec::new(); scenarios.len()];
    for r in outcomes {
        let (i, o) = r?;
        if let Some(v) = per.get_mut(i) {
            v.push(o);
        }
    }
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for (s, outs) in scenarios.iter().zip(&per) {
        if let Some(m) = merge_outcomes(&s.name, outs) {
            rows.push(EvalRow {
                scenario: s.name.clone(),
                seeds: outs.iter().map(|o| o.seed).collect(),
                report: Report::new(&m, &options.detector),
            });
            all.push(m);
        }
    }
    let overall = merge_outcomes("all", &all).ok_or(RunError::SimulatorPanicked)?;
    Ok(EvalReport {
        rows,
        overall: Report::new(&overall, &options.detector),
    })
}

/// The ROC plot of a report's two schemes.
pub fn roc_plot(title: &str, r: &Report) -> String {
    // The working point on the curve drawn (no occlusion checking), at the working threshold.
    let wp = |s: &SchemeReport| {
        s.roc
            .iter()
            .find(|p| p[2] == s.threshold)
            .map(|p| (p[0], p[1]))
    };
    crate::plot::roc_svg(
        title,
        &[
            crate::plot::Curve {
                label: "probabilistic (NIS gate)",
                colour: "#1f77b4",
                points: &r.probabilistic.roc,
                working_point: wp(&r.probabilistic),
                auc: r.probabilistic.auc,
            },
            crate::plot::Curve {
                label: "deterministic (0.3 m)",
                colour: "#d62728",
                points: &r.deterministic.roc,
                working_point: wp(&r.deterministic),
                auc: r.deterministic.auc,
            },
        ],
    )
}
