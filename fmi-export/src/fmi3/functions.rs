//! The FMI 3.0 C boundary (Model Exchange and Co-Simulation) as generic
//! functions over a model, on the same [`Instance`] and the same checks as
//! FMI 2.0 (`crate::fmi2::functions`): what FMI 3.0 adds or spells differently is translated
//! here — instantiation per interface with a plain logger, initialization
//! with the experiment, typed getters and setters (`Int64` for
//! enumerations, one-byte Booleans, the independent variable `time`),
//! `fmi3DoStep`'s out-arguments, `fmi3UpdateDiscreteStates`, variable
//! dependencies from the ModelStructure, Configuration Mode for the
//! structural parameters (`UInt64`) and the state arrays they size.
//! Scheduled Execution, clocks, reconfiguration, derivatives of outputs and
//! the types our models do not use are refused with fmi3Error and a log line.
//! [`crate::export_fmu3!`] emits the `extern "C"` symbols.
//!
//! Over 700 lines on purpose: one cohesive thing, one body per function of
//! `fmi3Functions.h` (as `fmi2/functions.rs` holds FMI 2.0's), each a few lines
//! over `shared` and the instance.

use std::ffi::{c_char, c_int};
use std::panic::catch_unwind;

use crate::ffi::*;
use crate::handle::Handle;
use crate::instance::{CallResult, Instance};
use crate::logger::Logger;
use crate::model::{FmuModel, Interface};
use crate::phase;
use crate::shared::{self, guarded, slice, slice_mut, text};
use crate::table::Access;
use crate::table::TIME_VR;

pub fn get_version() -> *const c_char {
    c"3.0".as_ptr()
}

fn yes(b: fmi3Boolean) -> bool {
    b != FMI3_FALSE
}

fn byte(b: bool) -> fmi3Boolean {
    if b {
        FMI3_TRUE
    } else {
        FMI3_FALSE
    }
}

/// The common part of both instantiation functions.
///
/// # Safety
/// Pointer arguments must be NULL or valid for their FMI 3.0 types.
#[allow(clippy::too_many_arguments)]
unsafe fn instantiate<M: FmuModel>(
    func: &str,
    interface: Interface,
    instance_name: fmi3String,
    token: fmi3String,
    resource_path: fmi3String,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    refuse: Option<String>,
) -> fmi3Instance {
    // SAFETY: the strings are read only through `text`, which checks NULL.
    let result = catch_unwind(|| unsafe {
        let name = text(instance_name, "instanceName")
            .ok()
            .filter(|n| !n.is_empty());
        let logger = Logger::new3(
            log_message,
            environment,
            name.unwrap_or("(unnamed)"),
            yes(logging_on),
        );
        let fail = |msg: String| {
            logger.log(fmi2Status::Error, &format!("{func}: {msg}"));
            std::ptr::null_mut()
        };
        if name.is_none() {
            return fail("instanceName is NULL or empty".into());
        }
        if let Some(why) = refuse {
            return fail(why);
        }
        let expected = M::table().instantiation_token();
        match text(token, "instantiationToken") {
            Ok(t) if t == expected => {}
            Ok(t) => {
                return fail(format!(
                    "instantiationToken {t} does not match this FMU's {expected}: the \
                     modelDescription.xml and the binary are from different builds"
                ))
            }
            Err(e) => return fail(e),
        }
        // FMI 3.0 passes a native path (with a trailing separator), not a URI.
        let resources = text(resource_path, "resourcePath")
            .ok()
            .filter(|p| !p.is_empty())
            .map(std::path::PathBuf::from);
        let mut inst = Instance::<M>::new(logger, resources, interface);
        inst.fmi3 = true;
        Handle::create(inst)
    });
    result.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// As for the FMI 3.0 function: pointers NULL or valid.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_model_exchange<M: FmuModel>(
    instance_name: fmi3String,
    token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    // SAFETY: forwarded contract.
    unsafe {
        instantiate::<M>(
            "fmi3InstantiateModelExchange",
            Interface::ModelExchange,
            instance_name,
            token,
            resource_path,
            logging_on,
            environment,
            log_message,
            None,
        )
    }
}

/// # Safety
/// As for the FMI 3.0 function: pointers NULL or valid.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: FmuModel>(
    instance_name: fmi3String,
    token: fmi3String,
    resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    event_mode_used: fmi3Boolean,
    _early_return_allowed: fmi3Boolean,
    _required: *const fmi3ValueReference,
    n_required: usize,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _intermediate_update: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    let refuse = if yes(event_mode_used) {
        Some("eventModeUsed = true: this FMU declares hasEventMode=\"false\" (it has no events in Co-Simulation)".into())
    } else if n_required > 0 {
        Some(format!(
            "{n_required} requiredIntermediateVariables: this FMU declares providesIntermediateUpdate=\"false\""
        ))
    } else {
        None
    };
    // SAFETY: forwarded contract.
    unsafe {
        instantiate::<M>(
            "fmi3InstantiateCoSimulation",
            Interface::CoSimulation,
            instance_name,
            token,
            resource_path,
            logging_on,
            environment,
            log_message,
            refuse,
        )
    }
}

/// Scheduled Execution is not offered: NULL, with the reason logged.
///
/// # Safety
/// As for the FMI 3.0 function: pointers NULL or valid.
pub unsafe fn instantiate_scheduled_execution<M: FmuModel>(
    instance_name: fmi3String,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    // SAFETY: `text` checks NULL; the logger is the importer's.
    let name = unsafe { text(instance_name, "instanceName") }.unwrap_or("(unnamed)");
    Logger::new3(log_message, environment, name, true).log(
        fmi2Status::Error,
        "fmi3InstantiateScheduledExecution: this FMU offers Model Exchange and Co-Simulation, \
         not Scheduled Execution",
    );
    std::ptr::null_mut()
}

/// # Safety
/// As for the guard.
pub unsafe fn enter_initialization_mode<M: FmuModel>(
    c: fmi3Instance,
    tolerance_defined: fmi3Boolean,
    tolerance: f64,
    start: f64,
    stop_defined: fmi3Boolean,
    stop: f64,
) -> fmi3Status {
    // SAFETY: forwarded contract; no pointers besides `c`.
    unsafe {
        guarded::<M>(
            c,
            "fmi3EnterInitializationMode",
            phase::INSTANTIATED,
            |inst| {
                inst.setup_experiment(
                    yes(tolerance_defined).then_some(tolerance),
                    start,
                    yes(stop_defined).then_some(stop),
                )?;
                inst.enter_initialization()
            },
        )
    }
}

/// A refusal of a function this FMU does not support, with the reason.
///
/// # Safety
/// As for the guard.
pub unsafe fn unsupported<M: FmuModel>(
    c: fmi3Instance,
    func: &'static str,
    why: &'static str,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    unsafe { guarded::<M>(c, func, phase::ANY, |_| Err(why.into())) }
}

/// `fmi3GetDirectionalDerivative` (FMI 3.0 §2.2.11): one seed per known
/// value, one sensitivity per unknown value (an array counts its
/// elements; the instance checks the counts).
///
/// # Safety
/// As for the guard; each array must hold the count paired with it.
pub unsafe fn get_directional_derivative<M: FmuModel>(
    c: fmi3Instance,
    (unknowns, n_unknowns): (*const u32, usize),
    (knowns, n_knowns): (*const u32, usize),
    (seed, n_seed): (*const f64, usize),
    (sensitivity, n_sensitivity): (*mut f64, usize),
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`/`slice_mut`.
    unsafe {
        guarded::<M>(
            c,
            "fmi3GetDirectionalDerivative",
            phase::DIRECTIONAL,
            |inst| {
                inst.directional_derivative(
                    slice(unknowns, n_unknowns, "unknowns")?,
                    slice(knowns, n_knowns, "knowns")?,
                    slice(seed, n_seed, "seed")?,
                    slice_mut(sensitivity, n_sensitivity, "sensitivity")?,
                )
            },
        )
    }
}

/// Scalars only: `nValues` must equal `nValueReferences`.
fn scalar_count(n_vr: usize, n_values: usize) -> Result<(), String> {
    if n_vr == n_values {
        Ok(())
    } else {
        Err(format!(
            "nValues is {n_values} for {n_vr} value references of scalar variables"
        ))
    }
}

/// `fmi3GetOutputDerivatives` (FMI 3.0 §2.2.12): first derivatives of
/// scalar Real outputs (the same checks as FMI 2.0's
/// fmi2GetRealOutputDerivatives).
///
/// # Safety
/// As for the guard; arrays must hold their counts.
pub unsafe fn get_output_derivatives<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    orders: *const i32,
    values: *mut f64,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`/`slice_mut`.
    unsafe {
        guarded::<M>(
            c,
            "fmi3GetOutputDerivatives",
            phase::OUTPUT_DERIVATIVES,
            |inst| {
                scalar_count(n_vr, n_values)?;
                let vrs = slice(vrs, n_vr, "valueReferences")?;
                let orders = slice(orders, n_vr, "orders")?;
                inst.get_output_rates(vrs, orders, slice_mut(values, n_values, "values")?)
            },
        )
    }
}

/// `fmi3EnterConfigurationMode`: from Instantiated, if the model has
/// structural parameters.
///
/// # Safety
/// As for the guard.
pub unsafe fn enter_configuration_mode<M: FmuModel>(c: fmi3Instance) -> fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guarded::<M>(
            c,
            "fmi3EnterConfigurationMode",
            phase::INSTANTIATED,
            |inst| inst.enter_configuration(),
        )
    }
}

/// `fmi3ExitConfigurationMode`: the model checks its structural parameters.
///
/// # Safety
/// As for the guard.
pub unsafe fn exit_configuration_mode<M: FmuModel>(c: fmi3Instance) -> fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        guarded::<M>(
            c,
            "fmi3ExitConfigurationMode",
            phase::CONFIGURATION,
            |inst| inst.exit_configuration(),
        )
    }
}

/// The number of values the value references stand for now: one per
/// scalar, the current size of each state array.
fn value_count<M: FmuModel>(inst: &Instance<M>, vrs: &[u32]) -> usize {
    let table = M::table();
    vrs.iter()
        .map(|&vr| match table.array_by_vr3(vr) {
            Some((k, _)) => inst.array_len(k),
            None => 1,
        })
        .sum()
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn get_float64<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *mut f64,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`/`slice_mut`.
    unsafe {
        guarded::<M>(c, "fmi3GetFloat64", phase::GET, |inst| {
            let vrs = slice(vrs, n_vr, "valueReferences")?;
            let table = M::table();
            let special = |vr: &u32| *vr == TIME_VR || table.array_by_vr3(*vr).is_some();
            if !vrs.iter().any(special) {
                scalar_count(n_vr, n_values)?;
                return inst.get_real(vrs, slice_mut(values, n_values, "values")?);
            }
            let needed = value_count(inst, vrs);
            if needed != n_values {
                return Err(format!(
                    "nValues is {n_values}; these {n_vr} value references hold {needed} values \
                     now (arrays count their elements, sized by the structural parameters)"
                ));
            }
            let out = slice_mut(values, n_values, "values")?;
            // Check every scalar first, so that a bad one writes nothing.
            for vr in vrs.iter().filter(|v| !special(v)) {
                inst.check_real(*vr)?;
            }
            let mut at = 0;
            for &vr in vrs {
                if vr == TIME_VR {
                    out[at] = inst.time();
                    at += 1;
                } else if let Some((k, derivative)) = table.array_by_vr3(vr) {
                    let n = inst.array_len(k);
                    inst.get_array(k, derivative, &mut out[at..at + n])?;
                    at += n;
                } else {
                    inst.get_real(&[vr], &mut out[at..at + 1])?;
                    at += 1;
                }
            }
            Ok(fmi2Status::OK)
        })
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn set_float64<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *const f64,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`.
    unsafe {
        guarded::<M>(c, "fmi3SetFloat64", phase::SET, |inst| {
            let vrs = slice(vrs, n_vr, "valueReferences")?;
            if vrs.contains(&TIME_VR) {
                return Err(
                    "time is the independent variable: set it with fmi3SetTime (Model \
                            Exchange) or let fmi3DoStep advance it"
                        .into(),
                );
            }
            let table = M::table();
            if let Some((k, d)) = vrs.iter().find_map(|&vr| table.array_by_vr3(vr)) {
                let a = &table.arrays[k];
                return Err(if d {
                    format!("der({}) is computed by the model and cannot be set", a.name)
                } else {
                    format!(
                        "{} is a continuous-state array (initial=\"calculated\"): Model \
                         Exchange sets it with fmi3SetContinuousStates",
                        a.name
                    )
                });
            }
            scalar_count(n_vr, n_values)?;
            inst.set_real(vrs, slice(values, n_values, "values")?)
        })
    }
}

/// How FMI 3.0 types an Integer of the table.
#[derive(Clone, Copy, PartialEq, Eq)]
enum IntKind {
    Int32,
    /// An enumeration, accessed as Int64 (FMI 3.0 §2.4.7.5).
    Enumeration,
    /// A structural parameter.
    UInt64,
}

impl IntKind {
    fn of<M>(v: &crate::table::Var<M>) -> IntKind {
        if v.structural {
            IntKind::UInt64
        } else if v.enumeration.is_some() {
            IntKind::Enumeration
        } else {
            IntKind::Int32
        }
    }

    fn name(self) -> &'static str {
        match self {
            IntKind::Int32 => "an Int32 (fmi3Get/SetInt32)",
            IntKind::Enumeration => "an Enumeration (fmi3Get/SetInt64)",
            IntKind::UInt64 => "a UInt64 structural parameter (fmi3Get/SetUInt64)",
        }
    }
}

/// A value reference of another integer kind than the function's is refused.
fn check_integer_kind<M: FmuModel>(vrs: &[u32], kind: IntKind) -> Result<(), String> {
    for &vr in vrs {
        if let Some(v) = M::table().by_value_reference(vr) {
            if matches!(v.access, Access::Integer { .. }) && IntKind::of(v) != kind {
                return Err(format!(
                    "value reference {vr} ({}) is {}",
                    v.name,
                    IntKind::of(v).name()
                ));
            }
        }
    }
    Ok(())
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn get_int32<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *mut i32,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`/`slice_mut`.
    unsafe {
        guarded::<M>(c, "fmi3GetInt32", phase::GET, |inst| {
            scalar_count(n_vr, n_values)?;
            let vrs = slice(vrs, n_vr, "valueReferences")?;
            check_integer_kind::<M>(vrs, IntKind::Int32)?;
            inst.get_integer(vrs, slice_mut(values, n_values, "values")?, |v| v)
        })
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn set_int32<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *const i32,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`.
    unsafe {
        guarded::<M>(c, "fmi3SetInt32", phase::SET, |inst| {
            scalar_count(n_vr, n_values)?;
            let vrs = slice(vrs, n_vr, "valueReferences")?;
            check_integer_kind::<M>(vrs, IntKind::Int32)?;
            inst.set_integer(vrs, slice(values, n_values, "values")?, Some)
        })
    }
}

/// An integer getter of a wider FMI 3.0 type than the table's Integers
/// (`Int64` for enumerations, `UInt64` for structural parameters).
///
/// # Safety
/// As for the guard; arrays must hold the lengths given.
#[allow(clippy::too_many_arguments)]
unsafe fn get_wide<M: FmuModel, T: Copy>(
    c: fmi3Instance,
    func: &'static str,
    mask: phase::Mask,
    kind: IntKind,
    vrs: *const u32,
    n_vr: usize,
    values: *mut T,
    n_values: usize,
    widen: fn(i32) -> T,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`/`slice_mut`.
    unsafe {
        guarded::<M>(c, func, mask, |inst| {
            scalar_count(n_vr, n_values)?;
            let vrs = slice(vrs, n_vr, "valueReferences")?;
            check_integer_kind::<M>(vrs, kind)?;
            inst.get_integer(vrs, slice_mut(values, n_values, "values")?, widen)
        })
    }
}

/// The setter of [`get_wide`]'s types: a value outside the Integers'
/// range is refused before anything is set (by `Instance::set_integer`).
///
/// # Safety
/// As for the guard; arrays must hold the lengths given.
#[allow(clippy::too_many_arguments)]
unsafe fn set_wide<M: FmuModel, T: Copy + std::fmt::Display>(
    c: fmi3Instance,
    func: &'static str,
    mask: phase::Mask,
    kind: IntKind,
    vrs: *const u32,
    n_vr: usize,
    values: *const T,
    n_values: usize,
    narrow: fn(T) -> Option<i32>,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`.
    unsafe {
        guarded::<M>(c, func, mask, |inst| {
            scalar_count(n_vr, n_values)?;
            let vrs = slice(vrs, n_vr, "valueReferences")?;
            check_integer_kind::<M>(vrs, kind)?;
            inst.set_integer(vrs, slice(values, n_values, "values")?, narrow)
        })
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn get_int64<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *mut i64,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        get_wide::<M, i64>(
            c,
            "fmi3GetInt64",
            phase::GET,
            IntKind::Enumeration,
            vrs,
            n_vr,
            values,
            n_values,
            i64::from,
        )
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn set_int64<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *const i64,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        set_wide::<M, i64>(
            c,
            "fmi3SetInt64",
            phase::SET,
            IntKind::Enumeration,
            vrs,
            n_vr,
            values,
            n_values,
            |v| i32::try_from(v).ok(),
        )
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn get_uint64<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *mut u64,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract. Structural parameters have min >= 0
    // (checked by the table), so the widening never clamps a real value.
    unsafe {
        get_wide::<M, u64>(
            c,
            "fmi3GetUInt64",
            phase::GET_OR_CONFIGURE,
            IntKind::UInt64,
            vrs,
            n_vr,
            values,
            n_values,
            |v| u64::try_from(v).unwrap_or(0),
        )
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn set_uint64<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *const u64,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        set_wide::<M, u64>(
            c,
            "fmi3SetUInt64",
            phase::SET_OR_CONFIGURE,
            IntKind::UInt64,
            vrs,
            n_vr,
            values,
            n_values,
            |v| i32::try_from(v).ok(),
        )
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn get_boolean<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *mut fmi3Boolean,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`/`slice_mut`.
    unsafe {
        guarded::<M>(c, "fmi3GetBoolean", phase::GET, |inst| {
            scalar_count(n_vr, n_values)?;
            let vrs = slice(vrs, n_vr, "valueReferences")?;
            let out = slice_mut(values, n_values, "values")?;
            let mut wide = vec![0; vrs.len()];
            let status = inst.get_boolean(vrs, &mut wide)?;
            for (o, v) in out.iter_mut().zip(wide) {
                *o = byte(v != 0);
            }
            Ok(status)
        })
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn set_boolean<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *const fmi3Boolean,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice`.
    unsafe {
        guarded::<M>(c, "fmi3SetBoolean", phase::SET, |inst| {
            scalar_count(n_vr, n_values)?;
            let vrs = slice(vrs, n_vr, "valueReferences")?;
            let wide: Vec<i32> = slice(values, n_values, "values")?
                .iter()
                .map(|&b| i32::from(yes(b)))
                .collect();
            inst.set_boolean(vrs, &wide)
        })
    }
}

/// Strings are scalars: FMI 3.0's `nValues` must equal `nValueReferences`
/// before the FMI 2.0 implementation `call` runs.
///
/// # Safety
/// As for the guard; `call` forwards the caller's arrays.
unsafe fn scalar_strings<M: FmuModel>(
    c: fmi3Instance,
    func: &'static str,
    n_vr: usize,
    n_values: usize,
    call: impl FnOnce() -> fmi3Status,
) -> fmi3Status {
    if n_vr == n_values {
        return call();
    }
    // SAFETY: forwarded contract.
    unsafe {
        unsupported::<M>(
            c,
            func,
            "nValues differs from nValueReferences; every variable is a scalar",
        )
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn get_string<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *mut fmi3String,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract (same argument types as FMI 2.0).
    unsafe {
        scalar_strings::<M>(c, "fmi3GetString", n_vr, n_values, || {
            shared::get_string_as::<M>("fmi3GetString", c, vrs, n_vr, values)
        })
    }
}

/// # Safety
/// As for the guard; arrays must hold the lengths given.
pub unsafe fn set_string<M: FmuModel>(
    c: fmi3Instance,
    vrs: *const u32,
    n_vr: usize,
    values: *const fmi3String,
    n_values: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract (same argument types as FMI 2.0).
    unsafe {
        scalar_strings::<M>(c, "fmi3SetString", n_vr, n_values, || {
            shared::set_string_as::<M>("fmi3SetString", c, vrs, n_vr, values)
        })
    }
}

/// A getter or setter of a type this model has no variables of: no value
/// reference is valid (an empty call succeeds).
///
/// # Safety
/// As for the guard; `vrs` must hold `n_vr` values.
pub unsafe fn no_such_type<M: FmuModel>(
    c: fmi3Instance,
    func: &'static str,
    vrs: *const u32,
    n_vr: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; `vrs` through `slice`.
    unsafe {
        guarded::<M>(c, func, phase::ANY, |_| {
            let vrs = slice(vrs, n_vr, "valueReferences")?;
            match vrs.first() {
                None => Ok(fmi2Status::OK),
                Some(vr) => Err(format!(
                    "value reference {vr} is not a variable of this type (this FMU has only \
                     Float64, Int32, Enumeration, Boolean and String variables)"
                )),
            }
        })
    }
}

/// The knowns `vr` depends on directly, as value references (ascending):
/// the declared ones, or every input and state when none are declared. A
/// variable that is not an output or a derivative depends on nothing.
/// Arrays are knowns as a whole (FMI 3.0 element index 0).
fn knowns_of<M: FmuModel>(depends_on: &Option<Vec<&'static str>>) -> Vec<u32> {
    let table = M::table();
    let mut vrs: Vec<u32> = match depends_on {
        Some(names) => names.iter().map(|n| table.known_vr3(n)).collect(),
        // Every known: inputs, states and the independent variable.
        None => table
            .vars
            .iter()
            .filter(|k| k.causality == model_description::Causality::Input || k.state.is_some())
            .map(|k| table.known_vr3(k.name))
            .chain([TIME_VR])
            .collect(),
    };
    vrs.sort_unstable();
    vrs.dedup();
    vrs
}

/// The dependencies of `vr` as (element of the dependent, independent,
/// element of the independent): an array dependent lists its elements
/// (1-based, row by row, at the current size), each on the same knowns.
fn dependencies_of<M: FmuModel>(
    inst: &Instance<M>,
    vr: u32,
) -> Result<Vec<(usize, u32, usize)>, String> {
    let table = M::table();
    if vr == TIME_VR {
        return Ok(vec![]);
    }
    if let Some((k, derivative)) = table.array_by_vr3(vr) {
        if !derivative {
            return Ok(vec![]);
        }
        // The derivative of an array state: every element on every known
        // its scalar elements declare (all the same).
        let knowns = knowns_of::<M>(&table.array_derivative_element(k).depends_on);
        return Ok((1..=inst.array_len(k))
            .flat_map(|e| knowns.iter().map(move |&kv| (e, kv, 0)))
            .collect());
    }
    let v = inst.var3(vr)?;
    let unknown = v.causality == model_description::Causality::Output || v.is_derivative();
    if !unknown {
        return Ok(vec![]);
    }
    Ok(knowns_of::<M>(&v.depends_on)
        .into_iter()
        .map(|kv| (0, kv, 0))
        .collect())
}

/// # Safety
/// As for the guard; `n` must be writable.
pub unsafe fn get_number_of_variable_dependencies<M: FmuModel>(
    c: fmi3Instance,
    vr: u32,
    n: *mut usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; `n` written after its NULL check.
    unsafe {
        guarded::<M>(
            c,
            "fmi3GetNumberOfVariableDependencies",
            phase::NOT_FATAL,
            |inst| {
                if n.is_null() {
                    return Err("nDependencies pointer is NULL".into());
                }
                *n = dependencies_of::<M>(inst, vr)?.len();
                Ok(fmi2Status::OK)
            },
        )
    }
}

/// # Safety
/// As for the guard; the four arrays must hold `n` elements.
pub unsafe fn get_variable_dependencies<M: FmuModel>(
    c: fmi3Instance,
    dependent: u32,
    element_of_dependent: *mut usize,
    independents: *mut u32,
    element_of_independents: *mut usize,
    kinds: *mut c_int,
    n: usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; arrays through `slice_mut`.
    unsafe {
        guarded::<M>(c, "fmi3GetVariableDependencies", phase::NOT_FATAL, |inst| {
            let deps = dependencies_of::<M>(inst, dependent)?;
            if n != deps.len() {
                return Err(format!(
                    "nDependencies is {n}; value reference {dependent} has {} (ask \
                     fmi3GetNumberOfVariableDependencies)",
                    deps.len()
                ));
            }
            let e1 = slice_mut(element_of_dependent, n, "elementIndicesOfDependent")?;
            let ind = slice_mut(independents, n, "independents")?;
            let e2 = slice_mut(element_of_independents, n, "elementIndicesOfIndependents")?;
            let k = slice_mut(kinds, n, "dependencyKinds")?;
            for (i, &(de, kv, ke)) in deps.iter().enumerate() {
                // Element index 0: a scalar, or the whole array.
                e1[i] = de;
                ind[i] = kv;
                e2[i] = ke;
                k[i] = FMI3_DEPENDENT;
            }
            Ok(fmi2Status::OK)
        })
    }
}

/// # Safety
/// As for the guard; the out-pointers must be writable.
#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<M: FmuModel>(
    c: fmi3Instance,
    t: f64,
    h: f64,
    _no_set_prior: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut f64,
) -> fmi3Status {
    // SAFETY: forwarded contract; every out-pointer is checked before any
    // write.
    unsafe {
        guarded::<M>(c, "fmi3DoStep", phase::STEP_COMPLETE, |inst| {
            if event_handling_needed.is_null()
                || terminate_simulation.is_null()
                || early_return.is_null()
                || last_successful_time.is_null()
            {
                return Err(
                    "an out-argument pointer (eventHandlingNeeded, terminateSimulation, \
                            earlyReturn or lastSuccessfulTime) is NULL"
                        .into(),
                );
            }
            let result = inst.do_step(t, h);
            // No events in Co-Simulation, never an early return; the time
            // reached is the end of the step or, after a failure, the start.
            *event_handling_needed = FMI3_FALSE;
            *terminate_simulation = FMI3_FALSE;
            *early_return = FMI3_FALSE;
            *last_successful_time = inst.time();
            result
        })
    }
}

/// # Safety
/// As for the guard; the out-pointers must be writable.
pub unsafe fn update_discrete_states<M: FmuModel>(
    c: fmi3Instance,
    needs_update: *mut fmi3Boolean,
    terminate: *mut fmi3Boolean,
    nominals_changed: *mut fmi3Boolean,
    values_changed: *mut fmi3Boolean,
    next_defined: *mut fmi3Boolean,
    next_time: *mut f64,
) -> fmi3Status {
    // SAFETY: forwarded contract; every out-pointer is checked before any
    // write.
    unsafe {
        guarded::<M>(c, "fmi3UpdateDiscreteStates", phase::EVENT_MODE, |inst| {
            if [
                needs_update,
                terminate,
                nominals_changed,
                values_changed,
                next_defined,
            ]
            .iter()
            .any(|p| p.is_null())
                || next_time.is_null()
            {
                return Err("an out-argument pointer is NULL".into());
            }
            let (u, next) = inst.new_discrete_states()?;
            *needs_update = byte(u.new_discrete_states_needed);
            *terminate = byte(u.terminate_simulation);
            *nominals_changed = byte(u.nominals_of_continuous_states_changed);
            *values_changed = byte(u.values_of_continuous_states_changed);
            *next_defined = byte(next.is_some());
            *next_time = next.unwrap_or(0.0);
            Ok(fmi2Status::OK)
        })
    }
}

/// # Safety
/// As for the guard; both out-pointers must be writable.
pub unsafe fn completed_integrator_step<M: FmuModel>(
    c: fmi3Instance,
    _no_set_prior: fmi3Boolean,
    enter_event_mode: *mut fmi3Boolean,
    terminate: *mut fmi3Boolean,
) -> fmi3Status {
    // SAFETY: forwarded contract; both written after their NULL checks.
    unsafe {
        guarded::<M>(
            c,
            "fmi3CompletedIntegratorStep",
            phase::CONTINUOUS_TIME_MODE,
            |inst| {
                if enter_event_mode.is_null() || terminate.is_null() {
                    return Err("enterEventMode or terminateSimulation pointer is NULL".into());
                }
                let (event, stop) = inst.completed_integrator_step()?;
                *enter_event_mode = byte(event);
                *terminate = byte(stop);
                Ok(fmi2Status::OK)
            },
        )
    }
}

/// The ME vector functions under their FMI 3.0 names.
///
/// # Safety
/// As for the guard; `out` must hold `n` values.
unsafe fn me_vector<M: FmuModel>(
    c: fmi3Instance,
    func: &'static str,
    out: *mut f64,
    n: usize,
    body: fn(&mut Instance<M>, &mut [f64]) -> CallResult,
) -> fmi3Status {
    let mask = if func == "fmi3GetNominalsOfContinuousStates" {
        phase::ME_NOMINALS
    } else {
        phase::ME_GET
    };
    // SAFETY: forwarded contract; `out` through `slice_mut`.
    unsafe {
        guarded::<M>(c, func, mask, |inst| {
            body(inst, slice_mut(out, n, "values")?)
        })
    }
}

/// `fmi3GetNumberOfContinuousStates` / `fmi3GetNumberOfEventIndicators`.
///
/// # Safety
/// As for the guard; `n` must be writable.
pub unsafe fn get_count<M: FmuModel>(
    c: fmi3Instance,
    func: &'static str,
    n: *mut usize,
    count: fn(&Instance<M>) -> usize,
) -> fmi3Status {
    // SAFETY: forwarded contract; `n` written after its NULL check.
    unsafe {
        guarded::<M>(c, func, phase::NOT_FATAL, |inst| {
            if n.is_null() {
                return Err("count pointer is NULL".into());
            }
            *n = count(inst);
            Ok(fmi2Status::OK)
        })
    }
}

macro_rules! me_vector_fn {
    ($name:ident, $func:literal, $method:ident) => {
        /// # Safety
        /// As for the guard; the array must hold `n` values.
        pub unsafe fn $name<M: FmuModel>(c: fmi3Instance, out: *mut f64, n: usize) -> fmi3Status {
            // SAFETY: forwarded contract.
            unsafe { me_vector::<M>(c, $func, out, n, |i, o| i.$method(o)) }
        }
    };
}

me_vector_fn!(
    get_continuous_state_derivatives,
    "fmi3GetContinuousStateDerivatives",
    get_derivatives
);
me_vector_fn!(
    get_event_indicators,
    "fmi3GetEventIndicators",
    get_event_indicators
);
me_vector_fn!(
    get_continuous_states,
    "fmi3GetContinuousStates",
    get_continuous_states
);
me_vector_fn!(
    get_nominals_of_continuous_states,
    "fmi3GetNominalsOfContinuousStates",
    get_nominals
);
