//! ROC curves swept from the scores of one detector pass, and their area (trapezoid rule).
//!
//! Scores are binned against a fixed, sorted grid of thresholds as they arrive, so memory
//! does not grow with the length of a run, and the counts at every grid threshold are exact:
//! a cluster is called dynamic at threshold `t` when its score is strictly greater than `t`,
//! exactly as the detector's gates decide (`NIS > M_d`, `displacement > d`).

use serde::{Deserialize, Serialize};

/// Counts of positives (ground-truth moving objects, by their best score) and negatives
/// (static clusters, by their score) above each threshold of a grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RocAccumulator {
    thresholds: Vec<f64>,
    /// `positive_bins[i]`: positives whose score exceeds exactly the first `i` thresholds.
    positive_bins: Vec<u64>,
    negative_bins: Vec<u64>,
}

/// One operating point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RocPoint {
    /// False positive rate.
    pub fpr: f64,
    /// True positive rate.
    pub tpr: f64,
    /// The threshold that gives it.
    pub threshold: f64,
}

impl RocAccumulator {
    /// An accumulator over the given thresholds (sorted and de-duplicated here; NaN dropped).
    pub fn new(mut thresholds: Vec<f64>) -> Self {
        thresholds.retain(|t| !t.is_nan());
        thresholds.sort_by(f64::total_cmp);
        thresholds.dedup();
        let bins = thresholds.len() + 1;
        Self {
            thresholds,
            positive_bins: vec![0; bins],
            negative_bins: vec![0; bins],
        }
    }

    /// The grid, ascending.
    pub fn thresholds(&self) -> &[f64] {
        &self.thresholds
    }

    fn bin(&self, score: f64) -> usize {
        if score.is_nan() {
            return 0;
        }
        self.thresholds.partition_point(|t| *t < score)
    }

    /// Records a ground-truth moving object with the best score of the clusters that
    /// represent it (`f64::NEG_INFINITY` when none could ever call it dynamic).
    pub fn add_positive(&mut self, best_score: f64) {
        let b = self.bin(best_score);
        if let Some(c) = self.positive_bins.get_mut(b) {
            *c += 1;
        }
    }

    /// Records a static cluster with its score (`f64::NEG_INFINITY`: never dynamic).
    pub fn add_negative(&mut self, score: f64) {
        let b = self.bin(score);
        if let Some(c) = self.negative_bins.get_mut(b) {
            *c += 1;
        }
    }

    /// Adds another accumulator over the same grid. Returns false (and adds nothing) when
    /// the grids differ.
    pub fn merge(&mut self, other: &RocAccumulator) -> bool {
        if self.thresholds != other.thresholds {
            return false;
        }
        for (a, b) in self.positive_bins.iter_mut().zip(&other.positive_bins) {
            *a += b;
        }
        for (a, b) in self.negative_bins.iter_mut().zip(&other.negative_bins) {
            *a += b;
        }
        true
    }

    /// Number of positives and negatives recorded.
    pub fn totals(&self) -> (u64, u64) {
        (
            self.positive_bins.iter().sum(),
            self.negative_bins.iter().sum(),
        )
    }

    /// Positives and negatives whose score is strictly above threshold `j` of the grid.
    pub fn counts_above(&self, j: usize) -> (u64, u64) {
        let above = |bins: &[u64]| bins.iter().skip(j + 1).sum::<u64>();
        (above(&self.positive_bins), above(&self.negative_bins))
    }

    /// The operating point at every grid threshold, in grid order; `None` when there are
    /// no positives or no negatives (a rate would be undefined).
    pub fn curve(&self) -> Option<Vec<RocPoint>> {
        let (p, n) = self.totals();
        if p == 0 || n == 0 {
            return None;
        }
        let mut pos_above = p;
        let mut neg_above = n;
        let mut points = Vec::with_capacity(self.thresholds.len());
        for (j, &threshold) in self.thresholds.iter().enumerate() {
            pos_above -= self.positive_bins.get(j).copied().unwrap_or(0);
            neg_above -= self.negative_bins.get(j).copied().unwrap_or(0);
            points.push(RocPoint {
                fpr: neg_above as f64 / n as f64,
                tpr: pos_above as f64 / p as f64,
                threshold,
            });
        }
        Some(points)
    }

    /// Area under the curve by the trapezoid rule over the grid's points, with (0, 0) and
    /// (1, 1) included; `None` when the curve is undefined.
    pub fn auc(&self) -> Option<f64> {
        self.curve().map(|c| auc(&c))
    }
}

/// Area under a ROC curve given by its points (any order), by the trapezoid rule, with
/// (0, 0) and (1, 1) added.
pub fn auc(points: &[RocPoint]) -> f64 {
    let mut xy: Vec<(f64, f64)> = points.iter().map(|p| (p.fpr, p.tpr)).collect();
    xy.push((0.0, 0.0));
    xy.push((1.0, 1.0));
    xy.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    xy.windows(2)
        .map(|w| (w[1].0 - w[0].0) * (w[1].1 + w[0].1) / 2.0)
        .sum()
}

/// The grid of NIS thresholds swept for the probabilistic gate: 0, 241 log-spaced values
/// from 10⁻³ to 10⁵, and the extra thresholds given (the working point).
pub fn nis_grid(extra: &[f64]) -> Vec<f64> {
    let mut g = vec![0.0];
    g.extend((0..=240).map(|i| 10f64.powf(-3.0 + 8.0 * f64::from(i) / 240.0)));
    g.extend_from_slice(extra);
    g
}

/// The grid of displacement thresholds swept for the deterministic gate, metres: 0 to 3 m
/// in 1 cm steps, 40 log-spaced values from 3 to 100 m, and the extra thresholds given.
pub fn distance_grid(extra: &[f64]) -> Vec<f64> {
    let mut g: Vec<f64> = (0..=300).map(|i| f64::from(i) * 0.01).collect();
    g.extend((1..=40).map(|i| 3.0 * (100f64 / 3.0).powf(f64::from(i) / 40.0)));
    g.extend_from_slice(extra);
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perfect_classifier_has_auc_one() {
        let mut acc = RocAccumulator::new(vec![0.0, 0.5, 1.0, 2.0]);
        for _ in 0..10 {
            acc.add_positive(1.5);
            acc.add_negative(0.2);
        }
        assert_eq!(acc.auc(), Some(1.0));
    }

    #[test]
    fn useless_classifier_has_auc_one_half() {
        // Same score distribution for both: the curve is the diagonal.
        let mut acc = RocAccumulator::new((0..100).map(|i| f64::from(i) / 10.0).collect());
        for i in 0..100 {
            acc.add_positive(f64::from(i) / 10.0 + 0.05);
            acc.add_negative(f64::from(i) / 10.0 + 0.05);
        }
        let a = acc.auc().unwrap();
        assert!((a - 0.5).abs() < 1e-12, "{a}");
    }

    #[test]
    fn counts_use_strictly_greater() {
        let mut acc = RocAccumulator::new(vec![1.0, 2.0]);
        acc.add_positive(1.0); // not above 1.0
        acc.add_positive(2.0); // above 1.0, not above 2.0
        acc.add_negative(f64::NEG_INFINITY);
        assert_eq!(acc.counts_above(0), (1, 0));
        assert_eq!(acc.counts_above(1), (0, 0));
    }

    #[test]
    fn hand_computed_auc() {
        // Points (0.5, 0.5) between (0,0) and (1,1): area = 0.5*0.25 + 0.5*0.75 = 0.5.
        // Point (0.25, 0.75): 0.25*0.375 + 0.75*0.875 = 0.09375 + 0.65625 = 0.75.
        let p = |fpr, tpr| RocPoint {
            fpr,
            tpr,
            threshold: 0.0,
        };
        assert!((auc(&[p(0.5, 0.5)]) - 0.5).abs() < 1e-12);
        assert!((auc(&[p(0.25, 0.75)]) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn undefined_without_positives() {
        let mut acc = RocAccumulator::new(vec![1.0]);
        acc.add_negative(0.5);
        assert_eq!(acc.curve(), None);
        assert_eq!(acc.auc(), None);
    }
}
