//! The command line: one module per command, each parsing its arguments, making one
//! library call and printing what it did; the arguments shared by several commands and
//! every value parser in [`args`].

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};

pub mod args;
pub mod bench;
pub mod calibrate_sensor;
pub mod check;
pub mod dataset;
pub mod detect;
pub mod eval;
pub mod generate;
pub mod import_osm;
pub mod run;
pub mod sensor_stats;
pub mod signals;
pub mod simulate;
pub mod sweep;
pub mod test;

#[derive(Parser)]
#[command(
    name = "urbanscan",
    version,
    about = "Simulate urban traffic scenes through a virtual SICK LMS200 and detect the moving objects in the scans"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Validate scenario files: exit 0 when all are valid, 2 otherwise.
    Check(check::CheckArgs),
    /// Simulate a scenario and write its labelled scans (Parquet) and a manifest.
    Simulate(simulate::SimulateArgs),
    /// The main job: simulate, detect, score against ground truth, report.
    Run(run::RunArgs),
    /// Run the scenarios that state expectations (in parallel) and check them: exit 0
    /// when all hold, 1 when any fails, 2 on invalid input.
    Test(test::TestArgs),
    /// Score several scenarios and seeds together, in parallel.
    Eval(eval::EvalArgs),
    /// Run the detector on a recorded log (CARMEN `FLASER`/`ROBOTLASER1` or JSON lines,
    /// plain or .gz; or an MCAP file of ROS 2 LaserScan messages) and write
    /// `detections.jsonl`.
    Detect(detect::DetectArgs),
    /// Sweep ego and target speeds (and scan rates) over a scenario template: where does
    /// detection break down? Writes results.csv/json, tpr.svg, registration.svg,
    /// limits.txt and timing.json; finished cells are cached, so a rerun resumes.
    Sweep(sweep::SweepArgs),
    /// Build a dataset: many scenarios (generated cities, one per seed, or scenario files)
    /// simulated in parallel into sharded Parquet (and ROS 2 MCAP) files with train/val/test
    /// splits, manifests and a dataset card. Resumable; `--shard I/N` jobs can share the
    /// directory (docs/datasets.md).
    Dataset(dataset::DatasetArgs),
    /// Write a procedurally generated city as a scenario file: a street grid with
    /// buildings, furniture, parked cars, traffic lights, traffic and an ego route. Same
    /// options, same file.
    Generate(generate::GenerateArgs),
    /// Turn an OpenStreetMap extract (.osm.pbf) into a scenario: building footprints,
    /// street furniture, lanes and paths with seeded traffic, an ego route.
    ImportOsm(import_osm::ImportOsmArgs),
    /// Measure throughput on this machine (reference city, one thread each).
    Bench(bench::BenchArgs),
    /// The noise statistics of a laser recording (CARMEN, JSON lines, MCAP) or of a
    /// simulated scans.parquet: planar-segment residuals by range and incidence, tails,
    /// autocorrelation, mixed points, dropouts, isolated returns, the quantisation step.
    SensorStats(sensor_stats::SensorStatsArgs),
    /// Fit the sensor's noise model to a recording of your scanner: simulate a scene
    /// (default: a built-in indoor floor), match the sensor-stats of the recording, and
    /// write the fitted `sensor` block (RON) to paste into scenarios.
    CalibrateSensor(calibrate_sensor::CalibrateSensorArgs),
}

/// Runs one command.
pub fn dispatch(command: Command) -> Result<(), Failure> {
    match command {
        Command::Check(args) => Ok(check::run(args)?),
        Command::Simulate(args) => Ok(simulate::run(args)?),
        Command::Run(args) => run::run(args),
        Command::Test(args) => test::run(args),
        Command::Eval(args) => Ok(eval::run(args)?),
        Command::Detect(args) => Ok(detect::run(args)?),
        Command::Sweep(args) => Ok(sweep::run(args)?),
        Command::Dataset(args) => Ok(dataset::run(args)?),
        Command::Generate(args) => Ok(generate::run(args)?),
        Command::ImportOsm(args) => Ok(import_osm::run(args)?),
        Command::Bench(args) => Ok(bench::run(args)?),
        Command::SensorStats(args) => Ok(sensor_stats::run(args)?),
        Command::CalibrateSensor(args) => Ok(calibrate_sensor::run(args)?),
    }
}

/// A failure, with the exit status it deserves.
pub enum Failure {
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

/// The error and its causes, `: `-separated, each cause once: most library errors already
/// name their cause in their message (`{path}: {source}`), and repeating it would only
/// make the line longer.
/// Paths inside an output's hidden staging directory are written as the output's own.
pub fn error_text(e: &anyhow::Error) -> String {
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

/// A progress bar of scans on standard error when it is a terminal (hidden otherwise).
pub fn progress_bar(total: u64) -> ProgressBar {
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

/// The files' names, comma-separated.
pub fn file_names(paths: &[PathBuf]) -> String {
    paths
        .iter()
        .filter_map(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The live part of the rerun flags.
pub fn viz_live(rerun: bool, connect: Option<&str>) -> Option<urbanscan::viz::Live> {
    match (rerun, connect) {
        (_, Some(url)) => Some(urbanscan::viz::Live::Connect(url.to_string())),
        (true, None) => Some(urbanscan::viz::Live::Spawn),
        (false, None) => None,
    }
}

/// Tells what became of the live viewer; `file` is where the recording ends up.
pub fn viz_notice(live: &urbanscan::viz::LiveStatus, file: Option<&Path>) {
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
pub fn viz_finished(finished: &urbanscan::viz::Finished) {
    for w in &finished.warnings {
        eprintln!("warning: rerun: {w}");
    }
}
