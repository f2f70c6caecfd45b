//! `urbanscan simulate`: a scenario's labelled scans (Parquet) and a manifest.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use super::args::{DurationArg, SeedArg, SetArg, sim_options};
use super::progress_bar;

#[derive(Args)]
pub struct SimulateArgs {
    /// Scenario file.
    scenario: PathBuf,
    /// Output directory (replaced when it holds an earlier output).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    duration: DurationArg,
    #[command(flatten)]
    seed: SeedArg,
    #[command(flatten)]
    set: SetArg,
}

pub fn run(args: SimulateArgs) -> Result<()> {
    let overrides = args.set.overrides()?;
    let (sc, text) = urbanscan::defaults::load_scenario(Some(&args.scenario), &overrides)?;
    let opts = sim_options(args.seed.seed, &args.duration)?;
    let bar = progress_bar(0);
    let (dir, manifest) =
        urbanscan::simulate::simulate_to_dir(&sc, &text, &opts, &args.out, |done, total| {
            if done == 1 {
                bar.set_length(total);
            }
            bar.set_position(done);
        })?;
    bar.finish_and_clear();
    println!(
        "{}: {} scans, {} object rows, {} collisions -> {}",
        manifest.scenario,
        manifest.frames,
        manifest.object_rows,
        manifest.collisions,
        dir.display()
    );
    Ok(())
}
