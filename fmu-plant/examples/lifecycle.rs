//! The whole C life cycle of `wmr_plant` through its exported symbols,
//! without FMPy or any other host: the program `cargo xtask test` runs under
//! valgrind memcheck (leaks, invalid reads and writes fail the run).

use std::ptr::null_mut;

use fmi_export::ffi::*;
use fmu_testkit::TestInstance;
use wmr_plant::*;

fn main() {
    let f = TestInstance::<PlantFmu>::new(fmu_testkit::fmi2_api!(), "valgrind");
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

    // FMU states the importer never freed go with the instance (a leak
    // before; memcheck's leak check fails the run on one).
    let g = TestInstance::<PlantFmu>::new(fmu_testkit::fmi2_api!(), "outstanding");
    g.initialize();
    let (_kept, bytes) = g.save();
    let (st, _kept_too) = g.deserialize(&bytes);
    assert_eq!(st, fmi2Status::OK);
    drop(g);

    // fmi2FreeInstance from inside the importer's logger is deferred until
    // the call that is logging returns (a use after free before).
    let h = std::mem::ManuallyDrop::new(TestInstance::<PlantFmu>::new(
        fmu_testkit::fmi2_api!(),
        "reentrant",
    ));
    let c = h.c as usize;
    h.log.on_next_message(Box::new(move |_| {
        // SAFETY: the live instance; the free is what is tested.
        unsafe { fmi2FreeInstance(c as fmi2Component) }
    }));
    assert_eq!(h.try_set("tau_R", f64::NAN), fmi2Status::Error);
    assert!(
        h.log.contains("freed when that call returns"),
        "{}",
        h.log.dump()
    );
    // The instance is gone: only the log is left to drop (not the TestInstance,
    // whose Drop would free the instance a second time).
    // SAFETY: `h` is never used or dropped again.
    drop(unsafe { std::ptr::read(&h.log) });
    // Model Exchange: initialization, the event iteration, continuous-time
    // mode with the importer's states, the onset event, a saved state,
    // refused NaN states, termination.
    let m = TestInstance::<PlantFmu>::new_model_exchange(fmu_testkit::fmi2_api!(), "me");
    m.set("tau_R", 2.0);
    m.initialize();
    // SAFETY: the live instance and arrays of the lengths passed.
    unsafe {
        let mut info = fmi2EventInfo::default();
        assert_eq!(fmi2NewDiscreteStates(m.c, &mut info), fmi2Status::OK);
        assert_eq!(fmi2EnterContinuousTimeMode(m.c), fmi2Status::OK);
        let (mut x, mut dx) = ([0.0; 5], [0.0; 5]);
        assert_eq!(
            fmi2GetContinuousStates(m.c, x.as_mut_ptr(), 5),
            fmi2Status::OK
        );
        for k in 1..=300 {
            let t = k as f64 * 1e-2;
            assert_eq!(fmi2GetDerivatives(m.c, dx.as_mut_ptr(), 5), fmi2Status::OK);
            for i in 0..5 {
                x[i] += 1e-2 * dx[i];
            }
            assert_eq!(fmi2SetTime(m.c, t), fmi2Status::OK);
            assert_eq!(fmi2SetContinuousStates(m.c, x.as_ptr(), 5), fmi2Status::OK);
            if t == 2.0 {
                assert_eq!(fmi2EnterEventMode(m.c), fmi2Status::OK);
                assert_eq!(fmi2NewDiscreteStates(m.c, &mut info), fmi2Status::OK);
                assert_eq!(fmi2EnterContinuousTimeMode(m.c), fmi2Status::OK);
            }
        }
        let (state, bytes) = m.save();
        let bad = [f64::NAN; 5];
        assert_eq!(
            fmi2SetContinuousStates(m.c, bad.as_ptr(), 5),
            fmi2Status::Error
        );
        let (st, copy) = m.deserialize(&bytes);
        assert_eq!(st, fmi2Status::OK);
        m.restore(copy);
        m.free_state(copy);
        m.free_state(state);
        assert_eq!(fmi2Terminate(m.c), fmi2Status::OK);
    }
    drop(m);
    println!("life cycle complete");
}
