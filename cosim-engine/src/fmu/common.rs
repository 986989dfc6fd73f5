//! What both FMI versions' importers share: the log sink an FMU's logger
//! callback writes to (and the one function that reads its C strings), the
//! table-of-functions macro, the neutral call error, the interface choice,
//! platform folders and resource URIs. Nothing here names an FMI 2.0 or
//! 3.0 function; [`super::fmi2`] and [`super::fmi3`] sit on top of it.

use std::collections::VecDeque;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::path::Path;
use std::sync::Mutex;

use crate::error::{fail, Result};
use model_description::ModelDescription;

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
    pub(crate) fn new(verbosity: Verbosity, name: &str) -> LogSink {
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
    // A text of exactly MAX_LOG_TEXT bytes is marked as cut too: telling it
    // from a longer one would mean reading one byte past what the contract
    // promises is readable.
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
    pub(crate) fn new(call: &'static str, status: c_int, time: f64) -> CallError {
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
pub(crate) unsafe fn returned_text(p: *const c_char, func: &str, name: &str) -> Result<String> {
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

/// The most continuous states or event indicators taken from an FMU whose
/// description cannot say how many it has (each costs several vectors of
/// f64 in the group).
pub const MAX_ME_SIZE: usize = 1 << 24;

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

/// The Model Exchange vectors of one signature (both versions read them
/// the same way).
#[derive(Clone, Copy)]
pub enum Vector {
    States,
    Derivatives,
    Indicators,
    Nominals,
}
