//! The FMI 3.0 `modelDescription.xml` of a model, from the same
//! [`ModelTable`] as its FMI 2.0 description (see `crate::fmi2::xml`): one
//! declaration, both dialects. What FMI 3.0 spells differently is decided
//! here: variables as `<Float64>`, `<Int32>`, `<Boolean>`, `<String>` and,
//! for the declared modes, `<Enumeration>` with `<EnumerationType>`s; the
//! independent variable `time`; structural parameters as `<UInt64>` and
//! the state matrices as arrays whose `<Dimension>`s refer to them (their
//! FMI 2.0 scalar elements are not declared); ModelStructure by value
//! reference.

use model_description as md;
use model_description::fmi3::*;
use model_description::{Causality, Initial, KindList};

use crate::logger::LOG_CATEGORIES;
use crate::table::{Access, ArrayVar, Dim, EnumType, ModelTable, Var, TIME_VR};

/// Namespace of the name-based UUIDs of FMI 3.0 instantiation tokens.
const TOKEN_NAMESPACE: uuid::Uuid =
    uuid::Uuid::from_u128(0x6a1f_52e4_0c3b_4f7e_9d21_5be0_7a4c_c3de);

/// The instantiation token: a UUIDv5 of the description written with an
/// empty token and without provenance, like the FMI 2.0 GUID.
pub fn instantiation_token<M>(table: &ModelTable<M>) -> String {
    let xml = md::to_xml3(&build(table, "")).expect("our own description serializes");
    format!(
        "{{{}}}",
        uuid::Uuid::new_v5(&TOKEN_NAMESPACE, xml.as_bytes())
    )
}

/// The typed FMI 3.0 description, with provenance attributes.
pub fn model_description3<M>(table: &ModelTable<M>) -> ModelDescription3 {
    let mut d = build(table, table.instantiation_token());
    d.generation_tool = Some(format!(
        "wmr-fmu {} (fmi-export, FMI 3.0 dialect; {})",
        env!("CARGO_PKG_VERSION"),
        crate::description_common::build_info()
    ));
    d.generation_date_and_time = Some(crate::description_common::generation_date_and_time());
    d
}

/// `modelDescription.xml` (FMI 3.0) as text.
pub fn model_description3_xml<M>(table: &ModelTable<M>) -> String {
    md::to_xml3(&model_description3(table)).expect("our own description serializes")
}

/// The ModelStructure entry of an unknown: its knowns by value reference
/// (an array element stands for its array).
fn dependencies<M>(table: &ModelTable<M>, value_reference: u32, v: &Var<M>) -> Unknown3 {
    let deps: Option<Vec<u32>> = v.depends_on.as_ref().map(|d| {
        let mut vrs: Vec<u32> = d.iter().map(|n| table.known_vr3(n)).collect();
        vrs.sort_unstable();
        vrs.dedup();
        vrs
    });
    Unknown3 {
        value_reference,
        dependencies_kind: deps
            .as_ref()
            .map(|d| KindList(vec![md::DependencyKind::Dependent; d.len()])),
        dependencies: deps.map(md::IndexList),
    }
}

fn build<M>(table: &ModelTable<M>, token: &str) -> ModelDescription3 {
    let info = &table.info;
    assert!(
        table.by_value_reference(TIME_VR).is_none(),
        "value reference {TIME_VR} is reserved for time in FMI 3.0"
    );
    let float_types = float_types(table);
    let mut variables = vec![Variable3::Float64(VariableAttributes3 {
        name: "time".into(),
        value_reference: TIME_VR,
        description: Some("Simulation time".into()),
        causality: Some(Causality::Independent),
        variability: Some(md::Variability::Continuous),
        declared_type: Some(float_type_name(Some("s"), None)),
        ..Default::default()
    })];
    variables.extend(
        table
            .vars
            .iter()
            .filter(|v| v.element_of.is_none())
            .map(|v| variable(table, v)),
    );
    for a in &table.arrays {
        variables.extend(array_variables(table, a));
    }

    let mut units: Vec<&str> = table.vars.iter().filter_map(|v| v.unit).collect();
    units.push("s");
    units.sort_unstable();
    units.dedup();
    let units = units
        .into_iter()
        .map(|u| md::Unit {
            name: u.to_string(),
            base_unit: crate::description_common::base_unit(u),
            display_units: vec![],
        })
        .collect();

    let mut enums: Vec<&EnumType> = Vec::new();
    for e in table.vars.iter().filter_map(|v| v.enumeration) {
        if !enums.iter().any(|t| t.name == e.name) {
            enums.push(e);
        }
    }
    let type_definitions = Some(TypeDefinitions3 {
        types: float_types
            .into_iter()
            .map(|(unit, nominal)| {
                TypeDefinitionKind3::Float64Type(TypeDefinition3 {
                    name: float_type_name(unit, nominal),
                    unit: unit.map(Into::into),
                    nominal: nominal.map(|n| n.to_string()),
                    ..Default::default()
                })
            })
            .chain(enums.into_iter().map(|e| {
                TypeDefinitionKind3::EnumerationType(TypeDefinition3 {
                    name: e.name.into(),
                    description: Some(e.description.into()),
                    items: e
                        .items
                        .iter()
                        .map(|&(name, value, description)| Item3 {
                            name: name.into(),
                            value: i64::from(value),
                            description: Some(description.into()),
                        })
                        .collect(),
                    ..Default::default()
                })
            }))
            .collect(),
    });

    let mut initial_unknowns: Vec<Unknown3> = (0..table.vars.len())
        .filter(|&i| table.vars[i].element_of.is_none() && table.is_initial_unknown(i))
        .map(|i| Unknown3 {
            value_reference: table.vars[i].value_reference,
            ..Default::default()
        })
        .collect();
    initial_unknowns.extend(table.arrays.iter().flat_map(|a| {
        [a.value_reference, a.value_reference + 1].map(|vr| Unknown3 {
            value_reference: vr,
            ..Default::default()
        })
    }));
    let structure = ModelStructure3 {
        outputs: table
            .vars
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .map(|v| dependencies(table, v.value_reference, v))
            .collect(),
        // In the order of the state vector: scalar states, then the arrays.
        continuous_state_derivatives: table
            .states
            .iter()
            .filter(|&&(s, _)| table.vars[s].element_of.is_none())
            .map(|&(_, d)| dependencies(table, table.vars[d].value_reference, &table.vars[d]))
            .chain(table.arrays.iter().enumerate().map(|(k, a)| {
                dependencies(
                    table,
                    a.value_reference + 1,
                    table.array_derivative_element(k),
                )
            }))
            .collect(),
        initial_unknowns,
        event_indicators: table
            .vars
            .iter()
            .filter(|v| v.event_indicator)
            .map(|v| dependencies(table, v.value_reference, v))
            .collect(),
        ..Default::default()
    };

    ModelDescription3 {
        fmi_version: "3.0".into(),
        model_name: info.model_name.into(),
        instantiation_token: token.into(),
        description: Some(info.description.into()),
        author: Some(info.author.into()),
        version: Some(info.version.into()),
        license: Some("MIT OR Apache-2.0".into()),
        variable_naming_convention: Some("flat".into()),
        model_exchange: Some(ModelExchange3 {
            model_identifier: info.model_identifier.into(),
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivatives: table.directional_derivatives,
            ..Default::default()
        }),
        co_simulation: Some(CoSimulation3 {
            model_identifier: info.model_identifier.into(),
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivatives: table.directional_derivatives,
            can_handle_variable_communication_step_size: true,
            max_output_derivative_order: table.output_derivative_order(),
            ..Default::default()
        }),
        unit_definitions: Some(UnitDefinitions3 { units }),
        type_definitions,
        log_categories: Some(LogCategories3 {
            categories: LOG_CATEGORIES
                .iter()
                .map(|(n, d)| Category3 {
                    name: n.to_string(),
                    description: Some(d.to_string()),
                })
                .collect(),
        }),
        default_experiment: Some(DefaultExperiment3 {
            start_time: Some(info.start_time),
            stop_time: Some(info.stop_time),
            tolerance: None,
            step_size: Some(info.step_size),
        }),
        model_variables: ModelVariables3 { variables },
        model_structure: structure,
        ..Default::default()
    }
}

/// The state array and its derivative array, sized by `<Dimension>`s.
fn array_variables<M>(table: &ModelTable<M>, a: &ArrayVar<M>) -> [Variable3; 2] {
    let dimensions: Vec<Dimension3> = a
        .dims
        .iter()
        .map(|d| match *d {
            Dim::Fixed(n) => Dimension3 {
                start: Some(n as u64),
                value_reference: None,
            },
            Dim::Of(p) => Dimension3 {
                start: None,
                value_reference: Some(
                    table
                        .by_name(p)
                        .expect("checked in ModelTable")
                        .value_reference,
                ),
            },
        })
        .collect();
    let state = VariableAttributes3 {
        name: a.name.into(),
        value_reference: a.value_reference,
        description: Some(a.description.into()),
        causality: Some(Causality::Local),
        variability: Some(md::Variability::Continuous),
        initial: Some(Initial::Calculated),
        declared_type: Some(float_type_name(None, Some(a.nominal))),
        dimensions: dimensions.clone(),
        ..Default::default()
    };
    let derivative = VariableAttributes3 {
        name: format!("der({})", a.name),
        value_reference: a.value_reference + 1,
        description: Some(a.derivative_description.into()),
        derivative: Some(a.value_reference),
        declared_type: None,
        ..state.clone()
    };
    [Variable3::Float64(state), Variable3::Float64(derivative)]
}

/// The (unit, nominal) pairs the Real variables declare, `s` for time
/// first, each once.
fn float_types<M>(table: &ModelTable<M>) -> Vec<(Option<&'static str>, Option<f64>)> {
    let mut out: Vec<(Option<&'static str>, Option<f64>)> = vec![(Some("s"), None)];
    for a in &table.arrays {
        if !out.contains(&(None, Some(a.nominal))) {
            out.push((None, Some(a.nominal)));
        }
    }
    for v in &table.vars {
        if matches!(v.access, Access::Real { .. }) && (v.unit.is_some() || v.nominal.is_some()) {
            let key = (v.unit, v.nominal);
            if !out.contains(&key) {
                out.push(key);
            }
        }
    }
    out
}

/// The name of the `<Float64Type>` of a unit and nominal value: the unit,
/// with the nominal value when there is one.
fn float_type_name(unit: Option<&str>, nominal: Option<f64>) -> String {
    match (unit, nominal) {
        (Some(u), None) => u.to_string(),
        (Some(u), Some(n)) => format!("{u} (nominal {n})"),
        (None, Some(n)) => format!("nominal {n}"),
        (None, None) => unreachable!("only variables with a unit or a nominal get a type"),
    }
}

/// One variable element. The FMI 2.0 `initial` is kept where FMI 3.0 allows
/// the same (it does for every combination our tables declare).
fn variable<M>(table: &ModelTable<M>, v: &Var<M>) -> Variable3 {
    let text = |x: Option<f64>| x.map(|x| x.to_string());
    let mut a = VariableAttributes3 {
        name: v.name.into(),
        value_reference: v.value_reference,
        description: Some(v.description.into()),
        causality: Some(v.causality),
        variability: Some(v.variability),
        initial: v.initial,
        ..Default::default()
    };
    match &v.access {
        Access::Real { start, .. } => {
            if v.unit.is_some() || v.nominal.is_some() {
                a.declared_type = Some(float_type_name(v.unit, v.nominal));
            }
            a.min = text(v.min);
            a.max = text(v.max);
            a.start = text(*start);
            a.derivative = v.derivative_of.map(|s| {
                table
                    .by_name(s)
                    .expect("checked in ModelTable")
                    .value_reference
            });
            Variable3::Float64(a)
        }
        Access::Integer { start, .. } if v.structural => {
            a.start = start.map(|s| s.to_string());
            a.causality = Some(Causality::StructuralParameter);
            a.min = v.min.map(|m| (m as u64).to_string());
            a.max = v.max.map(|m| (m as u64).to_string());
            Variable3::UInt64(a)
        }
        Access::Integer { start, .. } => {
            a.start = start.map(|s| s.to_string());
            match v.enumeration {
                Some(e) => {
                    a.declared_type = Some(e.name.into());
                    Variable3::Enumeration(a)
                }
                None => {
                    a.min = v.min.map(|m| (m as i32).to_string());
                    a.max = v.max.map(|m| (m as i32).to_string());
                    Variable3::Int32(a)
                }
            }
        }
        Access::Boolean { start, .. } => {
            a.start = start.map(|s| s.to_string());
            Variable3::Boolean(a)
        }
        Access::String { start, .. } => {
            a.start_elements = start
                .iter()
                .map(|s| StartElement3 {
                    value: s.to_string(),
                })
                .collect();
            Variable3::String(a)
        }
    }
}
