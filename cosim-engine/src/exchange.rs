//! Carrying out an exchange plan: the batched get/set calls of a [`Plan`]
//! with their scratch buffers allocated once, the values held by slot, and
//! every value read checked to be finite. The system's exchange at
//! communication points and a Model Exchange group's exchange at every
//! right-hand-side evaluation are both this.

use std::sync::atomic::{AtomicUsize, Ordering};

use fmi_ctypes::fmi2String;
use model_description::BaseType;

use crate::error::RunError;
use crate::fmu::slave::{CallError, Slave};
use crate::loops::{Failure, LoopSolver, LoopStats, Request};
use crate::plan::{ActionKind, Plan};

/// Which of a plan's actions an exchange carries out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    /// Everything, in the plan's order, algebraic loops solved.
    All,
    /// The reads only (after an FMU has terminated nothing is set).
    OutputsOnly,
    /// Jacobi's first half: every output read, before any input is set
    /// (probes not yet; loops not solved: nothing is set).
    Reads,
    /// Jacobi's second half: every input set, then the probes read.
    Writes,
    /// The record-only reads alone (a row at a time whose exchange skipped
    /// them).
    RecordOnly,
}

/// Scratch buffers of one planned call.
struct Buffers {
    real: Vec<f64>,
    /// Booleans and Enumerations.
    int: Vec<i32>,
    /// Integers (64 bits: FMI 3.0 has Int64 and UInt64).
    wide: Vec<i64>,
    ptrs: Vec<fmi2String>,
    text: Vec<Vec<u8>>,
}

/// The values of a plan's slots and the buffers of its calls.
pub struct Exchanger {
    buffers: Vec<Buffers>,
    /// Numeric slots (integers and booleans as f64).
    pub values: Vec<f64>,
    /// String slots: the bytes with a terminating NUL (empty for others).
    pub texts: Vec<Vec<u8>>,
    /// One solver per algebraic loop of the plan.
    solvers: Vec<LoopSolver>,
    /// Per instance: its inputs hold at this exchange (multi-rate: it is
    /// between steps of its own), so its Sets are skipped. Empty: none.
    pub held: Vec<bool>,
    /// Whether this exchange is at a recorded row: between rows the
    /// record-only reads ([`crate::plan::Action::record_only`]) are
    /// skipped. True (a group's exchanger reads everything) unless the
    /// system's exchange says otherwise.
    pub rows: bool,
    /// The time of the last exchange that did the record-only reads (a
    /// row elsewhere first does them: [`Exchanger::record_reads_at`]).
    rows_at: f64,
    /// Per action: for a Get of Reals inside a loop, the inputs of its
    /// instance set before it in the loop, whose directional derivatives
    /// give the loop's Jacobian ([`Exchanger::loop_jacobian`]).
    knowns: Vec<Option<Knowns>>,
    /// Per slot: its derivative along one tear (the Jacobian's pass).
    sens: Vec<f64>,
    /// Scratch of the directional-derivative calls (the largest sizes).
    seed: Vec<f64>,
    out: Vec<f64>,
}

/// The inputs a Get inside a loop differentiates its outputs by: their
/// value references and, for each, the slot it is set from and the gain
/// of its connection.
struct Knowns {
    vrs: Vec<u32>,
    sources: Vec<(usize, f64)>,
}

/// Each loop Get's [`Knowns`]: the Real inputs of its instance set in the
/// loop before it (an input set twice counts as last set).
fn loop_knowns(plan: &Plan) -> Vec<Option<Knowns>> {
    let mut knowns: Vec<Option<Knowns>> = plan.actions.iter().map(|_| None).collect();
    for b in plan.loops.iter().filter(|b| b.real) {
        for (i, get) in plan.actions.iter().enumerate().take(b.end).skip(b.start) {
            if get.kind != ActionKind::Get || get.ty != BaseType::Real {
                continue;
            }
            let mut k = Knowns {
                vrs: Vec::new(),
                sources: Vec::new(),
            };
            for a in &plan.actions[b.start..i] {
                if a.kind != ActionKind::Set || a.ty != BaseType::Real || a.inst != get.inst {
                    continue;
                }
                for (j, (&vr, &src)) in a.vrs.iter().zip(&a.slots).enumerate() {
                    let gain = a.gain(j);
                    match k.vrs.iter().position(|&v| v == vr) {
                        Some(p) => k.sources[p] = (src, gain),
                        None => {
                            k.vrs.push(vr);
                            k.sources.push((src, gain));
                        }
                    }
                }
            }
            knowns[i] = Some(k);
        }
    }
    knowns
}

/// `slave`'s directional derivative of `unknowns` along `seed` over
/// `knowns` into `out`, every value checked to be finite; `purpose` (what
/// the master wanted it for) goes into an error's message.
pub(crate) fn directional(
    slave: &mut Slave,
    (unknowns, knowns, seed, out): (&[u32], &[u32], &[f64], &mut [f64]),
    t: f64,
    purpose: &str,
) -> Result<(), RunError> {
    if let Err(e) = slave.directional_derivative(unknowns, knowns, seed, out, t) {
        return Err(call_error(
            slave,
            e,
            format!("returned {} for {purpose}", e.status_name()),
        ));
    }
    if let Some(v) = out.iter().find(|v| !v.is_finite()) {
        let call = slave.call_name(
            "fmi2GetDirectionalDerivative",
            "fmi3GetDirectionalDerivative",
        );
        let e = CallError::refused(call, t, "a non-finite derivative");
        return Err(call_error(
            slave,
            e,
            format!("returned a non-finite derivative {v} for {purpose}"),
        ));
    }
    Ok(())
}

/// The error of a call on `slave`, with its last log lines.
pub fn call_error(slave: &Slave, e: CallError, problem: String) -> RunError {
    RunError {
        instance: slave.name.clone(),
        call: e.call,
        time: e.time,
        problem,
        log: slave.log_tail(),
    }
}

impl Exchanger {
    pub fn new(plan: &Plan) -> Exchanger {
        let buffers = plan
            .actions
            .iter()
            .map(|a| Buffers {
                real: vec![0.0; a.vrs.len()],
                int: vec![0; a.vrs.len()],
                wide: vec![0; a.vrs.len()],
                ptrs: vec![std::ptr::null(); a.vrs.len()],
                text: vec![Vec::new(); a.vrs.len()],
            })
            .collect();
        let texts = plan
            .slots
            .iter()
            .map(|s| {
                if s.ty == BaseType::String {
                    let mut empty = Vec::with_capacity(64);
                    empty.push(0);
                    empty
                } else {
                    Vec::new()
                }
            })
            .collect();
        let knowns = loop_knowns(plan);
        let widest = |f: fn(&Knowns, &crate::plan::Action) -> usize| {
            knowns
                .iter()
                .zip(&plan.actions)
                .filter_map(|(k, a)| k.as_ref().map(|k| f(k, a)))
                .max()
                .unwrap_or(0)
        };
        let (seed, out) = (
            vec![0.0; widest(|k, _| k.vrs.len())],
            vec![0.0; widest(|_, a| a.vrs.len())],
        );
        Exchanger {
            buffers,
            knowns,
            sens: vec![0.0; plan.slots.len()],
            seed,
            out,
            rows: true,
            rows_at: f64::NAN,
            values: vec![0.0; plan.slots.len()],
            texts,
            solvers: plan
                .loops
                .iter()
                .map(|b| LoopSolver::new(b.tears.len()))
                .collect(),
            held: Vec::new(),
        }
    }

    /// One exchange at time `t` following `plan` (built with this
    /// exchanger), the actions `pass` selects. `busy` is set to the
    /// instance being called, plus one. An algebraic loop's block is
    /// repeated until its torn outputs agree ([`crate::loops`]).
    pub fn run(
        &mut self,
        plan: &Plan,
        slaves: &mut [Slave],
        t: f64,
        pass: Pass,
        busy: &AtomicUsize,
    ) -> Result<(), RunError> {
        let mut i = 0;
        while i < plan.actions.len() {
            match plan.loops.iter().position(|b| b.start == i) {
                Some(l) if pass == Pass::All && plan.loops[l].start < plan.loops[l].end => {
                    self.solve(plan, l, slaves, t, busy)?;
                    i = plan.loops[l].end;
                }
                _ => {
                    let a = &plan.actions[i];
                    let set = a.kind == ActionKind::Set;
                    let wanted = match pass {
                        Pass::All => true,
                        Pass::OutputsOnly => !set,
                        Pass::Reads => !set && !a.probes,
                        Pass::Writes => set || a.probes,
                        Pass::RecordOnly => a.record_only,
                    } && (self.rows || !a.record_only);
                    if wanted {
                        self.act(plan, i, slaves, t, busy)?;
                    }
                    i += 1;
                }
            }
        }
        if pass != Pass::Reads {
            self.rows_at = if self.rows { t } else { f64::NAN };
        }
        Ok(())
    }

    /// Make the record-only slots hold their values at `t` for a row: read
    /// now unless the exchange at `t` read them.
    pub fn record_reads_at(
        &mut self,
        plan: &Plan,
        slaves: &mut [Slave],
        t: f64,
        busy: &AtomicUsize,
    ) -> Result<(), RunError> {
        if self.rows_at == t {
            return Ok(());
        }
        self.rows = true;
        self.run(plan, slaves, t, Pass::RecordOnly, busy)
    }

    /// Solve loop `l` of the plan: its torn outputs' slots hold the first
    /// guess (read just before its block).
    fn solve(
        &mut self,
        plan: &Plan,
        l: usize,
        slaves: &mut [Slave],
        t: f64,
        busy: &AtomicUsize,
    ) -> Result<(), RunError> {
        let b = &plan.loops[l];
        // Taken out for the solve (no allocation: its buffers move).
        let mut solver = std::mem::take(&mut self.solvers[l]);
        for (x, &s) in solver.guess_mut().iter_mut().zip(&b.tears) {
            *x = self.values[s];
        }
        let exact = b.real
            && plan.actions[b.start..b.end]
                .iter()
                .filter(|a| a.kind == ActionKind::Get)
                .all(|a| slaves[a.inst].provides_directional_derivatives());
        let r = solver.solve_with(&b.settings, b.real, |request| match request {
            Request::Evaluate { x, g } => {
                for (v, &s) in x.iter().zip(&b.tears) {
                    self.values[s] = *v;
                }
                for i in b.start..b.end {
                    self.act(plan, i, slaves, t, busy)?;
                }
                for (v, &s) in g.iter_mut().zip(&b.tears) {
                    *v = self.values[s];
                }
                Ok(true)
            }
            Request::Jacobian(jac) if exact => {
                self.loop_jacobian(plan, l, slaves, t, busy, jac)?;
                Ok(true)
            }
            Request::Jacobian(_) => Ok(false),
        });
        self.solvers[l] = solver;
        match r {
            Ok(_) => Ok(()),
            Err(Failure::Eval(e)) => Err(e),
            Err(Failure::NotConverged(n)) => Err(RunError {
                instance: "(master)".into(),
                call: "algebraic loop",
                time: t,
                problem: format!(
                    "the algebraic loop through {} did not converge in {} iterations: \
                     |residual| {:.3e} at {} (tolerance {:e}, method {}; [loops] tolerance, \
                     max_iterations and method tune it)",
                    plan.describe_loop(b),
                    n.iterations,
                    n.residual,
                    plan.slots[b.tears[n.worst]].name,
                    b.settings.tolerance,
                    b.settings.method.name()
                ),
                log: Vec::new(),
            }),
        }
    }

    /// The Jacobian of loop `l`'s map G (torn outputs in, torn outputs
    /// out; row-major) at the inputs last set, from its FMUs' directional
    /// derivatives: for each tear, its unit seed carried through the loop's
    /// actions in their order — a Set passes its source slot's derivative
    /// (times the connection's gain) to the input, a Get asks its FMU
    /// ∂outputs/∂inputs · (those inputs' derivatives) — the chain rule along
    /// the evaluation that [`Exchanger::solve`] repeats. One call per Get
    /// and tear instead of one loop evaluation per tear.
    fn loop_jacobian(
        &mut self,
        plan: &Plan,
        l: usize,
        slaves: &mut [Slave],
        t: f64,
        busy: &AtomicUsize,
        jac: &mut [f64],
    ) -> Result<(), RunError> {
        let b = &plan.loops[l];
        let n = b.tears.len();
        for j in 0..n {
            for i in b.start..b.end {
                for &s in &plan.actions[i].slots {
                    self.sens[s] = 0.0;
                }
            }
            for (k, &s) in b.tears.iter().enumerate() {
                self.sens[s] = if k == j { 1.0 } else { 0.0 };
            }
            for i in b.start..b.end {
                let a = &plan.actions[i];
                let Some(k) = &self.knowns[i] else {
                    continue;
                };
                let out = &mut self.out[..a.vrs.len()];
                if self.held.get(a.inst) == Some(&true) || k.vrs.is_empty() {
                    out.fill(0.0);
                } else {
                    let seed = &mut self.seed[..k.vrs.len()];
                    for (d, &(src, gain)) in seed.iter_mut().zip(&k.sources) {
                        *d = gain * self.sens[src];
                    }
                    busy.store(a.inst + 1, Ordering::Relaxed);
                    directional(
                        &mut slaves[a.inst],
                        (&a.vrs, &k.vrs, seed, out),
                        t,
                        "the algebraic loop's Jacobian",
                    )?;
                }
                for (&s, &d) in a.slots.iter().zip(out.iter()) {
                    self.sens[s] = d;
                }
            }
            for (r, &s) in b.tears.iter().enumerate() {
                jac[r * n + j] = self.sens[s];
            }
        }
        Ok(())
    }

    /// What each loop of the plan took so far.
    pub fn loop_stats(&self) -> Vec<LoopStats> {
        self.solvers.iter().map(|s| s.stats).collect()
    }

    /// Carry out action `i` of the plan.
    fn act(
        &mut self,
        plan: &Plan,
        i: usize,
        slaves: &mut [Slave],
        t: f64,
        busy: &AtomicUsize,
    ) -> Result<(), RunError> {
        let a = &plan.actions[i];
        if a.kind == ActionKind::Set && self.held.get(a.inst) == Some(&true) {
            return Ok(());
        }
        let buf = &mut self.buffers[i];
        busy.store(a.inst + 1, Ordering::Relaxed);
        let slave = &mut slaves[a.inst];
        let r = match (a.kind, a.ty) {
            (ActionKind::Get, BaseType::Real) => slave.get_real(&a.vrs, &mut buf.real, t),
            (ActionKind::Get, BaseType::Boolean) => slave.get_boolean(&a.vrs, &mut buf.int, t),
            (ActionKind::Get, BaseType::String) => {
                slave.get_strings(&a.vrs, &mut buf.ptrs, &mut buf.text, t)
            }
            (ActionKind::Get, BaseType::Enumeration) => {
                slave.get_enumeration(&a.vrs, &mut buf.int, t)
            }
            (ActionKind::Get, _) => slave.get_integer(&a.vrs, &mut buf.wide, t),
            (ActionKind::Set, BaseType::String) => {
                for (k, &src) in a.slots.iter().enumerate() {
                    buf.text[k].clear();
                    buf.text[k].extend_from_slice(&self.texts[src]);
                }
                slave.set_strings(&a.vrs, &buf.text, &mut buf.ptrs, t)
            }
            (ActionKind::Set, BaseType::Real) => {
                for (k, (b, &src)) in buf.real.iter_mut().zip(&a.slots).enumerate() {
                    let v = self.values[src];
                    *b = match a.transforms.get(k).copied().flatten() {
                        Some((gain, offset)) => gain * v + offset,
                        None => v,
                    };
                }
                slave.set_real(&a.vrs, &buf.real, t)
            }
            (ActionKind::Set, BaseType::Integer) => {
                // Integer slots hold whole numbers of at most 2^53.
                for (b, &src) in buf.wide.iter_mut().zip(&a.slots) {
                    *b = self.values[src] as i64;
                }
                slave.set_integer(&a.vrs, &buf.wide, t)
            }
            (ActionKind::Set, ty) => {
                for (b, &src) in buf.int.iter_mut().zip(&a.slots) {
                    *b = self.values[src] as i32;
                }
                match ty {
                    BaseType::Boolean => slave.set_boolean(&a.vrs, &buf.int, t),
                    BaseType::Enumeration => slave.set_enumeration(&a.vrs, &buf.int, t),
                    _ => unreachable!("Integers are set above"),
                }
            }
        };
        if let Err(e) = r {
            let what = if a.kind == ActionKind::Set {
                a.targets.join(", ")
            } else {
                a.slots
                    .iter()
                    .map(|&s| plan.slots[s].name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            return Err(call_error(
                &slaves[a.inst],
                e,
                format!("returned {} ({what})", e.status_name()),
            ));
        }
        if a.kind == ActionKind::Get {
            for (k, &slot) in a.slots.iter().enumerate() {
                let v = match a.ty {
                    BaseType::Real => buf.real[k],
                    BaseType::String => {
                        let dst = &mut self.texts[slot];
                        dst.clear();
                        dst.extend_from_slice(&buf.text[k]);
                        continue;
                    }
                    BaseType::Integer => {
                        let i = buf.wide[k];
                        // An f64 slot holds integers exactly up to 2^53.
                        if i.unsigned_abs() > 1 << 53 {
                            let call = slaves[a.inst].call_name("fmi2GetInteger", "fmi3GetInt64");
                            let e = CallError::refused(call, t, "an integer beyond 2^53");
                            let name = &plan.slots[slot].name;
                            return Err(call_error(
                                &slaves[a.inst],
                                e,
                                format!(
                                    "returned {name} = {i}, beyond 2^53, which the master's \
                                     exchange cannot hold exactly"
                                ),
                            ));
                        }
                        i as f64
                    }
                    _ => f64::from(buf.int[k]),
                };
                if !v.is_finite() {
                    let call = slaves[a.inst].call_name("fmi2GetReal", "fmi3GetFloat64");
                    let e = CallError::refused(call, t, "a non-finite value");
                    let name = &plan.slots[slot].name;
                    return Err(call_error(
                        &slaves[a.inst],
                        e,
                        format!("returned a non-finite output {name} = {v}"),
                    ));
                }
                self.values[slot] = v;
            }
        }

        Ok(())
    }
}
