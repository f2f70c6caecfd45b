//! The estimator of a laser scanner's noise statistics, the same for recorded and
//! simulated scans: it sees only the ranges and the bearings of each scan, never the
//! truth, so that a simulated sensor is measured exactly as a real one is.
//!
//! What it measures, scan by scan (definitions in the docs of each statistic, and in
//! `docs/sensor-fidelity.md`):
//!
//! * **Planar-segment residuals.** Each run of consecutive returns is cut into blocks of
//!   [`BLOCK`] beams. A total-least-squares line is fitted to a block, refitted to the
//!   points within `max(3 σ̂, 1 cm)` of it (σ̂ the residuals' scaled median absolute
//!   deviation), and the block is kept as planar when at least [`MIN_INLIERS`] points are
//!   inliers whose RMS distance to the refitted line is at most [`MAX_PLANAR_RMS`]. The
//!   residuals of *all* its points to that line (perpendicular distances, signed) are
//!   the samples: their standard deviation by incidence band (the angle between the beam
//!   at the block's centre and the line's normal) and by range band, the tail fraction
//!   beyond [`TAIL`], the kurtosis, a histogram, and the autocorrelation along the sweep
//!   within blocks (lags 1 to [`LAGS`]). Residuals beyond [`GROSS`] (segmentation
//!   errors, not noise) are counted but left out of the moments.
//! * **Depth edges and mixed points.** Range is extrapolated linearly along the sweep
//!   from either side. An edge is a step where each side's extrapolation misses the
//!   other side by more than the tolerance `max(0.1 m, 5 % of the range)` while both
//!   sides are smooth; a *mixed point* is one return between the two sides that neither
//!   side's extrapolation explains and that lies between them.
//! * **In-surface dropouts.** A run of 1 to [`MAX_DROPOUT_RUN`] beams without a return
//!   whose two sides are smooth and continue each other across the gap (each side's
//!   extrapolation meets the other side within the tolerance): a surface the scanner
//!   missed. Counted by run length, and by range band against the returns of that band.
//! * **Isolated returns.** A return whose two neighbours have none.
//! * **The quantisation step**: the largest of 0.1, 0.05, 0.01, 0.005, 0.001, 0.0005 and
//!   0.0001 m of which at least 99 % of the returns are whole multiples.
//!
//! A beam is a return when its range is finite, at least `range_min`, below `range_max`,
//! and not the recording's *no-return code*: some logs write "no return" as a fixed
//! range below `range_max` (the aces log: 50 m). A range of 20 m or more that makes at
//! least 1 % of all beams is taken for such a code.
//!
//! ```
//! use urbanscan::fidelity::{Estimator, ScanRanges};
//!
//! // A wall 2 m ahead, perpendicular to the sensor's x axis, seen at 1°.
//! let increment = 1f64.to_radians();
//! let bearings: Vec<f64> = (0..91).map(|i| -45f64.to_radians() + i as f64 * increment).collect();
//! let ranges: Vec<f32> = bearings.iter().map(|b| (2.0 / b.cos()) as f32).collect();
//! let mut estimator = Estimator::new();
//! estimator.add(&ScanRanges {
//!     angle_min: bearings[0],
//!     angle_increment: increment,
//!     range_min: 0.0,
//!     range_max: 80.0,
//!     ranges: &ranges,
//! });
//! let stats = estimator.finish();
//! assert_eq!(stats.beams, 91);
//! assert!(stats.residuals.points >= 80);
//! assert!(stats.residuals.std.unwrap() < 1e-6);
//! assert_eq!(stats.dropouts.runs_by_length, [0, 0, 0, 0, 0]);
//! ```

use serde::Serialize;

/// Beams per planar block.
pub const BLOCK: usize = 10;
/// Inliers a planar block needs (of [`BLOCK`]).
pub const MIN_INLIERS: usize = 8;
/// Largest RMS distance of a planar block's inliers to its line, metres.
pub const MAX_PLANAR_RMS: f64 = 0.03;
/// Residuals beyond this make the tail, metres.
pub const TAIL: f64 = 0.03;
/// Residuals beyond this are gross errors, left out of the moments, metres.
pub const GROSS: f64 = 0.1;
/// Lags of the residual autocorrelation.
pub const LAGS: usize = 5;
/// Longest run of missing returns counted as an in-surface dropout, beams.
pub const MAX_DROPOUT_RUN: usize = 5;
/// Width of a bin of the residual histogram, metres (bins span ±[`GROSS`]).
pub const HISTOGRAM_BIN: f64 = 0.005;
/// Incidence bands, degrees: `[lo, hi)`.
pub const INCIDENCE_BANDS: [(f64, f64); 4] =
    [(0.0, 30.0), (30.0, 60.0), (60.0, 80.0), (80.0, 90.0)];
/// Range bands, metres: `[lo, hi)`.
pub const RANGE_BANDS: [(f64, f64); 6] = [
    (0.0, 1.0),
    (1.0, 2.0),
    (2.0, 4.0),
    (4.0, 8.0),
    (8.0, 16.0),
    (16.0, f64::INFINITY),
];
/// Candidate quantisation steps, metres, largest first.
const QUANTA: [f64; 7] = [0.1, 0.05, 0.01, 0.005, 0.001, 0.0005, 0.0001];
/// Ranges at or beyond this may be a no-return code, metres.
const NO_RETURN_CODE_MIN: f64 = 20.0;

/// One scan as the estimator sees it.
#[derive(Clone, Copy, Debug)]
pub struct ScanRanges<'a> {
    /// Bearing of beam 0, radians.
    pub angle_min: f64,
    /// Bearing step, radians.
    pub angle_increment: f64,
    /// Smallest valid range, metres.
    pub range_min: f64,
    /// Largest valid range, metres (ranges at or beyond it are no return).
    pub range_max: f64,
    /// Ranges, metres, one per beam (`+inf` or NaN: no return).
    pub ranges: &'a [f32],
}

/// The statistics of a set of scans (`urbanscan sensor-stats`), each with its sample
/// size. Serialised as the JSON `sensor-stats` writes (`docs/sensor-fidelity.md`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorStats {
    /// Scans read.
    pub scans: u64,
    /// Beams read.
    pub beams: u64,
    /// Beams with a return.
    pub returns: u64,
    /// The angle between beams of the first scan, degrees.
    pub resolution_deg: Option<f64>,
    /// The recording's no-return code, metres, when it has one.
    pub no_return_code: Option<f64>,
    /// The quantisation step, metres (`None`: no returns).
    pub quantum: Option<f64>,
    /// Planar-segment residuals.
    pub residuals: Residuals,
    /// Depth edges and the mixed points at them.
    pub edges: Edges,
    /// In-surface dropouts.
    pub dropouts: Dropouts,
    /// Isolated returns.
    pub isolated: Isolated,
}

/// Residuals of planar blocks to their fitted lines.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Residuals {
    /// Planar blocks.
    pub blocks: u64,
    /// Residuals within ±[`GROSS`] (the samples of the moments).
    pub points: u64,
    /// Residuals beyond ±[`GROSS`], left out.
    pub gross: u64,
    /// Standard deviation, metres.
    pub std: Option<f64>,
    /// Standard deviation of the core, the residuals within ±[`TAIL`], metres.
    pub core_std: Option<f64>,
    /// Fraction of the residuals beyond ±[`TAIL`].
    pub tail_fraction: Option<f64>,
    /// Kurtosis (fourth standardised moment; 3 for a Gaussian).
    pub kurtosis: Option<f64>,
    /// Autocorrelation of the core residuals (within ±[`TAIL`]) along the sweep within
    /// blocks, lags 1 to [`LAGS`]: the tail's errors, independent from beam to beam,
    /// would otherwise hide the core's correlation.
    pub autocorrelation: Vec<Option<f64>>,
    /// Pairs of neighbouring core residuals behind the lag-1 autocorrelation.
    pub lag1_pairs: u64,
    /// Standard deviation at oblique (60–80°) over near-normal (0–30°) incidence.
    pub oblique_ratio: Option<f64>,
    /// By incidence band ([`INCIDENCE_BANDS`]).
    pub by_incidence: Vec<Band>,
    /// By range band ([`RANGE_BANDS`]).
    pub by_range: Vec<Band>,
    /// Histogram: counts of bins [`HISTOGRAM_BIN`] wide from −[`GROSS`] to +[`GROSS`].
    pub histogram: Vec<u64>,
}

/// The residuals of one band.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Band {
    /// Lower bound (degrees for incidence, metres for range).
    pub lo: f64,
    /// Upper bound, exclusive (`null`: none).
    pub hi: Option<f64>,
    /// Residuals.
    pub points: u64,
    /// Their standard deviation, metres.
    pub std: Option<f64>,
    /// The standard deviation of those within ±[`TAIL`], metres.
    pub core_std: Option<f64>,
}

/// Depth edges.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Edges {
    /// Edges with no point between their sides.
    pub clean: u64,
    /// Edges with one mixed point between their sides.
    pub with_mixed_point: u64,
    /// Mixed points per edge.
    pub mixed_per_edge: Option<f64>,
}

/// In-surface dropouts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Dropouts {
    /// Runs of 1, 2, … [`MAX_DROPOUT_RUN`] missing beams.
    pub runs_by_length: [u64; MAX_DROPOUT_RUN],
    /// Runs of two beams per run of one.
    pub pair_ratio: Option<f64>,
    /// Mean run length, beams.
    pub mean_run_length: Option<f64>,
    /// Missing beams over beams on surfaces (returns and in-surface dropouts), all ranges.
    pub rate: Option<f64>,
    /// By range band ([`RANGE_BANDS`]); a dropout's range is the mean of its sides'.
    pub by_range: Vec<DropoutBand>,
    /// The rate at 8–16 m over the rate at 1–2 m.
    pub far_over_near: Option<f64>,
}

/// Dropouts of one range band.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DropoutBand {
    /// Lower bound, metres.
    pub lo: f64,
    /// Upper bound, exclusive, metres (`null`: none).
    pub hi: Option<f64>,
    /// Returns in the band.
    pub returns: u64,
    /// In-surface missing beams in the band.
    pub dropped: u64,
    /// `dropped / (returns + dropped)`.
    pub rate: Option<f64>,
}

/// Isolated returns.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Isolated {
    /// Returns whose two neighbours have none.
    pub count: u64,
    /// Per 1,000 beams.
    pub per_1000_beams: Option<f64>,
}

/// Sums of one set of residuals.
#[derive(Clone, Copy, Debug, Default)]
struct Moments {
    n: u64,
    s2: f64,
    s4: f64,
    tail: u64,
    /// Residuals within ±[`TAIL`] and the sum of their squares.
    core_n: u64,
    core_s2: f64,
}

impl Moments {
    fn add(&mut self, e: f64) {
        self.n += 1;
        self.s2 += e * e;
        self.s4 += e * e * e * e;
        if e.abs() > TAIL {
            self.tail += 1;
        } else {
            self.core_n += 1;
            self.core_s2 += e * e;
        }
    }
    fn std(&self) -> Option<f64> {
        (self.n > 1).then(|| (self.s2 / self.n as f64).sqrt())
    }
    fn core_std(&self) -> Option<f64> {
        (self.core_n > 1).then(|| (self.core_s2 / self.core_n as f64).sqrt())
    }
}

/// Scans looked at before the no-return code is decided.
const PROBE_SCANS: usize = 1000;

/// Accumulates the statistics of scans, one at a time; [`Estimator::finish`] gives them.
/// Memory stays bounded: the first [`PROBE_SCANS`] scans are kept until the no-return
/// code is decided from them, every later scan is measured as it comes.
#[derive(Clone, Debug)]
pub struct Estimator {
    scans: u64,
    beams: u64,
    /// Range counts at or beyond [`NO_RETURN_CODE_MIN`] by centimetre, for the code.
    far_values: std::collections::BTreeMap<u64, u64>,
    /// Beams of the probed scans.
    probed_beams: u64,
    /// The probed scans, until the code is decided.
    kept: Vec<KeptScan>,
    /// The code, once decided (`Some(None)`: there is none).
    code: Option<Option<f64>>,
    sums: Sums,
    returns: Vec<Option<f64>>,
    resolution_deg: Option<f64>,
}

#[derive(Clone, Debug)]
struct KeptScan {
    angle_min: f64,
    angle_increment: f64,
    range_min: f64,
    range_max: f64,
    ranges: Vec<f32>,
}

impl Default for Estimator {
    fn default() -> Self {
        Self::new()
    }
}

impl Estimator {
    /// An estimator with no scans.
    pub fn new() -> Estimator {
        Estimator {
            scans: 0,
            beams: 0,
            far_values: Default::default(),
            probed_beams: 0,
            kept: Vec::new(),
            code: None,
            sums: Sums::new(),
            returns: Vec::new(),
            resolution_deg: None,
        }
    }

    /// Adds a scan.
    pub fn add(&mut self, scan: &ScanRanges<'_>) {
        self.scans += 1;
        self.beams += scan.ranges.len() as u64;
        if self.resolution_deg.is_none() {
            self.resolution_deg = Some(scan.angle_increment.abs().to_degrees());
        }
        let kept = KeptScan {
            angle_min: scan.angle_min,
            angle_increment: scan.angle_increment,
            range_min: scan.range_min,
            range_max: scan.range_max,
            ranges: scan.ranges.to_vec(),
        };
        match self.code {
            Some(code) => self.measure(&kept, code),
            None => {
                self.probed_beams += scan.ranges.len() as u64;
                for &r in scan.ranges {
                    let r = f64::from(r);
                    if r.is_finite() && r >= NO_RETURN_CODE_MIN && r < scan.range_max {
                        *self
                            .far_values
                            .entry((r * 100.0).round() as u64)
                            .or_default() += 1;
                    }
                }
                self.kept.push(kept);
                if self.kept.len() >= PROBE_SCANS {
                    self.decide();
                }
            }
        }
    }

    /// Decides the no-return code from the probed scans and measures them.
    fn decide(&mut self) {
        let code = self
            .far_values
            .iter()
            .max_by_key(|(_, count)| **count)
            .filter(|(_, count)| **count as f64 >= 0.01 * self.probed_beams as f64)
            .map(|(cm, _)| *cm as f64 / 100.0);
        self.code = Some(code);
        for scan in std::mem::take(&mut self.kept) {
            self.measure(&scan, code);
        }
    }

    fn measure(&mut self, scan: &KeptScan, code: Option<f64>) {
        self.returns.clear();
        self.returns.extend(scan.ranges.iter().map(|&r| {
            let r = f64::from(r);
            let is_code = code.is_some_and(|c| (r - c).abs() < 0.005);
            (r.is_finite() && r >= scan.range_min && r < scan.range_max && !is_code).then_some(r)
        }));
        self.sums.scan(scan, &self.returns);
    }

    /// The statistics of the scans added.
    pub fn finish(mut self) -> SensorStats {
        if self.code.is_none() {
            self.decide();
        }
        let code = self.code.flatten();
        let mut stats = self.sums.finish(self.scans, self.beams, code);
        stats.resolution_deg = self.resolution_deg;
        stats
    }
}

/// Tolerance of a range extrapolation at range `r`, metres.
fn tolerance(r: f64) -> f64 {
    (0.05 * r).max(0.1)
}

/// Running sums of every statistic.
#[derive(Clone, Debug)]
struct Sums {
    returns: u64,
    quantum_hits: [u64; QUANTA.len()],
    blocks: u64,
    gross: u64,
    all: Moments,
    by_incidence: [Moments; INCIDENCE_BANDS.len()],
    by_range: [Moments; RANGE_BANDS.len()],
    lag_products: [f64; LAGS],
    lag_pairs: [u64; LAGS],
    histogram: Vec<u64>,
    clean_edges: u64,
    mixed_edges: u64,
    runs: [u64; MAX_DROPOUT_RUN],
    band_returns: [u64; RANGE_BANDS.len()],
    band_dropped: [u64; RANGE_BANDS.len()],
    isolated: u64,
}

fn band_of(bands: &[(f64, f64)], value: f64) -> Option<usize> {
    bands.iter().position(|&(lo, hi)| value >= lo && value < hi)
}

impl Sums {
    fn new() -> Sums {
        Sums {
            returns: 0,
            quantum_hits: [0; QUANTA.len()],
            blocks: 0,
            gross: 0,
            all: Moments::default(),
            by_incidence: Default::default(),
            by_range: Default::default(),
            lag_products: [0.0; LAGS],
            lag_pairs: [0; LAGS],
            histogram: vec![0; (2.0 * GROSS / HISTOGRAM_BIN).round() as usize],
            clean_edges: 0,
            mixed_edges: 0,
            runs: [0; MAX_DROPOUT_RUN],
            band_returns: [0; RANGE_BANDS.len()],
            band_dropped: [0; RANGE_BANDS.len()],
            isolated: 0,
        }
    }

    fn scan(&mut self, scan: &KeptScan, returns: &[Option<f64>]) {
        let n = returns.len();
        let bearing = |i: usize| scan.angle_min + i as f64 * scan.angle_increment;
        let at = |i: isize| -> Option<f64> {
            usize::try_from(i)
                .ok()
                .and_then(|i| returns.get(i).copied().flatten())
        };
        // Returns, quantisation, range bands, isolated returns.
        for (i, r) in returns.iter().enumerate() {
            let Some(r) = *r else { continue };
            self.returns += 1;
            for (hits, q) in self.quantum_hits.iter_mut().zip(QUANTA) {
                let steps = r / q;
                if (steps - steps.round()).abs() < 0.05 {
                    *hits += 1;
                }
            }
            if let Some(b) = band_of(&RANGE_BANDS, r) {
                self.band_returns[b] += 1;
            }
            let i = i as isize;
            if i > 0 && (i as usize) + 1 < n && at(i - 1).is_none() && at(i + 1).is_none() {
                self.isolated += 1;
            }
        }
        // Planar blocks, run by run.
        let mut i = 0;
        while i < n {
            if returns.get(i).copied().flatten().is_none() {
                i += 1;
                continue;
            }
            let start = i;
            while i < n && returns.get(i).copied().flatten().is_some() {
                i += 1;
            }
            let mut block = start;
            while block + BLOCK <= i {
                self.block(returns, block, &bearing);
                block += BLOCK;
            }
        }
        // Extrapolations: from the left (beams k−1, k−2) and the right (k+1, k+2).
        let left = |k: isize, steps: f64| -> Option<f64> {
            let (a, b) = (at(k - 1)?, at(k - 2)?);
            Some(a + steps * (a - b))
        };
        let right = |k: isize, steps: f64| -> Option<f64> {
            let (a, b) = (at(k + 1)?, at(k + 2)?);
            Some(a + steps * (a - b))
        };
        // A side is smooth at beam k when the two beams beyond it predict it.
        let smooth_left = |k: isize| matches!((at(k), left(k, 1.0)), (Some(r), Some(p)) if (r - p).abs() <= tolerance(r));
        let smooth_right = |k: isize| matches!((at(k), right(k, 1.0)), (Some(r), Some(p)) if (r - p).abs() <= tolerance(r));
        for k in 0..n as isize {
            // A clean edge between k and k+1: each side smooth, and each side's
            // extrapolation misses the other side.
            if smooth_left(k)
                && smooth_right(k + 1)
                && let (Some(near), Some(far), Some(from_left), Some(from_right)) =
                    (at(k), at(k + 1), left(k + 1, 1.0), right(k, 1.0))
                && (far - from_left).abs() > tolerance(far)
                && (near - from_right).abs() > tolerance(near)
            {
                self.clean_edges += 1;
            }
            // An edge between k and k+2 with one point m = k+1 between the sides that
            // neither side explains.
            if smooth_left(k)
                && smooth_right(k + 2)
                && let (Some(near), Some(m), Some(far), Some(from_left), Some(from_right)) = (
                    at(k),
                    at(k + 1),
                    at(k + 2),
                    left(k + 1, 1.0),
                    right(k + 1, 1.0),
                )
                && let (Some(left_to_far), Some(right_to_near)) =
                    (left(k + 1, 2.0), right(k + 1, 2.0))
                && (m - from_left).abs() > tolerance(m)
                && (m - from_right).abs() > tolerance(m)
                && (far - left_to_far).abs() > tolerance(far)
                && (near - right_to_near).abs() > tolerance(near)
                && m > from_left.min(from_right)
                && m < from_left.max(from_right)
            {
                self.mixed_edges += 1;
            }
        }
        // In-surface dropouts: runs a..=b of missing beams between smooth sides that
        // continue each other.
        let mut k = 0usize;
        while k < n {
            if returns.get(k).copied().flatten().is_some() {
                k += 1;
                continue;
            }
            let a = k;
            while k < n && returns.get(k).copied().flatten().is_none() {
                k += 1;
            }
            let len = k - a;
            if a == 0 || k >= n || len > MAX_DROPOUT_RUN {
                continue;
            }
            let (a, b) = (a as isize, k as isize - 1);
            let steps = (len + 1) as f64;
            // Each side extrapolated across the gap to the other side.
            if let (Some(ra), Some(rb), Some(to_b), Some(to_a)) =
                (at(a - 1), at(b + 1), left(a, steps), right(b, steps))
                && (rb - to_b).abs() <= tolerance(rb)
                && (ra - to_a).abs() <= tolerance(ra)
            {
                if let Some(slot) = self.runs.get_mut(len - 1) {
                    *slot += 1;
                }
                if let Some(band) = band_of(&RANGE_BANDS, 0.5 * (ra + rb)) {
                    self.band_dropped[band] += len as u64;
                }
            }
        }
    }

    /// Fits and, if planar, records the block of `BLOCK` returns from `start`.
    fn block(&mut self, returns: &[Option<f64>], start: usize, bearing: &dyn Fn(usize) -> f64) {
        let mut points = [[0.0f64; 2]; BLOCK];
        for (k, p) in points.iter_mut().enumerate() {
            let Some(r) = returns.get(start + k).copied().flatten() else {
                return;
            };
            let (s, c) = bearing(start + k).sin_cos();
            *p = [r * c, r * s];
        }
        let all = [true; BLOCK];
        let Some(first) = fit(&points, &all) else {
            return;
        };
        let residuals = points.map(|p| first.residual(p));
        let mut deviations = residuals.map(f64::abs);
        let scale = 1.4826 * median(&mut deviations);
        let cut = (3.0 * scale).max(0.01);
        let inliers = residuals.map(|e| e.abs() <= cut);
        if inliers.iter().filter(|x| **x).count() < MIN_INLIERS {
            return;
        }
        let Some(line) = fit(&points, &inliers) else {
            return;
        };
        let residuals = points.map(|p| line.residual(p));
        let (sum, count) = residuals
            .iter()
            .zip(&inliers)
            .filter(|(_, inlier)| **inlier)
            .fold((0.0, 0usize), |(s, c), (e, _)| (s + e * e, c + 1));
        let recount = residuals.iter().filter(|e| e.abs() <= cut).count();
        if count == 0 || recount < MIN_INLIERS || (sum / count as f64).sqrt() > MAX_PLANAR_RMS {
            return;
        }
        self.blocks += 1;
        let range = (line.centre[0].powi(2) + line.centre[1].powi(2)).sqrt();
        let incidence = if range > 0.0 {
            let cos = ((line.normal[0] * line.centre[0] + line.normal[1] * line.centre[1]) / range)
                .abs()
                .min(1.0);
            cos.acos().to_degrees()
        } else {
            0.0
        };
        let incidence_band = band_of(&INCIDENCE_BANDS, incidence.min(89.999));
        let range_band = band_of(&RANGE_BANDS, range);
        for &e in &residuals {
            if e.abs() > GROSS {
                self.gross += 1;
                continue;
            }
            self.all.add(e);
            if let Some(m) = incidence_band.and_then(|b| self.by_incidence.get_mut(b)) {
                m.add(e);
            }
            if let Some(m) = range_band.and_then(|b| self.by_range.get_mut(b)) {
                m.add(e);
            }
            let bin = ((e + GROSS) / HISTOGRAM_BIN).floor();
            if bin >= 0.0
                && let Some(slot) = self.histogram.get_mut(bin as usize)
            {
                *slot += 1;
            }
        }
        for lag in 1..=LAGS {
            for (a, b) in residuals.iter().zip(residuals.iter().skip(lag)) {
                if a.abs() <= TAIL && b.abs() <= TAIL {
                    self.lag_products[lag - 1] += a * b;
                    self.lag_pairs[lag - 1] += 1;
                }
            }
        }
    }

    fn finish(self, scans: u64, beams: u64, no_return_code: Option<f64>) -> SensorStats {
        let ratio = |a: u64, b: u64| (b > 0).then(|| a as f64 / b as f64);
        let quantum = QUANTA
            .iter()
            .zip(self.quantum_hits)
            .find(|(_, hits)| self.returns > 0 && *hits as f64 >= 0.99 * self.returns as f64)
            .map(|(q, _)| *q);
        let variance = (self.all.n > 1).then(|| self.all.s2 / self.all.n as f64);
        let core_variance =
            (self.all.core_n > 1).then(|| self.all.core_s2 / self.all.core_n as f64);
        let autocorrelation = self
            .lag_products
            .iter()
            .zip(self.lag_pairs)
            .map(|(p, pairs)| {
                core_variance
                    .filter(|v| *v > 0.0 && pairs > 0)
                    .map(|v| p / pairs as f64 / v)
            })
            .collect();
        let band = |(lo, hi): (f64, f64), m: &Moments| Band {
            lo,
            hi: hi.is_finite().then_some(hi),
            points: m.n,
            std: m.std(),
            core_std: m.core_std(),
        };
        let by_incidence: Vec<Band> = INCIDENCE_BANDS
            .iter()
            .zip(&self.by_incidence)
            .map(|(b, m)| band(*b, m))
            .collect();
        let oblique_ratio = match (self.by_incidence.first(), self.by_incidence.get(2)) {
            (Some(normal), Some(oblique)) => oblique
                .std()
                .zip(normal.std())
                .filter(|(_, n)| *n > 0.0)
                .map(|(o, n)| o / n),
            _ => None,
        };
        let by_range_dropouts: Vec<DropoutBand> = RANGE_BANDS
            .iter()
            .zip(self.band_returns.iter().zip(self.band_dropped))
            .map(|(&(lo, hi), (&returns, dropped))| DropoutBand {
                lo,
                hi: hi.is_finite().then_some(hi),
                returns,
                dropped,
                rate: ratio(dropped, returns + dropped),
            })
            .collect();
        let rate_of = |b: usize| by_range_dropouts.get(b).and_then(|d| d.rate);
        let far_over_near = rate_of(4)
            .zip(rate_of(1))
            .filter(|(_, near)| *near > 0.0)
            .map(|(far, near)| far / near);
        let dropped: u64 = self.band_dropped.iter().sum();
        let runs: u64 = self.runs.iter().sum();
        let run_beams: u64 = self
            .runs
            .iter()
            .enumerate()
            .map(|(k, n)| (k as u64 + 1) * n)
            .sum();
        let edges = self.clean_edges + self.mixed_edges;
        SensorStats {
            scans,
            beams,
            returns: self.returns,
            resolution_deg: None,
            no_return_code,
            quantum,
            residuals: Residuals {
                blocks: self.blocks,
                points: self.all.n,
                gross: self.gross,
                std: self.all.std(),
                core_std: self.all.core_std(),
                tail_fraction: ratio(self.all.tail, self.all.n),
                kurtosis: variance
                    .filter(|v| *v > 0.0)
                    .map(|v| self.all.s4 / self.all.n as f64 / (v * v)),
                autocorrelation,
                lag1_pairs: self.lag_pairs.first().copied().unwrap_or(0),
                oblique_ratio,
                by_incidence,
                by_range: RANGE_BANDS
                    .iter()
                    .zip(&self.by_range)
                    .map(|(b, m)| band(*b, m))
                    .collect(),
                histogram: self.histogram,
            },
            edges: Edges {
                clean: self.clean_edges,
                with_mixed_point: self.mixed_edges,
                mixed_per_edge: ratio(self.mixed_edges, edges),
            },
            dropouts: Dropouts {
                runs_by_length: self.runs,
                pair_ratio: ratio(
                    self.runs.get(1).copied().unwrap_or(0),
                    self.runs.first().copied().unwrap_or(0),
                ),
                mean_run_length: ratio(run_beams, runs),
                rate: ratio(dropped, self.returns + dropped),
                by_range: by_range_dropouts,
                far_over_near,
            },
            isolated: Isolated {
                count: self.isolated,
                per_1000_beams: ratio(1000 * self.isolated, beams),
            },
        }
    }
}

/// A fitted line: through `centre`, unit `normal`.
#[derive(Clone, Copy, Debug)]
struct Line {
    centre: [f64; 2],
    normal: [f64; 2],
}

impl Line {
    fn residual(&self, p: [f64; 2]) -> f64 {
        (p[0] - self.centre[0]) * self.normal[0] + (p[1] - self.centre[1]) * self.normal[1]
    }
}

/// The total-least-squares line of the points marked in `use_point` (at least 2).
fn fit(points: &[[f64; 2]; BLOCK], use_point: &[bool; BLOCK]) -> Option<Line> {
    let chosen = || {
        points
            .iter()
            .zip(use_point)
            .filter(|(_, u)| **u)
            .map(|(p, _)| *p)
    };
    let n = chosen().count();
    if n < 2 {
        return None;
    }
    let (sx, sy) = chosen().fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
    let centre = [sx / n as f64, sy / n as f64];
    let (mut xx, mut xy, mut yy) = (0.0, 0.0, 0.0);
    for p in chosen() {
        let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
        xx += dx * dx;
        xy += dx * dy;
        yy += dy * dy;
    }
    // Direction of largest spread: angle ½·atan2(2xy, xx − yy); the normal is across it.
    let angle = 0.5 * (2.0 * xy).atan2(xx - yy);
    let (s, c) = angle.sin_cos();
    Some(Line {
        centre,
        normal: [-s, c],
    })
}

/// Median of a small array (reorders it).
fn median(values: &mut [f64; BLOCK]) -> f64 {
    values.sort_by(f64::total_cmp);
    let mid = BLOCK / 2;
    match (values.get(mid - 1), values.get(mid)) {
        (Some(a), Some(b)) if BLOCK.is_multiple_of(2) => 0.5 * (a + b),
        (_, Some(b)) => *b,
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (SplitMix64) with Box–Muller normals: the tests
    /// need noise, not a particular library's.
    struct Noise(u64);

    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let (u, v) = (self.uniform().max(1e-300), self.uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }

    const INCREMENT: f64 = 0.5 * std::f64::consts::PI / 180.0;

    /// Bearings of a 180° scan at 0.5°.
    fn bearings() -> Vec<f64> {
        (0..361)
            .map(|i| -std::f64::consts::FRAC_PI_2 + i as f64 * INCREMENT)
            .collect()
    }

    /// The wall x = `distance` seen at `bearing` (+inf where the beam points away).
    fn wall(distance: f64, bearing: f64) -> f64 {
        if bearing.cos() > 1e-3 {
            distance / bearing.cos()
        } else {
            f64::INFINITY
        }
    }

    fn stats_of(scans: &[Vec<f32>]) -> SensorStats {
        let mut estimator = Estimator::new();
        for ranges in scans {
            estimator.add(&ScanRanges {
                angle_min: -std::f64::consts::FRAC_PI_2,
                angle_increment: INCREMENT,
                range_min: 0.0,
                range_max: 80.0,
                ranges,
            });
        }
        estimator.finish()
    }

    /// Range noise σ along the beam on the wall x = 3 m: the residual across the wall is
    /// σ cos(bearing), so the oblique ratio is the ratio of the RMS cosines of the two
    /// bands' beams; the kurtosis of Gaussian noise is 3.
    #[test]
    fn residuals_of_range_noise_on_a_wall_follow_the_cosine_of_the_incidence() {
        let sigma = 0.01;
        let mut noise = Noise(1);
        let scans: Vec<Vec<f32>> = (0..400)
            .map(|_| {
                bearings()
                    .iter()
                    .map(|&b| {
                        let r = wall(3.0, b);
                        // Only the bearings within ±80° of the normal: the rest no return.
                        if b.abs().to_degrees() < 80.0 {
                            (r + sigma * noise.normal()) as f32
                        } else {
                            f32::INFINITY
                        }
                    })
                    .collect()
            })
            .collect();
        let stats = stats_of(&scans);
        let r = &stats.residuals;
        // Expected: RMS of σ cos(bearing) over each band's beams, times the line fit's
        // loss of two degrees of freedom of ten, sqrt(8/10).
        let rms_cos = |lo: f64, hi: f64| {
            let c: Vec<f64> = bearings()
                .iter()
                .filter(|b| (lo..hi).contains(&b.abs().to_degrees()))
                .map(|b| b.cos().powi(2))
                .collect();
            (c.iter().sum::<f64>() / c.len() as f64).sqrt()
        };
        let normal = r.by_incidence[0].std.unwrap();
        let expected_normal = sigma * rms_cos(0.0, 30.0) * (0.8f64).sqrt();
        assert!(
            (normal / expected_normal - 1.0).abs() < 0.05,
            "{normal} vs {expected_normal}"
        );
        let ratio = r.oblique_ratio.unwrap();
        let expected = rms_cos(60.0, 80.0) / rms_cos(0.0, 30.0);
        assert!(
            (ratio / expected - 1.0).abs() < 0.08,
            "{ratio} vs {expected}"
        );
        // Gaussians of variances v mixed: kurtosis 3 E[v²] / E[v]², over the beams the
        // blocks hold (v ∝ cos² of the bearing).
        let c2: Vec<f64> = bearings()
            .iter()
            .filter(|b| b.abs().to_degrees() < 80.0)
            .map(|b| b.cos().powi(2))
            .collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let c4: Vec<f64> = c2.iter().map(|c| c * c).collect();
        let expected_kurtosis = 3.0 * mean(&c4) / mean(&c2).powi(2);
        let kurtosis = r.kurtosis.unwrap();
        // (Within 8 %: the blocks leave out the run's last beams, and the kurtosis of
        // 124,000 samples of this mixture has a standard error of about 2 %.)
        assert!(
            (kurtosis / expected_kurtosis - 1.0).abs() < 0.08,
            "{kurtosis} vs {expected_kurtosis}"
        );
        // Independent noise: the lag-1 autocorrelation of a line fit's residuals is
        // slightly negative (about −1/8 of ten points' residuals), never near +0.5.
        let lag1 = r.autocorrelation[0].unwrap();
        assert!((-0.25..0.0).contains(&lag1), "{lag1}");
        // Continuous ranges have no quantisation step.
        assert_eq!(stats.quantum, None);
    }

    /// AR(1) noise along the sweep shows as positive autocorrelation, falling with lag.
    #[test]
    fn correlated_noise_shows_in_the_autocorrelation() {
        let mut noise = Noise(2);
        let scans: Vec<Vec<f32>> = (0..300)
            .map(|_| {
                let mut e = noise.normal();
                bearings()
                    .iter()
                    .map(|&b| {
                        e = 0.8 * e + (1.0f64 - 0.64).sqrt() * noise.normal();
                        (wall(3.0, b) + 0.01 * e) as f32
                    })
                    .collect()
            })
            .collect();
        let ac = stats_of(&scans).residuals.autocorrelation;
        // Expected: residuals r = M e of a straight-line fit (M = I − H, H the hat matrix
        // of [1, k] over a block's beams k) to AR(1) noise of covariance ρ^|i−j|:
        // E[r rᵀ] = M Σ M, so lag ℓ gives (Σ_i C[i][i+ℓ] / (n−ℓ)) / (tr C / n).
        let n = BLOCK;
        let t: Vec<f64> = (0..n).map(|k| k as f64 - (n as f64 - 1.0) / 2.0).collect();
        let tt: f64 = t.iter().map(|x| x * x).sum();
        let m =
            |i: usize, j: usize| f64::from(u8::from(i == j)) - 1.0 / n as f64 - t[i] * t[j] / tt;
        let sigma = |i: usize, j: usize| 0.8f64.powi((i as i32 - j as i32).abs());
        let mut c = vec![vec![0.0; n]; n];
        for (i, row) in c.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                for a in 0..n {
                    for b in 0..n {
                        *cell += m(i, a) * sigma(a, b) * m(b, j);
                    }
                }
            }
        }
        let trace: f64 = (0..n).map(|i| c[i][i]).sum::<f64>() / n as f64;
        let expected = |lag: usize| {
            (0..n - lag).map(|i| c[i][i + lag]).sum::<f64>() / (n - lag) as f64 / trace
        };
        for lag in [1, 2, 3] {
            let measured = ac[lag - 1].unwrap();
            assert!(
                (measured - expected(lag)).abs() < 0.03,
                "lag {lag}: {measured} vs {}",
                expected(lag)
            );
        }
    }

    /// Outliers of +5 cm on every 20th beam make the tail: one residual in twenty.
    #[test]
    fn outliers_make_the_tail() {
        let mut noise = Noise(3);
        let scans: Vec<Vec<f32>> = (0..100)
            .map(|_| {
                bearings()
                    .iter()
                    .enumerate()
                    .map(|(i, &b)| {
                        let out = if i % 20 == 5 { 0.05 } else { 0.0 };
                        if b.abs().to_degrees() < 60.0 {
                            (wall(3.0, b) + 0.001 * noise.normal() + out) as f32
                        } else {
                            f32::INFINITY
                        }
                    })
                    .collect()
            })
            .collect();
        let r = stats_of(&scans).residuals;
        let tail = r.tail_fraction.unwrap();
        assert!((tail - 0.05).abs() < 0.005, "{tail}");
        assert_eq!(r.gross, 0);
    }

    /// Known gaps in a wall: runs of one and two beams, at 1.5 m and at 12 m.
    #[test]
    fn dropouts_are_counted_by_run_length_and_range() {
        let mut scans = Vec::new();
        for distance in [1.5, 12.0] {
            let mut ranges: Vec<f32> = bearings()
                .iter()
                .map(|&b| {
                    // A wall facing the sensor over ±10°: every beam sees it at about
                    // `distance`.
                    if b.abs().to_degrees() <= 10.01 {
                        wall(distance, b) as f32
                    } else {
                        f32::INFINITY
                    }
                })
                .collect();
            // Beams 160..=200 see the wall; single gaps at 165 and 175, a pair at 185-186.
            for k in [165, 175, 185, 186] {
                ranges[k] = f32::INFINITY;
            }
            scans.push(ranges);
        }
        let stats = stats_of(&scans);
        let d = &stats.dropouts;
        assert_eq!(d.runs_by_length, [4, 2, 0, 0, 0]);
        assert_eq!(d.pair_ratio, Some(0.5));
        // 41 beams on the wall per scan, 4 of them missing.
        let near = &d.by_range[1];
        let far = &d.by_range[4];
        assert_eq!((near.returns, near.dropped), (37, 4));
        assert_eq!((far.returns, far.dropped), (37, 4));
        assert_eq!(d.far_over_near, Some(1.0));
        // The ends of the wall (beams 160 and 200) have no return beyond them, and no
        // return is isolated.
        assert_eq!(stats.isolated.count, 0);
    }

    /// A near wall then a far one: one clean edge; with a return between, a mixed point.
    #[test]
    fn depth_edges_and_mixed_points() {
        let scan = |mixed: bool| -> Vec<f32> {
            bearings()
                .iter()
                .enumerate()
                .map(|(i, &b)| {
                    let r = if i < 180 { wall(3.0, b) } else { wall(6.0, b) };
                    let r = if mixed && i == 180 { 4.5 } else { r };
                    if b.abs().to_degrees() < 40.0 {
                        r as f32
                    } else {
                        f32::INFINITY
                    }
                })
                .collect()
        };
        let clean = stats_of(&[scan(false)]).edges;
        assert_eq!((clean.clean, clean.with_mixed_point), (1, 0));
        let mixed = stats_of(&[scan(true)]).edges;
        assert_eq!((mixed.clean, mixed.with_mixed_point), (0, 1));
        assert_eq!(mixed.mixed_per_edge, Some(1.0));
    }

    /// Isolated returns, the no-return code and the quantum.
    #[test]
    fn isolated_returns_no_return_code_and_quantum() {
        let scans: Vec<Vec<f32>> = (0..10)
            .map(|_| {
                bearings()
                    .iter()
                    .enumerate()
                    .map(|(i, &b)| {
                        if b.abs().to_degrees() < 29.75 {
                            ((wall(3.0, b) * 100.0).round() / 100.0) as f32
                        } else if i % 10 == 0 {
                            // A lone return among no returns.
                            5.0
                        } else {
                            // "No return", written as 50 m.
                            50.0
                        }
                    })
                    .collect()
            })
            .collect();
        let stats = stats_of(&scans);
        assert_eq!(stats.no_return_code, Some(50.0));
        assert_eq!(stats.quantum, Some(0.01));
        // Beams 10, …, 110 and 250, …, 350 are lone returns: 22 a scan. Beams 0 and 360
        // are at the scan's ends (one neighbour only), beams 120 and 240 next to the wall.
        assert_eq!(stats.isolated.count, 10 * 22);
        assert_eq!(stats.beams, 3610);
    }
}
