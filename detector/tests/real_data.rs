//! Registration on real data: Radish logs (Intel, ACES, Acapulco, Freiburg 079) against
//! their SLAM-corrected poses.

mod common;

use common::registration_eval::{PairScores, score_pairs};
use detector::DetectorConfig;
use detector::config::{IcpMethod, InitialGuess, RegistrationConfig};

fn scores(log: &str, config: &RegistrationConfig) -> PairScores {
    let path = format!("{}/tests/data/{log}", env!("CARGO_MANIFEST_DIR"));
    let scans = urbanscan_io::read_all(&path).unwrap();
    score_pairs(&scans, config, 0.10, 2f64.to_radians())
}

fn without_prior() -> RegistrationConfig {
    RegistrationConfig {
        initial_guess: InitialGuess::Identity,
        ..RegistrationConfig::default()
    }
}

#[test]
fn with_the_odometry_prior_at_least_95_percent_of_intel_pairs_are_within_10_cm_and_2_degrees() {
    let config = RegistrationConfig {
        method: IcpMethod::PointToLine,
        initial_guess: InitialGuess::Odometry,
        ..RegistrationConfig::default()
    };
    let scores = scores("intel.jsonl.gz", &config);
    assert_eq!(scores.pairs, 909);
    assert!(scores.fraction_within() >= 0.95, "{scores:?}");
    assert!(scores.median_translation_error < 0.05, "{scores:?}");
}

/// The paper preset's registration is today's (before the global alignment, failure
/// detection and degeneracy-aware solving): the counts measured on main before they
/// were added.
#[test]
fn the_paper_preset_reproduces_the_registrations_before_the_robust_solver() {
    let paper = DetectorConfig::paper().registration;
    for (guess, within, converged) in [
        (InitialGuess::Identity, 482, 796),
        (InitialGuess::Odometry, 876, 889),
    ] {
        let config = RegistrationConfig {
            initial_guess: guess,
            ..paper.clone()
        };
        let scores = scores("intel.jsonl.gz", &config);
        assert_eq!(
            (scores.within, scores.converged),
            (within, converged),
            "{guess:?}: {scores:?}"
        );
    }
}

// Without a prior (identity first guess: global alignment, then ICP). Bounds: the measured
// fraction (Intel 95.3 %, ACES 91.1 %, Acapulco 88.4 %, Freiburg 079's first 1,200 scans
// 99.3 %) less 1.3–2.1 points.

#[test]
fn without_a_prior_intel_is_within_10_cm_and_2_degrees_on_94_percent_of_pairs() {
    let scores = scores("intel.jsonl.gz", &without_prior());
    assert_eq!(scores.pairs, 909);
    assert!(scores.fraction_within() >= 0.94, "{scores:?}");
}

#[test]
fn without_a_prior_aces_is_within_10_cm_and_2_degrees_on_89_percent_of_pairs() {
    let scores = scores("aces.jsonl.gz", &without_prior());
    assert_eq!(scores.pairs, 439);
    assert!(scores.fraction_within() >= 0.89, "{scores:?}");
}

#[test]
fn without_a_prior_acapulco_is_within_10_cm_and_2_degrees_on_87_percent_of_pairs() {
    let scores = scores("acapulco.jsonl.gz", &without_prior());
    assert_eq!(scores.pairs, 860);
    assert!(scores.fraction_within() >= 0.87, "{scores:?}");
}

#[test]
fn without_a_prior_freiburg_079_is_within_10_cm_and_2_degrees_on_98_percent_of_pairs() {
    let scores = scores("freiburg-079-head.jsonl.gz", &without_prior());
    assert_eq!(scores.pairs, 1199);
    assert!(scores.fraction_within() >= 0.98, "{scores:?}");
}
