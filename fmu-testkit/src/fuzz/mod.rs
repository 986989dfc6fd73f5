//! Deterministic fuzzers of the C boundary, one per FMI version, over what
//! both share ([`common`]); the FMI 3.0 one never imports the FMI 2.0 one.

pub mod common;
pub mod fmi2;
pub mod fmi3;

pub use common::Report;
