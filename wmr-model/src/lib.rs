//! The mathematics of docs/model.md in plain Rust: robot parameters and matrices
//! (§1, §3), the slipping plant (§2–4), the scenario profiles (§4), the
//! desired trajectories (§5) and the two control laws (§6–9).
//!
//! Nothing here knows about FMI; the FMU crates adapt these types. Both
//! FMUs share this crate because the controller's model (M̂ = 0.7 M) is built
//! from the same matrices as the plant's.

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

pub mod closed_loop;
pub mod controller;
pub mod integrate;
pub mod noise;
pub mod params;
pub mod plant;
pub mod profiles;

pub use nalgebra;
