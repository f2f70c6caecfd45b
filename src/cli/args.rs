//! The arguments shared by several commands and every value parser of the command line.
//! The library takes typed values; the flags' names and their texts live here.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use urbanscan::dataset::{DatasetError, DatasetOption, Formats, Split};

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
    scenegen::generate::parse_blocks(text).map_err(|e| e.to_string())
}

/// `import-osm --traffic`: a traffic level, refused in the words `import-osm` has always
/// used (those of the import's own level type before the generator's and the import's
/// were made one, [`scenegen::Traffic`], whose error `generate --traffic` prints).
pub fn parse_import_traffic(text: &str) -> Result<scenegen::Traffic, String> {
    text.parse().map_err(|error: scenegen::ParseTrafficError| {
        format!(
            "unknown traffic level {:?}: expected none, light, medium or heavy",
            error.value
        )
    })
}

/// The error text of a flag's bad value: `--flag: "value" reason`.
fn invalid(flag: &str, value: &str, reason: impl std::fmt::Display) -> String {
    format!("{flag}: {value:?} {reason}")
}

/// Two whole numbers `A<separator>B` of `flag`, the error naming `form` (such as `I/N`)
/// and which of the two is bad.
fn parse_pair<T: std::str::FromStr>(
    flag: &str,
    text: &str,
    separator: &str,
    form: (&str, &str, &str),
) -> Result<(T, T), String> {
    let bad = |reason: String| invalid(flag, text, reason);
    let (a, b) = text
        .trim()
        .split_once(separator)
        .ok_or_else(|| bad(format!("expected {}", form.0)))?;
    let a = a
        .trim()
        .parse()
        .map_err(|_| bad(format!("{} is not a whole number", form.1)))?;
    let b = b
        .trim()
        .parse()
        .map_err(|_| bad(format!("{} is not a whole number", form.2)))?;
    Ok((a, b))
}

/// `calibrate-sensor --duration`: simulated seconds per round, finite, in (0, 3600].
pub fn parse_calibration_seconds(text: &str) -> Result<f64, String> {
    let bad = |reason: &str| invalid("--duration", text, reason);
    let value: f64 = text.trim().parse().map_err(|_| bad("is not a number"))?;
    if !(value > 0.0 && value <= 3600.0) {
        return Err(bad("must be more than 0 and at most 3600 seconds"));
    }
    Ok(value)
}

/// `--seeds A..B` of `dataset` and `eval` (B excluded, B > A).
pub fn parse_seed_range(text: &str) -> Result<Range<u64>, String> {
    let (a, b) = parse_pair("--seeds", text, "..", ("A..B (B excluded)", "A", "B"))?;
    if b <= a {
        return Err(invalid(
            "--seeds",
            text,
            "is empty (B is excluded, so B must be greater than A)",
        ));
    }
    Ok(a..b)
}

/// `--shard I/N` (whole numbers, `I < N`); the error is the reason, clap naming the flag
/// and the value.
pub fn parse_shard_arg(text: &str) -> Result<(usize, usize), String> {
    let (i, n) = text
        .trim()
        .split_once('/')
        .ok_or_else(|| "expected I/N, such as 0/4".to_owned())?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| "I is not a whole number".to_owned())?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| "N is not a whole number".to_owned())?;
    if n == 0 {
        return Err("N must be at least 1".to_owned());
    }
    if i >= n {
        return Err("needs I < N (shards are numbered from 0)".to_owned());
    }
    Ok((i, n))
}

/// `--format` of `dataset`: a comma-separated list of `parquet`, `mcap` (at least one).
pub fn parse_dataset_formats(text: &str) -> Result<Formats, String> {
    let mut formats = Formats {
        parquet: false,
        mcap: false,
    };
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        match part.to_ascii_lowercase().as_str() {
            "parquet" => formats.parquet = true,
            "mcap" => formats.mcap = true,
            _ => {
                return Err(invalid(
                    "--format",
                    text,
                    format!("{part:?} is not a format (expected parquet, mcap)"),
                ));
            }
        }
    }
    if !(formats.parquet || formats.mcap) {
        return Err(invalid(
            "--format",
            text,
            "names no format (expected parquet, mcap or parquet,mcap)",
        ));
    }
    Ok(formats)
}

/// `--split` of `dataset`: `train=0.8,val=0.1,test=0.1` (any order; a split left out is
/// 0), validated.
pub fn parse_dataset_split(text: &str) -> Result<Split, String> {
    let mut split = Split {
        train: 0.0,
        val: 0.0,
        test: 0.0,
    };
    let mut seen = BTreeSet::new();
    for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let bad = |reason: &str| invalid("--split", text, format!("{part:?}: {reason}"));
        let (name, value) = part
            .split_once('=')
            .ok_or_else(|| bad("expected NAME=FRACTION"))?;
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| bad("the fraction is not a number"))?;
        let name = name.trim().to_ascii_lowercase();
        let slot = match name.as_str() {
            "train" => &mut split.train,
            "val" | "validation" => &mut split.val,
            "test" => &mut split.test,
            _ => return Err(bad("the split must be train, val or test")),
        };
        if !seen.insert(name.clone()) {
            return Err(bad("given twice"));
        }
        *slot = value;
    }
    if seen.is_empty() {
        return Err(invalid("--split", text, "expected train=F,val=F,test=F"));
    }
    split.validate().map_err(|e| match e {
        DatasetError::Invalid { reason, .. } => invalid("--split", text, reason),
        other => other.to_string(),
    })?;
    Ok(split)
}

/// The flag of a dataset option.
pub fn dataset_flag(option: DatasetOption) -> &'static str {
    match option {
        DatasetOption::Seeds => "--seeds",
        DatasetOption::Blocks => "--blocks",
        DatasetOption::Scenarios => "--scenarios",
        DatasetOption::FramesPerShard => "--frames-per-shard",
        DatasetOption::Shard => "--shard",
        DatasetOption::Formats => "--format",
        DatasetOption::Split => "--split",
        DatasetOption::Duration => "--duration",
        DatasetOption::Params => "--set",
    }
}

/// A sweep axis of `flag`: `start:stop:step` (stop included, within rounding) or a comma
/// list.
pub fn sweep_values(text: &str, flag: &str) -> Result<Vec<f64>> {
    parse_values(text, flag).map_err(anyhow::Error::msg)
}

/// Parses `start:stop:step` (stop included, within rounding) or a comma list, the errors
/// naming `what`.
fn parse_values(text: &str, what: &str) -> Result<Vec<f64>, String> {
    let number = |s: &str| -> Result<f64, String> {
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| format!("{what}: `{}` is not a number (in {text:?})", s.trim()))?;
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(format!("{what}: {v} must be finite and >= 0"))
        }
    };
    let values = if text.contains(':') {
        let parts: Vec<&str> = text.split(':').collect();
        let [start, stop, step] = parts.as_slice() else {
            return Err(format!(
                "{what}: expected start:stop:step (such as 0:100:10), got {text:?}"
            ));
        };
        let (start, stop, step) = (number(start)?, number(stop)?, number(step)?);
        if step <= 0.0 {
            return Err(format!("{what}: the step must be positive, got {step}"));
        }
        if stop < start {
            return Err(format!("{what}: stop {stop} is below start {start}"));
        }
        let count = ((stop - start) / step + 1e-9).floor() as usize + 1;
        if count > 10_000 {
            return Err(format!("{what}: {count} values is too many"));
        }
        (0..count).map(|i| start + i as f64 * step).collect()
    } else {
        text.split(',').map(number).collect::<Result<Vec<_>, _>>()?
    };
    if values.is_empty() {
        return Err(format!("{what}: no value in {text:?}"));
    }
    Ok(values)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_ranges_include_their_stop() {
        assert_eq!(parse_values("0:100:10", "x").unwrap().len(), 11);
        assert_eq!(
            parse_values("0:60:20", "x").unwrap(),
            vec![0.0, 20.0, 40.0, 60.0]
        );
        assert_eq!(
            parse_values("75,37.5,18.75", "x").unwrap(),
            vec![75.0, 37.5, 18.75]
        );
        assert_eq!(parse_values("0.1:0.3:0.1", "x").unwrap().len(), 3);
        assert!(parse_values("0:10", "x").is_err());
        assert!(parse_values("10:0:1", "x").is_err());
        assert!(parse_values("0:10:0", "x").is_err());
        assert!(parse_values("a,b", "x").unwrap_err().contains("`a`"));
    }

    #[test]
    fn shards_parse() {
        assert_eq!(parse_shard_arg("1/4"), Ok((1, 4)));
        assert_eq!(parse_shard_arg(" 0 / 1 "), Ok((0, 1)));
        for (bad, why) in [
            ("3/2", "I < N"),
            ("2/2", "I < N"),
            ("x", "expected I/N"),
            ("x/2", "I is not"),
            ("1/y", "N is not"),
            ("0/0", "at least 1"),
            ("-1/2", "I is not"),
        ] {
            let e = parse_shard_arg(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn dataset_parsers_name_the_flag_and_the_bad_value() {
        assert_eq!(
            parse_dataset_split("train=0.7,val=0.2,test=0.1").unwrap(),
            Split {
                train: 0.7,
                val: 0.2,
                test: 0.1
            }
        );
        for bad in [
            "train=0.8,val=0.1",
            "train=x",
            "train=0.5,bogus=0.5",
            "",
            "train=1.5,val=-0.5",
        ] {
            let e = parse_dataset_split(bad).unwrap_err();
            assert!(
                e.starts_with("--split: ") && e.contains(&format!("{bad:?}")),
                "{e}"
            );
        }
        assert_eq!(
            parse_dataset_formats("parquet,mcap").unwrap(),
            Formats {
                parquet: true,
                mcap: true
            }
        );
        assert!(parse_dataset_formats("mcap").is_ok_and(|f| !f.parquet && f.mcap));
        let e = parse_dataset_formats("parquet,csv").unwrap_err();
        assert!(e.starts_with("--format: ") && e.contains("\"csv\""), "{e}");
        assert!(parse_dataset_formats(",").is_err());
        assert_eq!(parse_seed_range("3..5").unwrap(), 3..5);
        let e = parse_seed_range("5..5").unwrap_err();
        assert!(e.starts_with("--seeds: ") && e.contains("\"5..5\""), "{e}");
    }
}
