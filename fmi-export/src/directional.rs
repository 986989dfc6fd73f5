//! Directional derivatives (FMI 2.0 §3.2.2 `fmi2GetDirectionalDerivative`,
//! FMI 3.0 §2.2.11 `fmi3GetDirectionalDerivative`), computed by the
//! model's [`FmuModel::tangent`] on a seed: a copy of the model whose
//! continuous states and Real inputs hold the seed of the knowns, written
//! and read through the table's own accessors. Which field is which
//! variable is thus said once, in the table; this module only checks the
//! value references and moves the numbers. An FMI 3.0 state array (and
//! its derivative array) stands for all its elements, row by row, one
//! seed or sensitivity each, as fmi3GetFloat64 counts them.

use model_description::{BaseType, Causality};

use crate::ffi::fmi2Status;
use crate::instance::{CallResult, Instance};
use crate::model::{Context, FmuModel, Interface, Wanted};
use crate::phase::Phase;
use crate::seed::{Scratch, Slot};
use crate::table::{Access, Var};

impl<M: FmuModel> Instance<M> {
    /// The slots of one value reference: a scalar Real that `ok` accepts,
    /// or (FMI 3.0) every element of a state array (`derivative`: of its
    /// derivative array), which Model Exchange alone has as knowns and
    /// unknowns.
    fn slots(
        &self,
        vr: u32,
        role: &str,
        derivative: bool,
        ok: impl Fn(&Var<M>) -> Result<(), String>,
        out: &mut Vec<Slot<M>>,
    ) -> Result<(), String> {
        let table = M::table();
        if self.fmi3 {
            if let Some((k, is_der)) = table.array_by_vr3(vr) {
                let a = &table.arrays[k];
                if is_der != derivative || self.interface != Interface::ModelExchange {
                    return Err(format!(
                        "{role} vr {vr} is the array {}{}: {}",
                        if is_der { "der of " } else { "" },
                        a.name,
                        if derivative {
                            "the unknowns are outputs and (Model Exchange) state derivatives"
                        } else {
                            "the knowns are inputs and (Model Exchange) states"
                        }
                    ));
                }
                let (rows, cols) = table.array_shape(k, &self.model);
                for i in 0..rows {
                    for j in 0..cols {
                        out.push(Slot::Element(a, i, j));
                    }
                }
                return Ok(());
            }
        }
        let v = self.var3(vr)?;
        if v.base_type() != BaseType::Real {
            return Err(format!("{role} {} (vr {vr}) is not a Real", v.name));
        }
        ok(v)?;
        out.push(Slot::Var(v));
        Ok(())
    }

    fn known_ok(&self, v: &Var<M>) -> Result<(), String> {
        let me = self.interface == Interface::ModelExchange;
        if (me && v.state.is_some()) || v.causality == Causality::Input {
            return Ok(());
        }
        Err(format!(
            "known {} (vr {}) is neither a Real input{}",
            v.name,
            v.value_reference,
            if me {
                " nor a continuous state"
            } else {
                " (in Co-Simulation the knowns are the inputs)"
            }
        ))
    }

    fn unknown_ok(&self, v: &Var<M>) -> Result<(), String> {
        let me = self.interface == Interface::ModelExchange;
        if v.causality == Causality::Output || (me && v.is_derivative()) {
            return Ok(());
        }
        Err(format!(
            "unknown {} (vr {}) is neither an output{}",
            v.name,
            v.value_reference,
            if me { " nor a state derivative" } else { "" }
        ))
    }

    /// The directional derivative of the `unknowns` (outputs, and state
    /// derivatives in Model Exchange) along `seed` over the `knowns`
    /// (Real inputs, and continuous states in Model Exchange) at the
    /// current time, states and inputs, into `out`. Every argument is
    /// checked before anything is computed; after initialization only
    /// (the initial unknowns of Initialization Mode are not offered).
    /// `seed` and `out` hold one value per scalar (an FMI 3.0 array: one
    /// per element).
    pub(crate) fn directional_derivative(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> CallResult {
        if !M::table().directional_derivatives {
            return Err(
                "this FMU provides no directional derivatives (its description \
                        says so)"
                    .into(),
            );
        }
        if self.phase == Phase::InitializationMode {
            return Err(
                "directional derivatives are given after initialization (the \
                        initial unknowns of Initialization Mode are not offered)"
                    .into(),
            );
        }
        // The slot lists are the instance's, reused from call to call (an
        // implicit solver's Jacobian makes one call per column).
        let mut scratch = std::mem::take(&mut self.tangent_scratch);
        let r = self.directional_in(unknowns, knowns, seed, out, &mut scratch);
        self.tangent_scratch = scratch;
        r
    }

    fn directional_in(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
        scratch: &mut Scratch<M>,
    ) -> CallResult {
        let Scratch {
            unknown,
            known,
            sorted,
        } = scratch;
        unknown.clear();
        known.clear();
        for &vr in unknowns {
            self.slots(vr, "unknown", true, |v| self.unknown_ok(v), unknown)?;
        }
        for &vr in knowns {
            self.slots(vr, "known", false, |v| self.known_ok(v), known)?;
        }
        let (unknown, known) = (&*unknown, &*known);
        if (known.len(), unknown.len()) != (seed.len(), out.len()) {
            return Err(format!(
                "{} seeds and {} results for knowns of {} values and unknowns of {} (an \
                 array counts its elements)",
                seed.len(),
                out.len(),
                known.len(),
                unknown.len()
            ));
        }
        if let Some(k) = seed.iter().position(|x| !x.is_finite()) {
            return Err(format!(
                "seed [{k}] = {} (of {}) is not finite",
                seed[k],
                known[k].name()
            ));
        }
        if self.interface == Interface::ModelExchange {
            self.refresh_derivatives();
        } else {
            self.refresh_outputs();
        }
        // The seed: a copy of the model with every state and Real input
        // at zero (Co-Simulation's states too: they are no knowns there),
        // then the seeded knowns (a known named twice gets the sum). The
        // copy is made once and kept while the state vector keeps its size
        // (a model reads only the knowns from it, and the layer reads only
        // the unknowns asked for: its other fields may be an earlier
        // point's).
        let table = M::table();
        let mut tangent = match self.tangent_seed.take() {
            Some(t) if table.runtime_state_count(&t) == table.runtime_state_count(&self.model) => t,
            _ => self.model.clone(),
        };
        Self::states_of(&mut tangent, |m, _, s| {
            s.set(m, 0.0);
            Ok(())
        })?;
        for v in &table.vars {
            if v.causality == Causality::Input {
                write(v, &mut tangent, 0.0);
            }
        }
        let same = |a: &Slot<M>, b: &Slot<M>| match (a, b) {
            (Slot::Var(x), Slot::Var(y)) => std::ptr::eq(*x, *y),
            (Slot::Element(x, i, j), Slot::Element(y, k, l)) => {
                std::ptr::eq(*x, *y) && (i, j) == (k, l)
            }
            _ => false,
        };
        // Duplicates (rare) are summed; without them each seed is written
        // as it comes (no quadratic search on the Jacobian's path).
        sorted.clear();
        sorted.extend_from_slice(knowns);
        sorted.sort_unstable();
        let twice = sorted.windows(2).any(|w| w[0] == w[1]);
        for (i, k) in known.iter().enumerate() {
            let x = if twice {
                if known[..i].iter().any(|e| same(e, k)) {
                    continue;
                }
                known[i..]
                    .iter()
                    .zip(&seed[i..])
                    .filter(|(e, _)| same(e, k))
                    .map(|(_, x)| x)
                    .sum()
            } else {
                seed[i]
            };
            match *k {
                Slot::Var(v) => match &v.state {
                    Some(set) if self.interface == Interface::ModelExchange => {
                        set.write(&mut tangent, x)
                    }
                    _ => write(v, &mut tangent, x),
                },
                Slot::Element(a, i, j) => (a.set)(&mut tangent, (a.key)(i, j), x),
            }
        }
        let ctx = Context {
            logger: &self.logger,
            interface: self.interface,
        };
        let wanted = Wanted {
            outputs: unknown
                .iter()
                .any(|u| matches!(u, Slot::Var(v) if v.causality == Causality::Output)),
            derivatives: unknown.iter().any(|u| match u {
                Slot::Var(v) => v.is_derivative(),
                Slot::Element(..) => true,
            }),
        };
        let computed = self.model.tangent(&ctx, self.time, &mut tangent, wanted);
        if computed.is_ok() {
            for (o, u) in out.iter_mut().zip(unknown) {
                *o = match *u {
                    Slot::Var(v) => read(v, &tangent),
                    Slot::Element(a, i, j) => (a.rate)(&tangent, (a.key)(i, j)),
                };
            }
        }
        self.tangent_seed = Some(tangent);
        computed.map_err(|e| e.0)?;
        if let Some(k) = out.iter().position(|x| !x.is_finite()) {
            return Err(format!(
                "the derivative of {} at t = {} is {}",
                unknown[k].name(),
                self.time,
                out[k]
            ));
        }
        Ok(fmi2Status::OK)
    }
}

/// An unknown's value in the tangent, through its getter.
fn read<M>(v: &Var<M>, m: &M) -> f64 {
    match &v.access {
        Access::Real { get, .. } => get.read(m),
        _ => 0.0,
    }
}

fn write<M>(v: &Var<M>, m: &mut M, x: f64) {
    if let Access::Real { set: Some(set), .. } = &v.access {
        set.write(m, x);
    }
}
