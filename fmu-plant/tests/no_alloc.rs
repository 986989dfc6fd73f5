//! The step path every master calls (set inputs, get outputs, step)
//! allocates nothing once warmed up: a counting allocator
//! around 1000 steps through the exported C functions.

use wmr_plant::*;

fmu_testkit::no_alloc_test!(PlantFmu);
