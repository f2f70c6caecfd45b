//! # urbanscan-scenegen
//!
//! Scenarios built rather than written by hand, for the simulator (`urbanscan-sim`):
//!
//! - [`reference`](mod@reference): the benchmark's reference city (`urbanscan bench`);
//! - [`generate`](mod@generate): procedural street-grid cities of any size and traffic
//!   (`urbanscan generate`);
//! - [`osm`]: OpenStreetMap extracts imported as scenarios (`urbanscan import-osm`).
//!
//! The generator and the reference city share one street-grid layout (the private
//! `city` module, which imports from neither); [`Traffic`] is the traffic level of both
//! the generator and the import; [`ron_file`] is the one writer of scenario files
//! ([`to_ron`], and the import's file with its header, [`osm::Import::to_ron`]).

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]
#![warn(missing_docs)]

mod city;
pub mod generate;
pub mod osm;
pub mod reference;
pub mod ron_file;
mod traffic;

pub use ron_file::to_ron;
pub use traffic::{ParseTrafficError, Traffic};
