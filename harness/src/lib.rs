//! The co-simulation master: open any FMI 2.0 Co-Simulation FMU, wire
//! instances by a scenario file, step them with a fixed communication step
//! in the order their declared dependencies require, record, plot, report.
//!
//! Input handling ([`scenario`]), stepping ([`system`], [`plan`], [`slave`])
//! and recording ([`record`], [`plot`], [`metrics`], [`report`]) are kept apart.

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

pub mod archive;
pub mod builtin;
pub mod inspect;
pub mod metrics;
pub mod outdir;
pub mod plan;
pub mod plot;
pub mod record;
pub mod report;
pub mod scenario;
pub mod slave;
pub mod ssp;
pub mod sweep;
pub mod system;
pub mod timeline;
pub mod view;
