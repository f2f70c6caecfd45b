//! The text log of notable events: runs of consecutive problem scans (failed
//! registrations, empty scans), each reported as one row at the time of its first scan
//! when it ends (or at the end of the recording), not one row per scan.

use rerun::TextLogLevel;

use super::recorder::{Recorder, SCAN_TIMELINE};

/// What a run of consecutive problem scans is about.
#[derive(Clone, Copy, Debug)]
pub(super) enum Problem {
    /// ICP did not converge.
    Registration,
    /// The scan had no returns.
    Empty,
}

/// A run of consecutive problem scans, reported as one log row when it ends.
#[derive(Clone, Copy, Debug)]
pub(super) struct Streak {
    first: i64,
    first_secs: f64,
    last: i64,
    count: u64,
    worst_rmse: f64,
    max_iterations: u32,
}

impl Streak {
    /// Adds the scan `scan` (a problem scan when `failing`) to the open run in `slot`;
    /// returns the run that ended, if one did (a good scan, or a gap in the scans).
    pub(super) fn step(
        slot: &mut Option<Streak>,
        failing: bool,
        scan: i64,
        secs: f64,
        rmse: f64,
        iterations: u32,
    ) -> Option<Streak> {
        let mut ended = None;
        if let Some(open) = slot.as_mut() {
            if failing && scan == open.last.saturating_add(1) {
                open.last = scan;
                open.count += 1;
                if rmse.is_finite() {
                    open.worst_rmse = if open.worst_rmse.is_finite() {
                        open.worst_rmse.max(rmse)
                    } else {
                        rmse
                    };
                }
                open.max_iterations = open.max_iterations.max(iterations);
                return None;
            }
            ended = slot.take();
        }
        if failing {
            *slot = Some(Streak {
                first: scan,
                first_secs: secs,
                last: scan,
                count: 1,
                worst_rmse: rmse,
                max_iterations: iterations,
            });
        }
        ended
    }
}

impl Recorder {
    /// Notes whether the current scan is empty; reports a run of empty scans when it ends.
    pub(super) fn note_empty(&mut self, empty: bool) {
        let (scan, secs) = self.now;
        if let Some(streak) = Streak::step(&mut self.empty, empty, scan, secs, f64::NAN, 0) {
            self.report_streak(Problem::Empty, &streak);
        }
    }

    /// One log row for a run of consecutive problem scans, at the time of its first scan.
    pub(super) fn report_streak(&mut self, problem: Problem, streak: &Streak) {
        let scans = if streak.first == streak.last {
            format!("scan {}", streak.first)
        } else {
            format!(
                "scans {}\u{2013}{} ({} scans)",
                streak.first, streak.last, streak.count
            )
        };
        let text = match problem {
            Problem::Registration => format!(
                "registration failed on {scans}: ICP did not converge (worst RMSE {:.3} m, up to {} iterations)",
                streak.worst_rmse, streak.max_iterations
            ),
            Problem::Empty => format!("no returns on {scans} (empty scans)"),
        };
        self.rec.set_time_sequence(SCAN_TIMELINE, streak.first);
        self.rec
            .set_duration_secs(self.time_name, streak.first_secs);
        self.text(TextLogLevel::WARN, text);
        self.rec.set_time_sequence(SCAN_TIMELINE, self.now.0);
        self.rec.set_duration_secs(self.time_name, self.now.1);
    }

    /// Reports the runs of problem scans still open (at the end of the recording).
    pub(super) fn report_open_streaks(&mut self) {
        if let Some(streak) = self.failed.take() {
            self.report_streak(Problem::Registration, &streak);
        }
        if let Some(streak) = self.empty.take() {
            self.report_streak(Problem::Empty, &streak);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Streak;

    /// Feeds `failing` per scan from 0; returns the runs reported, as (first, last, count).
    fn runs(failing: &[bool]) -> Vec<(i64, i64, u64)> {
        let mut open = None;
        let mut out = Vec::new();
        for (scan, &f) in failing.iter().enumerate() {
            let scan = scan as i64;
            if let Some(s) = Streak::step(&mut open, f, scan, scan as f64 * 0.1, 0.1, 30) {
                out.push((s.first, s.last, s.count));
            }
        }
        if let Some(s) = open {
            out.push((s.first, s.last, s.count));
        }
        out
    }

    #[test]
    fn consecutive_failing_scans_are_one_run() {
        assert_eq!(runs(&[false, false]), []);
        assert_eq!(runs(&[true]), [(0, 0, 1)]);
        assert_eq!(
            runs(&[false, true, true, true, false, true, false]),
            [(1, 3, 3), (5, 5, 1)]
        );
        assert_eq!(
            runs(&[true, true, false, true, true]),
            [(0, 1, 2), (3, 4, 2)]
        );
    }

    #[test]
    fn a_gap_in_the_scans_ends_a_run() {
        let mut open = None;
        assert!(Streak::step(&mut open, true, 10, 1.0, 0.2, 5).is_none());
        assert!(Streak::step(&mut open, true, 11, 1.1, 0.4, 7).is_none());
        let ended = Streak::step(&mut open, true, 20, 2.0, 0.1, 3).expect("the run ends");
        assert_eq!((ended.first, ended.last, ended.count), (10, 11, 2));
        assert_eq!(ended.max_iterations, 7);
        assert!((ended.worst_rmse - 0.4).abs() < 1e-12);
        assert_eq!(open.map(|s| s.first), Some(20));
    }
}
