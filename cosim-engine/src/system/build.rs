//! Building a [`System`]: open the FMUs, check the parameters and
//! connections against their model descriptions, derive the exchange plan
//! and the Model Exchange groups, instantiate and initialize.

use std::sync::Arc;

use crate::error::{error, fail, Context, Result};
use model_description::{BaseType, Causality, Excluded, ModelDescription, Variability};

use crate::exchange::Exchanger;
use crate::fmu::archive::FmuArchive;
use crate::fmu::slave::{CallError, Interface, Slave, Verbosity};
use crate::me::group::{Group, Member, Settings};
use crate::plan::{self, Connection, PlanInstance, VarRef};
use crate::scenario::{Endpoint, Scenario, Transform, Value};
use crate::signals::{SignalInput, Signals};
use crate::timeline::Timeline;

use super::{record_every, System, BYTES_PER_VALUE, MAX_RESULTS_BYTES};

fn find_var(md: &ModelDescription, excluded: &[Excluded], inst: &str, var: &str) -> Result<usize> {
    md.variables()
        .iter()
        .position(|v| v.name == var)
        .ok_or_else(|| match excluded.iter().find(|x| x.name == var) {
            Some(x) => error!(
                Scenario,
                "{inst}.{var}: the master cannot exchange this FMI 3.0 variable: {}", x.why
            ),
            None => error!(
                Scenario,
                "{inst}.{var}: {} ({}) has no variable {var:?}", inst, md.model_name
            ),
        })
}

fn compatible(a: BaseType, b: BaseType) -> bool {
    use BaseType::*;
    a == b || matches!((a, b), (Integer, Enumeration) | (Enumeration, Integer))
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
        let from = VarRef {
            inst: idx(&a.instance),
            var: find_var(
                mds[idx(&a.instance)],
                excluded[idx(&a.instance)],
                &a.instance,
                &a.variable,
            )?,
        };
        let to = VarRef {
            inst: idx(&b.instance),
            var: find_var(
                mds[idx(&b.instance)],
                excluded[idx(&b.instance)],
                &b.instance,
                &b.variable,
            )?,
        };
        check(&mut out, from, to, &text, *tf)?;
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

/// A value given for an input that a connection feeds would be
/// overwritten at the first exchange: refused, naming the connection,
/// rather than listed as applied and silently lost.
fn refuse_connected_parameters(
    s: &Scenario,
    mds: &[&ModelDescription],
    conns: &[Connection],
) -> Result<()> {
    for (i, spec) in s.instances.iter().enumerate() {
        for name in spec.parameters.keys() {
            let fed = conns
                .iter()
                .find(|c| c.to.inst == i && mds[i].variables()[c.to.var].name == *name);
            if let Some(c) = fed {
                let from = &s.instances[c.from.inst].name;
                let var = &mds[c.from.inst].variables()[c.from.var].name;
                fail!(
                    Scenario,
                    "parameter {}.{name}: this input is connected ({from}.{var} -> {}.{name}), \
                     so the value given for it would be overwritten at the first exchange; \
                     remove the value or the connection",
                    spec.name,
                    spec.name
                );
            }
        }
    }
    Ok(())
}

fn apply_parameter(
    slave: &mut Slave,
    excluded: &[Excluded],
    name: &str,
    value: &Value,
) -> Result<()> {
    let inst = slave.name.clone();
    let md = &slave.description;
    let v = md
        .variable(name)
        .ok_or_else(|| match excluded.iter().find(|x| x.name == name) {
            Some(x) => error!(
                Scenario,
                "parameter {inst}.{name}: the master cannot set this FMI 3.0 variable: {}", x.why
            ),
            None => error!(
                Scenario,
                "parameter {inst}.{name}: {} has no variable {name:?}", md.model_name
            ),
        })?
        .clone();
    if !matches!(v.causality(), Causality::Parameter | Causality::Input) {
        fail!(Scenario,
            "parameter {inst}.{name}: it has causality=\"{}\"; only parameters and inputs can be set",
            v.causality()
        );
    }
    let bad = || {
        error!(
            Scenario,
            "parameter {inst}.{name}: value {value} does not fit its type {}",
            v.base_type().unwrap()
        )
    };
    let vr = v.value_reference;
    // An integer as users write it: `3`, or `3.0` (integral floats), 32 bits.
    let integer = |value: &Value| -> Result<i32> {
        let whole = match *value {
            Value::Int(i) => i32::try_from(i).ok(),
            Value::Float(x) if x.fract() == 0.0 && x.abs() <= f64::from(i32::MAX) => Some(x as i32),
            _ => None,
        };
        whole.ok_or_else(bad)
    };
    let r = match (v.base_type().expect("checked"), value) {
        (BaseType::Real, Value::Float(x)) => slave.set_real(&[vr], &[*x], 0.0),
        (BaseType::Real, Value::Int(i)) => slave.set_real(&[vr], &[*i as f64], 0.0),
        (BaseType::Integer, Value::Int(_) | Value::Float(_)) => {
            slave.set_integer(&[vr], &[integer(value)?], 0.0)
        }
        (BaseType::Enumeration, Value::Int(_) | Value::Float(_) | Value::Text(_)) => {
            let i = enumeration_value(md, &v, value, integer)
                .map_err(|why| error!(Scenario, "parameter {inst}.{name}: value {value} {why}"))?;
            slave.set_enumeration(&[vr], &[i], 0.0)
        }
        (BaseType::Boolean, Value::Bool(b)) => slave.set_boolean(&[vr], &[i32::from(*b)], 0.0),
        (BaseType::String, Value::Text(t)) => slave.set_string(vr, t, 0.0),
        _ => return Err(bad()),
    };
    r.map_err(|e| {
        error!(
            Call,
            "parameter {inst}.{name} = {value}: {} returned {}; FMU log:\n  {}",
            e.call,
            e.status_name(),
            slave.log_tail().join("\n  ")
        )
    })
}

/// An Enumeration value given by its item's name (case as declared) or by
/// its number, checked against the declared type's items where the file
/// lists them; the refusal lists them.
fn enumeration_value(
    md: &ModelDescription,
    v: &model_description::ScalarVariable,
    value: &Value,
    integer: impl Fn(&Value) -> Result<i32>,
) -> std::result::Result<i32, String> {
    let items = md.enumeration_items(v);
    let listed = || {
        let list: Vec<String> = items
            .iter()
            .map(|i| format!("{} = {}", i.name, i.value))
            .collect();
        format!("its items are {}", list.join(", "))
    };
    let found = match value {
        Value::Text(t) => match items.iter().find(|i| i.name == *t) {
            Some(i) => i.value,
            None if items.is_empty() => {
                return Err(format!(
                    "is not a number, and its type {:?} lists no items to name",
                    v.declared_type().unwrap_or("")
                ))
            }
            None => return Err(format!("names no item of its type; {}", listed())),
        },
        _ => integer(value).map_err(|_| "is not a whole 32-bit number".to_string())?,
    };
    if !items.is_empty() && !items.iter().any(|i| i.value == found) {
        return Err(format!("is no item of its type; {}", listed()));
    }
    Ok(found)
}

/// The FMI 3.0 structural parameters among an instance's values (name,
/// value reference, value), checked: UInt64 (the type array dimensions
/// take), a whole non-negative number.
fn structural_parameters(
    spec: &crate::scenario::InstanceSpec,
    md3: Option<&model_description::fmi3::ModelDescription3>,
) -> Result<Vec<(String, u32, u64)>> {
    let Some(md3) = md3 else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (name, value) in &spec.parameters {
        let Some(v) = md3
            .variables()
            .iter()
            .find(|v| v.attributes().name == *name)
        else {
            continue;
        };
        if v.attributes().causality != Some(Causality::StructuralParameter) {
            continue;
        }
        let what = format!("parameter {}.{name} (a structural parameter)", spec.name);
        if !matches!(v, model_description::fmi3::Variable3::UInt64(_)) {
            fail!(
                Scenario,
                "{what}: its type is {}; the master sets UInt64 structural parameters only",
                v.type_name()
            );
        }
        let n = match *value {
            Value::Int(i) => u64::try_from(i).ok(),
            Value::Float(x)
                if x.fract() == 0.0 && (0.0..=9.007_199_254_740_992e15).contains(&x) =>
            {
                Some(x as u64)
            }
            _ => None,
        };
        let n =
            n.ok_or_else(|| error!(Scenario, "{what}: value {value} is not a whole number ≥ 0"))?;
        out.push((name.clone(), v.attributes().value_reference, n));
    }
    Ok(out)
}

/// The inputs each instance takes from its signal table, checked: every
/// column names an unconnected input of that instance, of a type a table of
/// numbers can hold (Integers, Enumerations whole 32-bit numbers, Booleans
/// 0/1), with the unit the variable declares where both give one. A table
/// that ends before the run or starts after it is noted.
fn signal_inputs(
    s: &Scenario,
    mds: &[&ModelDescription],
    conns: &[Connection],
    notes: &mut Vec<String>,
) -> Result<Vec<SignalInput>> {
    let mut out = Vec::new();
    for (i, (spec, path)) in s.instances.iter().zip(&s.input_paths).enumerate() {
        let Some(path) = path else { continue };
        let table =
            Arc::new(Signals::read(path).with_context(|| format!("instance {}", spec.name))?);
        let md = mds[i];
        for (c, name) in table.names.iter().enumerate() {
            let what = format!(
                "instance {}: input signal {name:?} of {}",
                spec.name,
                path.display()
            );
            let v = md.variable(name).ok_or_else(|| {
                error!(
                    Scenario,
                    "{what}: {} has no variable of that name", md.model_name
                )
            })?;
            if v.causality() != Causality::Input {
                fail!(
                    Scenario,
                    "{what}: it has causality=\"{}\"; a signal table feeds inputs only",
                    v.causality()
                );
            }
            if let Some(cn) = conns
                .iter()
                .find(|cn| cn.to.inst == i && md.variables()[cn.to.var].name == *name)
            {
                fail!(
                    Scenario,
                    "{what}: the input is also connected (from {}.{}); feed it once",
                    s.instances[cn.from.inst].name,
                    mds[cn.from.inst].variables()[cn.from.var].name
                );
            }
            if spec.parameters.contains_key(name) {
                fail!(
                    Scenario,
                    "{what}: the scenario also gives it a value; give one of the two"
                );
            }
            let ty = v.base_type().expect("checked when the FMU was opened");
            let column = &table.columns[c];
            let whole = column
                .iter()
                .all(|x| x.fract() == 0.0 && x.abs() <= f64::from(i32::MAX));
            match ty {
                BaseType::String => fail!(
                    Scenario,
                    "{what}: a String input cannot come from a table of numbers"
                ),
                BaseType::Boolean if column.iter().any(|&x| x != 0.0 && x != 1.0) => {
                    fail!(
                        Scenario,
                        "{what}: a Boolean input takes 0/1 or true/false only"
                    )
                }
                BaseType::Integer | BaseType::Enumeration if !whole => {
                    fail!(
                        Scenario,
                        "{what}: an {ty} input takes whole 32-bit numbers only"
                    )
                }
                _ => {}
            }
            if let (Some(a), Some(b)) = (table.units[c].as_deref(), v.unit()) {
                if a != b && !a.is_empty() {
                    fail!(
                        Scenario,
                        "{what}: the table's unit {a:?} is not the input's {b:?}"
                    );
                }
            }
            let continuous = ty == BaseType::Real && v.variability() == Variability::Continuous;
            out.push(SignalInput {
                inst: i,
                name: name.clone(),
                vr: v.value_reference,
                ty,
                held: !continuous,
                signals: table.clone(),
                column: c,
            });
        }
        let (a, b) = table.span();
        if a > s.start_time || b < s.stop_time {
            notes.push(format!(
                "input signals of {} ({}) cover {a} s to {b} s of the run's {} s to {} s: \
                 outside them the first and last rows hold",
                spec.name,
                path.display(),
                s.start_time,
                s.stop_time
            ));
        }
    }
    Ok(out)
}

/// The Model Exchange instances in groups: those connected to each other
/// (either way) are integrated together. Each group gets the plan of its
/// internal connections (an algebraic loop through them is refused here)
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
        let settings = Settings {
            method: s.solver.method,
            rtol,
            atol: s.solver.atol.unwrap_or(rtol),
            max_step: s.solver.max_step,
        };
        let mut g = Group::new(members, gplan, settings, s.start_time);
        g.fed_from_outside = conns
            .iter()
            .any(|c| inside.contains(&c.to.inst) && !inside.contains(&c.from.inst));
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
        let mds: Vec<&ModelDescription> = archives.iter().map(|a| &a.description).collect();
        let excluded: Vec<&[Excluded]> = archives.iter().map(|a| &a.excluded[..]).collect();
        let conns = connections(&scenario, &mds, &excluded)?;
        refuse_connected_parameters(&scenario, &mds, &conns)?;
        let plan_instances: Vec<PlanInstance> = scenario
            .instances
            .iter()
            .zip(&mds)
            .map(|(i, md)| PlanInstance {
                name: &i.name,
                md,
                no_feedthrough: i.direct_feedthrough == Some(false),
            })
            .collect();
        let mut plan = plan::plan(&plan_instances, &conns)?;
        let recorded = match &scenario.record {
            None => (0..plan.slots.len()).collect(),
            Some(list) => {
                let mut cols = Vec::new();
                for e in list {
                    let name = e.to_string();
                    let slot = match plan.slot(&name) {
                        Some(s) => s,
                        None => {
                            let inst = scenario
                                .instances
                                .iter()
                                .position(|i| i.name == e.instance)
                                .expect("checked when parsing");
                            let var = find_var(mds[inst], excluded[inst], &e.instance, &e.variable)
                                .context("record")?;
                            plan.add_probe(&plan_instances, VarRef { inst, var })
                        }
                    };
                    cols.push(slot);
                }
                cols
            }
        };
        plan.drop_unused_reads(&recorded);
        let timeline = Timeline::new(scenario.start_time, scenario.stop_time, scenario.step)
            .map_err(|e| error!(Scenario, "{}: {e}", scenario.name))?;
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
        let mut notes = Vec::new();
        let signals = signal_inputs(&scenario, &mds, &conns, &mut notes)?;
        let mut slaves = Vec::new();
        for (i, ((spec, archive), &interface)) in scenario
            .instances
            .iter()
            .zip(archives.iter().cloned())
            .zip(&interfaces)
            .enumerate()
        {
            let excluded = archive.excluded.clone();
            let structural = structural_parameters(spec, archive.fmi3.as_ref())?;
            let mut slave = Slave::instantiate_as(archive, &spec.name, verbosity, interface)?;
            let fail = |s: &Slave, e: CallError| {
                error!(
                    Call,
                    "instance {}: {} returned {}; FMU log:\n  {}",
                    s.name,
                    e.call,
                    e.status_name(),
                    s.log_tail().join("\n  ")
                )
            };
            if !structural.is_empty() {
                let (vrs, values): (Vec<u32>, Vec<u64>) =
                    structural.iter().map(|&(_, vr, v)| (vr, v)).unzip();
                slave
                    .configure(&vrs, &values)
                    .map_err(|e| fail(&slave, e))?;
            }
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
            slaves.push(slave);
        }
        let (me_signals, signals): (Vec<SignalInput>, Vec<SignalInput>) = signals
            .into_iter()
            .partition(|s| interfaces[s.inst] == Interface::ModelExchange);
        let mut groups = groups(&scenario, &plan_instances, &conns, &interfaces, &mut slaves)?;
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
        let ex = Exchanger::new(&plan);
        Ok(System {
            scenario,
            slaves,
            plan,
            recorded,
            timeline,
            ex,
            groups,
            signals,
            busy: Default::default(),
            interrupt: Default::default(),
            notes,
        })
    }
}
