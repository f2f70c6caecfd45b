//! The writer of `detections.jsonl`: one JSON object per processed scan, in order.
//!
//! ```json
//! {"stamp": 1.2,
//!  "registration": {"x": 0.1, "y": 0.0, "theta": 0.01, "rmse": 0.02, "iterations": 7,
//!                   "converged": true, "degeneracy": 0.4, "inlier_fraction": 0.95,
//!                   "covariance": [[1e-4, 0.0, 0.0], [0.0, 1e-5, 0.0], [0.0, 0.0, 1e-7]],
//!                   "degenerate": false, "degenerate_direction": null,
//!                   "global_alignment": false},
//!  "clusters": [{"x": 3.0, "y": 1.0, "cov": [[0.1, 0.0], [0.0, 0.2]], "points": 12,
//!                "dynamic": true, "dynamic_deterministic": true, "label": "dynamic",
//!                "label_deterministic": "dynamic", "score": 14.2, "nis": 14.2, "displacement": 0.8,
//!                "p_occluded": 0.0,
//!                "track": {"id": 7, "velocity": [1.2, 0.1],
//!                          "velocity_covariance": [[0.01, 0.0], [0.0, 0.01]],
//!                          "confirmed": true}}]}
//! ```
//!
//! `score` is what `label` was decided on (the tracker's motion score, or the NIS for the
//! paper's pipeline); `track` is absent without tracking.
//!
//! `registration` is absent for the first scan (and whenever registration was not
//! possible); `nis`, `displacement` and `p_occluded` are `null` for clusters without
//! correspondence (`p_occluded` also when occlusion checking is disabled).

use std::io::Write;

use serde::Serialize;

use detector::result::{FrameResult, Label, TrackState};

/// One line of `detections.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DetectionRecord {
    /// Scan stamp, seconds.
    pub stamp: f64,
    /// Registration against the previous scan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub registration: Option<RegistrationRecord>,
    /// The frame's clusters.
    pub clusters: Vec<ClusterRecord>,
}

/// The registration part of a record.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RegistrationRecord {
    /// `previous_from_current` x, metres.
    pub x: f64,
    /// `previous_from_current` y, metres.
    pub y: f64,
    /// `previous_from_current` rotation, radians.
    pub theta: f64,
    /// Inlier RMSE, metres.
    pub rmse: f64,
    /// Iterations used.
    pub iterations: u32,
    /// Whether ICP converged.
    pub converged: bool,
    /// Smallest/largest eigenvalue of the translational information.
    pub degeneracy: f64,
    /// Fraction of current points with an inlier correspondence.
    pub inlier_fraction: f64,
    /// Covariance of (x, y, theta), m², m·rad, rad².
    pub covariance: [[f64; 3]; 3],
    /// Whether some direction of the motion is unconstrained by the geometry.
    pub degenerate: bool,
    /// The least-constrained direction (unit vector in x, y, theta) when degenerate.
    pub degenerate_direction: Option<[f64; 3]>,
    /// Whether the estimate came from the global alignment.
    pub global_alignment: bool,
}

/// One cluster of a record.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClusterRecord {
    /// Mean x in the current sensor frame, metres.
    pub x: f64,
    /// Mean y, metres.
    pub y: f64,
    /// Covariance `[[xx, xy], [xy, yy]]`, m².
    pub cov: [[f64; 2]; 2],
    /// Number of points.
    pub points: usize,
    /// Probabilistic label is dynamic.
    pub dynamic: bool,
    /// Deterministic label is dynamic.
    pub dynamic_deterministic: bool,
    /// Probabilistic label.
    pub label: Label,
    /// Deterministic label.
    pub label_deterministic: Label,
    /// The score the probabilistic label is decided on (see `Cluster::score`).
    pub score: Option<f64>,
    /// NIS against the correspondence.
    pub nis: Option<f64>,
    /// Displacement of the mean, metres.
    pub displacement: Option<f64>,
    /// Occlusion probability.
    pub p_occluded: Option<f64>,
    /// The cluster's track (id, velocity over ground and its covariance in the sensor
    /// frame's axes, confirmed); absent without tracking.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub track: Option<TrackState>,
}

impl DetectionRecord {
    /// The record of one frame.
    pub fn from_result(result: &FrameResult) -> DetectionRecord {
        DetectionRecord {
            stamp: result.stamp,
            registration: result.registration.map(|r| RegistrationRecord {
                x: r.previous_from_current.x,
                y: r.previous_from_current.y,
                theta: r.previous_from_current.theta,
                rmse: r.rmse,
                iterations: r.iterations,
                converged: r.converged,
                degeneracy: r.degeneracy,
                inlier_fraction: r.inlier_fraction,
                covariance: r.covariance,
                degenerate: r.degenerate,
                degenerate_direction: r.degenerate_direction,
                global_alignment: r.global_alignment,
            }),
            clusters: result
                .clusters
                .iter()
                .map(|c| ClusterRecord {
                    x: c.mean[0],
                    y: c.mean[1],
                    cov: c.cov,
                    points: c.points.len(),
                    dynamic: c.label == Label::Dynamic,
                    dynamic_deterministic: c.label_deterministic == Label::Dynamic,
                    label: c.label,
                    label_deterministic: c.label_deterministic,
                    score: c.score,
                    nis: c.nis,
                    displacement: c.displacement,
                    p_occluded: c.p_occluded,
                    track: c.track,
                })
                .collect(),
        }
    }
}

/// Writes frame results as JSON lines.
pub struct DetectionsWriter<W: Write> {
    out: W,
}

impl<W: Write> DetectionsWriter<W> {
    /// A writer onto `out` (wrap files in a `BufWriter`).
    pub fn new(out: W) -> DetectionsWriter<W> {
        DetectionsWriter { out }
    }

    /// Writes one frame's line.
    pub fn write(&mut self, result: &FrameResult) -> std::io::Result<()> {
        serde_json::to_writer(&mut self.out, &DetectionRecord::from_result(result))
            .map_err(std::io::Error::other)?;
        self.out.write_all(b"\n")
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(mut self) -> std::io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}
