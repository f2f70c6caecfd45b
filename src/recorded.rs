//! The detector on recorded logs (`urbanscan detect`), the twin of [`crate::run::run`]:
//! [`detect`] runs every scan of a recording through the detector, hands each result to an
//! observer (a detections writer, a recorder) and measures how close the registration
//! comes to the recording's reference poses.

use detector::{Detector, DetectorConfig, FrameResult};
use serde::Serialize;
use urbanscan_io::{ReadError, RecordedScan};

/// What a detection run is asked to do beyond its recording.
#[derive(Clone, Debug, Default)]
pub struct DetectOptions {
    /// Detector settings.
    pub detector: DetectorConfig,
}

/// Something that takes every scan of a detection run and the detector's result (a
/// detections writer, a recorder). An error ends the run with [`DetectError::Observer`].
pub trait ScanObserver {
    /// Called for every scan, in order, `index` counting from 0.
    fn scan(
        &mut self,
        index: u64,
        recorded: &RecordedScan,
        result: &FrameResult,
    ) -> std::io::Result<()>;
}

/// An observer that does nothing.
pub struct NoScanObserver;
impl ScanObserver for NoScanObserver {
    fn scan(&mut self, _: u64, _: &RecordedScan, _: &FrameResult) -> std::io::Result<()> {
        Ok(())
    }
}

/// What a detection run did.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectOutcome {
    /// Scans processed.
    pub scans: u64,
    /// Registration against the recording's reference poses, when it has them.
    pub registration_vs_reference: Option<AccuracySummary>,
}

/// Why a detection run stopped.
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    /// The recording cannot be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// The observer failed (writing its output).
    #[error(transparent)]
    Observer(std::io::Error),
}

/// Runs every scan of `reader` through a detector set up with `options`, calling
/// `observer` for each, and compares the registrations with the recording's reference
/// poses (consecutive scans that both have one).
pub fn detect(
    reader: impl IntoIterator<Item = Result<RecordedScan, ReadError>>,
    options: &DetectOptions,
    observer: &mut dyn ScanObserver,
) -> Result<DetectOutcome, DetectError> {
    let mut det = Detector::new(options.detector.clone());
    let mut accuracy = RegistrationAccuracy::default();
    let mut previous_reference = None;
    let mut scans = 0u64;
    for rec in reader {
        let rec = rec?;
        let result = det.process(&rec.scan);
        if let (Some(prev), Some(now), Some(reg)) =
            (previous_reference, rec.reference_pose, &result.registration)
        {
            accuracy.add(&prev, &now, &reg.previous_from_current);
        }
        previous_reference = rec.reference_pose;
        observer
            .scan(scans, &rec, &result)
            .map_err(DetectError::Observer)?;
        scans += 1;
    }
    Ok(DetectOutcome {
        scans,
        registration_vs_reference: accuracy.summary(),
    })
}

/// Counts of registrations within tolerance of the reference relative poses.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RegistrationAccuracy {
    pairs: u64,
    within_10cm_2deg: u64,
    within_5cm_1deg: u64,
}

/// Summary of [`RegistrationAccuracy`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AccuracySummary {
    /// Consecutive pairs compared.
    pub pairs: u64,
    /// Fraction within 10 cm and 2°.
    pub within_10cm_2deg: f64,
    /// Fraction within 5 cm and 1°.
    pub within_5cm_1deg: f64,
}

/// The `manifest.json` of `urbanscan detect`.
#[derive(Clone, Debug, Serialize)]
pub struct DetectSummary {
    /// The recording.
    pub input: String,
    /// Scans processed.
    pub scans: u64,
    /// Detector settings.
    pub detector: detector::DetectorConfig,
    /// Registration against the recording's reference poses, when it has them.
    pub registration_vs_reference: Option<AccuracySummary>,
}

impl RegistrationAccuracy {
    /// Compares an estimated `previous_from_current` with the reference poses of the two scans.
    pub fn add(
        &mut self,
        previous_reference: &detector::Pose2,
        current_reference: &detector::Pose2,
        estimate: &detector::Pose2,
    ) {
        let truth = detector::Pose2::relative(previous_reference, current_reference);
        let dt = (estimate.x - truth.x).hypot(estimate.y - truth.y);
        let dr = detector::scan::wrap_angle(estimate.theta - truth.theta).abs();
        self.pairs += 1;
        self.within_10cm_2deg += u64::from(dt <= 0.10 && dr <= 2f64.to_radians());
        self.within_5cm_1deg += u64::from(dt <= 0.05 && dr <= 1f64.to_radians());
    }

    /// The fractions; `None` without pairs.
    pub fn summary(&self) -> Option<AccuracySummary> {
        (self.pairs > 0).then(|| AccuracySummary {
            pairs: self.pairs,
            within_10cm_2deg: self.within_10cm_2deg as f64 / self.pairs as f64,
            within_5cm_1deg: self.within_5cm_1deg as f64 / self.pairs as f64,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn intel() -> urbanscan_io::Recording {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("detector/tests/data/intel.jsonl.gz");
        urbanscan_io::open_recording(path, None).unwrap()
    }

    /// Counts the scans it sees and fails at `fail_at`.
    struct Watch {
        seen: Vec<u64>,
        fail_at: Option<u64>,
    }

    impl ScanObserver for Watch {
        fn scan(&mut self, index: u64, _: &RecordedScan, _: &FrameResult) -> std::io::Result<()> {
            if Some(index) == self.fail_at {
                return Err(std::io::Error::other("full"));
            }
            self.seen.push(index);
            Ok(())
        }
    }

    #[test]
    fn every_scan_reaches_the_observer_in_order_and_is_compared_with_the_reference() {
        let mut watch = Watch {
            seen: Vec::new(),
            fail_at: None,
        };
        let outcome = detect(intel().take(30), &DetectOptions::default(), &mut watch).unwrap();
        assert_eq!(outcome.scans, 30);
        assert_eq!(watch.seen, (0..30).collect::<Vec<_>>());
        let accuracy = outcome.registration_vs_reference.unwrap();
        assert_eq!(accuracy.pairs, 29, "the Intel log has reference poses");
        let none = detect(
            std::iter::empty(),
            &DetectOptions::default(),
            &mut NoScanObserver,
        )
        .unwrap();
        assert_eq!((none.scans, none.registration_vs_reference), (0, None));
    }

    #[test]
    fn an_observer_error_ends_the_run() {
        let mut watch = Watch {
            seen: Vec::new(),
            fail_at: Some(3),
        };
        let e = detect(intel(), &DetectOptions::default(), &mut watch).unwrap_err();
        assert!(matches!(e, DetectError::Observer(_)), "{e}");
        assert_eq!(watch.seen, vec![0, 1, 2]);
    }
}
