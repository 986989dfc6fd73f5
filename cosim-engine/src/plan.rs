//! The exchange plan at a communication point, derived from the FMUs'
//! declared direct dependencies (ModelStructure/Outputs): Gauss–Seidel along
//! the dependency graph. An FMU's outputs are read only after the inputs
//! they depend on have been set; FMUs without feedthrough feed first; inputs
//! no output depends on are set last, before the step. A cycle of direct
//! feedthrough is an algebraic loop and is refused, naming its variables.
//!
//! Just over 700 lines with its unit tests (about 530 of code).

use std::collections::{BTreeSet, HashMap};

use crate::error::{fail, Result};
use model_description::{BaseType, Causality, ModelDescription};

/// One instance as the planner sees it.
pub struct PlanInstance<'a> {
    pub name: &'a str,
    pub md: &'a ModelDescription,
    /// The user asserts no output depends directly on an input, whatever
    /// ModelStructure says (see `direct_feedthrough` in scenario files).
    pub no_feedthrough: bool,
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
    /// Set of Reals: per input, its connection's (gain, offset), if any
    /// (empty when no input of the action has one).
    pub transforms: Vec<Option<(f64, f64)>>,
}

/// Everything the stepping loop needs, computed once before the run.
#[derive(Debug, Clone)]
pub struct Plan {
    pub slots: Vec<Slot>,
    pub actions: Vec<Action>,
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
            if pi.no_feedthrough {
                return Vec::new();
            }
            output_dependencies(pi.md, s.var.var)
                .into_iter()
                .map(|var| VarRef {
                    inst: s.var.inst,
                    var,
                })
                .filter(|r| source.contains_key(r))
                .collect()
        })
        .collect();

    let order = variable_order(instances, &slots, &deps, &source)?;
    let mut actions = match instance_order(instances, &slots, &deps, &source) {
        Some(inst_order) => instance_plan(instances, &slots, &deps, &source, &inst_order),
        None => variable_plan(instances, &slots, &deps, &source, &order),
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
    Ok(Plan { slots, actions })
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
            let mut k = keep.iter();
            a.vrs.retain(|_| *k.next().expect("one flag per value"));
            let mut k = keep.iter();
            a.slots.retain(|_| *k.next().expect("one flag per value"));
            let mut k = keep.iter();
            a.targets.retain(|_| *k.next().expect("one flag per value"));
        }
        self.actions.retain(|a| !a.vrs.is_empty());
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
                transforms: Vec::new(),
            });
        }
        slot
    }
}

/// Topological order of the output slots; an error naming a cycle if any.
fn variable_order(
    instances: &[PlanInstance],
    slots: &[Slot],
    deps: &[Vec<VarRef>],
    source: &HashMap<VarRef, usize>,
) -> Result<Vec<usize>> {
    let n = slots.len();
    let mut indegree = vec![0usize; n];
    let mut succ: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (s, d) in deps.iter().enumerate() {
        for input in d {
            let src = source[input];
            succ[src].push(s);
            indegree[s] += 1;
        }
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
    if order.len() == n {
        return Ok(order);
    }
    // Walk predecessors among the unresolved slots until one repeats.
    let stuck: BTreeSet<usize> = (0..n).filter(|&s| indegree[s] > 0).collect();
    let mut path = vec![*stuck.first().expect("some slot is stuck")];
    loop {
        let s = *path.last().unwrap();
        let (input, pred) = deps[s]
            .iter()
            .map(|i| (i, source[i]))
            .find(|(_, p)| stuck.contains(p))
            .expect("a stuck slot has a stuck predecessor");
        let _ = input;
        if let Some(pos) = path.iter().position(|&p| p == pred) {
            let cycle: Vec<usize> = path[pos..].iter().rev().copied().collect();
            let text: Vec<String> = cycle
                .iter()
                .map(|&s| {
                    let feeds = deps[s]
                        .iter()
                        .filter(|i| cycle.contains(&source[i]))
                        .map(|i| name_of(instances, *i))
                        .collect::<Vec<_>>()
                        .join(", ");
                    format!("{} (depends on {feeds})", slots[s].name)
                })
                .collect();
            fail!(
                Plan,
                "algebraic loop: these outputs depend directly on each other through the \
                 connections: {}",
                text.join(" -> ")
            );
        }
        path.push(pred);
    }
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
/// that is the same kind of call on the same instance and type.
fn push(
    actions: &mut Vec<Action>,
    kind: ActionKind,
    inst: usize,
    ty: BaseType,
    vr: u32,
    slot: usize,
    target: String,
) {
    if let Some(a) = actions.last_mut() {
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
        transforms: Vec::new(),
    });
}

/// Append the Set of connected input `r` from its source's slot.
fn push_set(
    actions: &mut Vec<Action>,
    instances: &[PlanInstance],
    source: &HashMap<VarRef, usize>,
    r: VarRef,
) {
    let v = &instances[r.inst].md.variables()[r.var];
    push(
        actions,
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
            push_set(&mut actions, instances, source, r);
            set.insert(r);
        }
        for (i, s) in slots.iter().enumerate().filter(|(_, s)| s.var.inst == inst) {
            push(
                &mut actions,
                ActionKind::Get,
                inst,
                s.ty,
                s.vr,
                i,
                String::new(),
            );
        }
    }
    set_remaining(instances, source, &mut set, &mut actions);
    actions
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
        for r in &deps[s] {
            if set.insert(*r) {
                push_set(&mut actions, instances, source, *r);
            }
        }
        let slot = &slots[s];
        push(
            &mut actions,
            ActionKind::Get,
            slot.var.inst,
            slot.ty,
            slot.vr,
            s,
            String::new(),
        );
    }
    set_remaining(instances, source, &mut set, &mut actions);
    actions
}

fn set_remaining(
    instances: &[PlanInstance],
    source: &HashMap<VarRef, usize>,
    set: &mut BTreeSet<VarRef>,
    actions: &mut Vec<Action>,
) {
    let mut rest: Vec<VarRef> = source
        .keys()
        .filter(|r| !set.contains(r))
        .copied()
        .collect();
    rest.sort();
    for r in rest {
        push_set(actions, instances, source, r);
        set.insert(r);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model description with inputs `u*`, outputs `y*` and the given
    /// dependencies (`None` = attribute absent).
    fn md(inputs: &[&str], outputs: &[(&str, Option<&[&str]>)]) -> ModelDescription {
        let mut xml = String::from(
            "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"m\" guid=\"g\">\
             <CoSimulation modelIdentifier=\"m\"/><ModelVariables>",
        );
        let mut vr = 0;
        for i in inputs {
            xml += &format!("<ScalarVariable name=\"{i}\" valueReference=\"{vr}\" causality=\"input\"><Real start=\"0\"/></ScalarVariable>");
            vr += 1;
        }
        for (o, _) in outputs {
            xml += &format!("<ScalarVariable name=\"{o}\" valueReference=\"{vr}\" causality=\"output\"><Real/></ScalarVariable>");
            vr += 1;
        }
        xml += "</ModelVariables><ModelStructure><Outputs>";
        for (k, (_, deps)) in outputs.iter().enumerate() {
            let idx = inputs.len() + k + 1;
            match deps {
                None => xml += &format!("<Unknown index=\"{idx}\"/>"),
                Some(d) => {
                    let list: Vec<String> = d
                        .iter()
                        .map(|n| (inputs.iter().position(|i| i == n).unwrap() + 1).to_string())
                        .collect();
                    xml += &format!(
                        "<Unknown index=\"{idx}\" dependencies=\"{}\"/>",
                        list.join(" ")
                    );
                }
            }
        }
        xml += "</Outputs></ModelStructure></fmiModelDescription>";
        model_description::from_xml(&xml).unwrap()
    }

    fn conn(mds: &[(&str, &ModelDescription)], from: &str, to: &str) -> Connection {
        let find = |s: &str| {
            let (i, v) = s.split_once('.').unwrap();
            let inst = mds.iter().position(|(n, _)| *n == i).unwrap();
            VarRef {
                inst,
                var: mds[inst]
                    .1
                    .variables()
                    .iter()
                    .position(|x| x.name == v)
                    .unwrap(),
            }
        };
        Connection {
            from: find(from),
            to: find(to),
            transform: None,
        }
    }

    /// Plan instances of these (name, description) pairs, feedthrough as declared.
    fn instances<'a>(mds: &[(&'a str, &'a ModelDescription)]) -> Vec<PlanInstance<'a>> {
        mds.iter()
            .map(|&(name, md)| PlanInstance {
                name,
                md,
                no_feedthrough: false,
            })
            .collect()
    }

    fn describe(p: &Plan, inst: &[&str]) -> Vec<String> {
        p.actions
            .iter()
            .map(|a| {
                format!(
                    "{:?} {} {:?}",
                    a.kind,
                    inst[a.inst],
                    a.slots
                        .iter()
                        .map(|&s| p.slots[s].name.clone())
                        .collect::<Vec<_>>()
                )
            })
            .collect()
    }

    #[test]
    fn plant_without_feedthrough_feeds_first_and_torques_are_set_last() {
        // Declared second, evaluated first: the plant has no feedthrough.
        let ctrl = md(&["x"], &[("tau", Some(&["x"])), ("norm", Some(&[]))]);
        let plant = md(&["tau"], &[("x", Some(&[]))]);
        let mds = [("ctrl", &ctrl), ("plant", &plant)];
        let inst = instances(&mds);
        let c = [
            conn(&mds, "plant.x", "ctrl.x"),
            conn(&mds, "ctrl.tau", "plant.tau"),
        ];
        let p = plan(&inst, &c).unwrap();
        assert_eq!(
            describe(&p, &["ctrl", "plant"]),
            vec![
                "Get plant [\"plant.x\"]",
                "Set ctrl [\"plant.x\"]",
                "Get ctrl [\"ctrl.tau\", \"ctrl.norm\"]",
                "Set plant [\"ctrl.tau\"]",
            ]
        );
    }

    /// Outputs nobody reads (not connected, not recorded) are not read;
    /// recording one keeps its read.
    #[test]
    fn unused_outputs_are_not_read() {
        let ctrl = md(&["x"], &[("tau", Some(&["x"])), ("norm", Some(&[]))]);
        let plant = md(&["tau"], &[("x", Some(&[])), ("spare", Some(&[]))]);
        let mds = [("ctrl", &ctrl), ("plant", &plant)];
        let inst = instances(&mds);
        let c = [
            conn(&mds, "plant.x", "ctrl.x"),
            conn(&mds, "ctrl.tau", "plant.tau"),
        ];
        let mut p = plan(&inst, &c).unwrap();
        let mut q = p.clone();
        p.drop_unused_reads(&[]);
        assert_eq!(
            describe(&p, &["ctrl", "plant"]),
            vec![
                "Get plant [\"plant.x\"]",
                "Set ctrl [\"plant.x\"]",
                "Get ctrl [\"ctrl.tau\"]",
                "Set plant [\"ctrl.tau\"]",
            ]
        );
        let norm = q.slot("ctrl.norm").unwrap();
        q.drop_unused_reads(&[norm]);
        assert_eq!(
            describe(&q, &["ctrl", "plant"])[2],
            "Get ctrl [\"ctrl.tau\", \"ctrl.norm\"]"
        );
        let vrs: Vec<u32> = q.actions[2].vrs.clone();
        assert_eq!(vrs.len(), 2, "values and slots stay paired");
    }

    #[test]
    fn algebraic_loop_is_named() {
        let a = md(&["u"], &[("y", None)]);
        let b = md(&["u"], &[("y", Some(&["u"]))]);
        let mds = [("a", &a), ("b", &b)];
        let inst = instances(&mds);
        let c = [conn(&mds, "a.y", "b.u"), conn(&mds, "b.y", "a.u")];
        let err = plan(&inst, &c).unwrap_err().to_string();
        assert!(err.contains("algebraic loop"), "{err}");
        assert!(
            err.contains("a.y (depends on a.u)") && err.contains("b.y (depends on b.u)"),
            "{err}"
        );
    }

    /// Two instances that feed each other through different variables
    /// without a variable-level loop: the instance graph is cyclic, so the
    /// plan interleaves per variable.
    #[test]
    fn interleaved_plan_when_only_instances_form_a_cycle() {
        let a = md(&["u1", "u2"], &[("y1", Some(&[])), ("y2", Some(&["u2"]))]);
        let b = md(&["v"], &[("z", Some(&["v"]))]);
        let mds = [("a", &a), ("b", &b)];
        let inst = instances(&mds);
        let c = [conn(&mds, "a.y1", "b.v"), conn(&mds, "b.z", "a.u2")];
        let p = plan(&inst, &c).unwrap();
        assert_eq!(
            describe(&p, &["a", "b"]),
            vec![
                "Get a [\"a.y1\"]",
                "Set b [\"a.y1\"]",
                "Get b [\"b.z\"]",
                "Set a [\"b.z\"]",
                "Get a [\"a.y2\"]",
            ]
        );
    }
}
