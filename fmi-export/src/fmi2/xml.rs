//! The FMI 2.0 `modelDescription.xml`, generated from a model's
//! [`ModelTable`]: the variable table is the one source.

use model_description as md;
use model_description::Causality;

use crate::description_common::{base_unit, build_info, generation_date_and_time};
use crate::logger::LOG_CATEGORIES;
use crate::table::{Access, ModelTable};

/// Namespace for the name-based (version 5) UUIDs of our model descriptions.
const GUID_NAMESPACE: uuid::Uuid = uuid::Uuid::from_u128(0x6a1f_52e4_0c3b_4f7e_9d21_5be0_7a4c_c0de);

/// The GUID: a UUIDv5 of the model description written with an empty GUID,
/// so it is stable across builds and changes with any declared fact.
pub(crate) fn guid_of<M>(table: &ModelTable<M>) -> String {
    let xml = md::to_xml(&build(table, "")).expect("our own description serializes");
    format!(
        "{{{}}}",
        uuid::Uuid::new_v5(&GUID_NAMESPACE, xml.as_bytes())
    )
}

/// The typed model description of the table, with the provenance
/// attributes (`generationTool` naming the build, `generationDateAndTime`),
/// which are not part of what the GUID identifies.
pub fn model_description<M>(table: &ModelTable<M>) -> md::ModelDescription {
    let mut d = build(table, table.guid());
    d.generation_tool = Some(format!(
        "wmr-fmu {} (fmi-export; {})",
        env!("CARGO_PKG_VERSION"),
        build_info()
    ));
    d.generation_date_and_time = Some(generation_date_and_time());
    d
}

/// `modelDescription.xml` as text.
pub fn model_description_xml<M>(table: &ModelTable<M>) -> String {
    md::to_xml(&model_description(table)).expect("our own description serializes")
}

fn build<M>(table: &ModelTable<M>, guid: &str) -> md::ModelDescription {
    let info = &table.info;

    let mut units: Vec<&str> = table.vars.iter().filter_map(|v| v.unit).collect();
    units.sort_unstable();
    units.dedup();
    let units = units
        .into_iter()
        .map(|u| md::Unit {
            name: u.to_string(),
            base_unit: Some(
                base_unit(u).unwrap_or_else(|| panic!("unit {u:?} has no SI decomposition")),
            ),
            display_units: vec![],
        })
        .collect::<Vec<_>>();

    // The 1-based `<ScalarVariable>` index of each table variable (the FMI
    // 3.0-only ones have none).
    let mut next = 0;
    let position: Vec<Option<u32>> = table
        .vars
        .iter()
        .map(|v| {
            (!v.fmi3_only).then(|| {
                next += 1;
                next
            })
        })
        .collect();
    let index = |i: usize| position[i].expect("an FMI 2.0 variable");
    let index_of =
        |name: &str| -> u32 { index(table.index_of(name).expect("checked in ModelTable")) };
    // Dependencies on knowns (inputs and continuous states, FMI 2.0
    // §2.2.8; an array stands for its elements), in ascending index order
    // as the standard requires.
    let unknown = |i: usize, v: &crate::table::Var<M>| {
        let deps: Option<Vec<u32>> = v.depends_on.as_ref().map(|d| {
            let mut d: Vec<u32> = d
                .iter()
                .flat_map(|n| table.known_indices(n))
                .map(index)
                .collect();
            d.sort_unstable();
            d
        });
        md::Unknown {
            index: index(i),
            dependencies_kind: deps
                .as_ref()
                .map(|d| md::KindList(vec![md::DependencyKind::Dependent; d.len()])),
            dependencies: deps.map(md::IndexList),
        }
    };
    let outputs: Vec<md::Unknown> = table
        .vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output && !v.fmi3_only)
        .map(|(i, v)| unknown(i, v))
        .collect();
    // Derivatives in the order of the state vector.
    let derivatives: Vec<md::Unknown> = table
        .states
        .iter()
        .map(|&(_, d)| unknown(d, &table.vars[d]))
        .collect();
    // InitialUnknowns (FMI 2.0 §2.2.8, see `ModelTable::is_initial_unknown`).
    let initial_unknowns: Vec<md::Unknown> = (0..table.vars.len())
        .filter(|&i| !table.vars[i].fmi3_only && table.is_initial_unknown(i))
        .map(|i| md::Unknown {
            index: index(i),
            ..Default::default()
        })
        .collect();
    let variables = table
        .vars
        .iter()
        .filter(|v| !v.fmi3_only)
        .map(|v| scalar_variable(v, v.derivative_of.map(index_of)))
        .collect();

    md::ModelDescription {
        fmi_version: "2.0".into(),
        model_name: info.model_name.into(),
        guid: guid.into(),
        description: Some(info.description.into()),
        author: Some(info.author.into()),
        version: Some(info.version.into()),
        license: Some("MIT OR Apache-2.0".into()),
        // Set by `model_description`: provenance, not identity.
        generation_tool: None,
        variable_naming_convention: Some("flat".into()),
        number_of_event_indicators: Some(table.event_indicators as u32),
        model_exchange: Some(md::ModelExchange {
            model_identifier: info.model_identifier.into(),
            needs_execution_tool: false,
            completed_integrator_step_not_needed: true,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: table.directional_derivatives,
        }),
        co_simulation: Some(md::CoSimulation {
            model_identifier: info.model_identifier.into(),
            needs_execution_tool: false,
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: table.interpolates_inputs(),
            max_output_derivative_order: table.output_derivative_order(),
            can_run_asynchronuously: false,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: table.directional_derivatives,
        }),
        unit_definitions: (!units.is_empty()).then_some(md::UnitDefinitions { units }),
        log_categories: Some(md::LogCategories {
            categories: LOG_CATEGORIES
                .iter()
                .map(|(n, d)| md::Category {
                    name: n.to_string(),
                    description: Some(d.to_string()),
                })
                .collect(),
        }),
        default_experiment: Some(md::DefaultExperiment {
            start_time: Some(info.start_time),
            stop_time: Some(info.stop_time),
            tolerance: None,
            step_size: Some(info.step_size),
        }),
        model_variables: md::ModelVariables { variables },
        model_structure: md::ModelStructure {
            outputs: Some(md::Unknowns { unknowns: outputs }),
            derivatives: Some(md::Unknowns {
                unknowns: derivatives,
            }),
            initial_unknowns: Some(md::Unknowns {
                unknowns: initial_unknowns,
            }),
        },
        ..Default::default()
    }
}

/// One `<ScalarVariable>`; `derivative` is the 1-based index of the state
/// this variable is the derivative of.
fn scalar_variable<M>(v: &crate::table::Var<M>, derivative: Option<u32>) -> md::ScalarVariable {
    let mut sv = md::ScalarVariable {
        name: v.name.into(),
        value_reference: v.value_reference,
        description: Some(v.description.into()),
        causality: Some(v.causality),
        variability: Some(v.variability),
        initial: v.initial,
        ..Default::default()
    };
    // Inputs and parameters carry a start value; calculated outputs must not.
    match &v.access {
        Access::Real { start, .. } => {
            sv.real = Some(md::RealAttributes {
                unit: v.unit.map(Into::into),
                min: v.min,
                max: v.max,
                nominal: v.nominal,
                start: *start,
                derivative,
                ..Default::default()
            })
        }
        Access::Integer { start, .. } => {
            sv.integer = Some(md::IntegerAttributes {
                min: v.min.map(|m| m as i32),
                max: v.max.map(|m| m as i32),
                start: *start,
                ..Default::default()
            })
        }
        Access::Boolean { start, .. } => {
            sv.boolean = Some(md::BooleanAttributes {
                start: *start,
                ..Default::default()
            })
        }
        Access::String { start, .. } => {
            sv.string = Some(md::StringAttributes {
                start: start.map(Into::into),
                ..Default::default()
            })
        }
    }
    sv
}
