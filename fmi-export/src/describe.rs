//! `modelDescription.xml` and `documentation/index.html`, both generated
//! from a model's [`ModelTable`]: the variable table is the one source.

use model_description as md;
use model_description::Causality;

use crate::logger::LOG_CATEGORIES;
use crate::variables::{Access, ModelTable};

/// The SI decomposition of every unit a variable may declare. A unit missing
/// here is a bug in the model table, caught by `describe`'s callers' tests.
pub fn base_unit(unit: &str) -> Option<md::BaseUnit> {
    let b = |kg, m, s, rad| md::BaseUnit {
        kg,
        m,
        s,
        rad,
        ..Default::default()
    };
    Some(match unit {
        "m" => b(0, 1, 0, 0),
        "s" => b(0, 0, 1, 0),
        "rad" => b(0, 0, 0, 1),
        "kg" => b(1, 0, 0, 0),
        "kg.m2" => b(1, 2, 0, 0),
        "N.m" => b(1, 2, -2, 0),
        "m/s" => b(0, 1, -1, 0),
        "m/s2" => b(0, 1, -2, 0),
        "rad/s" => b(0, 0, -1, 1),
        "rad/s2" => b(0, 0, -2, 1),
        "1/s" => b(0, 0, -1, 0),
        _ => return None,
    })
}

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

/// How the binary beside this description was built, as `xtask` tells the
/// describe program (`WMR_FMU_BUILD`), e.g. "x86_64-linux-gnu, glibc 2.17
/// (cargo-zigbuild)"; a plain development build says so.
pub fn build_info() -> String {
    std::env::var("WMR_FMU_BUILD").unwrap_or_else(|_| "native development build".into())
}

/// The systems the binary loads on, for the documentation page.
fn loads_on() -> String {
    std::env::var("WMR_FMU_LOADS_ON").unwrap_or_else(|_| {
        "the machine it was built on (a native development build: it needs that \
         machine's glibc or newer)"
            .into()
    })
}

/// `generationDateAndTime`: `SOURCE_DATE_EPOCH` (seconds, for reproducible
/// builds) when set, else now; ISO 8601 in UTC.
pub fn generation_date_and_time() -> String {
    let when = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok())
        .map(|secs| std::time::UNIX_EPOCH + std::time::Duration::from_secs(secs))
        .unwrap_or_else(std::time::SystemTime::now);
    humantime::format_rfc3339_seconds(when).to_string()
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
    let unknown = |i: usize, v: &crate::variables::Var<M>| {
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
            provides_directional_derivative: false,
        }),
        co_simulation: Some(md::CoSimulation {
            model_identifier: info.model_identifier.into(),
            needs_execution_tool: false,
            can_handle_variable_communication_step_size: true,
            can_interpolate_inputs: false,
            max_output_derivative_order: 0,
            can_run_asynchronuously: false,
            can_be_instantiated_only_once_per_process: false,
            can_not_use_memory_management_functions: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            provides_directional_derivative: false,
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
fn scalar_variable<M>(v: &crate::variables::Var<M>, derivative: Option<u32>) -> md::ScalarVariable {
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

/// The state names for the documentation, shortened when there are many.
fn state_summary<M>(table: &ModelTable<M>) -> String {
    let names: Vec<&str> = table.state_pairs().map(|(s, _)| s.name).collect();
    match names.len() {
        0 => "none".into(),
        n if n <= 8 => names.join(", "),
        n => format!("{}, …, {}", names[..3].join(", "), names[n - 1]),
    }
}

/// What FMI 3.0 declares instead of the arrays' scalar elements.
fn array_summary<M>(table: &ModelTable<M>) -> String {
    use crate::variables::Dim;
    if table.arrays.is_empty() {
        return String::new();
    }
    let dim = |d: Dim| match d {
        Dim::Fixed(n) => n.to_string(),
        Dim::Of(p) => format!("<code>{}</code>", html_escape(p)),
    };
    let arrays: Vec<String> = table
        .arrays
        .iter()
        .map(|a| {
            format!(
                "<code>{}</code> ({} × {}, value reference {}, derivative {})",
                html_escape(a.name),
                dim(a.dims[0]),
                dim(a.dims[1]),
                a.value_reference,
                a.value_reference + 1
            )
        })
        .collect();
    format!(
        " FMI 2.0 declares these states as the scalar elements listed below for the start values \
         of the structural parameters (fixed in Model Exchange); FMI 3.0 declares them as the \
         arrays {}, row by row, sized by the structural parameters, which are set in \
         Configuration Mode — so the number of states follows them in FMI 3.0 Model Exchange too.",
        arrays.join(", ")
    )
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `documentation/index.html`: the model, its capabilities and one table row
/// per variable, from the same declaration as the model description.
pub fn documentation_html<M>(table: &ModelTable<M>) -> String {
    documentation_html_with(table, "")
}

/// The documentation page with `model_html` (the model's equations,
/// profiles and citation, as HTML) after the summary and before the
/// variable table.
pub fn documentation_html_with<M>(table: &ModelTable<M>, model_html: &str) -> String {
    let info = &table.info;
    let mut rows = String::new();
    for v in &table.vars {
        let deps = match v.depends_on.as_deref() {
            None if v.causality == Causality::Output || v.is_derivative() => {
                "all inputs and states".to_string()
            }
            None => String::new(),
            Some([]) => "none".to_string(),
            Some(d) => d.join(", "),
        };
        let range = match (v.min, v.max) {
            (None, None) => String::new(),
            (lo, hi) => format!(
                "[{}, {}]",
                lo.map_or("-∞".into(), |x| x.to_string()),
                hi.map_or("∞".into(), |x| x.to_string())
            ),
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{:?}</td><td>{:?}</td>\
             <td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            html_escape(v.name),
            v.value_reference,
            match v.enumeration {
                Some(e) => format!(
                    "Integer ({}: {})",
                    e.name,
                    e.items
                        .iter()
                        .map(|(n, val, _)| format!("{val} = {n}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                None if v.structural => format!(
                    "{} (FMI 3.0: UInt64 structural parameter{})",
                    v.base_type(),
                    if v.fmi3_only { "; FMI 3.0 only" } else { "" }
                ),
                None => v.base_type().to_string(),
            },
            v.causality,
            v.variability,
            v.start_text().map(|s| html_escape(&s)).unwrap_or_default(),
            html_escape(v.unit.unwrap_or("")),
            html_escape(&range),
            html_escape(&deps),
            html_escape(v.description),
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\">\
         <title>{name}</title>\n<style>body{{font-family:sans-serif;max-width:80em;margin:2em auto}}\
         table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:.2em .5em;text-align:left}}</style>\
         </head>\n<body>\n<h1>{name}</h1>\n<p>{desc}</p>\n\
         <p>Co-Simulation and Model Exchange, as an FMI 2.0 FMU (GUID <code>{guid}</code>) and an \
         FMI 3.0 FMU (instantiation token <code>{token}</code>) with the same binary; model \
         identifier <code>{id}</code>, version {version}.</p>\n\
         <p>Default experiment: {t0} s to {t1} s, communication step {h} s. Any step size is accepted; \
         the FMU state can be saved, restored and serialized.</p>\n\
         <p>Model Exchange: {nx} continuous states ({states}), {ni} event indicators.{arrays}</p>\n\
         <p>Binary: <code>binaries/linux64/{id}.so</code> (FMI 2.0), \
         <code>binaries/x86_64-linux/{id}.so</code> (FMI 3.0), {build}. It loads on {loads}.</p>\n\
         {model}\n\
         <h2>Variables</h2>\n<table>\n<tr><th>name</th><th>value reference</th><th>type</th>\
         <th>causality</th><th>variability</th><th>start</th><th>unit</th><th>range</th>\
         <th>direct dependencies</th><th>description</th></tr>\n{rows}</table>\n</body>\n</html>\n",
        name = html_escape(info.model_name),
        desc = html_escape(info.description),
        id = html_escape(info.model_identifier),
        guid = html_escape(table.guid()),
        token = html_escape(table.instantiation_token()),
        version = html_escape(info.version),
        t0 = info.start_time,
        t1 = info.stop_time,
        h = info.step_size,
        model = model_html,
        arrays = array_summary(table),
        nx = table.state_count(),
        states = html_escape(&state_summary(table)),
        ni = table.event_indicators,
        build = html_escape(&build_info()),
        loads = html_escape(&loads_on()),
    )
}
