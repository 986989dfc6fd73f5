//! The CLI's integration tests, one test binary (each binary links the
//! whole master: seven of them took a minute of the CI's build to link).
//! `cargo test -p harness --test all master::` runs one file's tests.

#[path = "../support/mod.rs"]
mod support;

mod bad_fmus;
mod linearize;
mod master;
mod runs;
mod rust_fmi;
mod rust_fmi3;
mod ssp;
mod sweep;
