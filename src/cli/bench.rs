//! `urbanscan bench`: throughput on this machine.

use anyhow::{Result, bail};
use clap::Args;

#[derive(Args)]
pub struct BenchArgs {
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
}

pub fn run(args: BenchArgs) -> Result<()> {
    let BenchArgs { json, scans, drive } = args;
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
        println!("generated 9x9 city (medium traffic), 600 s:");
        println!(
            "  simulator (full)                {:>10.0} scans/s",
            b.city_sim_scans_per_s
        );
        println!(
            "  simulate (Parquet written)      {:>10.0} scans/s",
            b.simulate_scans_per_s
        );
    }
    Ok(())
}
