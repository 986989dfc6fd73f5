//! `harness inspect FMU`: variables, capabilities and model structure of
//! any FMI 2.0 or FMI 3.0 FMU.

use model_description::fmi3::ModelDescription3;
use model_description::{BaseType, Excluded, ModelDescription, ScalarVariable, StartValue};
use std::fmt::Write;

/// A human-readable report of the model description: `md` as the master
/// exchanges it (an FMI 3.0 FMU's scalar view), `fmi3` its own FMI 3.0
/// description (state counts with array elements), `excluded` what the
/// view leaves out and why — said, not dropped.
pub fn report(
    md: &ModelDescription,
    fmi3: Option<&ModelDescription3>,
    excluded: &[Excluded],
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "model      {}", md.model_name);
    let _ = writeln!(s, "FMI        {}", md.fmi_version);
    let _ = writeln!(s, "GUID       {}", md.guid);
    if let Some(d) = &md.description {
        let _ = writeln!(s, "about      {d}");
    }
    if let Some(t) = &md.generation_tool {
        let _ = writeln!(s, "generator  {t}");
    }
    match &md.co_simulation {
        Some(cs) => {
            let _ = writeln!(s, "co-simulation, modelIdentifier {}", cs.model_identifier);
            let flags = [
                (
                    "canHandleVariableCommunicationStepSize",
                    cs.can_handle_variable_communication_step_size,
                ),
                ("canGetAndSetFMUstate", cs.can_get_and_set_fmu_state),
                ("canSerializeFMUstate", cs.can_serialize_fmu_state),
                ("canInterpolateInputs", cs.can_interpolate_inputs),
                (
                    "providesDirectionalDerivative",
                    cs.provides_directional_derivative,
                ),
                (
                    "canBeInstantiatedOnlyOncePerProcess",
                    cs.can_be_instantiated_only_once_per_process,
                ),
                ("needsExecutionTool", cs.needs_execution_tool),
            ];
            for (name, on) in flags {
                let _ = writeln!(s, "  {name:<40} {on}");
            }
        }
        None => {
            let _ = writeln!(s, "no Co-Simulation interface");
        }
    }
    // FMI 3.0 counts array elements (fmi3GetNumberOfContinuousStates);
    // structural parameters at their start values.
    let (states, indicators) = match fmi3.and_then(|d| d.declared_state_sizes()) {
        Some((x, z)) => (x, z),
        None => (
            md.model_structure.derivatives().len() as u64,
            u64::from(md.number_of_event_indicators.unwrap_or(0)),
        ),
    };
    match &md.model_exchange {
        Some(me) => {
            let _ = writeln!(
                s,
                "model exchange, modelIdentifier {}: {} states, {} event indicators \
                 (the master integrates it: `interface = \"me\"`{})",
                me.model_identifier,
                states,
                indicators,
                if md.co_simulation.is_some() {
                    ""
                } else {
                    ", the default here"
                }
            );
        }
        None => {
            let _ = writeln!(s, "no Model Exchange interface");
        }
    }
    if let Some(de) = &md.default_experiment {
        let attrs: Vec<String> = [
            ("startTime", de.start_time),
            ("stopTime", de.stop_time),
            ("tolerance", de.tolerance),
            ("stepSize", de.step_size),
        ]
        .iter()
        .filter_map(|(n, v)| v.map(|v| format!("{n}=\"{v:?}\"")))
        .collect();
        let _ = writeln!(s, "default experiment: {}", attrs.join(" "));
    }
    let _ = writeln!(
        s,
        "\n{:<24} {:>6} {:<11} {:<12} {:<11} {:<10} {:<8}  description",
        "name", "vr", "type", "causality", "variability", "start", "unit"
    );
    for v in md.variables() {
        // An FMI 3.0 array is one row, named with its shape (the view has a
        // variable per element, `name[i,j]`, which the columns carry).
        let Some(name) = shown(v) else { continue };
        let ty = match &v.fmi3 {
            Some(e) => e.ty.name().to_string(),
            None => v
                .base_type()
                .map_or("?".to_string(), |t: BaseType| t.to_string()),
        };
        let vr = v.fmi3.as_ref().map_or(v.value_reference, |e| e.vr);
        let start = match v.start() {
            Some(StartValue::Real(x)) => format!("{x:?}"),
            Some(StartValue::Integer(x)) => x.to_string(),
            Some(StartValue::Boolean(x)) => x.to_string(),
            Some(StartValue::String(x)) => format!("{x:?}"),
            None => String::new(),
        };
        // FMI 3.0: the file's own text (64-bit values, the array's first).
        let start = match (&v.fmi3, fmi3) {
            (Some(e), Some(d)) => {
                let all = d
                    .by_value_reference(e.vr)
                    .map(|x| x.start_values())
                    .unwrap_or_default();
                match all.as_slice() {
                    [] => String::new(),
                    [one] if e.ty == model_description::Type3::String => format!("{one:?}"),
                    [one] => one.to_string(),
                    [first, ..] => format!("{first} …"),
                }
            }
            _ => start,
        };
        let _ = writeln!(
            s,
            "{:<24} {:>6} {:<11} {:<12} {:<11} {:<10} {:<8}  {}",
            name,
            vr,
            ty,
            v.causality().to_string(),
            v.variability().to_string(),
            start,
            v.unit().unwrap_or(""),
            v.description.as_deref().unwrap_or("")
        );
    }
    let enums: Vec<String> = md
        .variables()
        .iter()
        .filter(|v| !md.enumeration_items(v).is_empty())
        .map(|v| {
            let items: Vec<String> = md
                .enumeration_items(v)
                .iter()
                .map(|i| format!("{} = {}", i.name, i.value))
                .collect();
            format!("  {:<22} {}", v.name, items.join(", "))
        })
        .collect();
    if !enums.is_empty() {
        // Values can be given by these names in scenarios and `--set`.
        let _ = writeln!(
            s,
            "\nenumeration items (by name or value in scenarios and --set):"
        );
        for line in enums {
            let _ = writeln!(s, "{line}");
        }
    }
    if !excluded.is_empty() {
        let _ = writeln!(s, "\nnot exchanged by the master (FMI 3.0):");
        for x in excluded {
            let _ = writeln!(s, "  {:<22} {}", x.name, x.why);
        }
    }
    let _ = writeln!(s, "\noutputs and their direct dependencies:");
    for u in md.model_structure.outputs() {
        let Some(name) = md.variable_by_index(u.index).and_then(shown) else {
            continue;
        };
        let deps = match &u.dependencies {
            None => "(all inputs)".to_string(),
            Some(d) if d.0.is_empty() => "(none)".to_string(),
            Some(d) => {
                let mut names: Vec<String> = Vec::new();
                for v in d.0.iter().filter_map(|&i| md.variable_by_index(i)) {
                    let n = array_name(v);
                    if !names.contains(&n) {
                        names.push(n);
                    }
                }
                names.join(", ")
            }
        };
        let _ = writeln!(s, "  {name:<22} <- {deps}");
    }
    s
}

/// The name a row shows: a scalar's own, an FMI 3.0 array's with its
/// shape on its first element (`m[2,3]`), none on its other elements.
fn shown(v: &ScalarVariable) -> Option<String> {
    match v
        .fmi3
        .as_ref()
        .and_then(|e| Some((e.index, e.array.as_ref()?)))
    {
        None => Some(v.name.clone()),
        Some((0, (name, shape))) => {
            let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
            Some(format!("{name}[{}]", dims.join(",")))
        }
        Some(_) => None,
    }
}

/// A variable's name, or its array's for an element.
fn array_name(v: &ScalarVariable) -> String {
    match v.fmi3.as_ref().and_then(|e| e.array.as_ref()) {
        Some((name, _)) => name.clone(),
        None => v.name.clone(),
    }
}
