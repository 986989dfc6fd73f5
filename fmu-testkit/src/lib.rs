//! The test kit of this workspace's FMUs: an in-process importer of an FMU
//! crate's own exported C functions ([`importer`]), deterministic fuzzers
//! of both FMI versions' boundaries ([`fuzz`]) and the suites every FMU
//! crate declares on itself with one macro ([`suites`]). A crate of its
//! own, used only as a dev-dependency: the shipped FMUs never link it, and
//! the exporter is built the same way for the tests as for shipping.
#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

pub mod directional;
pub mod fuzz;
pub mod importer;
pub mod suites;

pub use importer::{Exports2, Hook, LogCapture, Logged, TestInstance};
pub use suites::*;

/// The exporter the macros of this crate name (`$crate::fmi_export`).
pub use fmi_export;
