//! The FMI 2.0 Co-Simulation API as generic functions over a model: raw C
//! arguments are checked here (NULL, lengths, instance tag, state machine),
//! every call runs under `catch_unwind`, and errors become a status plus a log
//! line "<function>: <problem>". [`crate::export_fmu!`] emits the
//! `extern "C"` symbols that forward to these.

use std::ffi::{c_char, c_int, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::ffi::*;
use crate::handle::Handle;
use crate::instance::{CallResult, Instance};
use crate::logger::Logger;
use crate::model::{FmuModel, Interface};
use crate::phase::{self, Mask, Phase};
use crate::snapshot::{self, StateBox};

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

/// The text of a panic payload.
fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// The common guard: handle check, busy flag (re-entrant and concurrent
/// calls are refused), state check, panic barrier, logging.
///
/// # Safety
/// `c` must be NULL or point to at least 8 readable bytes (see
/// [`Handle::from_component`]).
pub(crate) unsafe fn guarded<M: FmuModel>(
    c: fmi2Component,
    func: &'static str,
    mask: Mask,
    body: impl FnOnce(&mut Instance<M>) -> CallResult,
) -> fmi2Status {
    // SAFETY: forwarded contract.
    let Some(handle) = (unsafe { Handle::<M>::from_component(c) }) else {
        // Nothing to log through: there is no valid instance.
        return fmi2Status::Error;
    };
    // SAFETY: a live handle; the borrow ends before `leave`.
    let Ok(inst) = (unsafe { handle.enter(func) }) else {
        return fmi2Status::Error;
    };
    let status = if func.starts_with("fmi3") != inst.fmi3 {
        inst.log_error(&format!(
            "{func}: this instance was instantiated through the FMI {} functions",
            if inst.fmi3 { "3.0" } else { "2.0" }
        ));
        fmi2Status::Error
    } else if !inst.phase.is_in(mask) {
        inst.log_error(&format!(
            "{func}: illegal call in state {} (a {} instance)",
            inst.phase.name(),
            inst.interface().name()
        ));
        fmi2Status::Error
    } else {
        match catch_unwind(AssertUnwindSafe(|| body(&mut *inst))) {
            Ok(Ok(status)) => status,
            Ok(Err(message)) => {
                inst.log_error(&format!("{func}: {message}"));
                fmi2Status::Error
            }
            Err(p) => {
                inst.phase = Phase::Fatal;
                inst.logger.log(
                    fmi2Status::Fatal,
                    &format!("{func}: internal error (panic): {}", panic_text(&*p)),
                );
                fmi2Status::Fatal
            }
        }
    };
    // SAFETY: `inst` and `handle` are not used after this point.
    unsafe { Handle::<M>::leave(c) };
    status
}

/// A C array as a slice; `n == 0` accepts NULL.
///
/// # Safety
/// A non-NULL `p` must point to `n` readable elements.
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL but its length is {n}"));
    }
    if n.checked_mul(size_of::<T>())
        .is_none_or(|b| b > isize::MAX as usize)
    {
        return Err(format!("{what} length {n} is impossibly large"));
    }
    // SAFETY: non-NULL, `n` elements readable (caller), size checked above.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A writable C array as a slice; `n == 0` accepts NULL.
///
/// # Safety
/// A non-NULL `p` must point to `n` writable elements.
pub(crate) unsafe fn slice_mut<'a, T>(
    p: *mut T,
    n: usize,
    what: &str,
) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL but its length is {n}"));
    }
    if n.checked_mul(size_of::<T>())
        .is_none_or(|b| b > isize::MAX as usize)
    {
        return Err(format!("{what} length {n} is impossibly large"));
    }
    // SAFETY: non-NULL, `n` elements writable (caller), size checked above.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A C string argument as UTF-8.
///
/// # Safety
/// A non-NULL `p` must be NUL-terminated.
pub(crate) unsafe fn text<'a>(p: *const c_char, what: &str) -> Result<&'a str, String> {
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: non-NULL and NUL-terminated (caller).
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| format!("{what} is not valid UTF-8"))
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

/// fmi2FreeInstance: legal in every state; NULL, foreign and already-freed
/// (not yet reused) handles are ignored. Outstanding FMU states are freed
/// with the instance. Called from inside another call of the same instance
/// (the importer's logger), the free is deferred until that call returns.
///
/// # Safety
/// As for the guard.
pub unsafe fn free_instance<M: FmuModel>(c: fmi2Component) {
    // SAFETY: forwarded contract.
    unsafe { Handle::<M>::free(c) }
}

fmi2_name!(set_debug_logging = set_debug_logging_as("fmi2SetDebugLogging"; c: fmi2Component, on: fmi2Boolean, n: usize, categories: *const fmi2String));

/// The shared implementation of [`set_debug_logging`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn set_debug_logging_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::NOT_FATAL, |inst| {
            let cats = slice(categories, n, "categories")?;
            let names = cats
                .iter()
                .map(|&p| text(p, "category"))
                .collect::<Result<Vec<_>, _>>()?;
            inst.logger
                .set_debug_logging(on != FMI2_FALSE, names)
                .map_err(|bad| format!("unknown log category {bad:?}"))?;
            Ok(fmi2Status::OK)
        })
    }
}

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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, "fmi2EnterInitializationMode", phase::INSTANTIATED, |i| {
            i.enter_initialization()
        })
    }
}

fmi2_name!(exit_initialization_mode = exit_initialization_mode_as("fmi2ExitInitializationMode"; c: fmi2Component));

/// The shared implementation of [`exit_initialization_mode`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn exit_initialization_mode_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe { guarded::<M>(c, func, phase::INIT_MODE, |i| i.exit_initialization()) }
}

fmi2_name!(terminate = terminate_as("fmi2Terminate"; c: fmi2Component));

/// The shared implementation of [`terminate`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn terminate_as<M: FmuModel>(func: &'static str, c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe { guarded::<M>(c, func, phase::TERMINATE, |i| i.terminate()) }
}

fmi2_name!(reset = reset_as("fmi2Reset"; c: fmi2Component));

/// The shared implementation of [`reset`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn reset_as<M: FmuModel>(func: &'static str, c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe { guarded::<M>(c, func, phase::NOT_FATAL, |i| i.reset()) }
}

/// # Safety
/// As for the guard; arrays must hold `n` elements.
pub unsafe fn get_real<M: FmuModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut f64,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, "fmi2GetBoolean", phase::GET, |inst| {
            let vr = slice(vr, n, "vr")?;
            let out = slice_mut(value, n, "value")?;
            inst.get_boolean(vr, out)
        })
    }
}

fmi2_name!(get_string = get_string_as("fmi2GetString"; c: fmi2Component, vr: *const fmi2ValueReference, n: usize, value: *mut fmi2String));

/// The shared implementation of [`get_string`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn get_string_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::GET, |inst| {
            let vr = slice(vr, n, "vr")?;
            let out = slice_mut(value, n, "value")?;
            inst.get_string(vr, out)
        })
    }
}

fmi2_name!(set_real = set_real_as("fmi2SetReal"; c: fmi2Component, vr: *const fmi2ValueReference, n: usize, value: *const f64));

/// The shared implementation of [`set_real`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn set_real_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const f64,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::SET, |inst| {
            inst.set_real(slice(vr, n, "vr")?, slice(value, n, "value")?)
        })
    }
}

/// # Safety
/// As for the guard; arrays must hold `n` elements.
pub unsafe fn set_integer<M: FmuModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, "fmi2SetBoolean", phase::SET, |inst| {
            inst.set_boolean(slice(vr, n, "vr")?, slice(value, n, "value")?)
        })
    }
}

fmi2_name!(set_string = set_string_as("fmi2SetString"; c: fmi2Component, vr: *const fmi2ValueReference, n: usize, value: *const fmi2String));

/// The shared implementation of [`set_string`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn set_string_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2String,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::SET, |inst| {
            let values = slice(value, n, "value")?
                .iter()
                .map(|&p| text(p, "string value"))
                .collect::<Result<Vec<_>, _>>()?;
            inst.set_string(slice(vr, n, "vr")?, &values)
        })
    }
}

fmi2_name!(get_fmu_state = get_fmu_state_as("fmi2GetFMUstate"; c: fmi2Component, state: *mut fmi2FMUstate));

/// The shared implementation of [`get_fmu_state`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn get_fmu_state_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::NOT_FATAL, |inst| {
            if state.is_null() {
                return Err("FMUstate pointer is NULL".into());
            }
            if (*state).is_null() {
                let snapshot = inst.snapshot();
                *state = inst.adopt_state(snapshot).cast();
            } else {
                let snapshot = inst.snapshot();
                inst.state(*state)?.snapshot = snapshot;
            }
            Ok(fmi2Status::OK)
        })
    }
}

fmi2_name!(set_fmu_state = set_fmu_state_as("fmi2SetFMUstate"; c: fmi2Component, state: fmi2FMUstate));

/// The shared implementation of [`set_fmu_state`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn set_fmu_state_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    state: fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::NOT_FATAL, |inst| {
            let snapshot = inst.state(state)?.snapshot.clone();
            inst.restore(&snapshot)?;
            Ok(fmi2Status::OK)
        })
    }
}

fmi2_name!(free_fmu_state = free_fmu_state_as("fmi2FreeFMUstate"; c: fmi2Component, state: *mut fmi2FMUstate));

/// The shared implementation of [`free_fmu_state`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn free_fmu_state_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::ANY, |inst| {
            if state.is_null() {
                return Err("FMUstate pointer is NULL".into());
            }
            if (*state).is_null() {
                return Ok(fmi2Status::OK);
            }
            inst.free_state(*state)?;
            *state = std::ptr::null_mut();
            Ok(fmi2Status::OK)
        })
    }
}

pub(crate) fn encode<M: FmuModel>(b: &StateBox<M>) -> Vec<u8> {
    let t = M::table();
    snapshot::encode(&b.snapshot, t.info.model_identifier, t.guid())
}

fmi2_name!(serialized_fmu_state_size = serialized_fmu_state_size_as("fmi2SerializedFMUstateSize"; c: fmi2Component, state: fmi2FMUstate, size: *mut usize));

/// The shared implementation of [`serialized_fmu_state_size`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn serialized_fmu_state_size_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::NOT_FATAL, |inst| {
            if size.is_null() {
                return Err("size pointer is NULL".into());
            }
            *size = encode(inst.state(state)?).len();
            Ok(fmi2Status::OK)
        })
    }
}

fmi2_name!(serialize_fmu_state = serialize_fmu_state_as("fmi2SerializeFMUstate"; c: fmi2Component, state: fmi2FMUstate, bytes: *mut fmi2Byte, size: usize));

/// The shared implementation of [`serialize_fmu_state`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn serialize_fmu_state_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::NOT_FATAL, |inst| {
            let data = encode(inst.state(state)?);
            if size < data.len() {
                return Err(format!(
                    "buffer of {size} bytes is too small; the state needs {} \
                 (ask fmi2SerializedFMUstateSize)",
                    data.len()
                ));
            }
            let out = slice_mut(bytes.cast::<u8>(), data.len(), "serializedState")?;
            out.copy_from_slice(&data);
            Ok(fmi2Status::OK)
        })
    }
}

fmi2_name!(deserialize_fmu_state = deserialize_fmu_state_as("fmi2DeSerializeFMUstate"; c: fmi2Component, bytes: *const fmi2Byte, size: usize, state: *mut fmi2FMUstate));

/// The shared implementation of [`deserialize_fmu_state`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn deserialize_fmu_state_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, func, phase::NOT_FATAL, |inst| {
            if state.is_null() {
                return Err("FMUstate pointer is NULL".into());
            }
            let data = slice(bytes.cast::<u8>(), size, "serializedState")?;
            let t = M::table();
            let snap: snapshot::Snapshot<M> =
                snapshot::decode(data, t.info.model_identifier, t.guid())?;
            if snap.phase == Phase::Fatal || !snap.time.is_finite() {
                return Err("serialized state is not a resumable state".into());
            }
            if snap.interface != inst.interface() {
                return Err(format!(
                    "serialized state is of a {} instance; this one runs {}",
                    snap.interface.name(),
                    inst.interface().name()
                ));
            }
            inst.check_settables(&snap.model)
                .map_err(|e| format!("serialized state is invalid: {e}"))?;
            snap.model
                .check_restored()
                .map_err(|e| format!("serialized state is invalid: {}", e.0))?;
            if (*state).is_null() {
                *state = inst.adopt_state(snap).cast();
            } else {
                inst.state(*state)?.snapshot = snap;
            }
            Ok(fmi2Status::OK)
        })
    }
}

/// # Safety
/// As for the guard.
pub unsafe fn get_directional_derivative<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(
            c,
            "fmi2GetDirectionalDerivative",
            phase::DIRECTIONAL,
            |_| Err("not supported (providesDirectionalDerivative=\"false\")".into()),
        )
    }
}

/// # Safety
/// As for the guard.
pub unsafe fn set_real_input_derivatives<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(c, "fmi2SetRealInputDerivatives", phase::SET, |_| {
            Err(
            "not supported (canInterpolateInputs=\"false\"): inputs are held constant over a step"
                .into(),
        )
        })
    }
}

/// # Safety
/// As for the guard.
pub unsafe fn get_real_output_derivatives<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe {
        guarded::<M>(
            c,
            "fmi2GetRealOutputDerivatives",
            phase::OUTPUT_DERIVATIVES,
            |_| Err("not supported (maxOutputDerivativeOrder=\"0\")".into()),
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
    unsafe { guarded::<M>(c, "fmi2DoStep", phase::STEP_COMPLETE, |i| i.do_step(t, h)) }
}

/// # Safety
/// As for the guard.
pub unsafe fn cancel_step<M: FmuModel>(c: fmi2Component) -> fmi2Status {
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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
    // SAFETY: the caller's contract (the FMI 2.0 argument types) is
    // forwarded to the guard; inside, pointers are dereferenced only after
    // their NULL checks, and arrays are read with the lengths given.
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

/// The shared implementation of [`set_time`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn set_time_as<M: FmuModel>(func: &'static str, c: fmi2Component, t: f64) -> fmi2Status {
    // SAFETY: forwarded contract; no pointer arguments besides `c`.
    unsafe { guarded::<M>(c, func, phase::EVENT_OR_CONTINUOUS, |i| i.set_time(t)) }
}

fmi2_name!(set_continuous_states = set_continuous_states_as("fmi2SetContinuousStates"; c: fmi2Component, x: *const f64, nx: usize));

/// The shared implementation of [`set_continuous_states`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn set_continuous_states_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
    x: *const f64,
    nx: usize,
) -> fmi2Status {
    // SAFETY: the caller's contract is forwarded; `x` is read through
    // `slice`, which checks NULL and the length.
    unsafe {
        guarded::<M>(c, func, phase::CONTINUOUS_TIME_MODE, |inst| {
            inst.set_continuous_states(slice(x, nx, "x")?)
        })
    }
}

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

/// The shared implementation of [`enter_event_mode`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn enter_event_mode_as<M: FmuModel>(func: &'static str, c: fmi2Component) -> fmi2Status {
    // SAFETY: forwarded contract; no pointer arguments besides `c`.
    unsafe {
        // Only from Continuous-Time Mode (FMI 2.0 §3.2.3, FMI 3.0 §3.2):
        // Event Mode is entered once per event.
        guarded::<M>(c, func, phase::CONTINUOUS_TIME_MODE, |i| {
            i.enter_event_mode()
        })
    }
}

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

/// The shared implementation of [`enter_continuous_time_mode`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn enter_continuous_time_mode_as<M: FmuModel>(
    func: &'static str,
    c: fmi2Component,
) -> fmi2Status {
    // SAFETY: forwarded contract; no pointer arguments besides `c`.
    unsafe {
        guarded::<M>(c, func, phase::EVENT_MODE, |i| {
            i.enter_continuous_time_mode()
        })
    }
}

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
