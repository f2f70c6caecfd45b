//! `urbanscan eval`: the scoring of [`crate::run`] aggregated over several scenarios and
//! seeds, run in parallel (rayon). Every (scenario, seed) job is independent and the
//! results are merged in a fixed order, so the figures do not depend on the thread count.
//!
//! Into a directory ([`eval_into`]), every pair's run is stored as it finishes
//! (`cache/<sha256>.json`, under a hash of everything that determines it), and the
//! aggregate files are recomputed from the stored runs present ([`write_eval_outputs`]),
//! whoever made them: a rerun resumes, and `--shard I/N` jobs (pairs whose index is `I`
//! modulo `N`) share the directory ([`crate::output::shared`]).

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sim::{Scenario, SimOptions};

use crate::output::OutputError;
use crate::output::shared::{self, SharedDir};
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
    /// Per-scenario rows, in the order given (scenarios with a run present).
    pub rows: Vec<EvalRow>,
    /// All scenarios and seeds together (`None`: no run present).
    pub overall: Option<Report>,
    /// Every (scenario, seed) pair is present.
    pub complete: bool,
    /// The pairs absent (not run yet, or by a shard not finished), in order.
    pub missing: Vec<EvalPair>,
}

/// One (scenario, seed) pair of an evaluation.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct EvalPair {
    /// The scenario's place in the list, from 0.
    pub index: usize,
    /// Its name.
    pub scenario: String,
    /// The seed.
    pub seed: u64,
}

/// Why an evaluation into a directory failed.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A run failed.
    #[error(transparent)]
    Run(#[from] RunError),
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// A run's record cannot be written as JSON that reads back.
    #[error("{scenario} seed {seed}: the run cannot be stored: {message}")]
    Record {
        /// The scenario.
        scenario: String,
        /// The seed.
        seed: u64,
        /// The cause.
        message: String,
    },
    /// The directory holds something else.
    #[error(
        "{path} is not empty and holds no urbanscan evaluation (no eval.json, report.json or cache/); refusing to write into it"
    )]
    NotOurs {
        /// The directory.
        path: String,
    },
}

/// Merges runs in the order given (the first's scorer settings), timing summed.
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

/// The (scenario, seed) pairs, scenario by scenario, seeds ascending: every seed of
/// `seeds`, or each scenario's own.
fn pairs(scenarios: &[&Scenario], seeds: Option<&Range<u64>>) -> Vec<EvalPair> {
    scenarios
        .iter()
        .enumerate()
        .flat_map(|(index, s)| {
            let seeds: Vec<u64> = match seeds {
                Some(r) => r.clone().collect(),
                None => vec![s.seed],
            };
            seeds.into_iter().map(move |seed| EvalPair {
                index,
                scenario: s.name.clone(),
                seed,
            })
        })
        .collect()
}

/// The report of the runs present (`None`: absent), pairs in order.
fn aggregate(
    names: &[&str],
    runs: Vec<(EvalPair, Option<RunOutcome>)>,
    options: &RunOptions,
) -> EvalReport {
    let mut per: Vec<Vec<RunOutcome>> = vec![Vec::new(); names.len()];
    let mut missing = Vec::new();
    for (pair, outcome) in runs {
        match (outcome, per.get_mut(pair.index)) {
            (Some(o), Some(v)) => v.push(o),
            _ => missing.push(pair),
        }
    }
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for (name, outs) in names.iter().zip(&per) {
        if let Some(m) = merge_outcomes(name, outs) {
            rows.push(EvalRow {
                scenario: (*name).to_string(),
                seeds: outs.iter().map(|o| o.seed).collect(),
                report: Report::new(&m, &options.detector),
            });
            all.push(m);
        }
    }
    EvalReport {
        rows,
        overall: merge_outcomes("all", &all).map(|m| Report::new(&m, &options.detector)),
        complete: missing.is_empty(),
        missing,
    }
}

/// Runs every scenario with every seed of `seeds` (scenario seeds when `seeds` is None)
/// and aggregates the scores.
pub fn eval(
    scenarios: &[Scenario],
    seeds: Option<Range<u64>>,
    options: &RunOptions,
) -> Result<EvalReport, RunError> {
    let list: Vec<&Scenario> = scenarios.iter().collect();
    let jobs: Vec<(usize, u64)> = pairs(&list, seeds.as_ref())
        .iter()
        .map(|p| (p.index, p.seed))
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
    let mut runs = Vec::with_capacity(outcomes.len());
    for (r, &(index, seed)) in outcomes.into_iter().zip(&jobs) {
        let (_, o) = r?;
        let scenario = list.get(index).map_or_else(String::new, |s| s.name.clone());
        runs.push((
            EvalPair {
                index,
                scenario,
                seed,
            },
            Some(o),
        ));
    }
    let names: Vec<&str> = list.iter().map(|s| s.name.as_str()).collect();
    Ok(aggregate(&names, runs, options))
}

/// The stored run of one pair: `cache/<key>.json`.
#[derive(Serialize, Deserialize)]
struct PairRecord {
    /// The cache key it is stored under (checked when read).
    key: String,
    /// The run.
    outcome: RunOutcome,
}

/// What one run of an evaluation into a directory did.
#[derive(Clone, Debug)]
pub struct EvalRun {
    /// Every pair with its cache key, in order.
    pub pairs: Vec<(EvalPair, String)>,
    /// The scenario names, in order.
    pub names: Vec<String>,
    /// The pairs of this run (its shard; all without `--shard`).
    pub assigned: usize,
    /// Of those, found in the cache.
    pub cached: usize,
    /// Wall time of each of this run's pairs, seconds (0 when cached), in order.
    pub pair_wall_s: Vec<f64>,
    /// Wall time of the run, seconds.
    pub wall_s: f64,
    /// The shard `(I, N)` this run did, if any.
    pub shard: Option<(usize, usize)>,
}

/// Files that mark a directory as an evaluation's.
const MARKERS: [&str; 4] = [
    "eval.json",
    "report.json",
    crate::sweep::CACHE,
    "timing.json",
];
/// The top-level files, rewritten by every run.
const TOP_LEVEL: [&str; 5] = [
    "eval.json",
    "report.json",
    "roc.svg",
    "summary.md",
    "timing.json",
];

fn read_record(cache: &SharedDir, key: &str, seed: u64) -> Option<RunOutcome> {
    let bytes = std::fs::read(cache.file(&format!("{key}.json"))).ok()?;
    let record: PairRecord = serde_json::from_slice(&bytes).ok()?;
    (record.key == key && record.outcome.seed == seed).then_some(record.outcome)
}

/// Runs the pairs of `shard` (all for `None`) that `dir`'s cache does not hold yet, each
/// stored as it finishes. `scenarios`: each scenario with its file's text; `overrides`:
/// the `--set` values it was made with. Fails before any work when `dir` exists and holds
/// something else.
pub fn eval_into(
    dir: &Path,
    scenarios: &[(Scenario, String)],
    overrides: &BTreeMap<String, f64>,
    seeds: Option<Range<u64>>,
    options: &RunOptions,
    shard: Option<(usize, usize)>,
) -> Result<EvalRun, EvalError> {
    let start = Instant::now();
    let ours = shared::prepare_dir(dir, &|n| {
        MARKERS.contains(&n) || shared::is_tagged_partial(n, &TOP_LEVEL)
    })?;
    if !ours {
        return Err(EvalError::NotOurs {
            path: dir.display().to_string(),
        });
    }
    let cache_path = dir.join(crate::sweep::CACHE);
    std::fs::create_dir_all(&cache_path).map_err(|e| OutputError::io(&cache_path, e))?;
    let cache = SharedDir::new(&cache_path, None);
    let list: Vec<&Scenario> = scenarios.iter().map(|(s, _)| s).collect();
    let all: Vec<(EvalPair, String)> = pairs(&list, seeds.as_ref())
        .into_iter()
        .map(|pair| {
            let text = scenarios.get(pair.index).map_or("", |(_, t)| t.as_str());
            let key = crate::sweep::run_key(text, overrides, &[pair.seed], b"eval", options);
            (pair, key)
        })
        .collect();
    let listing = cache.list()?;
    let mine: Vec<&(EvalPair, String)> = all
        .iter()
        .enumerate()
        .filter(|(i, _)| shared::owns(shard, *i))
        .map(|(_, p)| p)
        .collect();
    let assigned = mine.len();
    let outcomes: Vec<Result<(bool, f64), EvalError>> = mine
        .into_par_iter()
        .map(|(pair, key)| {
            if read_record(&cache, key, pair.seed).is_some() {
                return Ok((true, 0.0));
            }
            let t = Instant::now();
            let file = format!("{key}.json");
            cache.remove_leftovers(&listing, &[file.as_str()])?;
            let scenario = list.get(pair.index).ok_or(RunError::SimulatorPanicked)?;
            let opts = RunOptions {
                sim: SimOptions {
                    seed: Some(pair.seed),
                    ..options.sim.clone()
                },
                ..options.clone()
            };
            let outcome = run::run(scenario, &opts, &mut NoObserver)?;
            let record = PairRecord {
                key: key.clone(),
                outcome,
            };
            let bad = |message: String| EvalError::Record {
                scenario: pair.scenario.clone(),
                seed: pair.seed,
                message,
            };
            let mut json = serde_json::to_vec(&record).map_err(|e| bad(e.to_string()))?;
            json.push(b'\n');
            // What cannot be read back (a non-finite number) is an error, not a pair that
            // stays missing.
            serde_json::from_slice::<PairRecord>(&json).map_err(|e| bad(e.to_string()))?;
            cache.write_shared(&file, &json)?;
            Ok((false, t.elapsed().as_secs_f64()))
        })
        .collect();
    let mut cached = 0;
    let mut pair_wall_s = Vec::with_capacity(outcomes.len());
    for o in outcomes {
        let (from_cache, wall) = o?;
        cached += usize::from(from_cache);
        pair_wall_s.push(wall);
    }
    Ok(EvalRun {
        pairs: all,
        names: list.iter().map(|s| s.name.clone()).collect(),
        assigned,
        cached,
        pair_wall_s,
        wall_s: start.elapsed().as_secs_f64(),
        shard,
    })
}

/// The report of the runs present in `dir`'s cache, whichever job made them.
pub fn collect(dir: &Path, run: &EvalRun, options: &RunOptions) -> EvalReport {
    let cache = SharedDir::new(dir.join(crate::sweep::CACHE), None);
    let runs = run
        .pairs
        .iter()
        .map(|(pair, key)| (pair.clone(), read_record(&cache, key, pair.seed)))
        .collect();
    let names: Vec<&str> = run.names.iter().map(String::as_str).collect();
    aggregate(&names, runs, options)
}

fn pretty_json<T: Serialize>(value: &T) -> Result<Vec<u8>, OutputError> {
    let mut text = serde_json::to_vec_pretty(value).map_err(|source| OutputError::Json {
        path: "eval.json".into(),
        source,
    })?;
    text.push(b'\n');
    Ok(text)
}

/// Writes `eval.json`, and for the overall figures `report.json`, `roc.svg` and
/// `summary.md`, into `dir` from every run present in its cache, again until no run
/// appeared meanwhile, then this run's `timing.json`; each file whole (temporary, then
/// rename). Returns the report written and the files.
pub fn write_eval_outputs(
    dir: &Path,
    run: &EvalRun,
    options: &RunOptions,
) -> Result<(EvalReport, Vec<PathBuf>), EvalError> {
    let top = SharedDir::new(dir, None);
    let cache = SharedDir::new(dir.join(crate::sweep::CACHE), None);
    let expected: std::collections::BTreeSet<String> = run
        .pairs
        .iter()
        .map(|(_, key)| format!("{key}.json"))
        .collect();
    let (report, mut files) = shared::rewrite_top_level(
        &top,
        &TOP_LEVEL,
        &cache,
        &|n| expected.contains(n),
        |_| -> Result<_, EvalError> {
            let report = collect(dir, run, options);
            top.write_shared("eval.json", &pretty_json(&report)?)?;
            let mut files = vec![dir.join("eval.json")];
            let overall_files = ["report.json", "roc.svg", "summary.md"];
            match &report.overall {
                Some(overall) => {
                    top.write_shared("report.json", &pretty_json(overall)?)?;
                    top.write_shared(
                        "roc.svg",
                        roc_plot("ROC: all scenarios", overall).as_bytes(),
                    )?;
                    top.write_shared(
                        "summary.md",
                        crate::report::summary_markdown(overall).as_bytes(),
                    )?;
                    files.extend(overall_files.iter().map(|n| dir.join(n)));
                }
                // Nothing present: no overall figures (none of an earlier evaluation).
                None => {
                    for name in overall_files {
                        top.remove(name)?;
                    }
                }
            }
            Ok((report, files))
        },
    )?;
    let timing = serde_json::json!({
        "shard": shared::shard_text(run.shard),
        "pairs": run.assigned,
        "cached": run.cached,
        "pair_wall_s": run.pair_wall_s,
        "wall_s": run.wall_s,
        "threads": rayon::current_num_threads(),
    });
    top.write_shared("timing.json", &pretty_json(&timing)?)?;
    files.push(dir.join("timing.json"));
    Ok((report, files))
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
                label: "probabilistic",
                colour: "#1f77b4",
                points: &r.probabilistic.roc,
                working_point: wp(&r.probabilistic),
                auc: r.probabilistic.auc,
            },
            crate::plot::Curve {
                label: "deterministic (displacement)",
                colour: "#d62728",
                points: &r.deterministic.roc,
                working_point: wp(&r.deterministic),
                auc: r.deterministic.auc,
            },
        ],
    )
}
