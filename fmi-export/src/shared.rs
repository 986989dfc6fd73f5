//! The calls both FMI versions make the same way, written once (as the
//! Reference-FMUs share `cosimulation.c` below `fmi2Functions.c` and
//! `fmi3Functions.c`): the guard every exported function runs in (the
//! instance check, the state machine, `catch_unwind`, the logged error), the
//! checked views of C arrays and strings, and each call whose meaning is
//! the same in both versions, as `<name>_as` taking the calling
//! function's name for its messages. [`crate::fmi2::functions`] (FMI 2.0) and
//! [`crate::fmi3::functions`] (FMI 3.0) give them their names; neither imports the
//! other.

use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::ffi::*;
use crate::handle::Handle;
use crate::instance::{CallResult, Instance};
use crate::model::FmuModel;
use crate::phase::{self, Mask, Phase};
use crate::snapshot::{self, StateBox};

/// The text of a panic payload.
pub(crate) fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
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
///
/// This is the one argument the exported functions' unsafe blocks cite:
/// each exported function is an `unsafe fn` whose caller gives the FMI
/// argument types (its `# Safety`), which covers `c` here; inside `body`,
/// every other pointer argument is read or written only through [`slice`],
/// [`slice_mut`] and [`text`], after their NULL checks and with the lengths
/// the caller gave (their own `# Safety` sections).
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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe { guarded::<M>(c, func, phase::INIT_MODE, |i| i.exit_initialization()) }
}

/// The shared implementation of [`terminate`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn terminate_as<M: FmuModel>(func: &'static str, c: fmi2Component) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe { guarded::<M>(c, func, phase::TERMINATE, |i| i.terminate()) }
}

/// The shared implementation of [`reset`] under `func`'s name (also the FMI 3.0
/// boundary's).
///
/// # Safety
/// As for the guard; pointer arguments as the FMI function's.
#[doc(hidden)]
pub unsafe fn reset_as<M: FmuModel>(func: &'static str, c: fmi2Component) -> fmi2Status {
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe { guarded::<M>(c, func, phase::NOT_FATAL, |i| i.reset()) }
}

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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, func, phase::GET, |inst| {
            let vr = slice(vr, n, "vr")?;
            let out = slice_mut(value, n, "value")?;
            inst.get_string(vr, out)
        })
    }
}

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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, func, phase::SET, |inst| {
            inst.set_real(slice(vr, n, "vr")?, slice(value, n, "value")?)
        })
    }
}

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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
    unsafe {
        guarded::<M>(c, func, phase::NOT_FATAL, |inst| {
            let snapshot = inst.state(state)?.snapshot.clone();
            inst.restore(&snapshot)?;
            Ok(fmi2Status::OK)
        })
    }
}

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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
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
    // SAFETY: the argument stated on `guarded` (this function's contract,
    // forwarded).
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
