//! The scorer's layers of simulated runs: the outcome markers (TP and FP at the cluster
//! means, FN at the missed objects), the returns of each scored cluster coloured by its
//! outcome, and the Table I so far.

use detector::FrameResult;
use rerun::{Points2D, TextDocument};
use sim::Frame;

use super::observer::RunLogger;
use super::shapes::Rigid;
use super::widths::{self, ui};
use super::{colours, entities};
use crate::score::{Counts, FrameScore, Outcome};

/// The Table I so far is logged on the first scan and every this many scans after.
pub(super) const TABLE_EVERY: u64 = 25;

impl RunLogger {
    /// TP and FP at the cluster means, FN at the missed objects (probabilistic scheme).
    pub(super) fn log_outcomes(
        &mut self,
        frame: &Frame,
        result: &FrameResult,
        score: &FrameScore,
        world_from_sensor: &Rigid,
    ) {
        let mut in_sensor: Vec<[f64; 2]> = Vec::new();
        let mut marks: Vec<(&'static str, [u8; 4])> = Vec::new();
        for (cluster, outcome) in result.clusters.iter().zip(&score.outcomes_probabilistic) {
            let mark = match outcome {
                Outcome::TruePositive => ("TP", colours::TRUE_POSITIVE),
                Outcome::FalsePositive => ("FP", colours::FALSE_POSITIVE),
                _ => continue,
            };
            in_sensor.push(cluster.mean);
            marks.push(mark);
        }
        for id in &score.missed_probabilistic {
            if let Some(o) = frame.truth.objects.iter().find(|o| o.instance_id == *id) {
                in_sensor.push([o.pose_in_sensor.x, o.pose_in_sensor.y]);
                marks.push(("FN", colours::FALSE_NEGATIVE));
            }
        }
        // The current scan's returns of each scored cluster, coloured by its outcome.
        let mut returns: Vec<usize> = Vec::new();
        let mut return_colours: Vec<[u8; 4]> = Vec::new();
        for (cluster, outcome) in result.clusters.iter().zip(&score.outcomes_probabilistic) {
            let colour = match outcome {
                Outcome::TruePositive => colours::TRUE_POSITIVE,
                Outcome::FalsePositive => colours::FALSE_POSITIVE,
                Outcome::Missed => colours::FALSE_NEGATIVE,
                Outcome::TrueNegative => colours::TRUE_NEGATIVE,
                Outcome::Ignored => continue,
            };
            for point in cluster.points.iter().filter(|p| p.age == 0) {
                let index = usize::try_from(point.beam)
                    .ok()
                    .and_then(|beam| self.beam_return.get(beam).copied().flatten());
                if let Some(index) = index {
                    returns.push(index);
                    return_colours.push(colour);
                }
            }
        }
        for world in [false, true] {
            let (path, points) = if world {
                (
                    self.recorder.world.outcome_returns.clone(),
                    &self.recorder.in_world,
                )
            } else {
                (
                    self.recorder.sensor.outcome_returns.clone(),
                    &self.recorder.in_sensor,
                )
            };
            let layer = Points2D::new(returns.iter().filter_map(|i| points.get(*i).copied()))
                .with_colors(return_colours.iter().copied())
                .with_radii([ui(widths::OUTCOME_RETURN)]);
            self.recorder.log(path, &layer);
        }
        for world in [false, true] {
            let xf = if world {
                *world_from_sensor
            } else {
                Rigid::IDENTITY
            };
            let points = Points2D::new(in_sensor.iter().map(|p| xf.point_f32(*p)))
                .with_colors(marks.iter().map(|(_, c)| *c))
                .with_labels(marks.iter().map(|(l, _)| *l))
                .with_radii([ui(widths::OUTCOME)]);
            let path = if world {
                self.recorder.world.outcomes.clone()
            } else {
                self.recorder.sensor.outcomes.clone()
            };
            self.recorder.log(path, &points);
        }
    }

    /// Table I so far, as a Markdown document (logged at the current scan).
    pub(super) fn log_table(&mut self) {
        let text = table_markdown(
            self.recorder.scans,
            self.moving_objects,
            &self.running,
            &self.running_deterministic,
        );
        self.recorder
            .log(entities::TABLE, &TextDocument::from_markdown(text));
    }
}

/// Table I so far: the confusion counts and rates of both schemes over the first `scans`.
fn table_markdown(scans: u64, moving_objects: u64, p: &Counts, d: &Counts) -> String {
    use std::fmt::Write as _;
    let pct = |v: Option<f64>| v.map_or_else(|| "n/a".to_string(), |v| format!("{:.2}", v * 100.0));
    let mut s = String::new();
    let _ = writeln!(
        s,
        "**Table I so far**: {scans} scans, {moving_objects} moving object-frames\n"
    );
    let _ = writeln!(s, "| % | Probabilistic | Deterministic |");
    let _ = writeln!(s, "|---|---:|---:|");
    let rows = [
        ("True positive (TPR)", p.tpr(), d.tpr()),
        ("False positive (FPR, of static)", p.fpr(), d.fpr()),
        ("False positive (FDR, of detected)", p.fdr(), d.fdr()),
        ("False negative (FNR)", p.fnr(), d.fnr()),
    ];
    for (name, a, b) in rows {
        let _ = writeln!(s, "| {name} | {} | {} |", pct(a), pct(b));
    }
    let _ = writeln!(
        s,
        "\n| counts | TP | FP | FN | TN |\n|---|---:|---:|---:|---:|\n| Probabilistic | {} | {} | {} | {} |\n| Deterministic | {} | {} | {} | {} |",
        p.tp, p.fp, p.fn_, p.tn, d.tp, d.fp, d.fn_, d.tn
    );
    let _ = writeln!(
        s,
        "\nThe paper (P / D): TPR 90.02 / 85.2, FPR 26.81 / 28.73, FNR 9.98 / 14.80. The final table, with the AUCs, is in `summary.md`."
    );
    s
}
