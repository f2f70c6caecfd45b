//! Streaming statistics whose memory does not grow with the length of a run.

use serde::{Deserialize, Serialize};

/// A fixed-bin histogram over `[0, hi)` (values at or above `hi` go to an overflow bin),
/// for medians and percentiles of errors. Serialised sparsely (the bins that hold a value),
/// so that a run's statistics can be stored and merged later (`urbanscan eval --shard`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(into = "HistogramRecord", try_from = "HistogramRecord")]
pub struct Histogram {
    bin_width: f64,
    bins: Vec<u64>,
    overflow: u64,
    count: u64,
    sum: f64,
    max: f64,
}

/// Summary of a histogram, for reports.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Number of values.
    pub count: u64,
    /// Mean value.
    pub mean: Option<f64>,
    /// Median (bin resolution).
    pub median: Option<f64>,
    /// 95th percentile (bin resolution).
    pub p95: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
}

/// Most bins a stored histogram may have (a bound on what a damaged file can allocate).
const MAX_STORED_BINS: usize = 10_000_000;

/// A [`Histogram`] as stored: the non-empty bins as `[index, count]`, the maximum `null`
/// when empty (JSON has no infinity).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct HistogramRecord {
    bin_width: f64,
    bins: usize,
    counts: Vec<(usize, u64)>,
    overflow: u64,
    count: u64,
    sum: f64,
    max: Option<f64>,
}

impl From<Histogram> for HistogramRecord {
    fn from(h: Histogram) -> Self {
        HistogramRecord {
            bin_width: h.bin_width,
            bins: h.bins.len(),
            counts: h
                .bins
                .iter()
                .enumerate()
                .filter(|(_, c)| **c > 0)
                .map(|(i, c)| (i, *c))
                .collect(),
            overflow: h.overflow,
            count: h.count,
            sum: h.sum,
            max: (h.count > 0).then_some(h.max),
        }
    }
}

impl TryFrom<HistogramRecord> for Histogram {
    type Error = String;

    fn try_from(r: HistogramRecord) -> Result<Self, String> {
        if r.bins == 0 || r.bins > MAX_STORED_BINS {
            return Err(format!("a histogram of {} bins", r.bins));
        }
        if !(r.bin_width.is_finite() && r.bin_width > 0.0) {
            return Err(format!("a histogram bin width of {}", r.bin_width));
        }
        let mut bins = vec![0; r.bins];
        for (i, c) in r.counts {
            *bins
                .get_mut(i)
                .ok_or_else(|| format!("histogram bin {i} of {}", r.bins))? = c;
        }
        Ok(Histogram {
            bin_width: r.bin_width,
            bins,
            overflow: r.overflow,
            count: r.count,
            sum: r.sum,
            max: r.max.unwrap_or(f64::NEG_INFINITY),
        })
    }
}

impl Histogram {
    /// `bins` equal bins over `[0, hi)`.
    pub fn new(hi: f64, bins: usize) -> Self {
        let bins = bins.max(1);
        Self {
            bin_width: hi / bins as f64,
            bins: vec![0; bins],
            overflow: 0,
            count: 0,
            sum: 0.0,
            max: f64::NEG_INFINITY,
        }
    }

    /// Adds a value (NaN is ignored; negative values count as 0).
    pub fn add(&mut self, value: f64) {
        if value.is_nan() {
            return;
        }
        let v = value.max(0.0);
        let i = (v / self.bin_width) as usize;
        match self.bins.get_mut(i) {
            Some(b) => *b += 1,
            None => self.overflow += 1,
        }
        self.count += 1;
        self.sum += v;
        self.max = self.max.max(v);
    }

    /// Adds the contents of another histogram of the same shape (false, nothing added, otherwise).
    pub fn merge(&mut self, other: &Histogram) -> bool {
        if self.bins.len() != other.bins.len() || self.bin_width != other.bin_width {
            return false;
        }
        for (a, b) in self.bins.iter_mut().zip(&other.bins) {
            *a += b;
        }
        self.overflow += other.overflow;
        self.count += other.count;
        self.sum += other.sum;
        self.max = self.max.max(other.max);
        true
    }

    /// The value below which a fraction `q` of the values lie (the upper edge of the bin
    /// that reaches it; the maximum when it falls in the overflow bin).
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        let target = (q.clamp(0.0, 1.0) * self.count as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (i, b) in self.bins.iter().enumerate() {
            seen += b;
            if seen >= target {
                return Some(((i + 1) as f64 * self.bin_width).min(self.max));
            }
        }
        Some(self.max)
    }

    /// Count, mean, median, 95th percentile and maximum.
    pub fn summary(&self) -> Summary {
        Summary {
            count: self.count,
            mean: (self.count > 0).then(|| self.sum / self.count as f64),
            median: self.quantile(0.5),
            p95: self.quantile(0.95),
            max: (self.count > 0).then_some(self.max),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_a_uniform_sequence() {
        let mut h = Histogram::new(1.0, 1000);
        for i in 0..1000 {
            h.add(f64::from(i) / 1000.0 + 0.0005);
        }
        let s = h.summary();
        assert_eq!(s.count, 1000);
        assert!((s.median.unwrap() - 0.5).abs() <= 0.001);
        assert!((s.p95.unwrap() - 0.95).abs() <= 0.001);
        assert!((s.mean.unwrap() - 0.5).abs() < 1e-9);
    }

    #[test]
    fn a_stored_histogram_reads_back_equal() {
        let mut h = Histogram::new(5.0, 50_000);
        for v in [0.013, 0.3, 0.30001, 7.5, 1.0 / 3.0] {
            h.add(v);
        }
        let text = serde_json::to_string(&h).unwrap();
        assert!(text.len() < 400, "{text}");
        assert_eq!(serde_json::from_str::<Histogram>(&text).unwrap(), h);
        let empty = Histogram::new(1.0, 10);
        let text = serde_json::to_string(&empty).unwrap();
        assert_eq!(serde_json::from_str::<Histogram>(&text).unwrap(), empty);
        assert!(
            serde_json::from_str::<Histogram>(&text.replace("\"bins\":10", "\"bins\":0")).is_err()
        );
    }

    #[test]
    fn overflow_reports_the_maximum() {
        let mut h = Histogram::new(1.0, 10);
        h.add(5.0);
        assert_eq!(h.quantile(0.5), Some(5.0));
        assert_eq!(Histogram::new(1.0, 10).quantile(0.5), None);
    }
}
