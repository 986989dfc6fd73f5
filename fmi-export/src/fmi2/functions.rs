//! The FMI 2.0 functions as generic functions over a model: raw C
//! arguments are checked here (NULL, lengths, instance tag, state machine),
//! every call runs under `catch_unwind` ([`crate::shared::guarded`]), and
//! errors become a status plus a log line "<function>: <problem>". What
//! FMI 3.0 does the same way is in [`crate::shared`] and given its FMI 2.0
//! name here. [`crate::export_fmu!`] emits the `extern "C"` symbols that
//! forward to these.

use std::ffi::{c_char, c_int};
use std::panic::catch_unwind;
use std::path::PathBuf;

use crate::ffi::*;
use crate::handle::Handle;
use crate::instance::{CallResult, Instance};
use crate::logger::Logger;
use crate::model::{FmuModel, Interface};
use crate::phase::{self, Mask};
/// fmi2FreeInstance: the same as fmi3FreeInstance.
pub use crate::shared::free_instance;
use crate::shared::{
    deserialize_fmu_state_as, enter_continuous_time_mode_as, enter_event_mode_as,
    exit_initialization_mode_as, free_fmu_state_as, get_fmu_state_as, get_string_as, guarded,
    reset_as, serialize_fmu_state_as, serialized_fmu_state_size_as, set_continuous_states_as,
    set_debug_logging_as, set_fmu_state_as, set_real_as, set_string_as, set_time_as, slice,
    slice_mut, terminate_as, text,
};

/// An FMI 2.0 function: its shared implementation (`<name>_as`, which the
/// FMI 3.0 boundary calls under its own names) under the FMI 2.0 name.
macro_rules! fmi2_name {
    ($name:ident = $imp:ident($func:literal; $($arg:ident: $ty:ty),*)) => {
        /// # Safety
        #[doc = concat!("As for [`", stringify!($imp), "`].")]
        pub unsafe fn $name<M: FmuModel>($($arg: $ty),*) -> fmi2Status {
            // SAFETY: forwarded contract.
            unsafe { $imp::<M>($func, $($arg),*) }
        }
    };
}

/// Decode `%XX` escapes of a URI path.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// The folder a `fmuResourceLocation` URI names. Accepts `file:///p`,
/// `file:/p` and `file://localhost/p` (FMI 2.0 §2.1.5 allows all three);
/// other hosts and schemes give `None`.
pub fn resource_path(uri: &str) -> Option<PathBuf> {
    let path = if let Some(r) = uri.strip_prefix("file://localhost/") {
        r
    } else if let Some(r) = uri.strip_prefix("file:///") {
        r
    } else if uri.starts_with("file://") {
        return None;
    } else {
        uri.strip_prefix("file:/")?
    };
    let decoded = percent_decode(path)?;
    // "C:/dir" stays a drive path; everything else is absolute from the root.
    let is_drive = decoded.len() >= 2 && decoded.as_bytes()[1] == b':';
    Some(PathBuf::from(if is_drive {
        decoded
    } else {
        format!("/{decoded}")
    }))
}

pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// fmi2Instantiate: checks fmuType, GUID and the instance name; returns NULL
/// (after logging why, when a logger was given) on any problem.
///
/// # Safety
/// Pointer arguments must be NULL or valid for the documented C types.
pub unsafe fn instantiate<M: FmuModel>(
    instance_name: fmi2String,
    fmu_type: c_int,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    // SAFETY: the pointer arguments are NULL or valid C objects of their
    // FMI 2.0 types (caller); `functions` is read only when non-NULL and the
    // strings only through `text`, which checks for NULL.
    let result = catch_unwind(|| unsafe {
        let (callback, env) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            ((*functions).logger, (*functions).component_environment)
        };
        let name = text(instance_name, "instanceName")
            .ok()
            .filter(|n| !n.is_empty());
        let logger = Logger::new(
            callback,
            env,
            name.unwrap_or("(unnamed)"),
            logging_on != FMI2_FALSE,
        );
        let fail = |msg: String| {
            logger.log(fmi2Status::Error, &format!("fmi2Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        if name.is_none() {
            return fail("instanceName is NULL or empty".into());
        }
        let interface = match fmu_type {
            FMI2_MODEL_EXCHANGE => Interface::ModelExchange,
            FMI2_CO_SIMULATION => Interface::CoSimulation,
            other => {
                return fail(format!(
                    "fmuType {other} is neither fmi2ModelExchange ({FMI2_MODEL_EXCHANGE}) nor \
                     fmi2CoSimulation ({FMI2_CO_SIMULATION})"
                ))
            }
        };
        let expected = M::table().guid();
        match text(guid, "fmuGUID") {
            Ok(g) if g == expected => {}
            Ok(g) => {
                return fail(format!(
                    "fmuGUID {g} does not match this FMU's GUID {expected}: the \
                     modelDescription.xml and the binary are from different builds"
                ))
            }
            Err(e) => return fail(e),
        }
        let resource_dir = match text(resource_location, "fmuResourceLocation") {
            Ok(uri) if !uri.is_empty() => {
                let p = resource_path(uri);
                if p.is_none() {
                    logger.log(
                        fmi2Status::Warning,
                        &format!("fmi2Instantiate: fmuResourceLocation {uri:?} is not a local file URI; ignored"),
                    );
                }
                p
            }
            _ => None,
        };
        Handle::create(Instance::<M>::new(logger, resource_dir, interface))
    });
    result.unwrap_or(std::ptr::null_mut())
}

fmi2_name!(set_debug_logging = set_debug_logging_as("fmi2SetDebugLogging"; c: fmi2Component, on: fmi2Boolean, n: usize, categories: *const fmi2String));

/// # Safety
/// As for the guard.
pub unsafe fn setup_experiment<M: FmuModel>(
    c: fmi2Component,
    tolerance_defined: fmi2Boolean,
    tolerance: f64,
    start: f64,
    stop_defined: fmi2Boolean,
    stop: f64,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2SetupExperiment", phase::INSTANTIATED, |inst| {
            inst.setup_experiment(
                (tolerance_defined != FMI2_FALSE).then_some(tolerance),
                start,
                (stop_defined != FMI2_FALSE).then_some(stop),
            )
        })
    }
}

/// # Safety
/// As for the guard.
pub unsafe fn enter_initialization_mode<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2EnterInitializationMode", phase::INSTANTIATED, |i| {
            i.enter_initialization()
        })
    }
}

fmi2_name!(exit_initialization_mode = exit_initialization_mode_as("fmi2ExitInitializationMode"; c: fmi2Component));

fmi2_name!(terminate = terminate_as("fmi2Terminate"; c: fmi2Component));

fmi2_name!(reset = reset_as("fmi2Reset"; c: fmi2Component));

/// # Safety
/// As for the guard; arrays must hold `n` elements.
pub unsafe fn get_real<M: FmuModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut f64,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2GetReal", phase::GET, |inst| {
            let vr = slice(vr, n, "vr")?;
            let out = slice_mut(value, n, "value")?;
            inst.get_real(vr, out)
        })
    }
}

/// # Safety
/// As for the guard; arrays must hold `n` elements.
pub unsafe fn get_integer<M: FmuModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2GetInteger", phase::GET, |inst| {
            let vr = slice(vr, n, "vr")?;
            let out = slice_mut(value, n, "value")?;
            inst.get_integer(vr, out, |v| v)
        })
    }
}

/// # Safety
/// As for the guard; arrays must hold `n` elements.
pub unsafe fn get_boolean<M: FmuModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2GetBoolean", phase::GET, |inst| {
            let vr = slice(vr, n, "vr")?;
            let out = slice_mut(value, n, "value")?;
            inst.get_boolean(vr, out)
        })
    }
}

fmi2_name!(get_string = get_string_as("fmi2GetString"; c: fmi2Component, vr: *const fmi2ValueReference, n: usize, value: *mut fmi2String));

fmi2_name!(set_real = set_real_as("fmi2SetReal"; c: fmi2Component, vr: *const fmi2ValueReference, n: usize, value: *const f64));

/// # Safety
/// As for the guard; arrays must hold `n` elements.
pub unsafe fn set_integer<M: FmuModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2SetInteger", phase::SET, |inst| {
            inst.set_integer(slice(vr, n, "vr")?, slice(value, n, "value")?, Some)
        })
    }
}

/// # Safety
/// As for the guard; arrays must hold `n` elements.
pub unsafe fn set_boolean<M: FmuModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2SetBoolean", phase::SET, |inst| {
            inst.set_boolean(slice(vr, n, "vr")?, slice(value, n, "value")?)
        })
    }
}

fmi2_name!(set_string = set_string_as("fmi2SetString"; c: fmi2Component, vr: *const fmi2ValueReference, n: usize, value: *const fmi2String));

fmi2_name!(get_fmu_state = get_fmu_state_as("fmi2GetFMUstate"; c: fmi2Component, state: *mut fmi2FMUstate));

fmi2_name!(set_fmu_state = set_fmu_state_as("fmi2SetFMUstate"; c: fmi2Component, state: fmi2FMUstate));

fmi2_name!(free_fmu_state = free_fmu_state_as("fmi2FreeFMUstate"; c: fmi2Component, state: *mut fmi2FMUstate));

fmi2_name!(serialized_fmu_state_size = serialized_fmu_state_size_as("fmi2SerializedFMUstateSize"; c: fmi2Component, state: fmi2FMUstate, size: *mut usize));

fmi2_name!(serialize_fmu_state = serialize_fmu_state_as("fmi2SerializeFMUstate"; c: fmi2Component, state: fmi2FMUstate, bytes: *mut fmi2Byte, size: usize));

fmi2_name!(deserialize_fmu_state = deserialize_fmu_state_as("fmi2DeSerializeFMUstate"; c: fmi2Component, bytes: *const fmi2Byte, size: usize, state: *mut fmi2FMUstate));

/// # Safety
/// As for the guard; `unknown` and `dv_unknown` must hold `n_unknown`
/// elements, `known` and `dv_known` `n_known`.
pub unsafe fn get_directional_derivative<M: FmuModel>(
    c: fmi2Component,
    unknown: *const fmi2ValueReference,
    n_unknown: usize,
    known: *const fmi2ValueReference,
    n_known: usize,
    dv_known: *const f64,
    dv_unknown: *mut f64,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded); the arrays through `slice`/`slice_mut`.
    unsafe {
        guarded::<M>(
            c,
            "fmi2GetDirectionalDerivative",
            phase::DIRECTIONAL,
            |inst| {
                inst.directional_derivative(
                    slice(unknown, n_unknown, "vUnknown_ref")?,
                    slice(known, n_known, "vKnown_ref")?,
                    slice(dv_known, n_known, "dvKnown")?,
                    slice_mut(dv_unknown, n_unknown, "dvUnknown")?,
                )
            },
        )
    }
}

/// # Safety
/// As for the guard; arrays must hold `n` elements.
pub unsafe fn set_real_input_derivatives<M: FmuModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    order: *const fmi2Integer,
    value: *const f64,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(
            c,
            "fmi2SetRealInputDerivatives",
            phase::INPUT_DERIVATIVES,
            |inst| {
                let vr = slice(vr, n, "vr")?;
                let order = slice(order, n, "order")?;
                let value = slice(value, n, "value")?;
                inst.set_input_rates(vr, order, value)
            },
        )
    }
}

/// # Safety
/// As for the guard; arrays must hold `n` elements.
pub unsafe fn get_real_output_derivatives<M: FmuModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    order: *const fmi2Integer,
    value: *mut f64,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(
            c,
            "fmi2GetRealOutputDerivatives",
            phase::OUTPUT_DERIVATIVES,
            |inst| {
                let vr = slice(vr, n, "vr")?;
                let order = slice(order, n, "order")?;
                let out = slice_mut(value, n, "value")?;
                inst.get_output_rates(vr, order, out)
            },
        )
    }
}

/// # Safety
/// As for the guard.
pub unsafe fn do_step<M: FmuModel>(
    c: fmi2Component,
    t: f64,
    h: f64,
    _no_set_prior: fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe { guarded::<M>(c, "fmi2DoStep", phase::STEP_COMPLETE, |i| i.do_step(t, h)) }
}

/// # Safety
/// As for the guard.
pub unsafe fn cancel_step<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe { guarded::<M>(c, "fmi2CancelStep", phase::CANCEL, |_| Ok(fmi2Status::OK)) }
}

fn discard<M: FmuModel>(inst: &Instance<M>, func: &str, kind: c_int) -> CallResult {
    inst.log_warning(&format!(
        "{func}: status kind {kind} is not available from this FMU (steps never return fmi2Pending)"
    ));
    Ok(fmi2Status::Discard)
}

/// # Safety
/// As for the guard; `value` must be writable.
pub unsafe fn get_status<M: FmuModel>(
    c: fmi2Component,
    kind: c_int,
    value: *mut fmi2Status,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2GetStatus", phase::STATUS, |inst| {
            if value.is_null() {
                return Err("value pointer is NULL".into());
            }
            discard(inst, "fmi2GetStatus", kind)
        })
    }
}

/// # Safety
/// As for the guard; `value` must be writable.
pub unsafe fn get_real_status<M: FmuModel>(
    c: fmi2Component,
    kind: c_int,
    value: *mut f64,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2GetRealStatus", phase::STATUS, |inst| {
            if value.is_null() {
                return Err("value pointer is NULL".into());
            }
            if kind == FMI2_LAST_SUCCESSFUL_TIME {
                *value = inst.time();
                Ok(fmi2Status::OK)
            } else {
                discard(inst, "fmi2GetRealStatus", kind)
            }
        })
    }
}

/// # Safety
/// As for the guard; `value` must be writable.
pub unsafe fn get_integer_status<M: FmuModel>(
    c: fmi2Component,
    kind: c_int,
    value: *mut fmi2Integer,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2GetIntegerStatus", phase::STATUS, |inst| {
            if value.is_null() {
                return Err("value pointer is NULL".into());
            }
            discard(inst, "fmi2GetIntegerStatus", kind)
        })
    }
}

/// # Safety
/// As for the guard; `value` must be writable.
pub unsafe fn get_boolean_status<M: FmuModel>(
    c: fmi2Component,
    kind: c_int,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2GetBooleanStatus", phase::STATUS, |inst| {
            if value.is_null() {
                return Err("value pointer is NULL".into());
            }
            if kind == FMI2_TERMINATED {
                // The slave never asks to end the simulation.
                *value = FMI2_FALSE;
                Ok(fmi2Status::OK)
            } else {
                discard(inst, "fmi2GetBooleanStatus", kind)
            }
        })
    }
}

/// # Safety
/// As for the guard; `value` must be writable.
pub unsafe fn get_string_status<M: FmuModel>(
    c: fmi2Component,
    kind: c_int,
    value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, "fmi2GetStringStatus", phase::STATUS, |inst| {
            if value.is_null() {
                return Err("value pointer is NULL".into());
            }
            discard(inst, "fmi2GetStringStatus", kind)
        })
    }
}

// ---- Model Exchange (FMI 2.0 §3.2) ----

fmi2_name!(set_time = set_time_as("fmi2SetTime"; c: fmi2Component, t: f64));

fmi2_name!(set_continuous_states = set_continuous_states_as("fmi2SetContinuousStates"; c: fmi2Component, x: *const f64, nx: usize));

/// # Safety
/// As for the guard; `out` must hold `n` writable values.
unsafe fn get_vector<M: FmuModel>(
    c: fmi2Component,
    func: &'static str,
    mask: Mask,
    out: *mut f64,
    n: usize,
    what: &'static str,
    body: fn(&mut Instance<M>, &mut [f64]) -> CallResult,
) -> fmi2Status {
    // SAFETY: the caller's contract is forwarded; `out` is written through
    // `slice_mut`, which checks NULL and the length.
    unsafe { guarded::<M>(c, func, mask, |inst| body(inst, slice_mut(out, n, what)?)) }
}

/// # Safety
/// As for [`get_vector`].
pub unsafe fn get_derivatives<M: FmuModel>(
    c: fmi2Component,
    dx: *mut f64,
    nx: usize,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        get_vector::<M>(
            c,
            "fmi2GetDerivatives",
            phase::ME_GET,
            dx,
            nx,
            "derivatives",
            |i, o| i.get_derivatives(o),
        )
    }
}

/// # Safety
/// As for [`get_vector`].
pub unsafe fn get_event_indicators<M: FmuModel>(
    c: fmi2Component,
    z: *mut f64,
    ni: usize,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        get_vector::<M>(
            c,
            "fmi2GetEventIndicators",
            phase::ME_GET,
            z,
            ni,
            "eventIndicators",
            |i, o| i.get_event_indicators(o),
        )
    }
}

/// # Safety
/// As for [`get_vector`].
pub unsafe fn get_continuous_states<M: FmuModel>(
    c: fmi2Component,
    x: *mut f64,
    nx: usize,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        get_vector::<M>(
            c,
            "fmi2GetContinuousStates",
            phase::ME_GET,
            x,
            nx,
            "x",
            |i, o| i.get_continuous_states(o),
        )
    }
}

/// # Safety
/// As for [`get_vector`].
pub unsafe fn get_nominals_of_continuous_states<M: FmuModel>(
    c: fmi2Component,
    x: *mut f64,
    nx: usize,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    unsafe {
        get_vector::<M>(
            c,
            "fmi2GetNominalsOfContinuousStates",
            phase::ME_NOMINALS,
            x,
            nx,
            "x_nominal",
            |i, o| i.get_nominals(o),
        )
    }
}

fmi2_name!(enter_event_mode = enter_event_mode_as("fmi2EnterEventMode"; c: fmi2Component));

/// # Safety
/// As for the guard; `info` must point to a writable `fmi2EventInfo`.
pub unsafe fn new_discrete_states<M: FmuModel>(
    c: fmi2Component,
    info: *mut fmi2EventInfo,
) -> fmi2Status {
    // SAFETY: the caller's contract is forwarded; `info` is written only
    // after its NULL check.
    unsafe {
        guarded::<M>(c, "fmi2NewDiscreteStates", phase::EVENT_MODE, |inst| {
            if info.is_null() {
                return Err("fmi2EventInfo pointer is NULL".into());
            }
            let (u, next) = inst.new_discrete_states()?;
            let b = |x: bool| if x { FMI2_TRUE } else { FMI2_FALSE };
            *info = fmi2EventInfo {
                new_discrete_states_needed: b(u.new_discrete_states_needed),
                terminate_simulation: b(u.terminate_simulation),
                nominals_of_continuous_states_changed: b(u.nominals_of_continuous_states_changed),
                values_of_continuous_states_changed: b(u.values_of_continuous_states_changed),
                next_event_time_defined: b(next.is_some()),
                next_event_time: next.unwrap_or(0.0),
            };
            Ok(fmi2Status::OK)
        })
    }
}

fmi2_name!(enter_continuous_time_mode = enter_continuous_time_mode_as("fmi2EnterContinuousTimeMode"; c: fmi2Component));

/// # Safety
/// As for the guard; both out-pointers must be writable.
pub unsafe fn completed_integrator_step<M: FmuModel>(
    c: fmi2Component,
    _no_set_fmu_state_prior: fmi2Boolean,
    enter_event_mode: *mut fmi2Boolean,
    terminate_simulation: *mut fmi2Boolean,
) -> fmi2Status {
    // SAFETY: the caller's contract is forwarded; both pointers are written
    // only after their NULL checks.
    unsafe {
        guarded::<M>(
            c,
            "fmi2CompletedIntegratorStep",
            phase::CONTINUOUS_TIME_MODE,
            |inst| {
                if enter_event_mode.is_null() || terminate_simulation.is_null() {
                    return Err("enterEventMode or terminateSimulation pointer is NULL".into());
                }
                let (event, terminate) = inst.completed_integrator_step()?;
                *enter_event_mode = if event { FMI2_TRUE } else { FMI2_FALSE };
                *terminate_simulation = if terminate { FMI2_TRUE } else { FMI2_FALSE };
                Ok(fmi2Status::OK)
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::resource_path;
    use std::path::PathBuf;

    #[test]
    fn resource_uris_in_every_form_the_standard_allows() {
        let p = Some(PathBuf::from("/tmp/fmu x/resources"));
        assert_eq!(resource_path("file:///tmp/fmu%20x/resources"), p);
        assert_eq!(resource_path("file:/tmp/fmu%20x/resources"), p);
        assert_eq!(resource_path("file://localhost/tmp/fmu%20x/resources"), p);
        assert_eq!(
            resource_path("file:///C:/fmu/resources"),
            Some(PathBuf::from("C:/fmu/resources"))
        );
        assert_eq!(resource_path("file://server/share"), None);
        assert_eq!(resource_path("http://example.com/x"), None);
        assert_eq!(resource_path("file:///bad%zz"), None);
    }
}
