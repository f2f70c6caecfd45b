//! The arguments shared by several commands and every value parser of the command line.
//! The library takes typed values; the flags' names and their texts live here.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

/// `--seed`: the scenario's seed, replaced.
#[derive(Args, Debug)]
pub struct SeedArg {
    /// Seed (overrides the scenario's).
    #[arg(long, allow_negative_numbers = true)]
    pub seed: Option<u64>,
}

/// `--duration`: the scenario's simulated duration, replaced.
#[derive(Args, Debug)]
pub struct DurationArg {
    /// Simulated duration, seconds (overrides the scenario's).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
}

impl DurationArg {
    /// The duration, checked.
    pub fn checked(&self) -> Result<Option<f64>> {
        if let Some(d) = self.duration
            && let Some(problem) = sim::scenario::duration_problem(d)
        {
            bail!("--duration {problem}, got {d}");
        }
        Ok(self.duration)
    }
}

/// `--config`: the detector's configuration.
#[derive(Args, Debug)]
pub struct ConfigArg {
    /// Detector configuration: a RON file, or a preset: `paper` (the paper's pipeline) or `default`.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

impl ConfigArg {
    /// The detector configuration of `--config`: a RON file, or the name of a built-in
    /// preset (`default`, `paper`) when no file of that name exists.
    pub fn detector(&self) -> Result<detector::DetectorConfig> {
        detector_config(self.config.as_deref())
    }
}

/// `--set KEY=VALUE`, repeatable: scenario parameters.
#[derive(Args, Debug)]
pub struct SetArg {
    /// Set a scenario parameter (`$name` in the file): KEY=VALUE, repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl SetArg {
    /// The `--set KEY=VALUE` arguments, the last of a key winning.
    pub fn overrides(&self) -> Result<BTreeMap<String, f64>> {
        let mut map = BTreeMap::new();
        for item in &self.set {
            let (key, value) = sim::scenario::parse_override(item).map_err(anyhow::Error::msg)?;
            map.insert(key, value);
        }
        Ok(map)
    }
}

/// What every command that runs a scenario through the detector takes: `--seed`,
/// `--duration`, `--config` and `--set`. Commands that take only some of them flatten
/// those ([`SeedArg`], [`DurationArg`], [`ConfigArg`], [`SetArg`]) in their own order.
#[derive(Args, Debug)]
pub struct ScenarioArgs {
    #[command(flatten)]
    pub seed: SeedArg,
    #[command(flatten)]
    pub duration: DurationArg,
    #[command(flatten)]
    pub config: ConfigArg,
    #[command(flatten)]
    pub set: SetArg,
}

impl ScenarioArgs {
    /// The `--set` parameters.
    pub fn overrides(&self) -> Result<BTreeMap<String, f64>> {
        self.set.overrides()
    }

    /// The run options of `--seed`, `--duration` and `--config` (default scoring).
    pub fn run_options(&self) -> Result<urbanscan::run::RunOptions> {
        run_options(self.seed.seed, &self.duration, &self.config)
    }
}

/// The run options of a seed, `--duration` and `--config`, checked in that order.
pub fn run_options(
    seed: Option<u64>,
    duration: &DurationArg,
    config: &ConfigArg,
) -> Result<urbanscan::run::RunOptions> {
    Ok(urbanscan::run::RunOptions {
        sim: sim_options(seed, duration)?,
        detector: config.detector()?,
        scoring: Default::default(),
    })
}

/// The simulator options of a seed and `--duration`.
pub fn sim_options(seed: Option<u64>, duration: &DurationArg) -> Result<sim::SimOptions> {
    Ok(sim::SimOptions {
        seed,
        duration: duration.checked()?,
    })
}

/// The detector configuration of `--config`: a RON file, or the name of a built-in preset
/// (`default`, `paper`) when no file of that name exists.
pub fn detector_config(path: Option<&Path>) -> Result<detector::DetectorConfig> {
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

// ---------------------------------------------------------------------------------------
// Value parsers (clap `value_parser`s, and the texts read after clap whose errors keep the
// form `error: --flag: ...`).

/// Initial guess of scan registration.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum Prior {
    /// No motion (identity).
    None,
    /// The previous registration (constant velocity).
    Velocity,
    /// The recording's odometry.
    Odometry,
}

impl From<Prior> for detector::config::InitialGuess {
    fn from(p: Prior) -> Self {
        use detector::config::InitialGuess;
        match p {
            Prior::None => InitialGuess::Identity,
            Prior::Velocity => InitialGuess::ConstantVelocity,
            Prior::Odometry => InitialGuess::Odometry,
        }
    }
}

/// Scenario generators of `urbanscan dataset`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum GeneratorKind {
    /// Procedurally generated cities (`urbanscan generate`).
    City,
}

/// `WxH` blocks of a generated city.
pub fn parse_blocks(text: &str) -> Result<(usize, usize), String> {
    sim::generate::parse_blocks(text).map_err(|e| e.to_string())
}

/// Seeds `A..B`.
pub fn parse_seed_range(s: &str) -> Result<Range<u64>, String> {
    urbanscan::dataset::parse_seeds(s).map_err(|e| e.to_string())
}

/// A shard `I/N`.
pub fn parse_shard_arg(s: &str) -> Result<(usize, usize), String> {
    urbanscan::output::shared::parse_shard(s)
}

/// `--format` of `dataset`.
pub fn parse_dataset_formats(s: &str) -> Result<urbanscan::dataset::Formats, String> {
    urbanscan::dataset::parse_formats(s).map_err(|e| e.to_string())
}

/// `--split` of `dataset`.
pub fn parse_dataset_split(s: &str) -> Result<urbanscan::dataset::Split, String> {
    urbanscan::dataset::parse_split(s).map_err(|e| e.to_string())
}

/// Values of a sweep axis, `start:stop:step` or a comma list, for `flag`.
pub fn sweep_values(text: &str, flag: &str) -> Result<Vec<f64>> {
    urbanscan::sweep::parse_values(text, flag).map_err(anyhow::Error::msg)
}

/// `N` comma-separated finite numbers.
pub fn numbers<const N: usize>(text: &str, flag: &str, form: &str) -> Result<[f64; N]> {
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
