//! `urbanscan`: the command-line interface. Thin glue over the library crates: parse the
//! arguments, call the library, report errors for people, exit with a status that says
//! what happened (0 success, 1 a failed check, 2 invalid input or an error).

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use urbanscan::{defaults, eval, report, run, simulate};

/// mimalloc instead of the system allocator: the detector allocates per scan (clusters,
/// samples, pairs), and glibc's malloc cost it 4–5 % of its time (BENCHMARKS.md). The
/// libraries leave the choice to the program that embeds them.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Parser)]
#[command(
    name = "urbanscan",
    version,
    about = "Simulate urban traffic scenes through a virtual SICK LMS200 and detect the moving objects in the scans"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate scenario files: exit 0 when all are valid, 2 otherwise.
    Check {
        /// Scenario files (RON).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Set a scenario parameter (`$name` in the file): KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Simulate a scenario and write its labelled scans (Parquet) and a manifest.
    Simulate {
        /// Scenario file.
        scenario: PathBuf,
        /// Output directory (replaced when it holds an earlier output).
        #[arg(long)]
        out: PathBuf,
        /// Simulated duration, seconds (overrides the scenario's).
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Seed (overrides the scenario's).
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Set a scenario parameter (`$name` in the file): KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// The main job: simulate, detect, score against ground truth, report.
    Run {
        /// Scenario file; the built-in default street when omitted.
        scenario: Option<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "urbanscan-out")]
        out: PathBuf,
        /// Seed (overrides the scenario's).
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Simulated duration, seconds (overrides the scenario's).
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Detector configuration: a RON file (any subset of the settings), or a preset: `paper` (the paper's pipeline) or `default`.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Set a scenario parameter (`$name` in the file): KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        #[command(flatten)]
        viz: RunViz,
    },
    /// Run the scenarios that state expectations (in parallel) and check them: exit 0
    /// when all hold, 1 when any fails, 2 on invalid input.
    Test {
        /// Scenario files or directories (their `*.ron` files).
        #[arg(default_value = "scenarios")]
        paths: Vec<PathBuf>,
        /// Write a JUnit XML report here.
        #[arg(long)]
        junit: Option<PathBuf>,
        /// Seed (overrides the scenarios').
        #[arg(long, allow_negative_numbers = true)]
        seed: Option<u64>,
        /// Simulated duration, seconds (overrides the scenarios').
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Detector configuration: a RON file, or a preset: `paper` (the paper's pipeline) or `default`.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Set a parameter in every scenario that declares it: KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Score several scenarios and seeds together, in parallel.
    Eval {
        /// Scenario files.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Seeds as A..B (B excluded); the scenarios' own seeds when omitted.
        #[arg(long, value_parser = parse_seed_range)]
        seeds: Option<std::ops::Range<u64>>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Simulated duration, seconds (overrides the scenarios').
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Detector configuration: a RON file, or a preset: `paper` (the paper's pipeline) or `default`.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Set a scenario parameter (`$name` in the file): KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Run only the (scenario, seed) pairs whose index is I modulo N (I/N, I < N);
        /// jobs of a cluster job array share the directory (docs/cluster.md).
        #[arg(long, value_parser = parse_shard_arg)]
        shard: Option<(usize, usize)>,
    },
    /// Run the detector on a recorded log (CARMEN `FLASER`/`ROBOTLASER1` or JSON lines,
    /// plain or .gz; or an MCAP file of ROS 2 LaserScan messages) and write
    /// `detections.jsonl`.
    Detect {
        /// The recording.
        #[arg(long)]
        input: PathBuf,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Detector configuration: a RON file, or a preset: `paper` (the paper's pipeline) or `default`.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Initial guess of the registration (overrides the configuration's).
        #[arg(long, value_enum)]
        prior: Option<Prior>,
        /// The LaserScan topic of an MCAP recording (default /scan).
        #[arg(long)]
        topic: Option<String>,
        #[command(flatten)]
        viz: DetectViz,
    },
    /// Sweep ego and target speeds (and scan rates) over a scenario template: where does
    /// detection break down? Writes results.csv/json, tpr.svg, registration.svg,
    /// limits.txt and timing.json; finished cells are cached, so a rerun resumes.
    Sweep {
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
        /// Simulated duration of each run, seconds (overrides the template's).
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Set another template parameter: KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Detector configuration: a RON file, or a preset: `paper` (the paper's pipeline) or `default`.
        #[arg(long)]
        config: Option<PathBuf>,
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
    },
    /// Build a dataset: many scenarios (generated cities, one per seed, or scenario files)
    /// simulated in parallel into sharded Parquet (and ROS 2 MCAP) files with train/val/test
    /// splits, manifests and a dataset card. Resumable; `--shard I/N` jobs can share the
    /// directory (docs/datasets.md).
    Dataset {
        /// Generate the scenarios: `city`, one procedurally generated city per seed.
        #[arg(long, value_enum, requires = "seeds", conflicts_with = "scenarios")]
        generator: Option<GeneratorKind>,
        /// Seeds as A..B (B excluded), with --generator.
        #[arg(long, value_parser = parse_seed_range)]
        seeds: Option<std::ops::Range<u64>>,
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
        formats: urbanscan::dataset::Formats,
        /// Fractions of the scenarios per split (summing to 1).
        #[arg(long, default_value = "train=0.8,val=0.1,test=0.1", value_parser = parse_dataset_split)]
        split: urbanscan::dataset::Split,
        /// Simulated duration of every scenario, seconds (overrides the scenarios').
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// Set a parameter of the scenario files (`$name` in them): KEY=VALUE, repeatable.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Write a procedurally generated city as a scenario file: a street grid with
    /// buildings, furniture, parked cars, traffic lights, traffic and an ego route. Same
    /// options, same file.
    Generate {
        /// Seed of the city (and of the scenario).
        #[arg(long, allow_negative_numbers = true, default_value_t = 0)]
        seed: u64,
        /// Blocks as WxH (1 to 30 each).
        #[arg(long, default_value = "4x4", value_parser = parse_blocks)]
        blocks: (usize, usize),
        /// Traffic level: none, light, medium or heavy.
        #[arg(long, default_value = "medium")]
        traffic: sim::generate::Traffic,
        /// Output file (standard output when omitted).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Use this OpenStreetMap extract (.osm.pbf) as the base map instead of a street
        /// grid (as `import-osm` with the seed and traffic level; `--blocks` is ignored).
        #[arg(long)]
        osm: Option<PathBuf>,
    },
    /// Turn an OpenStreetMap extract (.osm.pbf) into a scenario: building footprints,
    /// street furniture, lanes and paths with seeded traffic, an ego route.
    ImportOsm {
        /// The extract.
        file: PathBuf,
        /// Only this box: MINLON,MINLAT,MAXLON,MAXLAT (degrees).
        #[arg(long)]
        bbox: Option<String>,
        /// Origin of the local metric frame: LAT,LON (degrees; default the box's centre).
        #[arg(long)]
        origin: Option<String>,
        /// Traffic level: none, light, medium or heavy.
        #[arg(long, default_value = "medium")]
        traffic: sim::osm::TrafficLevel,
        /// Seed of the traffic and parking draws (and the scenario's seed).
        #[arg(long, allow_negative_numbers = true, default_value_t = 0)]
        seed: u64,
        /// Do not park cars along residential streets.
        #[arg(long)]
        no_parked_cars: bool,
        /// Output scenario file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Measure throughput on this machine (reference city, one thread each).
    Bench {
        /// Print the figures as JSON.
        #[arg(long)]
        json: bool,
        /// Scans per measurement.
        #[arg(long, default_value_t = 3000)]
        scans: usize,
        /// Instead, time the reference city's whole ten-minute drive (22,500 scans)
        /// through the streaming pipeline, as `urbanscan run` runs it.
        #[arg(long)]
        drive: bool,
    },
}

/// Initial guess of scan registration.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Prior {
    /// No motion (identity).
    None,
    /// The previous registration (constant velocity).
    Velocity,
    /// The recording's odometry.
    Odometry,
}

/// A failure, with the exit status it deserves.
enum Failure {
    /// A check that did not hold (an unmet expectation): status 1.
    Check(String),
    /// Invalid input or an error: status 2.
    Error(anyhow::Error),
}

impl<E: Into<anyhow::Error>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Error(e.into())
    }
}

fn main() -> ExitCode {
    end_quietly_when_stdout_closes();
    let cli = Cli::parse();
    exit_cleanly_on_signals();
    let result = dispatch(cli.command);
    // An interruption's handler removes the temporaries and exits (128 + the signal);
    // errors caused by the removal are not reported.
    urbanscan::output::interrupt::wait_if_interrupted();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Check(message)) => {
            eprintln!("{message}");
            ExitCode::from(1)
        }
        Err(Failure::Error(e)) => {
            eprintln!("error: {}", error_text(&e));
            ExitCode::from(2)
        }
    }
}

/// A reader that closes standard output early (`urbanscan generate | head`) ends the
/// process as it ends `cat`: by SIGPIPE's default action. Rust's runtime ignores SIGPIPE,
/// so every later print to the closed pipe would panic. Output files are unaffected: the
/// commands print to standard output after their files are finished.
#[cfg(unix)]
fn end_quietly_when_stdout_closes() {
    // SAFETY: `signal` with `SIG_DFL` installs no handler code; called first in `main`,
    // before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn end_quietly_when_stdout_closes() {}

/// On SIGINT or SIGTERM, removes the temporaries being written (the hidden staging
/// directories and `.partial` files; finished files and caches stay) and exits with
/// status 128 + the signal's number, as a shell reports a process the signal ended.
#[cfg(unix)]
fn exit_cleanly_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = match signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
        Ok(s) => s,
        Err(e) => {
            eprintln!(
                "warning: cannot handle SIGINT and SIGTERM ({e}): an interruption may leave temporaries behind"
            );
            return;
        }
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let _held = urbanscan::output::interrupt::remove_temporaries();
            let name = if signal == SIGINT {
                "SIGINT"
            } else {
                "SIGTERM"
            };
            eprintln!("interrupted ({name}): temporaries removed, finished files kept");
            std::process::exit(128 + signal);
        }
    });
}

#[cfg(not(unix))]
fn exit_cleanly_on_signals() {}

/// The error and its causes, `: `-separated, each cause once: most library errors already
/// name their cause in their message (`{path}: {source}`), and repeating it would only
/// make the line longer.
/// Paths inside an output's hidden staging directory are written as the output's own.
fn error_text(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    urbanscan::output::staging::user_paths(&text)
}

fn dispatch(command: Command) -> Result<(), Failure> {
    match command {
        Command::Check { files, set } => check(&files, &overrides(&set)?),
        Command::Simulate {
            scenario,
            out,
            duration,
            seed,
            set,
        } => Ok(simulate_cmd(
            &scenario,
            &out,
            duration,
            seed,
            &overrides(&set)?,
        )?),
        Command::Run {
            scenario,
            out,
            seed,
            duration,
            config,
            set,
            viz,
        } => run_cmd(
            scenario.as_deref(),
            &out,
            seed,
            duration,
            config.as_deref(),
            &overrides(&set)?,
            &viz,
        ),
        Command::Test {
            paths,
            junit,
            seed,
            duration,
            config,
            set,
        } => test_cmd(
            &paths,
            junit.as_deref(),
            seed,
            duration,
            config.as_deref(),
            &overrides(&set)?,
        ),
        Command::Eval {
            scenarios,
            seeds,
            out,
            duration,
            config,
            set,
            shard,
        } => Ok(eval_cmd(
            &scenarios,
            seeds,
            &out,
            duration,
            config.as_deref(),
            &overrides(&set)?,
            shard,
        )?),
        Command::Detect {
            input,
            out,
            config,
            prior,
            topic,
            viz,
        } => Ok(detect_cmd(
            &input,
            &out,
            config.as_deref(),
            prior,
            topic.as_deref(),
            &viz,
        )?),
        Command::Dataset {
            generator,
            seeds,
            blocks,
            traffic,
            scenarios,
            out,
            frames_per_shard,
            shard,
            formats,
            split,
            duration,
            set,
        } => {
            let source = match (generator, seeds) {
                (Some(GeneratorKind::City), Some(seeds)) => urbanscan::dataset::Source::Generator {
                    seeds,
                    blocks,
                    traffic,
                },
                (Some(GeneratorKind::City), None) => {
                    return Err(anyhow::anyhow!("--generator city needs --seeds A..B").into());
                }
                (None, _) => urbanscan::dataset::Source::Scenarios(scenarios),
            };
            let options = urbanscan::dataset::DatasetOptions {
                source,
                out,
                frames_per_shard,
                shard,
                formats,
                split,
                duration,
                params: overrides(&set)?,
            };
            Ok(dataset_cmd(&options)?)
        }
        Command::Bench { json, scans, drive } => Ok(bench_cmd(json, scans, drive)?),
        Command::Sweep {
            scenario,
            ego_speed,
            target_speed,
            scan_rate,
            seeds,
            duration,
            set,
            config,
            tpr_bound,
            registration_bound,
            simultaneous_beams,
            threads,
            shard,
            out,
        } => {
            let plan = urbanscan::sweep::SweepPlan {
                ego_speeds_kmh: urbanscan::sweep::parse_values(&ego_speed, "--ego-speed")
                    .map_err(anyhow::Error::msg)?,
                target_speeds_kmh: urbanscan::sweep::parse_values(&target_speed, "--target-speed")
                    .map_err(anyhow::Error::msg)?,
                scan_rates_hz: match scan_rate {
                    Some(text) => urbanscan::sweep::parse_values(&text, "--scan-rate")
                        .map_err(anyhow::Error::msg)?,
                    None => Vec::new(),
                },
                seeds: Vec::new(),
                overrides: overrides(&set)?,
                simultaneous_beams,
                tpr_bound,
                registration_bound_m: registration_bound,
            };
            Ok(sweep_cmd(
                &scenario,
                plan,
                seeds,
                duration,
                config.as_deref(),
                threads,
                shard,
                &out,
            )?)
        }
        Command::Generate {
            seed,
            blocks,
            traffic,
            out,
            osm,
        } => match osm {
            None => Ok(generate_cmd(seed, blocks, traffic, out.as_deref())?),
            Some(file) => {
                let options = sim::osm::ImportOptions {
                    traffic: traffic.to_string().parse()?,
                    seed,
                    ..Default::default()
                };
                Ok(import_osm_cmd(&file, &options, out.as_deref())?)
            }
        },
        Command::ImportOsm {
            file,
            bbox,
            origin,
            traffic,
            seed,
            no_parked_cars,
            out,
        } => {
            let bbox = bbox
                .as_deref()
                .map(|b| numbers::<4>(b, "--bbox", "MINLON,MINLAT,MAXLON,MAXLAT"))
                .transpose()?;
            let origin = origin
                .as_deref()
                .map(|o| numbers::<2>(o, "--origin", "LAT,LON").map(|[lat, lon]| (lat, lon)))
                .transpose()?;
            let options = sim::osm::ImportOptions {
                bbox,
                origin,
                traffic,
                seed,
                parked_cars: !no_parked_cars,
            };
            Ok(import_osm_cmd(&file, &options, Some(&out))?)
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn sweep_cmd(
    scenario: &Path,
    mut plan: urbanscan::sweep::SweepPlan,
    seeds: u64,
    duration: Option<f64>,
    config: Option<&Path>,
    threads: Option<usize>,
    shard: Option<(usize, usize)>,
    out: &Path,
) -> Result<()> {
    if seeds == 0 {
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
    let name = scenario.display().to_string();
    let text = sim::scenario::read_text(scenario)?;
    // The template's own seed, with its defaults: the first seed of every cell.
    let base = sim::scenario::Template::parse(&text, &name)?.instantiate(&plan.overrides)?;
    plan.seeds = (0..seeds).map(|i| base.seed.wrapping_add(i)).collect();
    let options = run::RunOptions {
        sim: sim_options(None, duration)?,
        detector: detector_config(config)?,
        scoring: Default::default(),
    };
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
        .num_threads(threads.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let result = pool.install(|| {
        urbanscan::sweep::sweep(&text, &name, &plan, &options, out, shard, &|done, _| {
            bar.set_position(done)
        })
    })?;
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

/// The files' names, comma-separated.
fn file_names(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .filter_map(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(", ")
}

/// `N` comma-separated finite numbers.
fn numbers<const N: usize>(text: &str, flag: &str, form: &str) -> Result<[f64; N]> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("{flag}: expected {form}, got {text:?}"))?;
    let array: [f64; N] = values
        .try_into()
        .map_err(|_| anyhow::anyhow!("{flag}: expected {N} numbers ({form}), got {text:?}"))?;
    if array.iter().any(|v| !v.is_finite()) {
        bail!("{flag}: every number must be finite, got {text:?}");
    }
    Ok(array)
}

fn import_osm_cmd(
    file: &Path,
    options: &sim::osm::ImportOptions,
    out: Option<&Path>,
) -> Result<()> {
    let import = sim::osm::import(file, options)?;
    for warning in &import.warnings {
        eprintln!("warning: {warning}");
    }
    let text = sim::osm::to_ron(&import);
    // A scenario the loader would refuse is not written.
    let limit = sim::scenario::MAX_FILE_BYTES;
    if u64::try_from(text.len()).unwrap_or(u64::MAX) > limit {
        bail!(
            "{}: the imported scenario would be {:.0} MiB, more than the {} MiB a scenario file may have (cut the extract with --bbox, or import with --no-parked-cars)",
            file.display(),
            text.len() as f64 / f64::from(1u32 << 20),
            limit >> 20
        );
    }
    let scenario = &import.scenario;
    match out {
        Some(path) => {
            urbanscan::testing::write_atomically(path, &text)?;
            eprintln!(
                "{}: {} buildings, {} furniture, {} parked cars, {} agents, ego route {:.0} s -> {}",
                scenario.name,
                scenario.world.buildings.len(),
                scenario.world.furniture.len(),
                scenario.world.parked.len(),
                scenario.agents.len(),
                scenario.duration,
                path.display()
            );
        }
        None => print!("{text}"),
    }
    Ok(())
}

fn parse_blocks(text: &str) -> Result<(usize, usize), String> {
    sim::generate::parse_blocks(text).map_err(|e| e.to_string())
}

/// Scenario generators of `urbanscan dataset`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum GeneratorKind {
    /// Procedurally generated cities (`urbanscan generate`).
    City,
}

fn parse_seed_range(s: &str) -> Result<std::ops::Range<u64>, String> {
    urbanscan::dataset::parse_seeds(s).map_err(|e| e.to_string())
}
fn parse_shard_arg(s: &str) -> Result<(usize, usize), String> {
    urbanscan::output::shared::parse_shard(s)
}
fn parse_dataset_formats(s: &str) -> Result<urbanscan::dataset::Formats, String> {
    urbanscan::dataset::parse_formats(s).map_err(|e| e.to_string())
}
fn parse_dataset_split(s: &str) -> Result<urbanscan::dataset::Split, String> {
    urbanscan::dataset::parse_split(s).map_err(|e| e.to_string())
}

fn generate_cmd(
    seed: u64,
    blocks: (usize, usize),
    traffic: sim::generate::Traffic,
    out: Option<&Path>,
) -> Result<()> {
    let options = sim::generate::CityOptions {
        seed,
        blocks,
        traffic,
    };
    let scenario = sim::generate::generate(&options)?;
    let text = sim::generate::to_ron(&scenario);
    match out {
        Some(path) => {
            urbanscan::testing::write_atomically(path, &text)?;
            eprintln!(
                "{}: {} buildings, {} agents, {} parked cars, {} traffic lights, {:.0} s -> {}",
                scenario.name,
                scenario.world.buildings.len(),
                scenario.agents.len(),
                scenario.world.parked.len(),
                scenario.world.traffic_lights.len(),
                scenario.duration,
                path.display()
            );
        }
        None => print!("{text}"),
    }
    Ok(())
}

/// The `--set KEY=VALUE` arguments.
fn overrides(set: &[String]) -> Result<BTreeMap<String, f64>> {
    let mut map = BTreeMap::new();
    for item in set {
        let (key, value) = sim::scenario::parse_override(item).map_err(anyhow::Error::msg)?;
        map.insert(key, value);
    }
    Ok(map)
}

/// Reads a scenario file (or the built-in default), sets its parameters and validates
/// it: (scenario, source text).
fn load_scenario(
    path: Option<&Path>,
    overrides: &BTreeMap<String, f64>,
) -> Result<(sim::Scenario, String)> {
    Ok(defaults::load_scenario(path, overrides)?)
}

fn check(files: &[PathBuf], overrides: &BTreeMap<String, f64>) -> Result<(), Failure> {
    let mut bad = 0;
    for f in files {
        match load_scenario(Some(f), overrides) {
            Ok(_) => println!("{}: ok", f.display()),
            Err(e) => {
                bad += 1;
                eprintln!("{}", error_text(&e));
            }
        }
    }
    if bad > 0 {
        return Err(Failure::Error(anyhow::anyhow!(
            "{bad} of {} scenario file(s) invalid",
            files.len()
        )));
    }
    Ok(())
}

fn progress_bar(total: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    if let Ok(style) = ProgressStyle::with_template(
        "{spinner} {msg} [{bar:40}] {pos}/{len} scans, {per_sec}, ETA {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

fn sim_options(seed: Option<u64>, duration: Option<f64>) -> Result<sim::SimOptions> {
    if let Some(d) = duration
        && let Some(problem) = sim::scenario::duration_problem(d)
    {
        bail!("--duration {problem}, got {d}");
    }
    Ok(sim::SimOptions { seed, duration })
}

fn simulate_cmd(
    scenario: &Path,
    out: &Path,
    duration: Option<f64>,
    seed: Option<u64>,
    overrides: &BTreeMap<String, f64>,
) -> Result<()> {
    let (sc, text) = load_scenario(Some(scenario), overrides)?;
    let opts = sim_options(seed, duration)?;
    let bar = progress_bar(0);
    let (dir, manifest) = simulate::simulate_to_dir(&sc, &text, &opts, out, |done, total| {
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

/// The detector configuration of `--config`: a RON file, or the name of a built-in preset
/// (`default`, `paper`) when no file of that name exists.
fn detector_config(path: Option<&Path>) -> Result<detector::DetectorConfig> {
    match path {
        None => Ok(detector::DetectorConfig::default()),
        Some(p)
            if !p.exists()
                && p.to_str()
                    .and_then(detector::DetectorConfig::preset)
                    .is_some() =>
        {
            Ok(p.to_str()
                .and_then(detector::DetectorConfig::preset)
                .unwrap_or_default())
        }
        Some(p) => {
            let limit = detector::config::MAX_FILE_BYTES;
            if let Ok(m) = std::fs::metadata(p)
                && m.len() > limit
            {
                bail!(
                    "{}: {} bytes, more than the limit of {limit} bytes (1 MiB) for a detector configuration",
                    p.display(),
                    m.len()
                );
            }
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            Ok(detector::DetectorConfig::from_ron_str(
                &text,
                &p.display().to_string(),
            )?)
        }
    }
}

struct Progress(ProgressBar);

impl run::FrameObserver for Progress {
    fn start(&mut self, simulator: &sim::Simulator) {
        self.0.set_length(simulator.scan_count());
    }
    fn frame(
        &mut self,
        _: &sim::Frame,
        _: &detector::FrameResult,
        _: &urbanscan::score::FrameScore,
        _: Option<&run::RegistrationError>,
    ) {
        self.0.inc(1);
    }
}

/// Rerun flags of `run`.
#[derive(clap::Args)]
struct RunViz {
    /// Do not write the rerun recording DIR/run.rrd.
    #[arg(long, conflicts_with_all = ["rerun", "connect"])]
    no_rerun: bool,
    /// Also show the run live in a spawned rerun viewer (needs `rerun` on PATH:
    /// `pip install rerun-sdk==0.36.3`).
    #[arg(long, conflicts_with = "connect")]
    rerun: bool,
    /// Also stream the run to a running rerun viewer [default: rerun+http://127.0.0.1:9876/proxy].
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = urbanscan::viz::DEFAULT_CONNECT_URL)]
    connect: Option<String>,
}

/// Rerun flags of `detect`.
#[derive(clap::Args)]
struct DetectViz {
    /// Show the detection live in a spawned rerun viewer (also saved, to DIR/detect.rrd
    /// unless --save names a file).
    #[arg(long)]
    rerun: bool,
    /// Save the rerun recording to this file.
    #[arg(long, value_name = "FILE.rrd")]
    save: Option<PathBuf>,
}

/// The live part of the rerun flags.
fn viz_live(rerun: bool, connect: Option<&str>) -> Option<urbanscan::viz::Live> {
    match (rerun, connect) {
        (_, Some(url)) => Some(urbanscan::viz::Live::Connect(url.to_string())),
        (true, None) => Some(urbanscan::viz::Live::Spawn),
        (false, None) => None,
    }
}

/// Tells what became of the live viewer; `file` is where the recording ends up.
fn viz_notice(live: &urbanscan::viz::LiveStatus, file: Option<&Path>) {
    use urbanscan::viz::LiveStatus;
    match live {
        LiveStatus::ViewerNotFound => {
            eprintln!("warning: {}", urbanscan::viz::viewer_missing_message(file))
        }
        LiveStatus::ViewerDidNotStart => eprintln!(
            "warning: the rerun viewer did not start (see its messages above); {}",
            file.map_or("nothing is recorded".to_string(), |f| format!(
                "the recording is saved to {}",
                f.display()
            ))
        ),
        LiveStatus::Spawned(port) => eprintln!("rerun: streaming to the viewer on port {port}"),
        LiveStatus::Connected(url) => eprintln!("rerun: streaming to {url}"),
        LiveStatus::Off => {}
    }
}

/// Closes a recording and prints its warnings.
fn viz_finished(finished: &urbanscan::viz::Finished) {
    for w in &finished.warnings {
        eprintln!("warning: rerun: {w}");
    }
}

fn run_cmd(
    scenario: Option<&Path>,
    out: &Path,
    seed: Option<u64>,
    duration: Option<f64>,
    config: Option<&Path>,
    overrides: &BTreeMap<String, f64>,
    viz: &RunViz,
) -> Result<(), Failure> {
    let (sc, _) = load_scenario(scenario, overrides)?;
    let options = run::RunOptions {
        sim: sim_options(seed, duration)?,
        detector: detector_config(config)?,
        scoring: Default::default(),
    };
    let staging = urbanscan::output::StagingDir::new(out)?;
    let mut progress = Progress(progress_bar(0));
    let sinks = urbanscan::viz::Sinks {
        file: Some(staging.path("run.rrd")),
        live: viz_live(viz.rerun, viz.connect.as_deref()),
    };
    let mut expectations = urbanscan::expect::ExpectationObserver::default();
    let mut recorder = match viz.no_rerun {
        true => None,
        false => Some(urbanscan::viz::RerunObserver::new(
            &sc.name,
            &sinks,
            &options.detector,
        )?),
    };
    if let Some(r) = &recorder {
        viz_notice(r.live_status(), Some(&out.join("run.rrd")));
    }
    let outcome = {
        let mut watch = urbanscan::viz::Tee(&mut progress, &mut expectations);
        match recorder.as_mut() {
            Some(r) => run::run(&sc, &options, &mut urbanscan::viz::Tee(&mut watch, r))?,
            None => run::run(&sc, &options, &mut watch)?,
        }
    };
    progress.0.finish_and_clear();
    if let Some(r) = recorder {
        viz_finished(&r.finish()?);
    }
    let mut rep = report::Report::new(&outcome, &options.detector);
    // The paper's pipeline on the same scenario and seed, beside the configured detector.
    rep.paper_preset = report::paper_preset(&sc, &options)?;
    report::write_report_files(
        &staging,
        &rep,
        &eval::roc_plot(&format!("ROC: {}", rep.scenario), &rep),
    )?;
    let dir = staging.commit()?;
    print!("{}", report::table_one(&rep));
    println!(
        "Registration error: median {:.3} m / {:.4} rad; simulator {:.0} scans/s, detector {:.0} frames/s, wall {:.1} s",
        rep.registration
            .translation_error
            .median
            .unwrap_or(f64::NAN),
        rep.registration.rotation_error.median.unwrap_or(f64::NAN),
        rep.timing.sim_scans_per_s,
        rep.timing.detector_frames_per_s,
        rep.timing.wall_s
    );
    if let Some(m) = &rep.mot {
        println!(
            "CLEAR MOT (gate {} m): MOTA {}, MOTP {} m, {} matches, {} switches, {} misses, {} false positives, {} fragmentations over {} object-frames",
            rep.scoring.mot_gate,
            m.mota
                .map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}")),
            m.motp
                .map_or_else(|| "n/a".to_string(), |v| format!("{v:.3}")),
            m.counts.matches,
            m.counts.switches,
            m.counts.misses,
            m.counts.false_positives,
            m.counts.fragmentations,
            m.counts.object_frames
        );
    }
    let rrd = if viz.no_rerun { "" } else { ", run.rrd" };
    println!(
        "Wrote {}/{{report.json, roc.svg, summary.md{rrd}}}",
        dir.display()
    );
    if sc.expect.is_empty() {
        return Ok(());
    }
    let checks = urbanscan::expect::evaluate(&sc, &rep, &expectations, &outcome.registration);
    let result = urbanscan::testing::ScenarioResult {
        file: scenario.map_or_else(
            || defaults::DEFAULT_SCENARIO_NAME.to_string(),
            |p| p.display().to_string(),
        ),
        scenario: sc.name.clone(),
        frames: outcome.frames,
        wall_s: rep.timing.wall_s,
        checks,
    };
    print!(
        "{}",
        urbanscan::testing::table(std::slice::from_ref(&result))
    );
    if result.passed() {
        Ok(())
    } else {
        Err(Failure::Check(format!(
            "{}: an expectation does not hold",
            sc.name
        )))
    }
}

#[allow(clippy::too_many_arguments)]
fn test_cmd(
    paths: &[PathBuf],
    junit: Option<&Path>,
    seed: Option<u64>,
    duration: Option<f64>,
    config: Option<&Path>,
    overrides: &BTreeMap<String, f64>,
) -> Result<(), Failure> {
    let files = urbanscan::testing::scenario_files(paths).context("cannot list the scenarios")?;
    if files.is_empty() {
        return Err(Failure::Error(anyhow::anyhow!(
            "no scenario file under the given paths"
        )));
    }
    // Every file must load before anything runs; `--set` applies where declared.
    let mut scenarios = Vec::new();
    let mut errors = Vec::new();
    let mut used = std::collections::BTreeSet::new();
    for file in &files {
        let name = file.display().to_string();
        let template = match sim::scenario::Template::load(file) {
            Ok(t) => t,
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
    let options = run::RunOptions {
        sim: sim_options(seed, duration)?,
        detector: detector_config(config)?,
        scoring: Default::default(),
    };
    let mut results = Vec::new();
    for outcome in urbanscan::testing::test_all(&scenarios, &options) {
        results.push(outcome.map_err(anyhow::Error::from)?);
    }
    print!("{}", urbanscan::testing::table(&results));
    print!("{}", urbanscan::testing::failures(&results));
    if let Some(path) = junit {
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

fn eval_cmd(
    scenarios: &[PathBuf],
    seeds: Option<std::ops::Range<u64>>,
    out: &Path,
    duration: Option<f64>,
    config: Option<&Path>,
    overrides: &BTreeMap<String, f64>,
    shard: Option<(usize, usize)>,
) -> Result<()> {
    let mut list = Vec::new();
    for p in scenarios {
        list.push(load_scenario(Some(p), overrides)?);
    }
    let options = run::RunOptions {
        sim: sim_options(None, duration)?,
        detector: detector_config(config)?,
        scoring: Default::default(),
    };
    let run = eval::eval_into(out, &list, overrides, seeds, &options, shard)?;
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

fn bench_cmd(json: bool, scans: usize, drive: bool) -> Result<()> {
    if drive {
        let d = urbanscan::bench::drive()?;
        if json {
            println!("{}", serde_json::to_string_pretty(&d)?);
        } else {
            println!(
                "reference city, ten-minute drive: {} scans simulated, detected and scored in {:.1} s wall ({:.0} scans/s)",
                d.scans, d.wall_s, d.loop_scans_per_s
            );
        }
        return Ok(());
    }
    if scans == 0 {
        bail!("--scans must be at least 1");
    }
    let b = urbanscan::bench::bench(scans)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&b)?);
    } else {
        println!(
            "reference city, {} beams, {} scans per measurement, one thread each:",
            b.beams, b.scans
        );
        println!(
            "  raw ray casting (static scene)  {:>10.0} scans/s",
            b.raycast_scans_per_s
        );
        println!(
            "  simulator (full)                {:>10.0} scans/s",
            b.sim_scans_per_s
        );
        println!(
            "  detector (m = 4)                {:>10.0} frames/s",
            b.detector_frames_per_s
        );
        println!(
            "  whole loop                      {:>10.0} scans/s",
            b.loop_scans_per_s
        );
    }
    Ok(())
}

fn detect_cmd(
    input: &Path,
    out: &Path,
    config: Option<&Path>,
    prior: Option<Prior>,
    topic: Option<&str>,
    viz: &DetectViz,
) -> Result<()> {
    use detector::config::InitialGuess;
    let mut cfg = detector_config(config)?;
    if let Some(p) = prior {
        cfg.registration.initial_guess = match p {
            Prior::None => InitialGuess::Identity,
            Prior::Velocity => InitialGuess::ConstantVelocity,
            Prior::Odometry => InitialGuess::Odometry,
        };
    }
    let mut reader = urbanscan_io::open_recording(input, topic)?.peekable();
    if reader.peek().is_none() {
        bail!("no scans in {}", input.display());
    }
    let staging = urbanscan::output::StagingDir::new(out)?;
    let path = staging.path("detections.jsonl");
    let file = std::fs::File::create(&path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    let mut writer = urbanscan_io::detections::DetectionsWriter::new(std::io::BufWriter::new(file));
    let mut det = detector::Detector::new(cfg.clone());
    let rrd = match (&viz.save, viz.rerun) {
        (Some(file), _) => Some((file.clone(), file.clone())),
        (None, true) => Some((staging.path("detect.rrd"), out.join("detect.rrd"))),
        (None, false) => None,
    };
    let mut recorder = match &rrd {
        Some((file, shown)) => {
            let sinks = urbanscan::viz::Sinks {
                file: Some(file.clone()),
                live: viz_live(viz.rerun, None),
            };
            let r =
                urbanscan::viz::DetectRecorder::new(&input.display().to_string(), &sinks, &cfg)?;
            viz_notice(r.live_status(), Some(shown));
            Some(r)
        }
        None => None,
    };
    let mut accuracy = urbanscan::recorded::RegistrationAccuracy::default();
    let mut previous_reference = None;
    let mut scans = 0u64;
    for rec in reader {
        let rec = rec?;
        let result = det.process(&rec.scan);
        if let (Some(prev), Some(now), Some(reg)) =
            (previous_reference, rec.reference_pose, &result.registration)
        {
            accuracy.add(&prev, &now, &reg.previous_from_current);
        }
        previous_reference = rec.reference_pose;
        writer
            .write(&result)
            .with_context(|| format!("cannot write {}", path.display()))?;
        if let Some(r) = recorder.as_mut() {
            r.log_scan(scans, &rec, &result);
        }
        scans += 1;
    }
    writer
        .into_inner()
        .and_then(|mut w| std::io::Write::flush(&mut w))
        .with_context(|| format!("cannot write {}", path.display()))?;
    let summary = urbanscan::recorded::DetectSummary {
        input: input.display().to_string(),
        scans,
        detector: cfg,
        registration_vs_reference: accuracy.summary(),
    };
    urbanscan::output::manifest::write_json(&staging.path("manifest.json"), &summary)?;
    if let Some(r) = recorder {
        viz_finished(&r.finish()?);
    }
    let dir = staging.commit()?;
    println!("{scans} scans -> {}/detections.jsonl", dir.display());
    if let Some(a) = summary.registration_vs_reference {
        println!(
            "registration against the reference poses ({} pairs): {:.1} % within 10 cm and 2°, {:.1} % within 5 cm and 1°",
            a.pairs,
            a.within_10cm_2deg * 100.0,
            a.within_5cm_1deg * 100.0
        );
    }
    Ok(())
}

fn dataset_cmd(options: &urbanscan::dataset::DatasetOptions) -> Result<()> {
    let bar = ProgressBar::new(0);
    if std::io::stderr().is_terminal() {
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} scenarios {elapsed_precise}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let summary = urbanscan::dataset::build_dataset(options, &|done, total| {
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
