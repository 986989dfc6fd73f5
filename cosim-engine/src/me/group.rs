//! Model Exchange instances integrated together: the continuous states of
//! every member of a group stacked into one ODE, solved by one diffsol
//! integrator between communication points, with the members' connections
//! to each other exchanged at every right-hand-side evaluation (no hold
//! inside the group: "strong coupling"). Events follow FMI 2.0 §3.2.2:
//! time events (`nextEventTime`), state events (event indicators changing
//! sign, located by bisection on the integrator's dense output), step
//! events (`fmi2CompletedIntegratorStep`), each handled by the event
//! iteration (`fmi2NewDiscreteStates` until no member needs another round,
//! capped) and a restart of the integrator.
//!
//! A group no one outside it feeds runs free ([`Settings::free_until`]):
//! its integrator steps past communication points, which are shown from
//! the dense output; a group fed from outside stops at every point, where
//! its held inputs may jump (README, "Model Exchange and FMI 3.0 FMUs").
//!
//! The FMUs are called only from inside [`Group::initialize`] and
//! [`Group::advance`], which borrow the system's instances for the call:
//! the integrator and its closures live no longer than that.
//!
//! Over 700 lines on purpose: one cohesive thing, the group's integration loop
//! and its event handling, which share the integration state and the bridge to
//! the FMUs; diffsol's side is in `solver`.

use std::cell::RefCell;
use std::ffi::c_void;
use std::sync::atomic::AtomicUsize;
use std::sync::Arc;

use diffsol::{OdeBuilder, OdeEquations, OdeSolverMethod, OdeSolverStopReason, VectorHost};

use crate::error::RunError;
use crate::exchange::{call_error, Exchanger, Pass};
use crate::fmu::slave::{CallError, Slave, Vector};
use crate::plan::Plan;
use crate::scenario::Method;
use crate::signals::SignalInput;

use super::linear::{Linearization, VarId};
use super::solver::{
    at_stop, master_error, solver_failed, Engine, Eqn, InitFn, JacFn, Problem, RhsFn, Solver,
    EXPLICIT_STEP_LIMIT, LS, M, V,
};
use super::tangent::Tangents;

mod free;

/// Rounds of `fmi2NewDiscreteStates` at one event before the master gives
/// up (an FMU that always asks for another round is an event storm).
pub const EVENT_ITERATIONS: u32 = 100;

/// State events allowed within [`ZENO_WINDOW`] seconds of each other
/// before the master calls them a chattering (non-converging) event.
pub const ZENO_EVENTS: u32 = 100;
pub const ZENO_WINDOW: f64 = 1e-9;

/// Bisection of a state event stops when the bracket is this narrow
/// (relative to the time, with an absolute floor): event times are located
/// to about 1e-12 s near t = 1 s. The event is placed at the bracket's end
/// after the sign change, as CVODE's root finding does.
fn event_tolerance(t: f64) -> f64 {
    (1e-12_f64).max(8.0 * f64::EPSILON * t.abs())
}

/// A Model Exchange instance in a group.
#[derive(Debug, Clone)]
pub struct Member {
    /// Index into the system's instances.
    pub inst: usize,
    pub nx: usize,
    pub nz: usize,
}

/// What the integration did (for reports and tests).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Statistics {
    /// Accepted integrator steps.
    pub steps: u64,
    /// Right-hand-side evaluations (`fmi2GetDerivatives` rounds of the
    /// whole group), including those for Jacobians.
    pub rhs: u64,
    pub time_events: u64,
    pub state_events: u64,
    pub step_events: u64,
    /// Integrator (re)starts: the first, after every event, after inputs
    /// from outside the group changed.
    pub restarts: u64,
    /// Directional-derivative calls for the implicit solvers' Jacobian
    /// (zero where it comes from finite differences, counted in `rhs`).
    pub directional: u64,
    /// Jacobian-vector products the implicit solvers asked for (one per
    /// column of each Jacobian they form).
    pub products: u64,
}

/// The integrator settings of a group, defaults resolved.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    pub method: Method,
    pub rtol: f64,
    /// Multiplied by each state's nominal value.
    pub atol: f64,
    pub max_step: Option<f64>,
    /// Free-running up to this time (the run's stop): the integrator steps
    /// past communication points and the members are shown each point's
    /// states from its dense output. Only for a group no one outside it
    /// feeds (`None`: every communication point is a stop, where inputs
    /// from outside may jump).
    pub free_until: Option<f64>,
}

/// One handled event, for the events log (`events.csv`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventRecord {
    pub time: f64,
    /// "time", "state" or "step".
    pub kind: &'static str,
}

/// Events kept in the log; later ones are only counted.
pub const EVENT_LOG: usize = 100_000;

/// How an [`Group::advance`] ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Advance {
    Reached,
    /// A member asked to terminate (`terminateSimulation`) at this time.
    Terminated {
        member: usize,
        time: f64,
    },
}

/// Where the closures find the bridge of the running call.
type BridgeSlot = std::sync::Arc<std::sync::atomic::AtomicPtr<c_void>>;

/// Clears the bridge pointer when the call that set it returns (also on
/// an early return with an error).
struct ClearOnDrop<'a>(&'a BridgeSlot);

impl Drop for ClearOnDrop<'_> {
    fn drop(&mut self) {
        self.0
            .store(std::ptr::null_mut(), std::sync::atomic::Ordering::Release);
    }
}

/// Run `f` on the bridge the slot points at; `None` when no call is running
/// (the closures then return NaN, which makes the solver give up).
fn with_bridge<R>(slot: &BridgeSlot, f: impl FnOnce(&mut Bridge) -> R) -> Option<R> {
    let p = slot.load(std::sync::atomic::Ordering::Acquire) as *const RefCell<Bridge>;
    if p.is_null() {
        return None;
    }
    // SAFETY: the pointer was set by Group::advance/initialize to a
    // RefCell<Bridge> on its stack, which outlives every solver call made in
    // it, and is cleared (ClearOnDrop) before that call returns; the solver
    // is only stepped inside those calls. The RefCell guards against
    // overlapping borrows with the stepping code.
    let cell = unsafe { &*p };
    Some(f(&mut cell.borrow_mut()))
}

/// Where each member's states and indicators sit in the stacked vectors,
/// and how the members exchange with each other.
struct Layout {
    members: Vec<Member>,
    /// Exchange among the members (connections inside the group).
    plan: Plan,
    xoff: Vec<usize>,
    zoff: Vec<usize>,
    nx: usize,
    /// Members' inputs fed from signal tables: set at every point, their
    /// jumps and changes events (`input_events`).
    signals: Vec<SignalInput>,
}

/// The integration's state.
struct Integration {
    t: f64,
    y: Vec<f64>,
    /// Event indicators at `t`.
    z: Vec<f64>,
    /// Scratch: indicators at a step's end and at bisection points, and
    /// the derivatives for a restart.
    z_new: Vec<f64>,
    z_mid: Vec<f64>,
    dy: Vec<f64>,
    /// Absolute tolerance per state (atol × nominal).
    atol: Vec<f64>,
    next_event: Option<f64>,
    /// The signal tables' event times, and the first not yet handled.
    input_events: Vec<f64>,
    input_next: usize,
    engine: Option<Engine>,
    /// The nominals changed: the problem is built again with the new atol.
    rebuild: bool,
    /// The integrator must start afresh (after an event or new inputs).
    restart: bool,
    stats: Statistics,
    /// Time and count of the latest cluster of state events.
    zeno: (f64, u32),
    events: Vec<EventRecord>,
    /// Free-running: the integrator has stepped past the communication
    /// point the members are shown (`shown`), and this is to be done at
    /// `t` when the points reach it.
    ahead: Option<Outcome>,
    /// The time and states the members are shown while `ahead`.
    shown: (f64, Vec<f64>),
    /// Scratch for the dense output (made from the solver's first state).
    v: Option<V>,
}

impl Integration {
    /// The members' next time event, or the signal tables' next.
    fn next_time_event(&self) -> Option<f64> {
        match (self.next_event, self.input_events.get(self.input_next)) {
            (Some(a), Some(&b)) => Some(a.min(b)),
            (a, b) => a.or(b.copied()),
        }
    }

    /// The time and states the members were left at by the last call: a
    /// communication point's from the dense output while the integrator
    /// is ahead of it, else the integration's own.
    fn point(&self) -> (f64, &[f64]) {
        match self.ahead {
            Some(_) => (self.shown.0, &self.shown.1),
            None => (self.t, &self.y),
        }
    }
}

pub struct Group {
    slot: BridgeSlot,
    layout: Layout,
    ex: Exchanger,
    pub settings: Settings,
    st: Integration,
    /// The Jacobian from the members' directional derivatives, where all
    /// of them provide them ([`Group::use_directional_derivatives`]).
    tangents: Option<Tangents>,
}

/// The group's view of the instances during one call, shared by the
/// integrator's closures (which cannot return errors: the first is kept).
struct Bridge<'a> {
    slaves: &'a mut [Slave],
    layout: &'a Layout,
    ex: &'a mut Exchanger,
    busy: &'a AtomicUsize,
    error: Option<RunError>,
    rhs: u64,
    /// Jacobian-vector products made ([`Statistics::products`]).
    products: u64,
    /// f(t, x) at the last Jacobian base point, for finite differences.
    base: (f64, Vec<f64>, Vec<f64>),
    /// The exact Jacobian's products, where the members provide them.
    tangents: Option<&'a mut Tangents>,
    /// The time and states the members were last put at ([`Bridge::set_point`]).
    point: (f64, Vec<f64>),
    scratch: Vec<f64>,
    /// Where the running segment of integration began: held signals take
    /// their value after a change there, and before one at its end.
    seg_start: f64,
}

/// The event update call of the member's FMI version, for messages.
fn update_call(s: &Slave) -> &'static str {
    if s.fmi_version() == 3 {
        "fmi3UpdateDiscreteStates"
    } else {
        "fmi2NewDiscreteStates"
    }
}

fn status(s: &Slave, e: CallError) -> RunError {
    call_error(s, e, format!("returned {}", e.status_name()))
}

fn non_finite(s: &Slave, call: &'static str, t: f64, what: &str, k: usize, v: f64) -> RunError {
    call_error(
        s,
        CallError::refused(call, t, "a bad value"),
        format!("returned {what} [{k}] = {v}"),
    )
}

/// Whether an indicator changed sign between `z0` and `z1` (one that was
/// exactly zero, as after an event placed on it, starts a new sign).
fn crossed(z0: &[f64], z1: &[f64]) -> bool {
    z0.iter()
        .zip(z1)
        .any(|(a, b)| *a != 0.0 && (*a > 0.0) != (*b > 0.0))
}

/// The per-member vectors the group reads, stacked by member.
#[derive(Clone, Copy)]
enum Read {
    States,
    /// Nominal values of the states (positive and finite).
    Nominals,
    Derivatives,
    Indicators,
}

/// Read one of the members' vectors into `out` (at each member's offset),
/// every value checked to be finite.
fn read_members(
    slaves: &mut [Slave],
    layout: &Layout,
    what: Read,
    t: f64,
    out: &mut [f64],
) -> Result<(), RunError> {
    let (offsets, which, name) = match what {
        Read::States => (&layout.xoff, Vector::States, "a non-finite state"),
        Read::Nominals => (
            &layout.xoff,
            Vector::Nominals,
            "a nominal that is not positive and finite",
        ),
        Read::Derivatives => (&layout.xoff, Vector::Derivatives, "a non-finite derivative"),
        Read::Indicators => (
            &layout.zoff,
            Vector::Indicators,
            "a non-finite event indicator",
        ),
    };
    for (m, &off) in layout.members.iter().zip(offsets) {
        let n = match what {
            Read::Indicators => m.nz,
            _ => m.nx,
        };
        if n == 0 {
            continue;
        }
        let s = &mut slaves[m.inst];
        let v = &mut out[off..off + n];
        match what {
            Read::States => s.get_continuous_states(v, t),
            Read::Nominals => s.get_nominals(v, t),
            Read::Derivatives => s.get_derivatives(v, t),
            Read::Indicators => s.get_event_indicators(v, t),
        }
        .map_err(|e| status(s, e))?;
        let bad = |x: &f64| match what {
            Read::Nominals => !(x.is_finite() && *x > 0.0),
            _ => !x.is_finite(),
        };
        if let Some(k) = v.iter().position(bad) {
            return Err(non_finite(s, s.vector_call(which), t, name, k, v[k]));
        }
    }
    Ok(())
}

impl Bridge<'_> {
    /// Put every member at time `t` and states `x`, then exchange the
    /// connections inside the group.
    fn set_point(&mut self, t: f64, x: &[f64]) -> Result<(), RunError> {
        // Not at any point until the exchange below is done.
        self.point.0 = f64::NAN;
        for (m, &off) in self.layout.members.iter().zip(&self.layout.xoff) {
            let s = &mut self.slaves[m.inst];
            s.set_time(t).map_err(|e| status(s, e))?;
            if m.nx > 0 {
                s.set_continuous_states(&x[off..off + m.nx], t)
                    .map_err(|e| status(s, e))?;
            }
        }
        // Inputs from tables at t: interpolated every time, held ones as
        // they are after a change at the segment's start (an event).
        let after_event = t <= self.seg_start;
        for sig in &self.layout.signals {
            let s = &mut self.slaves[sig.inst];
            sig.set(s, t, after_event).map_err(|e| status(s, e))?;
        }
        self.ex
            .run(&self.layout.plan, self.slaves, t, Pass::All, self.busy)?;
        // Only the exact Jacobian asks where the members are.
        if self.tangents.is_some() {
            self.point.0 = t;
            self.point.1.clear();
            self.point.1.extend_from_slice(x);
        }
        Ok(())
    }

    fn derivatives(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RunError> {
        self.set_point(t, x)?;
        self.rhs += 1;
        read_members(self.slaves, self.layout, Read::Derivatives, t, dx)?;
        // A group without states integrates one dummy state.
        dx[self.layout.nx..].fill(0.0);
        Ok(())
    }

    /// The event indicators at the point last set.
    fn indicators(&mut self, t: f64, z: &mut [f64]) -> Result<(), RunError> {
        read_members(self.slaves, self.layout, Read::Indicators, t, z)
    }

    /// The right-hand side for the integrator: on a failure the error is
    /// kept and NaN returned, which makes the integrator give up.
    fn rhs_for_solver(&mut self, t: f64, x: &[f64], dx: &mut [f64]) {
        if self.error.is_some() {
            dx.fill(f64::NAN);
            return;
        }
        if let Err(e) = self.derivatives(t, x, dx) {
            self.error = Some(e);
            dx.fill(f64::NAN);
        }
    }

    /// J·v by a forward difference of the right-hand side (FMI 2.0
    /// directional derivatives are optional and rarely provided); f at the
    /// base point is reused across the columns of one Jacobian.
    fn jac_mul(&mut self, t: f64, x: &[f64], v: &[f64], out: &mut [f64]) {
        self.products += 1;
        if self.tangents.is_some() {
            self.jac_mul_exact(t, x, v, out);
            return;
        }
        let vnorm = v.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        if vnorm == 0.0 {
            out.fill(0.0);
            return;
        }
        if !(self.base.0 == t && self.base.1 == x) {
            let mut f0 = std::mem::take(&mut self.base.2);
            f0.resize(x.len(), 0.0);
            self.rhs_for_solver(t, x, &mut f0);
            let mut xb = std::mem::take(&mut self.base.1);
            xb.clear();
            xb.extend_from_slice(x);
            self.base = (t, xb, f0);
        }
        let xnorm = x.iter().fold(0.0_f64, |a, b| a.max(b.abs()));
        let delta = f64::EPSILON.sqrt() * (1.0 + xnorm) / vnorm;
        let mut xp = std::mem::take(&mut self.scratch);
        xp.clear();
        xp.extend(x.iter().zip(v).map(|(a, b)| a + delta * b));
        self.rhs_for_solver(t, &xp, out);
        for (o, f) in out.iter_mut().zip(&self.base.2) {
            *o = (*o - f) / delta;
        }
        self.scratch = xp;
    }

    /// J·v from the members' directional derivatives at (t, x) (the
    /// members put there first unless they are): exact, no right-hand
    /// side. On a failure the error is kept and NaN returned.
    fn jac_mul_exact(&mut self, t: f64, x: &[f64], v: &[f64], out: &mut [f64]) {
        let nx = self.layout.nx;
        out[nx..].fill(0.0);
        if self.error.is_none() {
            let at = self.point.0 == t && self.point.1 == x;
            let r = if at { Ok(()) } else { self.set_point(t, x) };
            let r = r.and_then(|()| {
                let tg = self
                    .tangents
                    .as_deref_mut()
                    .expect("called with tangents only");
                tg.jac_mul(
                    &self.layout.plan,
                    self.slaves,
                    t,
                    &v[..nx],
                    &mut out[..nx],
                    self.busy,
                )
            });
            if let Err(e) = r {
                self.error = Some(e);
            }
        }
        if self.error.is_some() {
            out.fill(f64::NAN);
        }
    }

    /// fmi2CompletedIntegratorStep of every member at `t` (where the
    /// members are): whether one asks for a step event, and the first that
    /// asks to terminate.
    fn complete(&mut self, t: f64) -> Result<(bool, Option<usize>), RunError> {
        let mut step_event = false;
        for (k, m) in self.layout.members.iter().enumerate() {
            let s = &mut self.slaves[m.inst];
            let (event, terminate) = s.completed_integrator_step(t).map_err(|e| status(s, e))?;
            if terminate {
                return Ok((step_event, Some(k)));
            }
            step_event |= event;
        }
        Ok((step_event, None))
    }

    /// The event iteration at `t` (members in Event Mode): rounds of
    /// fmi2NewDiscreteStates, with the group's exchange after each, until
    /// no member asks for another; then Continuous-Time Mode, the states,
    /// nominals, indicators and next time event read afresh.
    fn iterate(
        &mut self,
        st: &mut Integration,
        atol: f64,
        t: f64,
        initial: bool,
    ) -> Result<Option<usize>, RunError> {
        let layout = self.layout;
        let mut next = None;
        let mut nominals = false;
        for round in 1.. {
            let mut again = Vec::new();
            next = None;
            for (k, m) in layout.members.iter().enumerate() {
                let s = &mut self.slaves[m.inst];
                let info = s.new_discrete_states(t).map_err(|e| status(s, e))?;
                if info.terminate_simulation != 0 {
                    return Ok(Some(k));
                }
                if info.new_discrete_states_needed != 0 {
                    again.push(k);
                }
                nominals |= info.nominals_of_continuous_states_changed != 0;
                if info.next_event_time_defined != 0 {
                    let te = info.next_event_time;
                    if !te.is_finite() {
                        return Err(call_error(
                            s,
                            CallError::refused(update_call(s), t, "a time event at no time"),
                            format!(
                                "it set nextEventTimeDefined with nextEventTime = {te}: a time \
                                 event needs a finite time"
                            ),
                        ));
                    }
                    // The earliest event, and the member that asked for it.
                    if next.is_none_or(|(n, _)| te < n) {
                        next = Some((te, m.inst));
                    }
                }
            }
            self.ex
                .run(&layout.plan, self.slaves, t, Pass::All, self.busy)?;
            if again.is_empty() {
                break;
            }
            if round == EVENT_ITERATIONS {
                let s = &self.slaves[layout.members[again[0]].inst];
                return Err(call_error(
                    s,
                    CallError::refused(update_call(s), t, "an event storm"),
                    format!(
                        "the event iteration did not end after {EVENT_ITERATIONS} rounds \
                         (newDiscreteStatesNeeded stays true): an event storm"
                    ),
                ));
            }
        }
        for m in &layout.members {
            let s = &mut self.slaves[m.inst];
            s.enter_continuous_time_mode(t).map_err(|e| status(s, e))?;
        }
        read_members(self.slaves, layout, Read::States, t, &mut st.y)?;
        if nominals || initial {
            st.rebuild |= nominals;
            read_members(self.slaves, layout, Read::Nominals, t, &mut st.atol)?;
            for v in &mut st.atol[..layout.nx] {
                *v *= atol;
            }
        }
        if let Some((te, inst)) = next {
            if te <= t {
                let s = &self.slaves[inst];
                return Err(call_error(
                    s,
                    CallError::refused(update_call(s), t, "a time event in the past"),
                    format!("it gave nextEventTime = {te} s, not after the event at {t} s"),
                ));
            }
        }
        st.next_event = next.map(|(te, _)| te);
        st.t = t;
        let y = std::mem::take(&mut st.y);
        let r = self.set_point(t, &y);
        st.y = y;
        r?;
        self.indicators(t, &mut st.z)?;
        st.restart = true;
        Ok(None)
    }
}

/// How a segment of integration ended.
enum SegmentEnd {
    /// At the segment's stop time.
    Reached,
    /// Free-running: the first accepted step that reached or passed the
    /// communication point (`until`), with no event in it.
    Passed,
    /// A state or step event at the current time (states set in the FMUs).
    Event(EventKind),
    Terminated(usize),
}

#[derive(Clone, Copy, PartialEq)]
enum EventKind {
    Time,
    State,
    Step,
}

/// What is to be done at the integration's time once the communication
/// points reach it.
#[derive(Clone, Copy, PartialEq)]
enum Outcome {
    /// Nothing: integrate on.
    Continue,
    Event(EventKind),
    Terminated(usize),
}

/// Step `solver` from `st.t` to `t_stop` (in chunks of `max_step`), checking
/// each accepted step for state and step events; free-running, only until
/// the first step that reaches `until`.
fn run_segment<'p, Eqn, S>(
    solver: &mut S,
    bridge: &RefCell<Bridge>,
    st: &mut Integration,
    settings: &Settings,
    t_stop: f64,
    until: Option<f64>,
) -> Result<SegmentEnd, RunError>
where
    Eqn: OdeEquations<T = f64, V = V> + 'p,
    S: OdeSolverMethod<'p, Eqn>,
{
    // Scratch for the indicators at the step's end and at bisection points,
    // kept in the integration (no allocation per communication step).
    let mut z = std::mem::take(&mut st.z_new);
    let mut zm = std::mem::take(&mut st.z_mid);
    z.resize(st.z.len(), 0.0);
    zm.resize(st.z.len(), 0.0);
    let end = step_loop(
        solver,
        bridge,
        st,
        settings,
        (t_stop, until),
        &mut z,
        &mut zm,
    );
    st.z_new = z;
    st.z_mid = zm;
    end
}

/// The stepping of [`run_segment`] with its scratch vectors.
fn step_loop<'p, Eqn, S>(
    solver: &mut S,
    bridge: &RefCell<Bridge>,
    st: &mut Integration,
    settings: &Settings,
    (t_stop, until): (f64, Option<f64>),
    z: &mut Vec<f64>,
    zm: &mut [f64],
) -> Result<SegmentEnd, RunError>
where
    Eqn: OdeEquations<T = f64, V = V> + 'p,
    S: OdeSolverMethod<'p, Eqn>,
{
    let method = settings.method;
    // The next stop: max_step further, or the segment's end. A remainder
    // of a rounding error is folded into the chunk before it (0.035 +
    // 0.005 is 0.039999999999999994, and a stop 6e-18 s later cannot be
    // stepped to).
    let chunk = |t: f64| match settings.max_step {
        Some(h) if t_stop - (t + h) > 1e-6 * h => t + h,
        _ => t_stop,
    };
    // Set the stop after `from`; `None` when the segment's end is reached
    // (diffsol counts a stop within its round-off of the current time as
    // reached, and refuses to be given it).
    let set_next = |solver: &mut S, mut stop: f64| -> Result<Option<f64>, RunError> {
        loop {
            match solver.set_stop_time(stop) {
                Ok(()) => return Ok(Some(stop)),
                Err(e) if at_stop(&e) => {
                    if stop >= t_stop {
                        return Ok(None);
                    }
                    stop = chunk(stop);
                }
                Err(e) => return Err(solver_failed(method, solver.state().t, e)),
            }
        }
    };
    let Some(mut stop) = set_next(solver, chunk(st.t))? else {
        st.t = t_stop;
        return Ok(SegmentEnd::Reached);
    };
    loop {
        let r = solver.step();
        if let Some(e) = bridge.borrow_mut().error.take() {
            return Err(e);
        }
        let r = r.map_err(|e| solver_failed(method, solver.state().t, e))?;
        st.stats.steps += 1;
        if method.is_explicit() && st.stats.steps > EXPLICIT_STEP_LIMIT {
            return Err(master_error(
                "integrator",
                solver.state().t,
                format!(
                    "the explicit integrator {} needed more than {EXPLICIT_STEP_LIMIT} steps: the \
                     system is stiff; use solver = \"bdf\"",
                    method.name()
                ),
            ));
        }
        let t_prev = st.t;
        let t_new = solver.state().t;
        let mut b = bridge.borrow_mut();
        b.set_point(t_new, solver.state().y.as_slice())?;
        b.indicators(t_new, z)?;
        if crossed(&st.z, z) {
            // Bisect on the dense output for the first crossing.
            let (mut lo, mut hi) = (t_prev, t_new);
            while hi - lo > event_tolerance(hi) {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                let ym = solver
                    .interpolate(mid)
                    .map_err(|e| solver_failed(method, mid, e))?;
                b.set_point(mid, ym.as_slice())?;
                b.indicators(mid, zm)?;
                if crossed(&st.z, zm) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            drop(b);
            // The states at the event from the dense output; the solver
            // stays at its step's end (a free-running group may still show
            // communication points before the event from the same step)
            // and starts afresh after the event iteration.
            st.t = hi;
            if hi < t_new {
                let mut v = st.v.take().unwrap_or_else(|| solver.state().y.clone());
                let r = solver.interpolate_inplace(hi, &mut v);
                st.y.copy_from_slice(v.as_slice());
                st.v = Some(v);
                r.map_err(|e| solver_failed(method, hi, e))?;
            } else {
                st.y.copy_from_slice(solver.state().y.as_slice());
            }
            let mut b = bridge.borrow_mut();
            b.set_point(hi, &st.y)?;
            b.indicators(hi, &mut st.z)?;
            // The step that ends at the event is an accepted integrator
            // step (FMI 2.0 §3.2.2, FMI 3.0 §3.2.1): completed before
            // Event Mode is entered (free-running, by the caller).
            if until.is_none() {
                if let Some(k) = b.complete(hi)?.1 {
                    return Ok(SegmentEnd::Terminated(k));
                }
            }
            return Ok(SegmentEnd::Event(EventKind::State));
        }
        st.t = t_new;
        st.y.copy_from_slice(solver.state().y.as_slice());
        std::mem::swap(&mut st.z, z);
        if until.is_none() {
            match b.complete(t_new)? {
                (_, Some(k)) => return Ok(SegmentEnd::Terminated(k)),
                (true, None) => return Ok(SegmentEnd::Event(EventKind::Step)),
                (false, None) => {}
            }
        }
        drop(b);
        if r == OdeSolverStopReason::TstopReached {
            if stop >= t_stop {
                st.t = t_stop;
                return Ok(SegmentEnd::Reached);
            }
            match set_next(solver, chunk(t_new))? {
                Some(next) => stop = next,
                None => {
                    st.t = t_stop;
                    return Ok(SegmentEnd::Reached);
                }
            }
        }
        if until.is_some_and(|u| t_new >= u) {
            return Ok(SegmentEnd::Passed);
        }
    }
}

impl Group {
    /// A group of `members` whose connections to each other are `plan`
    /// (built over all of the system's instances, with only the group's
    /// internal connections).
    /// The group's algebraic loops as users read them.
    pub fn loops(&self) -> Vec<String> {
        let plan = &self.layout.plan;
        plan.loops.iter().map(|b| plan.describe_loop(b)).collect()
    }

    /// The group's algebraic loops and what solving them took, one line each.
    pub fn loop_report(&self) -> Vec<String> {
        let plan = &self.layout.plan;
        plan.loops
            .iter()
            .zip(self.ex.loop_stats())
            .map(|(b, st)| crate::loops::report(&plan.describe_loop(b), &st, "right-hand side"))
            .collect()
    }

    pub fn new(members: Vec<Member>, plan: Plan, settings: Settings, t0: f64) -> Group {
        let mut xoff = Vec::new();
        let mut zoff = Vec::new();
        let (mut nx, mut nz) = (0, 0);
        for m in &members {
            xoff.push(nx);
            zoff.push(nz);
            nx += m.nx;
            nz += m.nz;
        }
        let ex = Exchanger::new(&plan);
        // diffsol needs at least one state.
        let n = nx.max(1);
        Group {
            slot: Default::default(),
            layout: Layout {
                members,
                plan,
                xoff,
                zoff,
                nx,
                signals: Vec::new(),
            },
            ex,
            settings,
            st: Integration {
                t: t0,
                y: vec![0.0; n],
                z: vec![0.0; nz],
                z_new: vec![0.0; nz],
                z_mid: vec![0.0; nz],
                dy: vec![0.0; n],
                atol: vec![settings.atol; n],
                next_event: None,
                input_events: Vec::new(),
                input_next: 0,
                engine: None,
                rebuild: false,
                restart: true,
                stats: Statistics::default(),
                zeno: (f64::NEG_INFINITY, 0),
                events: Vec::new(),
                ahead: None,
                shown: (t0, vec![0.0; n]),
                v: None,
            },
            tangents: None,
        }
    }

    /// Take the implicit solvers' Jacobian from the members' directional
    /// derivatives where every member declares and exports them (scalar
    /// states) and the group's exchange has no algebraic loop; finite
    /// differences otherwise. Whether it does.
    pub fn use_directional_derivatives(&mut self, slaves: &[Slave]) -> bool {
        let l = &self.layout;
        let members: Vec<(usize, usize, usize)> = l
            .members
            .iter()
            .zip(&l.xoff)
            .map(|(m, &off)| (m.inst, m.nx, off))
            .collect();
        self.tangents = Tangents::new(&members, &l.plan, slaves);
        self.tangents.is_some()
    }

    /// Whether the Jacobian comes from directional derivatives.
    pub fn exact_jacobian(&self) -> bool {
        self.tangents.is_some()
    }

    /// The group linearized at its current time and states (after
    /// [`Group::initialize`] or [`Group::advance`]): see
    /// [`Linearization`]. `exact` asks for directional derivatives, which
    /// a group whose members all provide them gives (else central
    /// differences). The members are left at the group's point, their
    /// inputs as they were. An FMI 3.0 member whose states are array
    /// elements is refused with the reason.
    pub fn linearize(
        &mut self,
        slaves: &mut [Slave],
        busy: &AtomicUsize,
        exact: bool,
    ) -> Result<Linearization, RunError> {
        let (t, nx) = (self.st.point().0, self.layout.nx);
        let mut states = Vec::with_capacity(nx);
        let (mut free, mut outs) = (Vec::new(), Vec::new());
        for m in &self.layout.members {
            let s = &slaves[m.inst];
            let Some((sv, _)) = s.state_value_references() else {
                return Err(master_error(
                    "linearization",
                    t,
                    format!(
                        "the states of {} are not all scalar variables (FMI 3.0 array \
                         elements): not linearized",
                        s.name
                    ),
                ));
            };
            states.extend(sv.iter().map(|&vr| (m.inst, vr)));
            let set_here = |vr: u32| {
                self.layout.plan.actions.iter().any(|a| {
                    a.kind == crate::plan::ActionKind::Set
                        && a.inst == m.inst
                        && a.vrs.contains(&vr)
                }) || self
                    .layout
                    .signals
                    .iter()
                    .any(|g| g.inst == m.inst && g.vr == vr)
            };
            let real = |v: &&model_description::ScalarVariable, c: model_description::Causality| {
                v.causality() == c && v.base_type() == Some(model_description::BaseType::Real)
            };
            let vars = s.description.variables();
            // An input or output the view translates (an FMI 3.0 array
            // element, a Float32) has no directional derivative here:
            // refused by name rather than left out of B, C or D.
            if let Some(v) = vars.iter().find(|v| {
                (real(v, model_description::Causality::Input)
                    || real(v, model_description::Causality::Output))
                    && !s.is_direct(v.value_reference)
            }) {
                return Err(master_error(
                    "linearization",
                    t,
                    format!(
                        "{}.{} is an FMI 3.0 array element or a Float32: only scalar Float64 \
                         inputs and outputs are linearized",
                        s.name, v.name
                    ),
                ));
            }
            free.push(
                vars.iter()
                    .filter(|v| real(v, model_description::Causality::Input))
                    .map(|v| v.value_reference)
                    .filter(|&vr| !set_here(vr))
                    .collect::<Vec<u32>>(),
            );
            outs.push(
                vars.iter()
                    .filter(|v| real(v, model_description::Causality::Output))
                    .map(|v| v.value_reference)
                    .collect::<Vec<u32>>(),
            );
        }
        let stack = |lists: &[Vec<u32>]| -> Vec<VarId> {
            self.layout
                .members
                .iter()
                .zip(lists)
                .flat_map(|(m, l)| l.iter().map(move |&vr| (m.inst, vr)))
                .collect()
        };
        let (inputs, outputs) = (stack(&free), stack(&outs));
        let exact = exact && self.tangents.is_some();
        if let (true, Some(tg)) = (exact, self.tangents.as_mut()) {
            tg.linear(free, outs);
        }
        let x = self.st.point().1[..nx].to_vec();
        let (nu, ny) = (inputs.len(), outputs.len());
        self.with_slaves(slaves, busy, |bridge, _, _, _| {
            let mut b = bridge.borrow_mut();
            let mut u0 = vec![0.0; nu];
            for (k, &(inst, vr)) in inputs.iter().enumerate() {
                let s = &mut b.slaves[inst];
                s.get_real(&[vr], &mut u0[k..k + 1], t)
                    .map_err(|e| status(s, e))?;
            }
            let (mut a, mut bm, mut c, mut d) = (
                vec![0.0; nx * nx],
                vec![0.0; nx * nu],
                vec![0.0; ny * nx],
                vec![0.0; ny * nu],
            );
            if exact {
                b.set_point(t, &x)?;
                let Bridge {
                    slaves,
                    layout,
                    tangents,
                    busy,
                    ..
                } = &mut *b;
                let tg = tangents.as_deref_mut().expect("exact: the group has them");
                let (mut v, mut du) = (vec![0.0; nx], vec![0.0; nu]);
                let (mut dx, mut y) = (vec![0.0; nx], vec![0.0; ny]);
                for j in 0..nx + nu {
                    v.fill(0.0);
                    du.fill(0.0);
                    if j < nx {
                        v[j] = 1.0;
                    } else {
                        du[j - nx] = 1.0;
                    }
                    tg.linear_mul(&layout.plan, slaves, t, (&v, &du), (&mut dx, &mut y), busy)?;
                    for i in 0..nx {
                        if j < nx {
                            a[i * nx + j] = dx[i];
                        } else {
                            bm[i * nu + j - nx] = dx[i];
                        }
                    }
                    for i in 0..ny {
                        if j < nx {
                            c[i * nx + j] = y[i];
                        } else {
                            d[i * nu + j - nx] = y[i];
                        }
                    }
                }
            } else {
                let z0: Vec<f64> = x.iter().chain(&u0).copied().collect();
                let mut dx = vec![0.0; nx.max(1)];
                let jac = super::linear::central_columns(&z0, nx + ny, |z, out| {
                    for (k, &(inst, vr)) in inputs.iter().enumerate() {
                        let s = &mut b.slaves[inst];
                        s.set_real(&[vr], &[z[nx + k]], t)
                            .map_err(|e| status(s, e))?;
                    }
                    b.derivatives(t, &z[..nx], &mut dx)?;
                    out[..nx].copy_from_slice(&dx[..nx]);
                    for (k, &(inst, vr)) in outputs.iter().enumerate() {
                        let s = &mut b.slaves[inst];
                        s.get_real(&[vr], &mut out[nx + k..nx + k + 1], t)
                            .map_err(|e| status(s, e))?;
                    }
                    Ok::<(), RunError>(())
                })?;
                let n = nx + nu;
                for i in 0..nx + ny {
                    for j in 0..n {
                        let v = jac[i * n + j];
                        match (i < nx, j < nx) {
                            (true, true) => a[i * nx + j] = v,
                            (true, false) => bm[i * nu + j - nx] = v,
                            (false, true) => c[(i - nx) * nx + j] = v,
                            (false, false) => d[(i - nx) * nu + j - nx] = v,
                        }
                    }
                }
                for (k, &(inst, vr)) in inputs.iter().enumerate() {
                    let s = &mut b.slaves[inst];
                    s.set_real(&[vr], &[u0[k]], t).map_err(|e| status(s, e))?;
                }
                b.set_point(t, &x)?;
            }
            Ok(Linearization {
                time: t,
                states,
                inputs,
                outputs,
                a,
                b: bm,
                c,
                d,
                exact,
            })
        })
    }

    /// ∂ẋ/∂x of the group at its current time and states (after
    /// [`Group::initialize`] or [`Group::advance`]), row-major nx × nx,
    /// column by column through the products the implicit solvers use:
    /// from the directional derivatives where the group has them and
    /// `exact` asks for them, by forward differences otherwise. The
    /// members are left at the group's point.
    pub fn jacobian(
        &mut self,
        slaves: &mut [Slave],
        busy: &AtomicUsize,
        exact: bool,
    ) -> Result<Vec<f64>, RunError> {
        let nx = self.layout.nx;
        self.with_slaves(slaves, busy, |bridge, _, st, _| {
            let mut b = bridge.borrow_mut();
            let kept = if exact { None } else { b.tangents.take() };
            let (t, x) = st.point();
            let (t, x) = (t, x.to_vec());
            let (mut v, mut col) = (vec![0.0; x.len()], vec![0.0; x.len()]);
            let mut jac = vec![0.0; nx * nx];
            let mut result = Ok(());
            for j in 0..nx {
                v.fill(0.0);
                v[j] = 1.0;
                b.jac_mul(t, &x, &v, &mut col);
                if let Some(e) = b.error.take() {
                    result = Err(e);
                    break;
                }
                for i in 0..nx {
                    jac[i * nx + j] = col[i];
                }
            }
            if kept.is_some() {
                b.tangents = kept;
            }
            result?;
            b.set_point(t, &x)?;
            Ok(jac)
        })
    }

    pub fn members(&self) -> &[Member] {
        &self.layout.members
    }

    /// Feed members' inputs from signal tables: set at every right-hand
    /// side, their jumps and changes after `t0` made time events.
    pub fn feed_signals(&mut self, signals: Vec<SignalInput>, t0: f64) {
        let mut events: Vec<f64> = Vec::new();
        for s in &signals {
            let held: Vec<usize> = signals
                .iter()
                .filter(|o| o.held && Arc::ptr_eq(&o.signals, &s.signals))
                .map(|o| o.column)
                .collect();
            events.extend(s.signals.events(&held).into_iter().filter(|&t| t > t0));
        }
        events.sort_by(f64::total_cmp);
        events.dedup();
        self.st.input_events = events;
        self.st.input_next = 0;
        self.layout.signals = signals;
    }

    pub fn stats(&self) -> Statistics {
        Statistics {
            directional: self.tangents.as_ref().map_or(0, |t| t.calls),
            ..self.st.stats
        }
    }

    /// The events handled so far (the first [`EVENT_LOG`]).
    pub fn events(&self) -> &[EventRecord] {
        &self.st.events
    }

    /// The continuous states of the whole group, stacked by member.
    pub fn states(&self) -> &[f64] {
        &self.st.point().1[..self.layout.nx]
    }

    /// Whether inputs of members are set from outside the group (then it
    /// stops at every communication point, and a restart is due after
    /// every exchange there); the other groups run free
    /// ([`Settings::free_until`]).
    pub fn fed_from_outside(&self) -> bool {
        self.settings.free_until.is_none()
    }

    /// Inputs from outside the group were set: the integrator restarts.
    pub fn inputs_changed(&mut self) {
        self.st.restart = true;
    }

    fn bridge<'a>(
        layout: &'a Layout,
        ex: &'a mut Exchanger,
        tangents: Option<&'a mut Tangents>,
        slaves: &'a mut [Slave],
        busy: &'a AtomicUsize,
    ) -> RefCell<Bridge<'a>> {
        RefCell::new(Bridge {
            slaves,
            layout,
            ex,
            busy,
            error: None,
            rhs: 0,
            products: 0,
            base: (f64::NAN, Vec::new(), Vec::new()),
            tangents,
            point: (f64::NAN, Vec::new()),
            scratch: Vec::new(),
            seg_start: f64::NEG_INFINITY,
        })
    }

    /// Run `f` with the group's bridge to `slaves` set for the solver's
    /// closures (cleared again when `f` returns), counting its right-hand
    /// sides.
    fn with_slaves<R>(
        &mut self,
        slaves: &mut [Slave],
        busy: &AtomicUsize,
        f: impl FnOnce(&RefCell<Bridge>, &BridgeSlot, &mut Integration, &Settings) -> R,
    ) -> R {
        let Group {
            layout,
            ex,
            settings,
            st,
            slot,
            tangents,
            ..
        } = self;
        let bridge = Self::bridge(layout, ex, tangents.as_mut(), slaves, busy);
        slot.store(
            &bridge as *const RefCell<Bridge> as *mut c_void,
            std::sync::atomic::Ordering::Release,
        );
        let clear = ClearOnDrop(slot);
        let r = f(&bridge, slot, st, settings);
        drop(clear);
        let b = bridge.borrow();
        st.stats.rhs += b.rhs;
        st.stats.products += b.products;
        drop(b);
        r
    }

    /// After fmi2ExitInitializationMode (members in Event Mode): the
    /// initial event iteration, then Continuous-Time Mode.
    pub fn initialize(
        &mut self,
        slaves: &mut [Slave],
        busy: &AtomicUsize,
    ) -> Result<Advance, RunError> {
        self.with_slaves(slaves, busy, |bridge, _, st, settings| {
            let t = st.t;
            let end = bridge.borrow_mut().iterate(st, settings.atol, t, true)?;
            Ok(match end {
                Some(member) => Advance::Terminated { member, time: t },
                None => Advance::Reached,
            })
        })
    }

    /// Integrate from the group's time to `t1`, handling every event on the
    /// way; the members are left at `t1` (or where one terminated).
    pub fn advance(
        &mut self,
        slaves: &mut [Slave],
        t1: f64,
        busy: &AtomicUsize,
    ) -> Result<Advance, RunError> {
        self.with_slaves(slaves, busy, |bridge, slot, st, settings| {
            Self::advance_with(bridge, slot, st, settings, t1)
        })
    }

    fn advance_with(
        bridge: &RefCell<Bridge>,
        slot: &BridgeSlot,
        st: &mut Integration,
        settings: &Settings,
        t1: f64,
    ) -> Result<Advance, RunError> {
        if let Some(stop) = settings.free_until {
            return Self::advance_free(bridge, slot, st, settings, t1, stop.max(t1));
        }
        // A time event at a communication point itself is handled at the
        // start of the next step: the exchange there sees the values just
        // before it (the left limit), as a Co-Simulation FMU reports them at
        // the end of its step, and the event's effect holds from that point
        // on (at the stop time, it never comes).
        let start = st.t;
        loop {
            let next_event = st.next_time_event();
            let deferred = next_event.filter(|&te| te <= start);
            if st.t >= t1 && deferred.is_none() {
                break;
            }
            let time_event = deferred.or(next_event.filter(|&te| te < t1));
            let (end, t_stop) = Self::stretch(bridge, slot, st, settings, time_event, t1, None)?;
            let kind = match end {
                SegmentEnd::Terminated(member) => {
                    return Ok(Advance::Terminated { member, time: st.t })
                }
                SegmentEnd::Event(kind) => kind,
                SegmentEnd::Reached if time_event == Some(t_stop) => EventKind::Time,
                SegmentEnd::Reached | SegmentEnd::Passed => continue,
            };
            if let Some(member) = Self::handle_event(bridge, st, settings, kind)? {
                return Ok(Advance::Terminated { member, time: st.t });
            }
        }
        Ok(Advance::Reached)
    }

    /// One segment of integration from the group's time to the time event
    /// or else to `t_end`; free-running, only until the first step past
    /// `until`. The segment's end and its stop time.
    fn stretch(
        bridge: &RefCell<Bridge>,
        slot: &BridgeSlot,
        st: &mut Integration,
        settings: &Settings,
        time_event: Option<f64>,
        t_end: f64,
        until: Option<f64>,
    ) -> Result<(SegmentEnd, f64), RunError> {
        bridge.borrow_mut().seg_start = st.t;
        let t_stop = time_event.unwrap_or(t_end);
        // A stretch too short for an integrator step (a time event a
        // rounding error away from a communication point): the states
        // stay, the time moves.
        if t_stop - st.t > 16.0 * f64::EPSILON * t_stop.abs().max(1.0) {
            let end = Self::segment(bridge, slot, st, settings, t_stop, until)?;
            return Ok((end, t_stop));
        }
        st.t = st.t.max(t_stop);
        bridge.borrow_mut().set_point(st.t, &st.y)?;
        Ok((SegmentEnd::Reached, t_stop))
    }

    /// An event at the integration's time: logged and counted, the members
    /// in Event Mode and through the event iteration. The member that asked
    /// to terminate, if one did.
    fn handle_event(
        bridge: &RefCell<Bridge>,
        st: &mut Integration,
        settings: &Settings,
        kind: EventKind,
    ) -> Result<Option<usize>, RunError> {
        let t = st.t;
        if st.events.len() < EVENT_LOG {
            st.events.push(EventRecord {
                time: t,
                kind: match kind {
                    EventKind::Time => "time",
                    EventKind::State => "state",
                    EventKind::Step => "step",
                },
            });
        }
        match kind {
            EventKind::Time => st.stats.time_events += 1,
            EventKind::Step => st.stats.step_events += 1,
            EventKind::State => {
                st.stats.state_events += 1;
                if t - st.zeno.0 < ZENO_WINDOW {
                    st.zeno.1 += 1;
                } else {
                    st.zeno = (t, 1);
                }
                if st.zeno.1 > ZENO_EVENTS {
                    return Err(master_error(
                        "event handling",
                        t,
                        format!(
                            "{ZENO_EVENTS} state events within {ZENO_WINDOW} s of t = {} s: \
                             the event indicators keep changing sign right after each event \
                             (the state event does not converge)",
                            st.zeno.0
                        ),
                    ));
                }
            }
        }
        while st
            .input_events
            .get(st.input_next)
            .is_some_and(|&te| te <= t)
        {
            st.input_next += 1;
        }
        let mut b = bridge.borrow_mut();
        for m in &b.layout.members {
            let s = &mut b.slaves[m.inst];
            s.enter_event_mode(t).map_err(|e| status(s, e))?;
        }
        // The event iteration sees the held inputs after a change at t.
        b.seg_start = t;
        b.iterate(st, settings.atol, t, false)
    }

    /// The problem and a solver for it, started at the group's time and
    /// states.
    fn engine(
        bridge: &RefCell<Bridge>,
        slot: &BridgeSlot,
        st: &Integration,
        settings: &Settings,
        h0: f64,
    ) -> Result<Engine, RunError> {
        let fail = |e: diffsol::error::DiffsolError| solver_failed(settings.method, st.t, e);
        let (s1, s2) = (slot.clone(), slot.clone());
        let rhs: RhsFn = Box::new(move |x: &V, _p: &V, t: f64, y: &mut V| {
            if with_bridge(&s1, |b| b.rhs_for_solver(t, x.as_slice(), y.as_mut_slice())).is_none() {
                y.as_mut_slice().fill(f64::NAN);
            }
        });
        let jac: JacFn = Box::new(move |x: &V, _p: &V, t: f64, v: &V, y: &mut V| {
            if with_bridge(&s2, |b| {
                b.jac_mul(t, x.as_slice(), v.as_slice(), y.as_mut_slice())
            })
            .is_none()
            {
                y.as_mut_slice().fill(f64::NAN);
            }
        });
        let y0 = st.y.clone();
        let init: InitFn =
            Box::new(move |_p: &V, _t: f64, y: &mut V| y.as_mut_slice().copy_from_slice(&y0));
        let mut problem = OdeBuilder::<M>::new()
            .t0(st.t)
            .h0(h0)
            .rtol(settings.rtol)
            .atol(st.atol.iter().copied())
            .rhs_implicit(rhs, jac)
            .init(init, st.y.len())
            .build()
            .map_err(fail)?;
        // diffsol's SDIRK methods count Newton failures over the whole
        // solve, never per step, and give up after 50 of them: on a stiff
        // problem (Robertson) or a long run that is 50 recoverable failures
        // spread over thousands of good steps. Each failure cuts the step
        // by 0.3, so a step whose Newton iteration truly cannot converge
        // still ends, with "step size too small" (min_timestep 1e-13).
        problem.ode_options.max_nonlinear_solver_failures = usize::MAX;
        let problem = std::ptr::NonNull::from(Box::leak(Box::new(problem)));
        // Freed by the Engine's Drop, or here if no solver comes of it.
        let free = |problem: std::ptr::NonNull<Problem>| {
            // SAFETY: from Box::leak above, not yet freed, no borrow left.
            drop(unsafe { Box::from_raw(problem.as_ptr()) })
        };
        // SAFETY: the problem stays allocated, unmoved and unmutated until
        // the Engine that owns the pointer is dropped, which ends the
        // solver's borrow first (see Engine).
        let p: &'static Problem = unsafe { problem.as_ref() };
        let solver = match settings.method {
            Method::Bdf => p.bdf::<LS>().map(Solver::Bdf),
            Method::Esdirk34 => p.esdirk34::<LS>().map(Solver::Sdirk),
            Method::TrBdf2 => p.tr_bdf2::<LS>().map(Solver::Sdirk),
            Method::Tsit45 => p.tsit45().map(Solver::Explicit),
        };
        // A failure inside the closures while the integrator starts comes
        // before diffsol's own error about it.
        let made = match (bridge.borrow_mut().error.take(), solver) {
            (Some(e), solver) => {
                drop(solver);
                Err(e)
            }
            (None, Ok(solver)) => Ok(solver),
            (None, Err(e)) => Err(fail(e)),
        };
        match made {
            Ok(solver) => Ok(Engine {
                solver: std::mem::ManuallyDrop::new(solver),
                problem,
            }),
            Err(e) => {
                free(problem);
                Err(e)
            }
        }
    }

    /// One stretch of integration up to `t_stop`, with the group's solver
    /// (made on first use, started afresh after an event or new inputs).
    fn segment(
        bridge: &RefCell<Bridge>,
        slot: &BridgeSlot,
        st: &mut Integration,
        settings: &Settings,
        t_stop: f64,
        until: Option<f64>,
    ) -> Result<SegmentEnd, RunError> {
        if st.restart {
            // Indicators as they are now (inputs from outside may have
            // changed them): the next crossing is judged from here.
            let mut b = bridge.borrow_mut();
            b.set_point(st.t, &st.y)?;
            b.indicators(st.t, &mut st.z)?;
        }
        // The first step's guess: the stretch to the stop, or free-running
        // to the communication point.
        let span = until.map_or(t_stop, |u| u.min(t_stop)) - st.t;
        let h0 = settings.max_step.map_or(span, |h| h.min(span));
        if st.engine.is_none() || st.rebuild {
            st.engine = None;
            st.engine = Some(Self::engine(bridge, slot, st, settings, h0)?);
            st.rebuild = false;
            st.restart = false;
            st.stats.restarts += 1;
        }
        let engine = st.engine.take().expect("made above");
        let restart = std::mem::take(&mut st.restart);
        let mut engine = engine;
        let stop = (t_stop, until);
        let end = match &mut *engine.solver {
            Solver::Bdf(s) => Self::step_with(s, bridge, st, settings, stop, restart, h0),
            Solver::Sdirk(s) => Self::step_with(s, bridge, st, settings, stop, restart, h0),
            Solver::Explicit(s) => Self::step_with(s, bridge, st, settings, stop, restart, h0),
        };
        st.engine = Some(engine);
        end
    }

    /// Start `solver` afresh at the group's time and states when asked
    /// (its history and step-size control reset: `state_mut`), then step.
    fn step_with<'p, S>(
        solver: &mut S,
        bridge: &RefCell<Bridge>,
        st: &mut Integration,
        settings: &Settings,
        (t_stop, until): (f64, Option<f64>),
        restart: bool,
        h0: f64,
    ) -> Result<SegmentEnd, RunError>
    where
        S: OdeSolverMethod<'p, Eqn>,
    {
        if restart {
            st.stats.restarts += 1;
            let mut dy = std::mem::take(&mut st.dy);
            dy.resize(st.y.len(), 0.0);
            let r = bridge.borrow_mut().derivatives(st.t, &st.y, &mut dy);
            st.dy = dy;
            r?;
            let dy = &st.dy;
            let h = solver.state().h.abs().min(h0);
            let s = solver.state_mut();
            s.y.as_mut_slice().copy_from_slice(&st.y);
            s.dy.as_mut_slice().copy_from_slice(dy);
            *s.t = st.t;
            *s.h = if h > 0.0 { h } else { h0 };
        }
        run_segment(solver, bridge, st, settings, t_stop, until)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crossing_is_a_change_of_sign_from_a_nonzero_indicator() {
        assert!(crossed(&[1.0], &[-1.0]));
        assert!(crossed(&[1.0], &[0.0]));
        assert!(crossed(&[-1.0], &[2.0]));
        assert!(!crossed(&[-1.0], &[0.0]));
        assert!(!crossed(&[1.0, -1.0], &[2.0, -3.0]));
        // An indicator left exactly at zero by an event starts afresh.
        assert!(!crossed(&[0.0], &[1.0]) && !crossed(&[0.0], &[-1.0]));
        assert!(!crossed(&[1.0, 0.0], &[1.0e-300, -5.0]));
        assert!(crossed(&[1.0, 2.0], &[1.0, -5.0]));
    }

    #[test]
    fn events_are_located_to_a_picosecond_near_one_second() {
        assert_eq!(event_tolerance(0.0), 1e-12);
        assert_eq!(event_tolerance(1.0), 1e-12);
        assert!(event_tolerance(1e6) > 1e-12 && event_tolerance(1e6) < 2e-9);
    }
}
