//! The whole C life cycle of `wmr_plant` through its exported symbols,
//! without FMPy or any other host: the program `cargo xtask test` runs under
//! valgrind memcheck (leaks, invalid reads and writes fail the run).

use std::ptr::null_mut;

use fmi2_export::ffi::*;
use fmi2_export::testing::Slave;
use wmr_plant::*;

fn main() {
    let f = Slave::<PlantFmu>::new(fmi2_export::fmi2_api!(), "valgrind");
    f.set("tau_R", 1.0);
    f.set("noise_pos", 0.001);
    f.initialize();
    for k in 0..200 {
        assert_eq!(f.step(k as f64 * 1e-3, 1e-3), fmi2Status::OK);
    }
    let (state, bytes) = f.save();
    let (st, copy) = f.deserialize(&bytes);
    assert_eq!(st, fmi2Status::OK);
    f.restore(copy);
    f.free_state(copy);
    f.free_state(state);
    assert_eq!(f.try_set("tau_R", f64::NAN), fmi2Status::Error);
    assert_eq!(f.step(5.0, 1e-3), fmi2Status::Error);
    let (st, _) = f.deserialize(b"garbage");
    assert_eq!(st, fmi2Status::Error);
    unsafe {
        assert_eq!(fmi2Reset(f.c), fmi2Status::OK);
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(fmi2GetFMUstate(f.c, &mut s), fmi2Status::OK);
        assert_eq!(fmi2FreeFMUstate(f.c, &mut s), fmi2Status::OK);
    }
    drop(f);
    println!("life cycle complete");
}
