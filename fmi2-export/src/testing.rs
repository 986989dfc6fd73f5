//! Helpers for tests that drive an FMU's exported functions in-process: a
//! logger that records every message. Not part of the FMU's C interface.

use std::ffi::{c_char, CStr};
use std::sync::Mutex;

use crate::ffi::{fmi2CallbackFunctions, fmi2ComponentEnvironment, fmi2Status};

/// One message the FMU logged.
#[derive(Debug, Clone)]
pub struct Logged {
    pub instance: String,
    pub status: fmi2Status,
    pub category: String,
    pub message: String,
}

/// Collects log messages; pass [`LogCapture::callbacks`] to fmi2Instantiate.
#[derive(Default)]
pub struct LogCapture {
    messages: Mutex<Vec<Logged>>,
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
        let logger = unsafe { std::mem::transmute::<Plain, Variadic>(plain) };
        fmi2CallbackFunctions {
            logger: Some(logger),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: self as *const Self as *mut _,
        }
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
            CStr::from_ptr(p).to_string_lossy().replace("%%", "%")
        }
    };
    let capture = &*(env as *const LogCapture);
    capture.messages.lock().unwrap().push(Logged {
        instance: text(instance),
        status,
        category: text(category),
        message: text(message),
    });
}
