//! The FMI 3.0 side of [`Slave`](super::slave::Slave): the functions of the standard's
//! `fmi3FunctionTypes.h` resolved from the library, instantiation for
//! Co-Simulation (without Event Mode, intermediate updates or early return)
//! and Model Exchange, and each call the master makes, returning the raw
//! status with the call's name for [`Slave`](super::slave::Slave)'s common check. Clocks and
//! Scheduled Execution are refused when the archive is opened
//! ([`crate::fmu::archive`]).

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::Path;

use fmi_ctypes::fmi3::*;
use fmi_ctypes::{fmi2EventInfo, fmi2String, fmi3Boolean, FMI3_FALSE, FMI3_TRUE};

use super::archive::FmuArchive;
use super::common::{fmi_functions, Discarded, Interface, LogSink, Vector, Verbosity};
use crate::error::{fail, Context, Result};

fmi_functions! {
    /// The FMI 3.0 functions of both interfaces.
    struct Functions3 {
        get_version: "fmi3GetVersion": fmi3GetVersionTYPE,
        set_debug_logging: "fmi3SetDebugLogging": fmi3SetDebugLoggingTYPE,
        free_instance: "fmi3FreeInstance": fmi3FreeInstanceTYPE,
        enter_initialization_mode: "fmi3EnterInitializationMode": fmi3EnterInitializationModeTYPE,
        exit_initialization_mode: "fmi3ExitInitializationMode": fmi3ExitInitializationModeTYPE,
        terminate: "fmi3Terminate": fmi3TerminateTYPE,
        get_float64: "fmi3GetFloat64": fmi3GetFloat64TYPE,
        get_int32: "fmi3GetInt32": fmi3GetInt32TYPE,
        get_int64: "fmi3GetInt64": fmi3GetInt64TYPE,
        get_boolean: "fmi3GetBoolean": fmi3GetBooleanTYPE,
        get_string: "fmi3GetString": fmi3GetStringTYPE,
        set_float64: "fmi3SetFloat64": fmi3SetFloat64TYPE,
        set_int32: "fmi3SetInt32": fmi3SetInt32TYPE,
        set_int64: "fmi3SetInt64": fmi3SetInt64TYPE,
        set_boolean: "fmi3SetBoolean": fmi3SetBooleanTYPE,
        set_string: "fmi3SetString": fmi3SetStringTYPE;
        optional:
        // Structural parameters (FMI 3.0 §2.3.2, Configuration Mode).
        enter_configuration_mode: "fmi3EnterConfigurationMode": fmi3EnterConfigurationModeTYPE,
        exit_configuration_mode: "fmi3ExitConfigurationMode": fmi3ExitConfigurationModeTYPE,
        set_uint64: "fmi3SetUInt64": fmi3SetUInt64TYPE,
        get_uint64: "fmi3GetUInt64": fmi3GetUInt64TYPE,
        // The other types (required by the standard, looked for only when
        // a variable has the type: `fmi3_values`).
        get_float32: "fmi3GetFloat32": fmi3GetFloat32TYPE,
        set_float32: "fmi3SetFloat32": fmi3SetFloat32TYPE,
        get_int8: "fmi3GetInt8": fmi3GetInt8TYPE,
        set_int8: "fmi3SetInt8": fmi3SetInt8TYPE,
        get_uint8: "fmi3GetUInt8": fmi3GetUInt8TYPE,
        set_uint8: "fmi3SetUInt8": fmi3SetUInt8TYPE,
        get_int16: "fmi3GetInt16": fmi3GetInt16TYPE,
        set_int16: "fmi3SetInt16": fmi3SetInt16TYPE,
        get_uint16: "fmi3GetUInt16": fmi3GetUInt16TYPE,
        set_uint16: "fmi3SetUInt16": fmi3SetUInt16TYPE,
        get_uint32: "fmi3GetUInt32": fmi3GetUInt32TYPE,
        set_uint32: "fmi3SetUInt32": fmi3SetUInt32TYPE,
        get_binary: "fmi3GetBinary": fmi3GetBinaryTYPE,
        set_binary: "fmi3SetBinary": fmi3SetBinaryTYPE,
        get_directional_derivative: "fmi3GetDirectionalDerivative": fmi3GetDirectionalDerivativeTYPE,
        // Rollback (canGetAndSetFMUState).
        get_fmu_state: "fmi3GetFMUState": fmi3GetFMUStateTYPE,
        set_fmu_state: "fmi3SetFMUState": fmi3SetFMUStateTYPE,
        free_fmu_state: "fmi3FreeFMUState": fmi3FreeFMUStateTYPE,
    }
}

fmi_functions! {
    /// Co-Simulation (FMI 3.0 §4).
    struct Cs3 {
        instantiate: "fmi3InstantiateCoSimulation": fmi3InstantiateCoSimulationTYPE,
        do_step: "fmi3DoStep": fmi3DoStepTYPE;
        optional:
        get_output_derivatives: "fmi3GetOutputDerivatives": fmi3GetOutputDerivativesTYPE,
    }
}

fmi_functions! {
    /// Model Exchange (FMI 3.0 §3).
    struct Me3 {
        instantiate: "fmi3InstantiateModelExchange": fmi3InstantiateModelExchangeTYPE,
        enter_event_mode: "fmi3EnterEventMode": fmi3EnterEventModeTYPE,
        update_discrete_states: "fmi3UpdateDiscreteStates": fmi3UpdateDiscreteStatesTYPE,
        enter_continuous_time_mode: "fmi3EnterContinuousTimeMode": fmi3EnterContinuousTimeModeTYPE,
        completed_integrator_step: "fmi3CompletedIntegratorStep": fmi3CompletedIntegratorStepTYPE,
        set_time: "fmi3SetTime": fmi3SetTimeTYPE,
        set_continuous_states: "fmi3SetContinuousStates": fmi3SetContinuousStatesTYPE,
        get_derivatives: "fmi3GetContinuousStateDerivatives": fmi3GetContinuousStateDerivativesTYPE,
        get_event_indicators: "fmi3GetEventIndicators": fmi3GetContinuousStateDerivativesTYPE,
        get_continuous_states: "fmi3GetContinuousStates": fmi3GetContinuousStateDerivativesTYPE,
        get_nominals: "fmi3GetNominalsOfContinuousStates": fmi3GetContinuousStateDerivativesTYPE,
        number_of_states: "fmi3GetNumberOfContinuousStates": fmi3GetNumberOfContinuousStatesTYPE,
        number_of_indicators: "fmi3GetNumberOfEventIndicators": fmi3GetNumberOfContinuousStatesTYPE;
        optional:
    }
}

/// `fmi3LogMessageCallback`: the instance environment is the instance's
/// boxed [`LogSink`] (FMI 3.0 passes no instance name; the sink has it).
unsafe extern "C" fn log_message(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: the environment given to the instance is its LogSink; the
    // strings are the FMU's (see `deliver`).
    unsafe { super::common::deliver(env, None, status, category, message) }
}

/// An FMI 3.0 instance's functions and the state the master keeps for it.
pub struct Api3 {
    pub(super) f: Functions3,
    cs: Option<Cs3>,
    me: Option<Me3>,
    /// From setup_experiment, for fmi3EnterInitializationMode.
    start: f64,
    stop: Option<f64>,
    /// What the last fmi3DoStep said: (terminate, last successful time).
    ended: Option<(bool, f64)>,
    /// Scratch for the types FMI 3.0 passes differently (C `bool`, Int64).
    bools: Vec<fmi3Boolean>,
    wide: Vec<i64>,
}

/// A call result for [`Slave`]'s check: the call's name and raw status.
type Called = (&'static str, c_int);

/// The status reported for a call the master refused without making it.
const REFUSED: c_int = 3;

/// Load the FMI 3.0 functions and instantiate.
pub(crate) fn instantiate(
    lib: &libloading::Library,
    lib_path: &Path,
    archive: &FmuArchive,
    name: &str,
    verbosity: Verbosity,
    interface: Interface,
    sink: &LogSink,
) -> Result<(Api3, fmi_ctypes::fmi2Component)> {
    let md = &archive.description;
    // SAFETY: an FMI 3.0 library (its description says so).
    let f =
        unsafe { Functions3::load(lib, lib_path) }.with_context(|| format!("instance {name}"))?;
    // SAFETY: FMI 3.0 prototype; the result may be NULL (checked).
    let version = unsafe { (f.get_version)() };
    if version.is_null() {
        fail!(
            Fmu,
            "instance {name}: fmi3GetVersion returned NULL instead of a string"
        );
    }
    // SAFETY: non-NULL, NUL-terminated by the standard.
    let version = unsafe { CStr::from_ptr(version) }.to_string_lossy();
    if !version.starts_with("3.") {
        fail!(
            Fmu,
            "instance {name}: fmi3GetVersion returned {version:?}, not 3.0"
        );
    }
    let c_name = CString::new(name)?;
    let token = CString::new(md.guid.as_str())?;
    // FMI 3.0: a native path with a trailing separator.
    let mut resources = archive.dir.join("resources").display().to_string();
    resources.push(std::path::MAIN_SEPARATOR);
    let resources = CString::new(resources)?;
    let debug = if verbosity == Verbosity::Debug {
        FMI3_TRUE
    } else {
        FMI3_FALSE
    };
    let env = sink as *const LogSink as *mut c_void;
    let (cs, me, c) = match interface {
        Interface::CoSimulation => {
            // SAFETY: as above.
            let cs =
                unsafe { Cs3::load(lib, lib_path) }.with_context(|| format!("instance {name}"))?;
            // SAFETY: FMI 3.0 prototype; the strings outlive the call, the
            // environment and logger the instance.
            let c = unsafe {
                (cs.instantiate)(
                    c_name.as_ptr(),
                    token.as_ptr(),
                    resources.as_ptr(),
                    FMI3_FALSE,
                    debug,
                    FMI3_FALSE,
                    FMI3_FALSE,
                    std::ptr::null(),
                    0,
                    env,
                    Some(log_message),
                    None,
                )
            };
            (Some(cs), None, c)
        }
        Interface::ModelExchange => {
            // SAFETY: as above.
            let me =
                unsafe { Me3::load(lib, lib_path) }.with_context(|| format!("instance {name}"))?;
            // SAFETY: as above.
            let c = unsafe {
                (me.instantiate)(
                    c_name.as_ptr(),
                    token.as_ptr(),
                    resources.as_ptr(),
                    FMI3_FALSE,
                    debug,
                    env,
                    Some(log_message),
                )
            };
            (None, Some(me), c)
        }
    };
    if c.is_null() {
        let log = sink.tail().join("\n  ");
        fail!(
            Call,
            "instance {name}: fmi3Instantiate{} failed (returned NULL); FMU log:\n  {log}",
            if cs.is_some() {
                "CoSimulation"
            } else {
                "ModelExchange"
            }
        );
    }
    Ok((
        Api3 {
            f,
            cs,
            me,
            start: 0.0,
            stop: None,
            ended: None,
            bools: Vec::new(),
            wide: Vec::new(),
        },
        c,
    ))
}

impl Api3 {
    fn me(&self) -> Option<Me3> {
        self.me
    }

    pub(crate) fn set_debug_logging(&mut self, c: *mut c_void, on: bool) -> Called {
        let on = if on { FMI3_TRUE } else { FMI3_FALSE };
        // SAFETY: a live instance; no categories.
        ("fmi3SetDebugLogging", unsafe {
            (self.f.set_debug_logging)(c, on, 0, std::ptr::null())
        })
    }

    pub(crate) fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Called {
        self.start = start;
        self.stop = stop;
        ("fmi3EnterInitializationMode", 0)
    }

    pub(crate) fn enter_initialization_mode(&mut self, c: *mut c_void) -> Called {
        let (defined, stop) = match self.stop {
            Some(t) => (FMI3_TRUE, t),
            None => (FMI3_FALSE, 0.0),
        };
        // SAFETY: a live instance.
        let s = unsafe {
            (self.f.enter_initialization_mode)(c, FMI3_FALSE, 0.0, self.start, defined, stop)
        };
        ("fmi3EnterInitializationMode", s)
    }

    pub(crate) fn exit_initialization_mode(&mut self, c: *mut c_void) -> Called {
        // SAFETY: a live instance.
        ("fmi3ExitInitializationMode", unsafe {
            (self.f.exit_initialization_mode)(c)
        })
    }

    pub(crate) fn terminate(&mut self, c: *mut c_void) -> Called {
        // SAFETY: a live instance.
        ("fmi3Terminate", unsafe { (self.f.terminate)(c) })
    }

    pub(crate) fn free_instance(&self, c: *mut c_void) {
        // SAFETY: a live instance, freed once (from the Slave's drop).
        unsafe { (self.f.free_instance)(c) }
    }

    pub(crate) fn get_float64(&mut self, c: *mut c_void, vr: &[u32], out: &mut [f64]) -> Called {
        // SAFETY: live instance; both arrays hold vr.len() scalars.
        ("fmi3GetFloat64", unsafe {
            (self.f.get_float64)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr(), out.len())
        })
    }

    pub(crate) fn get_int32(&mut self, c: *mut c_void, vr: &[u32], out: &mut [i32]) -> Called {
        // SAFETY: as above.
        ("fmi3GetInt32", unsafe {
            (self.f.get_int32)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr(), out.len())
        })
    }

    /// Enumerations are Int64 in FMI 3.0: read wide, refuse what does not
    /// fit 32 bits.
    pub(crate) fn get_int64_as_i32(
        &mut self,
        c: *mut c_void,
        vr: &[u32],
        out: &mut [i32],
    ) -> Called {
        self.wide.clear();
        self.wide.resize(vr.len(), 0);
        // SAFETY: as above.
        let s = unsafe {
            (self.f.get_int64)(c, vr.as_ptr(), vr.len(), self.wide.as_mut_ptr(), vr.len())
        };
        if !super::common::succeeded(s) {
            return ("fmi3GetInt64", s);
        }
        for (o, &w) in out.iter_mut().zip(&self.wide) {
            match i32::try_from(w) {
                Ok(v) => *o = v,
                Err(_) => return ("fmi3GetInt64 (a value outside 32 bits)", REFUSED),
            }
        }
        ("fmi3GetInt64", s)
    }

    pub(crate) fn get_boolean(&mut self, c: *mut c_void, vr: &[u32], out: &mut [i32]) -> Called {
        self.bools.clear();
        self.bools.resize(vr.len(), 0);
        // SAFETY: as above (one byte per C bool).
        let s = unsafe {
            (self.f.get_boolean)(c, vr.as_ptr(), vr.len(), self.bools.as_mut_ptr(), vr.len())
        };
        for (o, &b) in out.iter_mut().zip(&self.bools) {
            *o = i32::from(b != 0);
        }
        ("fmi3GetBoolean", s)
    }

    pub(crate) fn get_string(
        &mut self,
        c: *mut c_void,
        vr: &[u32],
        out: &mut [fmi2String],
    ) -> Called {
        // SAFETY: as above.
        ("fmi3GetString", unsafe {
            (self.f.get_string)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr(), out.len())
        })
    }

    pub(crate) fn set_float64(&mut self, c: *mut c_void, vr: &[u32], v: &[f64]) -> Called {
        // SAFETY: as above.
        ("fmi3SetFloat64", unsafe {
            (self.f.set_float64)(c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len())
        })
    }

    /// Set UInt64 structural parameters in Configuration Mode (entered and
    /// left here, before the initialization), and read back the values of
    /// all of them (`all`, into `values`): one may follow another.
    pub(crate) fn configure(
        &mut self,
        c: *mut c_void,
        vr: &[u32],
        v: &[u64],
        all: &[u32],
        values: &mut [u64],
    ) -> Called {
        let (Some(enter), Some(exit), Some(set), Some(get)) = (
            self.f.enter_configuration_mode,
            self.f.exit_configuration_mode,
            self.f.set_uint64,
            self.f.get_uint64,
        ) else {
            return (
                "fmi3EnterConfigurationMode (the FMU exports no Configuration Mode functions)",
                REFUSED,
            );
        };
        // SAFETY: a live instance in Instantiated state; vr.len() values.
        let s = unsafe { enter(c) };
        if s != 0 {
            return ("fmi3EnterConfigurationMode", s);
        }
        // SAFETY: as above, in Configuration Mode.
        let s = unsafe { set(c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len()) };
        if s != 0 {
            return ("fmi3SetUInt64", s);
        }
        // SAFETY: as above; values.len() == all.len() (the caller's).
        let s = unsafe {
            get(
                c,
                all.as_ptr(),
                all.len(),
                values.as_mut_ptr(),
                values.len(),
            )
        };
        if s != 0 {
            return ("fmi3GetUInt64", s);
        }
        // SAFETY: as above.
        ("fmi3ExitConfigurationMode", unsafe { exit(c) })
    }

    pub(crate) fn set_int32(&mut self, c: *mut c_void, vr: &[u32], v: &[i32]) -> Called {
        // SAFETY: as above.
        ("fmi3SetInt32", unsafe {
            (self.f.set_int32)(c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len())
        })
    }

    pub(crate) fn set_int64_from_i32(&mut self, c: *mut c_void, vr: &[u32], v: &[i32]) -> Called {
        self.wide.clear();
        self.wide.extend(v.iter().map(|&x| i64::from(x)));
        // SAFETY: as above.
        ("fmi3SetInt64", unsafe {
            (self.f.set_int64)(c, vr.as_ptr(), vr.len(), self.wide.as_ptr(), vr.len())
        })
    }

    pub(crate) fn set_boolean(&mut self, c: *mut c_void, vr: &[u32], v: &[i32]) -> Called {
        self.bools.clear();
        self.bools.extend(
            v.iter()
                .map(|&x| if x != 0 { FMI3_TRUE } else { FMI3_FALSE }),
        );
        // SAFETY: as above.
        ("fmi3SetBoolean", unsafe {
            (self.f.set_boolean)(c, vr.as_ptr(), vr.len(), self.bools.as_ptr(), vr.len())
        })
    }

    pub(crate) fn set_string(&mut self, c: *mut c_void, vr: &[u32], v: &[fmi2String]) -> Called {
        // SAFETY: as above; each string NUL-terminated (the caller checked).
        ("fmi3SetString", unsafe {
            (self.f.set_string)(c, vr.as_ptr(), vr.len(), v.as_ptr(), v.len())
        })
    }

    /// fmi3DoStep without Event Mode: a step after which the FMU asks to
    /// terminate is reported as fmi2Discard would be (status 2), with the
    /// time it reached kept for [`Api3::discarded`].
    pub(crate) fn do_step(&mut self, c: *mut c_void, t: f64, h: f64) -> Called {
        let Some(cs) = self.cs else {
            return ("fmi3DoStep (not a Co-Simulation instance)", REFUSED);
        };
        let (mut event, mut terminate, mut early) = (FMI3_FALSE, FMI3_FALSE, FMI3_FALSE);
        let mut last = f64::NAN;
        // SAFETY: a live instance; the out-pointers are locals.
        let s = unsafe {
            (cs.do_step)(
                c,
                t,
                h,
                FMI3_TRUE,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        self.ended = Some((terminate != 0, last));
        if super::common::succeeded(s) && terminate != 0 {
            return ("fmi3DoStep", super::common::DISCARD);
        }
        if super::common::succeeded(s) {
            // The instance was made with eventModeUsed = false and
            // earlyReturnAllowed = false (FMI 3.0 §4.2.1): it must handle
            // its events inside the step and finish the whole step. One
            // that says otherwise has not computed what the master would
            // record at t + h.
            if event != 0 {
                return (
                    "fmi3DoStep (it set eventHandlingNeeded, although it was instantiated \
                     with eventModeUsed = false)",
                    REFUSED,
                );
            }
            let whole_step = last >= t + h;
            if early != 0 && !whole_step {
                return (
                    "fmi3DoStep (it set earlyReturn before the end of the step, although it \
                     was instantiated with earlyReturnAllowed = false)",
                    REFUSED,
                );
            }
        }
        ("fmi3DoStep", s)
    }

    /// The instance's state into `*state` (new when NULL, else
    /// overwritten); `None` without the function.
    pub(crate) fn get_state(&self, c: *mut c_void, state: &mut *mut c_void) -> Option<Called> {
        let f = self.f.get_fmu_state?;
        // SAFETY: a live instance; `state` is NULL or one of its states.
        Some(("fmi3GetFMUState", unsafe { f(c, state) }))
    }

    /// Back to `state`.
    pub(crate) fn set_state(&self, c: *mut c_void, state: *mut c_void) -> Option<Called> {
        let f = self.f.set_fmu_state?;
        // SAFETY: as above.
        Some(("fmi3SetFMUState", unsafe { f(c, state) }))
    }

    /// Free `*state` (NULL after).
    pub(crate) fn free_state(&self, c: *mut c_void, state: &mut *mut c_void) -> Option<Called> {
        let f = self.f.free_fmu_state?;
        // SAFETY: as above.
        Some(("fmi3FreeFMUState", unsafe { f(c, state) }))
    }

    /// ∂unknowns/∂knowns · seed of scalar Float64 variables (§2.2.11);
    /// `None` where the library lacks the function.
    pub(crate) fn directional_derivative(
        &self,
        c: *mut c_void,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Option<Called> {
        let f = self.f.get_directional_derivative?;
        // SAFETY: a live instance; `seed` holds knowns.len() scalars and
        // `out` unknowns.len() (the facade checks).
        Some(("fmi3GetDirectionalDerivative", unsafe {
            f(
                c,
                unknowns.as_ptr(),
                unknowns.len(),
                knowns.as_ptr(),
                knowns.len(),
                seed.as_ptr(),
                seed.len(),
                out.as_mut_ptr(),
                out.len(),
            )
        }))
    }

    /// `fmi3GetOutputDerivatives` of scalar outputs (§2.2.12); `None`
    /// where the library lacks it.
    pub(crate) fn get_output_derivatives(
        &mut self,
        c: *mut c_void,
        vr: &[u32],
        order: &[i32],
        out: &mut [f64],
    ) -> Option<Called> {
        let f = self.cs.and_then(|cs| cs.get_output_derivatives)?;
        // SAFETY: a live instance; the three arrays hold vr.len() scalars.
        Some(("fmi3GetOutputDerivatives", unsafe {
            f(
                c,
                vr.as_ptr(),
                vr.len(),
                order.as_ptr(),
                out.as_mut_ptr(),
                out.len(),
            )
        }))
    }

    pub(crate) fn discarded(&self) -> Discarded {
        match self.ended {
            Some((true, t)) if t.is_finite() => Discarded::Terminated {
                last_successful_time: t,
            },
            Some((_, t)) => Discarded::NotTerminated {
                last_successful_time: t.is_finite().then_some(t),
            },
            None => Discarded::NotTerminated {
                last_successful_time: None,
            },
        }
    }

    pub(crate) fn set_time(&mut self, c: *mut c_void, t: f64) -> Called {
        match self.me() {
            // SAFETY: a live Model Exchange instance.
            Some(me) => ("fmi3SetTime", unsafe { (me.set_time)(c, t) }),
            None => ("fmi3SetTime (not a Model Exchange instance)", REFUSED),
        }
    }

    pub(crate) fn set_continuous_states(&mut self, c: *mut c_void, x: &[f64]) -> Called {
        match self.me() {
            // SAFETY: a live Model Exchange instance; x.len() values.
            Some(me) => ("fmi3SetContinuousStates", unsafe {
                (me.set_continuous_states)(c, x.as_ptr(), x.len())
            }),
            None => (
                "fmi3SetContinuousStates (not a Model Exchange instance)",
                REFUSED,
            ),
        }
    }

    pub(crate) fn get_vector(&mut self, c: *mut c_void, which: Vector, v: &mut [f64]) -> Called {
        let Some(me) = self.me() else {
            return (
                "fmi3 Model Exchange call (not a Model Exchange instance)",
                REFUSED,
            );
        };
        let f = match which {
            Vector::States => me.get_continuous_states,
            Vector::Derivatives => me.get_derivatives,
            Vector::Indicators => me.get_event_indicators,
            Vector::Nominals => me.get_nominals,
        };
        // SAFETY: a live Model Exchange instance; v.len() values.
        (vector_name(which), unsafe { f(c, v.as_mut_ptr(), v.len()) })
    }

    /// The numbers of continuous states and event indicators, as the FMU
    /// gives them (with arrays and structural parameters, the description
    /// alone does not say).
    pub(crate) fn sizes(&mut self, c: *mut c_void) -> (Called, usize, usize) {
        let Some(me) = self.me() else {
            return (
                (
                    "fmi3GetNumberOfContinuousStates (not a Model Exchange instance)",
                    REFUSED,
                ),
                0,
                0,
            );
        };
        let (mut nx, mut nz) = (0, 0);
        // SAFETY: a live Model Exchange instance; the out-pointer is a local.
        let s = unsafe { (me.number_of_states)(c, &mut nx) };
        if !super::common::succeeded(s) {
            return (("fmi3GetNumberOfContinuousStates", s), 0, 0);
        }
        // SAFETY: as above.
        let s = unsafe { (me.number_of_indicators)(c, &mut nz) };
        (("fmi3GetNumberOfEventIndicators", s), nx, nz)
    }

    pub(crate) fn enter_event_mode(&mut self, c: *mut c_void) -> Called {
        match self.me() {
            // SAFETY: a live Model Exchange instance.
            Some(me) => ("fmi3EnterEventMode", unsafe { (me.enter_event_mode)(c) }),
            None => (
                "fmi3EnterEventMode (not a Model Exchange instance)",
                REFUSED,
            ),
        }
    }

    pub(crate) fn enter_continuous_time_mode(&mut self, c: *mut c_void) -> Called {
        match self.me() {
            // SAFETY: a live Model Exchange instance.
            Some(me) => ("fmi3EnterContinuousTimeMode", unsafe {
                (me.enter_continuous_time_mode)(c)
            }),
            None => (
                "fmi3EnterContinuousTimeMode (not a Model Exchange instance)",
                REFUSED,
            ),
        }
    }

    /// fmi3UpdateDiscreteStates, its results as FMI 2.0's event info.
    pub(crate) fn update_discrete_states(
        &mut self,
        c: *mut c_void,
        info: &mut fmi2EventInfo,
    ) -> Called {
        let Some(me) = self.me() else {
            return (
                "fmi3UpdateDiscreteStates (not a Model Exchange instance)",
                REFUSED,
            );
        };
        let mut b = [FMI3_FALSE; 5];
        let mut next = 0.0;
        let [needed, terminate, nominals, values, defined] = &mut b;
        // SAFETY: a live Model Exchange instance; the out-pointers are locals.
        let s = unsafe {
            (me.update_discrete_states)(c, needed, terminate, nominals, values, defined, &mut next)
        };
        let flag = |x: fmi3Boolean| i32::from(x != 0);
        *info = fmi2EventInfo {
            new_discrete_states_needed: flag(b[0]),
            terminate_simulation: flag(b[1]),
            nominals_of_continuous_states_changed: flag(b[2]),
            values_of_continuous_states_changed: flag(b[3]),
            next_event_time_defined: flag(b[4]),
            next_event_time: next,
        };
        ("fmi3UpdateDiscreteStates", s)
    }

    pub(crate) fn completed_integrator_step(
        &mut self,
        c: *mut c_void,
        event: &mut bool,
        terminate: &mut bool,
    ) -> Called {
        let Some(me) = self.me() else {
            return (
                "fmi3CompletedIntegratorStep (not a Model Exchange instance)",
                REFUSED,
            );
        };
        let (mut e, mut x) = (FMI3_FALSE, FMI3_FALSE);
        // SAFETY: a live Model Exchange instance; the out-pointers are locals.
        let s = unsafe { (me.completed_integrator_step)(c, FMI3_TRUE, &mut e, &mut x) };
        (*event, *terminate) = (e != 0, x != 0);
        ("fmi3CompletedIntegratorStep", s)
    }
}

/// The FMI 3.0 function that reads a Model Exchange vector.
pub(super) fn vector_name(which: Vector) -> &'static str {
    match which {
        Vector::States => "fmi3GetContinuousStates",
        Vector::Derivatives => "fmi3GetContinuousStateDerivatives",
        Vector::Indicators => "fmi3GetEventIndicators",
        Vector::Nominals => "fmi3GetNominalsOfContinuousStates",
    }
}
