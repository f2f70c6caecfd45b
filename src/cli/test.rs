//! `urbanscan test`: run the scenarios that state expectations and check them.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use super::args::ScenarioArgs;
use super::{Failure, error_text};

#[derive(Args)]
#[command(
    mut_arg("seed", |a| a.help("Seed (overrides the scenarios')")),
    mut_arg("duration", |a| a.help("Simulated duration, seconds (overrides the scenarios')")),
    mut_arg("set", |a| a.help("Set a parameter in every scenario that declares it: KEY=VALUE, repeatable")),
)]
pub struct TestArgs {
    /// Scenario files or directories (their `*.ron` files).
    #[arg(default_value = "scenarios")]
    paths: Vec<PathBuf>,
    /// Write a JUnit XML report here.
    #[arg(long)]
    junit: Option<PathBuf>,
    #[command(flatten)]
    scenario_args: ScenarioArgs,
}

pub fn run(args: TestArgs) -> Result<(), Failure> {
    let overrides = args.scenario_args.overrides()?;
    let files =
        urbanscan::testing::scenario_files(&args.paths).context("cannot list the scenarios")?;
    if files.is_empty() {
        return Err(Failure::Error(anyhow::anyhow!(
            "no scenario file under the given paths"
        )));
    }
    // Every file must load before anything runs; `--set` applies where declared.
    let mut scenarios = Vec::new();
    let mut errors = Vec::new();
    let mut used = BTreeSet::new();
    for file in &files {
        let name = file.display().to_string();
        let template = match urbanscan::defaults::load_template(Some(file)) {
            Ok(f) => f.template,
            Err(e) => {
                errors.push(error_text(&e.into()));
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
            Err(e) => errors.push(e.to_string()),
        }
    }
    for key in overrides.keys().filter(|k| !used.contains(*k)) {
        errors.push(format!(
            "--set {key}: no scenario declares a parameter `{key}`"
        ));
    }
    if !errors.is_empty() {
        return Err(Failure::Error(anyhow::anyhow!(errors.join("\n"))));
    }
    let options = args.scenario_args.run_options()?;
    let mut results = Vec::new();
    for outcome in urbanscan::testing::test_all(&scenarios, &options) {
        results.push(outcome.map_err(anyhow::Error::from)?);
    }
    print!("{}", urbanscan::testing::table(&results));
    print!("{}", urbanscan::testing::failures(&results));
    if let Some(path) = &args.junit {
        urbanscan::testing::write_atomically(path, &urbanscan::testing::junit(&results))?;
    }
    let checks: usize = results.iter().map(|r| r.checks.len()).sum();
    let failed: usize = results
        .iter()
        .map(|r| r.checks.iter().filter(|c| !c.passed).count())
        .sum();
    let skipped = results.iter().filter(|r| r.checks.is_empty()).count();
    println!(
        "{} scenario(s): {} expectation(s), {} failed; {skipped} scenario(s) without expectations skipped",
        results.len(),
        checks,
        failed
    );
    if failed > 0 {
        Err(Failure::Check(format!(
            "{failed} expectation(s) do not hold"
        )))
    } else {
        Ok(())
    }
}
