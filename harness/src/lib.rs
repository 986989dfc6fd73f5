//! The co-simulation master. This first layer opens FMUs and reads their
//! model descriptions; stepping and recording build on it.

pub mod archive;
pub mod inspect;
