//! `urbanscan dataset`: many scenarios simulated into a sharded, split dataset.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::ops::Range;
use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use urbanscan::dataset::{DatasetError, DatasetOption, DatasetOptions, Formats, Source, Split};

use super::args::{
    DurationArg, GeneratorKind, SetArg, dataset_flag, parse_blocks, parse_dataset_formats,
    parse_dataset_split, parse_seed_range, parse_shard_arg,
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
    traffic: scenegen::Traffic,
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
    let mut options = DatasetOptions {
        source,
        out: args.out,
        frames_per_shard: args.frames_per_shard,
        shard: args.shard,
        formats: args.formats,
        split: args.split,
        duration: args.duration.duration,
        params: args.set.overrides()?,
        made_with: None,
    };
    options.made_with = Some(made_with(&options));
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
    })
    .map_err(flag_error)?;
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

/// A library error, the option named by its flag.
fn flag_error(e: DatasetError) -> anyhow::Error {
    match e {
        DatasetError::Invalid {
            option,
            value,
            reason,
        } => {
            let reason = match option {
                DatasetOption::Params
                    if reason == urbanscan::dataset::GENERATED_CITIES_DECLARE_NO_PARAMETER =>
                {
                    "sets a scenario parameter, and generated cities declare none (use --scenarios)"
                        .to_owned()
                }
                _ => reason,
            };
            anyhow::anyhow!("{}: {value:?} {reason}", dataset_flag(option))
        }
        other => other.into(),
    }
}

/// The dataset card's "Made with" section: the command that makes this dataset.
fn made_with(options: &DatasetOptions) -> String {
    format!(
        "```sh\n{}\n```\n\n(or the same command as N jobs with `--shard I/N`, I = 0 … N−1, into one directory: \
         the result is the same, byte for byte.)\n",
        command_line(options)
    )
}

/// The command that makes this dataset (without `--shard`: every shard job makes the
/// same dataset).
fn command_line(options: &DatasetOptions) -> String {
    let mut c = String::from("urbanscan dataset");
    match &options.source {
        Source::Generator {
            seeds,
            blocks,
            traffic,
        } => {
            let _ = write!(
                c,
                " --generator city --seeds {}..{} --blocks {}x{} --traffic {traffic}",
                seeds.start, seeds.end, blocks.0, blocks.1
            );
        }
        Source::Scenarios(paths) => {
            c.push_str(" --scenarios");
            for p in paths {
                let _ = write!(c, " {}", p.display());
            }
        }
    }
    let out = options
        .out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| options.out.display().to_string());
    let _ = write!(c, " --out {out}");
    let _ = write!(c, " --frames-per-shard {}", options.frames_per_shard);
    let formats: Vec<&str> = [
        (options.formats.parquet, "parquet"),
        (options.formats.mcap, "mcap"),
    ]
    .iter()
    .filter(|(on, _)| *on)
    .map(|(_, n)| *n)
    .collect();
    let _ = write!(c, " --format {}", formats.join(","));
    let s = options.split;
    let _ = write!(
        c,
        " --split train={},val={},test={}",
        s.train, s.val, s.test
    );
    if let Some(d) = options.duration {
        let _ = write!(c, " --duration {d}");
    }
    for (key, value) in &options.params {
        let _ = write!(c, " --set {key}={value}");
    }
    c
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::*;

    #[test]
    fn the_command_line_names_every_option_but_the_shard() {
        let mut o = DatasetOptions::new(
            Source::Generator {
                seeds: 0..8,
                blocks: (2, 2),
                traffic: scenegen::Traffic::Light,
            },
            "/tmp/x/city-ds",
        );
        o.shard = Some((1, 2));
        o.duration = Some(5.0);
        assert_eq!(
            command_line(&o),
            "urbanscan dataset --generator city --seeds 0..8 --blocks 2x2 --traffic light \
             --out city-ds --frames-per-shard 10000 --format parquet \
             --split train=0.8,val=0.1,test=0.1 --duration 5"
        );
        let mut files = DatasetOptions::new(
            Source::Scenarios(vec!["scenarios/speed-sweep.ron".into()]),
            "ds",
        );
        files.params = BTreeMap::from([("ego.speed".to_owned(), 5.0)]);
        assert!(
            command_line(&files).ends_with(" --set ego.speed=5"),
            "{}",
            command_line(&files)
        );
    }

    #[test]
    fn library_errors_name_the_flags() {
        let e = flag_error(DatasetError::Invalid {
            option: DatasetOption::Params,
            value: "ego.speed=5".into(),
            reason: urbanscan::dataset::GENERATED_CITIES_DECLARE_NO_PARAMETER.into(),
        });
        assert_eq!(
            e.to_string(),
            "--set: \"ego.speed=5\" sets a scenario parameter, and generated cities declare none (use --scenarios)"
        );
    }
}
