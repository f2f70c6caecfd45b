//! `urbanscan simulate`: a scenario's labelled scans written to Parquet, streaming, with a
//! manifest. The directory appears only when complete (see [`crate::output::StagingDir`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::sync_channel;

use serde::Serialize;

use sim::{Frame, Scenario, SimOptions, Simulator};

use crate::output::manifest::{self, FORMAT_VERSION};
use crate::output::parquet::DatasetWriter;
use crate::output::{OutputError, StagingDir};

/// Why a simulation could not be written.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    /// The scenario is invalid.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// The derived sensor parameters recorded in manifests.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorFacts {
    /// Every configured setting.
    pub config: sim::SensorConfig,
    /// Beams per scan.
    pub beams: usize,
    /// Scans per second.
    pub scan_rate_hz: f64,
    /// Bearing of the first beam, radians.
    pub angle_min: f64,
    /// Bearing step, radians.
    pub angle_increment: f64,
    /// Time step between beams of one sweep, seconds.
    pub time_increment: f64,
}

/// `manifest.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Manifest {
    /// Version of the output formats.
    pub format_version: u32,
    /// Version of urbanscan that wrote it.
    pub tool_version: &'static str,
    /// Scenario name.
    pub scenario: String,
    /// SHA-256 of the scenario file's text.
    pub scenario_sha256: String,
    /// Seed used.
    pub seed: u64,
    /// Simulated duration, seconds.
    pub duration: f64,
    /// Sensor parameters.
    pub sensor: SensorFacts,
    /// Class id → name.
    pub classes: BTreeMap<u8, &'static str>,
    /// Scans written.
    pub frames: u64,
    /// Object rows written.
    pub object_rows: u64,
    /// Contacts reported (also in `collisions.jsonl`).
    pub collisions: u64,
    /// File name → SHA-256.
    pub files: BTreeMap<String, String>,
}

/// Sensor parameters of a simulator, for manifests.
pub fn sensor_facts(simulator: &Simulator) -> SensorFacts {
    let sensor = simulator.sensor();
    SensorFacts {
        config: simulator.scenario().sensor.clone(),
        beams: sensor.beam_count(),
        scan_rate_hz: sensor.scan_rate_hz,
        angle_min: sensor.angle_min(),
        angle_increment: sensor.angle_increment,
        time_increment: sensor.time_increment,
    }
}

/// Class id → name, for manifests.
pub fn class_map() -> BTreeMap<u8, &'static str> {
    sim::truth::CLASS_MAP.iter().copied().collect()
}

/// Simulates `scenario` (whose source text is `source`, for its checksum) and writes
/// `scans.parquet`, `objects.parquet`, `collisions.jsonl` and `manifest.json` into `out`.
pub fn simulate_to_dir(
    scenario: &Scenario,
    source: &str,
    options: &SimOptions,
    out: &Path,
    mut progress: impl FnMut(u64, u64),
) -> Result<(PathBuf, Manifest), SimulateError> {
    let mut simulator = Simulator::new(scenario, options)?;
    let staging = StagingDir::new(out)?;
    let mut writer = DatasetWriter::create(&staging.path(""))?;
    let collisions_path = staging.path("collisions.jsonl");
    let mut collisions = String::new();
    let mut n_collisions = 0u64;
    let total = simulator.scan_count();
    let facts = sensor_facts(&simulator);
    let seed = simulator.seed();
    let mut done = 0;
    // The simulator runs on its own thread and hands frames to this one, which encodes
    // them: on a generated 9×9 city writing is a third of the time (BENCHMARKS.md). The
    // frames arrive in order, so the files are those of one thread, byte for byte.
    let (tx, rx) = sync_channel::<Frame>(64);
    std::thread::scope(|scope| -> Result<(), SimulateError> {
        scope.spawn(move || {
            while let Some(frame) = simulator.next_frame() {
                if tx.send(frame).is_err() {
                    break;
                }
            }
        });
        // On a write error `rx` is dropped on return, which stops the simulator.
        for frame in rx {
            writer.write(&frame)?;
            for c in &frame.truth.collisions {
                let line = serde_json::json!({
                    "frame": frame.scan.frame, "time": c.time, "a": c.a, "b": c.b
                });
                collisions.push_str(&line.to_string());
                collisions.push('\n');
                n_collisions += 1;
            }
            done += 1;
            progress(done, total);
        }
        Ok(())
    })?;
    let (frames, object_rows) = writer.finish()?;
    std::fs::write(&collisions_path, collisions)
        .map_err(|e| OutputError::io(&collisions_path, e))?;
    let mut files = BTreeMap::new();
    for f in ["scans.parquet", "objects.parquet", "collisions.jsonl"] {
        files.insert(f.to_string(), manifest::sha256_file(&staging.path(f))?);
    }
    let manifest = Manifest {
        format_version: FORMAT_VERSION,
        tool_version: env!("CARGO_PKG_VERSION"),
        scenario: scenario.name.clone(),
        scenario_sha256: manifest::sha256_hex(source.as_bytes()),
        seed,
        duration: options.duration.unwrap_or(scenario.duration),
        sensor: facts,
        classes: class_map(),
        frames,
        object_rows,
        collisions: n_collisions,
        files,
    };
    manifest::write_json(&staging.path("manifest.json"), &manifest)?;
    let dir = staging.commit()?;
    Ok((dir, manifest))
}
