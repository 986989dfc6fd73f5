//! A deterministic fuzzer of the C boundary for tests: random sequences of
//! fmi2* calls with random arguments (value references, lengths, NULLs,
//! NaN/inf, negative and huge step sizes, calls in every state, reset
//! anywhere, FMU states with random bytes) against one model, through its
//! exported symbols. Invariants checked on every call: the status is a
//! legal one (never fmi2Pending, never a crash or an escaping panic), a set
//! that returns fmi2Error changes no stored value, a failing step changes no
//! output, and every instance and state frees cleanly.

use std::ffi::{c_char, c_int, CString};
use std::ptr::{null, null_mut};

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

use super::common::{get_vector, same, set_states, status, Report, Rng};
use crate::importer::{Exports2, LogCapture};
use fmi_export::ffi::*;
use fmi_export::{Access, FmuModel, Interface};

/// Run `sequences` random call sequences, mostly on instances of
/// `interface` (Model Exchange sequences add the ME functions to the mix);
/// panics (failing the test) when an invariant breaks.
pub fn run<M: FmuModel>(api: &Exports2, sequences: u64, seed: u64, interface: Interface) -> Report {
    let me = interface == Interface::ModelExchange;
    let (usual, other) = if me {
        (FMI2_MODEL_EXCHANGE, FMI2_CO_SIMULATION)
    } else {
        (FMI2_CO_SIMULATION, FMI2_MODEL_EXCHANGE)
    };
    let nx = M::table().state_count();
    let mut rng = Rng(ChaCha8Rng::seed_from_u64(seed));
    let table = M::table();
    let mut report = Report::default();
    let real_vrs: Vec<u32> = table
        .vars
        .iter()
        .filter(|v| matches!(v.access, Access::Real { .. }))
        .map(|v| v.value_reference)
        .collect();
    let int_vrs: Vec<u32> = table
        .vars
        .iter()
        .filter(|v| matches!(v.access, Access::Integer { .. }))
        .map(|v| v.value_reference)
        .collect();
    let all_vrs: Vec<u32> = table.vars.iter().map(|v| v.value_reference).collect();
    let guid = CString::new(table.guid()).unwrap();
    let cats: Vec<CString> = ["logEvents", "logAll", "logStatusError", "nonsense"]
        .iter()
        .map(|c| CString::new(*c).unwrap())
        .collect();
    let cat_ptrs: Vec<*const c_char> = cats.iter().map(|c| c.as_ptr()).collect();
    for _ in 0..sequences {
        report.sequences += 1;
        let log = LogCapture::default();
        let cb = log.callbacks();
        let (name, kind, g) = match rng.below(20) {
            0 => (null(), usual, guid.as_ptr()),
            1 => (c"x".as_ptr(), other, guid.as_ptr()),
            2 => (c"x".as_ptr(), usual, c"{wrong}".as_ptr()),
            3 => (c"x".as_ptr(), 7, guid.as_ptr()),
            _ => (c"fuzz".as_ptr(), usual, guid.as_ptr()),
        };
        // SAFETY: the fuzzer calls the FMU's exported functions with live instance pointers,
        // or the stray ones it means to test, and arrays of at least the lengths it passes.
        let c = unsafe {
            (api.instantiate)(
                name,
                kind,
                g,
                null(),
                if rng.chance(5) { null() } else { &cb },
                0,
                rng.below(2) as i32,
            )
        };
        if c.is_null() {
            report.instantiations_refused += 1;
            continue;
        }
        let mut states: Vec<fmi2FMUstate> = Vec::new();
        let mut serialized: Vec<u8> = Vec::new();
        let mut time = 0.0;
        for _ in 0..rng.below(40) + 1 {
            let pick = |rng: &mut Rng, pool: &[u32]| -> Vec<u32> {
                (0..rng.below(5))
                    .map(|_| {
                        if rng.chance(85) && !pool.is_empty() {
                            pool[rng.below(pool.len() as u64) as usize]
                        } else {
                            rng.0.next_u64() as u32 % 400
                        }
                    })
                    .collect()
            };
            // Every stored Real and Integer, when both reads succeed: what a
            // refused Integer, Boolean or String set must leave as it was.
            let stored = |c| {
                let mut r = vec![0.0; real_vrs.len()];
                let mut i: Vec<c_int> = vec![0; int_vrs.len()];
                // SAFETY: the instance the fuzzer drives; arrays of the lengths passed.
                let ok = unsafe {
                    (api.get_real)(c, real_vrs.as_ptr(), real_vrs.len(), r.as_mut_ptr())
                        == fmi2Status::OK
                        && (api.get_integer)(c, int_vrs.as_ptr(), int_vrs.len(), i.as_mut_ptr())
                            == fmi2Status::OK
                };
                ok.then_some((r, i))
            };
            let unchanged = |before: &Option<(Vec<f64>, Vec<c_int>)>,
                             after: Option<(Vec<f64>, Vec<c_int>)>,
                             func: &str| {
                if let (Some((r0, i0)), Some((r1, i1))) = (before, after) {
                    assert!(
                        same(r0, &r1) && *i0 == i1,
                        "a refused {func} changed stored values"
                    );
                }
            };
            // SAFETY: the fuzzer calls the FMU's exported functions with live instance
            // pointers, or the stray ones it means to test, and arrays of at least the lengths
            // it passes.
            unsafe {
                match rng.below(if me { 34 } else { 22 }) {
                    0 => {
                        let n = rng.below(5) as usize;
                        let ptr = if rng.chance(10) {
                            null()
                        } else {
                            cat_ptrs.as_ptr()
                        };
                        status(
                            &mut report,
                            (api.set_debug_logging)(c, rng.below(2) as i32, n.min(4), ptr),
                        );
                    }
                    1 => {
                        let start = if rng.chance(80) { 0.0 } else { rng.real() };
                        status(
                            &mut report,
                            (api.setup_experiment)(
                                c,
                                rng.below(2) as i32,
                                rng.real(),
                                start,
                                rng.below(2) as i32,
                                rng.real(),
                            ),
                        );
                    }
                    2 => {
                        status(&mut report, (api.enter_initialization_mode)(c));
                    }
                    3 => {
                        status(&mut report, (api.exit_initialization_mode)(c));
                    }
                    4 | 5 => {
                        let h = rng.step();
                        let ccp = if rng.chance(90) { time } else { rng.real() };
                        let outs: Vec<u32> = real_vrs.clone();
                        let mut before = vec![0.0; outs.len()];
                        let readable =
                            (api.get_real)(c, outs.as_ptr(), outs.len(), before.as_mut_ptr())
                                == fmi2Status::OK;
                        let s = status(&mut report, (api.do_step)(c, ccp, h, 1));
                        if s == fmi2Status::OK {
                            time = ccp + h;
                        } else if s == fmi2Status::Error && readable {
                            let mut after = vec![0.0; outs.len()];
                            if (api.get_real)(c, outs.as_ptr(), outs.len(), after.as_mut_ptr())
                                == fmi2Status::OK
                            {
                                assert!(
                                    same(&before, &after),
                                    "a failed fmi2DoStep changed values"
                                );
                            }
                        }
                    }
                    6 | 7 => {
                        let vrs = pick(&mut rng, &real_vrs);
                        let vals: Vec<f64> = vrs.iter().map(|_| rng.real()).collect();
                        let mut before = vec![0.0; real_vrs.len()];
                        let readable = (api.get_real)(
                            c,
                            real_vrs.as_ptr(),
                            real_vrs.len(),
                            before.as_mut_ptr(),
                        ) == fmi2Status::OK;
                        let vp = if rng.chance(5) && !vals.is_empty() {
                            null()
                        } else {
                            vals.as_ptr()
                        };
                        let s = status(&mut report, (api.set_real)(c, vrs.as_ptr(), vrs.len(), vp));
                        if s == fmi2Status::Error && readable {
                            let mut after = vec![0.0; real_vrs.len()];
                            assert_eq!(
                                (api.get_real)(
                                    c,
                                    real_vrs.as_ptr(),
                                    real_vrs.len(),
                                    after.as_mut_ptr()
                                ),
                                fmi2Status::OK
                            );
                            assert!(
                                same(&before, &after),
                                "a refused fmi2SetReal changed stored values"
                            );
                        }
                    }
                    8 => {
                        let vrs = pick(&mut rng, &all_vrs);
                        let mut out = vec![0.0; vrs.len()];
                        let op = if rng.chance(5) && !vrs.is_empty() {
                            null_mut()
                        } else {
                            out.as_mut_ptr()
                        };
                        status(&mut report, (api.get_real)(c, vrs.as_ptr(), vrs.len(), op));
                    }
                    9 => {
                        let vrs = pick(&mut rng, &int_vrs);
                        let vals: Vec<c_int> = vrs
                            .iter()
                            .map(|_| (rng.0.next_u64() % 7) as c_int - 2)
                            .collect();
                        let before = stored(c);
                        let s = status(
                            &mut report,
                            (api.set_integer)(c, vrs.as_ptr(), vrs.len(), vals.as_ptr()),
                        );
                        if s == fmi2Status::Error {
                            unchanged(&before, stored(c), "fmi2SetInteger");
                        }
                        let mut out = vec![0; vrs.len()];
                        status(
                            &mut report,
                            (api.get_integer)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
                        );
                    }
                    10 => {
                        let vrs = pick(&mut rng, &all_vrs);
                        let vals: Vec<c_int> = vrs.iter().map(|_| rng.below(3) as c_int).collect();
                        let before = stored(c);
                        let s = status(
                            &mut report,
                            (api.set_boolean)(c, vrs.as_ptr(), vrs.len(), vals.as_ptr()),
                        );
                        if s == fmi2Status::Error {
                            unchanged(&before, stored(c), "fmi2SetBoolean");
                        }
                        let mut out = vec![0; vrs.len()];
                        status(
                            &mut report,
                            (api.get_boolean)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
                        );
                    }
                    11 => {
                        let vrs = pick(&mut rng, &all_vrs);
                        let texts: Vec<fmi2String> = vrs
                            .iter()
                            .map(|_| {
                                if rng.chance(20) {
                                    null()
                                } else {
                                    c"text".as_ptr()
                                }
                            })
                            .collect();
                        let before = stored(c);
                        let s = status(
                            &mut report,
                            (api.set_string)(c, vrs.as_ptr(), vrs.len(), texts.as_ptr()),
                        );
                        if s == fmi2Status::Error {
                            unchanged(&before, stored(c), "fmi2SetString");
                        }
                        let mut out = vec![null(); vrs.len()];
                        status(
                            &mut report,
                            (api.get_string)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()),
                        );
                    }
                    12 => {
                        if status(&mut report, (api.reset)(c)) == fmi2Status::OK {
                            time = 0.0;
                        }
                    }
                    13 => {
                        status(&mut report, (api.terminate)(c));
                    }
                    14 => {
                        let mut s = if rng.chance(30) && !states.is_empty() {
                            states[rng.below(states.len() as u64) as usize]
                        } else {
                            null_mut()
                        };
                        let was_null = s.is_null();
                        if status(&mut report, (api.get_fmu_state)(c, &mut s)) == fmi2Status::OK
                            && was_null
                        {
                            states.push(s);
                        }
                    }
                    15 => {
                        if let Some(&s) = states.get(rng.below(states.len() as u64 + 1) as usize) {
                            status(&mut report, (api.set_fmu_state)(c, s));
                        } else {
                            // Readable memory that is not a state of ours.
                            let mut junk = [rng.0.next_u64(); 16];
                            status(
                                &mut report,
                                (api.set_fmu_state)(c, junk.as_mut_ptr().cast()),
                            );
                        }
                    }
                    16 => {
                        if !states.is_empty() {
                            let i = rng.below(states.len() as u64) as usize;
                            let mut s = states.swap_remove(i);
                            status(&mut report, (api.free_fmu_state)(c, &mut s));
                            assert!(s.is_null(), "a freed state pointer was not cleared");
                        }
                    }
                    17 => {
                        if let Some(&s) = states.first() {
                            let mut n = 0usize;
                            if status(&mut report, (api.serialized_fmu_state_size)(c, s, &mut n))
                                == fmi2Status::OK
                            {
                                let mut buf = vec![0u8; n];
                                let size = if rng.chance(10) { n / 2 } else { n };
                                if status(
                                    &mut report,
                                    (api.serialize_fmu_state)(c, s, buf.as_mut_ptr().cast(), size),
                                ) == fmi2Status::OK
                                {
                                    serialized = buf;
                                }
                            }
                        }
                    }
                    18 => {
                        let mut bytes = serialized.clone();
                        match rng.below(4) {
                            0 if !bytes.is_empty() => {
                                let i = rng.below(bytes.len() as u64) as usize;
                                bytes[i] ^= 1 << rng.below(8);
                            }
                            1 => bytes.truncate(rng.below(bytes.len() as u64 + 1) as usize),
                            2 => {
                                bytes = (0..rng.below(200))
                                    .map(|_| rng.0.next_u64() as u8)
                                    .collect()
                            }
                            _ => {}
                        }
                        let mut s = null_mut();
                        if status(
                            &mut report,
                            (api.deserialize_fmu_state)(
                                c,
                                bytes.as_ptr().cast(),
                                bytes.len(),
                                &mut s,
                            ),
                        ) == fmi2Status::OK
                        {
                            states.push(s);
                        }
                    }
                    19 => {
                        status(&mut report, (api.cancel_step)(c));
                        let mut st = fmi2Status::OK;
                        status(
                            &mut report,
                            (api.get_status)(c, rng.below(5) as c_int, &mut st),
                        );
                    }
                    20 => {
                        let mut t = 0.0;
                        status(
                            &mut report,
                            (api.get_real_status)(c, rng.below(5) as c_int, &mut t),
                        );
                        let mut b = 0;
                        status(
                            &mut report,
                            (api.get_boolean_status)(c, rng.below(5) as c_int, &mut b),
                        );
                    }
                    22 | 23 => {
                        let t = if rng.chance(80) {
                            time + 1e-3
                        } else {
                            rng.real()
                        };
                        if status(&mut report, (api.set_time)(c, t)) == fmi2Status::OK {
                            time = t;
                        }
                    }
                    24 | 25 => set_states(
                        &mut rng,
                        &mut report,
                        c,
                        nx,
                        api.set_continuous_states,
                        api.get_continuous_states,
                        "fmi2SetContinuousStates",
                    ),
                    26 | 27 => get_vector(
                        &mut rng,
                        &mut report,
                        c,
                        nx,
                        &[
                            api.get_derivatives,
                            api.get_continuous_states,
                            api.get_nominals_of_continuous_states,
                        ],
                    ),
                    28 => {
                        let n = rng.below(3) as usize;
                        let mut z = vec![0.0; n];
                        status(
                            &mut report,
                            (api.get_event_indicators)(c, z.as_mut_ptr(), n),
                        );
                    }
                    29 => {
                        status(&mut report, (api.enter_event_mode)(c));
                    }
                    30 | 31 => {
                        let mut info = fmi2EventInfo::default();
                        let p = if rng.chance(5) {
                            null_mut()
                        } else {
                            &mut info as *mut _
                        };
                        status(&mut report, (api.new_discrete_states)(c, p));
                        status(&mut report, (api.enter_continuous_time_mode)(c));
                    }
                    32 | 33 => {
                        let (mut a, mut b) = (0, 0);
                        let p = if rng.chance(5) {
                            null_mut()
                        } else {
                            &mut a as *mut _
                        };
                        status(
                            &mut report,
                            (api.completed_integrator_step)(c, 1, p, &mut b),
                        );
                    }
                    _ => {
                        // Derivatives: directional, input
                        // derivatives of random variables, orders and
                        // values (NaN, inf among them), output derivatives.
                        let vrs = pick(&mut rng, &real_vrs);
                        let orders: Vec<i32> =
                            vrs.iter().map(|_| rng.below(4) as i32 - 1).collect();
                        let mut vals: Vec<f64> = vrs.iter().map(|_| rng.real()).collect();
                        let (vp, op) = if rng.chance(5) && !vrs.is_empty() {
                            (null(), null())
                        } else {
                            (vrs.as_ptr(), orders.as_ptr())
                        };
                        let s = match rng.below(3) {
                            0 => {
                                // Random unknowns and knowns (any Real:
                                // the FMU sorts out which may be which),
                                // seeds NaN and inf among them.
                                let unknowns = pick(&mut rng, &real_vrs);
                                let mut out = vec![0.0; unknowns.len()];
                                (api.get_directional_derivative)(
                                    c,
                                    unknowns.as_ptr(),
                                    unknowns.len(),
                                    vrs.as_ptr(),
                                    vrs.len(),
                                    vals.as_ptr(),
                                    out.as_mut_ptr(),
                                )
                            }
                            1 => (api.set_real_input_derivatives)(
                                c,
                                vp,
                                vrs.len(),
                                op,
                                vals.as_ptr(),
                            ),
                            _ => (api.get_real_output_derivatives)(
                                c,
                                vp,
                                vrs.len(),
                                op,
                                vals.as_mut_ptr(),
                            ),
                        };
                        status(&mut report, s);
                    }
                }
            }
        }
        // SAFETY: the fuzzer calls the FMU's exported functions with live instance pointers,
        // or the stray ones it means to test, and arrays of at least the lengths it passes.
        unsafe {
            for mut s in states {
                status(&mut report, (api.free_fmu_state)(c, &mut s));
            }
            (api.free_instance)(c);
        }
    }
    report
}
