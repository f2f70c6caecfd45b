//! Sensor fidelity: how closely scans, simulated or recorded, match a real scanner's noise.
//!
//! * [`estimate`]: the statistics of a scanner's noise, one estimator for recorded and
//!   simulated scans (`urbanscan sensor-stats`).
//! * [`input`]: scans from any file the estimator reads: a recording (CARMEN, JSON lines,
//!   MCAP) or a simulated `scans.parquet`.
//! * [`figures`]: residual histograms and autocorrelations of several files, as SVG.
//! * [`calibrate`]: fitting the LMS noise model to a recording by matching the statistics
//!   on a simulated scene (`urbanscan calibrate-sensor`).

pub mod calibrate;
pub mod estimate;
pub mod figures;
pub mod input;

pub use estimate::{Estimator, ScanRanges, SensorStats};
pub use input::{FidelityError, stats_of_file};
