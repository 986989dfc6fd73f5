//! The plant's exported C functions called in-process through raw pointers:
//! the life cycle, illegal sequences, bad arguments, FMU state round trips.
//! Over 700 lines on purpose: one test file for the plant's C boundary, so
//! that one `cargo test --test all c_api::` checks all of it.

use std::ffi::{c_char, CString};
use std::ptr::{null, null_mut};

use fmi_export::ffi::*;
use fmi_export::FmuModel;
use fmu_testkit::{LogCapture, TestInstance};
use wmr_plant::*;

fn vr(name: &str) -> u32 {
    PlantFmu::table()
        .by_name(name)
        .unwrap_or_else(|| panic!("no {name}"))
        .value_reference
}

fn guid() -> CString {
    CString::new(PlantFmu::table().guid()).unwrap()
}

type Fmu = TestInstance<PlantFmu>;

fn new() -> Fmu {
    TestInstance::new(fmu_testkit::fmi2_api!(), "plant")
}

/// Initialized with stopTime 40 s.
fn initialized() -> Fmu {
    let f = new();
    unsafe {
        assert_eq!(
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 1, 40.0),
            fmi2Status::OK
        );
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Status::OK);
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2Status::OK);
    }
    f
}

fn outputs(f: &Fmu) -> Vec<f64> {
    let names = [
        "x_M", "y_M", "theta", "dx_M", "dy_M", "dtheta", "dphi_R", "dphi_L",
    ];
    names.iter().map(|n| f.get(n)).collect()
}

/// Instantiate with a given resource location; the instance is freed.
fn instantiate_with_resources(resources: *const c_char) -> LogCapture {
    let log = LogCapture::default();
    let cb = log.callbacks();
    let g = guid();
    unsafe {
        let c = fmi2Instantiate(
            c"plant".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            resources,
            &cb,
            0,
            0,
        );
        assert!(!c.is_null(), "instantiate failed: {}", log.dump());
        fmi2FreeInstance(c);
    }
    log
}

#[test]
fn version_and_platform() {
    let s = |p: *const c_char| unsafe { std::ffi::CStr::from_ptr(p) }.to_str().unwrap();
    assert_eq!(s(fmi2GetVersion()), "2.0");
    assert_eq!(s(fmi2GetTypesPlatform()), "default");
}

#[test]
fn whole_life_cycle_moves_the_robot_and_keeps_time_exact() {
    let f = initialized();
    assert_eq!(f.get("x_P"), 0.5);
    assert_eq!(f.try_set("tau_R", 2.0), fmi2Status::OK);
    assert_eq!(f.try_set("tau_L", 2.5), fmi2Status::OK);
    for k in 0..3000 {
        let t = k as f64 * 1e-3;
        assert_eq!(f.step(t, 1e-3), fmi2Status::OK, "{}", f.log.dump());
    }
    let mut t = 0.0;
    unsafe { fmi2GetRealStatus(f.c, FMI2_LAST_SUCCESSFUL_TIME, &mut t) };
    assert_eq!(
        t,
        2999.0 * 1e-3 + 1e-3,
        "time is the last ccp + h, not a sum"
    );
    assert!(f.get("x_P") != 0.5, "the robot moved");
    assert!(f.get("slip_lat") == 0.5, "slip is on after 2 s");
    unsafe {
        assert_eq!(fmi2Terminate(f.c), fmi2Status::OK);
        assert_eq!(fmi2GetReal(f.c, &vr("x_P"), 1, &mut t), fmi2Status::OK);
    }
}

#[test]
fn instantiate_refuses_wrong_guid_type_and_name() {
    let log = LogCapture::default();
    let cb = log.callbacks();
    let g = guid();
    unsafe {
        let c = fmi2Instantiate(
            c"p".as_ptr(),
            FMI2_CO_SIMULATION,
            c"{bad}".as_ptr(),
            null(),
            &cb,
            0,
            0,
        );
        assert!(c.is_null());
        assert!(
            log.contains("fmuGUID {bad} does not match"),
            "{}",
            log.dump()
        );
        let c = fmi2Instantiate(c"p".as_ptr(), 2, g.as_ptr(), null(), &cb, 0, 0);
        assert!(c.is_null());
        assert!(
            log.contains("fmuType 2 is neither fmi2ModelExchange"),
            "{}",
            log.dump()
        );
        // Both interfaces instantiate.
        for t in [FMI2_MODEL_EXCHANGE, FMI2_CO_SIMULATION] {
            let c = fmi2Instantiate(c"p".as_ptr(), t, g.as_ptr(), null(), &cb, 0, 0);
            assert!(!c.is_null(), "{}", log.dump());
            fmi2FreeInstance(c);
        }
        let c = fmi2Instantiate(null(), FMI2_CO_SIMULATION, g.as_ptr(), null(), &cb, 0, 0);
        assert!(c.is_null());
        assert!(log.contains("instanceName is NULL"), "{}", log.dump());
        let c = fmi2Instantiate(c"p".as_ptr(), FMI2_CO_SIMULATION, null(), null(), &cb, 0, 0);
        assert!(c.is_null());
        assert!(log.contains("fmuGUID is NULL"), "{}", log.dump());
        // No callbacks at all: tolerated, and the instance works.
        let c = fmi2Instantiate(
            c"p".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            null(),
            null(),
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!(
            fmi2DoStep(c, 0.0, 1.0, 0),
            fmi2Status::Error,
            "illegal, logged nowhere"
        );
        fmi2FreeInstance(c);
    }
}

#[test]
fn resource_locations_in_both_uri_forms_are_accepted() {
    for uri in [c"file:///tmp/x/resources", c"file:/tmp/x/resources", c""] {
        let log = instantiate_with_resources(uri.as_ptr());
        assert!(log.messages().is_empty(), "{}", log.dump());
    }
    let log = instantiate_with_resources(c"http://host/x".as_ptr());
    assert!(log.contains("not a local file URI"), "{}", log.dump());
}

#[test]
fn illegal_sequences_are_refused_and_logged() {
    let f = new();
    let mut v = 0.0;
    unsafe {
        assert_eq!(fmi2DoStep(f.c, 0.0, 1e-3, 0), fmi2Status::Error);
        assert!(
            f.log
                .contains("fmi2DoStep: illegal call in state instantiated"),
            "{}",
            f.log.dump()
        );
        assert_eq!(fmi2GetReal(f.c, &vr("x_P"), 1, &mut v), fmi2Status::Error);
        assert!(f
            .log
            .contains("fmi2GetReal: illegal call in state instantiated"));
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2Status::Error);
        assert_eq!(fmi2Terminate(f.c), fmi2Status::Error);
        assert_eq!(fmi2CancelStep(f.c), fmi2Status::Error);
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Status::OK);
        assert_eq!(
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0),
            fmi2Status::Error
        );
        assert!(f
            .log
            .contains("fmi2SetupExperiment: illegal call in state initializationMode"));
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Status::Error);
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2Status::OK);
        assert_eq!(fmi2Terminate(f.c), fmi2Status::OK);
        assert_eq!(fmi2DoStep(f.c, 0.0, 1e-3, 0), fmi2Status::Error);
        assert!(f.log.contains("illegal call in state terminated"));
        // Reset brings it back to instantiated from anywhere.
        assert_eq!(fmi2Reset(f.c), fmi2Status::OK);
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Status::OK);
    }
}

#[test]
fn null_instance_and_null_arrays_never_crash() {
    let f = initialized();
    let mut v = [0.0; 2];
    unsafe {
        assert_eq!(fmi2DoStep(null_mut(), 0.0, 1e-3, 0), fmi2Status::Error);
        assert_eq!(
            fmi2GetReal(null_mut(), &0, 1, v.as_mut_ptr()),
            fmi2Status::Error
        );
        fmi2FreeInstance(null_mut());
        assert_eq!(
            fmi2GetReal(f.c, null(), 2, v.as_mut_ptr()),
            fmi2Status::Error
        );
        assert!(
            f.log
                .contains("fmi2GetReal: vr is NULL but its length is 2"),
            "{}",
            f.log.dump()
        );
        assert_eq!(
            fmi2GetReal(f.c, &vr("x_P"), 1, null_mut()),
            fmi2Status::Error
        );
        assert_eq!(fmi2SetReal(f.c, &vr("tau_R"), 1, null()), fmi2Status::Error);
        // Zero-length arrays may be NULL.
        assert_eq!(fmi2GetReal(f.c, null(), 0, null_mut()), fmi2Status::OK);
        assert_eq!(fmi2SetDebugLogging(f.c, 1, 1, null()), fmi2Status::Error);
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(fmi2SetFMUstate(f.c, null_mut()), fmi2Status::Error);
        assert_eq!(fmi2GetFMUstate(f.c, null_mut()), fmi2Status::Error);
        assert_eq!(
            fmi2FreeFMUstate(f.c, &mut s),
            fmi2Status::OK,
            "freeing NULL is a no-op"
        );
    }
}

#[test]
fn bad_value_references_and_types_change_nothing() {
    let f = initialized();
    unsafe {
        let vrs = [vr("tau_R"), 9999];
        let vals = [5.0, 1.0];
        assert_eq!(
            fmi2SetReal(f.c, vrs.as_ptr(), 2, vals.as_ptr()),
            fmi2Status::Error
        );
        assert!(
            f.log.contains("fmi2SetReal: unknown value reference 9999"),
            "{}",
            f.log.dump()
        );
        assert_eq!(
            f.get("tau_R"),
            0.0,
            "the valid first element was not applied"
        );
        let mut i = 0;
        assert_eq!(
            fmi2GetInteger(f.c, &vr("x_P"), 1, &mut i),
            fmi2Status::Error
        );
        assert!(
            f.log.contains("is Real x_P, not a Integer"),
            "{}",
            f.log.dump()
        );
        let mut b = 0;
        assert_eq!(
            fmi2GetBoolean(f.c, &vr("x_P"), 1, &mut b),
            fmi2Status::Error
        );
        let mut s: fmi2String = null();
        assert_eq!(fmi2GetString(f.c, &vr("x_P"), 1, &mut s), fmi2Status::Error);
        // Integer parameter out of its declared range, before initialization.
        let g = new();
        assert_eq!(
            fmi2SetInteger(g.c, &vr("slip_profile"), 1, &7),
            fmi2Status::Error
        );
        assert!(g.log.contains("outside [0, 1]"), "{}", g.log.dump());
        assert_eq!(
            fmi2SetInteger(g.c, &vr("slip_profile"), 1, &0),
            fmi2Status::OK
        );
    }
}

#[test]
fn variables_that_may_not_be_set_now_are_refused() {
    let f = initialized();
    assert_eq!(f.try_set("x_P", 1.0), fmi2Status::Error);
    assert!(
        f.log
            .contains("x_P (vr 108) has causality Output and cannot be set"),
        "{}",
        f.log.dump()
    );
    assert_eq!(f.try_set("m_G", 11.0), fmi2Status::Error);
    assert!(f
        .log
        .contains("m_G (vr 200, Fixed Parameter) cannot be set in state stepComplete"));
    assert_eq!(f.get("m_G"), 10.0);
    assert_eq!(
        f.try_set("tau_R", 1.0),
        fmi2Status::OK,
        "inputs may be set between steps"
    );
}

#[test]
fn non_finite_inputs_are_refused_and_the_value_kept() {
    let f = initialized();
    assert_eq!(f.try_set("tau_R", 1.5), fmi2Status::OK);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(f.try_set("tau_R", bad), fmi2Status::Error);
        assert_eq!(f.get("tau_R"), 1.5);
    }
    assert!(
        f.log
            .contains("refused non-finite value NaN for variable tau_R"),
        "{}",
        f.log.dump()
    );
}

#[test]
fn do_step_checks_time_step_and_stop_time() {
    let f = initialized();
    assert_eq!(f.step(0.5, 1e-3), fmi2Status::Error);
    assert!(f
        .log
        .contains("currentCommunicationPoint 0.5 does not match the FMU's time 0"));
    for h in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert_eq!(f.step(0.0, h), fmi2Status::Error);
    }
    assert!(f
        .log
        .contains("communicationStepSize -0.001 must be finite and > 0"));
    assert_eq!(f.step(0.0, 41.0), fmi2Status::Error);
    assert!(f.log.contains("would pass stopTime 40"), "{}", f.log.dump());
    // Variable step sizes are fine; tiny drift in ccp is tolerated.
    assert_eq!(f.step(0.0, 0.1), fmi2Status::OK);
    assert_eq!(f.step(0.1 + 1e-13, 0.37), fmi2Status::OK);
    assert_eq!(f.step(0.47, 39.53), fmi2Status::OK, "{}", f.log.dump());
}

#[test]
fn reset_restores_start_values_and_time() {
    let f = new();
    assert_eq!(f.try_set("m_G", 12.0), fmi2Status::OK);
    unsafe {
        fmi2SetupExperiment(f.c, 0, 0.0, 1.0, 0, 0.0);
        fmi2EnterInitializationMode(f.c);
        fmi2ExitInitializationMode(f.c);
    }
    assert_eq!(f.step(1.0, 0.5), fmi2Status::OK);
    unsafe {
        assert_eq!(fmi2Reset(f.c), fmi2Status::OK);
        fmi2EnterInitializationMode(f.c);
    }
    assert_eq!(f.get("m_G"), 10.0);
    unsafe { fmi2ExitInitializationMode(f.c) };
    assert_eq!(
        f.step(0.0, 0.5),
        fmi2Status::OK,
        "time is back to 0: {}",
        f.log.dump()
    );
}

#[test]
fn initialization_mode_outputs_follow_parameters() {
    let f = new();
    assert_eq!(f.try_set("x_P0", 2.0), fmi2Status::OK);
    unsafe { fmi2EnterInitializationMode(f.c) };
    assert_eq!(f.get("x_P"), 2.0);
    assert_eq!(f.try_set("theta0", 0.0), fmi2Status::OK);
    assert_eq!(f.get("x_M"), 1.5);
}

#[test]
fn fmu_state_save_restore_and_serialize_are_bit_exact() {
    let f = initialized();
    f.try_set("tau_R", 3.0);
    f.try_set("tau_L", 1.0);
    for k in 0..2500 {
        assert_eq!(f.step(k as f64 * 1e-3, 1e-3), fmi2Status::OK);
    }
    let mut state: fmi2FMUstate = null_mut();
    let mut bytes = Vec::new();
    unsafe {
        assert_eq!(fmi2GetFMUstate(f.c, &mut state), fmi2Status::OK);
        let mut size = 0;
        assert_eq!(
            fmi2SerializedFMUstateSize(f.c, state, &mut size),
            fmi2Status::OK
        );
        bytes.resize(size, 0u8);
        assert_eq!(
            fmi2SerializeFMUstate(f.c, state, bytes.as_mut_ptr().cast(), size - 1),
            fmi2Status::Error,
            "a short buffer is refused"
        );
        assert_eq!(
            fmi2SerializeFMUstate(f.c, state, bytes.as_mut_ptr().cast(), size),
            fmi2Status::OK
        );
    }
    let run = |from: usize| -> Vec<Vec<f64>> {
        (from..from + 500)
            .map(|k| {
                assert_eq!(f.step(k as f64 * 1e-3, 1e-3), fmi2Status::OK);
                outputs(&f)
            })
            .collect()
    };
    let first = run(2500);
    unsafe { assert_eq!(fmi2SetFMUstate(f.c, state), fmi2Status::OK) };
    let again = run(2500);
    assert_eq!(first, again, "set state replays bit-exactly");

    // The serialized copy, restored into a fresh instance, too.
    let g = new();
    let mut restored: fmi2FMUstate = null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(g.c, bytes.as_ptr().cast(), bytes.len(), &mut restored),
            fmi2Status::OK,
            "{}",
            g.log.dump()
        );
        assert_eq!(fmi2SetFMUstate(g.c, restored), fmi2Status::OK);
    }
    let third: Vec<Vec<f64>> = (2500..3000)
        .map(|k| {
            assert_eq!(g.step(k as f64 * 1e-3, 1e-3), fmi2Status::OK);
            outputs(&g)
        })
        .collect();
    assert_eq!(first, third, "deserialized state replays bit-exactly");
    unsafe {
        assert_eq!(fmi2FreeFMUstate(f.c, &mut state), fmi2Status::OK);
        assert!(state.is_null());
        assert_eq!(fmi2FreeFMUstate(g.c, &mut restored), fmi2Status::OK);
    }
}

#[test]
fn garbage_and_damaged_serialized_states_are_refused() {
    let f = initialized();
    let mut state: fmi2FMUstate = null_mut();
    let mut bytes;
    unsafe {
        fmi2GetFMUstate(f.c, &mut state);
        let mut size = 0;
        fmi2SerializedFMUstateSize(f.c, state, &mut size);
        bytes = vec![0u8; size];
        fmi2SerializeFMUstate(f.c, state, bytes.as_mut_ptr().cast(), size);
        fmi2FreeFMUstate(f.c, &mut state);
    }
    let try_bytes = |b: &[u8]| -> fmi2Status {
        let mut s: fmi2FMUstate = null_mut();
        let st = unsafe { fmi2DeSerializeFMUstate(f.c, b.as_ptr().cast(), b.len(), &mut s) };
        if !s.is_null() {
            unsafe { fmi2FreeFMUstate(f.c, &mut s) };
        }
        st
    };
    assert_eq!(try_bytes(&bytes), fmi2Status::OK);
    assert_eq!(try_bytes(b"hello world, not a state"), fmi2Status::Error);
    assert!(f.log.contains("bad magic"));
    assert_eq!(try_bytes(&bytes[..bytes.len() / 2]), fmi2Status::Error);
    assert!(f.log.contains("truncated"), "{}", f.log.dump());
    let mut flipped = bytes.clone();
    let mid = flipped.len() - 20;
    flipped[mid] ^= 0x40;
    assert_eq!(try_bytes(&flipped), fmi2Status::Error);
    assert!(f.log.contains("checksum"), "{}", f.log.dump());
    let mut other = bytes.clone();
    other[12..21].copy_from_slice(b"wmr_other");
    assert_eq!(try_bytes(&other), fmi2Status::Error);
    assert!(
        f.log.contains("belongs to model \"wmr_other\""),
        "{}",
        f.log.dump()
    );
    assert_eq!(try_bytes(&[]), fmi2Status::Error);
    // A pointer that is not an FMU state of ours is refused, not used.
    let mut fake = [0u64; 8];
    unsafe {
        assert_eq!(
            fmi2SetFMUstate(f.c, fake.as_mut_ptr().cast()),
            fmi2Status::Error
        );
    }
    assert!(f.log.contains("not a live state"));
}

#[test]
fn debug_logging_categories_are_honoured() {
    let f = new();
    unsafe {
        assert_eq!(
            fmi2SetDebugLogging(f.c, 1, 1, [c"logNothing".as_ptr()].as_ptr()),
            fmi2Status::Error
        );
        assert!(f.log.contains("unknown log category \"logNothing\""));
        f.log.take();
        fmi2EnterInitializationMode(f.c);
        assert!(f.log.messages().is_empty(), "events are off by default");
        assert_eq!(
            fmi2SetDebugLogging(f.c, 1, 1, [c"logEvents".as_ptr()].as_ptr()),
            fmi2Status::OK
        );
        fmi2ExitInitializationMode(f.c);
        let m = f.log.take();
        assert!(
            m.iter()
                .any(|l| l.category == "logEvents" && l.instance == "plant"),
            "{m:?}"
        );
        assert_eq!(fmi2SetDebugLogging(f.c, 0, 0, null()), fmi2Status::OK);
        assert_eq!(f.step(3.0, 1.0), fmi2Status::Error);
        assert!(f.log.messages().is_empty(), "everything off");
    }
}

#[test]
fn status_functions_report_the_last_step() {
    let f = initialized();
    let mut v = 0.0;
    let mut st = fmi2Status::OK;
    unsafe {
        assert_eq!(
            fmi2GetStatus(f.c, FMI2_DO_STEP_STATUS, &mut st),
            fmi2Status::Discard
        );
        assert_eq!(
            fmi2GetRealStatus(f.c, FMI2_LAST_SUCCESSFUL_TIME, &mut v),
            fmi2Status::OK
        );
        let mut b = 1;
        assert_eq!(
            fmi2GetBooleanStatus(f.c, FMI2_TERMINATED, &mut b),
            fmi2Status::OK
        );
        assert_eq!(b, 0);
    }
}

/// fmi2GetRealOutputDerivatives gives first derivatives of the outputs
/// (x_M's is dx_M), refuses other orders and non-outputs;
/// fmi2SetRealInputDerivatives ramps the torques over the next step only
/// and refuses non-inputs, other orders, NaN and the wrong state; neither
/// belongs to Model Exchange.
#[test]
fn input_and_output_derivatives_follow_the_standard() {
    let f = initialized();
    f.set("tau_R", 4.0);
    assert_eq!(f.step(0.0, 1e-2), fmi2Status::OK);
    let der = |names: &[&str], order: i32| -> (fmi2Status, Vec<f64>) {
        let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
        let orders = vec![order; vrs.len()];
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: three arrays of vrs.len() elements on a live instance.
        let s = unsafe {
            fmi2GetRealOutputDerivatives(
                f.c,
                vrs.as_ptr(),
                vrs.len(),
                orders.as_ptr(),
                out.as_mut_ptr(),
            )
        };
        (s, out)
    };
    let set_rate = |names: &[&str], orders: &[i32], v: &[f64]| -> fmi2Status {
        let vrs: Vec<u32> = names.iter().map(|n| vr(n)).collect();
        // SAFETY: as above.
        unsafe {
            fmi2SetRealInputDerivatives(f.c, vrs.as_ptr(), vrs.len(), orders.as_ptr(), v.as_ptr())
        }
    };
    let (s, d) = der(&["x_M", "y_M", "theta"], 1);
    assert_eq!(s, fmi2Status::OK);
    assert_eq!(d, vec![f.get("dx_M"), f.get("dy_M"), f.get("dtheta")]);
    assert_eq!(der(&["x_M"], 2).0, fmi2Status::Error);
    assert!(f
        .log
        .contains("order 2 for x_M: maxOutputDerivativeOrder is 1"));
    assert_eq!(der(&["tau_R"], 1).0, fmi2Status::Error);
    assert!(f.log.contains("not a Real output with a derivative"));
    assert_eq!(set_rate(&["x_M"], &[1], &[1.0]), fmi2Status::Error);
    assert!(f.log.contains("not an interpolated Real input"));
    assert_eq!(set_rate(&["tau_R"], &[2], &[1.0]), fmi2Status::Error);
    assert_eq!(set_rate(&["tau_R"], &[1], &[f64::NAN]), fmi2Status::Error);
    assert!(f.log.contains("derivative NaN of tau_R is not finite"));
    // A ramp over one step, then held again: a twin held all along
    // differs after the ramp's step, and the next step (held in both) adds
    // the same wheel-speed increment to both (the ramp's rate was reset).
    let twin = initialized();
    twin.set("tau_R", 4.0);
    assert_eq!(twin.step(0.0, 1e-2), fmi2Status::OK);
    assert_eq!(set_rate(&["tau_R"], &[1], &[100.0]), fmi2Status::OK);
    assert_eq!(f.step(1e-2, 1e-2), fmi2Status::OK);
    assert_eq!(twin.step(1e-2, 1e-2), fmi2Status::OK);
    assert_ne!(outputs(&f), outputs(&twin), "the ramp changed the step");
    let before = (outputs(&f), outputs(&twin));
    assert_eq!(f.step(2e-2, 1e-2), fmi2Status::OK);
    assert_eq!(twin.step(2e-2, 1e-2), fmi2Status::OK);
    let inc = |a: &[f64], b: &[f64]| b[6] - a[6];
    assert!((inc(&before.0, &outputs(&f)) - inc(&before.1, &outputs(&twin))).abs() < 1e-6);
    // Model Exchange has neither.
    let me = Fmu::new_model_exchange(fmu_testkit::fmi2_api!(), "plant-me");
    me.initialize();
    let (vrs, orders, mut out) = ([vr("x_M")], [1], [0.0]);
    // SAFETY: one-element arrays on a live instance.
    unsafe {
        assert_eq!(
            fmi2GetRealOutputDerivatives(me.c, vrs.as_ptr(), 1, orders.as_ptr(), out.as_mut_ptr()),
            fmi2Status::Error
        );
    }
    assert!(
        me.log
            .contains("fmi2GetRealOutputDerivatives: illegal call in state eventMode"),
        "{}",
        me.log.dump()
    );
}

#[test]
fn instances_on_many_threads_are_independent_and_deterministic() {
    let run = |tau: f64| -> Vec<f64> {
        let f = initialized();
        f.try_set("tau_R", tau);
        for k in 0..2000 {
            assert_eq!(f.step(k as f64 * 1e-3, 1e-3), fmi2Status::OK);
        }
        outputs(&f)
    };
    let serial: Vec<Vec<f64>> = (0..8).map(|i| run(i as f64 * 0.25)).collect();
    let threads: Vec<_> = (0..8)
        .map(|i| std::thread::spawn(move || run(i as f64 * 0.25)))
        .collect();
    let parallel: Vec<Vec<f64>> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    assert_eq!(serial, parallel);
    assert_ne!(serial[0], serial[1]);
}

#[test]
fn sensor_noise_is_seeded_per_step_and_leaves_p_true() {
    let run = |noise: f64, seed: i32| -> Vec<(f64, f64, f64)> {
        let f = new();
        f.try_set("noise_pos", noise);
        f.try_set("noise_rate", noise);
        f.try_set_int("noise_seed", seed);
        f.try_set("tau_R", 1.0);
        unsafe {
            fmi2EnterInitializationMode(f.c);
            fmi2ExitInitializationMode(f.c);
        }
        (0..50)
            .map(|k| {
                assert_eq!(f.step(k as f64 * 1e-3, 1e-3), fmi2Status::OK);
                (f.get("x_M"), f.get("x_P"), f.get("dphi_R"))
            })
            .collect()
    };
    let clean = run(0.0, 1);
    let noisy = run(0.01, 1);
    assert_eq!(noisy, run(0.01, 1), "same seed, same noise");
    assert_ne!(noisy, run(0.01, 2), "another seed, other noise");
    let dx: Vec<f64> = clean.iter().zip(&noisy).map(|(a, b)| b.0 - a.0).collect();
    assert!(
        dx.iter().all(|d| d.abs() < 0.05) && dx.iter().any(|d| d.abs() > 1e-3),
        "{dx:?}"
    );
    assert!(
        clean.iter().zip(&noisy).all(|(a, b)| a.1 == b.1),
        "x_P is the true point"
    );
}

/// Regression: a huge communication step (no stopTime set) used to mean
/// 1e300 / 1e-4 substeps, i.e. an FMU that never returns.
#[test]
fn huge_steps_are_refused_instead_of_running_forever() {
    let f = new();
    unsafe {
        fmi2EnterInitializationMode(f.c);
        fmi2ExitInitializationMode(f.c);
    }
    assert_eq!(f.step(0.0, 1e300), fmi2Status::Error);
    assert!(f.log.contains("RK4 substeps"), "{}", f.log.dump());
}

/// Regression (found by the fuzzer): a stray FMU state pointer that was not
/// 16-byte aligned was dereferenced as a state, undefined behaviour that
/// debug builds trap. Instance pointers are now checked for alignment before
/// their tag is read, and state pointers are only compared with the
/// instance's own list, never read. The pointers here are misaligned for
/// certain: one byte into a 16-byte aligned buffer.
#[test]
fn misaligned_stray_state_and_instance_pointers_are_refused() {
    #[repr(C, align(16))]
    struct Aligned([u8; 256]);
    let f = initialized();
    let mut junk = Aligned([0; 256]);
    let stray: *mut std::ffi::c_void = unsafe { junk.0.as_mut_ptr().add(1) }.cast();
    assert_ne!(stray as usize % 8, 0, "the stray pointer is misaligned");
    unsafe {
        assert_eq!(fmi2SetFMUstate(f.c, stray), fmi2Status::Error);
        assert_eq!(fmi2DoStep(stray, 0.0, 1e-3, 0), fmi2Status::Error);
        let mut size = 0;
        assert_eq!(
            fmi2SerializedFMUstateSize(f.c, stray, &mut size),
            fmi2Status::Error
        );
    }
    assert!(f.log.contains("not a live state"));
}

// ---- Model Exchange (docs/model.md §12) ----

fn model_exchange() -> Fmu {
    TestInstance::new_model_exchange(fmu_testkit::fmi2_api!(), "plant-me")
}

fn me_states(f: &Fmu) -> [f64; 5] {
    let mut x = [0.0; 5];
    unsafe {
        assert_eq!(
            fmi2GetContinuousStates(f.c, x.as_mut_ptr(), 5),
            fmi2Status::OK
        );
    }
    x
}

fn me_derivatives(f: &Fmu) -> [f64; 5] {
    let mut dx = [0.0; 5];
    unsafe {
        assert_eq!(
            fmi2GetDerivatives(f.c, dx.as_mut_ptr(), 5),
            fmi2Status::OK,
            "{}",
            f.log.dump()
        );
    }
    dx
}

fn paper_plant() -> wmr_model::plant::Plant {
    use wmr_model::plant::{InitialCondition, Plant};
    Plant::new(
        Default::default(),
        Default::default(),
        Default::default(),
        InitialCondition::default(),
    )
}

#[test]
fn model_exchange_life_cycle_with_the_slip_onset_as_a_time_event() {
    use wmr_model::nalgebra::{SVector, Vector2};
    use wmr_model::plant::Input;
    let f = model_exchange();
    let plant = paper_plant();
    unsafe {
        assert_eq!(
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0),
            fmi2Status::OK
        );
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Status::OK);
        // States are calculated from the parameters and readable now.
        assert_eq!(me_states(&f), <[f64; 5]>::from(plant.initial_state()));
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2Status::OK);
        // Event mode: the first discrete update announces the onset.
        let mut info = fmi2EventInfo::default();
        assert_eq!(fmi2NewDiscreteStates(f.c, &mut info), fmi2Status::OK);
        assert_eq!(info.new_discrete_states_needed, FMI2_FALSE);
        assert_eq!(info.terminate_simulation, FMI2_FALSE);
        assert_eq!(
            (info.next_event_time_defined, info.next_event_time),
            (FMI2_TRUE, 2.0)
        );
        // States are set only in continuous-time mode.
        let x = me_states(&f);
        assert_eq!(
            fmi2SetContinuousStates(f.c, x.as_ptr(), 5),
            fmi2Status::Error
        );
        assert!(f.log.contains(
            "fmi2SetContinuousStates: illegal call in state eventMode (a Model Exchange instance)"
        ));
        assert_eq!(fmi2EnterContinuousTimeMode(f.c), fmi2Status::OK);
        // The derivatives are docs/model.md §2–3 at the importer's t, x, u.
        f.set("tau_R", 1.5);
        f.set("tau_L", -0.5);
        let x1 = [0.1, -0.2, 0.3, 4.0, 5.0];
        assert_eq!(fmi2SetTime(f.c, 0.75), fmi2Status::OK);
        assert_eq!(fmi2SetContinuousStates(f.c, x1.as_ptr(), 5), fmi2Status::OK);
        let u = Input {
            tau: Vector2::new(1.5, -0.5),
            ..Default::default()
        };
        let expect = plant.derivative(0.75, &SVector::from(x1), &u, false);
        assert_eq!(me_derivatives(&f), <[f64; 5]>::from(expect));
        assert_eq!(me_states(&f), x1);
        assert_eq!(f.get("der(dphi_R)"), expect[3]);
        assert_eq!(f.get("dx_M"), expect[0]);
        let mut nominal = [0.0; 5];
        assert_eq!(
            fmi2GetNominalsOfContinuousStates(f.c, nominal.as_mut_ptr(), 5),
            fmi2Status::OK
        );
        assert_eq!(nominal, [1.0, 1.0, 1.0, 10.0, 10.0]);
        let (mut enter, mut term) = (7, 7);
        assert_eq!(
            fmi2CompletedIntegratorStep(f.c, FMI2_TRUE, &mut enter, &mut term),
            fmi2Status::OK
        );
        assert_eq!((enter, term), (FMI2_FALSE, FMI2_FALSE));
        assert_eq!(fmi2GetEventIndicators(f.c, null_mut(), 0), fmi2Status::OK);
        // At the onset: slip off until the event, on after it.
        assert_eq!(fmi2SetTime(f.c, 2.0), fmi2Status::OK);
        assert_eq!(f.get("slip_lat"), 0.0);
        assert_eq!(fmi2EnterEventMode(f.c), fmi2Status::OK);
        assert_eq!(fmi2NewDiscreteStates(f.c, &mut info), fmi2Status::OK);
        assert_eq!(info.next_event_time_defined, FMI2_FALSE);
        assert_eq!(info.values_of_continuous_states_changed, FMI2_FALSE);
        assert_eq!(f.get("slip_lat"), 0.5);
        assert_eq!(fmi2EnterContinuousTimeMode(f.c), fmi2Status::OK);
        let on = plant.derivative(2.0, &SVector::from(x1), &u, true);
        assert_eq!(me_derivatives(&f), <[f64; 5]>::from(on));
        // A Co-Simulation function on a Model Exchange instance.
        assert_eq!(fmi2DoStep(f.c, 2.0, 0.001, FMI2_TRUE), fmi2Status::Error);
        assert_eq!(fmi2Terminate(f.c), fmi2Status::OK);
        assert_eq!(fmi2SetTime(f.c, 3.0), fmi2Status::Error);
    }
}

#[test]
fn model_exchange_arguments_are_checked_and_nothing_changes() {
    let f = model_exchange();
    f.initialize();
    unsafe {
        let mut info = fmi2EventInfo::default();
        assert_eq!(fmi2NewDiscreteStates(f.c, null_mut()), fmi2Status::Error);
        assert!(f.log.contains("fmi2EventInfo pointer is NULL"));
        assert_eq!(fmi2NewDiscreteStates(f.c, &mut info), fmi2Status::OK);
        assert_eq!(fmi2EnterContinuousTimeMode(f.c), fmi2Status::OK);
        let x = me_states(&f);
        let mut four = [0.0; 4];
        assert_eq!(
            fmi2GetDerivatives(f.c, four.as_mut_ptr(), 4),
            fmi2Status::Error
        );
        assert!(
            f.log.contains("nx is 4; the model declares 5"),
            "{}",
            f.log.dump()
        );
        assert_eq!(
            fmi2GetContinuousStates(f.c, null_mut(), 5),
            fmi2Status::Error
        );
        assert_eq!(fmi2SetContinuousStates(f.c, null(), 5), fmi2Status::Error);
        let mut bad = x;
        bad[2] = f64::NAN;
        assert_eq!(
            fmi2SetContinuousStates(f.c, bad.as_ptr(), 5),
            fmi2Status::Error
        );
        assert!(
            f.log.contains("x[2] (theta) = NaN is not finite"),
            "{}",
            f.log.dump()
        );
        assert_eq!(me_states(&f), x);
        assert_eq!(fmi2SetTime(f.c, f64::INFINITY), fmi2Status::Error);
        assert_eq!(
            fmi2GetEventIndicators(f.c, four.as_mut_ptr(), 1),
            fmi2Status::Error
        );
        assert!(f.log.contains("ni is 1; the model declares 0"));
        let (mut a, mut b) = (0, 0);
        assert_eq!(
            fmi2CompletedIntegratorStep(f.c, FMI2_TRUE, null_mut(), &mut b),
            fmi2Status::Error
        );
        assert_eq!(
            fmi2CompletedIntegratorStep(f.c, FMI2_TRUE, &mut a, &mut b),
            fmi2Status::OK
        );
    }
}

#[test]
fn model_exchange_functions_are_refused_on_a_co_simulation_instance() {
    let f = initialized();
    unsafe {
        let mut x = [0.0; 5];
        assert_eq!(
            fmi2GetContinuousStates(f.c, x.as_mut_ptr(), 5),
            fmi2Status::Error
        );
        assert!(
            f.log
                .contains("illegal call in state stepComplete (a Co-Simulation instance)"),
            "{}",
            f.log.dump()
        );
        assert_eq!(fmi2EnterEventMode(f.c), fmi2Status::Error);
        assert_eq!(fmi2SetTime(f.c, 1.0), fmi2Status::Error);
    }
}

#[test]
fn model_exchange_refuses_sensor_noise_and_foreign_interface_states() {
    let f = model_exchange();
    f.set("noise_pos", 0.01);
    unsafe {
        assert_eq!(
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0),
            fmi2Status::OK
        );
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Status::OK);
        assert_eq!(fmi2ExitInitializationMode(f.c), fmi2Status::Error);
        assert!(
            f.log.contains("exists only in Co-Simulation"),
            "{}",
            f.log.dump()
        );
    }
    // A state serialized by a Co-Simulation instance does not restore into
    // a Model Exchange one.
    let cs = initialized();
    let me = model_exchange();
    me.initialize();
    unsafe {
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(fmi2GetFMUstate(cs.c, &mut s), fmi2Status::OK);
        let mut size = 0;
        assert_eq!(
            fmi2SerializedFMUstateSize(cs.c, s, &mut size),
            fmi2Status::OK
        );
        let mut bytes = vec![0 as c_char; size];
        assert_eq!(
            fmi2SerializeFMUstate(cs.c, s, bytes.as_mut_ptr(), size),
            fmi2Status::OK
        );
        let mut t: fmi2FMUstate = null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(me.c, bytes.as_ptr(), size, &mut t),
            fmi2Status::Error
        );
        assert!(
            me.log
                .contains("serialized state is of a Co-Simulation instance"),
            "{}",
            me.log.dump()
        );
        assert_eq!(fmi2FreeFMUstate(cs.c, &mut s), fmi2Status::OK);
    }
}

/// Regression: the Model Exchange state machine was lenient where the
/// standard says error: fmi2EnterEventMode in Event Mode (Event Mode is
/// entered from Continuous-Time Mode, FMI 2.0 §3.2.3), and fmi2SetTime
/// back past the last completed integrator step (a solver may go back
/// within a rejected step, not behind an accepted one).
#[test]
fn model_exchange_refuses_event_mode_twice_and_time_going_back() {
    let fmu: TestInstance<PlantFmu> =
        TestInstance::new_model_exchange(fmu_testkit::fmi2_api!(), "plant");
    fmu.initialize();
    // SAFETY: the test's own live instance; out-pointers are locals.
    unsafe {
        assert_eq!((fmu.api.enter_event_mode)(fmu.c), fmi2Status::Error);
        assert!(
            fmu.log.contains("illegal call in state eventMode"),
            "{}",
            fmu.log.dump()
        );
        fmu.enter_continuous_time();
        assert_eq!((fmu.api.set_time)(fmu.c, 0.5), fmi2Status::OK);
        // Within the step: back to 0.2 is a rejected step's retry.
        assert_eq!((fmu.api.set_time)(fmu.c, 0.2), fmi2Status::OK);
        let (mut enter, mut term) = (0, 0);
        assert_eq!(
            (fmu.api.completed_integrator_step)(fmu.c, 1, &mut enter, &mut term),
            fmi2Status::OK
        );
        assert_eq!((fmu.api.set_time)(fmu.c, 0.1), fmi2Status::Error);
        assert!(fmu.log.contains("before t = 0.2"), "{}", fmu.log.dump());
        assert_eq!((fmu.api.set_time)(fmu.c, 0.3), fmi2Status::OK);
        assert_eq!((fmu.api.enter_event_mode)(fmu.c), fmi2Status::OK);
        assert_eq!((fmu.api.set_time)(fmu.c, 0.25), fmi2Status::Error);
    }
}

// ---- Directional derivatives (docs/model.md §14) ----

/// Both interfaces of both versions: every column against central
/// differences at random points, undeclared dependencies exactly zero,
/// bad calls refused (fmu_testkit::directional).
#[test]
fn directional_derivatives_are_exact_in_both_versions_and_interfaces() {
    use fmu_testkit::directional::{check_directional, Instance3};
    let mut me = model_exchange();
    me.initialize();
    me.enter_continuous_time();
    check_directional::<PlantFmu>(&mut me, true, false, 20, 3.0);
    let mut cs = initialized();
    assert_eq!(cs.step(0.0, 2.5), fmi2Status::OK, "{}", cs.log.dump());
    check_directional::<PlantFmu>(&mut cs, false, false, 20, 3.0);
    for me in [true, false] {
        let mut f3 = Instance3::initialized::<PlantFmu>(fmu_testkit::fmi3_api!(), me);
        check_directional::<PlantFmu>(&mut f3, me, true, 20, 3.0);
    }
}

/// In Initialization Mode the initial unknowns are not offered: refused
/// with the reason.
#[test]
fn directional_derivatives_wait_for_initialization_to_end() {
    let f = new();
    let mut out = [7.0];
    unsafe {
        assert_eq!(
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0),
            fmi2Status::OK
        );
        assert_eq!(fmi2EnterInitializationMode(f.c), fmi2Status::OK);
        assert_eq!(
            fmi2GetDirectionalDerivative(
                f.c,
                [vr("dx_M")].as_ptr(),
                1,
                [vr("ext_slip_R")].as_ptr(),
                1,
                [1.0].as_ptr(),
                out.as_mut_ptr()
            ),
            fmi2Status::Error
        );
    }
    assert_eq!(out, [7.0]);
    assert!(f.log.contains("after initialization"), "{}", f.log.dump());
}
