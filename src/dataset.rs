//! `urbanscan dataset`: many scenarios (generated cities, one per seed, or scenario files)
//! simulated in parallel into one directory of sharded Parquet files (and optionally one
//! ROS 2 MCAP bag per scenario), with train/val/test splits, per-scenario and top-level
//! manifests and a dataset card. Layout, schemas and guarantees: `docs/datasets.md`.
//!
//! The unit of work is a scenario (index `i` in the list): its frames go to
//! `scans-<i>-<k>.parquet` and `objects-<i>-<k>.parquet` (at most
//! [`DatasetOptions::frames_per_shard`] frames each; the schemas of `urbanscan simulate`),
//! `scan-<i>.mcap`, and last `scenario-<i>.json`. Every file is written under a temporary
//! name (`NAME.partial`), flushed to the disk and renamed into place, so that a killed run
//! leaves complete files and temporaries only. A rerun keeps every scenario whose
//! manifest is present, was made with the same options and whose files match their
//! SHA-256, and rebuilds the others from scratch. `manifest.json` and `README.md` are
//! derived from the per-scenario manifests present, whoever wrote them, so that
//! shard jobs ([`DatasetOptions::shard`]) writing into one directory need no coordinator.
//!
//! The options are typed; the command line (`urbanscan dataset`, `src/cli/dataset.rs`)
//! reads its flags into them and names the flags in its messages.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use scenegen::Traffic;
use scenegen::generate::{CityOptions, GenerateError};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use sim::scenario::ScenarioError;
use sim::{Frame, Scenario, SimError, SimOptions, Simulator};

use crate::output::OutputError;
use crate::output::manifest::{FORMAT_VERSION, sha256_file, sha256_hex};
use crate::output::mcap::McapWriter;
use crate::output::parquet::DatasetWriter;
use crate::output::shared::{self, PARTIAL, SharedDir as Dir, is_tagged_partial, list_dir};
use crate::simulate::class_map;

/// Version of the dataset layout and manifests (bumped on any change).
pub const SCHEMA_VERSION: u32 = 1;
/// Frames per Parquet shard unless told otherwise.
pub const DEFAULT_FRAMES_PER_SHARD: usize = 10_000;
/// Test hook: when set to `N`, the process aborts (`std::process::abort`, as a kill
/// would stop it) right after the `N`-th file has been renamed into place.
pub const ABORT_AFTER_FILES_ENV: &str = "URBANSCAN_DATASET_ABORT_AFTER_FILES";
/// The dataset card's licence line.
pub const LICENCE: &str = "CC0-1.0 (synthetic data)";

/// Where the scenarios come from.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// One procedurally generated city per seed (`scenegen::generate`); scenario `i` has seed
    /// `seeds.start + i`.
    Generator {
        /// Seeds, end excluded.
        seeds: Range<u64>,
        /// Blocks along x and y.
        blocks: (usize, usize),
        /// Traffic level.
        traffic: Traffic,
    },
    /// Scenario files (RON), scenario `i` being the `i`-th file, each with its own seed.
    Scenarios(Vec<PathBuf>),
}

/// Which files each scenario gets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Formats {
    /// `scans-*.parquet` and `objects-*.parquet`.
    pub parquet: bool,
    /// `scan-*.mcap` (ROS 2 bag).
    pub mcap: bool,
}

impl Default for Formats {
    /// Parquet only.
    fn default() -> Self {
        Formats {
            parquet: true,
            mcap: false,
        }
    }
}

/// Fractions of the scenarios in each split (each in [0, 1], summing to 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Split {
    /// Training fraction.
    pub train: f64,
    /// Validation fraction.
    pub val: f64,
    /// Test fraction.
    pub test: f64,
}

impl Default for Split {
    /// 0.8 / 0.1 / 0.1.
    fn default() -> Self {
        Split {
            train: 0.8,
            val: 0.1,
            test: 0.1,
        }
    }
}

/// One of the three splits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SplitName {
    /// Training.
    Train,
    /// Validation.
    Val,
    /// Test.
    Test,
}

impl SplitName {
    /// Every split, in order.
    pub const ALL: [SplitName; 3] = [SplitName::Train, SplitName::Val, SplitName::Test];

    /// `train`, `val` or `test`.
    pub fn name(self) -> &'static str {
        match self {
            SplitName::Train => "train",
            SplitName::Val => "val",
            SplitName::Test => "test",
        }
    }
}

impl Split {
    /// Checks the fractions: each finite and in [0, 1], summing to 1 (within 1e-9).
    pub fn validate(&self) -> Result<(), DatasetError> {
        let text = format!("train={},val={},test={}", self.train, self.val, self.test);
        for (name, f) in [
            ("train", self.train),
            ("val", self.val),
            ("test", self.test),
        ] {
            if !(f.is_finite() && (0.0..=1.0).contains(&f)) {
                return Err(DatasetError::invalid(
                    DatasetOption::Split,
                    &text,
                    format!("{name} = {f} is not a fraction between 0 and 1"),
                ));
            }
        }
        let sum = self.train + self.val + self.test;
        if (sum - 1.0).abs() > 1e-9 {
            return Err(DatasetError::invalid(
                DatasetOption::Split,
                &text,
                format!("the fractions sum to {sum}, not 1"),
            ));
        }
        Ok(())
    }

    /// The split of a point `u` in [0, 1): train below `train`, then val, then test
    /// (a split with fraction 0 never gets a scenario).
    pub fn assign(&self, u: f64) -> SplitName {
        let mut edge = 0.0;
        let mut last = SplitName::Train;
        for (name, f) in [
            (SplitName::Train, self.train),
            (SplitName::Val, self.val),
            (SplitName::Test, self.test),
        ] {
            if f > 0.0 {
                edge += f;
                last = name;
                if u < edge {
                    return name;
                }
            }
        }
        last
    }
}

/// What to build (see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct DatasetOptions {
    /// The scenarios.
    pub source: Source,
    /// The dataset directory (created if missing; it may already hold this dataset, in
    /// part or whole).
    pub out: PathBuf,
    /// Most frames per Parquet shard (at least 1; [`DEFAULT_FRAMES_PER_SHARD`]).
    pub frames_per_shard: usize,
    /// `Some((i, n))`: build only the scenarios whose index is `i` modulo `n`.
    pub shard: Option<(usize, usize)>,
    /// Which files to write.
    pub formats: Formats,
    /// Split fractions.
    pub split: Split,
    /// Simulated duration of every scenario, seconds (replaces the scenarios' own).
    pub duration: Option<f64>,
    /// Scenario parameters (`$name` in the files), for every scenario file; not with the
    /// generator (generated cities declare none).
    pub params: BTreeMap<String, f64>,
    /// The body of the dataset card's "Made with" section (Markdown: how to make this
    /// dataset again, such as the command line that made it); no such section when
    /// `None`. The same for every shard job of one dataset.
    pub made_with: Option<String>,
}

impl DatasetOptions {
    /// The defaults for a source and directory: 10,000 frames per shard, no sharding,
    /// Parquet only, 0.8/0.1/0.1, the scenarios' own durations.
    pub fn new(source: Source, out: impl Into<PathBuf>) -> DatasetOptions {
        DatasetOptions {
            source,
            out: out.into(),
            frames_per_shard: DEFAULT_FRAMES_PER_SHARD,
            shard: None,
            formats: Formats::default(),
            split: Split::default(),
            duration: None,
            params: BTreeMap::new(),
            made_with: None,
        }
    }

    fn validate(&self) -> Result<(), DatasetError> {
        self.split.validate()?;
        if self.frames_per_shard == 0 {
            return Err(DatasetError::invalid(
                DatasetOption::FramesPerShard,
                "0",
                "must be at least 1".into(),
            ));
        }
        if let Some((i, n)) = self.shard
            && i >= n
        {
            return Err(DatasetError::invalid(
                DatasetOption::Shard,
                &format!("{i}/{n}"),
                "needs I < N".into(),
            ));
        }
        if !(self.formats.parquet || self.formats.mcap) {
            return Err(DatasetError::invalid(
                DatasetOption::Formats,
                "",
                "names no format".into(),
            ));
        }
        if let Some(d) = self.duration
            && let Some(problem) = sim::scenario::duration_problem(d)
        {
            return Err(DatasetError::invalid(
                DatasetOption::Duration,
                &d.to_string(),
                problem,
            ));
        }
        match &self.source {
            Source::Generator { seeds, blocks, .. } => {
                if let Some((key, value)) = self.params.iter().next() {
                    return Err(DatasetError::invalid(
                        DatasetOption::Params,
                        &format!("{key}={value}"),
                        GENERATED_CITIES_DECLARE_NO_PARAMETER.into(),
                    ));
                }
                if seeds.is_empty() {
                    return Err(DatasetError::invalid(
                        DatasetOption::Seeds,
                        &format!("{}..{}", seeds.start, seeds.end),
                        "is empty (the end is excluded)".into(),
                    ));
                }
                scenegen::generate::parse_blocks(&format!("{}x{}", blocks.0, blocks.1)).map_err(
                    |e| {
                        DatasetError::invalid(
                            DatasetOption::Blocks,
                            &format!("{}x{}", blocks.0, blocks.1),
                            e.to_string(),
                        )
                    },
                )?;
            }
            Source::Scenarios(paths) => {
                if paths.is_empty() {
                    return Err(DatasetError::invalid(
                        DatasetOption::Scenarios,
                        "",
                        "names no scenario file".into(),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// What a run did and what the directory now holds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DatasetSummary {
    /// The dataset directory.
    pub dir: PathBuf,
    /// Scenarios in the dataset (all shards).
    pub scenarios: usize,
    /// Scenarios this run was responsible for (its shard).
    pub assigned: usize,
    /// Of those, built by this run.
    pub built: usize,
    /// Of those, already complete and kept.
    pub skipped: usize,
    /// Frames simulated by this run.
    pub frames_built: u64,
    /// Scenarios whose manifest is in the directory now.
    pub present: usize,
    /// Every scenario is present (`manifest.json` is the complete one).
    pub complete: bool,
    /// Frames in the scenarios present.
    pub frames: u64,
    /// Object rows in the scenarios present.
    pub object_rows: u64,
    /// Wall time of this run, seconds.
    pub wall_s: f64,
}

/// The reason of [`DatasetError::Invalid`] for parameters set with a generator.
pub const GENERATED_CITIES_DECLARE_NO_PARAMETER: &str =
    "sets a scenario parameter, and generated cities declare none (use scenario files)";

/// An option of [`DatasetOptions`] (or of its [`Source`]), as errors name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DatasetOption {
    /// [`Source::Generator::seeds`].
    Seeds,
    /// [`Source::Generator::blocks`].
    Blocks,
    /// [`Source::Scenarios`].
    Scenarios,
    /// [`DatasetOptions::frames_per_shard`].
    FramesPerShard,
    /// [`DatasetOptions::shard`].
    Shard,
    /// [`DatasetOptions::formats`].
    Formats,
    /// [`DatasetOptions::split`].
    Split,
    /// [`DatasetOptions::duration`].
    Duration,
    /// [`DatasetOptions::params`].
    Params,
}

impl DatasetOption {
    /// The field's name.
    pub fn name(self) -> &'static str {
        match self {
            DatasetOption::Seeds => "seeds",
            DatasetOption::Blocks => "blocks",
            DatasetOption::Scenarios => "scenarios",
            DatasetOption::FramesPerShard => "frames_per_shard",
            DatasetOption::Shard => "shard",
            DatasetOption::Formats => "formats",
            DatasetOption::Split => "split",
            DatasetOption::Duration => "duration",
            DatasetOption::Params => "params",
        }
    }
}

impl fmt::Display for DatasetOption {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a dataset could not be built.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// An option has a bad value.
    #[error("{option}: {value:?} {reason}")]
    Invalid {
        /// The option.
        option: DatasetOption,
        /// The value given.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A scenario file does not load or is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A city cannot be generated.
    #[error("seed {seed}: {source}")]
    Generate {
        /// Its seed.
        seed: u64,
        /// The cause.
        source: GenerateError,
    },
    /// A scenario cannot be simulated.
    #[error("{scenario}: {source}")]
    Sim {
        /// The scenario's name.
        scenario: String,
        /// The cause.
        source: SimError,
    },
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The directory holds something else.
    #[error(
        "{path} is not empty and holds no urbanscan dataset (no manifest.json, scenario-*.json or shard files); refusing to write into it"
    )]
    NotADataset {
        /// The directory.
        path: String,
    },
}

impl DatasetError {
    fn invalid(option: DatasetOption, value: &str, reason: String) -> DatasetError {
        DatasetError::Invalid {
            option,
            value: value.to_owned(),
            reason,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Manifests.

/// Where one scenario comes from, as recorded in its manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScenarioSource {
    /// A generated city.
    Generator {
        /// Its seed.
        seed: u64,
        /// Blocks along x and y.
        blocks: (usize, usize),
        /// Traffic level name.
        traffic: String,
    },
    /// A scenario file.
    File {
        /// The path as given.
        path: String,
        /// SHA-256 of its text.
        sha256: String,
    },
}

/// Everything that decides a scenario's files: a scenario manifest whose spec differs
/// from the one a run expects is rebuilt.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScenarioSpec {
    /// The scenario's source.
    pub source: ScenarioSource,
    /// Duration override, seconds.
    pub duration: Option<f64>,
    /// Scenario parameters set ([`DatasetOptions::params`]; absent when none).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub params: BTreeMap<String, f64>,
    /// Most frames per shard.
    pub frames_per_shard: usize,
    /// Files written.
    pub formats: Formats,
    /// Split fractions.
    pub split: Split,
    /// urbanscan version.
    pub tool_version: String,
    /// Version of the Parquet schemas.
    pub format_version: u32,
}

/// One file of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FileEntry {
    /// File name in the dataset directory.
    pub file: String,
    /// Rows (Parquet) or messages (MCAP, all topics).
    pub rows: u64,
    /// SHA-256 of its bytes.
    pub sha256: String,
}

/// One Parquet shard: frames `first_frame ..` of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShardEntry {
    /// Shard number `k` within the scenario.
    pub shard: usize,
    /// First frame number in it.
    pub first_frame: u64,
    /// Frames in it.
    pub frames: u64,
    /// `scans-<i>-<k>.parquet`.
    pub scans: FileEntry,
    /// `objects-<i>-<k>.parquet`.
    pub objects: FileEntry,
}

/// Class statistics: counts per class name (every class of [`sim::truth::CLASS_MAP`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ClassStats {
    /// Beams whose true ray hits the class (`class_id` of `scans`).
    pub beams: BTreeMap<String, u64>,
    /// Of those, beams with a measured (finite) range.
    pub returns: BTreeMap<String, u64>,
    /// Rows of `objects`.
    pub object_rows: BTreeMap<String, u64>,
    /// Rows of `objects` with `moving` true.
    pub moving_object_rows: BTreeMap<String, u64>,
}

const CLASSES: usize = sim::truth::CLASS_MAP.len();

#[derive(Clone, Copy, Default)]
struct Counts {
    beams: [u64; CLASSES],
    returns: [u64; CLASSES],
    objects: [u64; CLASSES],
    moving: [u64; CLASSES],
}

impl Counts {
    fn add(&mut self, frame: &Frame) {
        for (class, range) in frame.truth.beams.class_id.iter().zip(&frame.scan.ranges) {
            let c = usize::from(*class);
            if let Some(b) = self.beams.get_mut(c) {
                *b += 1;
            }
            if range.is_finite()
                && let Some(r) = self.returns.get_mut(c)
            {
                *r += 1;
            }
        }
        for o in &frame.truth.objects {
            let c = usize::from(o.class.id());
            if let Some(n) = self.objects.get_mut(c) {
                *n += 1;
            }
            if o.moving
                && let Some(n) = self.moving.get_mut(c)
            {
                *n += 1;
            }
        }
    }

    fn stats(&self) -> ClassStats {
        let map = |counts: &[u64; CLASSES]| -> BTreeMap<String, u64> {
            sim::truth::CLASS_MAP
                .iter()
                .zip(counts)
                .map(|((_, name), n)| ((*name).to_owned(), *n))
                .collect()
        };
        ClassStats {
            beams: map(&self.beams),
            returns: map(&self.returns),
            object_rows: map(&self.objects),
            moving_object_rows: map(&self.moving),
        }
    }
}

impl ClassStats {
    fn merge(&mut self, other: &ClassStats) {
        for (mine, theirs) in [
            (&mut self.beams, &other.beams),
            (&mut self.returns, &other.returns),
            (&mut self.object_rows, &other.object_rows),
            (&mut self.moving_object_rows, &other.moving_object_rows),
        ] {
            for (k, v) in theirs {
                *mine.entry(k.clone()).or_default() += v;
            }
        }
    }
}

/// `scenario-<i>.json`: one scenario's files and facts, written after its files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScenarioManifest {
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Index in the scenario list.
    pub index: usize,
    /// Scenario name.
    pub name: String,
    /// What decides its files.
    pub spec: ScenarioSpec,
    /// The seed simulated.
    pub seed: u64,
    /// SHA-256 of the scenario's RON text (generated or read).
    pub scenario_sha256: String,
    /// Its split.
    pub split: SplitName,
    /// The point in [0, 1) its split was chosen from: the first 8 bytes of
    /// SHA-256(`<name>#<seed>`) over 2^64.
    pub split_point: f64,
    /// Simulated duration, seconds.
    pub duration: f64,
    /// Sensor parameters (as in `urbanscan simulate`'s manifest).
    pub sensor: serde_json::Value,
    /// Frames (scans) simulated.
    pub frames: u64,
    /// Object rows.
    pub object_rows: u64,
    /// Contacts that started during the run.
    pub collisions: u64,
    /// Parquet shards (empty without the Parquet format).
    pub shards: Vec<ShardEntry>,
    /// The MCAP file (absent without the MCAP format); `rows` counts every message.
    pub mcap: Option<FileEntry>,
    /// Messages per MCAP topic.
    pub mcap_topics: BTreeMap<String, u64>,
    /// Class statistics.
    pub stats: ClassStats,
}

impl ScenarioManifest {
    /// Every file of the scenario but its manifest.
    pub fn files(&self) -> Vec<&FileEntry> {
        let mut files: Vec<&FileEntry> = self
            .shards
            .iter()
            .flat_map(|s| [&s.scans, &s.objects])
            .collect();
        files.extend(self.mcap.as_ref());
        files
    }
}

/// A scenario's line in `manifest.json`.
#[derive(Clone, Debug, Serialize)]
struct ScenarioLine {
    index: usize,
    name: String,
    seed: u64,
    split: SplitName,
    scenario_sha256: String,
    frames: u64,
    object_rows: u64,
    manifest: String,
    manifest_sha256: String,
    scans: Vec<String>,
    objects: Vec<String>,
    mcap: Option<String>,
    files: BTreeMap<String, String>,
}

#[derive(Clone, Debug, Default, Serialize)]
struct SplitTotals {
    scenarios: u64,
    frames: u64,
    object_rows: u64,
}

#[derive(Clone, Debug, Serialize)]
#[serde(rename_all = "snake_case")]
enum SourceFacts {
    Generator {
        seeds: [u64; 2],
        blocks: (usize, usize),
        traffic: String,
    },
    Scenarios {
        files: Vec<String>,
    },
}

/// `manifest.json`.
#[derive(Clone, Debug, Serialize)]
struct DatasetManifest {
    schema_version: u32,
    format_version: u32,
    tool_version: &'static str,
    licence: &'static str,
    classes: BTreeMap<u8, &'static str>,
    source: SourceFacts,
    duration: Option<f64>,
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    params: BTreeMap<String, f64>,
    frames_per_shard: usize,
    formats: Formats,
    split: Split,
    /// Sensor parameters when every scenario present has the same (else see the
    /// per-scenario manifests).
    sensor: Option<serde_json::Value>,
    scenarios_expected: usize,
    scenarios_present: usize,
    complete: bool,
    missing: Vec<usize>,
    seeds: Vec<u64>,
    frames: u64,
    object_rows: u64,
    collisions: u64,
    splits: BTreeMap<SplitName, SplitTotals>,
    stats: ClassStats,
    scenarios: Vec<ScenarioLine>,
}

// ---------------------------------------------------------------------------------------
// File names.

fn tag(index: usize) -> String {
    format!("{index:05}")
}

/// `scans-<i>-<k>.parquet`.
pub fn scans_name(index: usize, shard: usize) -> String {
    format!("scans-{}-{shard:04}.parquet", tag(index))
}

/// `objects-<i>-<k>.parquet`.
pub fn objects_name(index: usize, shard: usize) -> String {
    format!("objects-{}-{shard:04}.parquet", tag(index))
}

/// `scan-<i>.mcap`.
pub fn mcap_name(index: usize) -> String {
    format!("scan-{}.mcap", tag(index))
}

/// `scenario-<i>.json`.
pub fn scenario_manifest_name(index: usize) -> String {
    format!("scenario-{}.json", tag(index))
}

const TOP_LEVEL: [&str; 3] = ["manifest.json", "README.md", "timing.json"];

/// The scenario index a dataset file name belongs to (partial or not), if any.
fn scenario_of(name: &str) -> Option<usize> {
    let name = name.strip_suffix(PARTIAL).unwrap_or(name);
    let digits = if let Some(rest) = name.strip_prefix("scenario-") {
        rest.strip_suffix(".json")?
    } else if let Some(rest) = name.strip_prefix("scan-") {
        rest.strip_suffix(".mcap")?
    } else if let Some(rest) = name
        .strip_prefix("scans-")
        .or_else(|| name.strip_prefix("objects-"))
    {
        rest.strip_suffix(".parquet")?.split_once('-')?.0
    } else {
        return None;
    };
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// A top-level temporary: `manifest.json.<tag>.partial` and the like.
fn is_top_level_partial(name: &str) -> bool {
    is_tagged_partial(name, &TOP_LEVEL)
}

fn json_bytes<T: Serialize>(path: &Path, value: &T) -> Result<Vec<u8>, OutputError> {
    let mut text = serde_json::to_vec_pretty(value).map_err(|source| OutputError::Json {
        path: path.display().to_string(),
        source,
    })?;
    text.push(b'\n');
    Ok(text)
}

// ---------------------------------------------------------------------------------------
// Planning.

/// One scenario of the list, before it is built.
struct Planned {
    index: usize,
    /// `<name>#<seed>`, the key of its split.
    split_key: String,
    spec: ScenarioSpec,
    /// For files: the loaded scenario and its text (loaded up front so that bad files fail
    /// before any work). For generated cities: `None` (generated when built).
    loaded: Option<(Scenario, String)>,
}

fn spec_for(options: &DatasetOptions, source: ScenarioSource) -> ScenarioSpec {
    ScenarioSpec {
        source,
        duration: options.duration,
        params: options.params.clone(),
        frames_per_shard: options.frames_per_shard,
        formats: options.formats,
        split: options.split,
        tool_version: env!("CARGO_PKG_VERSION").to_owned(),
        format_version: FORMAT_VERSION,
    }
}

fn scenario_count(source: &Source) -> usize {
    match source {
        Source::Generator { seeds, .. } => {
            usize::try_from(seeds.end.saturating_sub(seeds.start)).unwrap_or(usize::MAX)
        }
        Source::Scenarios(paths) => paths.len(),
    }
}

fn owned(options: &DatasetOptions, index: usize) -> bool {
    options.shard.is_none_or(|(i, n)| index % n == i)
}

/// The expected spec of scenario `index` and, when `load`, the plan to build it.
fn plan(options: &DatasetOptions, index: usize, load: bool) -> Result<Planned, DatasetError> {
    match &options.source {
        Source::Generator {
            seeds,
            blocks,
            traffic,
        } => {
            let seed = seeds.start + index as u64;
            let city = CityOptions {
                seed,
                blocks: *blocks,
                traffic: *traffic,
            };
            Ok(Planned {
                index,
                split_key: format!("{}#{seed}", scenegen::generate::scenario_name(&city)),
                spec: spec_for(
                    options,
                    ScenarioSource::Generator {
                        seed,
                        blocks: *blocks,
                        traffic: traffic.name().to_owned(),
                    },
                ),
                loaded: None,
            })
        }
        Source::Scenarios(paths) => {
            let path = paths.get(index).ok_or_else(|| {
                DatasetError::invalid(
                    DatasetOption::Scenarios,
                    &index.to_string(),
                    "no such scenario".into(),
                )
            })?;
            let (key, sha, loaded) = if load {
                let (scenario, text) = crate::defaults::load_scenario(Some(path), &options.params)?;
                let key = format!("{}#{}", scenario.name, scenario.seed);
                (key, sha256_hex(text.as_bytes()), Some((scenario, text)))
            } else {
                let text = std::fs::read(path).map_err(|e| OutputError::io(path, e))?;
                (String::new(), sha256_hex(&text), None)
            };
            Ok(Planned {
                index,
                split_key: key,
                spec: spec_for(
                    options,
                    ScenarioSource::File {
                        path: path.display().to_string(),
                        sha256: sha,
                    },
                ),
                loaded,
            })
        }
    }
}

/// The point in [0, 1) of a split key.
fn split_point(key: &str) -> f64 {
    let digest = Sha256::digest(key.as_bytes());
    let mut first = [0u8; 8];
    for (dst, src) in first.iter_mut().zip(digest.iter()) {
        *dst = *src;
    }
    (u64::from_be_bytes(first) >> 11) as f64 / (1u64 << 53) as f64
}

// ---------------------------------------------------------------------------------------
// Building one scenario.

fn read_scenario_manifest(path: &Path) -> Option<ScenarioManifest> {
    let text = std::fs::read(path).ok()?;
    serde_json::from_slice(&text).ok()
}

/// The manifest, if present, made with `spec` and with every file matching its checksum.
fn verified(dir: &Dir, planned: &Planned) -> Option<ScenarioManifest> {
    let manifest = read_scenario_manifest(&dir.file(&scenario_manifest_name(planned.index)))?;
    if manifest.schema_version != SCHEMA_VERSION
        || manifest.index != planned.index
        || manifest.spec != planned.spec
    {
        return None;
    }
    let intact = manifest
        .files()
        .iter()
        .all(|f| sha256_file(&dir.file(&f.file)).is_ok_and(|sha| sha == f.sha256));
    intact.then_some(manifest)
}

struct Shard {
    k: usize,
    first_frame: u64,
    writer: DatasetWriter,
}

fn open_shard(dir: &Dir, index: usize, k: usize, first_frame: u64) -> Result<Shard, OutputError> {
    let writer = DatasetWriter::create_files(
        &dir.partial(&scans_name(index, k)),
        &dir.partial(&objects_name(index, k)),
    )?;
    Ok(Shard {
        k,
        first_frame,
        writer,
    })
}

fn close_shard(dir: &Dir, index: usize, shard: Shard) -> Result<ShardEntry, OutputError> {
    let (frames, object_rows) = shard.writer.finish_synced()?;
    let entry = |name: String, rows: u64| -> Result<FileEntry, OutputError> {
        let temporary = dir.partial(&name);
        let sha256 = sha256_file(&temporary)?;
        dir.commit(&temporary, &name)?;
        Ok(FileEntry {
            file: name,
            rows,
            sha256,
        })
    };
    let scans = entry(scans_name(index, shard.k), frames)?;
    let objects = entry(objects_name(index, shard.k), object_rows)?;
    Ok(ShardEntry {
        shard: shard.k,
        first_frame: shard.first_frame,
        frames,
        scans,
        objects,
    })
}

/// Builds one scenario from scratch (its earlier files, if any, are removed first, the
/// manifest before anything else).
fn build_scenario(
    dir: &Dir,
    options: &DatasetOptions,
    planned: Planned,
    existing: &[String],
) -> Result<ScenarioManifest, DatasetError> {
    let index = planned.index;
    let manifest_name = scenario_manifest_name(index);
    dir.remove(&manifest_name)?;
    dir.sync_dir()?;
    for name in existing {
        dir.remove(name)?;
    }

    let (scenario, text) = match planned.loaded {
        Some(loaded) => loaded,
        None => match &planned.spec.source {
            ScenarioSource::Generator {
                seed,
                blocks,
                traffic,
            } => {
                let traffic: Traffic = traffic.parse().unwrap_or_default();
                let scenario = scenegen::generate::generate(&CityOptions {
                    seed: *seed,
                    blocks: *blocks,
                    traffic,
                })
                .map_err(|source| DatasetError::Generate {
                    seed: *seed,
                    source,
                })?;
                let text = scenegen::to_ron(&scenario);
                (scenario, text)
            }
            ScenarioSource::File { path, .. } => {
                crate::defaults::load_scenario(Some(Path::new(path)), &options.params)?
            }
        },
    };
    let sim_options = SimOptions {
        seed: None,
        duration: options.duration,
    };
    let mut simulator =
        Simulator::new(&scenario, &sim_options).map_err(|source| DatasetError::Sim {
            scenario: scenario.name.clone(),
            source,
        })?;
    let sensor =
        serde_json::to_value(crate::simulate::sensor_facts(&simulator)).map_err(|source| {
            OutputError::Json {
                path: manifest_name.clone(),
                source,
            }
        })?;
    let per_shard = options.frames_per_shard as u64;
    let mut shards = Vec::new();
    let mut current: Option<Shard> = None;
    let mut mcap = if options.formats.mcap {
        Some(McapWriter::create(
            &dir.partial(&mcap_name(index)),
            scenario.ego.mount,
        )?)
    } else {
        None
    };
    let mut counts = Counts::default();
    let mut frames = 0u64;
    let mut object_rows = 0u64;
    let mut collisions = 0u64;
    while let Some(frame) = simulator.next_frame() {
        if options.formats.parquet {
            let full = current
                .as_ref()
                .is_some_and(|s| s.writer.frames() >= per_shard);
            if full && let Some(shard) = current.take() {
                shards.push(close_shard(dir, index, shard)?);
            }
            let shard = match current.take() {
                Some(shard) => shard,
                None => open_shard(dir, index, shards.len(), frames)?,
            };
            let shard = current.insert(shard);
            shard.writer.write(&frame)?;
        }
        if let Some(m) = mcap.as_mut() {
            m.write(&frame)?;
        }
        counts.add(&frame);
        frames += 1;
        object_rows += frame.truth.objects.len() as u64;
        collisions += frame.truth.collisions.len() as u64;
    }
    if let Some(shard) = current.take() {
        shards.push(close_shard(dir, index, shard)?);
    }
    let (mcap_entry, mcap_topics) = match mcap {
        Some(m) => {
            let topics = m.finish()?;
            let name = mcap_name(index);
            let temporary = dir.partial(&name);
            let sha256 = sha256_file(&temporary)?;
            dir.commit(&temporary, &name)?;
            let topics: BTreeMap<String, u64> =
                topics.into_iter().map(|(t, n)| (t.to_owned(), n)).collect();
            let rows = topics.values().sum();
            (
                Some(FileEntry {
                    file: name,
                    rows,
                    sha256,
                }),
                topics,
            )
        }
        None => (None, BTreeMap::new()),
    };
    let split_point = split_point(&planned.split_key);
    let manifest = ScenarioManifest {
        schema_version: SCHEMA_VERSION,
        index,
        name: scenario.name.clone(),
        spec: planned.spec,
        seed: simulator.seed(),
        scenario_sha256: sha256_hex(text.as_bytes()),
        split: options.split.assign(split_point),
        split_point,
        duration: simulator.scenario().duration,
        sensor,
        frames,
        object_rows,
        collisions,
        shards,
        mcap: mcap_entry,
        mcap_topics,
        stats: counts.stats(),
    };
    let temporary = dir.partial(&manifest_name);
    dir.write_file(
        &temporary,
        &manifest_name,
        &json_bytes(&temporary, &manifest)?,
    )?;
    Ok(manifest)
}

// ---------------------------------------------------------------------------------------
// The whole dataset.

/// Builds (or completes, or checks) the dataset described by `options`: the scenarios of
/// this run's shard are built in parallel (rayon), those already complete are kept, and
/// `manifest.json` and `README.md` are rewritten from every scenario manifest present.
/// `progress(done, total)` is called, from any thread, as each of this run's scenarios is
/// done (built or kept), in scenarios.
///
/// Same options, same files, byte for byte, whatever the thread count, the sharding or the
/// interruptions (`timing.json` excepted).
pub fn build_dataset(
    options: &DatasetOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<DatasetSummary, DatasetError> {
    let start = Instant::now();
    options.validate()?;
    let out = &options.out;
    let dir = Dir::new(
        out.clone(),
        std::env::var(ABORT_AFTER_FILES_ENV)
            .ok()
            .and_then(|v| v.trim().parse().ok()),
    );

    let total = scenario_count(&options.source);
    let mine: Vec<usize> = (0..total).filter(|&i| owned(options, i)).collect();
    // Files (and their problems) are checked before any work.
    let plans: Vec<Planned> = mine
        .iter()
        .map(|&i| plan(options, i, true))
        .collect::<Result<_, _>>()?;
    // Only then the directory: bad input leaves none behind.
    prepare_dir(out)?;

    let mut by_scenario: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for name in list_dir(out)? {
        if let Some(i) = scenario_of(&name) {
            by_scenario.entry(i).or_default().push(name);
        }
    }
    let done = AtomicUsize::new(0);
    let assigned = plans.len() as u64;
    let outcomes: Vec<Result<(bool, u64), DatasetError>> = plans
        .into_par_iter()
        .map(|planned| {
            let index = planned.index;
            let existing = by_scenario.get(&index).map(Vec::as_slice).unwrap_or(&[]);
            let result = match verified(&dir, &planned) {
                Some(manifest) => {
                    // Complete: remove whatever else carries its index (temporaries, files
                    // of an older layout).
                    let keep: BTreeSet<String> = manifest
                        .files()
                        .iter()
                        .map(|f| f.file.clone())
                        .chain([scenario_manifest_name(index)])
                        .collect();
                    for name in existing.iter().filter(|n| !keep.contains(*n)) {
                        dir.remove(name)?;
                    }
                    Ok((false, manifest.frames))
                }
                None => build_scenario(&dir, options, planned, existing).map(|m| (true, m.frames)),
            };
            let n = done.fetch_add(1, Ordering::SeqCst) as u64 + 1;
            progress(n, assigned);
            result
        })
        .collect();
    let mut built = 0;
    let mut skipped = 0;
    let mut frames_built = 0;
    for outcome in outcomes {
        let (was_built, frames) = outcome?;
        if was_built {
            built += 1;
            frames_built += frames;
        } else {
            skipped += 1;
        }
    }

    let merged = write_top_level(&dir, options, total)?;
    let wall_s = start.elapsed().as_secs_f64();
    let summary = DatasetSummary {
        dir: out.clone(),
        scenarios: total,
        assigned: mine.len(),
        built,
        skipped,
        frames_built,
        present: merged.scenarios_present,
        complete: merged.complete,
        frames: merged.frames,
        object_rows: merged.object_rows,
        wall_s,
    };
    let timing = serde_json::json!({
        "shard": shared::shard_text(options.shard),
        "threads": rayon::current_num_threads(),
        "scenarios_built": built,
        "scenarios_kept": skipped,
        "frames_built": frames_built,
        "wall_s": wall_s,
        "scans_per_s": if wall_s > 0.0 { frames_built as f64 / wall_s } else { 0.0 },
    });
    let temporary = dir.own_partial("timing.json");
    dir.write_file(&temporary, "timing.json", &json_bytes(&temporary, &timing)?)?;
    Ok(summary)
}

/// Creates the directory, or checks that an existing one is empty or holds a dataset.
fn prepare_dir(out: &Path) -> Result<(), DatasetError> {
    let ours = shared::prepare_dir(out, &|n| {
        n == "manifest.json" || scenario_of(n).is_some() || is_top_level_partial(n)
    })?;
    if ours {
        Ok(())
    } else {
        Err(DatasetError::NotADataset {
            path: out.display().to_string(),
        })
    }
}

/// Writes `README.md` and `manifest.json` from the scenario manifests present, again until
/// no scenario manifest appeared meanwhile (so the last of several concurrent shard jobs
/// writes the complete ones).
fn write_top_level(
    dir: &Dir,
    options: &DatasetOptions,
    total: usize,
) -> Result<DatasetManifest, DatasetError> {
    // The expected specs of every scenario, to tell this dataset's manifests from stale ones.
    let specs: Vec<ScenarioSpec> = (0..total)
        .map(|i| plan(options, i, false).map(|p| p.spec))
        .collect::<Result<_, _>>()?;
    let is_manifest = |n: &str| n.starts_with("scenario-") && n.ends_with(".json");
    shared::rewrite_top_level(dir, &TOP_LEVEL, dir, &is_manifest, |present| {
        let mut manifests = Vec::new();
        for i in 0..total {
            let name = scenario_manifest_name(i);
            if present.binary_search(&name).is_err() {
                continue;
            }
            let path = dir.file(&name);
            let Ok(bytes) = std::fs::read(&path) else {
                continue;
            };
            let Ok(m) = serde_json::from_slice::<ScenarioManifest>(&bytes) else {
                continue;
            };
            if m.schema_version == SCHEMA_VERSION
                && m.index == i
                && specs.get(i).is_some_and(|s| *s == m.spec)
            {
                manifests.push((m, sha256_hex(&bytes)));
            }
        }
        let manifest = dataset_manifest(options, total, &manifests);
        let card = dataset_card(options, &manifest);
        dir.write_shared("README.md", card.as_bytes())?;
        dir.write_shared(
            "manifest.json",
            &json_bytes(Path::new("manifest.json"), &manifest)?,
        )?;
        Ok(manifest)
    })
}

fn dataset_manifest(
    options: &DatasetOptions,
    total: usize,
    manifests: &[(ScenarioManifest, String)],
) -> DatasetManifest {
    let mut stats = ClassStats::default();
    let mut splits: BTreeMap<SplitName, SplitTotals> = SplitName::ALL
        .iter()
        .map(|s| (*s, SplitTotals::default()))
        .collect();
    let mut lines = Vec::new();
    let mut sensors = BTreeSet::new();
    let mut sensor = None;
    for (m, sha) in manifests {
        stats.merge(&m.stats);
        let t = splits.entry(m.split).or_default();
        t.scenarios += 1;
        t.frames += m.frames;
        t.object_rows += m.object_rows;
        let key = m.sensor.to_string();
        if sensors.insert(key) {
            sensor = Some(m.sensor.clone());
        }
        lines.push(ScenarioLine {
            index: m.index,
            name: m.name.clone(),
            seed: m.seed,
            split: m.split,
            scenario_sha256: m.scenario_sha256.clone(),
            frames: m.frames,
            object_rows: m.object_rows,
            manifest: scenario_manifest_name(m.index),
            manifest_sha256: sha.clone(),
            scans: m.shards.iter().map(|s| s.scans.file.clone()).collect(),
            objects: m.shards.iter().map(|s| s.objects.file.clone()).collect(),
            mcap: m.mcap.as_ref().map(|f| f.file.clone()),
            files: m
                .files()
                .iter()
                .map(|f| (f.file.clone(), f.sha256.clone()))
                .collect(),
        });
    }
    let present: BTreeSet<usize> = manifests.iter().map(|(m, _)| m.index).collect();
    let missing: Vec<usize> = (0..total).filter(|i| !present.contains(i)).collect();
    let source = match &options.source {
        Source::Generator {
            seeds,
            blocks,
            traffic,
        } => SourceFacts::Generator {
            seeds: [seeds.start, seeds.end],
            blocks: *blocks,
            traffic: traffic.name().to_owned(),
        },
        Source::Scenarios(paths) => SourceFacts::Scenarios {
            files: paths.iter().map(|p| p.display().to_string()).collect(),
        },
    };
    DatasetManifest {
        schema_version: SCHEMA_VERSION,
        format_version: FORMAT_VERSION,
        tool_version: env!("CARGO_PKG_VERSION"),
        licence: LICENCE,
        classes: class_map(),
        source,
        duration: options.duration,
        params: options.params.clone(),
        frames_per_shard: options.frames_per_shard,
        formats: options.formats,
        split: options.split,
        sensor: if sensors.len() == 1 { sensor } else { None },
        scenarios_expected: total,
        scenarios_present: manifests.len(),
        complete: missing.is_empty(),
        missing,
        seeds: manifests.iter().map(|(m, _)| m.seed).collect(),
        frames: manifests.iter().map(|(m, _)| m.frames).sum(),
        object_rows: manifests.iter().map(|(m, _)| m.object_rows).sum(),
        collisions: manifests.iter().map(|(m, _)| m.collisions).sum(),
        splits,
        stats,
        scenarios: lines,
    }
}

fn dataset_card(options: &DatasetOptions, m: &DatasetManifest) -> String {
    let mut c = String::new();
    let _ = writeln!(c, "# urbanscan dataset\n");
    let _ = writeln!(
        c,
        "Synthetic labelled 2D laser scans: a simulated SICK LMS200 on a car driving through \
         urban scenes, every beam and every object labelled with ground truth \
         (generated by urbanscan {}).\n",
        m.tool_version
    );
    match &options.source {
        Source::Generator {
            seeds,
            blocks,
            traffic,
        } => {
            let _ = writeln!(
                c,
                "Source: procedurally generated cities, seeds {}..{} (end excluded), {}x{} blocks, {traffic} traffic.\n",
                seeds.start, seeds.end, blocks.0, blocks.1
            );
        }
        Source::Scenarios(paths) => {
            let _ = writeln!(c, "Source: {} scenario files.\n", paths.len());
        }
    }
    let _ = writeln!(c, "## Contents\n");
    if m.complete {
        let _ = writeln!(
            c,
            "Complete: all {} scenarios are present.\n",
            m.scenarios_expected
        );
    } else {
        let _ = writeln!(
            c,
            "**Incomplete**: {} of {} scenarios are present (missing indices: {}). Rerun the \
             command below (or the missing shards) to complete it.\n",
            m.scenarios_present,
            m.scenarios_expected,
            m.missing
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let _ = writeln!(
        c,
        "| split | scenarios | frames (scan rows) | object rows |"
    );
    let _ = writeln!(c, "|---|---|---|---|");
    for (split, t) in &m.splits {
        let _ = writeln!(
            c,
            "| {} | {} | {} | {} |",
            split.name(),
            t.scenarios,
            t.frames,
            t.object_rows
        );
    }
    let _ = writeln!(
        c,
        "| total | {} | {} | {} |\n",
        m.scenarios_present, m.frames, m.object_rows
    );
    let formats = match (options.formats.parquet, options.formats.mcap) {
        (true, true) => "Parquet shards and one ROS 2 MCAP bag per scenario",
        (true, false) => "Parquet shards",
        _ => "one ROS 2 MCAP bag per scenario",
    };
    let _ = writeln!(
        c,
        "Files: {formats}; at most {} frames per shard. Splits are assigned per scenario \
         (from a hash of its name and seed), so no scenario is in two splits. \
         `manifest.json` lists every scenario with its split, files and SHA-256; \
         `scenario-<i>.json` holds each scenario's details. Layout and schemas: \
         urbanscan's `docs/datasets.md` and `docs/outputs.md`.\n",
        m.frames_per_shard
    );
    let _ = writeln!(c, "## Class statistics\n");
    let _ = writeln!(
        c,
        "Beams: beams whose true ray hits the class; returns: of those, beams with a measured \
         (finite) range; object rows: rows of `objects-*.parquet`; moving fraction: moving \
         object rows / object rows.\n"
    );
    let _ = writeln!(
        c,
        "| id | class | beams | returns | object rows | moving object rows | moving fraction |"
    );
    let _ = writeln!(c, "|---|---|---|---|---|---|---|");
    for (id, name) in &m.classes {
        let get = |map: &BTreeMap<String, u64>| map.get(*name).copied().unwrap_or(0);
        let rows = get(&m.stats.object_rows);
        let moving = get(&m.stats.moving_object_rows);
        let fraction = if rows > 0 {
            format!("{:.4}", moving as f64 / rows as f64)
        } else {
            "-".to_owned()
        };
        let _ = writeln!(
            c,
            "| {id} | {name} | {} | {} | {rows} | {moving} | {fraction} |",
            get(&m.stats.beams),
            get(&m.stats.returns)
        );
    }
    let _ = writeln!(c);
    let _ = writeln!(c, "## Loading\n");
    let _ = writeln!(c, "With pyarrow (the training split's scans):\n");
    let _ = writeln!(
        c,
        "```python\n\
import json\n\
import pyarrow as pa\n\
import pyarrow.parquet as pq\n\
\n\
manifest = json.load(open(\"manifest.json\"))\n\
train = [s for s in manifest[\"scenarios\"] if s[\"split\"] == \"train\"]\n\
scans = pa.concat_tables(pq.read_table(f) for s in train for f in s[\"scans\"])\n\
objects = pa.concat_tables(pq.read_table(f) for s in train for f in s[\"objects\"])\n\
print(scans.num_rows, \"scans,\", objects.num_rows, \"object rows\")\n\
```\n"
    );
    let _ = writeln!(
        c,
        "With polars (every object row, with the file it came from; frame numbers restart \
         in each scenario):\n"
    );
    let _ = writeln!(
        c,
        "```python\n\
import polars as pl\n\
\n\
objects = pl.scan_parquet(\"objects-*.parquet\", include_file_paths=\"file\")\n\
print(objects.group_by(\"class\").agg(pl.len(), pl.col(\"moving\").mean()).collect())\n\
```\n"
    );
    if options.formats.mcap {
        let _ = writeln!(
            c,
            "The `scan-<i>.mcap` bags (`/scan`, `/tf`, `/tf_static`, `/ground_truth/objects`) \
             open in Foxglove, `ros2 bag play`, or Python's `mcap-ros2-support`.\n"
        );
    }
    let _ = writeln!(c, "## Licence\n\n{LICENCE}\n");
    if let Some(made_with) = &options.made_with {
        let _ = writeln!(c, "## Made with\n");
        c.push_str(made_with);
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_map_back_to_their_scenario() {
        assert_eq!(scenario_of(&scans_name(3, 1)), Some(3));
        assert_eq!(scenario_of(&objects_name(12, 0)), Some(12));
        assert_eq!(scenario_of(&mcap_name(7)), Some(7));
        assert_eq!(scenario_of(&scenario_manifest_name(0)), Some(0));
        assert_eq!(scenario_of("scans-00003-0001.parquet.partial"), Some(3));
        assert_eq!(scenario_of("manifest.json"), None);
        assert_eq!(scenario_of("scans-x-1.parquet"), None);
        assert!(is_top_level_partial("manifest.json.123.partial"));
        let own = format!("manifest.json.{}{PARTIAL}", shared::process_tag());
        assert!(
            is_top_level_partial(&own) && scenario_of(&own).is_none(),
            "{own}"
        );
        assert_eq!(shared::process_tag(), shared::process_tag());
        assert!(!is_top_level_partial("scenario-00001.json.partial"));
    }

    #[test]
    fn split_points_are_spread_and_assigned_by_fraction() {
        let s = Split::default();
        let mut counts = BTreeMap::new();
        for seed in 0..2000 {
            let u = split_point(&format!("city-{seed}-2x2-medium#{seed}"));
            assert!((0.0..1.0).contains(&u));
            *counts.entry(s.assign(u)).or_insert(0) += 1;
        }
        assert!(
            (1500..1700).contains(&counts[&SplitName::Train]),
            "{counts:?}"
        );
        assert!((130..270).contains(&counts[&SplitName::Val]), "{counts:?}");
        let only_train = Split {
            train: 1.0,
            val: 0.0,
            test: 0.0,
        };
        assert_eq!(only_train.assign(0.999_999), SplitName::Train);
        let no_test = Split {
            train: 0.5,
            val: 0.5,
            test: 0.0,
        };
        assert_eq!(no_test.assign(0.999_999_999_999), SplitName::Val);
    }
}
