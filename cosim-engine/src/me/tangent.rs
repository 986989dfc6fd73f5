//! A group's Jacobian-vector products from its members' directional
//! derivatives (`fmi2GetDirectionalDerivative`,
//! `fmi3GetDirectionalDerivative`), where every member provides them: the
//! implicit solvers' Jacobian exact, one call per member and exchange Get
//! for each product in place of a right-hand side at a shifted point.
//!
//! The seed v of the stacked states is carried through the group's
//! exchange in its order (the chain rule along the plan, as the
//! algebraic-loop Jacobian of `exchange` carries a tear's): a Get turns its
//! FMU's state seed and the seeds of the inputs set on it so far into its
//! outputs' (slots'), a connection passes a slot's seed on times its gain,
//! and at the end each member turns its states' and inputs' seeds into its
//! derivatives'. Inputs from outside the group and from signal tables do
//! not move with the states (seed zero). A group whose exchange has an
//! algebraic loop keeps finite differences (the loop's tangent would need
//! a linear solve of its own).

use std::sync::atomic::{AtomicUsize, Ordering};

use crate::error::RunError;
use crate::exchange::directional;
use crate::fmu::slave::Slave;
use crate::plan::{ActionKind, Plan};
use model_description::BaseType;

/// An input of a member set by the group's exchange: its value
/// reference, the slot it is set from and the connection's gain.
#[derive(Debug, Clone, Copy)]
struct Fed {
    vr: u32,
    slot: usize,
    gain: f64,
}

/// A member's part of the product.
#[derive(Debug, Clone)]
struct MemberVrs {
    inst: usize,
    /// Offset of its states in the stacked vector.
    off: usize,
    states: Vec<u32>,
    ders: Vec<u32>,
    /// Every Real input the exchange sets on it.
    fed: Vec<Fed>,
    /// For a linearization: its inputs from outside the group (seeded
    /// directly) and its outputs (read), set by [`Tangents::linear`].
    free: Vec<u32>,
    outs: Vec<u32>,
}

/// A Get of Reals the exchange feeds inputs from: the member it reads,
/// and the inputs set on that member before it.
#[derive(Debug, Clone)]
struct GetStep {
    action: usize,
    member: usize,
    fed: Vec<Fed>,
}

/// The plan of the products and their scratch (sized once: no
/// allocation per product).
#[derive(Debug, Clone)]
pub(super) struct Tangents {
    members: Vec<MemberVrs>,
    gets: Vec<GetStep>,
    /// Per slot of the plan: its seed in the running product.
    sens: Vec<f64>,
    knowns: Vec<u32>,
    seed: Vec<f64>,
    out: Vec<f64>,
    /// Directional-derivative calls made.
    pub calls: u64,
}

impl Tangents {
    /// The products' plan, if every member provides directional
    /// derivatives of scalar states and the exchange has no algebraic loop.
    /// `members`: each member's instance, number of states and their
    /// offset in the stacked vector.
    pub(super) fn new(
        members: &[(usize, usize, usize)],
        plan: &Plan,
        slaves: &[Slave],
    ) -> Option<Tangents> {
        if !plan.loops.is_empty() || members.is_empty() {
            return None;
        }
        let mut out = Vec::with_capacity(members.len());
        for &(inst, nx, off) in members {
            let s = &slaves[inst];
            if !s.provides_directional_derivatives() {
                return None;
            }
            let (states, ders) = s.state_value_references()?;
            if states.len() != nx {
                return None;
            }
            out.push(MemberVrs {
                inst,
                off,
                states,
                ders,
                fed: Vec::new(),
                free: Vec::new(),
                outs: Vec::new(),
            });
        }
        let member_of = |inst: usize| out.iter().position(|m| m.inst == inst);
        let mut gets = Vec::new();
        let mut fed: Vec<Vec<Fed>> = vec![Vec::new(); out.len()];
        for (i, a) in plan.actions.iter().enumerate() {
            if a.ty != BaseType::Real {
                continue;
            }
            let Some(k) = member_of(a.inst) else {
                continue;
            };
            match a.kind {
                ActionKind::Set => {
                    for (j, (&vr, &slot)) in a.vrs.iter().zip(&a.slots).enumerate() {
                        let gain = a.gain(j);
                        fed[k].retain(|f| f.vr != vr);
                        fed[k].push(Fed { vr, slot, gain });
                    }
                }
                ActionKind::Get if !a.probes && !a.record_only => gets.push(GetStep {
                    action: i,
                    member: k,
                    fed: fed[k].clone(),
                }),
                ActionKind::Get => {}
            }
        }
        for (m, f) in out.iter_mut().zip(fed) {
            m.fed = f;
        }
        let widest = out
            .iter()
            .map(|m| m.states.len() + m.fed.len())
            .max()
            .unwrap_or(0);
        let longest = plan
            .actions
            .iter()
            .map(|a| a.vrs.len())
            .chain(out.iter().map(|m| m.ders.len()))
            .max()
            .unwrap_or(0);
        Some(Tangents {
            members: out,
            gets,
            sens: vec![0.0; plan.slots.len()],
            knowns: Vec::with_capacity(widest),
            seed: Vec::with_capacity(widest),
            out: vec![0.0; longest],
            calls: 0,
        })
    }

    /// Fill `knowns` and `seed` with member `k`'s states (seeded from `v`)
    /// and the inputs `fed` (seeded from the slots), and its free inputs
    /// seeded from `du` (its part, in [`Tangents::linear`]'s order).
    fn knowns_of(&mut self, k: usize, fed: Option<&[Fed]>, v: &[f64], du: Option<&[f64]>) {
        let m = &self.members[k];
        let fed = fed.unwrap_or(&m.fed);
        self.knowns.clear();
        self.seed.clear();
        self.knowns.extend_from_slice(&m.states);
        self.seed
            .extend_from_slice(&v[m.off..m.off + m.states.len()]);
        for f in fed {
            self.knowns.push(f.vr);
            self.seed.push(f.gain * self.sens[f.slot]);
        }
        if let Some(du) = du {
            self.knowns.extend_from_slice(&m.free);
            self.seed.extend_from_slice(du);
        }
    }

    /// Prepare [`Tangents::linear_mul`]: each member's free inputs and
    /// its outputs (value references, in member order).
    pub(super) fn linear(&mut self, free: Vec<Vec<u32>>, outs: Vec<Vec<u32>>) {
        for ((m, f), o) in self.members.iter_mut().zip(free).zip(outs) {
            m.free = f;
            m.outs = o;
        }
        let widest = self
            .members
            .iter()
            .map(|m| m.states.len() + m.fed.len() + m.free.len())
            .max()
            .unwrap_or(0);
        let longest = self.members.iter().map(|m| m.outs.len()).max().unwrap_or(0);
        self.knowns.reserve(widest);
        self.seed.reserve(widest);
        if self.out.len() < longest {
            self.out.resize(longest, 0.0);
        }
    }

    /// The linearization's product: the states moving by `v`, the free
    /// inputs by `du` (stacked by member), into the derivatives' `out`
    /// and the outputs' `y` (stacked by member) — A v + B du and
    /// C v + D du.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn linear_mul(
        &mut self,
        plan: &Plan,
        slaves: &mut [Slave],
        t: f64,
        (v, du): (&[f64], &[f64]),
        (out, y): (&mut [f64], &mut [f64]),
        busy: &AtomicUsize,
    ) -> Result<(), RunError> {
        self.products(plan, slaves, t, v, Some(du), out, busy)?;
        let (mut uoff, mut yoff) = (0, 0);
        for k in 0..self.members.len() {
            let nu = self.members[k].free.len();
            self.knowns_of(k, None, v, Some(&du[uoff..uoff + nu]));
            uoff += nu;
            let outs = std::mem::take(&mut self.members[k].outs);
            let n = outs.len();
            let r = self.call(slaves, k, &outs, n, t, busy, "the linearization (outputs)");
            self.members[k].outs = outs;
            r?;
            y[yoff..yoff + n].copy_from_slice(&self.out[..n]);
            yoff += n;
        }
        Ok(())
    }

    /// J·v at the point the members are at (states, time and the group's
    /// exchange done there), into `out` (the stacked derivatives' seeds).
    pub(super) fn jac_mul(
        &mut self,
        plan: &Plan,
        slaves: &mut [Slave],
        t: f64,
        v: &[f64],
        out: &mut [f64],
        busy: &AtomicUsize,
    ) -> Result<(), RunError> {
        self.products(plan, slaves, t, v, None, out, busy)
    }

    /// The pass of [`Tangents::jac_mul`], the free inputs seeded from
    /// `du` where given (stacked by member).
    #[allow(clippy::too_many_arguments)]
    fn products(
        &mut self,
        plan: &Plan,
        slaves: &mut [Slave],
        t: f64,
        v: &[f64],
        du: Option<&[f64]>,
        out: &mut [f64],
        busy: &AtomicUsize,
    ) -> Result<(), RunError> {
        // Each member's part of `du`.
        let part = |members: &[MemberVrs], k: usize| {
            du.map(|du| {
                let off: usize = members[..k].iter().map(|m| m.free.len()).sum();
                &du[off..off + members[k].free.len()]
            })
        };
        self.sens.fill(0.0);
        for g in 0..self.gets.len() {
            let (action, k) = (self.gets[g].action, self.gets[g].member);
            let fed = std::mem::take(&mut self.gets[g].fed);
            let dk = part(&self.members, k);
            self.knowns_of(k, Some(&fed), v, dk);
            self.gets[g].fed = fed;
            let a = &plan.actions[action];
            let n = a.vrs.len();
            self.call(
                slaves,
                k,
                &a.vrs,
                n,
                t,
                busy,
                "the integrator's Jacobian (outputs)",
            )?;
            for (&slot, &d) in a.slots.iter().zip(&self.out[..n]) {
                self.sens[slot] = d;
            }
        }
        for k in 0..self.members.len() {
            let dk = part(&self.members, k);
            self.knowns_of(k, None, v, dk);
            let ders = std::mem::take(&mut self.members[k].ders);
            let r = self.call(
                slaves,
                k,
                &ders,
                ders.len(),
                t,
                busy,
                "the integrator's Jacobian (derivatives)",
            );
            let m = &mut self.members[k];
            m.ders = ders;
            r?;
            out[m.off..m.off + m.states.len()].copy_from_slice(&self.out[..m.states.len()]);
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn call(
        &mut self,
        slaves: &mut [Slave],
        k: usize,
        unknowns: &[u32],
        n: usize,
        t: f64,
        busy: &AtomicUsize,
        what: &str,
    ) -> Result<(), RunError> {
        // A zero seed moves nothing (the derivative is linear in it).
        if self.seed.iter().all(|&d| d == 0.0) {
            self.out[..n].fill(0.0);
            return Ok(());
        }
        let inst = self.members[k].inst;
        busy.store(inst + 1, Ordering::Relaxed);
        self.calls += 1;
        directional(
            &mut slaves[inst],
            (unknowns, &self.knowns, &self.seed, &mut self.out[..n]),
            t,
            what,
        )
    }
}
