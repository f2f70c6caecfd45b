//! `urbanscan sweep`: how fast may the ego and the targets move before detection breaks?
//!
//! A sweep runs one scenario template over a grid of ego speeds × target speeds (× scan
//! rates), every cell over the same seeds, through the whole loop (simulate, detect,
//! score). The swept values reach the scenario through its parameters (`$ego.speed`,
//! `$target.speed` in m/s, `$sensor.scan_rate` in Hz; the command line takes km/h), so a
//! template must use every parameter that is swept.
//!
//! Cells run in parallel (rayon), each cell's seeds in order inside it, and every cell is
//! independent and deterministic: the rows are the same whatever the thread count. A
//! finished cell is cached in `DIR/cache/` under a hash of everything that determines it
//! (the template's text, the parameter values, seeds, duration, sensor timing, detector
//! configuration, program version), so an interrupted sweep resumes where it stopped.
//! Timings go to `timing.json` only: `results.csv` and `results.json` compare byte for
//! byte between runs.
//!
//! With `--shard I/N` a run does only the cells whose grid index is `I` modulo `N`; every
//! run then rewrites the top-level files from all the cells present in the cache, whoever
//! ran them ([`crate::output::shared`]), listing the absent ones as missing. N jobs
//! writing into one directory give the files of one unsharded run, byte for byte.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use sim::SimOptions;
use sim::scenario::Template;

use crate::eval::merge_outcomes;
use crate::output::OutputError;
use crate::output::shared::{self, SharedDir};
use crate::report::{Report, SchemeReport};
use crate::run::{self, NoObserver, RunOptions};

/// The parameter an ego speed reaches the template through, m/s.
pub const EGO_SPEED: &str = "ego.speed";
/// The parameter a target speed reaches the template through, m/s.
pub const TARGET_SPEED: &str = "target.speed";
/// The parameter a scan rate reaches the template through, Hz.
pub const SCAN_RATE: &str = "sensor.scan_rate";

/// An axis of the sweep grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SweepAxis {
    /// [`SweepPlan::ego_speeds_kmh`], through [`EGO_SPEED`].
    EgoSpeed,
    /// [`SweepPlan::target_speeds_kmh`], through [`TARGET_SPEED`].
    TargetSpeed,
    /// [`SweepPlan::scan_rates_hz`], through [`SCAN_RATE`].
    ScanRate,
}

impl SweepAxis {
    /// The template parameter the axis's values reach the template through.
    pub fn param(self) -> &'static str {
        match self {
            SweepAxis::EgoSpeed => EGO_SPEED,
            SweepAxis::TargetSpeed => TARGET_SPEED,
            SweepAxis::ScanRate => SCAN_RATE,
        }
    }

    /// What the axis sweeps, for messages.
    pub fn name(self) -> &'static str {
        match self {
            SweepAxis::EgoSpeed => "the ego speeds",
            SweepAxis::TargetSpeed => "the target speeds",
            SweepAxis::ScanRate => "the scan rates",
        }
    }
}

/// The message of [`SweepError::Unswept`] with `axis` naming the axis (a name, or the
/// option that sets it).
pub fn unswept_message(template: &str, axis: &str, param: &str) -> String {
    format!(
        "{template}: a sweep over {axis} needs the template to declare the parameter \
         `{param}` in `params` and use it as `${param}` (see scenarios/speed-sweep.ron)"
    )
}

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The template does not fit the sweep.
    #[error("{0}")]
    Template(String),
    /// The template does not declare, or does not use, the parameter of a swept axis.
    #[error("{}", unswept_message(template, axis.name(), axis.param()))]
    Unswept {
        /// The template's name.
        template: String,
        /// The axis.
        axis: SweepAxis,
    },
    /// The scenario of a cell is invalid.
    #[error("cell ego {ego} km/h, target {target} km/h{rate}: {source}")]
    Cell {
        /// Ego speed, km/h.
        ego: f64,
        /// Target speed, km/h.
        target: f64,
        /// The scan rate, for the message.
        rate: String,
        /// The cause.
        source: Box<sim::scenario::ScenarioError>,
    },
    /// A run failed.
    #[error(transparent)]
    Run(#[from] run::RunError),
    /// Reading or writing the cache or the outputs failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing the cache or the outputs failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// What to sweep.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    /// Ego speeds, km/h.
    pub ego_speeds_kmh: Vec<f64>,
    /// Target speeds, km/h.
    pub target_speeds_kmh: Vec<f64>,
    /// Scan rates, Hz (empty: the template's own).
    pub scan_rates_hz: Vec<f64>,
    /// Seeds of every cell.
    pub seeds: Vec<u64>,
    /// Other parameters set in every cell (`--set`).
    pub overrides: BTreeMap<String, f64>,
    /// Cast every beam of a scan at its first beam's time (an idealised scanner).
    pub simultaneous_beams: bool,
    /// A cell breaks down when its probabilistic TPR is below this.
    pub tpr_bound: f64,
    /// ... or its 95th-percentile registration error above this, metres.
    pub registration_bound_m: f64,
}

/// The rates of one scheme in one cell (`None`: undefined, such as a TPR without moving
/// objects).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SchemeFigures {
    /// True positive rate.
    pub tpr: Option<f64>,
    /// False positive rate.
    pub fpr: Option<f64>,
    /// Area under the ROC curve.
    pub auc: Option<f64>,
}

impl SchemeFigures {
    fn of(report: &SchemeReport) -> SchemeFigures {
        SchemeFigures {
            tpr: report.rates.tpr,
            fpr: report.rates.fpr,
            auc: report.auc,
        }
    }
}

/// One cell of the grid, over all its seeds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// Ego speed, km/h.
    pub ego_speed_kmh: f64,
    /// Target speed, km/h.
    pub target_speed_kmh: f64,
    /// Scan rate, Hz.
    pub scan_rate_hz: f64,
    /// Frames over all seeds.
    pub frames: u64,
    /// Ground-truth moving object-frames.
    pub moving_objects: u64,
    /// NIS gating.
    pub probabilistic: SchemeFigures,
    /// Displacement threshold.
    pub deterministic: SchemeFigures,
    /// Median registration error, metres.
    pub registration_median_m: Option<f64>,
    /// 95th-percentile registration error, metres.
    pub registration_p95_m: Option<f64>,
    /// Fraction of registrations whose ICP converged.
    pub icp_convergence_rate: Option<f64>,
    /// Median distance the sensor moves during one sweep (the motion distortion), m.
    pub motion_distortion_m: Option<f64>,
}

impl SweepRow {
    /// True when detection holds in this cell: TPR at or above the bound (undefined
    /// counts as holding: there was nothing to detect) and registration within its bound.
    pub fn holds(&self, plan: &SweepPlan) -> bool {
        self.detection_holds(plan) && self.registration_holds(plan)
    }

    /// TPR at or above the bound, or undefined.
    pub fn detection_holds(&self, plan: &SweepPlan) -> bool {
        self.probabilistic.tpr.is_none_or(|t| t >= plan.tpr_bound)
    }

    /// Registration error p95 within its bound, or undefined.
    pub fn registration_holds(&self, plan: &SweepPlan) -> bool {
        self.registration_p95_m
            .is_none_or(|e| e <= plan.registration_bound_m)
    }
}

/// Where a cell is in the grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepCell {
    /// Ego speed, km/h.
    pub ego_speed_kmh: f64,
    /// Target speed, km/h.
    pub target_speed_kmh: f64,
    /// Scan rate, Hz.
    pub scan_rate_hz: f64,
}

impl SweepCell {
    pub(crate) fn of(row: &SweepRow) -> SweepCell {
        SweepCell {
            ego_speed_kmh: row.ego_speed_kmh,
            target_speed_kmh: row.target_speed_kmh,
            scan_rate_hz: row.scan_rate_hz,
        }
    }
}

/// What one run of a sweep did: the cells of its shard, run or taken from the cache.
#[derive(Clone, Debug)]
pub struct SweepResult {
    /// Every cell of the grid with its cache key, in grid order (scan rates, then ego
    /// speeds, then target speeds, as given).
    pub grid: Vec<(SweepCell, String)>,
    /// The rows of this run's cells (its shard; every cell without `--shard`), grid order.
    pub rows: Vec<SweepRow>,
    /// Of those, taken from the cache.
    pub cached: usize,
    /// Wall time of every cell of this run, seconds (0 for cached ones), in row order.
    pub cell_wall_s: Vec<f64>,
    /// Wall time of the sweep, seconds.
    pub wall_s: f64,
    /// The shard `(I, N)` this run did, if any.
    pub shard: Option<(usize, usize)>,
}

/// The sweep's results as the directory holds them: the cells present in the cache,
/// whichever run made them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepResults {
    /// The rows of the cells present, in grid order.
    pub rows: Vec<SweepRow>,
    /// Every cell of the grid is present.
    pub complete: bool,
    /// The cells absent (not run yet, or by a shard not finished), in grid order.
    pub missing: Vec<SweepCell>,
}

/// The grid's cells in row order: (scan rate or none, ego km/h, target km/h).
fn cells(plan: &SweepPlan) -> Vec<(Option<f64>, f64, f64)> {
    let rates: Vec<Option<f64>> = if plan.scan_rates_hz.is_empty() {
        vec![None]
    } else {
        plan.scan_rates_hz.iter().copied().map(Some).collect()
    };
    let mut out = Vec::new();
    for &rate in &rates {
        for &ego in &plan.ego_speeds_kmh {
            for &target in &plan.target_speeds_kmh {
                out.push((rate, ego, target));
            }
        }
    }
    out
}

/// Checks that the template uses every swept parameter.
fn check_template(template: &Template, plan: &SweepPlan) -> Result<(), SweepError> {
    let mut needed = vec![SweepAxis::EgoSpeed, SweepAxis::TargetSpeed];
    if !plan.scan_rates_hz.is_empty() {
        needed.push(SweepAxis::ScanRate);
    }
    for axis in needed {
        let param = axis.param();
        if !template.defaults().contains_key(param) || !template.uses(param) {
            return Err(SweepError::Unswept {
                template: template.name().to_string(),
                axis,
            });
        }
    }
    Ok(())
}

/// The cache key of a cell: everything that determines its row.
fn cell_key(
    text: &str,
    values: &BTreeMap<String, f64>,
    plan: &SweepPlan,
    options: &RunOptions,
) -> String {
    run_key(
        text,
        values,
        &plan.seeds,
        &[u8::from(plan.simultaneous_beams)],
        options,
    )
}

/// A cache key of runs (the hex SHA-256 of everything that determines them): the
/// program version, the scenario's text and parameter values, the seeds, `extra` bytes
/// of the caller's, the duration, the detector and the scoring settings.
pub(crate) fn run_key(
    text: &str,
    values: &BTreeMap<String, f64>,
    seeds: &[u64],
    extra: &[u8],
    options: &RunOptions,
) -> String {
    let mut hasher = Sha256::new();
    hasher.update(env!("CARGO_PKG_VERSION").as_bytes());
    hasher.update(text.as_bytes());
    for (k, v) in values {
        hasher.update(k.as_bytes());
        hasher.update(v.to_bits().to_le_bytes());
    }
    for seed in seeds {
        hasher.update(seed.to_le_bytes());
    }
    hasher.update(extra);
    hasher.update(format!("{:?}", options.sim.duration).as_bytes());
    hasher.update(
        serde_json::to_string(&options.detector)
            .unwrap_or_default()
            .as_bytes(),
    );
    hasher.update(
        serde_json::to_string(&options.scoring)
            .unwrap_or_default()
            .as_bytes(),
    );
    let digest = hasher.finalize();
    digest.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

fn io_error(path: &Path, source: std::io::Error) -> SweepError {
    SweepError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// The cache directory of a sweep or an evaluation.
pub(crate) const CACHE: &str = "cache";

/// Reads a cached cell: its row, when the file parses and is the cell's.
fn read_cell(cache: &SharedDir, key: &str, cell: &SweepCell) -> Option<SweepRow> {
    let bytes = std::fs::read(cache.file(&format!("{key}.json"))).ok()?;
    let row: SweepRow = serde_json::from_slice(&bytes).ok()?;
    (SweepCell::of(&row) == *cell).then_some(row)
}

/// Runs a sweep of `template` (text and name) into `dir`'s cache: the cells of `shard`
/// (every cell for `None`) that the cache does not hold yet. `progress(done, total)` is
/// called as this run's cells finish.
pub fn sweep(
    text: &str,
    name: &str,
    plan: &SweepPlan,
    options: &RunOptions,
    dir: &Path,
    shard: Option<(usize, usize)>,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<SweepResult, SweepError> {
    let start = Instant::now();
    let template = Template::parse(text, name).map_err(|e| SweepError::Template(e.to_string()))?;
    check_template(&template, plan)?;
    let cells = cells(plan);
    // Every cell's scenario first, so that a bad value stops the sweep before it runs.
    let mut jobs = Vec::with_capacity(cells.len());
    for &(rate, ego, target) in &cells {
        let mut values = plan.overrides.clone();
        values.insert(EGO_SPEED.to_string(), ego / 3.6);
        values.insert(TARGET_SPEED.to_string(), target / 3.6);
        if let Some(rate) = rate {
            values.insert(SCAN_RATE.to_string(), rate);
        }
        let mut scenario = template
            .instantiate(&values)
            .map_err(|source| SweepError::Cell {
                ego,
                target,
                rate: rate.map_or_else(String::new, |r| format!(", {r} Hz")),
                source: Box::new(source),
            })?;
        scenario.sensor.simultaneous_beams |= plan.simultaneous_beams;
        let key = cell_key(text, &values, plan, options);
        jobs.push((rate, ego, target, scenario, key));
    }
    // The template's own scan rate, for the cells of a sweep that does not set one.
    let own_rate = match jobs.first() {
        Some((None, _, _, scenario, _)) => template_rate(scenario, options),
        _ => 0.0,
    };
    let grid: Vec<(SweepCell, String)> = jobs
        .iter()
        .map(|(rate, ego, target, _, key)| {
            let cell = SweepCell {
                ego_speed_kmh: *ego,
                target_speed_kmh: *target,
                scan_rate_hz: rate.unwrap_or(own_rate),
            };
            (cell, key.clone())
        })
        .collect();
    let cache_path = dir.join(CACHE);
    std::fs::create_dir_all(&cache_path).map_err(|e| io_error(&cache_path, e))?;
    let cache = SharedDir::new(&cache_path, None);
    let listing = cache.list()?;
    let mine: Vec<usize> = (0..jobs.len())
        .filter(|&i| shared::owns(shard, i))
        .collect();
    let total = mine.len() as u64;
    let done = AtomicU64::new(0);
    let outcomes: Vec<Result<(SweepRow, bool, f64), SweepError>> = mine
        .par_iter()
        .map(|&i| {
            let ((rate, ego, target, scenario, key), (cell, _)) = jobs
                .get(i)
                .zip(grid.get(i))
                .ok_or_else(|| SweepError::Template(format!("no cell {i}")))?;
            let file = format!("{key}.json");
            let result = match read_cell(&cache, key, cell) {
                Some(row) => Ok((row, true, 0.0)),
                None => {
                    let t = Instant::now();
                    // Temporaries of this cell left by a killed run.
                    cache.remove_leftovers(&listing, &[file.as_str()])?;
                    run_cell(*rate, *ego, *target, scenario, plan, options).and_then(|row| {
                        let json = serde_json::to_vec_pretty(&row).unwrap_or_default();
                        cache.write_shared(&file, &json)?;
                        Ok((row, false, t.elapsed().as_secs_f64()))
                    })
                }
            };
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            result
        })
        .collect();
    let mut rows = Vec::with_capacity(outcomes.len());
    let mut cell_wall_s = Vec::with_capacity(outcomes.len());
    let mut cached = 0;
    for outcome in outcomes {
        let (row, from_cache, wall) = outcome?;
        cached += usize::from(from_cache);
        rows.push(row);
        cell_wall_s.push(wall);
    }
    Ok(SweepResult {
        grid,
        rows,
        cached,
        cell_wall_s,
        wall_s: start.elapsed().as_secs_f64(),
        shard,
    })
}

/// The scan rate of a scenario as the simulator runs it (0 when it cannot start: the
/// cell then fails when it runs).
fn template_rate(scenario: &sim::Scenario, options: &RunOptions) -> f64 {
    sim::Simulator::new(scenario, &options.sim)
        .map(|s| s.scan_rate_hz())
        .unwrap_or(0.0)
}

/// The results of the cells present in `dir`'s cache, in grid order.
pub fn collect(dir: &Path, grid: &[(SweepCell, String)]) -> SweepResults {
    let cache = SharedDir::new(dir.join(CACHE), None);
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    for (cell, key) in grid {
        match read_cell(&cache, key, cell) {
            Some(row) => rows.push(row),
            None => missing.push(*cell),
        }
    }
    SweepResults {
        complete: missing.is_empty(),
        rows,
        missing,
    }
}

/// Runs one cell over every seed, in order.
fn run_cell(
    rate: Option<f64>,
    ego: f64,
    target: f64,
    scenario: &sim::Scenario,
    plan: &SweepPlan,
    options: &RunOptions,
) -> Result<SweepRow, SweepError> {
    let mut outcomes = Vec::with_capacity(plan.seeds.len());
    for &seed in &plan.seeds {
        let opts = RunOptions {
            sim: SimOptions {
                seed: Some(seed),
                ..options.sim.clone()
            },
            ..options.clone()
        };
        outcomes.push(run::run(scenario, &opts, &mut NoObserver)?);
    }
    let merged = merge_outcomes(&scenario.name, &outcomes)
        .ok_or_else(|| SweepError::Template("a sweep needs at least one seed".to_string()))?;
    let report = Report::new(&merged, &options.detector);
    let scan_rate_hz = match rate {
        Some(r) => r,
        None => template_rate(scenario, options),
    };
    Ok(SweepRow {
        ego_speed_kmh: ego,
        target_speed_kmh: target,
        scan_rate_hz,
        frames: report.frames,
        moving_objects: report.moving_objects,
        probabilistic: SchemeFigures::of(&report.probabilistic),
        deterministic: SchemeFigures::of(&report.deterministic),
        registration_median_m: report.registration.translation_error.median,
        registration_p95_m: report.registration.translation_error.p95,
        icp_convergence_rate: report.registration.convergence_rate,
        motion_distortion_m: report.registration.sweep_motion.median,
    })
}

/// `results.csv`: one row per cell; an undefined value is an empty field.
pub fn csv(rows: &[SweepRow]) -> String {
    let mut out = String::from(
        "ego_speed_kmh,target_speed_kmh,scan_rate_hz,frames,moving_objects,\
         tpr_probabilistic,fpr_probabilistic,auc_probabilistic,\
         tpr_deterministic,fpr_deterministic,auc_deterministic,\
         registration_median_m,registration_p95_m,icp_convergence_rate,motion_distortion_m\n",
    );
    let f = |v: Option<f64>| v.map_or_else(String::new, |v| format!("{v}"));
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.ego_speed_kmh,
            r.target_speed_kmh,
            r.scan_rate_hz,
            r.frames,
            r.moving_objects,
            f(r.probabilistic.tpr),
            f(r.probabilistic.fpr),
            f(r.probabilistic.auc),
            f(r.deterministic.tpr),
            f(r.deterministic.fpr),
            f(r.deterministic.auc),
            f(r.registration_median_m),
            f(r.registration_p95_m),
            f(r.icp_convergence_rate),
            f(r.motion_distortion_m),
        );
    }
    out
}

/// The distinct scan rates of the cells, in order of appearance.
pub(crate) fn rates(cells: impl IntoIterator<Item = SweepCell>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for c in cells {
        if !out.contains(&c.scan_rate_hz) {
            out.push(c.scan_rate_hz);
        }
    }
    out
}

/// The limits found, in words, one line per scan rate; with cells `missing`, the limits
/// of the cells present, saying how many are missing.
pub fn limits(rows: &[SweepRow], missing: &[SweepCell], plan: &SweepPlan) -> Vec<String> {
    let mut lines = Vec::new();
    let all = rows
        .iter()
        .map(SweepCell::of)
        .chain(missing.iter().copied());
    for rate in rates(all) {
        let absent = missing.iter().filter(|c| c.scan_rate_hz == rate).count();
        let at: Vec<&SweepRow> = rows.iter().filter(|r| r.scan_rate_hz == rate).collect();
        if at.is_empty() {
            lines.push(format!(
                "at {rate} Hz no cell is present yet ({absent} missing)"
            ));
            continue;
        }
        let incomplete = if absent > 0 {
            format!(
                " ({absent} of {} cells missing: limits of the cells present)",
                absent + at.len()
            )
        } else {
            String::new()
        };
        // Registration: by ego speed, the worst cell over target speeds.
        let mut ego: Vec<f64> = at.iter().map(|r| r.ego_speed_kmh).collect();
        ego.dedup();
        let failing_ego = ego.iter().copied().find(|&e| {
            at.iter()
                .filter(|r| r.ego_speed_kmh == e)
                .any(|r| !r.registration_holds(plan))
        });
        let registration = match failing_ego {
            Some(e) => {
                let last_good = ego
                    .iter()
                    .copied()
                    .filter(|&x| x < e)
                    .fold(None, |_, x| Some(x));
                match last_good {
                    Some(g) => format!(
                        "registration (p95 error <= {} m) holds up to {g} km/h ego speed and fails from {e} km/h",
                        plan.registration_bound_m
                    ),
                    None => format!(
                        "registration (p95 error <= {} m) fails already at {e} km/h ego speed",
                        plan.registration_bound_m
                    ),
                }
            }
            None => format!(
                "registration (p95 error <= {} m) holds over the whole grid (up to {} km/h ego speed)",
                plan.registration_bound_m,
                ego.last().copied().unwrap_or(0.0)
            ),
        };
        // Detection: by target speed, the worst cell over ego speeds (undefined cells hold).
        let mut target: Vec<f64> = at.iter().map(|r| r.target_speed_kmh).collect();
        target.sort_by(f64::total_cmp);
        target.dedup();
        let defined: Vec<f64> = target
            .iter()
            .copied()
            .filter(|&t| {
                at.iter()
                    .any(|r| r.target_speed_kmh == t && r.probabilistic.tpr.is_some())
            })
            .collect();
        let failing_target = defined.iter().copied().find(|&t| {
            at.iter()
                .filter(|r| r.target_speed_kmh == t)
                .any(|r| !r.detection_holds(plan))
        });
        let detection = match (failing_target, defined.first()) {
            (_, None) => "detection TPR is undefined everywhere (no moving target)".to_string(),
            (None, _) => format!(
                "detection TPR stays at or above {} over the whole grid (up to {} km/h target speed)",
                plan.tpr_bound,
                defined.last().copied().unwrap_or(0.0)
            ),
            (Some(t), Some(&first)) if t == first => format!(
                "detection TPR is below {} already at {t} km/h target speed",
                plan.tpr_bound
            ),
            (Some(t), Some(_)) => {
                let last_good = defined
                    .iter()
                    .copied()
                    .filter(|&x| x < t)
                    .fold(None, |_, x| Some(x));
                format!(
                    "detection TPR stays at or above {} up to {} km/h target speed and drops below from {t} km/h",
                    plan.tpr_bound,
                    last_good.unwrap_or(0.0)
                )
            }
        };
        lines.push(format!(
            "at {rate} Hz {registration}; {detection}{incomplete}"
        ));
    }
    lines
}

/// The top-level files of a sweep directory, rewritten by every run.
const TOP_LEVEL: [&str; 6] = [
    "results.csv",
    "results.json",
    "tpr.svg",
    "registration.svg",
    "limits.txt",
    "timing.json",
];

/// Writes `results.csv`, `results.json`, `tpr.svg`, `registration.svg` and `limits.txt`
/// into `dir` from every cell of the grid present in its cache (whichever run made it),
/// again until no cell appeared meanwhile, then this run's `timing.json`; each file whole
/// (temporary, then rename). Returns the results written and the files.
pub fn write_outputs(
    dir: &Path,
    result: &SweepResult,
    plan: &SweepPlan,
) -> Result<(SweepResults, Vec<PathBuf>), SweepError> {
    let top = SharedDir::new(dir, None);
    let cache = SharedDir::new(dir.join(CACHE), None);
    let expected: std::collections::BTreeSet<String> = result
        .grid
        .iter()
        .map(|(_, key)| format!("{key}.json"))
        .collect();
    let cells: Vec<SweepCell> = result.grid.iter().map(|(c, _)| *c).collect();
    let tpr_bound = plan.tpr_bound;
    let reg_bound = plan.registration_bound_m;
    let results = shared::rewrite_top_level(
        &top,
        &TOP_LEVEL,
        &cache,
        &|n| expected.contains(n),
        |_| -> Result<SweepResults, SweepError> {
            let results = collect(dir, &result.grid);
            let json = serde_json::to_string_pretty(&results).unwrap_or_default() + "\n";
            let files = [
                ("results.csv", csv(&results.rows)),
                ("results.json", json),
                (
                    "tpr.svg",
                    crate::plot::heatmap(
                        &format!("Probabilistic TPR (breakdown: TPR < {tpr_bound})"),
                        &cells,
                        &results.rows,
                        &|r| r.probabilistic.tpr,
                        1.0,
                        &|r| r.detection_holds(plan),
                    ),
                ),
                (
                    "registration.svg",
                    crate::plot::heatmap(
                        &format!("Registration error p95, m (breakdown: > {reg_bound} m)"),
                        &cells,
                        &results.rows,
                        &|r| r.registration_p95_m,
                        (2.0 * reg_bound).max(1e-9),
                        &|r| r.registration_holds(plan),
                    ),
                ),
                (
                    "limits.txt",
                    limits(&results.rows, &results.missing, plan).join("\n") + "\n",
                ),
            ];
            for (name, text) in &files {
                top.write_shared(name, text.as_bytes())?;
            }
            Ok(results)
        },
    )?;
    let timing = serde_json::json!({
        "shard": shared::shard_text(result.shard),
        "wall_s": result.wall_s,
        "cells": result.rows.len(),
        "cached": result.cached,
        "cells_per_minute": if result.wall_s > 0.0 {
            (result.rows.len() - result.cached) as f64 * 60.0 / result.wall_s
        } else { 0.0 },
        "cell_wall_s": result.cell_wall_s,
        "threads": rayon::current_num_threads(),
    });
    top.write_shared(
        "timing.json",
        (serde_json::to_string_pretty(&timing).unwrap_or_default() + "\n").as_bytes(),
    )?;
    let paths = TOP_LEVEL.iter().map(|n| dir.join(n)).collect();
    Ok((results, paths))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(ego: f64, target: f64, tpr: Option<f64>, reg: Option<f64>) -> SweepRow {
        let figures = SchemeFigures {
            tpr,
            fpr: Some(0.0),
            auc: None,
        };
        SweepRow {
            ego_speed_kmh: ego,
            target_speed_kmh: target,
            scan_rate_hz: 37.5,
            frames: 10,
            moving_objects: 1,
            probabilistic: figures,
            deterministic: figures,
            registration_median_m: reg,
            registration_p95_m: reg,
            icp_convergence_rate: Some(1.0),
            motion_distortion_m: Some(0.1),
        }
    }

    #[test]
    fn limits_name_the_breakdown() {
        let plan = SweepPlan {
            ego_speeds_kmh: vec![],
            target_speeds_kmh: vec![],
            scan_rates_hz: vec![],
            seeds: vec![1],
            overrides: BTreeMap::new(),
            simultaneous_beams: false,
            tpr_bound: 0.8,
            registration_bound_m: 0.3,
        };
        let rows = vec![
            row(0.0, 0.0, None, Some(0.01)),
            row(0.0, 20.0, Some(0.9), Some(0.01)),
            row(0.0, 40.0, Some(0.5), Some(0.01)),
            row(50.0, 0.0, None, Some(0.2)),
            row(50.0, 20.0, Some(0.85), Some(0.2)),
            row(50.0, 40.0, Some(0.85), Some(0.2)),
            row(100.0, 0.0, None, Some(0.9)),
            row(100.0, 20.0, Some(0.81), Some(0.4)),
            row(100.0, 40.0, Some(0.82), Some(0.4)),
        ];
        let lines = limits(&rows, &[], &plan);
        assert_eq!(lines.len(), 1);
        assert!(
            lines[0].contains("holds up to 50 km/h ego speed and fails from 100 km/h"),
            "{}",
            lines[0]
        );
        assert!(
            lines[0].contains(
                "stays at or above 0.8 up to 20 km/h target speed and drops below from 40 km/h"
            ),
            "{}",
            lines[0]
        );
        // An undefined TPR is an empty CSV field, not 0 or 1.
        let text = csv(&rows[..1]);
        let fields: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(fields[5], "");
        let grid: Vec<SweepCell> = rows.iter().map(SweepCell::of).collect();
        let svg = crate::plot::heatmap("t", &grid, &rows, &|r| r.probabilistic.tpr, 1.0, &|r| {
            r.detection_holds(&plan)
        });
        assert!(svg.contains("n/a") && svg.contains("#d62728"));
        assert!(!svg.contains("missing"));
        // A missing cell is hatched and labelled, never drawn as a value, and draws no
        // boundary; the limits say so.
        let present: Vec<SweepRow> = rows
            .iter()
            .filter(|r| r.ego_speed_kmh != 50.0)
            .cloned()
            .collect();
        let missing: Vec<SweepCell> = grid
            .iter()
            .filter(|c| c.ego_speed_kmh == 50.0)
            .copied()
            .collect();
        let svg = crate::plot::heatmap("t", &grid, &present, &|r| r.probabilistic.tpr, 1.0, &|r| {
            r.detection_holds(&plan)
        });
        assert_eq!(svg.matches(">missing</text>").count(), 3, "{svg}");
        assert_eq!(svg.matches("url(#missing)").count(), 3);
        let lines = limits(&present, &missing, &plan);
        assert!(
            lines[0].ends_with("(3 of 9 cells missing: limits of the cells present)"),
            "{}",
            lines[0]
        );
        let lines = limits(&[], &missing, &plan);
        assert_eq!(lines, ["at 37.5 Hz no cell is present yet (3 missing)"]);
    }
}
