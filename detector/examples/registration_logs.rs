//! Scan-to-scan registration on recorded or simulated logs, scored against their reference
//! poses: the fraction of consecutive pairs within 10 cm and 2°, median and p95 errors and
//! pairs per second, for the paper preset's registration and the default one, without a
//! prior (identity), with the constant-velocity guess and with odometry.
//!
//! ```text
//! cargo run --release -p urbanscan-detector --example registration_logs -- LOG.jsonl.gz...
//! ```

#[path = "../tests/common/registration_eval.rs"]
mod registration_eval;

use std::time::Instant;

use detector::DetectorConfig;
use detector::config::{InitialGuess, RegistrationConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    let presets: Vec<(&str, RegistrationConfig)> = vec![
        ("paper", DetectorConfig::paper().registration),
        ("default", RegistrationConfig::default()),
    ];
    let only = std::env::var("PRESET").ok();
    let guesses = std::env::var("GUESS").ok();
    println!(
        "| log | registration | initial guess | within 10 cm & 2° | median (cm, °) | p95 (cm, °) | global | converged | pairs/s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for path in &paths {
        let scans = urbanscan_io::read_all(path)?;
        let name = std::path::Path::new(path)
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or(path)
            .trim_end_matches(".jsonl.gz")
            .to_owned();
        for (preset, base) in &presets {
            if only.as_deref().is_some_and(|o| o != *preset) {
                continue;
            }
            for guess in [
                InitialGuess::Identity,
                InitialGuess::ConstantVelocity,
                InitialGuess::Odometry,
            ] {
                if guesses
                    .as_deref()
                    .is_some_and(|g| !g.contains(&format!("{guess:?}")))
                {
                    continue;
                }
                let mut config = RegistrationConfig {
                    initial_guess: guess,
                    ..base.clone()
                };
                if let Ok(knobs) = std::env::var("ALIGN") {
                    let v: Vec<f64> = knobs.split(',').filter_map(|k| k.parse().ok()).collect();
                    let global = &mut config.global_alignment;
                    if let [factor, levels, points, ..] = v[..] {
                        global.block_cells = factor as usize;
                        global.levels = levels as usize;
                        global.max_points = points as usize;
                    }
                }
                // ICP=normal_neighbours,min_correspondence_distance,outlier_median_factor,normal_range_factor
                if let Ok(knobs) = std::env::var("ICP") {
                    let v: Vec<f64> = knobs.split(',').filter_map(|k| k.parse().ok()).collect();
                    if let [neighbours, min_distance, factor, range_factor, ..] = v[..] {
                        config.normal_neighbours = neighbours as usize;
                        config.min_correspondence_distance = min_distance;
                        config.outlier_median_factor = factor;
                        config.normal_range_factor = range_factor;
                    }
                }
                // FAIL=verify_inlier_fraction,max_rmse,jump_margin
                if let Ok(knobs) = std::env::var("FAIL") {
                    let v: Vec<f64> = knobs.split(',').filter_map(|k| k.parse().ok()).collect();
                    if let [inliers, rmse, jump, ..] = v[..] {
                        config.failure.verify_inlier_fraction = inliers;
                        config.failure.max_rmse = rmse;
                        config.failure.jump_margin = jump;
                    }
                }
                // DEG=degeneracy_eigenvalue_threshold
                if let Some(threshold) = std::env::var("DEG").ok().and_then(|d| d.parse().ok()) {
                    config.degeneracy_eigenvalue_threshold = threshold;
                }
                // NOGLOBAL=1: global alignment and failure detection off
                if std::env::var("NOGLOBAL").is_ok() {
                    config.global_alignment.enabled = false;
                    config.failure.enabled = false;
                }
                // CYCLE=0: no convergence on a two-state cycle (the paper's iteration)
                if std::env::var("CYCLE").is_ok_and(|c| c == "0") {
                    config.cycle_convergence = false;
                }
                // RDEG=degeneracy_relative_threshold
                if let Some(r) = std::env::var("RDEG").ok().and_then(|d| d.parse().ok()) {
                    config.degeneracy_relative_threshold = r;
                }
                let start = Instant::now();
                let s = registration_eval::score_pairs(&scans, &config, 0.10, 2f64.to_radians());
                let elapsed = start.elapsed().as_secs_f64();
                // ERRORS=1: the pairs beyond 10 cm (k, error).
                if std::env::var("ERRORS").is_ok() {
                    let bad: Vec<String> = s
                        .translation_errors
                        .iter()
                        .filter(|(_, e)| *e > 0.1)
                        .map(|(k, e)| format!("{k}:{e:.2}"))
                        .collect();
                    eprintln!("{name} {guess:?}: {}", bad.join(" "));
                }
                println!(
                    "| {name} | {preset} | {guess:?} | {:.1} % ({}/{}) | {:.1}, {:.2} | {:.1}, {:.2} | {} | {} | {:.0} |",
                    100.0 * s.fraction_within(),
                    s.within,
                    s.pairs,
                    100.0 * s.median_translation_error,
                    s.median_rotation_error.to_degrees(),
                    100.0 * s.p95_translation_error,
                    s.p95_rotation_error.to_degrees(),
                    s.global_alignments,
                    s.converged,
                    s.pairs as f64 / elapsed.max(1e-9),
                );
            }
        }
    }
    Ok(())
}
