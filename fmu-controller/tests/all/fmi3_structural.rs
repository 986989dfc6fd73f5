//! FMI 3.0 structural parameters (docs/model.md §12): `n_hidden` and
//! `n_sigma` are set in Configuration Mode, size the arrays `W_hat`,
//! `V_hat` and their derivatives, and with them the Model Exchange state
//! vector; every misuse is an fmi3Error with a log line naming it.

use std::ffi::{c_void, CStr};
use std::sync::Mutex;

use fmi_export::ffi::*;
use fmi_export::FmuModel;
use wmr_controller::*;
use wmr_model::controller::Weights;

const OK: fmi3Status = fmi2Status::OK;
const ERROR: fmi3Status = fmi2Status::Error;

static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());
/// The tests share the log: one at a time.
static SERIAL: Mutex<()> = Mutex::new(());

unsafe extern "C" fn log(_: *mut c_void, _: fmi3Status, _: fmi3String, message: fmi3String) {
    // SAFETY: the FMU passes a NUL-terminated message.
    let m = unsafe { CStr::from_ptr(message) }
        .to_string_lossy()
        .into_owned();
    LOG.lock().unwrap().push(m);
}

/// The last logged message (and the log emptied).
fn last_message() -> String {
    LOG.lock()
        .unwrap()
        .drain(..)
        .next_back()
        .unwrap_or_default()
}

fn vr(name: &str) -> u32 {
    match name {
        "W_hat" => 3000,
        "der(W_hat)" => 3001,
        "V_hat" => 3002,
        "der(V_hat)" => 3003,
        _ => {
            ControllerFmu::table()
                .by_name(name)
                .unwrap()
                .value_reference
        }
    }
}

fn token() -> std::ffi::CString {
    std::ffi::CString::new(ControllerFmu::table().instantiation_token()).unwrap()
}

/// SAFETY (for callers): the instance must be live.
unsafe fn get_u64(c: fmi3Instance, name: &str) -> u64 {
    let (vrs, mut out) = ([vr(name)], [0u64]);
    // SAFETY: one value reference, one value.
    assert_eq!(
        unsafe { fmi3GetUInt64(c, vrs.as_ptr(), 1, out.as_mut_ptr(), 1) },
        OK
    );
    out[0]
}

/// SAFETY (for callers): the instance must be live.
unsafe fn set_u64(c: fmi3Instance, name: &str, v: u64) -> fmi3Status {
    let vrs = [vr(name)];
    // SAFETY: one value reference, one value.
    unsafe { fmi3SetUInt64(c, vrs.as_ptr(), 1, [v].as_ptr(), 1) }
}

/// SAFETY (for callers): the instance must be live.
unsafe fn count(c: fmi3Instance) -> usize {
    let mut n = 0;
    // SAFETY: `n` is writable.
    assert_eq!(unsafe { fmi3GetNumberOfContinuousStates(c, &mut n) }, OK);
    n
}

/// SAFETY (for callers): the instance must be live.
unsafe fn get_array(c: fmi3Instance, name: &str, n: usize) -> (fmi3Status, Vec<f64>) {
    let (vrs, mut out) = ([vr(name)], vec![0.0; n]);
    // SAFETY: `out` holds `n` values.
    let s = unsafe { fmi3GetFloat64(c, vrs.as_ptr(), 1, out.as_mut_ptr(), n) };
    (s, out)
}

#[test]
fn n_hidden_set_in_configuration_mode_sizes_the_arrays_and_the_state_vector() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let tok = token();
    // SAFETY: the FMU's own functions on its live instance, with arrays of
    // the lengths passed.
    unsafe {
        let c = fmi3InstantiateModelExchange(
            c"me".as_ptr(),
            tok.as_ptr(),
            std::ptr::null(),
            FMI3_FALSE,
            FMI3_TRUE,
            std::ptr::null_mut(),
            Some(log),
        );
        assert!(!c.is_null());
        // Regression: fmi3GetUInt64 ran the model in Instantiated, where the
        // standard allows no getter; the sizes are read in Configuration
        // Mode (or after it).
        let (nh, mut out) = ([vr("n_hidden")], [0u64]);
        assert_eq!(fmi3GetUInt64(c, nh.as_ptr(), 1, out.as_mut_ptr(), 1), ERROR);
        assert!(last_message().contains("illegal call in state instantiated"));
        assert_eq!(count(c), 72);

        // Outside Configuration Mode a structural parameter is refused...
        assert_eq!(set_u64(c, "n_hidden", 20), ERROR);
        assert!(last_message().contains("set it in Configuration Mode"));
        // A structural parameter is a UInt64, not an Int32.
        let nh = [vr("n_hidden")];
        assert_eq!(fmi3SetInt32(c, nh.as_ptr(), 1, [20].as_ptr(), 1), ERROR);
        assert!(last_message().contains("UInt64"));
        // ... and in Configuration Mode everything else is.
        assert_eq!(fmi3EnterConfigurationMode(c), OK);
        assert_eq!((get_u64(c, "n_hidden"), get_u64(c, "n_sigma")), (10, 11));
        let k1 = [vr("K1")];
        assert_eq!(fmi3SetFloat64(c, k1.as_ptr(), 1, [1.0].as_ptr(), 1), ERROR);
        assert!(last_message().contains("illegal call in state configurationMode"));
        // Out of range, and absurd.
        assert_eq!(set_u64(c, "n_hidden", 0), ERROR);
        assert_eq!(set_u64(c, "n_hidden", u64::MAX), ERROR);
        assert!(last_message().contains("out of range"));
        assert_eq!(get_u64(c, "n_hidden"), 10);

        // n_sigma follows n_hidden; set inconsistently, leaving is refused.
        assert_eq!(set_u64(c, "n_hidden", 20), OK);
        assert_eq!(get_u64(c, "n_sigma"), 21);
        assert_eq!(set_u64(c, "n_sigma", 5), OK);
        assert_eq!(fmi3ExitConfigurationMode(c), ERROR);
        assert!(last_message().contains("n_sigma = 5 but n_hidden = 20"));
        assert_eq!(set_u64(c, "n_sigma", 21), OK);
        assert_eq!(fmi3ExitConfigurationMode(c), OK);
        assert_eq!(fmi3ExitConfigurationMode(c), ERROR);
        assert!(last_message().contains("illegal call in state instantiated"));
        let nx = 21 * 2 + 5 * 20;
        assert_eq!(count(c), nx);

        // Initialization draws the 20-unit network; the arrays hold it.
        assert_eq!(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi3ExitInitializationMode(c), OK);
        let w0 = Weights::init(20, 0.0, 1.0, 1);
        let (s, w) = get_array(c, "W_hat", 42);
        assert_eq!(s, OK);
        let row_major = |m: &wmr_model::nalgebra::DMatrix<f64>| -> Vec<f64> {
            (0..m.nrows())
                .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
                .collect()
        };
        assert_eq!(w, row_major(&w0.w));
        let (s, v) = get_array(c, "V_hat", 100);
        assert_eq!(s, OK);
        assert_eq!(v, row_major(&w0.v));
        // An array with a scalar and time: the values in order; with an
        // unknown value reference nothing is written.
        let vrs = [vr("K1"), vr("W_hat"), 9_999];
        let mut out = vec![f64::NAN; 44];
        assert_eq!(fmi3GetFloat64(c, vrs.as_ptr(), 3, out.as_mut_ptr(), 44), OK);
        assert_eq!((out[0], &out[1..43], out[43]), (6.0, &w[..], 0.0));
        let vrs = [vr("W_hat"), 123_456];
        let mut out = vec![-1.0; 43];
        assert_eq!(
            fmi3GetFloat64(c, vrs.as_ptr(), 2, out.as_mut_ptr(), 43),
            ERROR
        );
        assert!(last_message().contains("unknown value reference 123456"));
        assert!(out.iter().all(|&x| x == -1.0));
        // The old size is a wrong count.
        assert_eq!(get_array(c, "W_hat", 22).0, ERROR);
        assert!(last_message().contains("hold 42 values"));
        // A state array is not set through fmi3SetFloat64.
        let wv = [vr("W_hat")];
        assert_eq!(
            fmi3SetFloat64(c, wv.as_ptr(), 1, w.as_ptr(), w.len()),
            ERROR
        );
        assert!(last_message().contains("fmi3SetContinuousStates"));

        // The state vector is W_hat then V_hat, row by row; the
        // derivative vector der(W_hat) then der(V_hat).
        let mut x = vec![0.0; nx];
        assert_eq!(fmi3GetContinuousStates(c, x.as_mut_ptr(), nx), OK);
        assert_eq!(x, [w.clone(), v.clone()].concat());
        assert_eq!(fmi3GetContinuousStates(c, x.as_mut_ptr(), 72), ERROR);
        let mut dx = vec![0.0; nx];
        assert_eq!(
            fmi3GetContinuousStateDerivatives(c, dx.as_mut_ptr(), nx),
            OK
        );
        let (_, dw) = get_array(c, "der(W_hat)", 42);
        let (_, dv) = get_array(c, "der(V_hat)", 100);
        assert_eq!(dx, [dw, dv].concat());
        assert!(dx.iter().all(|d| d.is_finite()) && dx.iter().any(|&d| d != 0.0));
        let mut nominals = vec![0.0; nx];
        assert_eq!(
            fmi3GetNominalsOfContinuousStates(c, nominals.as_mut_ptr(), nx),
            OK
        );
        assert!(nominals.iter().all(|&n| n == 1.0));

        // Continuous time: the new states are taken, a NaN refused.
        let mut updates = [FMI3_FALSE; 5];
        let mut next = 0.0;
        let [a, b, d, e, f] = &mut updates;
        assert_eq!(fmi3UpdateDiscreteStates(c, a, b, d, e, f, &mut next), OK);
        assert_eq!(fmi3EnterContinuousTimeMode(c), OK);
        let x1: Vec<f64> = x.iter().map(|v| v * 0.5).collect();
        assert_eq!(fmi3SetContinuousStates(c, x1.as_ptr(), nx), OK);
        let mut back = vec![0.0; nx];
        assert_eq!(fmi3GetContinuousStates(c, back.as_mut_ptr(), nx), OK);
        assert_eq!(back, x1);
        let mut bad = x1.clone();
        bad[nx - 1] = f64::NAN;
        assert_eq!(fmi3SetContinuousStates(c, bad.as_ptr(), nx), ERROR);
        assert!(last_message().contains("V_hat[5,20]"));

        // Variable dependencies follow the current size: each of the 42
        // elements of der(W_hat) lists the same knowns.
        // They may depend on every known: the inputs, the two state
        // arrays (as wholes) and time.
        let knowns = ControllerFmu::table()
            .vars
            .iter()
            .filter(|v| v.causality == fmi_export::model_description::Causality::Input)
            .count()
            + 3;
        let mut n = 0;
        assert_eq!(
            fmi3GetNumberOfVariableDependencies(c, vr("der(W_hat)"), &mut n),
            OK
        );
        assert_eq!(n, 42 * knowns);

        // A state of this 20-unit network is refused by an FMI 2.0 Model
        // Exchange instance, whose description declares 72 states.
        let mut state = std::ptr::null_mut();
        assert_eq!(fmi3GetFMUState(c, &mut state), OK);
        let mut size = 0;
        assert_eq!(fmi3SerializedFMUStateSize(c, state, &mut size), OK);
        let mut bytes = vec![0u8; size];
        assert_eq!(
            fmi3SerializeFMUState(c, state, bytes.as_mut_ptr(), size),
            OK
        );
        assert_eq!(fmi3FreeFMUState(c, &mut state), OK);
        fmi3FreeInstance(c);
        let capture = fmu_testkit::LogCapture::default();
        let functions = capture.callbacks();
        let guid = std::ffi::CString::new(ControllerFmu::table().guid()).unwrap();
        let c2 = fmi2Instantiate(
            c"me2".as_ptr(),
            FMI2_MODEL_EXCHANGE,
            guid.as_ptr(),
            std::ptr::null(),
            &functions,
            0,
            0,
        );
        assert!(!c2.is_null());
        // Deserialization runs the setters' checks: refused there already.
        let mut s2 = std::ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(c2, bytes.as_ptr().cast(), size, &mut s2),
            ERROR
        );
        assert!(s2.is_null());
        assert!(
            capture.contains("n_hidden = 20 refused"),
            "{}",
            capture.dump()
        );
        // The instance keeps its declared 72 states.
        let mut nominals2 = vec![0.0; 72];
        assert_eq!(
            fmi2GetNominalsOfContinuousStates(c2, nominals2.as_mut_ptr(), 72),
            OK
        );
        fmi2FreeInstance(c2);
    }
}

#[test]
fn fmi2_knows_neither_n_sigma_nor_the_arrays_and_fmi3_not_the_elements() {
    let _one = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let tok = token();
    let guid = std::ffi::CString::new(ControllerFmu::table().guid()).unwrap();
    // SAFETY: as above.
    unsafe {
        let c3 = fmi3InstantiateCoSimulation(
            c"cs".as_ptr(),
            tok.as_ptr(),
            std::ptr::null(),
            FMI3_FALSE,
            FMI3_TRUE,
            FMI3_FALSE,
            FMI3_FALSE,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            Some(log),
            None,
        );
        assert!(!c3.is_null());
        assert_eq!(fmi3EnterInitializationMode(c3, 0, 0.0, 0.0, 0, 0.0), OK);
        // FMI 2.0's scalar element W_hat[1,1] (vr 1000) is no FMI 3.0 variable.
        let mut one = [0.0];
        assert_eq!(
            fmi3GetFloat64(c3, [1000].as_ptr(), 1, one.as_mut_ptr(), 1),
            ERROR
        );
        assert!(last_message().contains("unknown value reference 1000"));
        fmi3FreeInstance(c3);

        let capture = fmu_testkit::LogCapture::default();
        let functions = capture.callbacks();
        let c2 = fmi2Instantiate(
            c"cs2".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            &functions,
            0,
            0,
        );
        assert!(!c2.is_null());
        let mut n = [0];
        let ns = [vr("n_sigma")];
        assert_eq!(fmi2GetInteger(c2, ns.as_ptr(), 1, n.as_mut_ptr()), ERROR);
        assert_eq!(
            fmi2GetInteger(c2, [3000].as_ptr(), 1, n.as_mut_ptr()),
            ERROR
        );
        fmi2FreeInstance(c2);
    }
}
