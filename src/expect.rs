//! Scenario expectations: what the file says must hold, measured on a run.
//!
//! [`ExpectationObserver`] watches the frames of a run (which instances are ground-truth
//! moving and when each scheme first detects them, false positives per scan, contacts);
//! [`evaluate`] then compares each [`Expectation`] of the scenario with its measured value
//! and the run's report, giving one [`Check`] per expectation.

use std::collections::BTreeMap;

use detector::FrameResult;
use serde::Serialize;
use sim::Frame;
use sim::scenario::{Expectation, Scheme};

use crate::report::{Report, SchemeReport};
use crate::run::{FrameObserver, RegistrationError, RegistrationStats};
use crate::score::{FrameScore, Outcome};

/// What a run's frames tell about its expectations.
#[derive(Clone, Debug, Default)]
pub struct ExpectationObserver {
    /// Stamp at which each instance was first a ground-truth moving object.
    first_moving: BTreeMap<u32, f64>,
    /// Stamp at which each instance was first a true positive: probabilistic, deterministic.
    first_detected: [BTreeMap<u32, f64>; 2],
    /// Most false positives in one scan: probabilistic, deterministic.
    max_false_positives: [u32; 2],
    /// Contacts seen.
    collisions: u64,
}

fn scheme_index(scheme: Scheme) -> usize {
    match scheme {
        Scheme::Probabilistic => 0,
        Scheme::Deterministic => 1,
    }
}

impl FrameObserver for ExpectationObserver {
    fn frame(
        &mut self,
        frame: &Frame,
        _result: &FrameResult,
        score: &FrameScore,
        _reg: Option<&RegistrationError>,
    ) {
        let stamp = frame.scan.stamp;
        let schemes = [
            (&score.outcomes_probabilistic, &score.missed_probabilistic),
            (&score.outcomes_deterministic, &score.missed_deterministic),
        ];
        for (index, (outcomes, missed)) in schemes.into_iter().enumerate() {
            let mut false_positives = 0;
            for (outcome, identity) in outcomes.iter().zip(&score.identities) {
                match outcome {
                    Outcome::TruePositive => {
                        self.first_moving.entry(identity.instance).or_insert(stamp);
                        if let Some(first) = self.first_detected.get_mut(index) {
                            first.entry(identity.instance).or_insert(stamp);
                        }
                    }
                    Outcome::FalsePositive => false_positives += 1,
                    _ => {}
                }
            }
            for &instance in missed {
                self.first_moving.entry(instance).or_insert(stamp);
            }
            if let Some(max) = self.max_false_positives.get_mut(index) {
                *max = (*max).max(false_positives);
            }
        }
        self.collisions += frame.truth.collisions.len() as u64;
    }
}

/// One expectation, measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// What is expected, for people: `TPR (probabilistic) >= 0.15`.
    pub expectation: String,
    /// The measured value (`None` when it could not be measured, such as the TPR of a
    /// run without moving objects, or an agent never seen moving).
    pub measured: Option<f64>,
    /// The bound, as written.
    pub bound: String,
    /// True when it holds.
    pub passed: bool,
    /// Why it failed, or what was measured, in words.
    pub detail: String,
}

fn scheme_name(scheme: Scheme) -> &'static str {
    match scheme {
        Scheme::Probabilistic => "probabilistic",
        Scheme::Deterministic => "deterministic",
    }
}

fn scheme_report(report: &Report, scheme: Scheme) -> &SchemeReport {
    match scheme {
        Scheme::Probabilistic => &report.probabilistic,
        Scheme::Deterministic => &report.deterministic,
    }
}

/// A check of `measured <op> bound`; an unmeasurable value fails.
fn compare(
    expectation: String,
    measured: Option<f64>,
    bound: f64,
    at_least: bool,
    unit: &str,
) -> Check {
    let op = if at_least { ">=" } else { "<=" };
    let passed = measured.is_some_and(|m| if at_least { m >= bound } else { m <= bound });
    let detail = match measured {
        Some(m) => format!("measured {m:.4}{unit}, expected {op} {bound}{unit}"),
        None => "not measurable in this run".to_string(),
    };
    Check {
        expectation,
        measured,
        bound: format!("{op} {bound}"),
        passed,
        detail,
    }
}

/// Measures every expectation of `scenario` on a run: its report, what the observer saw,
/// and the registration statistics.
pub fn evaluate(
    scenario: &sim::Scenario,
    report: &Report,
    observed: &ExpectationObserver,
    registration: &RegistrationStats,
) -> Vec<Check> {
    scenario
        .expect
        .iter()
        .map(|expectation| match expectation {
            Expectation::Detected {
                agent,
                within,
                scheme,
            } => {
                let instance = scenario
                    .agents
                    .iter()
                    .position(|a| &a.name == agent)
                    .map(|index| index as u32 + 1);
                let first_moving = instance.and_then(|i| observed.first_moving.get(&i));
                let first_detected = instance.and_then(|i| {
                    observed
                        .first_detected
                        .get(scheme_index(*scheme))
                        .and_then(|m| m.get(&i))
                });
                let delay = match (first_moving, first_detected) {
                    (Some(m), Some(d)) => Some(d - m),
                    _ => None,
                };
                let mut check = compare(
                    format!("{agent} detected ({}) within", scheme_name(*scheme)),
                    delay,
                    *within,
                    false,
                    " s",
                );
                check.detail = match (first_moving, first_detected) {
                    (None, _) => format!("{agent} was never a visible moving object"),
                    (Some(m), None) => {
                        format!("{agent} visible and moving from {m:.2} s but never detected")
                    }
                    (Some(m), Some(d)) => format!(
                        "visible and moving from {m:.2} s, detected at {d:.2} s ({:.2} s later), expected within {within} s",
                        d - m
                    ),
                };
                check
            }
            Expectation::TprAtLeast { scheme, value } => compare(
                format!("TPR ({})", scheme_name(*scheme)),
                scheme_report(report, *scheme).rates.tpr,
                *value,
                true,
                "",
            ),
            Expectation::FprAtMost { scheme, value } => compare(
                format!("FPR ({})", scheme_name(*scheme)),
                scheme_report(report, *scheme).rates.fpr,
                *value,
                false,
                "",
            ),
            Expectation::AucAtLeast { scheme, value } => compare(
                format!("AUC ({})", scheme_name(*scheme)),
                scheme_report(report, *scheme).auc,
                *value,
                true,
                "",
            ),
            Expectation::FalsePositivesPerScanAtMost { scheme, value } => compare(
                format!("false positives per scan ({})", scheme_name(*scheme)),
                observed
                    .max_false_positives
                    .get(scheme_index(*scheme))
                    .map(|&m| f64::from(m)),
                f64::from(*value),
                false,
                "",
            ),
            Expectation::NoCollision => compare(
                "collisions".to_string(),
                Some(observed.collisions as f64),
                0.0,
                false,
                "",
            ),
            Expectation::RegistrationErrorAtMost {
                translation,
                rotation,
                percentile,
            } => {
                let q = percentile / 100.0;
                let t = registration.translation.quantile(q);
                let r = registration.rotation.quantile(q);
                let passed = matches!((t, r), (Some(t), Some(r)) if t <= *translation && r <= *rotation);
                Check {
                    expectation: format!("registration error p{percentile}"),
                    measured: t,
                    bound: format!("<= {translation} m, {rotation} rad"),
                    passed,
                    detail: match (t, r) {
                        (Some(t), Some(r)) => format!(
                            "p{percentile}: {t:.4} m, {r:.5} rad; expected <= {translation} m and <= {rotation} rad"
                        ),
                        _ => "no registered frame pair".to_string(),
                    },
                }
            }
        })
        .collect()
}
