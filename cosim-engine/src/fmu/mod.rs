//! Opening FMUs and calling them: the archive ([`archive`]), the facade
//! one instance is seen through ([`slave`]), and below it the two
//! importers, FMI 2.0 (`fmi2`) and FMI 3.0 ([`fmi3`]), on what they
//! share (`common`). Only `fmi2` and `fmi3` know a version.

pub mod archive;
mod common;
mod fmi2;
pub mod fmi3;
mod fmi3_values;
pub mod slave;
