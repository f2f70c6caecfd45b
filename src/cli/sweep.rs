//! `urbanscan sweep`: ego and target speeds (and scan rates) swept over a template.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::ProgressStyle;
use urbanscan::sweep::{SweepAxis, SweepError, unswept_message};

use super::args::{ConfigArg, DurationArg, SetArg, parse_shard_arg, run_options, sweep_values};
use super::{file_names, progress_bar};

#[derive(Args)]
#[command(
    mut_arg("duration", |a| a.help("Simulated duration of each run, seconds (overrides the template's)")),
    mut_arg("set", |a| a.help("Set another template parameter: KEY=VALUE, repeatable")),
)]
pub struct SweepArgs {
    /// The template: a scenario using `$ego.speed`, `$target.speed` (m/s) and, to sweep
    /// scan rates, `$sensor.scan_rate` (Hz).
    scenario: PathBuf,
    /// Ego speeds, km/h: start:stop:step (stop included) or a comma list.
    #[arg(long)]
    ego_speed: String,
    /// Target speeds, km/h: start:stop:step or a comma list.
    #[arg(long)]
    target_speed: String,
    /// Scan rates, Hz, comma list (the LMS200 allows 75/k).
    #[arg(long)]
    scan_rate: Option<String>,
    /// Seeds per cell: the template's seed and the N - 1 after it.
    #[arg(long, allow_negative_numbers = true, default_value_t = 1)]
    seeds: u64,
    #[command(flatten)]
    duration: DurationArg,
    #[command(flatten)]
    set: SetArg,
    #[command(flatten)]
    config: ConfigArg,
    /// Breakdown bound: probabilistic TPR below this.
    #[arg(long, default_value_t = 0.8)]
    tpr_bound: f64,
    /// Breakdown bound: 95th-percentile registration error above this, metres.
    #[arg(long, default_value_t = 0.3)]
    registration_bound: f64,
    /// Cast all beams of a scan at once (an idealised scanner, to show the effect of
    /// the LMS200's per-beam timing).
    #[arg(long)]
    simultaneous_beams: bool,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Run only the cells whose grid index is I modulo N (I/N, I < N); jobs of a
    /// cluster job array share the directory (docs/cluster.md).
    #[arg(long, value_parser = parse_shard_arg)]
    shard: Option<(usize, usize)>,
    /// Output directory (kept between runs: it holds the cache).
    #[arg(long)]
    out: PathBuf,
}

/// A library error, a swept axis named by its flag.
fn flag_error(e: SweepError) -> anyhow::Error {
    match e {
        SweepError::Unswept { template, axis } => {
            let flag = match axis {
                SweepAxis::EgoSpeed => "--ego-speed",
                SweepAxis::TargetSpeed => "--target-speed",
                SweepAxis::ScanRate => "--scan-rate",
            };
            anyhow::Error::msg(unswept_message(&template, flag, axis.param()))
        }
        other => other.into(),
    }
}

pub fn run(args: SweepArgs) -> Result<()> {
    let mut plan = urbanscan::sweep::SweepPlan {
        ego_speeds_kmh: sweep_values(&args.ego_speed, "--ego-speed")?,
        target_speeds_kmh: sweep_values(&args.target_speed, "--target-speed")?,
        scan_rates_hz: match &args.scan_rate {
            Some(text) => sweep_values(text, "--scan-rate")?,
            None => Vec::new(),
        },
        seeds: Vec::new(),
        overrides: args.set.overrides()?,
        simultaneous_beams: args.simultaneous_beams,
        tpr_bound: args.tpr_bound,
        registration_bound_m: args.registration_bound,
    };
    let (scenario, out, shard) = (args.scenario.as_path(), args.out.as_path(), args.shard);
    if args.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    if !(0.0..=1.0).contains(&plan.tpr_bound) {
        bail!("--tpr-bound must be in [0, 1], got {}", plan.tpr_bound);
    }
    if !(plan.registration_bound_m.is_finite() && plan.registration_bound_m > 0.0) {
        bail!(
            "--registration-bound must be a positive distance, got {}",
            plan.registration_bound_m
        );
    }
    // The template's own seed, with its defaults: the first seed of every cell.
    let (base, text) = urbanscan::defaults::load_scenario(Some(scenario), &plan.overrides)?;
    let name = scenario.display().to_string();
    plan.seeds = (0..args.seeds).map(|i| base.seed.wrapping_add(i)).collect();
    let options = run_options(None, &args.duration, &args.config)?;
    urbanscan::output::create_dir_all(out)?;
    let cells =
        plan.ego_speeds_kmh.len() * plan.target_speeds_kmh.len() * plan.scan_rates_hz.len().max(1);
    let mine = (0..cells)
        .filter(|&i| urbanscan::output::shared::owns(shard, i))
        .count();
    let bar = progress_bar(mine as u64);
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} sweep [{bar:40}] {pos}/{len} cells, {elapsed} elapsed, ETA {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let result = pool
        .install(|| {
            urbanscan::sweep::sweep(&text, &name, &plan, &options, out, shard, &|done, _| {
                bar.set_position(done)
            })
        })
        .map_err(flag_error)?;
    bar.finish_and_clear();
    let (results, written) =
        pool.install(|| urbanscan::sweep::write_outputs(out, &result, &plan))?;
    for line in urbanscan::sweep::limits(&results.rows, &results.missing, &plan) {
        println!("{line}");
    }
    println!(
        "{} cells ({} from the cache) in {:.1} s -> {}{}",
        result.rows.len(),
        result.cached,
        result.wall_s,
        file_names(&written),
        if results.complete {
            String::new()
        } else {
            format!(
                " (incomplete: {} of {} cells missing)",
                results.missing.len(),
                result.grid.len()
            )
        }
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unswept_axis_is_named_by_its_flag() {
        let e = SweepError::Unswept {
            template: "t.ron".into(),
            axis: SweepAxis::ScanRate,
        };
        assert!(
            e.to_string().contains("a sweep over the scan rates needs"),
            "{e}"
        );
        assert_eq!(
            flag_error(e).to_string(),
            "t.ron: a sweep over --scan-rate needs the template to declare the parameter \
             `sensor.scan_rate` in `params` and use it as `$sensor.scan_rate` (see scenarios/speed-sweep.ron)"
        );
    }
}
