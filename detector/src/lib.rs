//! # urbanscan-detector
//!
//! Laser-based motion detection after R. Katz, J. Nieto and E. Nebot, *Probabilistic
//! Scheme for Laser Based Motion Detection* (IROS 2008): Euclidean clustering, ICP scan
//! registration without odometry, a Gaussian representation of clusters (eq. 1–2),
//! one-to-one mutual-nearest-neighbour correspondence, NIS chi-square gating (eq. 3),
//! multiple-scan integration and probabilistic occlusion checking (eq. 4–6), with the
//! deterministic baseline the paper compares against.
//!
//! The crate knows nothing of the simulator or of file formats: feed it [`Scan`]s from any
//! source (the `urbanscan-io` crate reads them from CARMEN logs, JSON lines and MCAP
//! recordings) and call [`Detector::process`].
//!
//! One module per stage, in pipeline order ([`pipeline`] composes them):
//!
//! | module | stage | paper |
//! |---|---|---|
//! | [`scan`] | valid returns (REP 117), polar → Cartesian, planar transforms | II-C, eq. 1 |
//! | [`register`] | ICP (point-to-point; point-to-line; coarse search; solution remapping, failure detection) | II-B, III-A |
//! | [`align`] | correlative global alignment without a prior (Olson 2009) | beyond |
//! | [`integrate`] | buffer of m scans, registration chain, merged windows | III-C |
//! | [`segment`] | Euclidean clustering of unordered points; range-adaptive breakpoint rule | II-A |
//! | [`gaussian`] | per-return covariance and cluster moments | II-C, eq. 1–2 |
//! | [`associate`] | one-to-one mutual nearest neighbours | III-A |
//! | [`gate`] | NIS χ² gate and deterministic baseline | III-B, eq. 3 |
//! | [`occlude`] | sample-based occlusion probability | III-D, eq. 4–6 |
//! | [`track`] | world-frame multi-object tracking, motion test on the velocity | beyond |
//! | [`shape`] | shape-aware displacement (point-to-line alignment) | beyond |
//! | [`assignment`] | Hungarian global assignment of gated pairs | beyond |
//! | [`freespace`] | free-space evidence of motion from the rays, weighing the motion score | beyond (III-D in spirit) |
//!
//! [`DetectorConfig::paper`] runs the paper's stages alone, as first built;
//! [`DetectorConfig::default`] adds those marked "beyond".
//!
//! ```
//! use detector::{Detector, DetectorConfig, Scan};
//!
//! let mut detector = Detector::new(DetectorConfig::default());
//! let scan = Scan {
//!     angle_min: -std::f64::consts::FRAC_PI_2,
//!     angle_increment: std::f64::consts::PI / 360.0,
//!     range_max: 80.0,
//!     ranges: vec![5.0; 361],
//!     ..Scan::default()
//! };
//! let result = detector.process(&scan);
//! assert!(result.registration.is_none()); // the first scan has nothing to register against
//! assert_eq!(result.clusters.len(), 1); // a circular wall: one cluster, no correspondence yet
//! ```

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]
#![warn(missing_docs)]

pub mod align;
pub mod assignment;
pub mod associate;
pub mod config;
pub mod consensus;
pub mod freespace;
pub mod gate;
pub mod gaussian;
pub mod integrate;
pub mod mixed;
pub mod occlude;
pub mod pipeline;
pub mod register;
pub mod result;
pub mod scan;
pub mod segment;
pub mod shape;
mod spatial;
pub mod track;

pub use config::{ConfigError, DetectorConfig};
pub use pipeline::Detector;
pub use result::{Association, Cluster, FrameResult, Label, PointRef, Registration};
pub use scan::{Pose2, Scan};
