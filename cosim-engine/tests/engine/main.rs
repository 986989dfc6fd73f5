//! The engine's in-process integration tests, one test binary (the
//! allocation count, `no_alloc.rs`, keeps a binary of its own: it installs
//! a counting global allocator).

#[path = "../support/mod.rs"]
mod support;

mod closed_loop;
mod foreign_handles;
mod jacobian;
mod values;
