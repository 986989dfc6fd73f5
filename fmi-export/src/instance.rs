//! One FMU instance: the model, its time, its place in the state machine,
//! and the safe implementation of every API call on checked Rust arguments.
//! `fmi2::functions` and `fmi3::functions` turn raw C arguments into these calls.
//!
//! Over 700 lines on purpose: one cohesive thing, the instance's state and one
//! safe method per FMI call, which all keep the same invariants (phase, time,
//! the model's values).

use std::ffi::{c_char, CString};
use std::path::PathBuf;

use model_description::{BaseType, Causality, Variability};

use crate::ffi::fmi2Status;
use crate::logger::Logger;
use crate::model::{Context, EventUpdate, FmuModel, Interface};
use crate::phase::Phase;
use crate::snapshot::{Snapshot, StateBox};
use crate::table::{Access, ModelTable, Segment, Var};

/// Relative tolerance for matching `currentCommunicationPoint` against the
/// instance time and a step's end against `stopTime`.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// The instance proper; the importer's pointer is to the
/// [`Handle`](crate::handle::Handle) around it.
pub struct Instance<M: FmuModel> {
    pub(crate) logger: Logger,
    pub(crate) phase: Phase,
    pub(crate) model: M,
    pub(crate) time: f64,
    /// Model Exchange: the earliest time fmi2SetTime/fmi3SetTime may set,
    /// the time of the last event or completed integrator step (a solver
    /// may go back within a rejected step, never behind an accepted one).
    time_floor: f64,
    pub(crate) start_time: f64,
    pub(crate) stop_time: Option<f64>,
    pub(crate) interface: Interface,
    /// Instantiated through the FMI 3.0 functions (else FMI 2.0): each
    /// version's functions refuse the other's instances.
    pub(crate) fmi3: bool,
    /// `M::table()`, resolved once (the get/set path looks variables up in
    /// it for every value).
    table: &'static ModelTable<M>,
    outputs_stale: bool,
    /// Model Exchange: the derivative variables need recomputing.
    derivatives_stale: bool,
    pub(crate) resource_dir: Option<PathBuf>,
    /// Strings handed out by the last fmi2GetString, valid until the next call.
    strings: Vec<CString>,
    /// The FMU states this instance handed out and has not freed yet: a
    /// state pointer is recognised by membership here, never by reading it.
    states: Vec<*mut StateBox<M>>,
    /// The seed of the last directional derivative, kept for the next (a
    /// copy of the model made once; see `directional`).
    pub(crate) tangent_seed: Option<M>,
    pub(crate) tangent_scratch: crate::seed::Scratch<M>,
}

/// The variables of the first value references of a get or set call, kept
/// by the checking pass for the pass that reads or writes (every value is
/// checked before any is touched; the second pass then needs no look-up).
/// Past [`Resolved::KEPT`] values the second pass looks them up again.
struct Resolved<M: 'static> {
    vars: [Option<&'static Var<M>>; Resolved::<()>::KEPT],
}

impl<M> Resolved<M> {
    const KEPT: usize = 32;

    #[inline(always)]
    fn new() -> Self {
        Resolved {
            vars: [None; Resolved::<()>::KEPT],
        }
    }

    #[inline(always)]
    fn keep(&mut self, k: usize, v: &'static Var<M>) {
        if let Some(slot) = self.vars.get_mut(k) {
            *slot = Some(v);
        }
    }

    #[inline(always)]
    fn get(&self, k: usize) -> Option<&'static Var<M>> {
        self.vars.get(k).copied().flatten()
    }
}

/// A call's outcome: `Ok(status)` or an error message for the log.
pub type CallResult = Result<fmi2Status, String>;

fn fresh_model<M: FmuModel>() -> M {
    let mut m = M::blank();
    M::table().apply_starts(&mut m);
    m
}

impl<M: FmuModel> Instance<M> {
    pub(crate) fn new(logger: Logger, resource_dir: Option<PathBuf>, interface: Interface) -> Self {
        Instance {
            logger,
            phase: Phase::Instantiated,
            model: fresh_model(),
            time: 0.0,
            time_floor: f64::NEG_INFINITY,
            start_time: 0.0,
            stop_time: None,
            interface,
            fmi3: false,
            table: M::table(),
            outputs_stale: true,
            derivatives_stale: true,
            resource_dir,
            strings: Vec::new(),
            states: Vec::new(),
            tangent_seed: None,
            tangent_scratch: Default::default(),
        }
    }

    /// The model (for tests and for models that need their resources).
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The instance's current time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The state-machine state.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The interface this instance was instantiated for.
    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// Everything the model computed is out of date.
    fn touch(&mut self) {
        self.outputs_stale = true;
        self.derivatives_stale = true;
    }

    /// The resource folder given at instantiation, if it was a file URI.
    pub fn resource_dir(&self) -> Option<&std::path::Path> {
        self.resource_dir.as_deref()
    }

    pub(crate) fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> CallResult {
        if !start.is_finite() {
            return Err(format!("startTime {start} is not finite"));
        }
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(format!("tolerance {tol} is not a positive finite number"));
            }
        }
        if let Some(stop) = stop {
            if !stop.is_finite() || stop < start {
                return Err(format!(
                    "stopTime {stop} is not finite and >= startTime {start}"
                ));
            }
        }
        self.start_time = start;
        self.time = start;
        self.time_floor = start;
        self.stop_time = stop;
        Ok(fmi2Status::OK)
    }

    pub(crate) fn enter_initialization(&mut self) -> CallResult {
        let (start, ctx) = (
            self.start_time,
            Context {
                logger: &self.logger,
                interface: self.interface,
            },
        );
        self.model
            .enter_initialization(&ctx, start)
            .map_err(|e| e.0)?;
        self.phase = Phase::InitializationMode;
        self.touch();
        self.logger.log_in(
            crate::logger::Category::Events,
            fmi2Status::OK,
            &format!("entered initialization mode at t = {start}"),
        );
        Ok(fmi2Status::OK)
    }

    pub(crate) fn exit_initialization(&mut self) -> CallResult {
        let (start, ctx) = (
            self.start_time,
            Context {
                logger: &self.logger,
                interface: self.interface,
            },
        );
        self.model
            .exit_initialization(&ctx, start)
            .map_err(|e| e.0)?;
        // Model Exchange continues in event mode (FMI 2.0 §3.2.3), where the
        // importer asks for the first discrete update.
        self.phase = match self.interface {
            Interface::ModelExchange => Phase::EventMode,
            Interface::CoSimulation => Phase::StepComplete,
        };
        self.touch();
        self.logger.log_in(
            crate::logger::Category::Events,
            fmi2Status::OK,
            "initialization done",
        );
        Ok(fmi2Status::OK)
    }

    pub(crate) fn terminate(&mut self) -> CallResult {
        self.phase = Phase::Terminated;
        self.logger.log_in(
            crate::logger::Category::Events,
            fmi2Status::OK,
            &format!("terminated at t = {}", self.time),
        );
        Ok(fmi2Status::OK)
    }

    /// Back to the just-instantiated state: start values, time 0, no
    /// experiment set up. The logger settings stay as the importer set them.
    pub(crate) fn reset(&mut self) -> CallResult {
        self.model = fresh_model();
        self.phase = Phase::Instantiated;
        self.time = 0.0;
        self.time_floor = f64::NEG_INFINITY;
        self.start_time = 0.0;
        self.stop_time = None;
        self.touch();
        self.strings.clear();
        self.logger
            .log_in(crate::logger::Category::Events, fmi2Status::OK, "reset");
        Ok(fmi2Status::OK)
    }

    /// The variable of a value reference in this instance's FMI version:
    /// FMI 2.0 knows the arrays' scalar elements, FMI 3.0 the FMI 3.0-only
    /// variables (and the arrays themselves, see `fmi3::functions`).
    #[inline(always)]
    fn var(&self, vr: u32) -> Result<&'static Var<M>, String> {
        match self.table.in_version(vr, self.fmi3) {
            Some(v) => Ok(v),
            None => Err(Self::unknown(vr)),
        }
    }

    #[cold]
    fn unknown(vr: u32) -> String {
        format!("unknown value reference {vr}")
    }

    pub(crate) fn refresh_outputs(&mut self) {
        if self.outputs_stale {
            let ctx = Context {
                logger: &self.logger,
                interface: self.interface,
            };
            self.model.update_outputs(&ctx, self.time);
            self.outputs_stale = false;
        }
    }

    pub(crate) fn refresh_derivatives(&mut self) {
        self.refresh_outputs();
        if self.derivatives_stale {
            let ctx = Context {
                logger: &self.logger,
                interface: self.interface,
            };
            self.model.update_derivatives(&ctx, self.time);
            self.derivatives_stale = false;
        }
    }

    /// The variable of an FMI 3.0 value reference (see `var`).
    pub(crate) fn var3(&self, vr: u32) -> Result<&'static Var<M>, String> {
        self.var(vr)
    }

    /// Whether the variable may be set in the current state (FMI 2.0 §4.2.4
    /// with the causality/variability rules of §2.2.7).
    fn check_settable(&self, v: &Var<M>) -> Result<(), String> {
        if !v.is_settable() {
            return Err(format!(
                "variable {} (vr {}) has causality {:?} and cannot be set",
                v.name, v.value_reference, v.causality
            ));
        }
        if self.fmi3 && (v.structural || self.phase == Phase::ConfigurationMode) {
            return if v.structural == (self.phase == Phase::ConfigurationMode) {
                Ok(())
            } else if v.structural {
                Err(format!(
                    "{} (vr {}) is a structural parameter: set it in Configuration Mode \
                     (fmi3EnterConfigurationMode … fmi3ExitConfigurationMode), not in state {}",
                    v.name,
                    v.value_reference,
                    self.phase.name()
                ))
            } else {
                Err(format!(
                    "{} (vr {}) cannot be set in Configuration Mode: only structural parameters can",
                    v.name, v.value_reference
                ))
            };
        }
        let before_init = matches!(self.phase, Phase::Instantiated | Phase::InitializationMode);
        let ok = match (v.causality, v.variability) {
            (Causality::Input, _) => true,
            // Tunable parameters change at events in Model Exchange (§3.2.3).
            (Causality::Parameter, Variability::Tunable) => {
                before_init || matches!(self.phase, Phase::StepComplete | Phase::EventMode)
            }
            (Causality::Parameter, _) => before_init,
            _ => false,
        };
        if ok {
            Ok(())
        } else {
            Err(format!(
                "variable {} (vr {}, {:?} {:?}) cannot be set in state {}",
                v.name,
                v.value_reference,
                v.variability,
                v.causality,
                self.phase.name()
            ))
        }
    }

    /// In Model Exchange a variable the state vector's size depends on keeps
    /// its start value (see [`Var::fixed_in_model_exchange`]).
    fn check_model_exchange_fixed(&self, v: &Var<M>, x: f64) -> Result<(), String> {
        if !(v.fixed_in_model_exchange && self.interface == Interface::ModelExchange) || self.fmi3 {
            return Ok(());
        }
        let start = match &v.access {
            Access::Real { start, .. } => *start,
            Access::Integer { start, .. } => start.map(f64::from),
            _ => None,
        };
        match start {
            Some(s) if s == x => Ok(()),
            Some(s) => Err(format!(
                "{} = {x} refused: in Model Exchange it is fixed at {s}, because the FMI 2.0 \
                 description declares the {} continuous states of that value; use Co-Simulation \
                 to change it",
                v.name,
                M::table().state_count()
            )),
            None => Ok(()),
        }
    }

    /// The checks every setter runs, run over a model that did not come
    /// through the setters (a deserialized FMU state): every parameter and
    /// input finite, within its range and, for an enumeration, one of its
    /// items; in FMI 2.0 Model Exchange, the values fixed there at their
    /// start. A crafted state with `n_hidden` = 2^31 − 1 is refused here,
    /// before anything sized by it is allocated.
    pub(crate) fn check_settables(&self, model: &M) -> Result<(), String> {
        for v in &M::table().vars {
            if !matches!(v.causality, Causality::Parameter | Causality::Input) {
                continue;
            }
            if v.fmi3_only && !self.fmi3 {
                continue;
            }
            let x = match &v.access {
                Access::Real { get, .. } => get.read(model),
                Access::Integer { get, .. } => f64::from(get(model)),
                _ => continue,
            };
            Self::check_range(v, x)?;
            if let Some(e) = v.enumeration {
                if !e.items.iter().any(|(_, value, _)| f64::from(*value) == x) {
                    return Err(format!(
                        "value {x} for variable {} (vr {}) is not an item of {}",
                        v.name, v.value_reference, e.name
                    ));
                }
            }
            self.check_model_exchange_fixed(v, x)?;
        }
        Ok(())
    }

    fn check_range(v: &Var<M>, x: f64) -> Result<(), String> {
        if !x.is_finite() {
            return Err(format!(
                "refused non-finite value {x} for variable {} (vr {}); it keeps its value",
                v.name, v.value_reference
            ));
        }
        if v.min.is_some_and(|m| x < m) || v.max.is_some_and(|m| x > m) {
            return Err(format!(
                "value {x} for variable {} (vr {}) is outside [{}, {}]",
                v.name,
                v.value_reference,
                v.min.unwrap_or(f64::NEG_INFINITY),
                v.max.unwrap_or(f64::INFINITY)
            ));
        }
        Ok(())
    }

    /// The variable of a value reference of the expected base type.
    #[inline(always)]
    fn typed(&self, vr: u32, kind: BaseType) -> Result<&'static Var<M>, String> {
        let v = self.var(vr)?;
        if v.base_type() == kind {
            Ok(v)
        } else {
            Err(format!(
                "value reference {vr} is {} {}, not a {kind}",
                v.base_type(),
                v.name
            ))
        }
    }

    /// That `vr` is a Real of this instance's FMI version (nothing is read).
    pub(crate) fn check_real(&self, vr: u32) -> Result<(), String> {
        self.typed(vr, BaseType::Real).map(|_| ())
    }

    /// Check every value reference first, so that a bad one in the middle of
    /// the array changes and returns nothing. (No allocation: get and set
    /// sit in every master's step loop.)
    fn check_all(&self, vrs: &[u32], kind: BaseType) -> Result<(), String> {
        vrs.iter()
            .try_for_each(|&vr| self.typed(vr, kind).map(|_| ()))
    }

    #[inline(always)]
    fn checked(&self, vr: u32) -> &'static Var<M> {
        self.var(vr).expect("value reference checked before")
    }

    pub(crate) fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> CallResult {
        let mut found = Resolved::new();
        let mut derivatives = false;
        for (k, &vr) in vrs.iter().enumerate() {
            let v = self.typed(vr, BaseType::Real)?;
            found.keep(k, v);
            derivatives |= v.is_derivative();
        }
        if derivatives {
            self.refresh_derivatives();
        } else {
            self.refresh_outputs();
        }
        for (k, (&vr, o)) in vrs.iter().zip(out.iter_mut()).enumerate() {
            if let Access::Real { get, .. } =
                &found.get(k).unwrap_or_else(|| self.checked(vr)).access
            {
                *o = get.read(&self.model);
            }
        }
        Ok(fmi2Status::OK)
    }

    /// Integers into the importer's type `T` (FMI 3.0 reads enumerations
    /// as Int64 and structural parameters as UInt64) through `widen`.
    pub(crate) fn get_integer<T>(
        &mut self,
        vrs: &[u32],
        out: &mut [T],
        widen: impl Fn(i32) -> T,
    ) -> CallResult {
        self.check_all(vrs, BaseType::Integer)?;
        self.refresh_outputs();
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            if let Access::Integer { get, .. } = self.checked(vr).access {
                *o = widen(get(&self.model));
            }
        }
        Ok(fmi2Status::OK)
    }

    pub(crate) fn get_boolean(&mut self, vrs: &[u32], out: &mut [i32]) -> CallResult {
        self.check_all(vrs, BaseType::Boolean)?;
        self.refresh_outputs();
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            if let Access::Boolean { get, .. } = self.checked(vr).access {
                *o = i32::from(get(&self.model));
            }
        }
        Ok(fmi2Status::OK)
    }

    /// Returns pointers into strings owned by the instance until the next call.
    pub(crate) fn get_string(&mut self, vrs: &[u32], out: &mut [*const c_char]) -> CallResult {
        self.check_all(vrs, BaseType::String)?;
        self.refresh_outputs();
        self.strings.clear();
        for &vr in vrs {
            if let Access::String { get, .. } = self.checked(vr).access {
                self.strings.push(crate::logger::c_string(get(&self.model)));
            }
        }
        for (o, s) in out.iter_mut().zip(&self.strings) {
            *o = s.as_ptr();
        }
        Ok(fmi2Status::OK)
    }

    pub(crate) fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> CallResult {
        let mut found = Resolved::new();
        for (k, (&vr, &x)) in vrs.iter().zip(values).enumerate() {
            let v = self.typed(vr, BaseType::Real)?;
            self.check_settable(v)?;
            Self::check_range(v, x)?;
            self.check_model_exchange_fixed(v, x)?;
            found.keep(k, v);
        }
        for (k, (&vr, &x)) in vrs.iter().zip(values).enumerate() {
            let v = found.get(k).unwrap_or_else(|| self.checked(vr));
            if let Access::Real { set: Some(set), .. } = &v.access {
                set.write(&mut self.model, x);
            }
        }
        self.touch();
        Ok(fmi2Status::OK)
    }

    /// Integers from the importer's type `T` through `narrow`; a value it
    /// cannot narrow is refused before anything is set.
    pub(crate) fn set_integer<T: Copy + std::fmt::Display>(
        &mut self,
        vrs: &[u32],
        values: &[T],
        narrow: impl Fn(T) -> Option<i32>,
    ) -> CallResult {
        for (&vr, &x) in vrs.iter().zip(values) {
            let v = self.typed(vr, BaseType::Integer)?;
            self.check_settable(v)?;
            let x = narrow(x).ok_or_else(|| format!("value {x} is out of range"))?;
            Self::check_range(v, f64::from(x))?;
            self.check_model_exchange_fixed(v, f64::from(x))?;
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            if let (Access::Integer { set: Some(set), .. }, Some(x)) =
                (&self.checked(vr).access, narrow(x))
            {
                set(&mut self.model, x);
            }
        }
        self.touch();
        Ok(fmi2Status::OK)
    }

    pub(crate) fn set_boolean(&mut self, vrs: &[u32], values: &[i32]) -> CallResult {
        for &vr in vrs {
            self.check_settable(self.typed(vr, BaseType::Boolean)?)?;
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            if let Access::Boolean { set: Some(set), .. } = self.checked(vr).access {
                set(&mut self.model, x != 0);
            }
        }
        self.touch();
        Ok(fmi2Status::OK)
    }

    pub(crate) fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> CallResult {
        for &vr in vrs {
            self.check_settable(self.typed(vr, BaseType::String)?)?;
        }
        for (&vr, x) in vrs.iter().zip(values) {
            if let Access::String { set: Some(set), .. } = self.checked(vr).access {
                set(&mut self.model, x);
            }
        }
        self.touch();
        Ok(fmi2Status::OK)
    }

    /// fmi2SetRealInputDerivatives (FMI 2.0 §4.2.1): first derivatives of
    /// Real inputs, for the next step only (every rate returns to zero
    /// when a step ends). Everything is checked before anything is written.
    pub(crate) fn set_input_rates(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        values: &[f64],
    ) -> CallResult {
        if self.interface != Interface::CoSimulation {
            return Err("input derivatives are a Co-Simulation function".into());
        }
        for ((&vr, &order), &x) in vrs.iter().zip(orders).zip(values) {
            let v = self.typed(vr, BaseType::Real)?;
            if v.input_rate.is_none() {
                return Err(format!(
                    "variable {} (vr {vr}) is not an interpolated Real input",
                    v.name
                ));
            }
            if order != 1 {
                return Err(format!(
                    "order {order} for {}: only first derivatives are interpolated",
                    v.name
                ));
            }
            if !x.is_finite() {
                return Err(format!("derivative {x} of {} is not finite", v.name));
            }
        }
        for (&vr, &x) in vrs.iter().zip(values) {
            if let Some(set) = self.checked(vr).input_rate {
                set(&mut self.model, x);
            }
        }
        self.touch();
        Ok(fmi2Status::OK)
    }

    /// fmi2GetRealOutputDerivatives / fmi3GetOutputDerivatives: first
    /// derivatives of Real outputs at the current time, state, inputs and
    /// input rates.
    pub(crate) fn get_output_rates(
        &mut self,
        vrs: &[u32],
        orders: &[i32],
        out: &mut [f64],
    ) -> CallResult {
        if self.interface != Interface::CoSimulation {
            return Err("output derivatives are a Co-Simulation function".into());
        }
        for (&vr, &order) in vrs.iter().zip(orders) {
            let v = self.typed(vr, BaseType::Real)?;
            if v.output_rate.is_none() {
                return Err(format!(
                    "variable {} (vr {vr}) is not a Real output with a derivative",
                    v.name
                ));
            }
            if order != 1 {
                return Err(format!(
                    "order {order} for {}: maxOutputDerivativeOrder is 1",
                    v.name
                ));
            }
        }
        self.refresh_outputs();
        let ctx = Context {
            logger: &self.logger,
            interface: self.interface,
        };
        self.model
            .update_output_rates(&ctx, self.time)
            .map_err(|e| e.0)?;
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            if let Some(get) = self.checked(vr).output_rate {
                *o = get(&self.model);
            }
        }
        Ok(fmi2Status::OK)
    }

    /// fmi2DoStep (FMI 2.0 §4.2.2): checks the communication point and step
    /// size, then lets the model advance. The new time is `t + h` exactly.
    pub(crate) fn do_step(&mut self, t: f64, h: f64) -> CallResult {
        if !t.is_finite() {
            return Err(format!("currentCommunicationPoint {t} is not finite"));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("communicationStepSize {h} must be finite and > 0"));
        }
        let tol = TIME_TOLERANCE * self.time.abs().max(1.0);
        if (t - self.time).abs() > tol {
            return Err(format!(
                "currentCommunicationPoint {t} does not match the FMU's time {}",
                self.time
            ));
        }
        if let Some(stop) = self.stop_time {
            if t + h > stop + TIME_TOLERANCE * stop.abs().max(1.0) {
                return Err(format!("step to {} would pass stopTime {stop}", t + h));
            }
        }
        let ctx = Context {
            logger: &self.logger,
            interface: self.interface,
        };
        match self.model.do_step(&ctx, t, h) {
            Ok(()) => {
                self.time = t + h;
                // Input derivatives hold for the step they were set for.
                for set in &self.table.input_rates {
                    set(&mut self.model, 0.0);
                }
                self.touch();
                Ok(fmi2Status::OK)
            }
            Err(e) => {
                self.phase = Phase::Error;
                Err(format!("step from t = {t} with h = {h} failed: {}", e.0))
            }
        }
    }

    // ---- Model Exchange (FMI 2.0 §3.2) ----

    /// Refuse a Model Exchange function on a Co-Simulation instance.
    pub(crate) fn model_exchange_only(&self) -> Result<(), String> {
        match self.interface {
            Interface::ModelExchange => Ok(()),
            Interface::CoSimulation => Err(
                "a Model Exchange function called on an instance instantiated for Co-Simulation"
                    .into(),
            ),
        }
    }

    fn check_count(what: &str, given: usize, declared: usize) -> Result<(), String> {
        if given == declared {
            Ok(())
        } else {
            Err(format!("{what} is {given}; the model declares {declared}"))
        }
    }

    pub(crate) fn set_time(&mut self, t: f64) -> CallResult {
        self.model_exchange_only()?;
        if !t.is_finite() {
            return Err(format!("time {t} is not finite"));
        }
        if t < self.time_floor {
            return Err(format!(
                "time {t} is before t = {}, the last event or completed integrator step: \
                 time may not go back past an accepted step",
                self.time_floor
            ));
        }
        self.time = t;
        self.touch();
        Ok(fmi2Status::OK)
    }

    /// The number of continuous states now (FMI 3.0: after the structural
    /// parameters; FMI 2.0: as declared, which Model Exchange keeps).
    pub fn state_count(&self) -> usize {
        M::table().runtime_state_count(&self.model)
    }

    /// Visit the state vector in order: for each element, the state's
    /// position, its name (a closure: only errors need it) and how to read
    /// or write it.
    fn for_each_state(
        &mut self,
        f: impl FnMut(&mut M, usize, StateRef<M>) -> Result<(), String>,
    ) -> CallResult {
        Self::states_of(&mut self.model, f)
    }

    /// [`Instance::for_each_state`] on any model value (the directional
    /// derivatives visit the states of a seed, a copy of the model).
    pub(crate) fn states_of(
        model: &mut M,
        mut f: impl FnMut(&mut M, usize, StateRef<M>) -> Result<(), String>,
    ) -> CallResult {
        let table = M::table();
        let mut n = 0;
        for seg in &table.segments {
            match *seg {
                Segment::Scalar(s, d) => {
                    f(model, n, StateRef::Scalar(&table.vars[s], &table.vars[d]))?;
                    n += 1;
                }
                Segment::Array(k) => {
                    let (rows, cols) = table.array_shape(k, model);
                    let a = &table.arrays[k];
                    for i in 0..rows {
                        for j in 0..cols {
                            f(model, n, StateRef::Element(a, i, j))?;
                            n += 1;
                        }
                    }
                }
            }
        }
        Ok(fmi2Status::OK)
    }

    pub(crate) fn set_continuous_states(&mut self, x: &[f64]) -> CallResult {
        self.model_exchange_only()?;
        Self::check_count("nx", x.len(), self.state_count())?;
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            let mut name = String::new();
            self.for_each_state(|_, n, s| {
                if n == i {
                    name = s.name();
                }
                Ok(())
            })?;
            return Err(format!(
                "x[{i}] ({name}) = {} is not finite; the states keep their values",
                x[i]
            ));
        }
        self.for_each_state(|m, n, s| {
            s.set(m, x[n]);
            Ok(())
        })?;
        self.touch();
        Ok(fmi2Status::OK)
    }

    pub(crate) fn get_continuous_states(&mut self, x: &mut [f64]) -> CallResult {
        self.model_exchange_only()?;
        Self::check_count("nx", x.len(), self.state_count())?;
        self.refresh_outputs();
        self.for_each_state(|m, n, s| {
            x[n] = s.state(m);
            Ok(())
        })
    }

    pub(crate) fn get_derivatives(&mut self, dx: &mut [f64]) -> CallResult {
        self.model_exchange_only()?;
        Self::check_count("nx", dx.len(), self.state_count())?;
        self.refresh_derivatives();
        let time = self.time;
        let bad = self.for_each_state(|m, n, s| {
            dx[n] = s.derivative(m);
            if dx[n].is_finite() {
                Ok(())
            } else {
                Err(format!(
                    "der({}) = {} at t = {time} is not finite",
                    s.name(),
                    dx[n]
                ))
            }
        });
        if let Err(e) = bad {
            let mut x = Vec::new();
            self.for_each_state(|m, _, s| {
                x.push(s.state(m));
                Ok(())
            })?;
            return Err(format!("{e} (states {x:?})"));
        }
        Ok(fmi2Status::OK)
    }

    pub(crate) fn get_nominals(&mut self, x: &mut [f64]) -> CallResult {
        self.model_exchange_only()?;
        Self::check_count("nx", x.len(), self.state_count())?;
        self.for_each_state(|_, n, s| {
            x[n] = s.nominal();
            Ok(())
        })
    }

    /// FMI 3.0: the number of values of an array now.
    pub(crate) fn array_len(&self, k: usize) -> usize {
        let (r, c) = M::table().array_shape(k, &self.model);
        r * c
    }

    /// FMI 3.0 `fmi3GetFloat64` of a state array or its derivative, row by row.
    pub(crate) fn get_array(&mut self, k: usize, derivative: bool, out: &mut [f64]) -> CallResult {
        let table = M::table();
        if derivative {
            self.refresh_derivatives();
        } else {
            self.refresh_outputs();
        }
        let (rows, cols) = table.array_shape(k, &self.model);
        let a = &table.arrays[k];
        for i in 0..rows {
            for j in 0..cols {
                let read = if derivative { a.rate } else { a.get };
                out[i * cols + j] = read(&self.model, (a.key)(i, j));
            }
        }
        Ok(fmi2Status::OK)
    }

    /// `fmi3EnterConfigurationMode`.
    pub(crate) fn enter_configuration(&mut self) -> CallResult {
        if !M::table().has_structural() {
            return Err("this FMU has no structural parameters".into());
        }
        self.phase = Phase::ConfigurationMode;
        Ok(fmi2Status::OK)
    }

    /// `fmi3ExitConfigurationMode`: the model checks the structural
    /// parameters together; on error it stays in Configuration Mode.
    pub(crate) fn exit_configuration(&mut self) -> CallResult {
        let ctx = Context {
            logger: &self.logger,
            interface: self.interface,
        };
        self.model.exit_configuration(&ctx).map_err(|e| e.0)?;
        self.phase = Phase::Instantiated;
        self.touch();
        Ok(fmi2Status::OK)
    }

    pub(crate) fn get_event_indicators(&mut self, z: &mut [f64]) -> CallResult {
        self.model_exchange_only()?;
        Self::check_count("ni", z.len(), M::table().event_indicator_count())?;
        if z.is_empty() {
            return Ok(fmi2Status::OK);
        }
        self.refresh_outputs();
        let ctx = Context {
            logger: &self.logger,
            interface: self.interface,
        };
        self.model.event_indicators(&ctx, self.time, z);
        Ok(fmi2Status::OK)
    }

    pub(crate) fn enter_event_mode(&mut self) -> CallResult {
        self.model_exchange_only()?;
        self.phase = Phase::EventMode;
        self.time_floor = self.time;
        self.logger.log_in(
            crate::logger::Category::Events,
            fmi2Status::OK,
            &format!("event mode at t = {}", self.time),
        );
        Ok(fmi2Status::OK)
    }

    /// One round of the event iteration: the model's discrete update, and
    /// the next time event after it.
    pub(crate) fn new_discrete_states(&mut self) -> Result<(EventUpdate, Option<f64>), String> {
        self.model_exchange_only()?;
        let ctx = Context {
            logger: &self.logger,
            interface: self.interface,
        };
        let update = self
            .model
            .event_update(&ctx, self.time)
            .map_err(|e| format!("event update at t = {} failed: {}", self.time, e.0))?;
        self.touch();
        let next = self.model.next_time_event(self.time);
        if update.terminate_simulation {
            self.logger.log_in(
                crate::logger::Category::Events,
                fmi2Status::OK,
                &format!("the model asks to terminate at t = {}", self.time),
            );
        }
        Ok((update, next))
    }

    pub(crate) fn enter_continuous_time_mode(&mut self) -> CallResult {
        self.model_exchange_only()?;
        self.phase = Phase::ContinuousTimeMode;
        Ok(fmi2Status::OK)
    }

    /// `fmi2CompletedIntegratorStep`: our models have no step events, so
    /// neither event mode nor termination is requested.
    pub(crate) fn completed_integrator_step(&mut self) -> Result<(bool, bool), String> {
        self.model_exchange_only()?;
        self.time_floor = self.time;
        Ok((false, false))
    }

    pub(crate) fn snapshot(&self) -> Snapshot<M> {
        Snapshot {
            model: self.model.clone(),
            time: self.time,
            start_time: self.start_time,
            stop_time: self.stop_time,
            phase: self.phase,
            interface: self.interface,
        }
    }

    pub(crate) fn restore(&mut self, s: &Snapshot<M>) -> Result<(), String> {
        if s.interface != self.interface {
            return Err(format!(
                "the FMU state was saved by a {} instance; this one runs {}",
                s.interface.name(),
                self.interface.name()
            ));
        }
        if s.phase == Phase::ConfigurationMode && !self.fmi3 {
            return Err("the FMU state was saved in FMI 3.0 Configuration Mode".into());
        }
        // The setters' checks, as for a deserialized state: a state saved by
        // an FMI 3.0 instance may carry other structural values than an FMI
        // 2.0 Model Exchange instance declares.
        self.check_settables(&s.model)
            .map_err(|e| format!("the FMU state is refused: {e}"))?;
        self.model.clone_from(&s.model);
        self.time = s.time;
        self.time_floor = s.time;
        self.start_time = s.start_time;
        self.stop_time = s.stop_time;
        self.phase = s.phase;
        self.touch();
        Ok(())
    }

    /// Hand out a new FMU state owned by this instance.
    pub(crate) fn adopt_state(&mut self, snapshot: Snapshot<M>) -> *mut StateBox<M> {
        let p = Box::into_raw(Box::new(StateBox { snapshot }));
        self.states.push(p);
        p
    }

    /// The state behind a pointer, if this instance handed it out and has
    /// not freed it (the pointer itself is only compared, never read).
    pub(crate) fn state(&mut self, p: *mut std::ffi::c_void) -> Result<&mut StateBox<M>, String> {
        if p.is_null() {
            return Err("FMUstate is NULL".into());
        }
        let p = p.cast::<StateBox<M>>();
        if !self.states.contains(&p) {
            return Err(
                "FMUstate is not a live state of this instance (freed, made by another \
                 instance or model, or not a state at all)"
                    .into(),
            );
        }
        // SAFETY: `p` came from `adopt_state` (Box::into_raw) and is still in
        // the list, so it is live; `&mut self` makes the borrow unique.
        Ok(unsafe { &mut *p })
    }

    /// Free one state this instance owns.
    pub(crate) fn free_state(&mut self, p: *mut std::ffi::c_void) -> Result<(), String> {
        self.state(p)?;
        let p = p.cast::<StateBox<M>>();
        self.states.retain(|&q| q != p);
        // SAFETY: live (checked above), from Box::into_raw, now unlisted.
        drop(unsafe { Box::from_raw(p) });
        Ok(())
    }

    /// Free every state still outstanding (at fmi2FreeInstance).
    pub(crate) fn free_states(&mut self) {
        for p in self.states.drain(..) {
            // SAFETY: every listed pointer came from Box::into_raw and is
            // freed exactly once, here or in `free_state`.
            drop(unsafe { Box::from_raw(p) });
        }
    }

    /// The instance's logger (for the API layer's messages).
    pub(crate) fn log_error(&self, message: &str) {
        self.logger.log(fmi2Status::Error, message);
    }

    /// Used by `fmi2::functions` for warnings about tolerated arguments.
    pub(crate) fn log_warning(&self, message: &str) {
        self.logger.log(fmi2Status::Warning, message);
    }
}

/// One element of the state vector (see `Instance::for_each_state`).
pub(crate) enum StateRef<M: 'static> {
    Scalar(&'static Var<M>, &'static Var<M>),
    Element(&'static crate::table::ArrayVar<M>, usize, usize),
}

impl<M> StateRef<M> {
    pub(crate) fn name(&self) -> String {
        match self {
            StateRef::Scalar(s, _) => s.name.to_string(),
            StateRef::Element(a, i, j) => format!("{}[{},{}]", a.name, i + 1, j + 1),
        }
    }

    fn real(v: &Var<M>, m: &M) -> f64 {
        match &v.access {
            Access::Real { get, .. } => get.read(m),
            _ => unreachable!("states and derivatives are Reals (checked by the table)"),
        }
    }

    fn state(&self, m: &M) -> f64 {
        match *self {
            StateRef::Scalar(s, _) => Self::real(s, m),
            StateRef::Element(a, i, j) => (a.get)(m, (a.key)(i, j)),
        }
    }

    fn derivative(&self, m: &M) -> f64 {
        match *self {
            StateRef::Scalar(_, d) => Self::real(d, m),
            StateRef::Element(a, i, j) => (a.rate)(m, (a.key)(i, j)),
        }
    }

    pub(crate) fn set(&self, m: &mut M, x: f64) {
        match *self {
            StateRef::Scalar(s, _) => {
                if let Some(set) = &s.state {
                    set.write(m, x);
                }
            }
            StateRef::Element(a, i, j) => (a.set)(m, (a.key)(i, j), x),
        }
    }

    fn nominal(&self) -> f64 {
        match *self {
            StateRef::Scalar(s, _) => s.nominal.unwrap_or(1.0),
            StateRef::Element(a, ..) => a.nominal,
        }
    }
}
