//! `rb-core`: the pure-Rust core of resetband.
//!
//! Reset controllers in closed loop with a quantizing sensor and a zero-crossing or reset-band reset law,
//! simulated sample by sample as a fixed-rate motion controller runs. No Python here: the `rb-py` crate
//! wraps this one.

pub mod antiwindup;
pub mod closed_loop;
pub mod controller;
mod dispatch;
pub mod early_stop;
pub mod error;
pub mod isa;
pub mod lti;
pub mod noise;
pub mod quantizer;
pub mod reset;
pub mod signal;
pub mod simd;
pub mod stepper;
pub mod sweep;
pub mod trigger;

pub use error::{Error, Result};
