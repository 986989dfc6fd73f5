//! The co-simulation engine: open FMI 2.0 and FMI 3.0 FMUs, Co-Simulation
//! or Model Exchange ([`fmu`]: [`archive`], [`slave`]), read a scenario — TOML or SSP — that names instances,
//! parameters and connections ([`scenario`], its readers for TOML and SSP), plan the exchange at
//! a communication point from the outputs' declared dependencies
//! ([`plan`], carried out by [`exchange`]), integrate the Model Exchange
//! instances connected to each other as one system of ODEs with events
//! ([`me`]), build and step the system on its timeline ([`system`], [`timeline`])
//! and record the results ([`record`]). Its errors are typed ([`error`]:
//! what failed, and the cause below it); a failed run is a
//! [`error::RunError`]. The `harness` CLI (commands, plots, reports,
//! sweeps) is a thin layer on top of it; nothing in the engine or the CLI
//! prints with a macro that can panic ([`console`]).

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

pub mod console;
pub mod error;
pub mod exchange;
pub mod extrapolation;
pub mod fmu;
pub mod loops;
pub mod me;
pub mod plan;
pub mod record;
pub mod scenario;
pub mod signals;
pub mod system;
pub mod timeline;

/// The archive and the instance facade at the paths users know.
pub use fmu::{archive, slave};

// The engine's API in one place: what a master built on this crate names.
// (Code inside the crate imports each name from the module that defines it.)
pub use error::{Error, Result, RunError};
pub use fmu::archive::{ArchiveCache, FmuArchive};
pub use fmu::slave::{Interface, Slave, Verbosity};
pub use me::group::Group;
pub use me::{Linearization, VarId};
pub use record::{Recorder, Results};
pub use scenario::{Endpoint, MetricsSpec, Overrides, Scenario, StepControl, Value};
pub use system::{Ending, Summary, System};
