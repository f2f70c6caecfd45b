//! # urbanscan-scenegen
//!
//! Scenarios built rather than written by hand, for the simulator (`urbanscan-sim`):
//!
//! - [`reference`](mod@reference): the benchmark's reference city (`urbanscan bench`);
//! - [`generate`]: procedural street-grid cities of any size and traffic
//!   (`urbanscan generate`);
//! - [`osm`]: OpenStreetMap extracts imported as scenarios (`urbanscan import-osm`).
//!
//! The generator and the reference city share one street-grid layout (`city`, private);
//! [`Traffic`] is the traffic level of both the generator and the import; [`ron`] is the
//! one writer of scenario files.

mod city;
pub mod generate;
pub mod osm;
pub mod reference;
