//! `urbanscan calibrate-sensor`: fit the LMS noise model to a recording and write the
//! fitted `sensor` block.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use urbanscan::fidelity::{self, calibrate};

#[derive(Args)]
pub struct CalibrateSensorArgs {
    /// The recording of the scanner to fit (CARMEN, JSON lines, MCAP; plain or .gz).
    recording: PathBuf,
    /// Where to write the fitted `sensor` block (RON; paste it into a scenario's
    /// `sensor:` field).
    #[arg(long, value_name = "SENSOR.ron")]
    out: PathBuf,
    /// The scene simulated to match the statistics (default: the built-in indoor floor,
    /// scenarios/sensor-hall.ron). Its `sensor` block is the starting point.
    #[arg(long, value_name = "SCENARIO.ron")]
    scene: Option<PathBuf>,
    /// The LaserScan topic of an MCAP recording (default /scan).
    #[arg(long)]
    topic: Option<String>,
    /// Fixed-point rounds.
    #[arg(long, default_value_t = 16, value_parser = clap::value_parser!(u16).range(1..=100))]
    rounds: u16,
    /// Simulated seconds of the scene per round.
    #[arg(long, default_value_t = calibrate::CalibrateOptions::default().duration, value_parser = super::args::parse_calibration_seconds)]
    duration: f64,
}

pub fn run(args: CalibrateSensorArgs) -> Result<()> {
    let target = fidelity::stats_of_file(&args.recording, args.topic.as_deref())?;
    let scene = urbanscan::defaults::load_sensor_scene(args.scene.as_deref())?;
    let options = calibrate::CalibrateOptions {
        rounds: usize::from(args.rounds),
        duration: args.duration,
        ..Default::default()
    };
    let fit = calibrate::calibrate(&target, &scene, &options)?;
    let text = calibrate::sensor_ron(&fit.sensor, &args.recording.display().to_string())
        .context("writing the sensor block")?;
    urbanscan::output::write_atomically(&args.out, &text)?;
    println!(
        "{:<26} {:>10} {:>10} {:>8}",
        "statistic", "recorded", "simulated", "mismatch"
    );
    for row in calibrate::comparison(&target, &fit.simulated) {
        let cell = |v: Option<f64>| {
            v.map_or("-".to_owned(), |v| {
                if v == 0.0 || v.abs() >= 0.01 {
                    format!("{v:.4}")
                } else {
                    format!("{v:.3e}")
                }
            })
        };
        println!(
            "{:<26} {:>10} {:>10} {:>8}",
            row.name,
            cell(row.recorded),
            cell(row.simulated),
            row.mismatch()
                .map_or("-".to_owned(), |m| format!("{:+.0} %", 100.0 * m))
        );
    }
    println!("wrote {}", args.out.display());
    Ok(())
}
