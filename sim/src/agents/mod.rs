//! Motion of agents and the ego over time.
//!
//! - [`trajectory`]: scripted motion — a route driven with a speed profile, stops and
//!   looping, as an exact function of time ([`Trajectory`]); the ego and `Scripted`
//!   agents move so;
//! - [`path`]: a route parameterised by arc length, for the behaviour models;
//! - [`models`]: the intelligent driver model and the social force, as pure functions;
//! - [`traffic`]: the behaviour engine that moves `Idm` and `Social` agents step by step
//!   among everything else, with traffic lights and triggers, into [`Timeline`]s.

pub mod models;
mod neighbours;
pub mod path;
pub mod traffic;
pub mod trajectory;

pub use path::Path;
pub use traffic::{Timeline, Traffic};
pub use trajectory::{BodyState, Trajectory};
