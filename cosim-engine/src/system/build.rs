//! Building a [`System`]: open the FMUs, check the parameters and
//! connections against their model descriptions, derive the exchange plan
//! and the Model Exchange groups, instantiate and initialize.

use crate::error::{error, fail, Context, Result};
use model_description::{BaseType, Causality, Excluded, ModelDescription, Type3};

use crate::exchange::Exchanger;
use crate::extrapolation::{Capability, Extrapolator};
use crate::fmu::archive::FmuArchive;
use crate::fmu::slave::{CallError, Interface, Slave, Verbosity};
use crate::me::group::{Group, Member, Settings};
use crate::plan::{self, Connection, PlanInstance, VarRef};
use crate::scenario::{Endpoint, Extrapolation, Scenario, Transform};
use crate::signals::SignalInput;
use crate::timeline::Timeline;

use super::schedule::step_multiples;
use super::values::{
    apply_parameter, find_vars, refuse_connected_parameters, signal_inputs, structural_parameters,
};
use super::{record_every, System, BYTES_PER_VALUE, MAX_RESULTS_BYTES};

fn compatible(a: BaseType, b: BaseType) -> bool {
    use BaseType::*;
    a == b || matches!((a, b), (Integer, Enumeration) | (Enumeration, Integer))
}

/// A variable's type in FMI 3.0 terms (an FMI 2.0 Real is a Float64, an
/// Integer an Int32).
fn type3(v: &model_description::ScalarVariable) -> Type3 {
    match (&v.fmi3, v.base_type()) {
        (Some(e), _) => e.ty,
        (None, Some(BaseType::Real)) => Type3::Float64,
        (None, Some(BaseType::Integer)) => Type3::Int32,
        (None, Some(BaseType::Boolean)) => Type3::Boolean,
        (None, Some(BaseType::Enumeration)) => Type3::Enumeration,
        (None, _) => Type3::String,
    }
}

/// The scale and offset that take a value in unit `a` (declared in the
/// first description's UnitDefinitions) to unit `b` (in the second's):
/// both must have a BaseUnit of the same dimension (FMI 2.0 §2.2.2:
/// value in SI = factor · value + offset).
fn unit_conversion(
    (a, ma): (&str, &ModelDescription),
    (b, mb): (&str, &ModelDescription),
) -> std::result::Result<(f64, f64), String> {
    let base = |u: &str, md: &ModelDescription| {
        md.unit_definitions
            .as_ref()
            .and_then(|d| d.units.iter().find(|x| x.name == u))
            .and_then(|x| x.base_unit.clone())
            .ok_or(format!(
                "unit {u:?} has no BaseUnit in the UnitDefinitions of {}, so it cannot be converted",
                md.model_name
            ))
    };
    let (ba, bb) = (base(a, ma)?, base(b, mb)?);
    let dims = |u: &model_description::BaseUnit| [u.kg, u.m, u.s, u.a, u.k, u.mol, u.cd, u.rad];
    if dims(&ba) != dims(&bb) {
        return Err(format!(
            "units {a:?} and {b:?} are of different dimensions; no conversion exists"
        ));
    }
    let (fa, oa) = (ba.factor.unwrap_or(1.0), ba.offset.unwrap_or(0.0));
    let (fb, ob) = (bb.factor.unwrap_or(1.0), bb.offset.unwrap_or(0.0));
    Ok((fa / fb, (oa - ob) / fb))
}

/// Check and resolve the connections (explicit ones, then the same-name rule).
fn connections(
    s: &Scenario,
    mds: &[&ModelDescription],
    excluded: &[&[Excluded]],
) -> Result<Vec<Connection>> {
    let idx = |name: &str| {
        s.instances
            .iter()
            .position(|i| i.name == name)
            .expect("checked")
    };
    let mut out: Vec<Connection> = Vec::new();
    let check = |out: &mut Vec<Connection>,
                 from: VarRef,
                 to: VarRef,
                 text: &str,
                 tf: Transform|
     -> Result<()> {
        let (a, b) = (
            &mds[from.inst].variables()[from.var],
            &mds[to.inst].variables()[to.var],
        );
        if a.causality() != Causality::Output {
            fail!(
                Scenario,
                "connection {text}: {} has causality=\"{}\", not an output",
                a.name,
                a.causality()
            );
        }
        if b.causality() != Causality::Input {
            fail!(
                Scenario,
                "connection {text}: {} has causality=\"{}\", not an input",
                b.name,
                b.causality()
            );
        }
        let (ta, tb) = (
            a.base_type().expect("checked"),
            b.base_type().expect("checked"),
        );
        if !compatible(ta, tb) {
            fail!(
                Scenario,
                "connection {text}: type {ta} cannot feed type {tb}"
            );
        }
        let (ya, yb) = (type3(a), type3(b));
        if ya != yb && ta == tb {
            if !ya.converts_losslessly_to(yb) {
                fail!(
                    Scenario,
                    "connection {text}: an FMI 3.0 {} cannot feed a {} without changing values; \
                     the master converts only to a type that holds every value",
                    ya.name(),
                    yb.name()
                );
            }
            if !tf.convert_type {
                fail!(
                    Scenario,
                    "connection {text}: a {} output feeds a {} input (`convert_type = true` in \
                     the connection's table lets it: every value is kept)",
                    ya.name(),
                    yb.name()
                );
            }
        }
        if !tf.is_identity() && ta != BaseType::Real {
            fail!(
                Scenario,
                "connection {text}: a gain, offset or unit conversion applies to Real \
                 connections only, and this one is {ta}"
            );
        }
        // The unit conversion, as a scale and offset (identity if none).
        let mut transform = (!tf.is_identity()).then_some((1.0, 0.0));
        match (a.unit(), b.unit()) {
            (Some(ua), Some(ub)) if ua != ub && !tf.convert_units => fail!(
                Scenario,
                "connection {text}: unit {ua:?} does not match {ub:?} (`convert_units = true` \
                 in the connection's table converts between units of one dimension)"
            ),
            (Some(ua), Some(ub)) if ua != ub => {
                transform = Some(
                    unit_conversion((ua, mds[from.inst]), (ub, mds[to.inst]))
                        .map_err(|why| error!(Scenario, "connection {text}: {why}"))?,
                );
            }
            (ua, ub) if tf.convert_units && (ua.is_none() || ub.is_none()) => fail!(
                Scenario,
                "connection {text}: convert_units needs a unit on both sides; {} declares none",
                if ua.is_none() { &a.name } else { &b.name }
            ),
            _ => {}
        }
        if let Some((k, o)) = &mut transform {
            let (g, off) = (tf.gain.unwrap_or(1.0), tf.offset.unwrap_or(0.0));
            *o = g * *o + off;
            *k *= g;
        }
        if let Some(prev) = out.iter().find(|c| c.to == to) {
            let p = &mds[prev.from.inst].variables()[prev.from.var].name;
            fail!(
                Scenario,
                "connection {text}: the input is already fed by {}.{p}",
                s.instances[prev.from.inst].name
            );
        }
        out.push(Connection {
            from,
            to,
            transform,
        });
        Ok(())
    };
    for ((a, b), tf) in s.connections.iter().zip(&s.transforms) {
        let text = format!("{a} -> {b}");
        let (ia, ib) = (idx(&a.instance), idx(&b.instance));
        let (from, shape_a) = find_vars(mds[ia], excluded[ia], &a.instance, &a.variable)?;
        let (to, shape_b) = find_vars(mds[ib], excluded[ib], &b.instance, &b.variable)?;
        // Arrays connect whole, element by element, when the shapes match.
        if shape_a != shape_b {
            fail!(
                Scenario,
                "connection {text}: the shapes differ ({} and {}); connect elements \
                 (name[i,j]) instead",
                shape_text(&shape_a),
                shape_text(&shape_b)
            );
        }
        for (f, t) in from.into_iter().zip(to) {
            let from = VarRef { inst: ia, var: f };
            let to = VarRef { inst: ib, var: t };
            check(&mut out, from, to, &text, *tf)?;
        }
    }
    if s.auto_connect {
        for (bi, b) in mds.iter().enumerate() {
            for (vi, v) in b.variables().iter().enumerate() {
                let to = VarRef { inst: bi, var: vi };
                if v.causality() != Causality::Input || out.iter().any(|c| c.to == to) {
                    continue;
                }
                let sources: Vec<VarRef> = mds
                    .iter()
                    .enumerate()
                    .filter(|(ai, _)| *ai != bi)
                    .filter_map(|(ai, a)| {
                        a.variables()
                            .iter()
                            .position(|x| x.name == v.name && x.causality() == Causality::Output)
                            .map(|var| VarRef { inst: ai, var })
                    })
                    .collect();
                match sources.as_slice() {
                    [] => {}
                    [from] => {
                        let text = format!(
                            "{}.{} -> {}.{} (auto_connect)",
                            s.instances[from.inst].name, v.name, s.instances[bi].name, v.name
                        );
                        check(&mut out, *from, to, &text, Transform::default())?;
                    }
                    many => {
                        let names: Vec<String> = many
                            .iter()
                            .map(|r| format!("{}.{}", s.instances[r.inst].name, v.name))
                            .collect();
                        fail!(
                            Scenario,
                            "auto_connect: input {}.{} could come from {}; connect it explicitly",
                            s.instances[bi].name,
                            v.name,
                            names.join(" or ")
                        );
                    }
                }
            }
        }
    }
    Ok(out)
}

/// An FMU that says it can be instantiated only once per process
/// (`canBeInstantiatedOnlyOncePerProcess`, for the interface used) gets one
/// instance per run: a second would share its globals and could give wrong
/// results without a word.
fn refuse_second_instances(
    s: &Scenario,
    archives: &[std::sync::Arc<FmuArchive>],
    interfaces: &[Interface],
) -> Result<()> {
    for (i, (a, f)) in archives.iter().zip(interfaces).enumerate() {
        let md = &a.description;
        if !md.instantiable_once_per_process(*f == Interface::ModelExchange) {
            continue;
        }
        let same = |b: &FmuArchive| {
            b.description.guid == md.guid && b.description.model_name == md.model_name
        };
        if let Some(j) = (i + 1..archives.len()).find(|&j| same(&archives[j])) {
            fail!(
                Scenario,
                "instances {} and {} both use the FMU {}, which can be instantiated only once per \
                 process (canBeInstantiatedOnlyOncePerProcess = \"true\"): run one of them per process",
                s.instances[i].name,
                s.instances[j].name,
                md.model_name
            );
        }
    }
    Ok(())
}

/// A shape as users read it: "a scalar", "an array of shape [2, 3]".
fn shape_text(shape: &[usize]) -> String {
    if shape.is_empty() {
        "a scalar".into()
    } else {
        format!("an array of shape {shape:?}")
    }
}

/// The error of a failed call while the instances are set up.
fn call_failed(s: &Slave, e: CallError) -> crate::error::Error {
    error!(
        Call,
        "instance {}: {} returned {}; FMU log:\n  {}",
        s.name,
        e.call,
        e.status_name(),
        s.log_tail().join("\n  ")
    )
}

/// A connection as `(from, to)` endpoints.
pub type NamedConnection = (Endpoint, Endpoint);

/// Open the scenario's FMUs and resolve its connections (explicit and
/// auto) to names, checked as for a run (for `export-ssp`).
pub fn resolved_connections(s: &Scenario) -> Result<(Vec<FmuArchive>, Vec<NamedConnection>)> {
    let archives = s
        .instances
        .iter()
        .zip(&s.fmu_paths)
        .map(|(i, p)| FmuArchive::open(p).with_context(|| format!("instance {}", i.name)))
        .collect::<Result<Vec<_>>>()?;
    let mds: Vec<&ModelDescription> = archives.iter().map(|a| &a.description).collect();
    let endpoint = |r: VarRef| Endpoint {
        instance: s.instances[r.inst].name.clone(),
        variable: mds[r.inst].variables()[r.var].name.clone(),
    };
    let excluded: Vec<&[Excluded]> = archives.iter().map(|a| &a.excluded[..]).collect();
    let named = connections(s, &mds, &excluded)?
        .into_iter()
        .map(|c| (endpoint(c.from), endpoint(c.to)))
        .collect();
    Ok((archives, named))
}

/// The Model Exchange instances in groups: those connected to each other
/// (either way) are integrated together. Each group gets the plan of its
/// internal connections (an algebraic loop through them is solved in every right-hand side)
/// and the integrator settings: the scenario's, else rtol from the members'
/// DefaultExperiment tolerance (the tightest), else 1e-6; atol = rtol.
fn groups(
    s: &Scenario,
    instances: &[PlanInstance],
    conns: &[Connection],
    interfaces: &[Interface],
    slaves: &mut [Slave],
) -> Result<Vec<Group>> {
    let me = |i: usize| interfaces[i] == Interface::ModelExchange;
    // Union-find over ME–ME connections.
    let mut root: Vec<usize> = (0..interfaces.len()).collect();
    fn find(root: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while root[r] != r {
            r = root[r];
        }
        root[i] = r;
        r
    }
    for c in conns.iter().filter(|c| me(c.from.inst) && me(c.to.inst)) {
        let (a, b) = (find(&mut root, c.from.inst), find(&mut root, c.to.inst));
        root[a.max(b)] = a.min(b);
    }
    let group_of: Vec<usize> = (0..interfaces.len()).map(|i| find(&mut root, i)).collect();
    let mut out = Vec::new();
    for r in (0..interfaces.len()).filter(|&i| me(i) && group_of[i] == i) {
        let inside: Vec<usize> = (0..interfaces.len())
            .filter(|&i| me(i) && group_of[i] == r)
            .collect();
        let names: Vec<&str> = inside.iter().map(|&i| instances[i].name).collect();
        let internal: Vec<Connection> = conns
            .iter()
            .filter(|c| inside.contains(&c.from.inst) && inside.contains(&c.to.inst))
            .copied()
            .collect();
        let mut gplan = plan::plan(instances, &internal).with_context(|| {
            format!(
                "the Model Exchange group {} (integrated together)",
                names.join(", ")
            )
        })?;
        gplan.set_loop_settings(s.loops);
        gplan.drop_unused_reads(&[]);
        let members = inside
            .iter()
            .map(|&i| {
                let (nx, nz) = slaves[i].state_sizes(s.start_time)?;
                Ok(Member { inst: i, nx, nz })
            })
            .collect::<Result<Vec<_>>>()?;
        let tolerance = inside
            .iter()
            .filter_map(|&i| instances[i].md.default_experiment.as_ref()?.tolerance)
            .filter(|t| t.is_finite() && *t > 0.0)
            .reduce(f64::min);
        let rtol = s.solver.rtol.or(tolerance).unwrap_or(1e-6);
        let fed_from_outside = conns
            .iter()
            .any(|c| inside.contains(&c.to.inst) && !inside.contains(&c.from.inst));
        let settings = Settings {
            method: s.solver.method,
            rtol,
            atol: s.solver.atol.unwrap_or(rtol),
            max_step: s.solver.max_step,
            free_until: (!fed_from_outside).then_some(s.stop_time),
        };
        let mut g = Group::new(members, gplan, settings, s.start_time);
        g.use_directional_derivatives(slaves);
        out.push(g);
    }
    Ok(out)
}

impl System {
    /// Open, check, plan and instantiate (instances are set up and
    /// initialized; the first exchange happens in [`System::run`]).
    pub fn build(scenario: Scenario, verbosity: Verbosity) -> Result<System> {
        Self::build_with(
            scenario,
            verbosity,
            &crate::fmu::archive::ArchiveCache::default(),
        )
    }

    /// [`System::build`] with FMUs from a cache shared by several runs.
    pub fn build_with(
        scenario: Scenario,
        verbosity: Verbosity,
        cache: &crate::fmu::archive::ArchiveCache,
    ) -> Result<System> {
        let archives = scenario
            .instances
            .iter()
            .zip(&scenario.fmu_paths)
            .map(|(i, p)| {
                cache
                    .open(p)
                    .with_context(|| format!("instance {}", i.name))
            })
            .collect::<Result<Vec<_>>>()?;
        let interfaces = scenario
            .instances
            .iter()
            .zip(&archives)
            .map(|(i, a)| Interface::choose(&a.description, i.interface.as_deref(), &i.name))
            .collect::<Result<Vec<_>>>()?;
        refuse_second_instances(&scenario, &archives, &interfaces)?;
        // Instantiated first: FMI 3.0 structural parameters are set in
        // Configuration Mode, and arrays that depend on them take their
        // shape from the FMU's values, which the connections, the plan and
        // the columns then see.
        let mut slaves = Vec::new();
        for ((spec, archive), &interface) in scenario
            .instances
            .iter()
            .zip(archives.iter().cloned())
            .zip(&interfaces)
        {
            let structural = structural_parameters(spec, archive.fmi3.as_ref())?;
            let mut slave = Slave::instantiate_as(archive, &spec.name, verbosity, interface)?;
            if !structural.is_empty() {
                let (vrs, values): (Vec<u32>, Vec<u64>) =
                    structural.iter().map(|&(_, vr, v)| (vr, v)).unzip();
                slave
                    .configure(&vrs, &values)
                    .map_err(|e| call_failed(&slave, e))?;
            }
            slaves.push((slave, structural));
        }
        let views: Vec<ModelDescription> =
            slaves.iter().map(|(s, _)| s.description.clone()).collect();
        let excluded_views: Vec<Vec<Excluded>> =
            slaves.iter().map(|(s, _)| s.excluded.clone()).collect();
        let mds: Vec<&ModelDescription> = views.iter().collect();
        let excluded: Vec<&[Excluded]> = excluded_views.iter().map(|e| &e[..]).collect();
        let conns = connections(&scenario, &mds, &excluded)?;
        refuse_connected_parameters(&scenario, &mds, &conns)?;
        let plan_instances: Vec<PlanInstance> = scenario
            .instances
            .iter()
            .zip(&mds)
            .map(|(i, md)| PlanInstance {
                name: &i.name,
                md,
                feedthrough: i.direct_feedthrough,
            })
            .collect();
        let mut plan = plan::plan(&plan_instances, &conns)?;
        plan.set_loop_settings(scenario.loops);
        let recorded = match &scenario.record {
            None => (0..plan.slots.len()).collect(),
            Some(list) => {
                let mut cols = Vec::new();
                for e in list {
                    if let Some(slot) = plan.slot(&e.to_string()) {
                        cols.push(slot);
                        continue;
                    }
                    let inst = scenario
                        .instances
                        .iter()
                        .position(|i| i.name == e.instance)
                        .expect("checked when parsing");
                    // A whole FMI 3.0 array: a column per element.
                    let (vars, _) = find_vars(mds[inst], excluded[inst], &e.instance, &e.variable)
                        .context("record")?;
                    for var in vars {
                        let column = format!("{}.{}", e.instance, mds[inst].variables()[var].name);
                        let slot = match plan.slot(&column) {
                            Some(s) => s,
                            None => plan.add_probe(&plan_instances, VarRef { inst, var }),
                        };
                        cols.push(slot);
                    }
                }
                cols
            }
        };
        plan.drop_unused_reads(&recorded);
        plan.split_record_reads();
        let timeline = Timeline {
            grid_steps: scenario.grid_steps,
            ..Timeline::new(scenario.start_time, scenario.stop_time, scenario.step)
                .map_err(|e| error!(Scenario, "{}: {e}", scenario.name))?
        };
        let every = record_every(scenario.record_interval, timeline.step);
        let rows = (timeline.steps / every + 2) as f64;
        let bytes = rows * (recorded.len() + 1) as f64 * BYTES_PER_VALUE;
        if bytes > MAX_RESULTS_BYTES {
            fail!(
                Scenario,
                "{}: {} steps of {} s with {} recorded columns would write up to {:.0} GB of \
                 results (more than the {:.0} GB the master writes); record fewer rows with \
                 record_interval (--record-interval) or fewer columns with record, or use a \
                 larger step",
                scenario.name,
                timeline.steps,
                timeline.step,
                recorded.len(),
                bytes / 1e9,
                MAX_RESULTS_BYTES / 1e9
            );
        }
        if timeline.has_short_last_step() {
            for ((i, md), _) in scenario
                .instances
                .iter()
                .zip(&mds)
                .zip(&interfaces)
                .filter(|(_, f)| **f == Interface::CoSimulation)
            {
                let cs = md.co_simulation.as_ref().expect("checked");
                if !cs.can_handle_variable_communication_step_size {
                    fail!(
                        Scenario,
                        "the run ends with a shorter step ({} s is not a multiple of {} s), but \
                         instance {} cannot handle variable communication steps",
                        scenario.stop_time - scenario.start_time,
                        scenario.step,
                        i.name
                    );
                }
            }
        }
        let multiples = step_multiples(&scenario, &mds, &interfaces, &timeline)?;
        if scenario.step_control.is_some() {
            check_step_control(&scenario, &mds, &interfaces, &multiples)?;
        }
        let serial: Vec<bool> = mds
            .iter()
            .map(|md| md.instantiable_once_per_process(false))
            .collect();
        let n = serial.len();
        let mut notes = Vec::new();
        let jacobi = scenario.algorithm == crate::scenario::Algorithm::Jacobi;
        if jacobi {
            let cs: Vec<usize> = (0..n)
                .filter(|&i| interfaces[i] == Interface::CoSimulation)
                .collect();
            let kept: Vec<&str> = cs
                .iter()
                .filter(|&&i| serial[i])
                .map(|&i| scenario.instances[i].name.as_str())
                .collect();
            notes.push(format!(
                "Jacobi: after the start every output is read before any input is set; {} \
                 Co-Simulation instances step at once on {} worker threads{}",
                cs.len(),
                rayon::current_num_threads(),
                if kept.is_empty() {
                    String::new()
                } else {
                    format!(
                        " ({} on the master's thread: its FMU can be instantiated only once per \
                         process)",
                        kept.join(", ")
                    )
                }
            ));
        }
        for b in &plan.loops {
            notes.push(format!(
                "algebraic loop {}: solved {} ({}, tolerance {:e}; [loops])",
                plan.describe_loop(b),
                if jacobi {
                    "at the start (Jacobi sets no input before it has read every output after it)"
                } else {
                    "at every exchange"
                },
                if b.real {
                    b.settings.method.name()
                } else {
                    "substitution: a torn output is not a Real"
                },
                b.settings.tolerance
            ));
        }
        if scenario.record.is_none() {
            // Every output is recorded: one the master cannot read is named.
            for (spec, ex) in scenario.instances.iter().zip(&excluded) {
                for x in ex.iter().filter(|x| x.output) {
                    notes.push(format!(
                        "output {}.{} is not recorded: {}",
                        spec.name, x.name, x.why
                    ));
                }
            }
        }
        let signals = signal_inputs(&scenario, &mds, &excluded, &interfaces, &conns, &mut notes)?;
        let fail = call_failed;
        let mut ready = Vec::new();
        for (i, (spec, (mut slave, structural))) in
            scenario.instances.iter().zip(slaves).enumerate()
        {
            let excluded = slave.excluded.clone();
            for (name, value) in &spec.parameters {
                if structural.iter().all(|(n, ..)| n != name) {
                    apply_parameter(&mut slave, &excluded, name, value)?;
                }
            }
            let t0 = scenario.start_time;
            slave
                .setup_experiment(t0, Some(scenario.stop_time))
                .map_err(|e| fail(&slave, e))?;
            slave
                .enter_initialization_mode(t0)
                .map_err(|e| fail(&slave, e))?;
            // The inputs' values at the start, as FMPy sets them before the
            // initialization ends.
            for s in signals.iter().filter(|s| s.inst == i) {
                s.set(&mut slave, t0, false).map_err(|e| fail(&slave, e))?;
            }
            slave
                .exit_initialization_mode(t0)
                .map_err(|e| fail(&slave, e))?;
            ready.push(slave);
        }
        let mut slaves = ready;
        let (me_signals, signals): (Vec<SignalInput>, Vec<SignalInput>) = signals
            .into_iter()
            .partition(|s| interfaces[s.inst] == Interface::ModelExchange);
        let mut groups = groups(&scenario, &plan_instances, &conns, &interfaces, &mut slaves)?;
        let group_loops: Vec<String> = groups.iter().flat_map(Group::loops).collect();
        if group_loops.is_empty()
            && plan.loops.is_empty()
            && scenario.loops != crate::loops::LoopSettings::default()
        {
            notes.push(
                "[loops] changes nothing: the scenario has no algebraic loop to solve".to_string(),
            );
        }
        for l in group_loops {
            notes.push(format!(
                "algebraic loop {l}: inside a Model Exchange group, solved in every right-hand side \
                 ({}, tolerance {:e}; [loops])",
                scenario.loops.method.name(),
                scenario.loops.tolerance
            ));
        }
        for g in &mut groups {
            let mine: Vec<SignalInput> = me_signals
                .iter()
                .filter(|s| g.members().iter().any(|m| m.inst == s.inst))
                .cloned()
                .collect();
            if !mine.is_empty() {
                g.feed_signals(mine, scenario.start_time);
            }
        }
        let given = scenario.solver.given();
        if groups.is_empty() && !given.is_empty() {
            notes.push(format!(
                "{} change nothing: every instance runs as Co-Simulation, so the master \
                 integrates nothing (interface = \"me\" selects Model Exchange)",
                given.join(", ")
            ));
        }
        if timeline.has_short_last_step() {
            notes.push(format!(
                "the span {} s is not a multiple of the step {} s: the last step is shorter, \
                 {} s, ending at the stop time",
                scenario.stop_time - scenario.start_time,
                scenario.step,
                timeline.step_size(timeline.steps - 1)
            ));
        }
        let extrapolator = match scenario.input_extrapolation {
            Extrapolation::Hold => None,
            Extrapolation::Linear => {
                let caps: Vec<Capability> = (0..n)
                    .map(|i| {
                        let cs = mds[i]
                            .co_simulation
                            .as_ref()
                            .filter(|_| interfaces[i] == Interface::CoSimulation);
                        Capability {
                            gives: cs.is_some_and(|c| c.max_output_derivative_order >= 1),
                            takes: cs.is_some_and(|c| c.can_interpolate_inputs),
                            every_step: multiples[i] == 1,
                        }
                    })
                    .collect();
                let x = Extrapolator::new(&plan, &caps, |i, vr| slaves[i].is_direct(vr));
                if x.is_some() {
                    for s in &mut slaves {
                        let n = s.description.variables().len();
                        s.prepare_derivative_calls(n);
                    }
                }
                notes.push(match &x {
                    Some(x) => format!(
                        "input extrapolation: {} inputs ramp with their sources' output \
                         derivatives ({}); every other input holds",
                        x.ramps.len(),
                        x.ramps.join(", ")
                    ),
                    None => "input_extrapolation = \"linear\" changes nothing: no connection \
                             joins an FMU that gives output derivatives \
                             (maxOutputDerivativeOrder >= 1, stepping at every base step) to \
                             one that interpolates its inputs (FMI 2.0 canInterpolateInputs)"
                        .to_string(),
                });
                x
            }
        };
        if let Some(sc) = &scenario.step_control {
            notes.push(format!(
                "step control: tolerance {:e} on the coupling outputs, steps from {} s between {} \
                 s and {} s, landing on every recorded row ({} s)",
                sc.tol,
                scenario.step,
                sc.min_step,
                sc.max_step,
                scenario.record_interval.unwrap_or(scenario.step)
            ));
            let every = scenario.record_interval.unwrap_or(scenario.step);
            if sc.max_step > every {
                notes.push(format!(
                    "step_control's max_step {} s is longer than the recording interval {every} \
                     s: the steps land on every row, so none is longer than {every} s (record \
                     less often for longer steps)",
                    sc.max_step
                ));
            }
        }
        let coupling = match scenario.step_control {
            Some(_) => super::step_control::coupling_slots(&plan),
            None => Vec::new(),
        };
        let mut ex = Exchanger::new(&plan);
        // The multi-rate mask is filled in the step loop without allocating.
        ex.held.reserve(slaves.len());
        Ok(System {
            scenario,
            slaves,
            plan,
            recorded,
            timeline,
            ex,
            extrapolator,
            groups,
            signals,
            busy: Default::default(),
            interrupt: Default::default(),
            notes,
            step_stats: None,
            coupling_start: vec![(0.0, None); coupling.len()],
            coupling,
            multiples,
            serial,
            stepped: vec![Ok(()); n],
        })
    }
}

/// What error-controlled steps need of a scenario (they roll every
/// Co-Simulation instance back after a rejected step and change its size).
fn check_step_control(
    scenario: &Scenario,
    mds: &[&ModelDescription],
    interfaces: &[Interface],
    multiples: &[u64],
) -> Result<()> {
    if scenario.algorithm != crate::scenario::Algorithm::GaussSeidel {
        fail!(
            Scenario,
            "step_control runs Gauss-Seidel steps only; remove algorithm = \"jacobi\""
        );
    }
    for (k, (i, md)) in scenario.instances.iter().zip(mds).enumerate() {
        if interfaces[k] == Interface::ModelExchange {
            fail!(
                Scenario,
                "step_control: instance {} runs as Model Exchange, whose steps its integrator \
                 controls already; step control applies to Co-Simulation scenarios",
                i.name
            );
        }
        if multiples[k] > 1 {
            fail!(
                Scenario,
                "step_control: instance {} has step_multiple = {}; the two do not combine",
                i.name,
                multiples[k]
            );
        }
        let cs = md.co_simulation.as_ref().expect("a Co-Simulation instance");
        if !cs.can_get_and_set_fmu_state {
            fail!(
                Scenario,
                "step_control rolls a rejected step back with the FMU state functions, but \
                 instance {} declares canGetAndSetFMUstate=\"false\"; run it with fixed steps",
                i.name
            );
        }
        if !cs.can_handle_variable_communication_step_size {
            fail!(
                Scenario,
                "step_control changes the step size, but instance {} declares \
                 canHandleVariableCommunicationStepSize=\"false\"",
                i.name
            );
        }
    }
    Ok(())
}
