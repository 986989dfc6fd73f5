//! The crate's integration tests as one test binary (each binary links the
//! exporter and the model again); `cargo test -p fmu-plant --test all c_api::`
//! runs one file's tests. The allocation test stays a binary of its own:
//! its counting allocator is the whole process's.

mod c_api;
mod descriptions;
mod robustness;
