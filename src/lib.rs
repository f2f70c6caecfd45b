//! # urbanscan
//!
//! The closed loop: simulate ([`sim`]) → detect ([`detector`]) → score against ground
//! truth ([`score`], [`roc`], [`mot`]) → report ([`report`], [`plot`]). The `urbanscan` binary is
//! thin glue over these functions.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]
#![warn(missing_docs)]

pub mod bench;
pub mod convert;
pub mod dataset;
pub mod defaults;
pub mod eval;
pub mod expect;
pub mod fidelity;
pub mod mot;
pub mod output;
pub mod plot;
pub mod recorded;
pub mod report;
pub mod roc;
pub mod run;
pub mod score;
pub mod simulate;
pub mod stats;
pub mod sweep;
pub mod testing;
#[cfg(feature = "rerun")]
pub mod viz;

pub use detector;
pub use sim;
