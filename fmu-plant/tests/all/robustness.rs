//! Fuzzing of the C boundary, memory over many instance life cycles, and
//! instances on threads, against this crate's exported symbols (the tests
//! are fmi_export's, shared by both FMUs). A long fuzz run:
//! `WMR_FUZZ_SEQUENCES=10000000 cargo test --release -p fmu-plant --test robustness random -- --nocapture`.

use wmr_plant::*;

fmu_testkit::robustness_tests!(PlantFmu, input = "tau_R", output = "x_P");
