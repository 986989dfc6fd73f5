//! One FMU instance loaded from its shared library, FMI 2.0 or 3.0, behind
//! one set of typed calls (the facade): every symbol resolved up front, a
//! logger that captures and prints messages, and failures that name the
//! instance, the call and the time. The versions' own code is in
//! `fmi2` and [`super::fmi3`], what they share in
//! `common`.
//!
//! Over 1000 lines with its unit tests: one cohesive thing, the facade, one
//! method per FMI call the master makes; splitting it would split pairs of
//! calls (get/set, enter/exit) that must be read together. (What FMI 3.0
//! values need beyond a plain call is in `fmi3_values`.)

use std::ffi::{c_int, CStr, CString};
use std::path::PathBuf;

use super::archive::FmuArchive;
use super::fmi2::Api2;
use crate::error::{error, fail, Result};
use fmi_ctypes::*;
use model_description::{Element3, ModelDescription, Type3};
use std::collections::HashMap;

use super::fmi3_values::Val;

use super::common::succeeded;
pub use super::common::{
    platform_folder, platform_folder3, resource_uri, CallError, Discarded, Interface, LogSink,
    Vector, Verbosity, DISCARD, MAX_LOG_TEXT, MAX_ME_SIZE,
};

/// The C functions of the instance's FMI version. The FMI 2.0 table stays
/// inline: it is on every call of the Co-Simulation step loop.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Api {
    V2(Api2),
    V3(Box<super::fmi3::Api3>),
}

/// A live FMU instance, FMI 2.0 or 3.0, Co-Simulation or Model Exchange:
/// one set of typed calls whatever the version (the FMI 3.0 functions in
/// [`super::fmi3`]). Dropping it frees the instance (and terminates it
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
    /// FMI 3.0 structural parameters set in Configuration Mode (value
    /// reference, value): the sizes of arrays that depend on them.
    structural: Vec<(u32, u64)>,
    /// FMI 3.0: what the view leaves out of this instance's variables.
    pub excluded: Vec<model_description::Excluded>,
    /// FMI 3.0: the view's value references that are not passed to the FMU
    /// as they are (other types, array elements; `fmi3_values`).
    elements: HashMap<u32, Element3>,
    /// Scratch: FMI 2.0 Integers, values of translated calls.
    ints: Vec<i32>,
    /// Scratch: the derivative orders of a derivative call (all 1).
    orders: Vec<i32>,
    /// The state [`Slave::save_state`] took last (NULL: none), overwritten
    /// by the next save and freed with the instance.
    saved: *mut std::ffi::c_void,
    vals: Vec<Val>,
}

/// The view's value references of `md` that `fmi3_values` translates.
fn translated_elements(md: &ModelDescription) -> HashMap<u32, Element3> {
    md.variables()
        .iter()
        .filter_map(|v| {
            let e = v.fmi3.as_ref()?;
            (!e.is_direct()).then(|| (v.value_reference, e.clone()))
        })
        .collect()
}

// SAFETY: what keeps `Slave` from being `Send` is the instance handle, a
// raw pointer the FMU gave. A `Slave` is called only through `&mut self`,
// so by one thread at a time, and the FMU's logger writes to the instance's
// own `LogSink` (a mutex) on the calling thread. Neither FMI 2.0 nor 3.0
// ties an instance to the thread that instantiated it; the importer must
// not call one instance from two threads at once, which `&mut` rules out.
// An FMU that says it can be instantiated only once per process is never
// called from another thread than the master's (the Jacobi steps keep it
// there). libcosim steps its slaves on worker threads in the same way.
unsafe impl Send for Slave {}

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
            let (a, c) = super::fmi3::instantiate(
                &lib, &lib_path, &archive, name, verbosity, interface, &sink,
            )?;
            (Api::V3(Box::new(a)), c)
        } else {
            let (a, c) = super::fmi2::instantiate(
                &lib, &lib_path, &archive, name, verbosity, interface, &sink,
            )?;
            (Api::V2(a), c)
        };
        Ok(Slave {
            name: name.to_string(),
            elements: translated_elements(&archive.description),
            excluded: archive.excluded.clone(),
            ints: Vec::new(),
            orders: Vec::new(),
            saved: std::ptr::null_mut(),
            vals: Vec::new(),
            description: archive.description.clone(),
            interface,
            api,
            c,
            sink,
            initialized: false,
            fatal: false,
            _lib: lib,
            archive,
            structural: Vec::new(),
        })
    }

    /// The function of the instance's version that reads a Model Exchange
    /// vector (for messages about what it returned).
    pub fn vector_call(&self, which: Vector) -> &'static str {
        match self.api {
            Api::V2(_) => super::fmi2::vector_name(which),
            Api::V3(_) => super::fmi3::vector_name(which),
        }
    }

    /// How the instance said that it has finished (for the run's ending).
    pub fn terminated_how(&self) -> &'static str {
        match self.api {
            Api::V2(_) => "fmi2DoStep returned fmi2Discard with fmi2Terminated = true",
            Api::V3(_) => "fmi3DoStep returned terminateSimulation = true",
        }
    }

    /// Set FMI 3.0 structural parameters (UInt64) in Configuration Mode,
    /// before the initialization (FMI 3.0 §2.3.2); arrays that depend on
    /// them take their shape from these values.
    pub fn configure(&mut self, vr: &[u32], values: &[u64]) -> Result<(), CallError> {
        let c = self.c;
        let (call, s) = match &mut self.api {
            Api::V2(_) => {
                return Err(CallError::refused(
                    "fmi3EnterConfigurationMode",
                    f64::NAN,
                    "refused by the master: an FMI 2.0 FMU has no structural parameters",
                ))
            }
            Api::V3(a) => {
                // Every UInt64 structural parameter, read back after the
                // set: array sizes use the FMU's values (n_sigma follows
                // n_hidden in our controller unless set).
                let all: Vec<u32> = self
                    .archive
                    .fmi3
                    .iter()
                    .flat_map(|md| md.variables())
                    .filter(|v| {
                        v.attributes().causality
                            == Some(model_description::Causality::StructuralParameter)
                            && matches!(v, model_description::fmi3::Variable3::UInt64(_))
                    })
                    .map(|v| v.attributes().value_reference)
                    .collect();
                let mut read = vec![0u64; all.len()];
                let r = a.configure(c, vr, values, &all, &mut read);
                self.structural = all.into_iter().zip(read).collect();
                r
            }
        };
        self.check(call, s, f64::NAN)?;
        self.reshape();
        Ok(())
    }

    /// The view of an FMI 3.0 instance with its structural parameters'
    /// values: arrays that depend on them take their shape (the view the
    /// archive holds has the start values).
    fn reshape(&mut self) {
        let Some(md3) = self.archive.fmi3.as_ref() else {
            return;
        };
        let view = md3.scalar_view_with(&self.structural);
        let mut md = view.description;
        // The declared types were checked when the archive was opened.
        let _ = md.apply_declared_types();
        self.elements = translated_elements(&md);
        self.description = md;
        self.excluded = view.excluded;
    }

    /// Whether a batch has values the view translates (FMI 3.0 only).
    fn translated(&self, vr: &[u32]) -> bool {
        !self.elements.is_empty() && vr.iter().any(|v| self.elements.contains_key(v))
    }

    /// Read a translated batch into `self.vals` (`direct`: the FMI 3.0
    /// type of the batch's untranslated value references).
    fn get_translated(&mut self, vr: &[u32], direct: Type3, t: f64) -> Result<(), CallError> {
        self.vals.clear();
        self.vals.extend((0..vr.len()).map(|_| Val::I(0)));
        let c = self.c;
        let Api::V3(a) = &mut self.api else {
            unreachable!("only FMI 3.0 views translate")
        };
        match a.get_values(c, &self.elements, vr, direct, &mut self.vals) {
            Ok(()) => Ok(()),
            Err((call, s)) => self.check(call, s, t),
        }
    }

    /// Write a translated batch from `self.vals`.
    fn set_translated(&mut self, vr: &[u32], direct: Type3, t: f64) -> Result<(), CallError> {
        let c = self.c;
        let Api::V3(a) = &mut self.api else {
            unreachable!("only FMI 3.0 views translate")
        };
        match a.set_values(c, &self.elements, vr, direct, &self.vals) {
            Ok(()) => Ok(()),
            Err((call, s)) => self.check(call, s, t),
        }
    }

    /// How the instance said that it could not complete a step without
    /// finishing: its discard status and the flag it left false.
    pub fn discarded_how(&self) -> (&'static str, &'static str) {
        match self.api {
            Api::V2(_) => ("fmi2Discard", "fmi2Terminated"),
            Api::V3(_) => ("fmi3Discard", "terminateSimulation"),
        }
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
            s if succeeded(s) => Ok(()),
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
            v2 => |a| a.set_debug_logging(c, on),
            v3 => |a| a.set_debug_logging(c, on),
        )
    }

    /// FMI 2.0: fmi2SetupExperiment. FMI 3.0 passes these to
    /// fmi3EnterInitializationMode: they are kept until then.
    pub fn setup_experiment(&mut self, start: f64, stop: Option<f64>) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, start,
            v2 => |a| a.setup_experiment(c, start, stop),
            v3 => |a| a.setup_experiment(start, stop),
        )
    }

    pub fn enter_initialization_mode(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.enter_initialization_mode(c),
            v3 => |a| a.enter_initialization_mode(c),
        )
    }

    pub fn exit_initialization_mode(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.exit_initialization_mode(c),
            v3 => |a| a.exit_initialization_mode(c),
        )?;
        self.initialized = true;
        Ok(())
    }

    /// The name of a call in the instance's version, for the master's own
    /// refusals (the FMU's statuses come back with the name of the function
    /// that returned them).
    pub(crate) fn call_name(&self, fmi2: &'static str, fmi3: &'static str) -> &'static str {
        match self.api {
            Api::V2(_) => fmi2,
            Api::V3(_) => fmi3,
        }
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
        Self::same_length(
            self.call_name("fmi2GetReal", "fmi3GetFloat64"),
            vr.len(),
            out.len(),
            t,
        )?;
        if self.translated(vr) {
            self.get_translated(vr, Type3::Float64, t)?;
            for (o, v) in out.iter_mut().zip(&self.vals) {
                *o = if let Val::F(x) = v { *x } else { f64::NAN };
            }
            return Ok(());
        }
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.get_real(c, vr, out),
            v3 => |a| a.get_float64(c, vr, out),
        )
    }

    /// Integers in 64 bits (FMI 2.0's are 32; FMI 3.0 has Int8 … UInt64).
    pub fn get_integer(&mut self, vr: &[u32], out: &mut [i64], t: f64) -> Result<(), CallError> {
        Self::same_length(
            self.call_name("fmi2GetInteger", "fmi3GetInt32"),
            vr.len(),
            out.len(),
            t,
        )?;
        if self.translated(vr) {
            self.get_translated(vr, Type3::Int32, t)?;
            for (o, v) in out.iter_mut().zip(&self.vals) {
                *o = if let Val::I(x) = v { *x } else { 0 };
            }
            return Ok(());
        }
        let c = self.c;
        let mut ints = std::mem::take(&mut self.ints);
        ints.clear();
        ints.resize(vr.len(), 0);
        let r = versioned!(self, t,
            v2 => |a| a.get_integer(c, vr, &mut ints),
            v3 => |a| a.get_int32(c, vr, &mut ints),
        );
        for (o, &i) in out.iter_mut().zip(&ints) {
            *o = i64::from(i);
        }
        self.ints = ints;
        r
    }

    /// Enumerations: Integer in FMI 2.0, Int64 in FMI 3.0 (values outside
    /// 32 bits are refused).
    pub fn get_enumeration(
        &mut self,
        vr: &[u32],
        out: &mut [i32],
        t: f64,
    ) -> Result<(), CallError> {
        Self::same_length(
            self.call_name("fmi2GetInteger", "fmi3GetInt64"),
            vr.len(),
            out.len(),
            t,
        )?;
        if self.translated(vr) {
            self.get_translated(vr, Type3::Enumeration, t)?;
            for (o, v) in out.iter_mut().zip(&self.vals) {
                match v {
                    Val::I(x) => match i32::try_from(*x) {
                        Ok(x) => *o = x,
                        Err(_) => {
                            return Err(CallError::refused(
                                "fmi3GetInt64",
                                t,
                                "returned an Enumeration value outside 32 bits",
                            ))
                        }
                    },
                    _ => *o = 0,
                }
            }
            return Ok(());
        }
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.get_integer(c, vr, out),
            v3 => |a| a.get_int64_as_i32(c, vr, out),
        )
    }

    pub fn get_boolean(&mut self, vr: &[u32], out: &mut [i32], t: f64) -> Result<(), CallError> {
        Self::same_length(
            self.call_name("fmi2GetBoolean", "fmi3GetBoolean"),
            vr.len(),
            out.len(),
            t,
        )?;
        if self.translated(vr) {
            self.get_translated(vr, Type3::Boolean, t)?;
            for (o, v) in out.iter_mut().zip(&self.vals) {
                *o = i32::from(matches!(v, Val::B(true)));
            }
            return Ok(());
        }
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.get_boolean(c, vr, out),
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
        Self::same_length(
            self.call_name("fmi2GetString", "fmi3GetString"),
            vr.len(),
            ptrs.len(),
            t,
        )?;
        Self::same_length(
            self.call_name("fmi2GetString", "fmi3GetString"),
            vr.len(),
            out.len(),
            t,
        )?;
        if self.translated(vr) {
            self.get_translated(vr, Type3::String, t)?;
            for (o, v) in out.iter_mut().zip(&self.vals) {
                o.clear();
                if let Val::T(text) = v {
                    o.extend_from_slice(text);
                }
                o.push(0);
            }
            return Ok(());
        }
        ptrs.fill(std::ptr::null());
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.get_string(c, vr, ptrs),
            v3 => |a| a.get_string(c, vr, ptrs),
        )?;
        for (p, o) in ptrs.iter().zip(out.iter_mut()) {
            o.clear();
            if p.is_null() {
                return Err(CallError::refused(
                    self.call_name("fmi2GetString", "fmi3GetString"),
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
        Self::same_length(
            self.call_name("fmi2SetReal", "fmi3SetFloat64"),
            vr.len(),
            v.len(),
            t,
        )?;
        if self.translated(vr) {
            self.vals.clear();
            self.vals.extend(v.iter().map(|&x| Val::F(x)));
            return self.set_translated(vr, Type3::Float64, t);
        }
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.set_real(c, vr, v),
            v3 => |a| a.set_float64(c, vr, v),
        )
    }

    /// Integers in 64 bits; a value outside the variable's type is refused.
    pub fn set_integer(&mut self, vr: &[u32], v: &[i64], t: f64) -> Result<(), CallError> {
        Self::same_length(
            self.call_name("fmi2SetInteger", "fmi3SetInt32"),
            vr.len(),
            v.len(),
            t,
        )?;
        if self.translated(vr) {
            self.vals.clear();
            self.vals.extend(v.iter().map(|&x| Val::I(x)));
            return self.set_translated(vr, Type3::Int32, t);
        }
        let mut ints = std::mem::take(&mut self.ints);
        ints.clear();
        for &x in v {
            match i32::try_from(x) {
                Ok(x) => ints.push(x),
                Err(_) => {
                    self.ints = ints;
                    return Err(CallError::refused(
                        self.call_name("fmi2SetInteger", "fmi3SetInt32"),
                        t,
                        "refused by the master: a value outside 32 bits for a 32-bit Integer",
                    ));
                }
            }
        }
        let c = self.c;
        let r = versioned!(self, t,
            v2 => |a| a.set_integer(c, vr, &ints),
            v3 => |a| a.set_int32(c, vr, &ints),
        );
        self.ints = ints;
        r
    }

    /// Enumerations: Integer in FMI 2.0, Int64 in FMI 3.0.
    pub fn set_enumeration(&mut self, vr: &[u32], v: &[i32], t: f64) -> Result<(), CallError> {
        Self::same_length(
            self.call_name("fmi2SetInteger", "fmi3SetInt64"),
            vr.len(),
            v.len(),
            t,
        )?;
        if self.translated(vr) {
            self.vals.clear();
            self.vals.extend(v.iter().map(|&x| Val::I(x.into())));
            return self.set_translated(vr, Type3::Enumeration, t);
        }
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.set_integer(c, vr, v),
            v3 => |a| a.set_int64_from_i32(c, vr, v),
        )
    }

    pub fn set_boolean(&mut self, vr: &[u32], v: &[i32], t: f64) -> Result<(), CallError> {
        Self::same_length(
            self.call_name("fmi2SetBoolean", "fmi3SetBoolean"),
            vr.len(),
            v.len(),
            t,
        )?;
        if self.translated(vr) {
            self.vals.clear();
            self.vals.extend(v.iter().map(|&x| Val::B(x != 0)));
            return self.set_translated(vr, Type3::Boolean, t);
        }
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.set_boolean(c, vr, v),
            v3 => |a| a.set_boolean(c, vr, v),
        )
    }

    pub fn set_string(&mut self, vr: u32, v: &str, t: f64) -> Result<(), CallError> {
        if self.translated(&[vr]) {
            self.vals.clear();
            self.vals.push(Val::T(v.as_bytes().to_vec()));
            return self.set_translated(&[vr], Type3::String, t);
        }
        let text = CString::new(v).map_err(|_| {
            CallError::refused(
                self.call_name("fmi2SetString", "fmi3SetString"),
                t,
                "the text contains a NUL character",
            )
        })?;
        let p = text.as_ptr();
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.set_string(c, std::slice::from_ref(&vr), std::slice::from_ref(&p)),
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
        Self::same_length(
            self.call_name("fmi2SetString", "fmi3SetString"),
            vr.len(),
            values.len(),
            t,
        )?;
        Self::same_length(
            self.call_name("fmi2SetString", "fmi3SetString"),
            vr.len(),
            ptrs.len(),
            t,
        )?;
        if self.translated(vr) {
            self.vals.clear();
            self.vals.extend(
                values
                    .iter()
                    .map(|v| Val::T(v.strip_suffix(&[0]).unwrap_or(v).to_vec())),
            );
            return self.set_translated(vr, Type3::String, t);
        }
        for (p, v) in ptrs.iter_mut().zip(values) {
            if v.last() != Some(&0) || v[..v.len() - 1].contains(&0) {
                return Err(CallError::refused(
                    self.call_name("fmi2SetString", "fmi3SetString"),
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
            v2 => |a| a.set_string(c, vr, ptrs),
            v3 => |a| a.set_string(c, vr, ptrs),
        )
    }

    /// After a step returned fmi2Discard: ask the FMU whether it has
    /// terminated (FMI 2.0 §4.2.3) and at what time it stopped. (FMI 3.0:
    /// what fmi3DoStep said.)
    pub fn discarded(&mut self) -> Discarded {
        let c = self.c;
        match &mut self.api {
            Api::V2(a) => a.discarded(c),
            Api::V3(a) => a.discarded(),
        }
    }

    /// Whether the view's value reference `vr` reaches the FMU as it is
    /// (not an FMI 3.0 array element or another type the view translates).
    pub fn is_direct(&self, vr: u32) -> bool {
        !self.elements.contains_key(&vr)
    }

    /// Size the derivative calls' scratch for batches of up to `n`
    /// variables before a run, so that the step loop allocates nothing.
    pub fn prepare_derivative_calls(&mut self, n: usize) {
        self.first_orders(n);
    }

    /// The orders array of a first-derivative call on `n` variables.
    fn first_orders(&mut self, n: usize) -> &[i32] {
        if self.orders.len() < n {
            self.orders.resize(n, 1);
        }
        &self.orders[..n]
    }

    /// First time derivatives of Real inputs for the next step
    /// (`fmi2SetRealInputDerivatives`; the FMU says `canInterpolateInputs`).
    /// FMI 3.0 has no such call.
    pub fn set_input_derivatives(
        &mut self,
        vr: &[u32],
        v: &[f64],
        t: f64,
    ) -> Result<(), CallError> {
        const CALL: &str = "fmi2SetRealInputDerivatives";
        Self::same_length(CALL, vr.len(), v.len(), t)?;
        let c = self.c;
        self.first_orders(vr.len());
        let called = match &self.api {
            Api::V2(a) => a.set_input_derivatives(c, vr, &self.orders[..vr.len()], v),
            Api::V3(_) => {
                return Err(CallError::refused(
                    CALL,
                    t,
                    "refused by the master: FMI 3.0 has no input derivatives",
                ))
            }
        };
        let Some((call, s)) = called else {
            return Err(CallError::refused(
                CALL,
                t,
                "refused by the master: the FMU's library does not export it",
            ));
        };
        self.check(call, s, t)
    }

    /// First time derivatives of Real outputs at the current time
    /// (`fmi2GetRealOutputDerivatives`, `fmi3GetOutputDerivatives`; the
    /// FMU says `maxOutputDerivativeOrder` ≥ 1).
    pub fn get_output_derivatives(
        &mut self,
        vr: &[u32],
        out: &mut [f64],
        t: f64,
    ) -> Result<(), CallError> {
        let name = self.call_name("fmi2GetRealOutputDerivatives", "fmi3GetOutputDerivatives");
        Self::same_length(name, vr.len(), out.len(), t)?;
        let c = self.c;
        self.first_orders(vr.len());
        let orders = &self.orders[..vr.len()];
        let called = match &mut self.api {
            Api::V2(a) => a.get_output_derivatives(c, vr, orders, out),
            Api::V3(a) => a.get_output_derivatives(c, vr, orders, out),
        };
        let Some((call, s)) = called else {
            return Err(CallError::refused(
                name,
                t,
                "refused by the master: the FMU's library does not export it",
            ));
        };
        self.check(call, s, t)
    }

    /// Whether the instance's interface declares directional derivatives
    /// (`providesDirectionalDerivative(s)`) and its library exports the
    /// call: the loop solver then builds its Jacobian from them.
    pub fn provides_directional_derivatives(&self) -> bool {
        let declared = match self.interface {
            Interface::CoSimulation => self
                .description
                .co_simulation
                .as_ref()
                .is_some_and(|c| c.provides_directional_derivative),
            Interface::ModelExchange => self
                .description
                .model_exchange
                .as_ref()
                .is_some_and(|m| m.provides_directional_derivative),
        };
        declared
            && match &self.api {
                Api::V2(a) => a.f.get_directional_derivative.is_some(),
                Api::V3(a) => a.f.get_directional_derivative.is_some(),
            }
    }

    /// The value references of the continuous states and of their
    /// derivatives, in the order of the state vector (the ModelStructure's
    /// Derivatives), where each is a scalar the directional-derivative call
    /// takes; `None` where one is missing or an FMI 3.0 array element.
    pub fn state_value_references(&self) -> Option<(Vec<u32>, Vec<u32>)> {
        let md = &self.description;
        let (mut states, mut ders) = (Vec::new(), Vec::new());
        for u in md.model_structure.derivatives() {
            let der = md.variable_by_index(u.index)?;
            let state = md.variable_by_index(der.real.as_ref()?.derivative?)?;
            states.push(state.value_reference);
            ders.push(der.value_reference);
        }
        (!self.translated(&states) && !self.translated(&ders)).then_some((states, ders))
    }

    /// ∂unknowns/∂knowns · seed at the instance's current inputs and states
    /// (`fmi2GetDirectionalDerivative`, `fmi3GetDirectionalDerivative`):
    /// Real scalars only (an FMI 3.0 array element or a translated type is
    /// refused).
    pub fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
        t: f64,
    ) -> Result<(), CallError> {
        let name = self.call_name(
            "fmi2GetDirectionalDerivative",
            "fmi3GetDirectionalDerivative",
        );
        Self::same_length(name, knowns.len(), seed.len(), t)?;
        Self::same_length(name, unknowns.len(), out.len(), t)?;
        if self.translated(unknowns) || self.translated(knowns) {
            return Err(CallError::refused(
                name,
                t,
                "refused by the master: only scalar Float64 variables have directional derivatives here",
            ));
        }
        let c = self.c;
        let called = match &self.api {
            Api::V2(a) => a.directional_derivative(c, unknowns, knowns, seed, out),
            Api::V3(a) => a.directional_derivative(c, unknowns, knowns, seed, out),
        };
        let Some((call, s)) = called else {
            return Err(CallError::refused(
                name,
                t,
                "refused by the master: the FMU's library does not export it",
            ));
        };
        self.check(call, s, t)
    }

    /// Save the instance's state (fmi2GetFMUstate / fmi3GetFMUState into
    /// the one state it keeps): what [`Slave::restore_state`] goes back to.
    pub fn save_state(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        let mut state = self.saved;
        let called = match &self.api {
            Api::V2(a) => a.get_state(c, &mut state),
            Api::V3(a) => a.get_state(c, &mut state),
        };
        let Some((call, s)) = called else {
            return Err(CallError::refused(
                self.call_name("fmi2GetFMUstate", "fmi3GetFMUState"),
                t,
                "refused by the master: the FMU's library does not export it",
            ));
        };
        self.check(call, s, t)?;
        self.saved = state;
        Ok(())
    }

    /// Back to the state [`Slave::save_state`] saved last.
    pub fn restore_state(&mut self, t: f64) -> Result<(), CallError> {
        let name = self.call_name("fmi2SetFMUstate", "fmi3SetFMUState");
        if self.saved.is_null() {
            return Err(CallError::refused(
                name,
                t,
                "refused by the master: no state saved",
            ));
        }
        let (c, state) = (self.c, self.saved);
        let called = match &self.api {
            Api::V2(a) => a.set_state(c, state),
            Api::V3(a) => a.set_state(c, state),
        };
        let Some((call, s)) = called else {
            return Err(CallError::refused(
                name,
                t,
                "refused by the master: the FMU's library does not export it",
            ));
        };
        self.check(call, s, t)
    }

    /// One step. A fmi2Discard comes back as an error with status
    /// [`DISCARD`]; ask [`Slave::discarded`] what it means. (FMI 3.0: a
    /// step after which the FMU asks to terminate comes back the same way.)
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        let c = self.c;
        let (call, s) = match &mut self.api {
            Api::V2(a) => a.do_step(c, t, h).ok_or(CallError::refused(
                "fmi2DoStep",
                t,
                "refused by the master: a Model Exchange instance has no fmi2DoStep",
            ))?,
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
            v2 => |a| a.set_time(c, t),
            v3 => |a| a.set_time(c, t),
        )
    }

    pub fn set_continuous_states(&mut self, x: &[f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.set_continuous_states(c, x),
            v3 => |a| a.set_continuous_states(c, x),
        )
    }

    pub fn get_continuous_states(&mut self, x: &mut [f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.get_vector(c, Vector::States, x),
            v3 => |a| a.get_vector(c, Vector::States, x),
        )
    }

    pub fn get_derivatives(&mut self, dx: &mut [f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.get_vector(c, Vector::Derivatives, dx),
            v3 => |a| a.get_vector(c, Vector::Derivatives, dx),
        )
    }

    pub fn get_event_indicators(&mut self, z: &mut [f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.get_vector(c, Vector::Indicators, z),
            v3 => |a| a.get_vector(c, Vector::Indicators, z),
        )
    }

    pub fn get_nominals(&mut self, x: &mut [f64], t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.get_vector(c, Vector::Nominals, x),
            v3 => |a| a.get_vector(c, Vector::Nominals, x),
        )
    }

    pub fn enter_event_mode(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.enter_event_mode(c),
            v3 => |a| a.enter_event_mode(c),
        )
    }

    /// fmi2NewDiscreteStates (FMI 3.0: fmi3UpdateDiscreteStates, its
    /// results in the same struct).
    pub fn new_discrete_states(&mut self, t: f64) -> Result<fmi2EventInfo, CallError> {
        let c = self.c;
        let mut info = fmi2EventInfo::default();
        let (call, s) = match &mut self.api {
            Api::V2(a) => a
                .new_discrete_states(c, &mut info)
                .ok_or(CallError::refused(
                    "fmi2NewDiscreteStates",
                    t,
                    "refused by the master: not a Model Exchange instance",
                ))?,
            Api::V3(a) => a.update_discrete_states(c, &mut info),
        };
        self.check(call, s, t)?;
        Ok(info)
    }

    pub fn enter_continuous_time_mode(&mut self, t: f64) -> Result<(), CallError> {
        let c = self.c;
        versioned!(self, t,
            v2 => |a| a.enter_continuous_time_mode(c),
            v3 => |a| a.enter_continuous_time_mode(c),
        )
    }

    /// `fmi2CompletedIntegratorStep`: (enter event mode, terminate).
    pub fn completed_integrator_step(&mut self, t: f64) -> Result<(bool, bool), CallError> {
        let c = self.c;
        let (mut event, mut terminate) = (false, false);
        versioned!(self, t,
            v2 => |a| a.completed_integrator_step(c, &mut event, &mut terminate),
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
            .and_then(|md| md.declared_state_sizes_with(&self.structural));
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
                v2 => |a| a.terminate(c),
                v3 => |a| a.terminate(c),
            );
        }
        Ok(())
    }
}

impl Drop for Slave {
    fn drop(&mut self) {
        let _ = self.terminate();
        // After fmi2Fatal no call is allowed, not even fmi2FreeInstance
        // (FMI 2.0 §2.1.3); the instance is leaked deliberately.
        if !self.fatal {
            if !self.saved.is_null() {
                let (c, mut state) = (self.c, self.saved);
                let _ = match &self.api {
                    Api::V2(a) => a.free_state(c, &mut state),
                    Api::V3(a) => a.free_state(c, &mut state),
                };
            }
            match &self.api {
                // SAFETY: the live instance, not used again.
                Api::V2(a) => unsafe { a.free_instance(self.c) },
                Api::V3(a) => a.free_instance(self.c),
            }
        }
    }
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
