//! Input extrapolation (scenario `input_extrapolation = "linear"`): after
//! the values of a communication point are exchanged, the first time
//! derivatives of the connected Real outputs are read where the source FMU
//! gives them (`maxOutputDerivativeOrder` ≥ 1: `fmi2GetRealOutputDerivatives`,
//! `fmi3GetOutputDerivatives`) and set on the inputs they feed where the
//! target interpolates (FMI 2.0 `canInterpolateInputs`:
//! `fmi2SetRealInputDerivatives`), so that the target's step sees the ramp
//! `u + u̇ (t − t_k)` instead of a held value. Every other connection holds.
//!
//! The derivatives are exchanged in the plan's order, after all values:
//! an output's derivative may depend on the FMU's inputs (the plant's
//! accelerations on the torques just set) and on its input derivatives
//! (the controller's torque rate on the measurement's rates), and in
//! dependency order both are set before it is read. An algebraic loop's
//! derivatives are not iterated: a torn output's derivative is read once,
//! after its loop converged.

use std::sync::atomic::{AtomicUsize, Ordering};

use model_description::BaseType;

use crate::error::RunError;
use crate::exchange::call_error;
use crate::fmu::slave::{CallError, Slave};
use crate::plan::{ActionKind, Plan};

/// One batched derivative call.
#[derive(Debug, Clone)]
struct RateAction {
    kind: ActionKind,
    inst: usize,
    vrs: Vec<u32>,
    /// Get: the slots whose rates are read; Set: the source slots.
    slots: Vec<usize>,
    /// Set: per input, its connection's gain (a linear transformation's
    /// offset has no rate).
    gains: Vec<f64>,
    /// `instance.variable` of each input (Set) or output (Get), for error
    /// messages.
    targets: Vec<String>,
    buf: Vec<f64>,
}

impl RateAction {
    fn new(kind: ActionKind, inst: usize) -> RateAction {
        RateAction {
            kind,
            inst,
            vrs: Vec::new(),
            slots: Vec::new(),
            gains: Vec::new(),
            targets: Vec::new(),
            buf: Vec::new(),
        }
    }
}

/// Which derivative calls an exchange makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RatePass {
    /// Gauss–Seidel: reads and writes in the plan's order.
    All,
    /// Jacobi's first half: every read.
    Reads,
    /// Jacobi's second half: every write.
    Writes,
}

/// The derivative exchange of a plan and the rates it holds (one per slot).
#[derive(Debug, Clone)]
pub struct Extrapolator {
    actions: Vec<RateAction>,
    rates: Vec<f64>,
    /// Per slot: its rate is read (it feeds a ramp).
    used: Vec<bool>,
    /// The connections that ramp, `source -> target` (for the run log).
    pub ramps: Vec<String>,
}

/// What each instance can do, for [`Extrapolator::new`].
pub struct Capability {
    /// A Co-Simulation instance whose FMU gives first output derivatives.
    pub gives: bool,
    /// A Co-Simulation instance whose FMU interpolates its Real inputs.
    pub takes: bool,
    /// It steps at every base step (a multi-rate instance's outputs are
    /// of its own last step, so its connections hold).
    pub every_step: bool,
}

impl Extrapolator {
    /// The derivative exchange of `plan`: `direct(inst, vr)` says whether a
    /// value reference reaches the FMU as it is (not an FMI 3.0 array
    /// element or a converted type). `None` when no connection ramps.
    pub fn new(
        plan: &Plan,
        caps: &[Capability],
        direct: impl Fn(usize, u32) -> bool,
    ) -> Option<Extrapolator> {
        let source_ok = |slot: usize| {
            let s = &plan.slots[slot];
            let c = &caps[s.var.inst];
            s.ty == BaseType::Real && c.gives && c.every_step && direct(s.var.inst, s.vr)
        };
        let mut used = vec![false; plan.slots.len()];
        let mut ramps = Vec::new();
        // The writes, by the index of the plan's Set they follow.
        let mut sets: Vec<Option<RateAction>> = plan
            .actions
            .iter()
            .map(|a| {
                if a.kind != ActionKind::Set || a.ty != BaseType::Real || !caps[a.inst].takes {
                    return None;
                }
                let mut act = RateAction::new(ActionKind::Set, a.inst);
                for (k, (&vr, &src)) in a.vrs.iter().zip(&a.slots).enumerate() {
                    if source_ok(src) && direct(a.inst, vr) {
                        used[src] = true;
                        act.vrs.push(vr);
                        act.slots.push(src);
                        let gain = a.transforms.get(k).copied().flatten().map_or(1.0, |t| t.0);
                        act.gains.push(gain);
                        act.targets.push(a.targets[k].clone());
                        ramps.push(format!("{} -> {}", plan.slots[src].name, a.targets[k]));
                    }
                }
                act.buf = vec![0.0; act.vrs.len()];
                (!act.vrs.is_empty()).then_some(act)
            })
            .collect();
        if ramps.is_empty() {
            return None;
        }
        // In the plan's order: a Get's derivatives where the Get is (of the
        // outputs some write needs), each write where its Set is.
        let mut ordered = Vec::new();
        for (a, set) in plan.actions.iter().zip(&mut sets) {
            if a.kind == ActionKind::Get && a.ty == BaseType::Real && !a.probes {
                let mut act = RateAction::new(ActionKind::Get, a.inst);
                for (&vr, &slot) in a.vrs.iter().zip(&a.slots) {
                    if used[slot] {
                        act.vrs.push(vr);
                        act.slots.push(slot);
                        act.targets.push(plan.slots[slot].name.clone());
                    }
                }
                if !act.vrs.is_empty() {
                    act.buf = vec![0.0; act.vrs.len()];
                    ordered.push(act);
                }
            }
            ordered.extend(set.take());
        }
        Some(Extrapolator {
            actions: ordered,
            rates: vec![0.0; plan.slots.len()],
            used,
            ramps,
        })
    }

    /// The rate of slot `s` as last read, if it feeds a ramp.
    pub fn rate(&self, s: usize) -> Option<f64> {
        self.used[s].then(|| self.rates[s])
    }

    /// The derivative exchange at `t`; a Set on an instance that `held`
    /// marks (between steps of its own) is skipped.
    pub fn run(
        &mut self,
        slaves: &mut [Slave],
        t: f64,
        pass: RatePass,
        held: &[bool],
        busy: &AtomicUsize,
    ) -> Result<(), RunError> {
        for a in &mut self.actions {
            let get = a.kind == ActionKind::Get;
            let wanted = match pass {
                RatePass::All => true,
                RatePass::Reads => get,
                RatePass::Writes => !get,
            };
            if !wanted || (!get && held.get(a.inst) == Some(&true)) {
                continue;
            }
            busy.store(a.inst + 1, Ordering::Relaxed);
            let slave = &mut slaves[a.inst];
            let r = if get {
                slave.get_output_derivatives(&a.vrs, &mut a.buf, t)
            } else {
                for ((b, &src), g) in a.buf.iter_mut().zip(&a.slots).zip(&a.gains) {
                    *b = g * self.rates[src];
                }
                slave.set_input_derivatives(&a.vrs, &a.buf, t)
            };
            if let Err(e) = r {
                return Err(call_error(
                    slave,
                    e,
                    format!(
                        "returned {} (the derivatives of {})",
                        e.status_name(),
                        a.targets.join(", ")
                    ),
                ));
            }
            if get {
                for (k, (&v, &slot)) in a.buf.iter().zip(&a.slots).enumerate() {
                    if !v.is_finite() {
                        let e = CallError::refused(
                            slave.call_name(
                                "fmi2GetRealOutputDerivatives",
                                "fmi3GetOutputDerivatives",
                            ),
                            t,
                            "a non-finite derivative",
                        );
                        return Err(call_error(
                            slave,
                            e,
                            format!("returned a non-finite derivative of {} = {v}", a.targets[k]),
                        ));
                    }
                    self.rates[slot] = v;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::tests::{conn, instances, md};

    /// The paper's loop: the plant's measurement rates are read before the
    /// controller's are set, the controller's torque rates after, and the
    /// plant's torque rates last — the plan's order; a gain scales a rate;
    /// an instance that cannot take or give rates holds.
    #[test]
    fn rates_follow_the_plan_and_only_where_both_ends_can() {
        let plant = md(&["tau"], &[("x", Some(&[])), ("v", Some(&[]))]);
        let ctrl = md(&["x", "v"], &[("tau", None)]);
        let mds = [("plant", &plant), ("ctrl", &ctrl)];
        let mut conns = vec![
            conn(&mds, "plant.x", "ctrl.x"),
            conn(&mds, "plant.v", "ctrl.v"),
            conn(&mds, "ctrl.tau", "plant.tau"),
        ];
        conns[2].transform = Some((2.0, 1.0));
        let plan = crate::plan::plan(&instances(&mds), &conns).unwrap();
        let both = |gives, takes| Capability {
            gives,
            takes,
            every_step: true,
        };
        let x = Extrapolator::new(&plan, &[both(true, true), both(true, true)], |_, _| true)
            .expect("ramps");
        let order: Vec<(ActionKind, usize, usize)> = x
            .actions
            .iter()
            .map(|a| (a.kind, a.inst, a.vrs.len()))
            .collect();
        use ActionKind::{Get, Set};
        assert_eq!(order, [(Get, 0, 2), (Set, 1, 2), (Get, 1, 1), (Set, 0, 1)]);
        assert_eq!(x.actions[3].gains, [2.0]);
        assert_eq!(x.ramps.len(), 3);
        // A controller that takes no rates: only the torques ramp.
        let x = Extrapolator::new(&plan, &[both(true, true), both(true, false)], |_, _| true)
            .expect("ramps");
        assert_eq!(x.ramps, ["ctrl.tau -> plant.tau"]);
        // A plant that steps every other base step gives none (its
        // outputs are of its own last step), but takes the torques' rates.
        let slow = Capability {
            every_step: false,
            ..both(true, true)
        };
        let x = Extrapolator::new(&plan, &[slow, both(true, true)], |_, _| true).expect("ramps");
        assert_eq!(x.ramps, ["ctrl.tau -> plant.tau"]);
        assert!(
            Extrapolator::new(&plan, &[both(true, true), both(false, false)], |_, _| true)
                .is_none()
        );
        // A value reference the view translates is left out.
        assert!(
            Extrapolator::new(&plan, &[both(true, true), both(true, true)], |_, _| false).is_none()
        );
    }
}
