//! `urbanscan eval`: several scenarios and seeds scored together.

use std::ops::Range;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use urbanscan::{eval, report};

use super::args::{ConfigArg, DurationArg, SetArg, parse_seed_range, parse_shard_arg, run_options};
use super::file_names;

#[derive(Args)]
#[command(mut_arg("duration", |a| a.help("Simulated duration, seconds (overrides the scenarios')")))]
pub struct EvalArgs {
    /// Scenario files.
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
    /// Seeds as A..B (B excluded); the scenarios' own seeds when omitted.
    #[arg(long, value_parser = parse_seed_range)]
    seeds: Option<Range<u64>>,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    duration: DurationArg,
    #[command(flatten)]
    config: ConfigArg,
    #[command(flatten)]
    set: SetArg,
    /// Run only the (scenario, seed) pairs whose index is I modulo N (I/N, I < N);
    /// jobs of a cluster job array share the directory (docs/cluster.md).
    #[arg(long, value_parser = parse_shard_arg)]
    shard: Option<(usize, usize)>,
}

pub fn run(args: EvalArgs) -> Result<()> {
    let overrides = args.set.overrides()?;
    let out = args.out.as_path();
    let mut list = Vec::new();
    for p in &args.scenarios {
        list.push(urbanscan::defaults::load_scenario(Some(p), &overrides)?);
    }
    let options = run_options(None, &args.duration, &args.config)?;
    let run = eval::eval_into(out, &list, &overrides, args.seeds, &options, args.shard)?;
    let (ev, files) = eval::write_eval_outputs(out, &run, &options)?;
    println!(
        "{:<28} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "scenario", "frames", "TPR P", "FPR P", "AUC P", "AUC D"
    );
    let f = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.3}"));
    for r in &ev.rows {
        println!(
            "{:<28} {:>8} {:>8} {:>8} {:>8} {:>8}",
            r.scenario,
            r.report.frames,
            f(r.report.probabilistic.rates.tpr),
            f(r.report.probabilistic.rates.fpr),
            f(r.report.probabilistic.auc),
            f(r.report.deterministic.auc)
        );
    }
    if let Some(overall) = &ev.overall {
        print!("{}", report::table_one(overall));
    }
    println!(
        "{} of {} runs done by this job ({} from the cache); wrote {}/{{{}}}{}",
        run.assigned,
        run.pairs.len(),
        run.cached,
        out.display(),
        file_names(&files),
        if ev.complete {
            String::new()
        } else {
            format!(
                " (incomplete: {} of {} runs missing)",
                ev.missing.len(),
                run.pairs.len()
            )
        }
    );
    Ok(())
}
