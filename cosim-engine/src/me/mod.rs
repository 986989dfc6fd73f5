//! Model Exchange: instances connected to each other integrated as one
//! system of ODEs with events ([`group`]), on diffsol's solvers
//! (`solver`: their types, the owner of a problem and its solver, their
//! errors as the master's).

pub mod group;
mod linear;
mod solver;
mod tangent;

pub use linear::{Linearization, VarId};

pub use solver::EXPLICIT_STEP_LIMIT;
