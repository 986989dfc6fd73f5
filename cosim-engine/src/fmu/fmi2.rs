//! The FMI 2.0 importer: its function tables, the variadic logger shim and
//! memory callbacks it hands the FMU, and instantiation. The calls on a
//! live instance go through [`Api2`] from the facade ([`super::slave`]).

use std::ffi::{c_char, c_int, c_void, CString};
use std::path::Path;

use super::archive::FmuArchive;
use super::common::{
    deliver, fmi_functions, resource_uri, returned_text, succeeded, Discarded, Interface, LogSink,
    Vector, Verbosity,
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
        set_real_input_derivatives: "fmi2SetRealInputDerivatives": fmi2SetRealInputDerivativesTYPE,
        get_real_output_derivatives: "fmi2GetRealOutputDerivatives": fmi2GetRealOutputDerivativesTYPE,
        get_directional_derivative: "fmi2GetDirectionalDerivative": fmi2GetDirectionalDerivativeTYPE,
        get_fmu_state: "fmi2GetFMUstate": fmi2GetFMUstateTYPE,
        set_fmu_state: "fmi2SetFMUstate": fmi2SetFMUstateTYPE,
        free_fmu_state: "fmi2FreeFMUstate": fmi2FreeFMUstateTYPE,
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

/// A call's name and the raw status it returned.
type Called = (&'static str, c_int);

/// The status of a Model Exchange call refused on a Co-Simulation instance
/// (fmi2Error; no call is made).
const NOT_ME: c_int = 3;

/// The calls on a live instance, one per FMI 2.0 function the facade uses.
///
/// Every method's unsafe call rests on one argument, made here once: `c`
/// is the live instance this `Api2` was instantiated with (the facade
/// holds both and frees the instance last), each function pointer was
/// resolved from the FMU's library with the standard's prototype, and
/// every array is passed with its own length (the value references
/// with the values' length: the facade refuses slices that differ).
impl Api2 {
    fn me(&self) -> Option<MeFunctions> {
        self.me
    }

    pub(super) fn set_debug_logging(&self, c: fmi2Component, on: bool) -> Called {
        // SAFETY: see the impl; no categories.
        let s = unsafe { (self.f.set_debug_logging)(c, i32::from(on), 0, std::ptr::null()) };
        ("fmi2SetDebugLogging", s)
    }

    pub(super) fn setup_experiment(
        &self,
        c: fmi2Component,
        start: f64,
        stop: Option<f64>,
    ) -> Called {
        let (defined, stop_time) = match stop {
            Some(t) => (FMI2_TRUE, t),
            None => (FMI2_FALSE, 0.0),
        };
        // SAFETY: see the impl.
        let s = unsafe { (self.f.setup_experiment)(c, FMI2_FALSE, 0.0, start, defined, stop_time) };
        ("fmi2SetupExperiment", s)
    }

    pub(super) fn enter_initialization_mode(&self, c: fmi2Component) -> Called {
        // SAFETY: see the impl.
        ("fmi2EnterInitializationMode", unsafe {
            (self.f.enter_initialization_mode)(c)
        })
    }

    pub(super) fn exit_initialization_mode(&self, c: fmi2Component) -> Called {
        // SAFETY: see the impl.
        ("fmi2ExitInitializationMode", unsafe {
            (self.f.exit_initialization_mode)(c)
        })
    }

    pub(super) fn terminate(&self, c: fmi2Component) -> Called {
        // SAFETY: see the impl.
        ("fmi2Terminate", unsafe { (self.f.terminate)(c) })
    }

    /// Free the instance and the callbacks it was given.
    ///
    /// # Safety
    /// `c` is this `Api2`'s live instance and is not used again.
    pub(super) unsafe fn free_instance(&self, c: fmi2Component) {
        // SAFETY: the caller's contract; the callbacks came from
        // Box::into_raw and the freed instance no longer uses them.
        unsafe {
            (self.f.free_instance)(c);
            drop(Box::from_raw(self.callbacks));
        }
    }

    pub(super) fn get_real(&self, c: fmi2Component, vr: &[u32], out: &mut [f64]) -> Called {
        // SAFETY: see the impl.
        let s = unsafe { (self.f.get_real)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) };
        ("fmi2GetReal", s)
    }

    pub(super) fn get_integer(&self, c: fmi2Component, vr: &[u32], out: &mut [i32]) -> Called {
        // SAFETY: see the impl.
        let s = unsafe { (self.f.get_integer)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) };
        ("fmi2GetInteger", s)
    }

    pub(super) fn get_boolean(&self, c: fmi2Component, vr: &[u32], out: &mut [i32]) -> Called {
        // SAFETY: see the impl.
        let s = unsafe { (self.f.get_boolean)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) };
        ("fmi2GetBoolean", s)
    }

    pub(super) fn get_string(
        &self,
        c: fmi2Component,
        vr: &[u32],
        out: &mut [fmi2String],
    ) -> Called {
        // SAFETY: see the impl.
        let s = unsafe { (self.f.get_string)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) };
        ("fmi2GetString", s)
    }

    pub(super) fn set_real(&self, c: fmi2Component, vr: &[u32], v: &[f64]) -> Called {
        // SAFETY: see the impl.
        let s = unsafe { (self.f.set_real)(c, vr.as_ptr(), vr.len(), v.as_ptr()) };
        ("fmi2SetReal", s)
    }

    pub(super) fn set_integer(&self, c: fmi2Component, vr: &[u32], v: &[i32]) -> Called {
        // SAFETY: see the impl.
        let s = unsafe { (self.f.set_integer)(c, vr.as_ptr(), vr.len(), v.as_ptr()) };
        ("fmi2SetInteger", s)
    }

    pub(super) fn set_boolean(&self, c: fmi2Component, vr: &[u32], v: &[i32]) -> Called {
        // SAFETY: see the impl.
        let s = unsafe { (self.f.set_boolean)(c, vr.as_ptr(), vr.len(), v.as_ptr()) };
        ("fmi2SetBoolean", s)
    }

    /// Strings: each pointer NUL-terminated and alive for the call (the
    /// facade checks and holds them).
    pub(super) fn set_string(&self, c: fmi2Component, vr: &[u32], v: &[fmi2String]) -> Called {
        // SAFETY: see the impl and above.
        let s = unsafe { (self.f.set_string)(c, vr.as_ptr(), vr.len(), v.as_ptr()) };
        ("fmi2SetString", s)
    }

    /// Input derivatives of the orders `order` (§4.2.1); `None` where the
    /// library lacks the function.
    pub(super) fn set_input_derivatives(
        &self,
        c: fmi2Component,
        vr: &[u32],
        order: &[i32],
        v: &[f64],
    ) -> Option<Called> {
        let f = self.f.set_real_input_derivatives?;
        // SAFETY: see the impl; the three arrays have vr.len() elements
        // (the facade checks).
        let s = unsafe { f(c, vr.as_ptr(), vr.len(), order.as_ptr(), v.as_ptr()) };
        Some(("fmi2SetRealInputDerivatives", s))
    }

    /// Output derivatives of the orders `order` (§4.2.1); `None` where the
    /// library lacks the function.
    pub(super) fn get_output_derivatives(
        &self,
        c: fmi2Component,
        vr: &[u32],
        order: &[i32],
        out: &mut [f64],
    ) -> Option<Called> {
        let f = self.f.get_real_output_derivatives?;
        // SAFETY: as above.
        let s = unsafe { f(c, vr.as_ptr(), vr.len(), order.as_ptr(), out.as_mut_ptr()) };
        Some(("fmi2GetRealOutputDerivatives", s))
    }

    /// ∂unknowns/∂knowns · seed (§2.1.9); `None` where the library lacks
    /// the function.
    pub(super) fn directional_derivative(
        &self,
        c: fmi2Component,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Option<Called> {
        let f = self.f.get_directional_derivative?;
        // SAFETY: see the impl; `seed` has knowns.len() elements and `out`
        // unknowns.len() (the facade checks).
        let s = unsafe {
            f(
                c,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seed.as_ptr(),
                out.as_mut_ptr(),
            )
        };
        Some(("fmi2GetDirectionalDerivative", s))
    }

    /// The instance's state into `*state` (a new one when it is NULL, else
    /// overwritten: FMI 2.0 §2.1.8); `None` without the function.
    pub(super) fn get_state(&self, c: fmi2Component, state: &mut fmi2FMUstate) -> Option<Called> {
        let f = self.f.get_fmu_state?;
        // SAFETY: see the impl; `state` is NULL or a state of this instance.
        Some(("fmi2GetFMUstate", unsafe { f(c, state) }))
    }

    /// Back to `state` (one `get_state` gave).
    pub(super) fn set_state(&self, c: fmi2Component, state: fmi2FMUstate) -> Option<Called> {
        let f = self.f.set_fmu_state?;
        // SAFETY: as above.
        Some(("fmi2SetFMUstate", unsafe { f(c, state) }))
    }

    /// Free `*state` (NULL after).
    pub(super) fn free_state(&self, c: fmi2Component, state: &mut fmi2FMUstate) -> Option<Called> {
        let f = self.f.free_fmu_state?;
        // SAFETY: as above.
        Some(("fmi2FreeFMUstate", unsafe { f(c, state) }))
    }

    /// One step; `None` for a Model Exchange instance (no fmi2DoStep).
    pub(super) fn do_step(&self, c: fmi2Component, t: f64, h: f64) -> Option<Called> {
        let do_step = self.f.do_step?;
        // SAFETY: see the impl.
        Some(("fmi2DoStep", unsafe { do_step(c, t, h, FMI2_TRUE) }))
    }

    /// What a discarded step means (FMI 2.0 §4.2.3): fmi2GetBooleanStatus
    /// and fmi2GetRealStatus, where the FMU has them.
    pub(super) fn discarded(&self, c: fmi2Component) -> Discarded {
        let mut terminated = 0;
        // SAFETY: see the impl; the out-pointer is a local.
        let asked = self
            .f
            .get_boolean_status
            .map(|f| unsafe { f(c, FMI2_TERMINATED, &mut terminated) });
        let mut last = f64::NAN;
        let time = self.f.get_real_status.and_then(|f| {
            // SAFETY: see the impl; the out-pointer is a local.
            let s = unsafe { f(c, FMI2_LAST_SUCCESSFUL_TIME, &mut last) };
            (succeeded(s) && last.is_finite()).then_some(last)
        });
        match (asked, time) {
            (Some(s), Some(t)) if succeeded(s) && terminated != 0 => Discarded::Terminated {
                last_successful_time: t,
            },
            _ => Discarded::NotTerminated {
                last_successful_time: time,
            },
        }
    }

    pub(super) fn set_time(&self, c: fmi2Component, t: f64) -> Called {
        let s = match self.me() {
            // SAFETY: see the impl.
            Some(me) => unsafe { (me.set_time)(c, t) },
            None => NOT_ME,
        };
        ("fmi2SetTime", s)
    }

    pub(super) fn set_continuous_states(&self, c: fmi2Component, x: &[f64]) -> Called {
        let s = match self.me() {
            // SAFETY: see the impl.
            Some(me) => unsafe { (me.set_continuous_states)(c, x.as_ptr(), x.len()) },
            None => NOT_ME,
        };
        ("fmi2SetContinuousStates", s)
    }

    /// One of the Model Exchange vectors of the same signature.
    pub(super) fn get_vector(&self, c: fmi2Component, which: Vector, v: &mut [f64]) -> Called {
        let Some(me) = self.me() else {
            return (vector_name(which), NOT_ME);
        };
        let f = match which {
            Vector::States => me.get_continuous_states,
            Vector::Derivatives => me.get_derivatives,
            Vector::Indicators => me.get_event_indicators,
            Vector::Nominals => me.get_nominals,
        };
        // SAFETY: see the impl.
        (vector_name(which), unsafe { f(c, v.as_mut_ptr(), v.len()) })
    }

    pub(super) fn enter_event_mode(&self, c: fmi2Component) -> Called {
        let s = match self.me() {
            // SAFETY: see the impl.
            Some(me) => unsafe { (me.enter_event_mode)(c) },
            None => NOT_ME,
        };
        ("fmi2EnterEventMode", s)
    }

    /// fmi2NewDiscreteStates; `None` when not a Model Exchange instance.
    pub(super) fn new_discrete_states(
        &self,
        c: fmi2Component,
        info: &mut fmi2EventInfo,
    ) -> Option<Called> {
        let me = self.me()?;
        // SAFETY: see the impl; `info` is the caller's.
        Some(("fmi2NewDiscreteStates", unsafe {
            (me.new_discrete_states)(c, info)
        }))
    }

    pub(super) fn enter_continuous_time_mode(&self, c: fmi2Component) -> Called {
        let s = match self.me() {
            // SAFETY: see the impl.
            Some(me) => unsafe { (me.enter_continuous_time_mode)(c) },
            None => NOT_ME,
        };
        ("fmi2EnterContinuousTimeMode", s)
    }

    /// fmi2CompletedIntegratorStep: (enter event mode, terminate) into the
    /// two flags.
    pub(super) fn completed_integrator_step(
        &self,
        c: fmi2Component,
        event: &mut bool,
        terminate: &mut bool,
    ) -> Called {
        let Some(me) = self.me() else {
            return ("fmi2CompletedIntegratorStep", NOT_ME);
        };
        let (mut e, mut x) = (FMI2_FALSE, FMI2_FALSE);
        // SAFETY: see the impl; the out-pointers are locals.
        let s = unsafe { (me.completed_integrator_step)(c, FMI2_TRUE, &mut e, &mut x) };
        (*event, *terminate) = (e != FMI2_FALSE, x != FMI2_FALSE);
        ("fmi2CompletedIntegratorStep", s)
    }
}

/// The FMI 2.0 function that reads a Model Exchange vector.
pub(super) fn vector_name(which: Vector) -> &'static str {
    match which {
        Vector::States => "fmi2GetContinuousStates",
        Vector::Derivatives => "fmi2GetDerivatives",
        Vector::Indicators => "fmi2GetEventIndicators",
        Vector::Nominals => "fmi2GetNominalsOfContinuousStates",
    }
}
