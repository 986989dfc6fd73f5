//! The co-simulation master's CLI on the engine (`cosim-engine`: FMU
//! import, scenarios, the exchange plan, stepping, recording): built-in
//! scenarios ([`builtin`]), FMU inspection ([`inspect`]), metrics, plots
//! and reports ([`metrics`], [`plot`], [`report`], [`view`]), sweeps
//! ([`sweep`]) and output folders ([`outdir`]).

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

pub mod builtin;
pub mod coupling;
pub mod inspect;
pub mod linearize;
pub mod metrics;
pub mod outdir;
pub mod plot;
pub mod report;
pub mod sweep;
pub mod view;
