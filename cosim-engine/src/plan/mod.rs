//! The exchange plan at a communication point, derived from the FMUs'
//! declared direct dependencies (ModelStructure/Outputs): Gauss–Seidel along
//! the dependency graph. An FMU's outputs are read only after the inputs
//! they depend on have been set; FMUs without feedthrough feed first; inputs
//! no output depends on are set last, before the step. A cycle of direct
//! feedthrough is an algebraic loop: its outputs form a block of actions
//! that the exchange repeats until the loop's torn outputs agree
//! ([`crate::loops`]); the unit tests are in `tests.rs`.

use std::collections::{BTreeSet, HashMap};

use crate::error::Result;
use crate::loops::{self, LoopBlock, LoopSettings};
use model_description::{BaseType, Causality, ModelDescription};

/// One instance as the planner sees it.
pub struct PlanInstance<'a> {
    pub name: &'a str,
    pub md: &'a ModelDescription,
    /// `direct_feedthrough` of the scenario: `Some(false)`, no output
    /// depends directly on an input; `Some(true)`, every output on every
    /// input; `None`, as ModelStructure declares.
    pub feedthrough: Option<bool>,
}

/// `instance.variable` resolved to indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VarRef {
    pub inst: usize,
    /// 0-based index into the instance's ModelVariables.
    pub var: usize,
}

/// A checked connection output → input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Connection {
    pub from: VarRef,
    pub to: VarRef,
    /// A Real connection's linear transformation, input = gain · output +
    /// offset (SSP's LinearTransformation, a unit conversion, or both), if
    /// it has one: without, the value passes as it is (bit for bit, the
    /// sign of a zero too).
    pub transform: Option<(f64, f64)>,
}

/// A value the master holds: one output of one instance, or a probe (any
/// other variable that is recorded, read after every exchange).
#[derive(Debug, Clone)]
pub struct Slot {
    pub var: VarRef,
    pub vr: u32,
    pub ty: BaseType,
    /// `instance.variable`.
    pub name: String,
    pub unit: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionKind {
    /// Read outputs into their slots.
    Get,
    /// Write inputs from the slots of their sources.
    Set,
}

/// One batched FMI call.
#[derive(Debug, Clone)]
pub struct Action {
    pub kind: ActionKind,
    pub inst: usize,
    pub ty: BaseType,
    pub vrs: Vec<u32>,
    /// Get: the slots written; Set: the source slots read.
    pub slots: Vec<usize>,
    /// Set: `instance.variable` of each input (for error messages).
    pub targets: Vec<String>,
    /// A Get of probes (after every Set of the exchange).
    pub probes: bool,
    /// A Get of outputs only recorded (no input reads them): carried out
    /// only at the exchanges of a recorded row ([`Plan::split_record_reads`]).
    pub record_only: bool,
    /// Set of Reals: per input, its connection's (gain, offset), if any
    /// (empty when no input of the action has one).
    pub transforms: Vec<Option<(f64, f64)>>,
}

impl Action {
    /// A Set's gain on its `j`th input (1 without a transform): what a
    /// derivative along the connection is multiplied by.
    pub fn gain(&self, j: usize) -> f64 {
        self.transforms
            .get(j)
            .copied()
            .flatten()
            .map_or(1.0, |(g, _)| g)
    }

    /// Keep the values whose flag in `keep` (one per value) is set: value
    /// references, slots and targets stay paired.
    fn keep(&mut self, keep: &[bool]) {
        retain_flagged(&mut self.vrs, keep);
        retain_flagged(&mut self.slots, keep);
        retain_flagged(&mut self.targets, keep);
    }
}

fn retain_flagged<T>(list: &mut Vec<T>, keep: &[bool]) {
    let mut k = keep.iter();
    list.retain(|_| *k.next().expect("one flag per value"));
}

/// Everything the stepping loop needs, computed once before the run.
#[derive(Debug, Clone)]
pub struct Plan {
    pub slots: Vec<Slot>,
    pub actions: Vec<Action>,
    /// The algebraic loops, each a block of `actions`.
    pub loops: Vec<LoopBlock>,
}

/// The inputs output `o` of `md` depends on directly (0-based indices);
/// no dependency information means all inputs.
fn output_dependencies(md: &ModelDescription, o: usize) -> Vec<usize> {
    let all_inputs = || {
        md.variables()
            .iter()
            .enumerate()
            .filter(|(_, v)| v.causality() == Causality::Input)
            .map(|(i, _)| i)
            .collect::<Vec<_>>()
    };
    let entry = md
        .model_structure
        .outputs()
        .iter()
        .find(|u| u.index as usize == o + 1);
    match entry.and_then(|u| u.dependencies.as_ref()) {
        Some(list) => list
            .0
            .iter()
            .map(|&i| i as usize - 1)
            .filter(|&i| md.variables()[i].causality() == Causality::Input)
            .collect(),
        None => all_inputs(),
    }
}

fn name_of(instances: &[PlanInstance], v: VarRef) -> String {
    format!(
        "{}.{}",
        instances[v.inst].name,
        instances[v.inst].md.variables()[v.var].name
    )
}

/// Build the plan for these instances and (already type-checked) connections.
pub fn plan(instances: &[PlanInstance], connections: &[Connection]) -> Result<Plan> {
    // Slots: every exchangeable output, instance by instance, in file order.
    let mut slots = Vec::new();
    let mut slot_of: HashMap<VarRef, usize> = HashMap::new();
    for (inst, pi) in instances.iter().enumerate() {
        for (var, v) in pi.md.variables().iter().enumerate() {
            let ty = v
                .base_type()
                .expect("checked when reading the model description");
            if v.causality() == Causality::Output {
                let r = VarRef { inst, var };
                slot_of.insert(r, slots.len());
                slots.push(Slot {
                    var: r,
                    vr: v.value_reference,
                    ty,
                    name: name_of(instances, r),
                    unit: v.unit().map(str::to_string),
                });
            }
        }
    }
    let source: HashMap<VarRef, usize> = connections
        .iter()
        .map(|c| {
            (
                c.to,
                *slot_of.get(&c.from).expect("connections start at outputs"),
            )
        })
        .collect();
    // deps[s] = connected inputs slot s's output depends on directly.
    let deps: Vec<Vec<VarRef>> = slots
        .iter()
        .map(|s| {
            let pi = &instances[s.var.inst];
            if pi.feedthrough == Some(false) {
                return Vec::new();
            }
            let inputs = if pi.feedthrough == Some(true) {
                pi.md
                    .variables()
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.causality() == Causality::Input)
                    .map(|(i, _)| i)
                    .collect()
            } else {
                output_dependencies(pi.md, s.var.var)
            };
            inputs
                .into_iter()
                .map(|var| VarRef {
                    inst: s.var.inst,
                    var,
                })
                .filter(|r| source.contains_key(r))
                .collect()
        })
        .collect();

    // succ[s]: the outputs that depend directly on output s.
    let mut succ: Vec<Vec<usize>> = vec![Vec::new(); slots.len()];
    for (s, d) in deps.iter().enumerate() {
        for input in d {
            succ[source[input]].push(s);
        }
    }
    let components = loops::components(&succ);
    let (mut actions, loop_blocks) = if components.iter().any(|c| loops::is_loop(c, &succ)) {
        loop_plan(instances, &slots, &deps, &source, &succ, &components)
    } else {
        let order = variable_order(&succ);
        let actions = match instance_order(instances, &slots, &deps, &source) {
            Some(inst_order) => instance_plan(instances, &slots, &deps, &source, &inst_order),
            None => variable_plan(instances, &slots, &deps, &source, &order),
        };
        (actions, Vec::new())
    };
    // The transformations, per input of each Set (inputs are fed once).
    let transform_of: HashMap<(usize, u32), (f64, f64)> = connections
        .iter()
        .filter_map(|c| {
            let vr = instances[c.to.inst].md.variables()[c.to.var].value_reference;
            Some(((c.to.inst, vr), c.transform?))
        })
        .collect();
    if !transform_of.is_empty() {
        for a in actions.iter_mut().filter(|a| a.kind == ActionKind::Set) {
            let t: Vec<Option<(f64, f64)>> = a
                .vrs
                .iter()
                .map(|&vr| transform_of.get(&(a.inst, vr)).copied())
                .collect();
            if t.iter().any(Option::is_some) {
                a.transforms = t;
            }
        }
    }
    Ok(Plan {
        slots,
        actions,
        loops: loop_blocks,
    })
}

impl Plan {
    /// The slot of `instance.variable`, if the plan has one.
    pub fn slot(&self, name: &str) -> Option<usize> {
        self.slots.iter().position(|s| s.name == name)
    }

    /// Read only the outputs something uses: the sources of connections
    /// and the slots in `recorded`. An output nobody reads would cost an
    /// FMI value (and its checks on both sides) at every exchange for
    /// nothing; its slot stays, never written. (A recorded run of all
    /// outputs, the default, keeps every read.)
    pub fn drop_unused_reads(&mut self, recorded: &[usize]) {
        let mut used = vec![false; self.slots.len()];
        for a in self.actions.iter().filter(|a| a.kind == ActionKind::Set) {
            for &s in &a.slots {
                used[s] = true;
            }
        }
        for &s in recorded {
            used[s] = true;
        }
        for a in self
            .actions
            .iter_mut()
            .filter(|a| a.kind == ActionKind::Get)
        {
            let keep: Vec<bool> = a.slots.iter().map(|&s| used[s]).collect();
            a.keep(&keep);
        }
        // A loop's block keeps its place among the actions that are left.
        let mut kept_before = Vec::with_capacity(self.actions.len() + 1);
        let mut n = 0;
        for a in &self.actions {
            kept_before.push(n);
            n += usize::from(!a.vrs.is_empty());
        }
        kept_before.push(n);
        for b in &mut self.loops {
            b.start = kept_before[b.start];
            b.end = kept_before[b.end];
        }
        self.actions.retain(|a| !a.vrs.is_empty());
    }

    /// Mark the reads of outputs that only the recorder uses (no input is
    /// set from them, not a loop's) as record-only, splitting a Get of both
    /// kinds in two in its place, the coupling part first: a record-only
    /// value, read where it was, is the same value, and it is not read at
    /// the exchanges between rows, where nothing uses it.
    pub fn split_record_reads(&mut self) {
        let mut coupled = vec![false; self.slots.len()];
        for a in self.actions.iter().filter(|a| a.kind == ActionKind::Set) {
            for &s in &a.slots {
                coupled[s] = true;
            }
        }
        for b in &self.loops {
            for &s in b.tears.iter().chain(&b.members) {
                coupled[s] = true;
            }
        }
        let old = std::mem::take(&mut self.actions);
        // The new index of each old action, and of the end.
        let mut moved = Vec::with_capacity(old.len() + 1);
        for a in old {
            moved.push(self.actions.len());
            if a.kind != ActionKind::Get || a.slots.iter().all(|&s| coupled[s]) {
                self.actions.push(a);
                continue;
            }
            let mut parts = [a.clone(), a];
            for (part, want) in parts.iter_mut().zip([true, false]) {
                let keep: Vec<bool> = part.slots.iter().map(|&s| coupled[s] == want).collect();
                part.keep(&keep);
                part.record_only = !want;
            }
            let [coupling, record] = parts;
            if !coupling.vrs.is_empty() {
                self.actions.push(coupling);
            }
            self.actions.push(record);
        }
        moved.push(self.actions.len());
        for b in &mut self.loops {
            b.start = moved[b.start];
            b.end = moved[b.end];
        }
    }

    /// The scenario's settings for every loop of the plan.
    pub fn set_loop_settings(&mut self, s: LoopSettings) {
        for b in &mut self.loops {
            b.settings = s;
        }
    }

    /// A loop as users read it: its outputs and the torn ones.
    pub fn describe_loop(&self, b: &LoopBlock) -> String {
        let names = |list: &[usize]| {
            list.iter()
                .map(|&s| self.slots[s].name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!("{} (torn at {})", names(&b.members), names(&b.tears))
    }

    /// Add a probe: a slot for a variable that is not an output (a
    /// parameter, local, state or derivative), read at the end of every
    /// exchange, after all inputs are set, as FMPy's `output=` does.
    pub fn add_probe(&mut self, instances: &[PlanInstance], r: VarRef) -> usize {
        let v = &instances[r.inst].md.variables()[r.var];
        let ty = v
            .base_type()
            .expect("checked when reading the model description");
        let slot = self.slots.len();
        self.slots.push(Slot {
            var: r,
            vr: v.value_reference,
            ty,
            name: name_of(instances, r),
            unit: v.unit().map(str::to_string),
        });
        if let Some(a) = self
            .actions
            .iter_mut()
            .rev()
            .take_while(|a| a.kind == ActionKind::Get && a.probes)
            .find(|a| a.inst == r.inst && a.ty == ty)
        {
            a.vrs.push(v.value_reference);
            a.slots.push(slot);
            a.targets.push(String::new());
        } else {
            self.actions.push(Action {
                kind: ActionKind::Get,
                inst: r.inst,
                ty,
                vrs: vec![v.value_reference],
                slots: vec![slot],
                targets: vec![String::new()],
                probes: true,
                record_only: false,
                transforms: Vec::new(),
            });
        }
        slot
    }
}

/// Topological order of the output slots (`succ`: the outputs each one
/// feeds; the graph has no cycle), the lowest slot first among the ready.
fn variable_order(succ: &[Vec<usize>]) -> Vec<usize> {
    let n = succ.len();
    let mut indegree = vec![0usize; n];
    for &t in succ.iter().flatten() {
        indegree[t] += 1;
    }
    let mut ready: BTreeSet<usize> = (0..n).filter(|&s| indegree[s] == 0).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(s) = ready.pop_first() {
        order.push(s);
        for &t in &succ[s] {
            indegree[t] -= 1;
            if indegree[t] == 0 {
                ready.insert(t);
            }
        }
    }
    debug_assert_eq!(order.len(), n, "checked acyclic");
    order
}

/// Instance-level topological order (B after A when a connection A → B
/// feeds an input some output of B depends on); `None` if that graph has a
/// cycle even though the variables do not.
fn instance_order(
    instances: &[PlanInstance],
    slots: &[Slot],
    deps: &[Vec<VarRef>],
    source: &HashMap<VarRef, usize>,
) -> Option<Vec<usize>> {
    let n = instances.len();
    let mut edges = BTreeSet::new();
    for (s, d) in deps.iter().enumerate() {
        for input in d {
            let from = slots[source[input]].var.inst;
            let to = slots[s].var.inst;
            if from != to {
                edges.insert((from, to));
            } else {
                return None;
            }
        }
    }
    let mut indegree = vec![0usize; n];
    for &(_, b) in &edges {
        indegree[b] += 1;
    }
    let mut ready: BTreeSet<usize> = (0..n).filter(|&i| indegree[i] == 0).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(i) = ready.pop_first() {
        order.push(i);
        for &(a, b) in &edges {
            if a == i {
                indegree[b] -= 1;
                if indegree[b] == 0 {
                    ready.insert(b);
                }
            }
        }
    }
    (order.len() == n).then_some(order)
}

/// Append a variable to the plan, merging it into the last action when
/// that is the same kind of call on the same instance and type and comes
/// after `fence` (a loop's block is not merged with what is around it).
#[allow(clippy::too_many_arguments)]
fn push(
    actions: &mut Vec<Action>,
    fence: usize,
    kind: ActionKind,
    inst: usize,
    ty: BaseType,
    vr: u32,
    slot: usize,
    target: String,
) {
    let mergeable = actions.len() > fence;
    if let Some(a) = actions.last_mut().filter(|_| mergeable) {
        if a.kind == kind && a.inst == inst && a.ty == ty {
            a.vrs.push(vr);
            a.slots.push(slot);
            a.targets.push(target);
            return;
        }
    }
    actions.push(Action {
        kind,
        inst,
        ty,
        vrs: vec![vr],
        slots: vec![slot],
        targets: vec![target],
        probes: false,
        record_only: false,
        transforms: Vec::new(),
    });
}

/// Append the Set of connected input `r` from its source's slot.
fn push_set(
    actions: &mut Vec<Action>,
    fence: usize,
    instances: &[PlanInstance],
    source: &HashMap<VarRef, usize>,
    r: VarRef,
) {
    let v = &instances[r.inst].md.variables()[r.var];
    push(
        actions,
        fence,
        ActionKind::Set,
        r.inst,
        v.base_type().expect("checked"),
        v.value_reference,
        source[&r],
        name_of(instances, r),
    );
}

/// Per instance in order: set the inputs its outputs depend on, read all
/// its outputs; at the end set every other connected input.
fn instance_plan(
    instances: &[PlanInstance],
    slots: &[Slot],
    deps: &[Vec<VarRef>],
    source: &HashMap<VarRef, usize>,
    order: &[usize],
) -> Vec<Action> {
    let mut actions = Vec::new();
    let mut set: BTreeSet<VarRef> = BTreeSet::new();
    for &inst in order {
        let needed: BTreeSet<VarRef> = slots
            .iter()
            .enumerate()
            .filter(|(_, s)| s.var.inst == inst)
            .flat_map(|(i, _)| deps[i].iter().copied())
            .collect();
        for r in needed {
            push_set(&mut actions, 0, instances, source, r);
            set.insert(r);
        }
        for (i, s) in slots.iter().enumerate().filter(|(_, s)| s.var.inst == inst) {
            push(
                &mut actions,
                0,
                ActionKind::Get,
                inst,
                s.ty,
                s.vr,
                i,
                String::new(),
            );
        }
    }
    set_remaining(instances, source, &mut set, &mut actions, 0);
    actions
}

/// Output `s`, after the inputs it depends on that `set` does not hold yet.
#[allow(clippy::too_many_arguments)]
fn push_output(
    actions: &mut Vec<Action>,
    set: &mut BTreeSet<VarRef>,
    fence: usize,
    instances: &[PlanInstance],
    slots: &[Slot],
    deps: &[Vec<VarRef>],
    source: &HashMap<VarRef, usize>,
    s: usize,
) {
    for r in &deps[s] {
        if set.insert(*r) {
            push_set(actions, fence, instances, source, *r);
        }
    }
    let slot = &slots[s];
    push(
        actions,
        fence,
        ActionKind::Get,
        slot.var.inst,
        slot.ty,
        slot.vr,
        s,
        String::new(),
    );
}

/// The general case: outputs in dependency order, each preceded by the
/// inputs it needs.
fn variable_plan(
    instances: &[PlanInstance],
    slots: &[Slot],
    deps: &[Vec<VarRef>],
    source: &HashMap<VarRef, usize>,
    order: &[usize],
) -> Vec<Action> {
    let mut actions = Vec::new();
    let mut set: BTreeSet<VarRef> = BTreeSet::new();
    for &s in order {
        push_output(&mut actions, &mut set, 0, instances, slots, deps, source, s);
    }
    set_remaining(instances, source, &mut set, &mut actions, 0);
    actions
}

/// With algebraic loops: the outputs component by component in dependency
/// order; a loop's outputs (each preceded by the inputs it needs, a torn
/// output's inputs set from its guess) form a block of their own, after a
/// read of its torn outputs that gives the first guess.
fn loop_plan(
    instances: &[PlanInstance],
    slots: &[Slot],
    deps: &[Vec<VarRef>],
    source: &HashMap<VarRef, usize>,
    succ: &[Vec<usize>],
    components: &[Vec<usize>],
) -> (Vec<Action>, Vec<LoopBlock>) {
    let mut actions = Vec::new();
    let mut blocks = Vec::new();
    let mut set: BTreeSet<VarRef> = BTreeSet::new();
    let mut fence = 0;
    for c in components {
        if !loops::is_loop(c, succ) {
            push_output(
                &mut actions,
                &mut set,
                fence,
                instances,
                slots,
                deps,
                source,
                c[0],
            );
            continue;
        }
        let tears = loops::tear(c, succ);
        fence = actions.len();
        for &t in &tears {
            let slot = &slots[t];
            push(
                &mut actions,
                fence,
                ActionKind::Get,
                slot.var.inst,
                slot.ty,
                slot.vr,
                t,
                String::new(),
            );
        }
        let start = actions.len();
        fence = start;
        // Inside the loop, in dependency order with the torn outputs'
        // edges cut (their values are the guess).
        let mut indegree: HashMap<usize, usize> = c.iter().map(|&s| (s, 0)).collect();
        for &s in c.iter().filter(|s| !tears.contains(s)) {
            for w in &succ[s] {
                if let Some(d) = indegree.get_mut(w) {
                    *d += 1;
                }
            }
        }
        let mut ready: BTreeSet<usize> = c.iter().copied().filter(|s| indegree[s] == 0).collect();
        while let Some(s) = ready.pop_first() {
            push_output(
                &mut actions,
                &mut set,
                fence,
                instances,
                slots,
                deps,
                source,
                s,
            );
            if tears.contains(&s) {
                continue;
            }
            for &w in &succ[s] {
                if let Some(d) = indegree.get_mut(&w) {
                    *d -= 1;
                    if *d == 0 {
                        ready.insert(w);
                    }
                }
            }
        }
        // The inputs the loop's outputs need were set inside it: they are
        // set again at every iteration.
        let real = tears.iter().all(|&t| slots[t].ty == BaseType::Real);
        blocks.push(LoopBlock {
            start,
            end: actions.len(),
            tears,
            members: c.clone(),
            real,
            settings: LoopSettings::default(),
        });
        fence = actions.len();
    }
    set_remaining(instances, source, &mut set, &mut actions, fence);
    (actions, blocks)
}

fn set_remaining(
    instances: &[PlanInstance],
    source: &HashMap<VarRef, usize>,
    set: &mut BTreeSet<VarRef>,
    actions: &mut Vec<Action>,
    fence: usize,
) {
    let mut rest: Vec<VarRef> = source
        .keys()
        .filter(|r| !set.contains(r))
        .copied()
        .collect();
    rest.sort();
    for r in rest {
        push_set(actions, fence, instances, source, r);
        set.insert(r);
    }
}

#[cfg(test)]
pub(crate) mod tests;
