//! Fuzzing of the C boundary, memory over many instance life cycles, and
//! instances on threads, against this crate's exported symbols (the tests
//! are fmi_export's, shared by both FMUs). A long fuzz run:
//! `WMR_FUZZ_SEQUENCES=10000000 cargo test --release -p fmu-controller --test robustness random -- --nocapture`.

use wmr_controller::*;

fmu_testkit::robustness_tests!(ControllerFmu, input = "x_M", output = "tau_R");
