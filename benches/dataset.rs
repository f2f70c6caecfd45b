//! Dataset throughput: scans simulated and written per second by
//! `urbanscan::dataset::build_dataset` on every core (rayon), Parquet only and then Parquet
//! and MCAP, over generated cities.
//!
//! `cargo bench --bench dataset` (release). Settings from the environment:
//! `URBANSCAN_BENCH_CITIES` (8), `URBANSCAN_BENCH_DURATION` (seconds per city, 60),
//! `URBANSCAN_BENCH_BLOCKS` (`4x4`), `URBANSCAN_BENCH_TRAFFIC` (`medium`). Target: at least
//! 8,000 scans/s of 361 beams to Parquet on 2 cores.

use std::path::PathBuf;
use std::time::Instant;

use urbanscan::dataset::{DatasetOptions, Formats, Source, build_dataset};

fn env<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cities: u64 = env("URBANSCAN_BENCH_CITIES", 8);
    let duration: f64 = env("URBANSCAN_BENCH_DURATION", 60.0);
    let blocks =
        scenegen::generate::parse_blocks(&env("URBANSCAN_BENCH_BLOCKS", "4x4".to_string()))?;
    let traffic: scenegen::Traffic = env("URBANSCAN_BENCH_TRAFFIC", "medium".to_string())
        .parse()
        .map_err(|e| format!("{e}"))?;
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("dataset-bench");
    println!(
        "dataset: {cities} cities ({}x{} blocks, {traffic} traffic), {duration} s each, {} threads, load average {}",
        blocks.0,
        blocks.1,
        rayon::current_num_threads(),
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    // Baseline: the same cities generated and simulated on every core, nothing written.
    let start = Instant::now();
    let seeds: Vec<u64> = (0..cities).collect();
    let setup = std::sync::Mutex::new(0.0f64);
    let frames: u64 = {
        use rayon::prelude::*;
        seeds
            .par_iter()
            .map(|&seed| -> Result<u64, String> {
                let t = Instant::now();
                let city = scenegen::generate::generate(&scenegen::generate::CityOptions {
                    seed,
                    blocks,
                    traffic,
                })
                .map_err(|e| e.to_string())?;
                let mut simulator = sim::Simulator::new(
                    &city,
                    &sim::SimOptions {
                        seed: None,
                        duration: Some(duration),
                    },
                )
                .map_err(|e| e.to_string())?;
                if let Ok(mut s) = setup.lock() {
                    *s += t.elapsed().as_secs_f64();
                }
                let mut n = 0;
                while let Some(frame) = simulator.next_frame() {
                    std::hint::black_box(&frame);
                    n += 1;
                }
                Ok(n)
            })
            .collect::<Result<Vec<u64>, String>>()?
            .iter()
            .sum()
    };
    let wall = start.elapsed().as_secs_f64();
    println!(
        "  {:<15} {frames:>7} scans in {wall:>6.2} s: {:>8.0} scans/s (generation and world set-up {:.2} s of thread time)",
        "simulate only",
        frames as f64 / wall,
        setup.lock().map(|s| *s).unwrap_or(0.0)
    );
    for (label, formats) in [
        (
            "Parquet",
            Formats {
                parquet: true,
                mcap: false,
            },
        ),
        (
            "Parquet + MCAP",
            Formats {
                parquet: true,
                mcap: true,
            },
        ),
    ] {
        let out = root.join(label.replace([' ', '+'], ""));
        let _ = std::fs::remove_dir_all(&out);
        let mut options = DatasetOptions::new(
            Source::Generator {
                seeds: 0..cities,
                blocks,
                traffic,
            },
            &out,
        );
        options.duration = Some(duration);
        options.formats = formats;
        let start = Instant::now();
        let summary = build_dataset(&options, &|_, _| {})?;
        let wall = start.elapsed().as_secs_f64();
        let bytes: u64 = std::fs::read_dir(&out)?
            .filter_map(|e| e.ok()?.metadata().ok())
            .map(|m| m.len())
            .sum();
        println!(
            "  {label:<15} {:>7} scans in {wall:>6.2} s: {:>8.0} scans/s ({:.1} MB on disk, {:.0} bytes/scan)",
            summary.frames_built,
            summary.frames_built as f64 / wall,
            bytes as f64 / 1e6,
            bytes as f64 / summary.frames_built.max(1) as f64
        );
        let _ = std::fs::remove_dir_all(&out);
    }
    println!(
        "  load average after: {}",
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    Ok(())
}
