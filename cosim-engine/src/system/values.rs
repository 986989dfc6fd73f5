//! What an instance is given besides its connections, checked against its
//! model description before anything runs: parameter and start values as
//! users write them (a number, an integral float, an Enumeration item by
//! name), FMI 3.0 structural parameters (set in Configuration Mode), and
//! signal tables feeding inputs (`crate::signals`).

use std::sync::Arc;

use model_description::{BaseType, Causality, Excluded, ModelDescription, Variability};

use crate::error::{error, fail, Context, Result};
use crate::fmu::slave::{Interface, Slave};
use crate::plan::Connection;
use crate::scenario::{Scenario, Value};
use crate::signals::{SignalInput, Signals};

/// The index of `inst.var` (a name or an FMI 3.0 alias) in its description;
/// a variable the FMI 3.0 view leaves out is named with the reason.
pub(super) fn find_var(
    md: &ModelDescription,
    excluded: &[Excluded],
    inst: &str,
    var: &str,
) -> Result<usize> {
    md.variables()
        .iter()
        .position(|v| v.name == md.resolve(var))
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

/// The view's variables a name stands for: the variable (or alias) of
/// that name, else every element of the FMI 3.0 array of that name, in
/// row-major order, with the array's shape (empty for a scalar).
pub(super) fn find_vars(
    md: &ModelDescription,
    excluded: &[Excluded],
    inst: &str,
    var: &str,
) -> Result<(Vec<usize>, Vec<usize>)> {
    let elements: Vec<usize> = md
        .variables()
        .iter()
        .enumerate()
        .filter(|(_, v)| {
            v.fmi3
                .as_ref()
                .and_then(|e| e.array.as_ref())
                .is_some_and(|(name, _)| name == var)
        })
        .map(|(i, _)| i)
        .collect();
    match elements.first() {
        Some(&first) => {
            let shape = md.variables()[first]
                .fmi3
                .as_ref()
                .and_then(|e| e.array.as_ref());
            Ok((elements, shape.map(|(_, s)| s.clone()).unwrap_or_default()))
        }
        None => Ok((vec![find_var(md, excluded, inst, var)?], Vec::new())),
    }
}

/// A value given for an input that a connection feeds would be
/// overwritten at the first exchange: refused, naming the connection,
/// rather than listed as applied and silently lost.
pub(super) fn refuse_connected_parameters(
    s: &Scenario,
    mds: &[&ModelDescription],
    conns: &[Connection],
) -> Result<()> {
    for (i, spec) in s.instances.iter().enumerate() {
        for name in spec.parameters.keys() {
            let fed = conns.iter().find(|c| {
                c.to.inst == i && mds[i].variables()[c.to.var].name == mds[i].resolve(name)
            });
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

pub(super) fn apply_parameter(
    slave: &mut Slave,
    excluded: &[Excluded],
    name: &str,
    value: &Value,
) -> Result<()> {
    let inst = slave.name.clone();
    let md = &slave.description;
    // A whole FMI 3.0 array: its values as a list, row-major.
    if md.variable(name).is_none() {
        let (elements, shape) =
            find_vars(md, excluded, &inst, name).unwrap_or((Vec::new(), Vec::new()));
        if !shape.is_empty() {
            let Value::Text(list) = value else {
                fail!(
                    Scenario,
                    "parameter {inst}.{name}: it is an array of shape {shape:?}; give its {} \
                     values as a list (\"1 2 3\"), row-major, or set elements ({name}[1])",
                    elements.len()
                );
            };
            let values: Vec<&str> = list
                .split(|c: char| c.is_whitespace() || c == ',')
                .filter(|x| !x.is_empty())
                .collect();
            if values.len() != elements.len() {
                fail!(
                    Scenario,
                    "parameter {inst}.{name}: {} values for an array of shape {shape:?} ({} \
                     elements)",
                    values.len(),
                    elements.len()
                );
            }
            let names: Vec<String> = elements
                .iter()
                .map(|&i| md.variables()[i].name.clone())
                .collect();
            for (element, text) in names.iter().zip(values) {
                apply_parameter(slave, excluded, element, &Value::parse(text))?;
            }
            return Ok(());
        }
    }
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
        let ty = match v.fmi3.as_ref().map(|e| (e.ty, e.ty.range())) {
            Some((t, Some((lo, hi)))) => format!("{} ({lo} to {hi})", t.name()),
            Some((t, None)) => t.name().to_string(),
            None => v.base_type().expect("checked").to_string(),
        };
        error!(
            Scenario,
            "parameter {inst}.{name}: value {value} does not fit its type {ty}"
        )
    };
    let vr = v.value_reference;
    // An integer as users write it: `3`, or `3.0` (integral floats); the
    // FMU's type bounds it (FMI 3.0 Int8 … UInt64, FMI 2.0 32 bits).
    let integer = |value: &Value| -> Result<i64> {
        let whole = match *value {
            Value::Int(i) => Some(i),
            Value::Float(x) if x.fract() == 0.0 && x.abs() <= 2f64.powi(53) => Some(x as i64),
            _ => None,
        };
        let (lo, hi) = v
            .fmi3
            .as_ref()
            .and_then(|e| e.ty.range())
            .unwrap_or((i32::MIN.into(), i32::MAX.into()));
        whole
            .filter(|&i| (lo..=hi).contains(&i128::from(i)))
            .ok_or_else(bad)
    };
    let r = match (v.base_type().expect("checked"), value) {
        (BaseType::Real, Value::Float(x)) => slave.set_real(&[vr], &[*x], 0.0),
        (BaseType::Real, Value::Int(i)) => slave.set_real(&[vr], &[*i as f64], 0.0),
        (BaseType::Integer, Value::Int(_) | Value::Float(_)) => {
            slave.set_integer(&[vr], &[integer(value)?], 0.0)
        }
        (BaseType::Enumeration, Value::Int(_) | Value::Float(_) | Value::Text(_)) => {
            let small = |x: &Value| integer(x).and_then(|i| i32::try_from(i).map_err(|_| bad()));
            let i = enumeration_value(md, &v, value, small)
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
pub(super) fn structural_parameters(
    spec: &crate::scenario::InstanceSpec,
    md3: Option<&model_description::fmi3::ModelDescription3>,
) -> Result<Vec<(String, u32, u64)>> {
    let Some(md3) = md3 else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (name, value) in &spec.parameters {
        let Some(v) = md3.variables().iter().find(|v| {
            let a = v.attributes();
            a.name == *name || a.aliases.iter().any(|al| al.name == *name)
        }) else {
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
/// numbers can hold (Integers whole numbers in their type's range,
/// Enumerations in 32 bits, Booleans 0/1), with the unit the variable declares where both give one. A table
/// that ends before the run or starts after it is noted.
pub(super) fn signal_inputs(
    s: &Scenario,
    mds: &[&ModelDescription],
    excluded: &[&[Excluded]],
    interfaces: &[Interface],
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
            let index = find_var(md, excluded[i], &spec.name, name)
                .map_err(|e| error!(Scenario, "{what}: {e}"))?;
            let v = &md.variables()[index];
            if v.causality() != Causality::Input {
                fail!(
                    Scenario,
                    "{what}: it has causality=\"{}\"; a signal table feeds inputs only",
                    v.causality()
                );
            }
            if let Some(cn) = conns
                .iter()
                .find(|cn| cn.to.inst == i && md.variables()[cn.to.var].name == md.resolve(name))
            {
                fail!(
                    Scenario,
                    "{what}: the input is also connected (from {}.{}); feed it once",
                    s.instances[cn.from.inst].name,
                    mds[cn.from.inst].variables()[cn.from.var].name
                );
            }
            if spec.parameters.keys().any(|p| md.resolve(p) == v.name) {
                fail!(
                    Scenario,
                    "{what}: the scenario also gives it a value; give one of the two"
                );
            }
            let ty = v.base_type().expect("checked when the FMU was opened");
            let column = &table.columns[c];
            // The variable's own range (FMI 3.0 Int8 … UInt64; 32 bits
            // for FMI 2.0 and Enumerations), within the 2^53 that the
            // table's doubles hold exactly.
            let (lo, hi) = match (&v.fmi3, ty) {
                (Some(e), BaseType::Integer) => e.ty.range().expect("an integer type"),
                _ => (i32::MIN.into(), i32::MAX.into()),
            };
            let exact = 2f64.powi(53);
            let whole = column.iter().all(|&x| {
                x.fract() == 0.0
                    && x.abs() <= exact
                    && (lo as f64) <= x
                    && x <= (hi as f64).min(exact)
            });
            let range = format!("whole numbers from {lo} to {}", hi.min(1 << 53));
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
                        "{what}: an {} input takes {range} only",
                        v.fmi3
                            .as_ref()
                            .map_or(ty.to_string(), |e| e.ty.name().to_string())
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
        // A Co-Simulation instance gets its inputs at communication points
        // only: a jump or change between them reaches it up to a step late.
        if interfaces[i] == Interface::CoSimulation {
            let held: Vec<usize> = out
                .iter()
                .filter(|x| x.inst == i && x.held)
                .map(|x| x.column)
                .collect();
            let between: Vec<f64> = table
                .events(&held)
                .into_iter()
                .filter(|&e| {
                    let k = (e - s.start_time) / s.step;
                    e > s.start_time && e < s.stop_time && (k - k.round()).abs() > 1e-9 * k.max(1.0)
                })
                .collect();
            if let Some(first) = between.first() {
                notes.push(format!(
                    "input signals of {} ({}): {} jump(s) or change(s) fall between communication \
                     points (the first at {first} s); a Co-Simulation instance gets them at the next \
                     point, up to one step ({} s) late — the master does not shorten steps",
                    spec.name,
                    path.display(),
                    between.len(),
                    s.step
                ));
            }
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
