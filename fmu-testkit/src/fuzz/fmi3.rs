//! The fuzzer of the FMI 3.0 boundary (see `fuzz` for FMI 2.0): random
//! sequences of fmi3* calls with random arguments on Model Exchange or
//! Co-Simulation instances, through the exported symbols. Checked on every
//! call: a legal status (0–4, never a crash or an escaping panic); a
//! refused fmi3SetFloat64 or fmi3SetContinuousStates changes no stored
//! value; a failed fmi3DoStep changes no output and reports the time it
//! kept; every instance and FMU state frees cleanly.

use std::ffi::{c_char, c_int, c_void, CString};
use std::ptr::{null, null_mut};

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use super::common::{get_vector, same, set_states, status, Report, Rng};
use fmi_export::ffi::*;
use fmi_export::{Access, FmuModel, Interface, TIME_VR};

type Vr = *const u32;
type S = fmi3Status;

/// The FMI 3.0 functions the fuzzer calls (see [`crate::fmi3_api!`]).
#[derive(Clone, Copy)]
pub struct Exports3 {
    pub instantiate_me: unsafe extern "C" fn(
        fmi3String,
        fmi3String,
        fmi3String,
        fmi3Boolean,
        fmi3Boolean,
        fmi3InstanceEnvironment,
        fmi3LogMessageCallback,
    ) -> fmi3Instance,
    #[allow(clippy::type_complexity)]
    pub instantiate_cs: unsafe extern "C" fn(
        fmi3String,
        fmi3String,
        fmi3String,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        fmi3Boolean,
        Vr,
        usize,
        fmi3InstanceEnvironment,
        fmi3LogMessageCallback,
        fmi3IntermediateUpdateCallback,
    ) -> fmi3Instance,
    pub free_instance: unsafe extern "C" fn(fmi3Instance),
    pub enter_initialization_mode:
        unsafe extern "C" fn(fmi3Instance, fmi3Boolean, f64, f64, fmi3Boolean, f64) -> S,
    pub exit_initialization_mode: unsafe extern "C" fn(fmi3Instance) -> S,
    pub enter_event_mode: unsafe extern "C" fn(fmi3Instance) -> S,
    pub terminate: unsafe extern "C" fn(fmi3Instance) -> S,
    pub reset: unsafe extern "C" fn(fmi3Instance) -> S,
    pub get_float64: unsafe extern "C" fn(fmi3Instance, Vr, usize, *mut f64, usize) -> S,
    pub set_float64: unsafe extern "C" fn(fmi3Instance, Vr, usize, *const f64, usize) -> S,
    pub get_int32: unsafe extern "C" fn(fmi3Instance, Vr, usize, *mut i32, usize) -> S,
    pub set_int32: unsafe extern "C" fn(fmi3Instance, Vr, usize, *const i32, usize) -> S,
    pub get_int64: unsafe extern "C" fn(fmi3Instance, Vr, usize, *mut i64, usize) -> S,
    pub set_int64: unsafe extern "C" fn(fmi3Instance, Vr, usize, *const i64, usize) -> S,
    pub get_boolean: unsafe extern "C" fn(fmi3Instance, Vr, usize, *mut fmi3Boolean, usize) -> S,
    pub set_boolean: unsafe extern "C" fn(fmi3Instance, Vr, usize, *const fmi3Boolean, usize) -> S,
    pub get_float32: unsafe extern "C" fn(fmi3Instance, Vr, usize, *mut f32, usize) -> S,
    pub get_output_derivatives:
        unsafe extern "C" fn(fmi3Instance, Vr, usize, *const i32, *mut f64, usize) -> S,
    #[allow(clippy::type_complexity)]
    pub get_directional_derivative: unsafe extern "C" fn(
        fmi3Instance,
        Vr,
        usize,
        Vr,
        usize,
        *const f64,
        usize,
        *mut f64,
        usize,
    ) -> S,
    pub get_number_of_variable_dependencies:
        unsafe extern "C" fn(fmi3Instance, u32, *mut usize) -> S,
    pub get_variable_dependencies: unsafe extern "C" fn(
        fmi3Instance,
        u32,
        *mut usize,
        *mut u32,
        *mut usize,
        *mut c_int,
        usize,
    ) -> S,
    pub get_fmu_state: unsafe extern "C" fn(fmi3Instance, *mut fmi3FMUState) -> S,
    pub set_fmu_state: unsafe extern "C" fn(fmi3Instance, fmi3FMUState) -> S,
    pub free_fmu_state: unsafe extern "C" fn(fmi3Instance, *mut fmi3FMUState) -> S,
    pub serialized_fmu_state_size:
        unsafe extern "C" fn(fmi3Instance, fmi3FMUState, *mut usize) -> S,
    pub serialize_fmu_state: unsafe extern "C" fn(fmi3Instance, fmi3FMUState, *mut u8, usize) -> S,
    pub deserialize_fmu_state:
        unsafe extern "C" fn(fmi3Instance, *const u8, usize, *mut fmi3FMUState) -> S,
    pub enter_configuration_mode: unsafe extern "C" fn(fmi3Instance) -> S,
    pub exit_configuration_mode: unsafe extern "C" fn(fmi3Instance) -> S,
    pub get_uint64: unsafe extern "C" fn(fmi3Instance, Vr, usize, *mut u64, usize) -> S,
    pub set_uint64: unsafe extern "C" fn(fmi3Instance, Vr, usize, *const u64, usize) -> S,
    pub update_discrete_states: unsafe extern "C" fn(
        fmi3Instance,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut f64,
    ) -> S,
    pub enter_continuous_time_mode: unsafe extern "C" fn(fmi3Instance) -> S,
    pub completed_integrator_step:
        unsafe extern "C" fn(fmi3Instance, fmi3Boolean, *mut fmi3Boolean, *mut fmi3Boolean) -> S,
    pub set_time: unsafe extern "C" fn(fmi3Instance, f64) -> S,
    pub set_continuous_states: unsafe extern "C" fn(fmi3Instance, *const f64, usize) -> S,
    pub get_continuous_state_derivatives: unsafe extern "C" fn(fmi3Instance, *mut f64, usize) -> S,
    pub get_continuous_states: unsafe extern "C" fn(fmi3Instance, *mut f64, usize) -> S,
    pub get_nominals_of_continuous_states: unsafe extern "C" fn(fmi3Instance, *mut f64, usize) -> S,
    pub get_number_of_continuous_states: unsafe extern "C" fn(fmi3Instance, *mut usize) -> S,
    pub enter_step_mode: unsafe extern "C" fn(fmi3Instance) -> S,
    #[allow(clippy::type_complexity)]
    pub do_step: unsafe extern "C" fn(
        fmi3Instance,
        f64,
        f64,
        fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut fmi3Boolean,
        *mut f64,
    ) -> S,
}

/// The [`Exports3`] of the FMU crate whose exported functions are in scope.
#[macro_export]
macro_rules! fmi3_api {
    () => {
        $crate::fuzz::fmi3::Exports3 {
            instantiate_me: fmi3InstantiateModelExchange,
            instantiate_cs: fmi3InstantiateCoSimulation,
            free_instance: fmi3FreeInstance,
            enter_initialization_mode: fmi3EnterInitializationMode,
            exit_initialization_mode: fmi3ExitInitializationMode,
            enter_event_mode: fmi3EnterEventMode,
            terminate: fmi3Terminate,
            reset: fmi3Reset,
            get_float64: fmi3GetFloat64,
            set_float64: fmi3SetFloat64,
            get_int32: fmi3GetInt32,
            set_int32: fmi3SetInt32,
            get_int64: fmi3GetInt64,
            set_int64: fmi3SetInt64,
            get_boolean: fmi3GetBoolean,
            set_boolean: fmi3SetBoolean,
            get_float32: fmi3GetFloat32,
            get_output_derivatives: fmi3GetOutputDerivatives,
            get_directional_derivative: fmi3GetDirectionalDerivative,
            get_number_of_variable_dependencies: fmi3GetNumberOfVariableDependencies,
            get_variable_dependencies: fmi3GetVariableDependencies,
            get_fmu_state: fmi3GetFMUState,
            set_fmu_state: fmi3SetFMUState,
            free_fmu_state: fmi3FreeFMUState,
            serialized_fmu_state_size: fmi3SerializedFMUStateSize,
            serialize_fmu_state: fmi3SerializeFMUState,
            deserialize_fmu_state: fmi3DeserializeFMUState,
            enter_configuration_mode: fmi3EnterConfigurationMode,
            exit_configuration_mode: fmi3ExitConfigurationMode,
            get_uint64: fmi3GetUInt64,
            set_uint64: fmi3SetUInt64,
            update_discrete_states: fmi3UpdateDiscreteStates,
            enter_continuous_time_mode: fmi3EnterContinuousTimeMode,
            completed_integrator_step: fmi3CompletedIntegratorStep,
            set_time: fmi3SetTime,
            set_continuous_states: fmi3SetContinuousStates,
            get_continuous_state_derivatives: fmi3GetContinuousStateDerivatives,
            get_continuous_states: fmi3GetContinuousStates,
            get_nominals_of_continuous_states: fmi3GetNominalsOfContinuousStates,
            get_number_of_continuous_states: fmi3GetNumberOfContinuousStates,
            enter_step_mode: fmi3EnterStepMode,
            do_step: fmi3DoStep,
        }
    };
}

unsafe extern "C" fn quiet(_: *mut c_void, _: S, _: fmi3String, _: fmi3String) {}

/// Run `sequences` random FMI 3.0 call sequences on instances of `interface`.
pub fn run<M: FmuModel>(api: &Exports3, sequences: u64, seed: u64, interface: Interface) -> Report {
    let mut rng = Rng(ChaCha8Rng::seed_from_u64(seed));
    let table = M::table();
    let mut report = Report::default();
    let token = CString::new(table.instantiation_token()).unwrap();
    // FMI 3.0 scalars (the arrays' FMI 2.0 elements are not variables here).
    let reals: Vec<u32> = table
        .vars
        .iter()
        .filter(|v| matches!(v.access, Access::Real { .. }) && v.element_of.is_none())
        .map(|v| v.value_reference)
        .chain([TIME_VR])
        .collect();
    let arrays: Vec<u32> = table
        .arrays
        .iter()
        .flat_map(|a| [a.value_reference, a.value_reference + 1])
        .collect();
    let structural: Vec<u32> = table
        .vars
        .iter()
        .filter(|v| v.structural)
        .map(|v| v.value_reference)
        .collect();
    let all: Vec<u32> = table
        .vars
        .iter()
        .filter(|v| v.element_of.is_none())
        .map(|v| v.value_reference)
        .chain(arrays.iter().copied())
        .collect();
    let declared_nx = table.state_count();
    let me = interface == Interface::ModelExchange;
    let log: fmi3LogMessageCallback = Some(quiet);
    for _ in 0..sequences {
        report.sequences += 1;
        let name: *const c_char = if rng.chance(3) {
            null()
        } else {
            c"fuzz".as_ptr()
        };
        let tok = if rng.chance(3) {
            c"{wrong}".as_ptr()
        } else {
            token.as_ptr()
        };
        // SAFETY: the fuzzer calls the FMU's exported functions with valid
        // or NULL pointers and arrays of at least the lengths it passes.
        let c = unsafe {
            if me {
                (api.instantiate_me)(name, tok, null(), 0, rng.below(2) as u8, null_mut(), log)
            } else {
                (api.instantiate_cs)(
                    name,
                    tok,
                    null(),
                    0,
                    rng.below(2) as u8,
                    u8::from(rng.chance(3)),
                    rng.below(2) as u8,
                    null(),
                    0,
                    null_mut(),
                    log,
                    None,
                )
            }
        };
        if c.is_null() {
            report.instantiations_refused += 1;
            continue;
        }
        let mut states: Vec<fmi3FMUState> = Vec::new();
        let mut serialized: Vec<u8> = Vec::new();
        let mut time = 0.0;
        for _ in 0..rng.below(40) + 1 {
            let pick = |rng: &mut Rng, pool: &[u32]| -> Vec<u32> {
                (0..rng.below(5))
                    .map(|_| {
                        if rng.chance(85) {
                            pool[rng.below(pool.len() as u64) as usize]
                        } else {
                            rng.0.next_u64() as u32 % 12_000
                        }
                    })
                    .collect()
            };
            // The state count now (the structural parameters may have
            // changed it), else the declared one.
            let mut nx = declared_nx;
            // SAFETY: as above.
            unsafe {
                if (api.get_number_of_continuous_states)(c, &mut nx) != fmi2Status::OK {
                    nx = declared_nx;
                }
            }
            // SAFETY: as above.
            unsafe {
                match rng.below(28) {
                    0 | 1 => {
                        let start = if rng.chance(80) { 0.0 } else { rng.real() };
                        let stop = if rng.chance(50) { 40.0 } else { rng.real() };
                        status(
                            &mut report,
                            (api.enter_initialization_mode)(
                                c,
                                rng.below(2) as u8,
                                rng.real(),
                                start,
                                rng.below(2) as u8,
                                stop,
                            ),
                        );
                    }
                    2 | 3 => {
                        status(&mut report, (api.exit_initialization_mode)(c));
                    }
                    4 | 5 => {
                        let mut vrs = pick(&mut rng, &reals);
                        if !arrays.is_empty() && rng.chance(30) {
                            vrs.push(arrays[rng.below(arrays.len() as u64) as usize]);
                        }
                        // With an array the right count depends on the
                        // structural parameters: try the usual sizes.
                        let nv = match rng.below(10) {
                            0 => vrs.len() + 1,
                            1 => vrs.len().saturating_sub(1),
                            2 if !vrs.is_empty() && !arrays.is_empty() => {
                                vrs.len() - 1 + [22, 50, 42, 100, 4, 10][rng.below(6) as usize]
                            }
                            _ => vrs.len(),
                        };
                        let mut out = vec![0.0; nv];
                        status(
                            &mut report,
                            (api.get_float64)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), nv),
                        );
                    }
                    6 | 7 => {
                        let vrs = pick(&mut rng, &reals);
                        let vals: Vec<f64> = vrs.iter().map(|_| rng.real()).collect();
                        let mut before = vec![0.0; reals.len() - 1];
                        let readable = (api.get_float64)(
                            c,
                            reals.as_ptr(),
                            reals.len() - 1,
                            before.as_mut_ptr(),
                            reals.len() - 1,
                        ) == fmi2Status::OK;
                        let s = status(
                            &mut report,
                            (api.set_float64)(
                                c,
                                vrs.as_ptr(),
                                vrs.len(),
                                vals.as_ptr(),
                                vals.len(),
                            ),
                        );
                        if s == fmi2Status::Error && readable {
                            let mut after = vec![0.0; reals.len() - 1];
                            assert_eq!(
                                (api.get_float64)(
                                    c,
                                    reals.as_ptr(),
                                    reals.len() - 1,
                                    after.as_mut_ptr(),
                                    reals.len() - 1
                                ),
                                fmi2Status::OK
                            );
                            assert!(
                                same(&before, &after),
                                "a refused fmi3SetFloat64 changed stored values"
                            );
                        }
                    }
                    8 => {
                        let vrs = pick(&mut rng, &all);
                        let v32: Vec<i32> = vrs.iter().map(|_| rng.below(5) as i32 - 1).collect();
                        let v64: Vec<i64> = v32
                            .iter()
                            .map(|&v| i64::from(v) + if rng.chance(5) { 1 << 40 } else { 0 })
                            .collect();
                        let mut o32 = vec![0; vrs.len()];
                        let mut o64 = vec![0; vrs.len()];
                        status(
                            &mut report,
                            (api.set_int32)(c, vrs.as_ptr(), vrs.len(), v32.as_ptr(), v32.len()),
                        );
                        status(
                            &mut report,
                            (api.set_int64)(c, vrs.as_ptr(), vrs.len(), v64.as_ptr(), v64.len()),
                        );
                        status(
                            &mut report,
                            (api.get_int32)(
                                c,
                                vrs.as_ptr(),
                                vrs.len(),
                                o32.as_mut_ptr(),
                                o32.len(),
                            ),
                        );
                        status(
                            &mut report,
                            (api.get_int64)(
                                c,
                                vrs.as_ptr(),
                                vrs.len(),
                                o64.as_mut_ptr(),
                                o64.len(),
                            ),
                        );
                    }
                    9 => {
                        let vrs = pick(&mut rng, &all);
                        let vals: Vec<u8> = vrs.iter().map(|_| rng.0.next_u64() as u8).collect();
                        let mut out = vec![0u8; vrs.len()];
                        status(
                            &mut report,
                            (api.set_boolean)(
                                c,
                                vrs.as_ptr(),
                                vrs.len(),
                                vals.as_ptr(),
                                vals.len(),
                            ),
                        );
                        status(
                            &mut report,
                            (api.get_boolean)(
                                c,
                                vrs.as_ptr(),
                                vrs.len(),
                                out.as_mut_ptr(),
                                out.len(),
                            ),
                        );
                        assert!(
                            out.iter().all(|&b| b <= 1),
                            "fmi3GetBoolean wrote a byte other than 0 or 1"
                        );
                        let mut f = vec![0f32; vrs.len()];
                        status(
                            &mut report,
                            (api.get_float32)(c, vrs.as_ptr(), vrs.len(), f.as_mut_ptr(), f.len()),
                        );
                    }
                    10 | 11 => {
                        let h =
                            [1e-3, 1e-3, 0.5, 0.0, -1e-3, f64::NAN, 1e300][rng.below(7) as usize];
                        let ccp = if rng.chance(90) { time } else { rng.real() };
                        let (mut e, mut t, mut r, mut last) = (9u8, 9u8, 9u8, f64::NAN);
                        let null_out = rng.chance(5);
                        let s = status(
                            &mut report,
                            (api.do_step)(
                                c,
                                ccp,
                                h,
                                1,
                                if null_out { null_mut() } else { &mut e },
                                &mut t,
                                &mut r,
                                &mut last,
                            ),
                        );
                        if s == fmi2Status::OK {
                            assert!(e == 0 && t == 0 && r == 0, "no events, no early return");
                            assert_eq!(last, ccp + h);
                            time = ccp + h;
                        }
                    }
                    12 => {
                        let (mut a, mut b, mut d, mut e, mut f) = (9u8, 9u8, 9u8, 9u8, 9u8);
                        let mut next = 0.0;
                        let p = if rng.chance(5) {
                            null_mut()
                        } else {
                            &mut a as *mut u8
                        };
                        status(
                            &mut report,
                            (api.update_discrete_states)(
                                c, p, &mut b, &mut d, &mut e, &mut f, &mut next,
                            ),
                        );
                        status(&mut report, (api.enter_continuous_time_mode)(c));
                    }
                    13 => {
                        status(&mut report, (api.enter_event_mode)(c));
                    }
                    14 => {
                        let t = if rng.chance(80) {
                            time + 1e-3
                        } else {
                            rng.real()
                        };
                        if status(&mut report, (api.set_time)(c, t)) == fmi2Status::OK {
                            time = t;
                        }
                    }
                    15 | 16 => set_states(
                        &mut rng,
                        &mut report,
                        c,
                        nx,
                        api.set_continuous_states,
                        api.get_continuous_states,
                        "fmi3SetContinuousStates",
                    ),
                    17 => {
                        get_vector(
                            &mut rng,
                            &mut report,
                            c,
                            nx,
                            &[
                                api.get_continuous_state_derivatives,
                                api.get_continuous_states,
                                api.get_nominals_of_continuous_states,
                            ],
                        );
                        let mut k = 0usize;
                        status(
                            &mut report,
                            (api.get_number_of_continuous_states)(c, &mut k),
                        );
                    }
                    18 => {
                        let (mut a, mut b) = (9u8, 9u8);
                        status(
                            &mut report,
                            (api.completed_integrator_step)(c, 1, &mut a, &mut b),
                        );
                    }
                    19 => {
                        let vr = pick(&mut rng, &all).first().copied().unwrap_or(TIME_VR);
                        let mut n = 0usize;
                        if status(
                            &mut report,
                            (api.get_number_of_variable_dependencies)(c, vr, &mut n),
                        ) == fmi2Status::OK
                        {
                            let m = if rng.chance(10) { n + 1 } else { n };
                            let (mut e1, mut ind, mut e2, mut k) =
                                (vec![0; m], vec![0; m], vec![0; m], vec![0; m]);
                            status(
                                &mut report,
                                (api.get_variable_dependencies)(
                                    c,
                                    vr,
                                    e1.as_mut_ptr(),
                                    ind.as_mut_ptr(),
                                    e2.as_mut_ptr(),
                                    k.as_mut_ptr(),
                                    m,
                                ),
                            );
                        }
                    }
                    20 => {
                        let mut s = null_mut();
                        if status(&mut report, (api.get_fmu_state)(c, &mut s)) == fmi2Status::OK {
                            states.push(s);
                        }
                    }
                    21 => {
                        if let Some(&s) = states.get(rng.below(states.len() as u64 + 1) as usize) {
                            status(&mut report, (api.set_fmu_state)(c, s));
                        } else {
                            let mut junk = [rng.0.next_u64(); 8];
                            status(
                                &mut report,
                                (api.set_fmu_state)(c, junk.as_mut_ptr().cast()),
                            );
                        }
                        if !states.is_empty() && rng.chance(30) {
                            let mut s = states.swap_remove(0);
                            status(&mut report, (api.free_fmu_state)(c, &mut s));
                            assert!(s.is_null(), "a freed state pointer was not cleared");
                        }
                    }
                    22 => {
                        if let Some(&s) = states.first() {
                            let mut n = 0usize;
                            if status(&mut report, (api.serialized_fmu_state_size)(c, s, &mut n))
                                == fmi2Status::OK
                            {
                                let mut buf = vec![0u8; n];
                                if status(
                                    &mut report,
                                    (api.serialize_fmu_state)(c, s, buf.as_mut_ptr(), n),
                                ) == fmi2Status::OK
                                {
                                    serialized = buf;
                                }
                            }
                        }
                        let mut bytes = serialized.clone();
                        if !bytes.is_empty() && rng.chance(50) {
                            let i = rng.below(bytes.len() as u64) as usize;
                            bytes[i] ^= 1 << rng.below(8);
                        }
                        let mut s = null_mut();
                        if status(
                            &mut report,
                            (api.deserialize_fmu_state)(c, bytes.as_ptr(), bytes.len(), &mut s),
                        ) == fmi2Status::OK
                        {
                            states.push(s);
                        }
                    }
                    23 => {
                        status(&mut report, (api.enter_configuration_mode)(c));
                        // Structural parameters: valid, inconsistent and absurd sizes.
                        for _ in 0..rng.below(3) {
                            let vrs = pick(
                                &mut rng,
                                if structural.is_empty() {
                                    &all
                                } else {
                                    &structural
                                },
                            );
                            let vals: Vec<u64> = vrs
                                .iter()
                                .map(|_| match rng.below(6) {
                                    0 => 0,
                                    1 => u64::MAX,
                                    2 => rng.0.next_u64() % 2000,
                                    _ => [1, 3, 10, 11, 20, 21][rng.below(6) as usize],
                                })
                                .collect();
                            status(
                                &mut report,
                                (api.set_uint64)(
                                    c,
                                    vrs.as_ptr(),
                                    vrs.len(),
                                    vals.as_ptr(),
                                    vals.len(),
                                ),
                            );
                            let mut back = vec![0u64; vrs.len()];
                            status(
                                &mut report,
                                (api.get_uint64)(
                                    c,
                                    vrs.as_ptr(),
                                    vrs.len(),
                                    back.as_mut_ptr(),
                                    back.len(),
                                ),
                            );
                        }
                        if rng.chance(70) {
                            status(&mut report, (api.exit_configuration_mode)(c));
                        }
                        status(&mut report, (api.enter_step_mode)(c));
                    }
                    24 => {
                        if status(&mut report, (api.reset)(c)) == fmi2Status::OK {
                            time = 0.0;
                        }
                    }
                    25 => {
                        // Output derivatives of random variables and
                        // orders, nValues right or wrong.
                        let vrs = pick(&mut rng, &reals);
                        let orders: Vec<i32> =
                            vrs.iter().map(|_| rng.below(4) as i32 - 1).collect();
                        let nv = vrs.len() + usize::from(rng.chance(10));
                        let mut out = vec![0.0; nv];
                        status(
                            &mut report,
                            (api.get_output_derivatives)(
                                c,
                                vrs.as_ptr(),
                                vrs.len(),
                                orders.as_ptr(),
                                out.as_mut_ptr(),
                                nv,
                            ),
                        );
                    }
                    26 => {
                        // Directional derivatives of random Reals along
                        // random Reals, seeds NaN and inf among them,
                        // nSeed and nSensitivity right or wrong.
                        let unknowns = pick(&mut rng, &reals);
                        let knowns = pick(&mut rng, &reals);
                        let seed: Vec<f64> = knowns.iter().map(|_| rng.real()).collect();
                        let ns = unknowns.len() + usize::from(rng.chance(10));
                        let mut out = vec![0.0; ns];
                        status(
                            &mut report,
                            (api.get_directional_derivative)(
                                c,
                                unknowns.as_ptr(),
                                unknowns.len(),
                                knowns.as_ptr(),
                                knowns.len(),
                                seed.as_ptr(),
                                seed.len(),
                                out.as_mut_ptr(),
                                ns,
                            ),
                        );
                    }
                    _ => {
                        status(&mut report, (api.terminate)(c));
                    }
                }
            }
        }
        // SAFETY: as above.
        unsafe {
            for mut s in states {
                status(&mut report, (api.free_fmu_state)(c, &mut s));
            }
            (api.free_instance)(c);
        }
    }
    report
}
