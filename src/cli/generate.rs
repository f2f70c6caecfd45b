//! `urbanscan generate`: a procedurally generated city as a scenario file.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use super::args::parse_blocks;

#[derive(Args)]
pub struct GenerateArgs {
    /// Seed of the city (and of the scenario).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0)]
    seed: u64,
    /// Blocks as WxH (1 to 30 each).
    #[arg(long, default_value = "4x4", value_parser = parse_blocks)]
    blocks: (usize, usize),
    /// Traffic level: none, light, medium or heavy.
    #[arg(long, default_value = "medium")]
    traffic: scenegen::Traffic,
    /// Output file (standard output when omitted).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Use this OpenStreetMap extract (.osm.pbf) as the base map instead of a street
    /// grid (as `import-osm` with the seed and traffic level; `--blocks` is ignored).
    #[arg(long)]
    osm: Option<PathBuf>,
}

pub fn run(args: GenerateArgs) -> Result<()> {
    let GenerateArgs {
        seed,
        blocks,
        traffic,
        out,
        osm,
    } = args;
    if let Some(file) = osm {
        let options = scenegen::osm::ImportOptions {
            traffic,
            seed,
            ..Default::default()
        };
        return super::import_osm::import(&file, &options, out.as_deref());
    }
    let options = scenegen::generate::CityOptions {
        seed,
        blocks,
        traffic,
    };
    let scenario = scenegen::generate::generate(&options)?;
    let text = scenegen::to_ron(&scenario);
    match out {
        Some(path) => {
            urbanscan::testing::write_atomically(&path, &text)?;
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
