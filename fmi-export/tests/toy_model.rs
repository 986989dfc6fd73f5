//! The generic layer on a toy model that has every base type and can be
//! made to panic or fail: panics become fmi2Fatal, strings and booleans
//! round-trip, model errors put the instance into the error state.

use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};
use std::sync::LazyLock;

use fmi_export::ffi::*;
use fmi_export::fmi2::functions as api;
use fmi_export::{Context, FmuModel, ModelError, ModelInfo, ModelTable, Settable, Var};
use fmu_testkit::LogCapture;
use serde::{Deserialize, Serialize};

#[derive(Clone, Serialize, Deserialize)]
struct Toy {
    gain: f64,
    u: f64,
    y: f64,
    enabled: bool,
    label: String,
    mode: i32,
}

thread_local! {
    /// Toy models dropped on this thread (instances and FMU states).
    static DROPS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

impl Drop for Toy {
    fn drop(&mut self) {
        DROPS.with(|d| d.set(d.get() + 1));
    }
}

fn drops() -> usize {
    DROPS.with(|d| d.get())
}

static TABLE: LazyLock<ModelTable<Toy>> = LazyLock::new(|| {
    ModelTable::new(
        ModelInfo {
            model_name: "toy",
            model_identifier: "toy",
            description: "test model",
            author: "tests",
            version: "0",
            start_time: 0.0,
            stop_time: 1.0,
            step_size: 0.1,
        },
        vec![
            Var::real("u", 0, |m: &Toy| m.u)
                .input(|m, v| m.u = v, 0.0)
                .describe("input"),
            Var::real("y", 1, |m: &Toy| m.y)
                .output(&["u"])
                .describe("gain * u"),
            Var::real("gain", 2, |m: &Toy| m.gain)
                .parameter(|m, v| m.gain = v, 2.0)
                .tunable()
                .describe("gain"),
            Var::boolean("enabled", 3, |m: &Toy| m.enabled)
                .parameter(|m, v| m.enabled = v, true)
                .describe("flag"),
            Var::string("label", 4, |m: &Toy| m.label.as_str())
                .string_parameter(|m, v| m.label = v.to_string(), "hello %s 100%")
                .describe("label"),
            Var::integer("mode", 5, |m: &Toy| m.mode)
                .parameter(|m, v| m.mode = v, 0)
                .min(0.0)
                .max(2.0)
                .describe("0 ok, 1 panic in step, 2 fail in step"),
        ],
    )
});

impl FmuModel for Toy {
    fn table() -> &'static ModelTable<Self> {
        &TABLE
    }
    fn blank() -> Self {
        Toy {
            gain: 0.0,
            u: 0.0,
            y: 0.0,
            enabled: false,
            label: String::new(),
            mode: 0,
        }
    }
    fn exit_initialization(&mut self, _: &Context, _: f64) -> Result<(), ModelError> {
        Ok(())
    }
    fn update_outputs(&mut self, _: &Context, _: f64) {
        self.y = self.gain * self.u;
    }
    fn do_step(&mut self, ctx: &Context, _t: f64, _h: f64) -> Result<(), ModelError> {
        match self.mode {
            1 => panic!("toy model panics on purpose"),
            2 => Err("toy model fails on purpose".into()),
            _ => {
                ctx.warning("a warning with 50% of a format %d");
                Ok(())
            }
        }
    }
}

fn instantiate(log: &LogCapture) -> fmi2Component {
    let cb = log.callbacks();
    let g = CString::new(Toy::table().guid()).unwrap();
    let c = unsafe {
        api::instantiate::<Toy>(
            c"toy".as_ptr(),
            FMI2_CO_SIMULATION,
            g.as_ptr(),
            null(),
            &cb,
            0,
            0,
        )
    };
    assert!(!c.is_null());
    c
}

unsafe fn init(c: fmi2Component) {
    assert_eq!(api::enter_initialization_mode::<Toy>(c), fmi2Status::OK);
    assert_eq!(api::exit_initialization_mode::<Toy>(c), fmi2Status::OK);
}

#[test]
fn panic_in_a_step_becomes_fatal_with_a_log_line() {
    let log = LogCapture::default();
    let c = instantiate(&log);
    unsafe {
        assert_eq!(api::set_integer::<Toy>(c, &5, 1, &1), fmi2Status::OK);
        init(c);
        assert_eq!(api::do_step::<Toy>(c, 0.0, 0.1, 0), fmi2Status::Fatal);
        assert!(log.contains("fmi2DoStep: internal error (panic): toy model panics on purpose"));
        assert_eq!(api::do_step::<Toy>(c, 0.0, 0.1, 0), fmi2Status::Error);
        assert!(log.contains("illegal call in state fatal"));
        assert_eq!(
            api::reset::<Toy>(c),
            fmi2Status::Error,
            "only free after fatal"
        );
        api::free_instance::<Toy>(c);
    }
}

#[test]
fn model_error_puts_the_instance_in_error_state() {
    let log = LogCapture::default();
    let c = instantiate(&log);
    unsafe {
        assert_eq!(api::set_integer::<Toy>(c, &5, 1, &2), fmi2Status::OK);
        init(c);
        assert_eq!(api::do_step::<Toy>(c, 0.0, 0.1, 0), fmi2Status::Error);
        assert!(log.contains("toy model fails on purpose"), "{}", log.dump());
        let mut t = -1.0;
        assert_eq!(
            api::get_real_status::<Toy>(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t),
            fmi2Status::Error
        );
        let mut y = 0.0;
        assert_eq!(
            api::get_real::<Toy>(c, &1, 1, &mut y),
            fmi2Status::OK,
            "values readable in error"
        );
        assert_eq!(api::reset::<Toy>(c), fmi2Status::OK);
        api::free_instance::<Toy>(c);
    }
}

#[test]
fn strings_booleans_tunables_and_feedthrough() {
    let log = LogCapture::default();
    let c = instantiate(&log);
    unsafe {
        assert_eq!(api::set_boolean::<Toy>(c, &3, 1, &0), fmi2Status::OK);
        let s = c"renamed".as_ptr();
        assert_eq!(api::set_string::<Toy>(c, &4, 1, &s), fmi2Status::OK);
        init(c);
        let mut b = 1;
        assert_eq!(api::get_boolean::<Toy>(c, &3, 1, &mut b), fmi2Status::OK);
        assert_eq!(b, 0);
        let mut p: fmi2String = null();
        assert_eq!(api::get_string::<Toy>(c, &4, 1, &mut p), fmi2Status::OK);
        assert_eq!(CStr::from_ptr(p).to_str().unwrap(), "renamed");
        // Direct feedthrough: the output follows the input just set.
        assert_eq!(api::set_real::<Toy>(c, &0, 1, &3.0), fmi2Status::OK);
        let mut y = 0.0;
        assert_eq!(api::get_real::<Toy>(c, &1, 1, &mut y), fmi2Status::OK);
        assert_eq!(y, 6.0);
        // A tunable parameter may change between steps, a fixed one not.
        assert_eq!(api::set_real::<Toy>(c, &2, 1, &3.0), fmi2Status::OK);
        assert_eq!(api::get_real::<Toy>(c, &1, 1, &mut y), fmi2Status::OK);
        assert_eq!(y, 9.0);
        assert_eq!(api::set_boolean::<Toy>(c, &3, 1, &1), fmi2Status::Error);
        // Messages with % reach the logger intact (escaped as %%).
        assert_eq!(api::do_step::<Toy>(c, 0.0, 0.1, 0), fmi2Status::OK);
        assert!(
            log.contains("a warning with 50% of a format %d"),
            "{}",
            log.dump()
        );
        api::free_instance::<Toy>(c);
    }
}

#[test]
fn fmu_state_pointer_of_another_kind_is_refused() {
    let log = LogCapture::default();
    let (a, b) = (instantiate(&log), instantiate(&log));
    let mut state: fmi2FMUstate = null_mut();
    let mut junk = [0u64; 8];
    unsafe {
        assert_eq!(api::get_fmu_state::<Toy>(a, &mut state), fmi2Status::OK);
        // Getting into an existing state overwrites it in place.
        let before = state;
        assert_eq!(api::get_fmu_state::<Toy>(a, &mut state), fmi2Status::OK);
        assert_eq!(before, state);
        // Another instance's state, and memory that is no state at all, are
        // refused without being read.
        assert_eq!(api::set_fmu_state::<Toy>(b, state), fmi2Status::Error);
        let stray: fmi2FMUstate = junk.as_mut_ptr().cast();
        assert_eq!(api::set_fmu_state::<Toy>(a, stray), fmi2Status::Error);
        assert!(
            log.contains("not a live state of this instance"),
            "{}",
            log.dump()
        );
        assert_eq!(api::free_fmu_state::<Toy>(a, &mut state), fmi2Status::OK);
        assert!(state.is_null());
        api::free_instance::<Toy>(a);
        api::free_instance::<Toy>(b);
    }
}

/// Regression: FMU states that the importer did
/// not free before fmi2FreeInstance leaked (valgrind: definitely lost).
#[test]
fn fmu_states_still_outstanding_are_freed_with_the_instance() {
    let log = LogCapture::default();
    let c = instantiate(&log);
    let before = drops();
    unsafe {
        for _ in 0..3 {
            let mut s: fmi2FMUstate = null_mut();
            assert_eq!(api::get_fmu_state::<Toy>(c, &mut s), fmi2Status::OK);
        }
        let mut bytes = Vec::new();
        let mut s: fmi2FMUstate = null_mut();
        assert_eq!(api::get_fmu_state::<Toy>(c, &mut s), fmi2Status::OK);
        let mut n = 0;
        assert_eq!(
            api::serialized_fmu_state_size::<Toy>(c, s, &mut n),
            fmi2Status::OK
        );
        bytes.resize(n, 0);
        assert_eq!(
            api::serialize_fmu_state::<Toy>(c, s, bytes.as_mut_ptr(), n),
            fmi2Status::OK
        );
        let mut restored: fmi2FMUstate = null_mut();
        assert_eq!(
            api::deserialize_fmu_state::<Toy>(c, bytes.as_ptr(), n, &mut restored),
            fmi2Status::OK
        );
        assert_eq!(drops(), before, "nothing dropped yet");
        api::free_instance::<Toy>(c);
    }
    // The instance's model and its five states.
    assert_eq!(drops() - before, 6);
}

/// Regression: a logger that called
/// fmi2FreeInstance freed the instance while the call that was logging still
/// used it (valgrind: invalid write after free). The free is now deferred
/// until the running call returns.
#[test]
fn reentrant_free_from_the_logger_is_deferred_until_the_call_returns() {
    let log = LogCapture::default();
    let c = instantiate(&log);
    unsafe { init(c) };
    let before = drops();
    let handle = c as usize;
    log.on_next_message(Box::new(move |_| unsafe {
        api::free_instance::<Toy>(handle as fmi2Component)
    }));
    // The toy model logs a warning in every step: the hook frees from there.
    let status = unsafe { api::do_step::<Toy>(c, 0.0, 0.1, 0) };
    assert_eq!(status, fmi2Status::OK, "the step itself completes");
    assert!(
        log.contains("fmi2FreeInstance: called while fmi2DoStep of this instance is running"),
        "{}",
        log.dump()
    );
    assert_eq!(drops() - before, 1, "freed when fmi2DoStep returned");
}

/// Regression: fmi2Reset from inside the logger
/// was silently undone by the call that was logging. Re-entrant calls are
/// now refused with fmi2Error and a log line, and the outer call is intact.
#[test]
fn reentrant_calls_from_the_logger_are_refused() {
    let log = LogCapture::default();
    let c = instantiate(&log);
    unsafe { init(c) };
    let handle = c as usize;
    let seen = std::sync::Arc::new(std::sync::Mutex::new(None));
    let s2 = seen.clone();
    log.on_next_message(Box::new(move |_| {
        let c = handle as fmi2Component;
        let mut y = 0.0;
        let r = unsafe { (api::reset::<Toy>(c), api::get_real::<Toy>(c, &1, 1, &mut y)) };
        *s2.lock().unwrap() = Some(r);
    }));
    unsafe {
        assert_eq!(api::do_step::<Toy>(c, 0.0, 0.1, 0), fmi2Status::OK);
        assert_eq!(
            *seen.lock().unwrap(),
            Some((fmi2Status::Error, fmi2Status::Error))
        );
        assert!(
            log.contains("fmi2Reset: refused: fmi2DoStep of this instance has not returned yet"),
            "{}",
            log.dump()
        );
        // Not reset: the step happened and time moved on.
        let mut t = 0.0;
        assert_eq!(
            api::get_real_status::<Toy>(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t),
            fmi2Status::OK
        );
        assert_eq!(t, 0.1);
        // And the instance answers again once the call has returned.
        assert_eq!(api::do_step::<Toy>(c, 0.1, 0.1, 0), fmi2Status::OK);
        api::free_instance::<Toy>(c);
    }
}

#[test]
fn description_and_documentation_come_from_the_table() {
    let xml = fmi_export::fmi2::xml::model_description_xml(Toy::table());
    let md = fmi_export::model_description::from_xml(&xml).unwrap();
    assert_eq!(md.guid, Toy::table().guid());
    assert_eq!(md.variables().len(), 6);
    let y = &md.model_structure.outputs()[0];
    assert_eq!(y.index, 2);
    assert_eq!(y.dependencies.as_ref().unwrap().0, vec![1]);
    assert_eq!(
        md.variable("label")
            .unwrap()
            .string
            .as_ref()
            .unwrap()
            .start
            .as_deref(),
        Some("hello %s 100%")
    );
    let html = fmi_export::describe::documentation_html(Toy::table());
    for v in &Toy::table().vars {
        assert!(html.contains(&format!("<code>{}</code>", v.name)));
    }
}

/// A call from a second thread while the first thread's call is still
/// inside the instance (here: paused in the logger) is refused with
/// fmi2Error and a log line, never run concurrently on the same instance.
/// (Until now only re-entry from the logger on the same thread was tested.)
#[test]
fn a_second_thread_calling_a_busy_instance_is_refused() {
    let log = LogCapture::default();
    let c = instantiate(&log);
    unsafe { init(c) };
    let handle = c as usize;
    let seen = std::sync::Arc::new(std::sync::Mutex::new(None));
    let s2 = seen.clone();
    log.on_next_message(Box::new(move |_| {
        // The first thread waits here, inside fmi2DoStep, until the second
        // thread's call has returned.
        let r = std::thread::spawn(move || {
            let c = handle as fmi2Component;
            let mut y = 0.0;
            unsafe { api::get_real::<Toy>(c, &1, 1, &mut y) }
        })
        .join()
        .unwrap();
        *s2.lock().unwrap() = Some(r);
    }));
    unsafe {
        assert_eq!(api::do_step::<Toy>(c, 0.0, 0.1, 0), fmi2Status::OK);
        assert_eq!(*seen.lock().unwrap(), Some(fmi2Status::Error));
        assert!(
            log.contains("fmi2GetReal: refused: fmi2DoStep of this instance has not returned yet"),
            "{}",
            log.dump()
        );
        let mut y = 0.0;
        assert_eq!(api::get_real::<Toy>(c, &1, 1, &mut y), fmi2Status::OK);
        api::free_instance::<Toy>(c);
    }
}
