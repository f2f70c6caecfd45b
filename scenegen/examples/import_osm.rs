//! Imports an OpenStreetMap PBF extract as a scenario, as `urbanscan import-osm` does.
//!
//! `cargo run --release -p urbanscan-scenegen --example import_osm [IN.osm.pbf [OUT.ron [TRAFFIC [SEED]]]]`
//! (defaults: `assets/helsinki.osm.pbf`, `scenarios/helsinki.ron`, `medium`, `1`) writes the
//! scenario and prints the warnings, the figures and how long the import took.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use scenegen::Traffic;
use scenegen::osm::{ImportOptions, import};

fn main() -> ExitCode {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut args = std::env::args().skip(1);
    let input = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("assets/helsinki.osm.pbf"));
    let output = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("scenarios/helsinki.ron"));
    let traffic = match args.next().map(|t| t.parse::<Traffic>()) {
        None => Traffic::Medium,
        Some(Ok(level)) => level,
        Some(Err(error)) => {
            eprintln!("error: {error}");
            return ExitCode::from(2);
        }
    };
    let seed = match args.next().map(|s| s.parse::<u64>()) {
        None => 1,
        Some(Ok(seed)) => seed,
        Some(Err(error)) => {
            eprintln!("error: the seed must be a whole number: {error}");
            return ExitCode::from(2);
        }
    };
    let options = ImportOptions {
        traffic,
        seed,
        ..ImportOptions::default()
    };
    let started = Instant::now();
    let imported = match import(&input, &options) {
        Ok(imported) => imported,
        Err(error) => {
            eprintln!("error: {error}");
            return ExitCode::FAILURE;
        }
    };
    let took = started.elapsed();
    let text = imported.to_ron();
    if let Err(error) = std::fs::write(&output, &text) {
        eprintln!("error: {}: {error}", output.display());
        return ExitCode::FAILURE;
    }
    for warning in &imported.warnings {
        eprintln!("warning: {warning}");
    }
    println!("{:#?}", imported.stats);
    println!(
        "imported {} in {:.3} s; wrote {} ({} bytes)",
        input.display(),
        took.as_secs_f64(),
        output.display(),
        text.len()
    );
    ExitCode::SUCCESS
}
