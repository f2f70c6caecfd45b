//! # urbanscan-sim
//!
//! Urban traffic scenes in a rapier2d world, seen through a virtual SICK LMS200 carried
//! by a moving ego vehicle, with every return and every object labelled.
//!
//! Data flows one way: [`scenario`] (data) → [`world`] (rapier bodies) and [`agents`]
//! (motion over time) → [`sensor`] (the LMS200) → [`truth`] (labels) → a [`Frame`] per
//! scan, produced by the [`Simulator`].
//!
//! Scenarios come from files, or are built by `urbanscan-scenegen` (the `scenegen`
//! crate): the benchmark's reference city, procedural cities of any size and traffic
//! (`urbanscan generate`), OpenStreetMap imports (`urbanscan import-osm`).
//!
//! ```
//! use sim::{SimOptions, Simulator};
//!
//! // The built-in default street, two seconds of it.
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/default-street.ron");
//! let scenario = sim::scenario::load_and_validate(std::path::Path::new(path))?;
//! let options = SimOptions { seed: Some(1), duration: Some(2.0) };
//! let mut simulator = Simulator::new(&scenario, &options)?;
//! assert_eq!(simulator.scan_count(), 75); // 37.5 scans per second
//! let frame = simulator.next_frame().expect("a first scan");
//! // 361 beams over 180° (REP 117: +inf where nothing returns), each one labelled.
//! assert_eq!(frame.scan.ranges.len(), 361);
//! assert_eq!(frame.truth.beams.class_id.len(), 361);
//! let moving = frame.truth.objects.iter().filter(|o| o.moving).count();
//! assert!(moving > 0, "the street has moving road users");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]
#![warn(missing_docs)]

pub mod agents;
pub mod geometry;
pub mod polygon;
pub mod scenario;
pub mod sensor;
pub mod simulator;
pub mod truth;
pub mod world;

pub use geometry::{Pose2, Vec2};
pub use scenario::Scenario;
pub use sensor::{LaserScan, SensorConfig};
pub use simulator::{SimError, SimOptions, Simulator};
pub use truth::{Class, ObjectTruth, ScanTruth};

/// One scan and its ground truth: what the simulator produces at every scan.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// What the sensor reports.
    pub scan: LaserScan,
    /// What really was there.
    pub truth: ScanTruth,
}
