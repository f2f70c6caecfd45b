//! The time series (ICP, clusters, frames/s, registration error, running TPR/FPR, failed
//! registrations): buffered per scan and sent as columns every [`SERIES_BATCH`] scans (and
//! at the end), and the indices of the [`Recorder`]'s series.

use detector::{FrameResult, Label};
use rerun::{Scalars, TimeColumn};

use super::events::{Problem, Streak};
use super::recorder::{Recorder, SCAN_TIMELINE};

/// Scans between two sends of the buffered time series.
pub const SERIES_BATCH: usize = 64;

/// One time series, buffered and sent as columns.
pub(super) struct Series {
    path: &'static str,
    scans: Vec<i64>,
    secs: Vec<f64>,
    values: Vec<f64>,
}

impl Series {
    pub(super) fn new(path: &'static str) -> Series {
        Series {
            path,
            scans: Vec::with_capacity(SERIES_BATCH),
            secs: Vec::with_capacity(SERIES_BATCH),
            values: Vec::with_capacity(SERIES_BATCH),
        }
    }
}

// Indices into `Recorder::series`.
pub(super) const RMSE: usize = 0;
pub(super) const ITERATIONS: usize = 1;
pub(super) const DEGENERACY: usize = 2;
pub(super) const INLIERS: usize = 3;
pub(super) const CLUSTERS: usize = 4;
pub(super) const DYNAMIC: usize = 5;
pub(super) const FRAMES_PER_S: usize = 6;
pub(super) const TRANSLATION: usize = 7;
pub(super) const ROTATION: usize = 8;
pub(super) const TPR: usize = 9;
pub(super) const FPR: usize = 10;
pub(super) const FAILED: usize = 11;

impl Recorder {
    pub(super) fn push(&mut self, index: usize, scan: i64, secs: f64, value: f64) {
        if !value.is_finite() {
            return;
        }
        if let Some(s) = self.series.get_mut(index) {
            s.scans.push(scan);
            s.secs.push(secs);
            s.values.push(value);
        }
    }

    /// Sends the buffered series when `force` or when a batch is full.
    pub(super) fn send_series(&mut self, time_name: &'static str, force: bool) {
        let mut errors = Vec::new();
        for s in &mut self.series {
            if s.values.is_empty() || (!force && s.values.len() < SERIES_BATCH) {
                continue;
            }
            let scans = TimeColumn::new_sequence(SCAN_TIMELINE, s.scans.drain(..));
            let secs = TimeColumn::new_duration_secs(time_name, s.secs.drain(..));
            let result = Scalars::new(s.values.drain(..))
                .columns_of_unit_batches()
                .map_err(|e| e.to_string())
                .and_then(|columns| {
                    self.rec
                        .send_columns(s.path, [scans, secs], columns)
                        .map_err(|e| e.to_string())
                });
            if let Err(e) = result {
                errors.push(e);
            }
        }
        for e in errors {
            self.note::<(), _>(Err(e));
        }
    }

    /// Per-frame series and events of the detector.
    pub(super) fn detector_series(&mut self, scan: i64, secs: f64, result: &FrameResult) {
        if let Some(r) = &result.registration {
            self.push(RMSE, scan, secs, r.rmse);
            self.push(ITERATIONS, scan, secs, f64::from(r.iterations));
            self.push(DEGENERACY, scan, secs, r.degeneracy);
            self.push(INLIERS, scan, secs, r.inlier_fraction);
            if !r.converged {
                self.push(FAILED, scan, secs, 1.0);
            }
            let done = Streak::step(
                &mut self.failed,
                !r.converged,
                scan,
                secs,
                r.rmse,
                r.iterations,
            );
            if let Some(streak) = done {
                self.report_streak(Problem::Registration, &streak);
            }
        }
        let dynamic = result
            .clusters
            .iter()
            .filter(|c| c.label == Label::Dynamic)
            .count();
        self.push(CLUSTERS, scan, secs, result.clusters.len() as f64);
        self.push(DYNAMIC, scan, secs, dynamic as f64);
    }
}
