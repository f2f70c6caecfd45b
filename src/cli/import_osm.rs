//! `urbanscan import-osm`: an OpenStreetMap extract turned into a scenario.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use clap::Args;

use super::args::{numbers, parse_import_traffic};

#[derive(Args)]
pub struct ImportOsmArgs {
    /// The extract.
    file: PathBuf,
    /// Only this box: MINLON,MINLAT,MAXLON,MAXLAT (degrees).
    #[arg(long)]
    bbox: Option<String>,
    /// Origin of the local metric frame: LAT,LON (degrees; default the box's centre).
    #[arg(long)]
    origin: Option<String>,
    /// Traffic level: none, light, medium or heavy.
    #[arg(long, default_value = "medium", value_parser = parse_import_traffic)]
    traffic: scenegen::Traffic,
    /// Seed of the traffic and parking draws (and the scenario's seed).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0)]
    seed: u64,
    /// Do not park cars along residential streets.
    #[arg(long)]
    no_parked_cars: bool,
    /// Output scenario file.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: ImportOsmArgs) -> Result<()> {
    let bbox = args
        .bbox
        .as_deref()
        .map(|b| numbers::<4>(b, "--bbox", "MINLON,MINLAT,MAXLON,MAXLAT"))
        .transpose()?;
    let origin = args
        .origin
        .as_deref()
        .map(|o| numbers::<2>(o, "--origin", "LAT,LON").map(|[lat, lon]| (lat, lon)))
        .transpose()?;
    let options = scenegen::osm::ImportOptions {
        bbox,
        origin,
        traffic: args.traffic,
        seed: args.seed,
        parked_cars: !args.no_parked_cars,
    };
    import(&args.file, &options, Some(&args.out))
}

/// Imports `file` and writes the scenario to `out` (standard output when `None`).
pub fn import(
    file: &Path,
    options: &scenegen::osm::ImportOptions,
    out: Option<&Path>,
) -> Result<()> {
    let import = scenegen::osm::import(file, options)?;
    for warning in &import.warnings {
        eprintln!("warning: {warning}");
    }
    let text = import.to_ron();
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
