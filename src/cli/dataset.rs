//! `urbanscan dataset`: many scenarios simulated into a sharded, split dataset.

use std::io::IsTerminal;
use std::ops::Range;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use urbanscan::dataset::{DatasetOptions, Formats, Source, Split};

use super::args::{
    DurationArg, GeneratorKind, SetArg, parse_blocks, parse_dataset_formats, parse_dataset_split,
    parse_seed_range, parse_shard_arg,
};

#[derive(Args)]
#[command(
    mut_arg("duration", |a| a.help("Simulated duration of every scenario, seconds (overrides the scenarios')")),
    mut_arg("set", |a| a.help("Set a parameter of the scenario files (`$name` in them): KEY=VALUE, repeatable")),
)]
pub struct DatasetArgs {
    /// Generate the scenarios: `city`, one procedurally generated city per seed.
    #[arg(long, value_enum, requires = "seeds", conflicts_with = "scenarios")]
    generator: Option<GeneratorKind>,
    /// Seeds as A..B (B excluded), with --generator.
    #[arg(long, value_parser = parse_seed_range)]
    seeds: Option<Range<u64>>,
    /// Blocks as WxH (1 to 30 each), with --generator.
    #[arg(long, default_value = "4x4", value_parser = parse_blocks)]
    blocks: (usize, usize),
    /// Traffic level, with --generator: none, light, medium or heavy.
    #[arg(long, default_value = "medium")]
    traffic: sim::generate::Traffic,
    /// Scenario files (instead of --generator), each with its own seed.
    #[arg(long, num_args = 1.., required_unless_present = "generator")]
    scenarios: Vec<PathBuf>,
    /// The dataset directory (created; may already hold this dataset, in part).
    #[arg(long)]
    out: PathBuf,
    /// Most frames per Parquet shard.
    #[arg(long, default_value_t = urbanscan::dataset::DEFAULT_FRAMES_PER_SHARD)]
    frames_per_shard: usize,
    /// Build only the scenarios whose index is I modulo N (I/N, I < N).
    #[arg(long, value_parser = parse_shard_arg)]
    shard: Option<(usize, usize)>,
    /// Files per scenario: parquet, mcap, or parquet,mcap.
    #[arg(long = "format", default_value = "parquet", value_parser = parse_dataset_formats)]
    formats: Formats,
    /// Fractions of the scenarios per split (summing to 1).
    #[arg(long, default_value = "train=0.8,val=0.1,test=0.1", value_parser = parse_dataset_split)]
    split: Split,
    #[command(flatten)]
    duration: DurationArg,
    #[command(flatten)]
    set: SetArg,
}

pub fn run(args: DatasetArgs) -> Result<()> {
    let source = match (args.generator, args.seeds) {
        (Some(GeneratorKind::City), Some(seeds)) => Source::Generator {
            seeds,
            blocks: args.blocks,
            traffic: args.traffic,
        },
        (Some(GeneratorKind::City), None) => {
            anyhow::bail!("--generator city needs --seeds A..B");
        }
        (None, _) => Source::Scenarios(args.scenarios),
    };
    let options = DatasetOptions {
        source,
        out: args.out,
        frames_per_shard: args.frames_per_shard,
        shard: args.shard,
        formats: args.formats,
        split: args.split,
        duration: args.duration.duration,
        params: args.set.overrides()?,
    };
    let bar = ProgressBar::new(0);
    if std::io::stderr().is_terminal() {
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} scenarios {elapsed_precise}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let summary = urbanscan::dataset::build_dataset(&options, &|done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })?;
    bar.finish_and_clear();
    println!(
        "{} of {} scenarios built, {} kept ({} frames simulated in {:.1} s); {} scenarios, {} frames in {}{}",
        summary.built,
        summary.assigned,
        summary.skipped,
        summary.frames_built,
        summary.wall_s,
        summary.present,
        summary.frames,
        summary.dir.display(),
        if summary.complete {
            ""
        } else {
            " (incomplete: other shards missing)"
        }
    );
    Ok(())
}
