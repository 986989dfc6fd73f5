//! The FMI 2.0 importer: its function tables, the variadic logger shim and
//! memory callbacks it hands the FMU, and instantiation. The calls on a
//! live instance go through [`Api2`] from the facade ([`super::slave`]).

use std::ffi::{c_char, c_int, c_void, CString};
use std::path::Path;

use super::archive::FmuArchive;
use super::common::{
    deliver, fmi_functions, resource_uri, returned_text, Interface, LogSink, Verbosity,
};
use crate::error::{fail, Context, Result};
use fmi_ctypes::fmi2::*;
use fmi_ctypes::*;

extern "C" {
    /// The variadic logger in csrc/logger.c.
    fn cosim_engine_fmi2_logger(
        env: fmi2ComponentEnvironment,
        instance: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    );
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

/// `allocateMemory` for the FMU: C's calloc.
unsafe extern "C" fn allocate(n: usize, size: usize) -> *mut c_void {
    // SAFETY: calloc accepts any sizes (it returns NULL when it cannot).
    unsafe { calloc(n, size) }
}

/// `freeMemory` for the FMU: C's free.
///
/// # Safety
/// `p` is NULL or came from `allocate`.
unsafe extern "C" fn release(p: *mut c_void) {
    // SAFETY: the caller's contract.
    unsafe { free(p) }
}

/// Called by the C shim with the formatted message.
#[no_mangle]
unsafe extern "C" fn cosim_engine_fmi2_log_sink(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: the shim passes the environment the FMU was given and the
    // FMU's strings (see `deliver`).
    unsafe { deliver(env, Some(instance), status, category, message) }
}

fmi_functions! {
    /// The FMI 2.0 functions of both interfaces the master calls. The
    /// optional ones are only needed in rare situations (a step that returns
    /// fmi2Discard), and some exporters leave them out; fmi2DoStep is
    /// required of a Co-Simulation instance only.
    struct Functions {
        get_types_platform: "fmi2GetTypesPlatform": fmi2GetTypesPlatformTYPE,
        get_version: "fmi2GetVersion": fmi2GetVersionTYPE,
        set_debug_logging: "fmi2SetDebugLogging": fmi2SetDebugLoggingTYPE,
        instantiate: "fmi2Instantiate": fmi2InstantiateTYPE,
        free_instance: "fmi2FreeInstance": fmi2FreeInstanceTYPE,
        setup_experiment: "fmi2SetupExperiment": fmi2SetupExperimentTYPE,
        enter_initialization_mode: "fmi2EnterInitializationMode": fmi2EnterInitializationModeTYPE,
        exit_initialization_mode: "fmi2ExitInitializationMode": fmi2ExitInitializationModeTYPE,
        terminate: "fmi2Terminate": fmi2TerminateTYPE,
        get_real: "fmi2GetReal": fmi2GetRealTYPE,
        get_integer: "fmi2GetInteger": fmi2GetIntegerTYPE,
        get_boolean: "fmi2GetBoolean": fmi2GetBooleanTYPE,
        set_real: "fmi2SetReal": fmi2SetRealTYPE,
        set_integer: "fmi2SetInteger": fmi2SetIntegerTYPE,
        set_boolean: "fmi2SetBoolean": fmi2SetBooleanTYPE,
        set_string: "fmi2SetString": fmi2SetStringTYPE,
        get_string: "fmi2GetString": fmi2GetStringTYPE;
        optional:
        do_step: "fmi2DoStep": fmi2DoStepTYPE,
        get_real_status: "fmi2GetRealStatus": fmi2GetRealStatusTYPE,
        get_boolean_status: "fmi2GetBooleanStatus": fmi2GetBooleanStatusTYPE,
    }
}

fmi_functions! {
    /// The Model Exchange functions (FMI 2.0 §3.2), all required of an
    /// instance imported as Model Exchange.
    struct MeFunctions {
        set_time: "fmi2SetTime": fmi2SetTimeTYPE,
        set_continuous_states: "fmi2SetContinuousStates": fmi2SetContinuousStatesTYPE,
        get_continuous_states: "fmi2GetContinuousStates": fmi2GetContinuousStatesTYPE,
        get_derivatives: "fmi2GetDerivatives": fmi2GetDerivativesTYPE,
        get_event_indicators: "fmi2GetEventIndicators": fmi2GetEventIndicatorsTYPE,
        get_nominals: "fmi2GetNominalsOfContinuousStates": fmi2GetNominalsOfContinuousStatesTYPE,
        enter_event_mode: "fmi2EnterEventMode": fmi2EnterEventModeTYPE,
        new_discrete_states: "fmi2NewDiscreteStates": fmi2NewDiscreteStatesTYPE,
        enter_continuous_time_mode: "fmi2EnterContinuousTimeMode": fmi2EnterContinuousTimeModeTYPE,
        completed_integrator_step: "fmi2CompletedIntegratorStep": fmi2CompletedIntegratorStepTYPE;
        optional:
    }
}

/// The FMI 2.0 side of an instance.
pub(crate) struct Api2 {
    pub(super) f: Functions,
    /// Present for a Model Exchange instance.
    pub(super) me: Option<MeFunctions>,
    /// Owned; freed after fmi2FreeInstance.
    pub(super) callbacks: *mut fmi2CallbackFunctions,
}

/// The FMI 2.0 functions and the instance.
pub(super) fn instantiate(
    lib: &libloading::Library,
    lib_path: &Path,
    archive: &FmuArchive,
    name: &str,
    verbosity: Verbosity,
    interface: Interface,
    sink: &LogSink,
) -> Result<(Api2, fmi2Component)> {
    let md = &archive.description;
    // SAFETY: an FMI 2.0 library (its description says so).
    let f =
        unsafe { Functions::load(lib, lib_path) }.with_context(|| format!("instance {name}"))?;
    let me = match interface {
        Interface::CoSimulation => {
            if f.do_step.is_none() {
                fail!(
                    Fmu,
                    "instance {name}: {}: the shared library does not export fmi2DoStep",
                    lib_path.display()
                );
            }
            None
        }
        // SAFETY: as above.
        Interface::ModelExchange => Some(
            unsafe { MeFunctions::load(lib, lib_path) }
                .with_context(|| format!("instance {name}"))?,
        ),
    };
    // SAFETY: FMI 2.0 prototypes; the result may be NULL (checked).
    let version = unsafe { returned_text((f.get_version)(), "fmi2GetVersion", name) }?;
    if !version.starts_with("2.") {
        fail!(
            Fmu,
            "instance {name}: fmi2GetVersion returned {version:?}, not 2.0"
        );
    }
    // SAFETY: as above.
    let platform =
        unsafe { returned_text((f.get_types_platform)(), "fmi2GetTypesPlatform", name) }?;
    if platform != "default" {
        fail!(
            Fmu,
            "instance {name}: fmi2GetTypesPlatform returned {platform:?}, not \"default\""
        );
    }
    let callbacks = fmi2CallbackFunctions {
        // The C shim is the variadic fmi2CallbackLogger (stable Rust
        // cannot define one); it takes the status as `int`, which is how
        // a C enum is passed.
        logger: Some(cosim_engine_fmi2_logger),
        allocate_memory: Some(allocate),
        free_memory: Some(release),
        step_finished: None,
        component_environment: sink as *const LogSink as *mut c_void,
    };
    let c_name = CString::new(name)?;
    let guid = CString::new(md.guid.as_str())?;
    let resources = CString::new(resource_uri(&archive.dir.join("resources")))?;
    let debug = i32::from(verbosity == Verbosity::Debug);
    // The callbacks struct must stay valid for the instance's life (FMI
    // 2.0 lets the FMU keep the pointer); the Slave frees it after
    // fmi2FreeInstance.
    let callbacks = Box::into_raw(Box::new(callbacks));
    // SAFETY: FMI 2.0 prototype; NUL-terminated strings and the callbacks
    // outlive the call (the callbacks the instance).
    let c = unsafe {
        (f.instantiate)(
            c_name.as_ptr(),
            match interface {
                Interface::CoSimulation => FMI2_CO_SIMULATION,
                Interface::ModelExchange => FMI2_MODEL_EXCHANGE,
            },
            guid.as_ptr(),
            resources.as_ptr(),
            callbacks,
            FMI2_FALSE,
            debug,
        )
    };
    if c.is_null() {
        // SAFETY: from Box::into_raw above; the FMU did not keep it.
        drop(unsafe { Box::from_raw(callbacks) });
        let log = sink.tail().join("\n  ");
        fail!(
            Call,
            "instance {name}: fmi2Instantiate failed (returned NULL); FMU log:\n  {log}"
        );
    }
    Ok((Api2 { f, me, callbacks }, c))
}
