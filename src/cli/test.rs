//! `urbanscan test`: run the scenarios that state expectations and check them.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use urbanscan::testing::LoadProblem;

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
    let scenarios = urbanscan::testing::load_scenarios(&files, &overrides).map_err(|problems| {
        let lines: Vec<String> = problems
            .into_iter()
            .map(|p| match p {
                LoadProblem::File(e) => error_text(&e.into()),
                LoadProblem::Invalid(e) => e.to_string(),
                LoadProblem::Undeclared(key) => {
                    format!("--set {key}: no scenario declares a parameter `{key}`")
                }
            })
            .collect();
        Failure::Error(anyhow::anyhow!(lines.join("\n")))
    })?;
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
