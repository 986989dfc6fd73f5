//! The test importer: an FMU crate's exported FMI 2.0 functions as a table
//! ([`Exports2`], made by [`crate::fmi2_api!`]), a logger that records every
//! message ([`LogCapture`]) and one instance driven through them
//! ([`TestInstance`]). Not part of the FMU's C interface.

use std::ffi::{c_char, CStr};
use std::sync::Mutex;

use fmi_export::ffi::{fmi2CallbackFunctions, fmi2ComponentEnvironment, fmi2Status};

/// One message the FMU logged.
#[derive(Debug, Clone)]
pub struct Logged {
    pub instance: String,
    pub status: fmi2Status,
    pub category: String,
    pub message: String,
}

/// A one-shot action run from inside the logger callback (for tests of
/// re-entrant calls).
pub type Hook = Box<dyn FnOnce(&Logged) + Send>;

/// Collects log messages; pass [`LogCapture::callbacks`] to fmi2Instantiate.
#[derive(Default)]
pub struct LogCapture {
    messages: Mutex<Vec<Logged>>,
    hook: Mutex<Option<Hook>>,
}

impl LogCapture {
    /// Callback functions whose componentEnvironment is this capture (which
    /// must outlive the instance).
    pub fn callbacks(&self) -> fmi2CallbackFunctions {
        type Plain = unsafe extern "C" fn(
            fmi2ComponentEnvironment,
            *const c_char,
            fmi2Status,
            *const c_char,
            *const c_char,
        );
        let plain: Plain = capture;
        // SAFETY: stable Rust cannot define a C-variadic function. Our FMUs
        // never pass variadic arguments (they pre-format and escape `%`), and
        // on the supported ABIs a call through the variadic pointer type with
        // no extra arguments reaches a non-variadic callee correctly.
        type Variadic = unsafe extern "C" fn(
            fmi2ComponentEnvironment,
            *const c_char,
            fmi2Status,
            *const c_char,
            *const c_char,
            ...
        );
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        let logger = unsafe { std::mem::transmute::<Plain, Variadic>(plain) };
        fmi2CallbackFunctions {
            logger: Some(logger),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: self as *const Self as *mut _,
        }
    }

    /// Run `hook` from inside the callback on the next message (once),
    /// as an importer whose logger calls back into the FMU would.
    pub fn on_next_message(&self, hook: Hook) {
        *self.hook.lock().unwrap() = Some(hook);
    }

    /// All messages so far.
    pub fn messages(&self) -> Vec<Logged> {
        self.messages.lock().unwrap().clone()
    }

    /// Messages so far, then forget them.
    pub fn take(&self) -> Vec<Logged> {
        std::mem::take(&mut *self.messages.lock().unwrap())
    }

    /// Whether any message contains `needle`.
    pub fn contains(&self, needle: &str) -> bool {
        self.messages
            .lock()
            .unwrap()
            .iter()
            .any(|m| m.message.contains(needle))
    }

    /// The messages as text, for assertion failures.
    pub fn dump(&self) -> String {
        let m = self.messages.lock().unwrap();
        m.iter()
            .map(|l| {
                format!(
                    "[{}|{}|{:?}] {}",
                    l.instance, l.category, l.status, l.message
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}

unsafe extern "C" fn capture(
    env: fmi2ComponentEnvironment,
    instance: *const c_char,
    status: fmi2Status,
    category: *const c_char,
    message: *const c_char,
) {
    let text = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: the FMU passes NUL-terminated strings.
            unsafe { CStr::from_ptr(p) }
                .to_string_lossy()
                .replace("%%", "%")
        }
    };
    // SAFETY: the environment is the LogCapture that made these callbacks,
    // which outlives the instance (documented on `callbacks`).
    let capture = unsafe { &*(env as *const LogCapture) };
    let logged = Logged {
        instance: text(instance),
        status,
        category: text(category),
        message: text(message),
    };
    capture.messages.lock().unwrap().push(logged.clone());
    let hook = capture.hook.lock().unwrap().take();
    if let Some(hook) = hook {
        hook(&logged);
    }
}

use fmi_export::ffi::*;
use std::ffi::{c_int, CString};

/// The exported functions of one FMU crate, as function pointers, so that
/// one test helper drives any of our FMUs through its real C symbols.
/// Build it with [`crate::fmi2_api!`].
#[derive(Clone, Copy)]
pub struct Exports2 {
    pub instantiate: unsafe extern "C" fn(
        fmi2String,
        c_int,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> fmi2Component,
    pub free_instance: unsafe extern "C" fn(fmi2Component),
    pub setup_experiment:
        unsafe extern "C" fn(fmi2Component, fmi2Boolean, f64, f64, fmi2Boolean, f64) -> fmi2Status,
    pub enter_initialization_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub exit_initialization_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub get_real: unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut f64) -> fmi2Status,
    pub set_real: unsafe extern "C" fn(fmi2Component, *const u32, usize, *const f64) -> fmi2Status,
    pub get_integer:
        unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut c_int) -> fmi2Status,
    pub set_integer:
        unsafe extern "C" fn(fmi2Component, *const u32, usize, *const c_int) -> fmi2Status,
    pub get_boolean:
        unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut c_int) -> fmi2Status,
    pub do_step: unsafe extern "C" fn(fmi2Component, f64, f64, fmi2Boolean) -> fmi2Status,
    pub get_fmu_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    pub set_fmu_state: unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2Status,
    pub free_fmu_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    pub serialized_fmu_state_size:
        unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut usize) -> fmi2Status,
    pub serialize_fmu_state:
        unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut fmi2Byte, usize) -> fmi2Status,
    pub deserialize_fmu_state: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2Byte,
        usize,
        *mut fmi2FMUstate,
    ) -> fmi2Status,
    pub set_debug_logging:
        unsafe extern "C" fn(fmi2Component, fmi2Boolean, usize, *const fmi2String) -> fmi2Status,
    pub terminate: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub reset: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub set_boolean:
        unsafe extern "C" fn(fmi2Component, *const u32, usize, *const c_int) -> fmi2Status,
    pub get_string:
        unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut fmi2String) -> fmi2Status,
    pub set_string:
        unsafe extern "C" fn(fmi2Component, *const u32, usize, *const fmi2String) -> fmi2Status,
    pub cancel_step: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub get_status: unsafe extern "C" fn(fmi2Component, c_int, *mut fmi2Status) -> fmi2Status,
    pub get_real_status: unsafe extern "C" fn(fmi2Component, c_int, *mut f64) -> fmi2Status,
    pub get_boolean_status: unsafe extern "C" fn(fmi2Component, c_int, *mut c_int) -> fmi2Status,
    pub get_directional_derivative: unsafe extern "C" fn(
        fmi2Component,
        *const u32,
        usize,
        *const u32,
        usize,
        *const f64,
        *mut f64,
    ) -> fmi2Status,
    pub set_real_input_derivatives: unsafe extern "C" fn(
        fmi2Component,
        *const u32,
        usize,
        *const i32,
        *const f64,
    ) -> fmi2Status,
    pub get_real_output_derivatives:
        unsafe extern "C" fn(fmi2Component, *const u32, usize, *const i32, *mut f64) -> fmi2Status,
    // Model Exchange.
    pub set_time: unsafe extern "C" fn(fmi2Component, f64) -> fmi2Status,
    pub set_continuous_states: unsafe extern "C" fn(fmi2Component, *const f64, usize) -> fmi2Status,
    pub get_derivatives: unsafe extern "C" fn(fmi2Component, *mut f64, usize) -> fmi2Status,
    pub get_event_indicators: unsafe extern "C" fn(fmi2Component, *mut f64, usize) -> fmi2Status,
    pub get_continuous_states: unsafe extern "C" fn(fmi2Component, *mut f64, usize) -> fmi2Status,
    pub get_nominals_of_continuous_states:
        unsafe extern "C" fn(fmi2Component, *mut f64, usize) -> fmi2Status,
    pub enter_event_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub new_discrete_states: unsafe extern "C" fn(fmi2Component, *mut fmi2EventInfo) -> fmi2Status,
    pub enter_continuous_time_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub completed_integrator_step: unsafe extern "C" fn(
        fmi2Component,
        fmi2Boolean,
        *mut fmi2Boolean,
        *mut fmi2Boolean,
    ) -> fmi2Status,
}

/// The [`Exports2`] of the FMU crate whose exported functions are in scope.
#[macro_export]
macro_rules! fmi2_api {
    () => {
        $crate::Exports2 {
            instantiate: fmi2Instantiate,
            free_instance: fmi2FreeInstance,
            setup_experiment: fmi2SetupExperiment,
            enter_initialization_mode: fmi2EnterInitializationMode,
            exit_initialization_mode: fmi2ExitInitializationMode,
            get_real: fmi2GetReal,
            set_real: fmi2SetReal,
            get_integer: fmi2GetInteger,
            set_integer: fmi2SetInteger,
            get_boolean: fmi2GetBoolean,
            do_step: fmi2DoStep,
            get_fmu_state: fmi2GetFMUstate,
            set_fmu_state: fmi2SetFMUstate,
            free_fmu_state: fmi2FreeFMUstate,
            serialized_fmu_state_size: fmi2SerializedFMUstateSize,
            serialize_fmu_state: fmi2SerializeFMUstate,
            deserialize_fmu_state: fmi2DeSerializeFMUstate,
            set_debug_logging: fmi2SetDebugLogging,
            terminate: fmi2Terminate,
            reset: fmi2Reset,
            set_boolean: fmi2SetBoolean,
            get_string: fmi2GetString,
            set_string: fmi2SetString,
            cancel_step: fmi2CancelStep,
            get_status: fmi2GetStatus,
            get_real_status: fmi2GetRealStatus,
            get_boolean_status: fmi2GetBooleanStatus,
            get_directional_derivative: fmi2GetDirectionalDerivative,
            set_real_input_derivatives: fmi2SetRealInputDerivatives,
            get_real_output_derivatives: fmi2GetRealOutputDerivatives,
            set_time: fmi2SetTime,
            set_continuous_states: fmi2SetContinuousStates,
            get_derivatives: fmi2GetDerivatives,
            get_event_indicators: fmi2GetEventIndicators,
            get_continuous_states: fmi2GetContinuousStates,
            get_nominals_of_continuous_states: fmi2GetNominalsOfContinuousStates,
            enter_event_mode: fmi2EnterEventMode,
            new_discrete_states: fmi2NewDiscreteStates,
            enter_continuous_time_mode: fmi2EnterContinuousTimeMode,
            completed_integrator_step: fmi2CompletedIntegratorStep,
        }
    };
}

/// One instance driven through an [`Exports2`], with a log capture; freed on drop.
/// Getters and setters take variable names and panic with the FMU's log
/// when a call fails, so tests read as the scenario they check.
pub struct TestInstance<M: fmi_export::FmuModel> {
    pub api: Exports2,
    pub c: fmi2Component,
    pub log: Box<LogCapture>,
    _model: std::marker::PhantomData<M>,
}

impl<M: fmi_export::FmuModel> TestInstance<M> {
    /// Instantiate as Co-Simulation with the model's own GUID.
    pub fn new(api: Exports2, name: &str) -> Self {
        Self::new_as(api, name, FMI2_CO_SIMULATION)
    }

    /// Instantiate for Model Exchange.
    pub fn new_model_exchange(api: Exports2, name: &str) -> Self {
        Self::new_as(api, name, FMI2_MODEL_EXCHANGE)
    }

    /// Instantiate as `fmu_type` (fmi2ModelExchange or fmi2CoSimulation).
    pub fn new_as(api: Exports2, name: &str, fmu_type: c_int) -> Self {
        let log = Box::new(LogCapture::default());
        let cb = log.callbacks();
        let guid = CString::new(M::table().guid()).unwrap();
        let name = CString::new(name).unwrap();
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        let c = unsafe {
            (api.instantiate)(
                name.as_ptr(),
                fmu_type,
                guid.as_ptr(),
                c"file:///tmp/resources".as_ptr(),
                &cb,
                0,
                0,
            )
        };
        assert!(!c.is_null(), "instantiate failed: {}", log.dump());
        TestInstance {
            api,
            c,
            log,
            _model: std::marker::PhantomData,
        }
    }

    /// The value reference of a variable.
    pub fn vr(name: &str) -> u32 {
        M::table()
            .by_name(name)
            .unwrap_or_else(|| panic!("no variable {name}"))
            .value_reference
    }

    /// Model Exchange, after [`TestInstance::initialize`]: the event iteration and
    /// continuous-time mode.
    pub fn enter_continuous_time(&self) {
        let mut info = fmi2EventInfo::default();
        // SAFETY: a test helper calling the FMU's exported functions on its live instance.
        unsafe {
            assert_eq!(
                (self.api.new_discrete_states)(self.c, &mut info),
                fmi2Status::OK
            );
            assert_eq!(
                (self.api.enter_continuous_time_mode)(self.c),
                fmi2Status::OK
            );
        }
    }

    /// Model Exchange: one explicit Euler step of the states from `t` over
    /// `h`, the importer's part of the work, for tests of the boundary.
    pub fn euler(&self, t: f64, h: f64) -> fmi2Status {
        let n = M::table().state_count();
        let (mut x, mut dx) = (vec![0.0; n], vec![0.0; n]);
        // SAFETY: a test helper calling the FMU's exported functions on its
        // live instance, with arrays of the lengths passed.
        unsafe {
            for s in [
                (self.api.set_time)(self.c, t),
                (self.api.get_continuous_states)(self.c, x.as_mut_ptr(), n),
                (self.api.get_derivatives)(self.c, dx.as_mut_ptr(), n),
            ] {
                if s != fmi2Status::OK {
                    return s;
                }
            }
            for (xi, di) in x.iter_mut().zip(&dx) {
                *xi += h * di;
            }
            let s = (self.api.set_time)(self.c, t + h);
            if s != fmi2Status::OK {
                return s;
            }
            (self.api.set_continuous_states)(self.c, x.as_ptr(), n)
        }
    }

    /// Enter and exit initialization (after `setup` ran on the instantiated FMU).
    pub fn initialize(&self) {
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        unsafe {
            assert_eq!(
                (self.api.setup_experiment)(self.c, 0, 0.0, 0.0, 0, 0.0),
                fmi2Status::OK
            );
            assert_eq!((self.api.enter_initialization_mode)(self.c), fmi2Status::OK);
            assert_eq!(
                (self.api.exit_initialization_mode)(self.c),
                fmi2Status::OK,
                "{}",
                self.log.dump()
            );
        }
    }

    pub fn get(&self, name: &str) -> f64 {
        let mut v = f64::NAN;
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        let st = unsafe { (self.api.get_real)(self.c, &Self::vr(name), 1, &mut v) };
        assert_eq!(st, fmi2Status::OK, "get {name}: {}", self.log.dump());
        v
    }

    pub fn get_bool(&self, name: &str) -> bool {
        let mut v = -1;
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        let st = unsafe { (self.api.get_boolean)(self.c, &Self::vr(name), 1, &mut v) };
        assert_eq!(st, fmi2Status::OK, "get {name}: {}", self.log.dump());
        v != 0
    }

    pub fn try_set(&self, name: &str, v: f64) -> fmi2Status {
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        unsafe { (self.api.set_real)(self.c, &Self::vr(name), 1, &v) }
    }

    pub fn set(&self, name: &str, v: f64) {
        assert_eq!(
            self.try_set(name, v),
            fmi2Status::OK,
            "set {name}: {}",
            self.log.dump()
        );
    }

    pub fn try_set_int(&self, name: &str, v: i32) -> fmi2Status {
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        unsafe { (self.api.set_integer)(self.c, &Self::vr(name), 1, &v) }
    }

    pub fn set_int(&self, name: &str, v: i32) {
        assert_eq!(
            self.try_set_int(name, v),
            fmi2Status::OK,
            "set {name}: {}",
            self.log.dump()
        );
    }

    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        unsafe { (self.api.do_step)(self.c, t, h, 1) }
    }

    /// Save the FMU state and serialize it: (state handle, bytes).
    pub fn save(&self) -> (fmi2FMUstate, Vec<u8>) {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        unsafe {
            assert_eq!((self.api.get_fmu_state)(self.c, &mut s), fmi2Status::OK);
            let mut n = 0;
            assert_eq!(
                (self.api.serialized_fmu_state_size)(self.c, s, &mut n),
                fmi2Status::OK
            );
            let mut bytes = vec![0u8; n];
            assert_eq!(
                (self.api.serialize_fmu_state)(self.c, s, bytes.as_mut_ptr().cast(), n),
                fmi2Status::OK
            );
            (s, bytes)
        }
    }

    /// Deserialize bytes into a new state handle (status and handle).
    pub fn deserialize(&self, bytes: &[u8]) -> (fmi2Status, fmi2FMUstate) {
        let mut s: fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        let st = unsafe {
            (self.api.deserialize_fmu_state)(self.c, bytes.as_ptr().cast(), bytes.len(), &mut s)
        };
        (st, s)
    }

    /// Restore a state handle. The FMU checks the handle's tag itself, which
    /// is what the tests rely on, so this is not `unsafe` for the caller.
    #[allow(clippy::not_unsafe_ptr_arg_deref)]
    pub fn restore(&self, s: fmi2FMUstate) {
        assert_eq!(
            // SAFETY: a test helper calling the FMU's exported functions on its live instance,
            // with arrays of the lengths passed.
            unsafe { (self.api.set_fmu_state)(self.c, s) },
            fmi2Status::OK
        );
    }

    pub fn free_state(&self, mut s: fmi2FMUstate) {
        assert_eq!(
            // SAFETY: a test helper calling the FMU's exported functions on its live instance,
            // with arrays of the lengths passed.
            unsafe { (self.api.free_fmu_state)(self.c, &mut s) },
            fmi2Status::OK
        );
    }
}

impl<M: fmi_export::FmuModel> Drop for TestInstance<M> {
    fn drop(&mut self) {
        // SAFETY: a test helper calling the FMU's exported functions on its live instance,
        // with arrays of the lengths passed.
        unsafe { (self.api.free_instance)(self.c) };
    }
}
