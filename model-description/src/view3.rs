//! An FMI 3.0 description seen as the scalar FMI 2.0 shape an importer
//! exchanges through: Float64 as Real, Int32 as Integer, Boolean, String,
//! Enumeration (exchanged as Int64 by FMI 3.0, held as 32-bit integers
//! here), ModelStructure by index instead of value reference. Variables an
//! FMI 2.0-shaped master cannot exchange (the other numeric types, Binary,
//! Clocks, arrays, the independent variable) are left out of the view and
//! listed with the reason, so that a scenario naming one gets an error that
//! says why rather than "no such variable".

use crate::description::{CoSimulation, DefaultExperiment, ModelDescription, ModelExchange};
use crate::fmi3::{ModelDescription3, TypeDefinition3, TypeDefinitionKind3, Unknown3, Variable3};
use crate::structure::{IndexList, KindList, ModelStructure, Unknown, Unknowns};
use crate::units::{
    EnumerationItem, EnumerationType, IntegerType, NoAttributes, RealType, SimpleType,
    TypeDefinitions, UnitDefinitions,
};
use crate::variables::{
    BooleanAttributes, EnumerationAttributes, IntegerAttributes, ModelVariables, RealAttributes,
    ScalarVariable, StringAttributes,
};

/// A variable of the FMI 3.0 file that the view leaves out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Excluded {
    pub name: String,
    /// E.g. "its type is UInt64", "it is an array".
    pub why: String,
}

/// The view and what it leaves out.
#[derive(Debug, Clone)]
pub struct View3 {
    pub description: ModelDescription,
    pub excluded: Vec<Excluded>,
}

fn parse<T: std::str::FromStr>(s: Option<&str>) -> Option<T> {
    s.and_then(|s| s.trim().parse().ok())
}

impl ModelDescription3 {
    /// The type a variable declares.
    fn declared(&self, v: &Variable3) -> Option<&TypeDefinition3> {
        let t = v.attributes().declared_type.as_deref()?;
        self.type_definitions
            .as_ref()?
            .types
            .iter()
            .map(|k| k.definition())
            .find(|d| d.name == t)
    }

    /// The unit of a variable: its own, else its declared type's.
    fn unit_of(&self, v: &Variable3) -> Option<String> {
        v.attributes()
            .unit
            .clone()
            .or_else(|| self.declared(v)?.unit.clone())
    }

    /// The type definitions the view's variables can declare, in FMI 2.0
    /// terms (Float64 as Real, Int32 as Integer, Enumeration items as 32-bit
    /// values); the other kinds belong to variables the view leaves out.
    fn simple_types(&self) -> Option<TypeDefinitions> {
        let defined = self.type_definitions.as_ref()?;
        let types = defined
            .types
            .iter()
            .filter_map(|k| {
                let d = k.definition();
                let mut t = SimpleType {
                    name: d.name.clone(),
                    description: d.description.clone(),
                    ..Default::default()
                };
                match k {
                    TypeDefinitionKind3::Float64Type(_) => {
                        t.real = Some(RealType {
                            quantity: d.quantity.clone(),
                            unit: d.unit.clone(),
                            display_unit: d.display_unit.clone(),
                            min: parse(d.min.as_deref()),
                            max: parse(d.max.as_deref()),
                            nominal: parse(d.nominal.as_deref()),
                        })
                    }
                    TypeDefinitionKind3::Int32Type(_) => {
                        t.integer = Some(IntegerType {
                            quantity: d.quantity.clone(),
                            min: parse(d.min.as_deref()),
                            max: parse(d.max.as_deref()),
                        })
                    }
                    TypeDefinitionKind3::BooleanType(_) => t.boolean = Some(NoAttributes {}),
                    TypeDefinitionKind3::StringType(_) => t.string = Some(NoAttributes {}),
                    TypeDefinitionKind3::EnumerationType(_) => {
                        let items = d
                            .items
                            .iter()
                            .map(|i| {
                                Some(EnumerationItem {
                                    name: i.name.clone(),
                                    value: i32::try_from(i.value).ok()?,
                                    description: i.description.clone(),
                                })
                            })
                            .collect::<Option<Vec<_>>>()?;
                        t.enumeration = Some(EnumerationType {
                            quantity: d.quantity.clone(),
                            items,
                        })
                    }
                    _ => return None,
                }
                Some(t)
            })
            .collect();
        Some(TypeDefinitions { types })
    }

    /// The scalar FMI 2.0-shaped view (see the module documentation).
    pub fn scalar_view(&self) -> View3 {
        let mut excluded = Vec::new();
        // Value reference -> 1-based index in the view (the first variable
        // of an alias set).
        let mut index_of = std::collections::HashMap::new();
        let mut kept: Vec<&Variable3> = Vec::new();
        for v in self.variables() {
            let a = v.attributes();
            let why = if a.causality == Some(crate::variables::Causality::Independent) {
                None // time: FMI 2.0 descriptions do not list it
            } else if v.is_array() {
                Some("it is an array".to_string())
            } else if a.clocks.is_some() {
                Some("it is clocked".to_string())
            } else {
                match v {
                    Variable3::Float64(_)
                    | Variable3::Int32(_)
                    | Variable3::Boolean(_)
                    | Variable3::String(_) => {
                        kept.push(v);
                        index_of
                            .entry(a.value_reference)
                            .or_insert(kept.len() as u32);
                        continue;
                    }
                    Variable3::Enumeration(_) => {
                        if v.start_values()
                            .first()
                            .is_some_and(|s| s.parse::<i32>().is_err())
                        {
                            Some("its start value does not fit 32 bits".to_string())
                        } else if self.declared(v).is_some_and(|d| {
                            d.items.iter().any(|i| i32::try_from(i.value).is_err())
                        }) {
                            Some("the items of its type do not fit 32 bits".to_string())
                        } else {
                            kept.push(v);
                            index_of
                                .entry(a.value_reference)
                                .or_insert(kept.len() as u32);
                            continue;
                        }
                    }
                    other => Some(format!("its type is {}", other.type_name())),
                }
            };
            if let Some(why) = why {
                // Its aliases are left out with it, for the same reason.
                for al in &a.aliases {
                    excluded.push(Excluded {
                        name: al.name.clone(),
                        why: format!("it is an alias of {}, and {why}", a.name),
                    });
                }
                excluded.push(Excluded {
                    name: a.name.clone(),
                    why,
                });
            }
        }
        let aliases = kept
            .iter()
            .flat_map(|v| {
                let a = v.attributes();
                a.aliases.iter().map(|al| (al.name.clone(), a.name.clone()))
            })
            .collect();
        let variables = kept
            .iter()
            .map(|v| {
                let a = v.attributes();
                let start = v.start_values().first().map(|s| s.to_string());
                let mut sv = ScalarVariable {
                    name: a.name.clone(),
                    value_reference: a.value_reference,
                    description: a.description.clone(),
                    causality: a.causality,
                    variability: a.variability,
                    initial: a.initial,
                    can_handle_multiple_set_per_time_instant: a
                        .can_handle_multiple_set_per_time_instant,
                    ..Default::default()
                };
                match v {
                    Variable3::Float64(_) => {
                        sv.real = Some(RealAttributes {
                            declared_type: a.declared_type.clone(),
                            quantity: a.quantity.clone(),
                            unit: self.unit_of(v),
                            min: parse(a.min.as_deref()),
                            max: parse(a.max.as_deref()),
                            nominal: parse(a.nominal.as_deref()),
                            start: parse(start.as_deref()),
                            derivative: a.derivative.and_then(|vr| index_of.get(&vr).copied()),
                            reinit: a.reinit,
                            ..Default::default()
                        })
                    }
                    Variable3::Int32(_) => {
                        sv.integer = Some(IntegerAttributes {
                            declared_type: a.declared_type.clone(),
                            quantity: a.quantity.clone(),
                            min: parse(a.min.as_deref()),
                            max: parse(a.max.as_deref()),
                            start: parse(start.as_deref()),
                        })
                    }
                    Variable3::Boolean(_) => {
                        sv.boolean = Some(BooleanAttributes {
                            declared_type: a.declared_type.clone(),
                            start: start.as_deref().map(|s| s == "true" || s == "1"),
                        })
                    }
                    Variable3::String(_) => {
                        sv.string = Some(StringAttributes {
                            declared_type: a.declared_type.clone(),
                            start,
                        })
                    }
                    _ => {
                        sv.enumeration = Some(EnumerationAttributes {
                            declared_type: a.declared_type.clone().unwrap_or_default(),
                            quantity: a.quantity.clone(),
                            min: parse(a.min.as_deref()),
                            max: parse(a.max.as_deref()),
                            start: parse(start.as_deref()),
                        })
                    }
                }
                sv
            })
            .collect();
        let unknowns = |list: &[Unknown3]| -> Option<Unknowns> {
            let unknowns: Vec<Unknown> = list
                .iter()
                .filter_map(|u| {
                    let index = *index_of.get(&u.value_reference)?;
                    let (dependencies, dependencies_kind) = match &u.dependencies {
                        None => (None, None),
                        Some(deps) => {
                            let kinds = u.dependencies_kind.as_ref().map(|k| &k.0);
                            let mut d = Vec::new();
                            let mut k = Vec::new();
                            for (i, vr) in deps.0.iter().enumerate() {
                                if let Some(&ix) = index_of.get(vr) {
                                    d.push(ix);
                                    if let Some(kind) = kinds.and_then(|ks| ks.get(i)) {
                                        k.push(*kind);
                                    }
                                }
                            }
                            let kinds = kinds.map(|_| KindList(k));
                            (Some(IndexList(d)), kinds)
                        }
                    };
                    Some(Unknown {
                        index,
                        dependencies,
                        dependencies_kind,
                    })
                })
                .collect();
            (!unknowns.is_empty()).then_some(Unknowns { unknowns })
        };
        let s = &self.model_structure;
        let description = ModelDescription {
            fmi_version: self.fmi_version.clone(),
            model_name: self.model_name.clone(),
            guid: self.instantiation_token.clone(),
            description: self.description.clone(),
            author: self.author.clone(),
            version: self.version.clone(),
            copyright: self.copyright.clone(),
            license: self.license.clone(),
            generation_tool: self.generation_tool.clone(),
            generation_date_and_time: self.generation_date_and_time.clone(),
            variable_naming_convention: self.variable_naming_convention.clone(),
            number_of_event_indicators: Some(s.event_indicators.len() as u32),
            model_exchange: self.model_exchange.as_ref().map(|m| ModelExchange {
                model_identifier: m.model_identifier.clone(),
                needs_execution_tool: m.needs_execution_tool,
                completed_integrator_step_not_needed: !m.needs_completed_integrator_step,
                can_be_instantiated_only_once_per_process: m
                    .can_be_instantiated_only_once_per_process,
                can_not_use_memory_management_functions: false,
                can_get_and_set_fmu_state: m.can_get_and_set_fmu_state,
                can_serialize_fmu_state: m.can_serialize_fmu_state,
                provides_directional_derivative: m.provides_directional_derivatives,
            }),
            co_simulation: self.co_simulation.as_ref().map(|c| CoSimulation {
                model_identifier: c.model_identifier.clone(),
                needs_execution_tool: c.needs_execution_tool,
                can_handle_variable_communication_step_size: c
                    .can_handle_variable_communication_step_size,
                can_interpolate_inputs: false,
                max_output_derivative_order: c.max_output_derivative_order,
                can_run_asynchronuously: false,
                can_be_instantiated_only_once_per_process: c
                    .can_be_instantiated_only_once_per_process,
                can_not_use_memory_management_functions: false,
                can_get_and_set_fmu_state: c.can_get_and_set_fmu_state,
                can_serialize_fmu_state: c.can_serialize_fmu_state,
                provides_directional_derivative: c.provides_directional_derivatives,
            }),
            unit_definitions: self.unit_definitions.as_ref().map(|u| UnitDefinitions {
                units: u.units.clone(),
            }),
            type_definitions: self.simple_types(),
            aliases,
            log_categories: None,
            default_experiment: self.default_experiment.as_ref().map(|d| DefaultExperiment {
                start_time: d.start_time,
                stop_time: d.stop_time,
                tolerance: d.tolerance,
                step_size: d.step_size,
            }),
            model_variables: ModelVariables { variables },
            model_structure: ModelStructure {
                outputs: unknowns(&s.outputs),
                derivatives: unknowns(&s.continuous_state_derivatives),
                initial_unknowns: unknowns(&s.initial_unknowns),
            },
        };
        View3 {
            description,
            excluded,
        }
    }
}
