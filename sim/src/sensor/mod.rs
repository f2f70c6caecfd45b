//! The virtual SICK LMS200: beam geometry and timing ([`pattern`]), range modes, noise and
//! dropouts ([`range_model`], [`noise`]), mixed pixels ([`mixed_pixel`]), and the scan
//! itself, every beam at its own time ([`lms200`]).
//!
//! Two range-noise models, chosen by [`SensorConfig::noise_model`]:
//! * [`NoiseModel::Lms`] (the default), after real LMS logs ([`LmsNoise`], calibrated
//!   against the Intel and Freiburg 079 logs): range noise growing at oblique incidence
//!   (the footprint spans depth), correlated from beam to beam, with heavy tails; bursty
//!   dropouts (a Markov chain along the sweep) rising with range and near depth edges;
//!   fewer mixed pixels than footprints straddle; spurious returns in free space.
//! * [`NoiseModel::Gaussian`], the model before it: independent Gaussian range noise
//!   (`sigma_range`) and independent dropouts (`dropout_probability`) on every beam.
//!
//! Either way a scan's output depends only on the seed and the scan number, and the
//! `Gaussian` model draws exactly what it drew before the `Lms` model existed.

mod config;
pub mod lms200;
pub mod mixed_pixel;
pub mod noise;
pub mod pattern;
pub mod range_model;

pub use config::{LmsNoise, NoiseModel, RangeMode, SensorConfig};
pub use lms200::Lms200;
pub use pattern::{PatternError, ScanPattern};
pub use range_model::RangeModel;

/// One scan as the sensor reports it, with the fields of ROS `sensor_msgs/LaserScan`.
/// Missing returns are `+inf` (REP 117).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LaserScan {
    /// Scan number from 0.
    pub frame: u64,
    /// Time of the first beam, seconds of simulated time.
    pub stamp: f64,
    /// Bearing of the first beam in the sensor frame, radians.
    pub angle_min: f32,
    /// Bearing of the last beam, radians.
    pub angle_max: f32,
    /// Angle between beams, radians.
    pub angle_increment: f32,
    /// Time between consecutive beams of one sweep, seconds (for interlaced scans, within
    /// each partial scan; the per-beam truth holds every beam's own time).
    pub time_increment: f32,
    /// Time between scans, seconds.
    pub scan_time: f32,
    /// Smallest valid range, metres.
    pub range_min: f32,
    /// Largest valid range, metres.
    pub range_max: f32,
    /// Measured ranges, metres, one per beam; `+inf` for no return.
    pub ranges: Vec<f32>,
}
