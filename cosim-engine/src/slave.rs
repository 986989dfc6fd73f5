//! One FMU instance loaded from its shared library: every symbol the master
//! needs resolved up front, a logger that captures and prints messages, and
//! typed calls whose failures name the instance, the call and the time.

use std::collections::VecDeque;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use crate::error::{error, fail, Context, Result};
use fmi_ctypes::fmi2::*;
use fmi_ctypes::*;
use model_description::ModelDescription;

use crate::archive::FmuArchive;

extern "C" {
    /// The variadic logger in csrc/logger.c.
    fn harness_fmi2_logger(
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

/// How much of the FMUs' logging reaches the terminal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verbosity {
    /// Nothing (errors still end up in the error report).
    Quiet,
    /// Warnings, errors, fatal.
    Normal,
    /// Everything, with the FMUs' debug logging switched on.
    Debug,
}

/// Per-instance log: the last lines (for error reports) and the print filter.
pub struct LogSink {
    verbosity: Verbosity,
    /// The instance's name (FMI 3.0 log calls do not pass it).
    pub(crate) name: String,
    lines: Mutex<VecDeque<String>>,
}

const LOG_KEEP: usize = 200;

impl LogSink {
    fn new(verbosity: Verbosity, name: &str) -> LogSink {
        LogSink {
            verbosity,
            name: name.to_string(),
            lines: Mutex::new(VecDeque::new()),
        }
    }

    /// The last lines the FMU logged.
    pub fn tail(&self) -> Vec<String> {
        self.lines
            .lock()
            .map(|l| l.iter().cloned().collect())
            .unwrap_or_default()
    }
}

/// Whether a returned status is fmi2OK/fmi3OK or a warning: the only
/// success. Anything else, including integers outside the enumeration
/// (−1 from an FMU that did not write its out-argument), is a failure.
pub(crate) fn succeeded(status: c_int) -> bool {
    matches!(status, 0 | 1)
}

fn status_name(status: c_int) -> &'static str {
    match status {
        0 => "ok",
        1 => "warning",
        2 => "discard",
        3 => "error",
        4 => "fatal",
        5 => "pending",
        _ => "unknown-status",
    }
}

/// Called by the C shim with the formatted message.
#[no_mangle]
unsafe extern "C" fn harness_log_sink(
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

/// Hand one message from an FMU's logger callback to its [`LogSink`]. No
/// panic leaves this function: it runs inside a C callback of the FMU, and
/// unwinding into C is undefined (a panic is caught and the message
/// dropped). `instance` is `None` for FMI 3.0 (the sink knows the name).
///
/// # Safety
/// `env` is NULL or the boxed `LogSink` the master gave the instance, which
/// outlives it (a Slave frees its instance first); each string pointer is
/// NULL or readable up to its NUL or [`MAX_LOG_TEXT`] bytes.
pub(crate) unsafe fn deliver(
    env: *mut c_void,
    instance: Option<*const c_char>,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        // SAFETY: the caller's contract.
        unsafe {
            let sink = &*(env as *const LogSink);
            let name = match instance {
                Some(p) => c_text(p),
                None => sink.name.clone(),
            };
            sink.log(&name, status, &c_text(category), &c_text(message));
        }
    }));
}

/// The longest text read from one C string of an FMU: a message that has
/// no NUL within this many bytes is cut there instead of being read on.
pub const MAX_LOG_TEXT: usize = 64 * 1024;

/// A C string from an FMU or the logger shim as text (NULL: empty; cut at
/// [`MAX_LOG_TEXT`] bytes).
///
/// # Safety
/// `p` is NULL or readable up to its NUL or [`MAX_LOG_TEXT`] bytes.
pub(crate) unsafe fn c_text(p: *const c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    let mut n = 0;
    // SAFETY: the caller's contract: every byte before the NUL, and at most
    // MAX_LOG_TEXT of them, is readable.
    while n < MAX_LOG_TEXT && unsafe { *p.add(n) } != 0 {
        n += 1;
    }
    // SAFETY: the n bytes just read.
    let bytes = unsafe { std::slice::from_raw_parts(p.cast::<u8>(), n) };
    let mut text = String::from_utf8_lossy(bytes).into_owned();
    if n == MAX_LOG_TEXT {
        text.push_str(" [cut: no end of string within 64 KiB]");
    }
    text
}

impl LogSink {
    /// Print (as the verbosity says) and keep one message.
    pub(crate) fn log(&self, instance: &str, status: c_int, category: &str, message: &str) {
        let sink = self;
        let line = format!(
            "[{instance}] {} ({category}): {message}",
            status_name(status),
        );
        let show = match sink.verbosity {
            Verbosity::Quiet => false,
            Verbosity::Normal => status != 0,
            Verbosity::Debug => true,
        };
        if show {
            crate::say!("{line}");
        }
        if let Ok(mut lines) = sink.lines.lock() {
            if lines.len() == LOG_KEEP {
                lines.pop_front();
            }
            lines.push_back(line);
        }
    }
}

/// A struct of C functions resolved from a library by name (required
/// ones fail the load, optional ones are `None` when absent).
macro_rules! fmi_functions {
    ($(#[$doc:meta])* struct $name:ident {
        $( $field:ident : $sym:literal : $ty:ty ),* $(,)?
        ; optional: $( $ofield:ident : $osym:literal : $oty:ty ),* $(,)?
    }) => {
        $(#[$doc])*
        #[derive(Clone, Copy)]
        pub(crate) struct $name { $( pub(crate) $field: $ty, )* $( pub(crate) $ofield: Option<$oty>, )* }

        impl $name {
            /// Resolve all symbols; the first missing one is named in the error.
            ///
            /// # Safety
            /// The library must be of the FMI version these functions
            /// belong to: each symbol is taken to have the type the
            /// standard gives it.
            pub(crate) unsafe fn load(lib: &libloading::Library, path: &Path) -> Result<$name> {
                Ok($name {
                    $(
                        // SAFETY: the caller's contract (FMI 2.0 prototypes).
                        $field: *unsafe { lib.get::<$ty>(concat!($sym, "\0").as_bytes()) }
                            .map_err(|_| {
                                $crate::error::error!(Fmu, "{}: the shared library does not export {}", path.display(), $sym)
                            })?,
                    )*
                    $(
                        // SAFETY: as above.
                        $ofield: unsafe { lib.get::<$oty>(concat!($osym, "\0").as_bytes()) }
                            .ok()
                            .map(|s| *s),
                    )*
                })
            }
        }
    };
}

pub(crate) use fmi_functions;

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

/// Which of an FMU's interfaces an instance uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interface {
    CoSimulation,
    ModelExchange,
}

impl Interface {
    /// The interface a scenario asks for (`interface = "me" | "cs"`), or
    /// the default: Co-Simulation where the FMU has it, else Model
    /// Exchange.
    pub fn choose(md: &ModelDescription, asked: Option<&str>, inst: &str) -> Result<Interface> {
        let (cs, me) = (md.co_simulation.is_some(), md.model_exchange.is_some());
        match asked {
            None if cs => Ok(Interface::CoSimulation),
            None if me => Ok(Interface::ModelExchange),
            None => fail!(
                Fmu,
                "instance {inst}: {} has neither a Co-Simulation nor a Model Exchange interface",
                md.model_name
            ),
            Some("cs") if cs => Ok(Interface::CoSimulation),
            Some("me") if me => Ok(Interface::ModelExchange),
            Some(i @ ("cs" | "me")) => fail!(
                Scenario,
                "instance {inst}: interface = {i:?}, but {} has no {} interface",
                md.model_name,
                if i == "cs" {
                    "Co-Simulation"
                } else {
                    "Model Exchange"
                }
            ),
            Some(other) => fail!(
                Scenario,
                "instance {inst}: interface = {other:?}; use \"cs\" or \"me\""
            ),
        }
    }
}

/// A failed FMI call: which instance, which call, at what time, with what
/// status. Carries no heap data, so the step loop can return it freely.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CallError {
    pub call: &'static str,
    pub status: c_int,
    pub time: f64,
    /// Set when the master refused the call before making it (the status
    /// is then fmi2Error): why.
    pub refused: Option<&'static str>,
}

/// fmi2Discard.
pub const DISCARD: c_int = 2;

impl CallError {
    fn new(call: &'static str, status: c_int, time: f64) -> CallError {
        CallError {
            call,
            status,
            time,
            refused: None,
        }
    }

    /// The master refused to make the call (the arguments were wrong).
    pub fn refused(call: &'static str, time: f64, why: &'static str) -> CallError {
        CallError {
            call,
            status: 3,
            time,
            refused: Some(why),
        }
    }

    /// The status as the standard names it; a value outside the
    /// standard's enumeration is named with its number (an FMU may return
    /// any integer).
    pub fn status_name(&self) -> std::borrow::Cow<'static, str> {
        match self.refused {
            Some(why) => why.into(),
            None if (0..=5).contains(&self.status) => status_name(self.status).into(),
            None => format!(
                "the status {}, which is not one of the standard's values (0 to 5)",
                self.status
            )
            .into(),
        }
    }

    /// Whether the FMU reported fmi2Fatal (no further calls allowed).
    /// fmi2Pending (5) is not fatal; it is simply not expected here, since
    /// the master never asks for asynchronous steps.
    pub fn is_fatal(&self) -> bool {
        self.status == 4
    }
}

/// How a step ended that did not end normally but did not fail either.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Discarded {
    /// The FMU reports fmi2Terminated = true: it has finished, at this
    /// (last successful) time.
    Terminated { last_successful_time: f64 },
    /// A discard that is not a termination (the FMU could not complete the
    /// step and does not say it has finished).
    NotTerminated { last_successful_time: Option<f64> },
}

/// The C string an FMU returned, or an error naming the function when it
/// returned NULL.
///
/// # Safety
/// `p` must be NULL or point to a NUL-terminated string.
unsafe fn returned_text(p: *const c_char, func: &str, name: &str) -> Result<String> {
    if p.is_null() {
        fail!(
            Fmu,
            "instance {name}: {func} returned NULL instead of a string"
        );
    }
    // SAFETY: non-NULL and NUL-terminated by the caller's contract.
    Ok(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// Where the platform's binaries live inside an FMU (FMI 2.0 §2.4).
pub fn platform_folder() -> &'static str {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => "linux64",
        ("linux", "x86") => "linux32",
        ("windows", "x86_64") => "win64",
        ("windows", "x86") => "win32",
        ("macos", _) => "darwin64",
        _ => "unsupported-platform",
    }
}

/// Where the platform's binaries live inside an FMI 3.0 FMU (FMI 3.0
/// §2.5.1.1: architecture-OS).
pub fn platform_folder3() -> &'static str {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => "x86_64-linux",
        ("linux", "x86") => "x86-linux",
        ("linux", "aarch64") => "aarch64-linux",
        ("windows", "x86_64") => "x86_64-windows",
        ("windows", "x86") => "x86-windows",
        ("macos", "x86_64") => "x86_64-darwin",
        ("macos", "aarch64") => "aarch64-darwin",
        _ => "unsupported-platform",
    }
}

/// The FMI 2.0 side of an instance.
pub(crate) struct Api2 {
    f: Functions,
    /// Present for a Model Exchange instance.
    me: Option<MeFunctions>,
    /// Owned; freed after fmi2FreeInstance.
    callbacks: *mut fmi2CallbackFunctions,
}

/// The C functions of the instance's FMI version. The FMI 2.0 table stays
/// inline: it is on every call of the Co-Simulation step loop.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Api {
    V2(Api2),
    V3(Box<crate::import3::Api3>),
}

/// A live FMU instance, FMI 2.0 or 3.0, Co-Simulation or Model Exchange:
/// one set of typed calls whatever the version (the FMI 3.0 functions in
/// [`crate::import3`]). Dropping it frees the instance (and terminates it
/// first when that is still legal), then unloads the library.
pub struct Slave {
    pub name: String,
    /// The FMI 2.0-shaped description (for FMI 3.0: its scalar view).
    pub description: ModelDescription,
    pub interface: Interface,
    api: Api,
    pub(crate) c: fmi2Component,
    pub(crate) sink: Box<LogSink>,
    /// Whether fmi2Terminate is still due / further calls are allowed.
    initialized: bool,
    fatal: bool,
    _lib: libloading::Library,
    archive: std::sync::Arc<FmuArchive>,
}

/// The most continuous states or event indicators taken from an FMU whose
/// description cannot say how many it has (each costs several vectors of
/// f64 in the group).
pub const MAX_ME_SIZE: usize = 1 << 24;

/// Dispatch one call to the instance's FMI version: `v2 => |f| ...` gets
/// the FMI 2.0 functions, `v3 => |f| ...` the FMI 3.0 ones; both give a
/// raw status and the call's name.
macro_rules! versioned {
    ($self:ident, $t:expr, v2 => |$f2:ident| $e2:expr, v3 => |$f3:ident| $e3:expr $(,)?) => {{
        let (call, s) = match &mut $self.api {
            Api::V2($f2) => $e2,
            Api::V3($f3) => $e3,
        };
        $self.check(call, s, $t)
    }};
}

impl Slave {
    /// Load the archive's binary and instantiate it as Co-Simulation.
    pub fn instantiate(
        archive: impl Into<std::sync::Arc<FmuArchive>>,
        name: &str,
        verbosity: Verbosity,
    ) -> Result<Slave> {
        Self::instantiate_as(archive, name, verbosity, Interface::CoSimulation)
    }

    /// Load the archive's binary and instantiate it with this interface.
    pub fn instantiate_as(
        archive: impl Into<std::sync::Arc<FmuArchive>>,
        name: &str,
        verbosity: Verbosity,
        interface: Interface,
    ) -> Result<Slave> {
        let archive: std::sync::Arc<FmuArchive> = archive.into();
        let md = &archive.description;
        let fmi3 = archive.fmi3.is_some();
        let identifier = match interface {
            Interface::CoSimulation => md.co_simulation.as_ref().map(|c| &c.model_identifier),
            Interface::ModelExchange => md.model_exchange.as_ref().map(|m| &m.model_identifier),
        };
        let identifier = identifier.ok_or_else(|| {
            error!(
                Fmu,
                "{}: the FMU has no {} interface",
                md.model_name,
                match interface {
                    Interface::CoSimulation => "Co-Simulation",
                    Interface::ModelExchange => "Model Exchange",
                }
            )
        })?;
        let lib_path: PathBuf = archive
            .dir
            .join("binaries")
            .join(if fmi3 {
                platform_folder3()
            } else {
                platform_folder()
            })
            .join(format!("{identifier}{}", std::env::consts::DLL_SUFFIX));
        if !lib_path.is_file() {
            fail!(
                Fmu,
                "instance {name}: the FMU has no binary for this platform (expected {})",
                lib_path
                    .strip_prefix(&archive.dir)
                    .unwrap_or(&lib_path)
                    .display()
            );
        }
        // SAFETY: loading a shared library runs its initializers; that is the
        // point of importing an FMU.
        let lib = unsafe { libloading::Library::new(&lib_path) }.map_err(|e| {
            let hint = if e.to_string().contains("undefined symbol: _Py") || e.to_string().contains("undefined symbol: Py") {
                "\nhint: the FMU expects a Python interpreter in the process (a pythonfmu FMU?); \
                 start the master with libpython preloaded, e.g. LD_PRELOAD=$(python3 -c \
                 \"import sysconfig as s; print(s.get_config_var('LIBDIR') + '/' + s.get_config_var('INSTSONAME'))\")"
            } else {
                ""
            };
            error!(Fmu, "instance {name}: cannot load {}: {e}{hint}", lib_path.display())
        })?;
        let sink = Box::new(LogSink::new(verbosity, name));
        let (api, c) = if fmi3 {
            crate::import3::instantiate(
                &lib, &lib_path, &archive, name, verbosity, interface, &sink,
            )?
        } else {
            Self::instantiate2(&lib, &lib_path, &archive, name, verbosity, interface, &sink)?
        };
        Ok(Slave {
            name: name.to_string(),
            description: archive.description.clone(),
            interface,
            api,
            c,
            sink,
            initialized: false,
            fatal: false,
            _lib: lib,
            archive,
        })
    }

    /// The FMI 2.0 functions and the instance.
    fn instantiate2(
        lib: &libloading::Library,
        lib_path: &Path,
        archive: &FmuArchive,
        name: &str,
        verbosity: Verbosity,
        interface: Interface,
        sink: &LogSink,
    ) -> Result<(Api, fmi2Component)> {
        let md = &archive.description;
        // SAFETY: an FMI 2.0 library (its description says so).
        let f = unsafe { Functions::load(lib, lib_path) }
            .with_context(|| format!("instance {name}"))?;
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
            logger: Some(harness_fmi2_logger),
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
        Ok((Api::V2(Api2 { f, me, callbacks }), c))
    }

    /// The FMI version of the instance (2 or 3).
    pub fn fmi_version(&self) -> u32 {
        match self.api {
            Api::V2(_) => 2,
            Api::V3(_) => 3,
        }
    }

    /// The last lines the FMU logged.
    pub fn log_tail(&self) -> Vec<String> {
        self.sink.tail()
    }

    pub(crate) fn check(
        &mut self,
        call: &'static str,
        status: c_int,
        time: f64,
    ) -> Result<(), CallError> {
        match status {
            0 | 1 => Ok(()),
            s => {
                // Fatal: no call at all any more. Error (or an unknown
                // status): only fmi2Reset/fmi2FreeInstance may follow, so no
                // fmi2Terminate either. Discard and Pending leave the
                // instance usable.
                if s == 4 {
                    self.fatal = true;
                }
                if s == 3 || s == 4 || !(0..=5).contains(&s) {
                    self.initialized = false;
                }
                Err(CallError::new(call, s, time))
            }
        }
    }

    pub fn set_debug_logging(&mut self, on: bool) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, 0.0,
            // SAFETY: a live instance; no categories.
            v2 => |a| ("fmi2SetDebugLogging", unsafe { (a.f.set_debug_logging)(c, i32::from(on), 0, std::ptr::null()) }),
            v3 => |a| a.set_debug_logging(c, on),
        )
    }

    /// FMI 2.0: fmi2SetupExperiment. FMI 3.0 passes these to
    /// fmi3EnterInitializationMode: they are kept until then.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), CallError> {
        let c = self.c;
        let (defined, stop_time) = match stop {
            Some(t) => (FMI2_TRUE, t),
            None => (FMI2_FALSE, 0.0),
        };
        versioned!(self, start,
            // SAFETY: a live instance.
            v2 => |a| ("fmi2SetupExperiment", unsafe { (a.f.setup_experiment)(c, FMI2_FALSE, 0.0, start, defined, stop_time) }),
            v3 => |a| a.setup_experiment(start, stop),
        )
    }

    pub fn enter_initialization_mode(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: a live instance.
            v2 => |a| ("fmi2EnterInitializationMode", unsafe { (a.f.enter_initialization_mode)(c) }),
            v3 => |a| a.enter_initialization_mode(c),
        )
    }

    pub fn exit_initialization_mode(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: a live instance.
            v2 => |a| ("fmi2ExitInitializationMode", unsafe { (a.f.exit_initialization_mode)(c) }),
            v3 => |a| a.exit_initialization_mode(c),
        )?;
        self.initialized = true;
        Ok(())
    }

    /// Refuse a call whose value slice does not match its value references:
    /// the FMU would read or write past the slice.
    fn same_length(call: &'static str, vrs: usize, values: usize, t: f64) -> Result<(), CallError> {
        if vrs == values {
            Ok(())
        } else {
            Err(CallError::refused(
                call,
                t,
                "refused by the master: the value array's length differs from the value references'",
            ))
        }
    }

    pub fn get_real(&mut self, vr: &[u32], out: &mut [f64], t: f64) -> Result<(), CallError> {
        Self::same_length("fmi2GetReal", vr.len(), out.len(), t)?;
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements.
            v2 => |a| ("fmi2GetReal", unsafe { (a.f.get_real)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) }),
            v3 => |a| a.get_float64(c, vr, out),
        )
    }

    pub fn get_integer(&mut self, vr: &[u32], out: &mut [i32], t: f64) -> Result<(), CallError> {
        Self::same_length("fmi2GetInteger", vr.len(), out.len(), t)?;
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements.
            v2 => |a| ("fmi2GetInteger", unsafe { (a.f.get_integer)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) }),
            v3 => |a| a.get_int32(c, vr, out),
        )
    }

    /// Enumerations: Integer in FMI 2.0, Int64 in FMI 3.0 (values outside
    /// 32 bits are refused).
    pub fn get_enumeration(
        &mut self,
        vr: &[u32],
        out: &mut [i32],
        t: f64,
    ) -> Result<(), CallError> {
        Self::same_length("fmi2GetInteger", vr.len(), out.len(), t)?;
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements.
            v2 => |a| ("fmi2GetInteger", unsafe { (a.f.get_integer)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) }),
            v3 => |a| a.get_int64_as_i32(c, vr, out),
        )
    }

    pub fn get_boolean(&mut self, vr: &[u32], out: &mut [i32], t: f64) -> Result<(), CallError> {
        Self::same_length("fmi2GetBoolean", vr.len(), out.len(), t)?;
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements.
            v2 => |a| ("fmi2GetBoolean", unsafe { (a.f.get_boolean)(c, vr.as_ptr(), vr.len(), out.as_mut_ptr()) }),
            v3 => |a| a.get_boolean(c, vr, out),
        )
    }

    /// Read strings into `out`, each as its bytes plus a terminating NUL
    /// (the buffers are reused: no allocation once they are large enough).
    pub fn get_strings(
        &mut self,
        vr: &[u32],
        ptrs: &mut [fmi2String],
        out: &mut [Vec<u8>],
        t: f64,
    ) -> Result<(), CallError> {
        Self::same_length("fmi2GetString", vr.len(), ptrs.len(), t)?;
        Self::same_length("fmi2GetString", vr.len(), out.len(), t)?;
        ptrs.fill(std::ptr::null());
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements.
            v2 => |a| ("fmi2GetString", unsafe { (a.f.get_string)(c, vr.as_ptr(), vr.len(), ptrs.as_mut_ptr()) }),
            v3 => |a| a.get_string(c, vr, ptrs),
        )?;
        for (p, o) in ptrs.iter().zip(out.iter_mut()) {
            o.clear();
            if p.is_null() {
                return Err(CallError::refused(
                    "fmi2GetString",
                    t,
                    "returned a NULL string",
                ));
            }
            // SAFETY: the FMU returned a NUL-terminated string, valid until
            // its next call; it is copied before that.
            o.extend_from_slice(unsafe { CStr::from_ptr(*p) }.to_bytes_with_nul());
        }
        Ok(())
    }

    pub fn set_real(&mut self, vr: &[u32], v: &[f64], t: f64) -> Result<(), CallError> {
        Self::same_length("fmi2SetReal", vr.len(), v.len(), t)?;
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements.
            v2 => |a| ("fmi2SetReal", unsafe { (a.f.set_real)(c, vr.as_ptr(), vr.len(), v.as_ptr()) }),
            v3 => |a| a.set_float64(c, vr, v),
        )
    }

    pub fn set_integer(&mut self, vr: &[u32], v: &[i32], t: f64) -> Result<(), CallError> {
        Self::same_length("fmi2SetInteger", vr.len(), v.len(), t)?;
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements.
            v2 => |a| ("fmi2SetInteger", unsafe { (a.f.set_integer)(c, vr.as_ptr(), vr.len(), v.as_ptr()) }),
            v3 => |a| a.set_int32(c, vr, v),
        )
    }

    /// Enumerations: Integer in FMI 2.0, Int64 in FMI 3.0.
    pub fn set_enumeration(&mut self, vr: &[u32], v: &[i32], t: f64) -> Result<(), CallError> {
        Self::same_length("fmi2SetInteger", vr.len(), v.len(), t)?;
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements.
            v2 => |a| ("fmi2SetInteger", unsafe { (a.f.set_integer)(c, vr.as_ptr(), vr.len(), v.as_ptr()) }),
            v3 => |a| a.set_int64_from_i32(c, vr, v),
        )
    }

    pub fn set_boolean(&mut self, vr: &[u32], v: &[i32], t: f64) -> Result<(), CallError> {
        Self::same_length("fmi2SetBoolean", vr.len(), v.len(), t)?;
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements.
            v2 => |a| ("fmi2SetBoolean", unsafe { (a.f.set_boolean)(c, vr.as_ptr(), vr.len(), v.as_ptr()) }),
            v3 => |a| a.set_boolean(c, vr, v),
        )
    }

    pub fn set_string(&mut self, vr: u32, v: &str, t: f64) -> Result<(), CallError> {
        let text = CString::new(v).map_err(|_| {
            CallError::refused("fmi2SetString", t, "the text contains a NUL character")
        })?;
        let p = text.as_ptr();
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; one value reference, one NUL-terminated string.
            v2 => |a| ("fmi2SetString", unsafe { (a.f.set_string)(c, &vr, 1, &p) }),
            v3 => |a| a.set_string(c, std::slice::from_ref(&vr), std::slice::from_ref(&p)),
        )
    }

    /// Set strings held as bytes with a terminating NUL (as
    /// [`Slave::get_strings`] fills them); `ptrs` is scratch space.
    pub fn set_strings(
        &mut self,
        vr: &[u32],
        values: &[Vec<u8>],
        ptrs: &mut [fmi2String],
        t: f64,
    ) -> Result<(), CallError> {
        Self::same_length("fmi2SetString", vr.len(), values.len(), t)?;
        Self::same_length("fmi2SetString", vr.len(), ptrs.len(), t)?;
        for (p, v) in ptrs.iter_mut().zip(values) {
            if v.last() != Some(&0) || v[..v.len() - 1].contains(&0) {
                return Err(CallError::refused(
                    "fmi2SetString",
                    t,
                    "refused by the master: a string is not NUL-terminated exactly once",
                ));
            }
            *p = v.as_ptr().cast();
        }
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live instance; both arrays hold vr.len() elements, each
            // string NUL-terminated (checked) and alive for the call.
            v2 => |a| ("fmi2SetString", unsafe { (a.f.set_string)(c, vr.as_ptr(), vr.len(), ptrs.as_ptr()) }),
            v3 => |a| a.set_string(c, vr, ptrs),
        )
    }

    /// After a step returned fmi2Discard: ask the FMU whether it has
    /// terminated (FMI 2.0 §4.2.3) and at what time it stopped. (FMI 3.0:
    /// what fmi3DoStep said.)
    pub fn discarded(&mut self) -> Discarded {
        let c = self.c;
        let a = match &mut self.api {
            Api::V2(a) => a,
            Api::V3(a) => return a.discarded(),
        };
        let mut terminated = 0;
        // SAFETY: live instance; the out-pointer is a local.
        let asked =
            a.f.get_boolean_status
                .map(|f| unsafe { f(c, FMI2_TERMINATED, &mut terminated) });
        let mut last = f64::NAN;
        let time = a.f.get_real_status.and_then(|f| {
            // SAFETY: live instance; the out-pointer is a local.
            let s = unsafe { f(c, FMI2_LAST_SUCCESSFUL_TIME, &mut last) };
            (succeeded(s) && last.is_finite()).then_some(last)
        });
        match (asked, time) {
            (Some(0 | 1), Some(t)) if terminated != 0 => Discarded::Terminated {
                last_successful_time: t,
            },
            _ => Discarded::NotTerminated {
                last_successful_time: time,
            },
        }
    }

    /// One step. A fmi2Discard comes back as an error with status
    /// [`DISCARD`]; ask [`Slave::discarded`] what it means. (FMI 3.0: a
    /// step after which the FMU asks to terminate comes back the same way.)
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        let c = self.c;
        let (call, s) = match &mut self.api {
            Api::V2(a) => {
                let Some(do_step) = a.f.do_step else {
                    return Err(CallError::refused(
                        "fmi2DoStep",
                        t,
                        "refused by the master: a Model Exchange instance has no fmi2DoStep",
                    ));
                };
                // SAFETY: live instance.
                ("fmi2DoStep", unsafe { do_step(c, t, h, FMI2_TRUE) })
            }
            Api::V3(a) => a.do_step(c, t, h),
        };
        if s == DISCARD {
            return Err(CallError::new(call, s, t));
        }
        self.check(call, s, t)
    }

    pub fn set_time(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live Model Exchange instance.
            v2 => |a| ("fmi2SetTime", match a.me { Some(me) => unsafe { (me.set_time)(c, t) }, None => NOT_ME }),
            v3 => |a| a.set_time(c, t),
        )
    }

    pub fn set_continuous_states(&mut self, x: &[f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live Model Exchange instance; the array holds x.len() values.
            v2 => |a| ("fmi2SetContinuousStates", match a.me { Some(me) => unsafe { (me.set_continuous_states)(c, x.as_ptr(), x.len()) }, None => NOT_ME }),
            v3 => |a| a.set_continuous_states(c, x),
        )
    }

    pub fn get_continuous_states(&mut self, x: &mut [f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live Model Exchange instance; the array holds x.len() values.
            v2 => |a| ("fmi2GetContinuousStates", match a.me { Some(me) => unsafe { (me.get_continuous_states)(c, x.as_mut_ptr(), x.len()) }, None => NOT_ME }),
            v3 => |a| a.get_vector(c, crate::import3::Vector::States, x),
        )
    }

    pub fn get_derivatives(&mut self, dx: &mut [f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live Model Exchange instance; the array holds dx.len() values.
            v2 => |a| ("fmi2GetDerivatives", match a.me { Some(me) => unsafe { (me.get_derivatives)(c, dx.as_mut_ptr(), dx.len()) }, None => NOT_ME }),
            v3 => |a| a.get_vector(c, crate::import3::Vector::Derivatives, dx),
        )
    }

    pub fn get_event_indicators(&mut self, z: &mut [f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live Model Exchange instance; the array holds z.len() values.
            v2 => |a| ("fmi2GetEventIndicators", match a.me { Some(me) => unsafe { (me.get_event_indicators)(c, z.as_mut_ptr(), z.len()) }, None => NOT_ME }),
            v3 => |a| a.get_vector(c, crate::import3::Vector::Indicators, z),
        )
    }

    pub fn get_nominals(&mut self, x: &mut [f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live Model Exchange instance; the array holds x.len() values.
            v2 => |a| ("fmi2GetNominalsOfContinuousStates", match a.me { Some(me) => unsafe { (me.get_nominals)(c, x.as_mut_ptr(), x.len()) }, None => NOT_ME }),
            v3 => |a| a.get_vector(c, crate::import3::Vector::Nominals, x),
        )
    }

    pub fn enter_event_mode(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live Model Exchange instance.
            v2 => |a| ("fmi2EnterEventMode", match a.me { Some(me) => unsafe { (me.enter_event_mode)(c) }, None => NOT_ME }),
            v3 => |a| a.enter_event_mode(c),
        )
    }

    /// fmi2NewDiscreteStates (FMI 3.0: fmi3UpdateDiscreteStates, its
    /// results in the same struct).
    pub fn new_discrete_states(&mut self, t: f64) -> Result<fmi2EventInfo, CallError> {
        let c = self.c;
        let mut info = fmi2EventInfo::default();
        let (call, s) = match &mut self.api {
            Api::V2(a) => {
                let Some(me) = a.me else {
                    return Err(CallError::refused(
                        "fmi2NewDiscreteStates",
                        t,
                        "refused by the master: not a Model Exchange instance",
                    ));
                };
                // SAFETY: live Model Exchange instance; the out-pointer is a local.
                ("fmi2NewDiscreteStates", unsafe {
                    (me.new_discrete_states)(c, &mut info)
                })
            }
            Api::V3(a) => a.update_discrete_states(c, &mut info),
        };
        self.check(call, s, t)?;
        Ok(info)
    }

    pub fn enter_continuous_time_mode(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            // SAFETY: live Model Exchange instance.
            v2 => |a| ("fmi2EnterContinuousTimeMode", match a.me { Some(me) => unsafe { (me.enter_continuous_time_mode)(c) }, None => NOT_ME }),
            v3 => |a| a.enter_continuous_time_mode(c),
        )
    }

    /// `fmi2CompletedIntegratorStep`: (enter event mode, terminate).
    pub fn completed_integrator_step(&mut self, t: f64) -> Result<(bool, bool), CallError> {
        let c = self.c;
        let (mut event, mut terminate) = (false, false);
        versioned!(self, t,
            v2 => |a| ("fmi2CompletedIntegratorStep", match a.me {
                Some(me) => {
                    let (mut e, mut x) = (FMI2_FALSE, FMI2_FALSE);
                    // SAFETY: live Model Exchange instance; the out-pointers are locals.
                    let s = unsafe { (me.completed_integrator_step)(c, FMI2_TRUE, &mut e, &mut x) };
                    (event, terminate) = (e != FMI2_FALSE, x != FMI2_FALSE);
                    s
                }
                None => NOT_ME,
            }),
            v3 => |a| a.completed_integrator_step(c, &mut event, &mut terminate),
        )?;
        Ok((event, terminate))
    }

    /// A Model Exchange instance's numbers of continuous states and event
    /// indicators: FMI 2.0 from the description, FMI 3.0 from the FMU.
    pub fn state_sizes(&mut self, t: f64) -> crate::error::Result<(usize, usize)> {
        let c = self.c;
        let (nx, nz) = match &mut self.api {
            Api::V2(_) => {
                let nz = self.description.number_of_event_indicators.unwrap_or(0) as usize;
                if nz > MAX_ME_SIZE {
                    crate::error::fail!(
                        Fmu,
                        "instance {}: numberOfEventIndicators = {nz} is more than the \
                         {MAX_ME_SIZE} the master accepts",
                        self.name
                    );
                }
                return Ok((self.description.model_structure.derivatives().len(), nz));
            }
            Api::V3(a) => {
                let ((call, s), nx, nz) = a.sizes(c);
                self.check(call, s, t).map_err(|e| {
                    crate::error::error!(
                        Call,
                        "instance {}: {} returned {}",
                        self.name,
                        e.call,
                        e.status_name()
                    )
                })?;
                (nx, nz)
            }
        };
        // The FMU's numbers size every vector the group allocates: they
        // must be the ones its description declares (structural parameters
        // at their start values: the master sets none).
        let declared = self
            .archive
            .fmi3
            .as_ref()
            .and_then(|md| md.declared_state_sizes());
        let inst = &self.name;
        match declared {
            Some(d) if d == (nx as u64, nz as u64) => Ok((nx, nz)),
            Some((dx, dz)) => crate::error::fail!(
                Fmu,
                "instance {inst}: fmi3GetNumberOfContinuousStates/EventIndicators report {nx} \
                 continuous states and {nz} event indicators, but its description declares \
                 {dx} and {dz}"
            ),
            None if nx.max(nz) <= MAX_ME_SIZE => Ok((nx, nz)),
            None => crate::error::fail!(
                Fmu,
                "instance {inst}: fmi3GetNumberOfContinuousStates/EventIndicators report {nx} \
                 continuous states and {nz} event indicators, more than the {MAX_ME_SIZE} the \
                 master accepts from an FMU whose description does not say how many"
            ),
        }
    }

    /// Terminate (when still legal) and free now, rather than on drop.
    pub fn finish(mut self) -> Result<(), CallError> {
        let r = self.terminate();
        drop(self);
        r
    }

    fn terminate(&mut self) -> Result<(), CallError> {
        if self.initialized && !self.fatal {
            self.initialized = false;
            let c = self.c;
            return versioned!(self, f64::NAN,
                // SAFETY: a live instance.
                v2 => |a| ("fmi2Terminate", unsafe { (a.f.terminate)(c) }),
                v3 => |a| a.terminate(c),
            );
        }
        Ok(())
    }
}

/// The status a refused Model Exchange call on a Co-Simulation FMI 2.0
/// instance reports (fmi2Error; no call is made).
const NOT_ME: c_int = 3;

impl Drop for Slave {
    fn drop(&mut self) {
        let _ = self.terminate();
        // After fmi2Fatal no call is allowed, not even fmi2FreeInstance
        // (FMI 2.0 §2.1.3); the instance is leaked deliberately.
        if !self.fatal {
            match &self.api {
                Api::V2(a) => {
                    // SAFETY: a live instance; the callbacks came from
                    // Box::into_raw and the instance no longer uses them.
                    unsafe {
                        (a.f.free_instance)(self.c);
                        drop(Box::from_raw(a.callbacks));
                    }
                }
                Api::V3(a) => a.free_instance(self.c),
            }
        }
    }
}

/// `file:///…` URI of a folder, percent-encoding what is not safe in a path.
pub fn resource_uri(dir: &Path) -> String {
    let path = dir.to_string_lossy().replace('\\', "/");
    let mut out = String::from("file://");
    if !path.starts_with('/') {
        out.push('/');
    }
    for b in path.bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' | b':' => {
                out.push(b as char)
            }
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn md(interfaces: &str) -> ModelDescription {
        model_description::from_xml(&format!(
            r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{{m}}">
  {interfaces}
  <ModelVariables/>
  <ModelStructure/>
</fmiModelDescription>"#
        ))
        .unwrap()
    }

    #[test]
    fn the_interface_is_the_one_asked_for_else_co_simulation_where_present() {
        let cs = r#"<CoSimulation modelIdentifier="m"/>"#;
        let me = r#"<ModelExchange modelIdentifier="m"/>"#;
        let both = md(&format!("{me}{cs}"));
        assert_eq!(
            Interface::choose(&both, None, "i").unwrap(),
            Interface::CoSimulation
        );
        assert_eq!(
            Interface::choose(&both, Some("me"), "i").unwrap(),
            Interface::ModelExchange
        );
        assert_eq!(
            Interface::choose(&both, Some("cs"), "i").unwrap(),
            Interface::CoSimulation
        );
        let only_me = md(me);
        assert_eq!(
            Interface::choose(&only_me, None, "i").unwrap(),
            Interface::ModelExchange
        );
        let e = Interface::choose(&only_me, Some("cs"), "i")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("interface = \"cs\", but m has no Co-Simulation interface"),
            "{e}"
        );
        let e = Interface::choose(&md(cs), Some("me"), "i")
            .unwrap_err()
            .to_string();
        assert!(e.contains("no Model Exchange interface"), "{e}");
        let e = Interface::choose(&both, Some("ME"), "i")
            .unwrap_err()
            .to_string();
        assert!(e.contains("use \"cs\" or \"me\""), "{e}");
        let e = Interface::choose(&md(""), None, "i")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("neither a Co-Simulation nor a Model Exchange interface"),
            "{e}"
        );
    }
}
