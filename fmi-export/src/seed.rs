//! What a directional derivative's call lists (`directional`): the slots
//! of its knowns and unknowns, and the buffers the instance keeps for
//! them between calls.

use crate::table::{ArrayVar, Var};

/// The buffers of a call, kept by the instance between calls.
pub(crate) struct Scratch<M: 'static> {
    pub(crate) unknown: Vec<Slot<M>>,
    pub(crate) known: Vec<Slot<M>>,
    pub(crate) sorted: Vec<u32>,
}

impl<M> Default for Scratch<M> {
    fn default() -> Self {
        Scratch {
            unknown: Vec::new(),
            known: Vec::new(),
            sorted: Vec::new(),
        }
    }
}

/// One value of the seed or of the result.
pub(crate) enum Slot<M: 'static> {
    /// A continuous state (Model Exchange), or a Real input, or (as an
    /// unknown) an output or a state derivative: through the variable.
    Var(&'static Var<M>),
    /// Element (i, j) of a state array (FMI 3.0), the state itself as a
    /// known, its derivative as an unknown.
    Element(&'static ArrayVar<M>, usize, usize),
}

impl<M> Slot<M> {
    pub(crate) fn name(&self) -> String {
        match self {
            Slot::Var(v) => v.name.to_string(),
            Slot::Element(a, i, j) => format!("{}[{},{}]", a.name, i + 1, j + 1),
        }
    }
}
