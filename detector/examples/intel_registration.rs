//! Scan-to-scan ICP on the Intel Research Lab log, scored against the SLAM-corrected
//! relative poses: the fraction of consecutive pairs within 10 cm and 2°, for
//! point-to-point and point-to-line ICP, with and without priors and coarse search.
//!
//! ```text
//! cargo run --release -p urbanscan-detector --example intel_registration [-- PATH]
//! ```

#[path = "../tests/common/registration_eval.rs"]
mod registration_eval;

use std::time::Instant;

use detector::config::{IcpMethod, InitialGuess, RegistrationConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/intel.jsonl.gz").to_owned()
    });
    let scans = urbanscan_io::read_all(&path)?;
    println!("{path}: {} scans", scans.len());
    println!(
        "| ICP | initial guess | coarse search | pairs within 10 cm & 2° | median err (cm, °) | mean iterations | converged | ms/pair |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for method in [IcpMethod::PointToPoint, IcpMethod::PointToLine] {
        for guess in [
            InitialGuess::Odometry,
            InitialGuess::ConstantVelocity,
            InitialGuess::Identity,
        ] {
            for coarse in [false, true] {
                if coarse && guess == InitialGuess::Odometry {
                    continue;
                }
                let mut config = RegistrationConfig {
                    method,
                    initial_guess: guess,
                    ..RegistrationConfig::default()
                };
                config.coarse_search.enabled = coarse;
                let start = Instant::now();
                let scores =
                    registration_eval::score_pairs(&scans, &config, 0.10, 2f64.to_radians());
                let elapsed = start.elapsed().as_secs_f64();
                println!(
                    "| {method:?} | {guess:?} | {} | {:.1} % ({}/{}) | {:.1}, {:.2} | {:.1} | {} | {:.2} |",
                    if coarse { "yes" } else { "no" },
                    100.0 * scores.fraction_within(),
                    scores.within,
                    scores.pairs,
                    100.0 * scores.median_translation_error,
                    scores.median_rotation_error.to_degrees(),
                    scores.mean_iterations,
                    scores.converged,
                    1e3 * elapsed / scores.pairs.max(1) as f64,
                );
            }
        }
    }
    Ok(())
}
