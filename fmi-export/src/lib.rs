//! The FMI 2.0 and FMI 3.0 C boundaries — Co-Simulation and Model Exchange,
//! both versions from one binary — written once for every FMU of this
//! project. Each version has its rooms, [`fmi2`] and [`fmi3`]: the
//! exported functions' bodies (`functions`), the macro that exports them
//! (`exports`: [`export_fmu!`], [`export_fmu3!`]) and the description
//! (`xml`). Below both, and never importing either: what they do alike
//! ([`shared`]), the [`Instance`] and its state machine ([`phase`]), the
//! variable table ([`ModelTable`], in `table`), the FMU-state snapshots,
//! the logger and the parts of a description both versions write
//! (`description_common`). Above both: [`describe`], the describe
//! programs' entry points, and `identity` (GUID, instantiation token,
//! instance tag), made from the descriptions and cached in the table.
//!
//! A model is plain Rust implementing [`FmuModel`] with a [`ModelTable`]
//! that declares each variable once. Each exported function checks its
//! arguments and the state machine, runs under `catch_unwind` (a panic
//! becomes `fmi2Fatal`/`fmi3Fatal` plus a log line) and logs every error it
//! returns through the importer's logger.

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

pub mod describe;
mod description_common;
mod directional;
/// The C types of both FMI versions (the `fmi-ctypes` crate, shared with
/// the importer).
pub use fmi_ctypes as ffi;
pub mod fmi2;
pub mod fmi3;
mod handle;
mod identity;
mod instance;
pub mod logger;
mod model;
pub mod phase;
mod seed;
#[doc(hidden)]
pub mod shared;
mod snapshot;
mod table;

pub use describe::{write_description, write_description3_with, write_description_with};
pub use instance::{Instance, TIME_TOLERANCE};
pub use model::{Context, EventUpdate, FmuModel, Interface, ModelError, Wanted};
pub use model_description;
pub use phase::Phase;
pub use snapshot::{FORMAT_VERSION as STATE_FORMAT_VERSION, MAGIC as STATE_MAGIC_BYTES};
pub use table::{
    Access, ArrayVar, Dim, EnumType, ModelInfo, ModelTable, RealGet, RealSet, Settable, Var, TIME,
    TIME_VR,
};
