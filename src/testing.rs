//! `urbanscan test`: run the scenarios that state expectations, in parallel, and report
//! each expectation with its measured value; JUnit XML for CI systems.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;
use sim::Scenario;
use sim::scenario::ScenarioError;

use crate::expect::{Check, ExpectationObserver, evaluate};
use crate::plot::xml;
use crate::report::Report;
use crate::run::{RunError, RunOptions, run};

/// The scenario files under `paths`: files as given, directories' `*.ron` files (not
/// recursing), sorted by path within each directory.
pub fn scenario_files(paths: &[PathBuf]) -> std::io::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for path in paths {
        if path.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(path)?
                .filter_map(|entry| entry.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "ron"))
                .collect();
            found.sort();
            files.extend(found);
        } else {
            files.push(path.clone());
        }
    }
    Ok(files)
}

/// Why a scenario file of a test run cannot run.
#[derive(Debug, thiserror::Error)]
pub enum LoadProblem {
    /// The file cannot be read or parsed.
    #[error(transparent)]
    File(ScenarioError),
    /// The file parses, but its scenario (with the parameters it declares set) is invalid.
    #[error(transparent)]
    Invalid(ScenarioError),
    /// No scenario declares this parameter.
    #[error("no scenario declares a parameter `{0}`")]
    Undeclared(String),
}

/// Loads every file ([`crate::defaults::load_template`]), each with those of `overrides`
/// it declares: the scenarios named by their file, or every problem of every file (in
/// file order), then the parameters no file declares (in key order).
pub fn load_scenarios(
    files: &[PathBuf],
    overrides: &BTreeMap<String, f64>,
) -> Result<Vec<(String, Scenario)>, Vec<LoadProblem>> {
    let mut scenarios = Vec::new();
    let mut problems = Vec::new();
    let mut used = BTreeSet::new();
    for file in files {
        let name = file.display().to_string();
        let template = match crate::defaults::load_template(Some(file)) {
            Ok(f) => f.template,
            Err(e) => {
                problems.push(LoadProblem::File(e));
                continue;
            }
        };
        let mine: BTreeMap<String, f64> = overrides
            .iter()
            .filter(|(k, _)| template.defaults().contains_key(*k))
            .map(|(k, v)| (k.clone(), *v))
            .collect();
        used.extend(mine.keys().cloned());
        match template.instantiate(&mine) {
            Ok(s) => scenarios.push((name, s)),
            Err(e) => problems.push(LoadProblem::Invalid(e)),
        }
    }
    problems.extend(
        overrides
            .keys()
            .filter(|k| !used.contains(*k))
            .map(|k| LoadProblem::Undeclared(k.clone())),
    );
    if problems.is_empty() {
        Ok(scenarios)
    } else {
        Err(problems)
    }
}

/// The outcome of one scenario's expectations.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioResult {
    /// The file.
    pub file: String,
    /// The scenario's name.
    pub scenario: String,
    /// Frames run (0 when skipped).
    pub frames: u64,
    /// Wall time of its run, seconds.
    pub wall_s: f64,
    /// One check per expectation (empty: skipped, the scenario states none).
    pub checks: Vec<Check>,
}

impl ScenarioResult {
    /// True when every expectation holds.
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }
}

/// Runs one scenario and measures its expectations (none: not run).
pub fn test_scenario(
    file: &str,
    scenario: &Scenario,
    options: &RunOptions,
) -> Result<ScenarioResult, RunError> {
    if scenario.expect.is_empty() {
        return Ok(ScenarioResult {
            file: file.to_string(),
            scenario: scenario.name.clone(),
            frames: 0,
            wall_s: 0.0,
            checks: Vec::new(),
        });
    }
    let start = Instant::now();
    let mut observer = ExpectationObserver::default();
    let outcome = run(scenario, options, &mut observer)?;
    let report = Report::new(&outcome, &options.detector);
    let checks = evaluate(scenario, &report, &observer, &outcome.registration);
    Ok(ScenarioResult {
        file: file.to_string(),
        scenario: scenario.name.clone(),
        frames: outcome.frames,
        wall_s: start.elapsed().as_secs_f64(),
        checks,
    })
}

/// Runs every scenario in parallel (rayon); results in the order given.
pub fn test_all(
    scenarios: &[(String, Scenario)],
    options: &RunOptions,
) -> Vec<Result<ScenarioResult, RunError>> {
    scenarios
        .par_iter()
        .map(|(file, scenario)| test_scenario(file, scenario, options))
        .collect()
}

/// The pass/fail table: one row per expectation, the measured value beside its bound.
pub fn table(results: &[ScenarioResult]) -> String {
    let mut out = format!(
        "{:<28} {:<44} {:>10} {:<22} {}\n",
        "scenario", "expectation", "measured", "bound", "result"
    );
    for result in results {
        if result.checks.is_empty() {
            out.push_str(&format!(
                "{:<28} {:<44} {:>10} {:<22} skipped\n",
                result.scenario, "(no expectations)", "", ""
            ));
        }
        for check in &result.checks {
            let measured = check
                .measured
                .map_or_else(|| "n/a".to_string(), |m| format!("{m:.4}"));
            out.push_str(&format!(
                "{:<28} {:<44} {:>10} {:<22} {}\n",
                result.scenario,
                check.expectation,
                measured,
                check.bound,
                if check.passed { "pass" } else { "FAIL" }
            ));
        }
    }
    out
}

/// One line per failed expectation saying why: `scenario: expectation: detail`.
pub fn failures(results: &[ScenarioResult]) -> String {
    let mut out = String::new();
    for result in results {
        for check in result.checks.iter().filter(|c| !c.passed) {
            out.push_str(&format!(
                "FAIL {}: {} {}: {}\n",
                result.scenario, check.expectation, check.bound, check.detail
            ));
        }
    }
    out
}

/// JUnit XML: a test suite per scenario, a test case per expectation (a scenario without
/// expectations is one skipped case).
pub fn junit(results: &[ScenarioResult]) -> String {
    let cases = |r: &ScenarioResult| r.checks.len().max(1);
    let tests: usize = results.iter().map(cases).sum();
    let failures: usize = results
        .iter()
        .map(|r| r.checks.iter().filter(|c| !c.passed).count())
        .sum();
    let skipped = results.iter().filter(|r| r.checks.is_empty()).count();
    let time: f64 = results.iter().map(|r| r.wall_s).sum();
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str(&format!(
        "<testsuites name=\"urbanscan\" tests=\"{tests}\" failures=\"{failures}\" errors=\"0\" skipped=\"{skipped}\" time=\"{time:.3}\">\n"
    ));
    for result in results {
        let failed = result.checks.iter().filter(|c| !c.passed).count();
        out.push_str(&format!(
            "  <testsuite name=\"{}\" file=\"{}\" tests=\"{}\" failures=\"{failed}\" errors=\"0\" skipped=\"{}\" time=\"{:.3}\">\n",
            xml(&result.scenario),
            xml(&result.file),
            cases(result),
            usize::from(result.checks.is_empty()),
            result.wall_s
        ));
        if result.checks.is_empty() {
            out.push_str(&format!(
                "    <testcase classname=\"{}\" name=\"expectations\"><skipped message=\"no expectations\"/></testcase>\n",
                xml(&result.scenario)
            ));
        }
        for check in &result.checks {
            let name = format!("{} {}", check.expectation, check.bound);
            if check.passed {
                out.push_str(&format!(
                    "    <testcase classname=\"{}\" name=\"{}\"><system-out>{}</system-out></testcase>\n",
                    xml(&result.scenario),
                    xml(&name),
                    xml(&check.detail)
                ));
            } else {
                out.push_str(&format!(
                    "    <testcase classname=\"{}\" name=\"{}\"><failure message=\"{}\" type=\"expectation\"/></testcase>\n",
                    xml(&result.scenario),
                    xml(&name),
                    xml(&check.detail)
                ));
            }
        }
        out.push_str("  </testsuite>\n");
    }
    out.push_str("</testsuites>\n");
    out
}

/// Writes a file whole or not at all ([`crate::output::write_atomically`]; here for the
/// JUnit report's callers).
pub use crate::output::write_atomically;

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn parameters_apply_where_declared_and_every_problem_is_reported() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
        let files = [dir.join("speed-sweep.ron"), dir.join("default-street.ron")];
        let set = BTreeMap::from([("target.speed".to_owned(), 3.0)]);
        let loaded = load_scenarios(&files, &set).unwrap();
        assert_eq!(loaded.len(), 2);
        assert_eq!(loaded[0].0, files[0].display().to_string());
        assert_eq!(loaded[0].1.params.get("target.speed"), Some(&3.0));

        let missing = dir.join("no-such-file.ron");
        let set = BTreeMap::from([("nothing.here".to_owned(), 1.0)]);
        let problems = load_scenarios(&[missing, files[0].clone()], &set).unwrap_err();
        assert!(
            matches!(
                problems.as_slice(),
                [LoadProblem::File(_), LoadProblem::Undeclared(k)] if k == "nothing.here"
            ),
            "{problems:?}"
        );
    }
}
