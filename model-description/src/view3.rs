//! An FMI 3.0 description seen as the scalar FMI 2.0 shape an importer
//! exchanges through: Float32 and Float64 as Real, the integer types Int8
//! … UInt64 as Integer (exchanged in 64 bits), Boolean, String, Binary as
//! String (hex text), Enumeration (held as 32-bit integers here), and each
//! element of an array as a variable of its own named `name[i,j]`
//! (1-based, row-major); ModelStructure by index instead of value
//! reference. Each view variable says in [`ScalarVariable::fmi3`] how the
//! FMU reaches it. What an FMI 2.0-shaped master cannot exchange (clocks,
//! arrays whose dimensions cannot be evaluated or have no elements, the
//! independent variable) is left out of the view and listed with the
//! reason, so that a scenario naming one gets an error that says why
//! rather than "no such variable".

use std::collections::{HashMap, HashSet};

use crate::description::{CoSimulation, DefaultExperiment, ModelDescription, ModelExchange};
use crate::element3::{subscript, Element3, Type3};
use crate::fmi3::{ModelDescription3, TypeDefinition3, TypeDefinitionKind3, Unknown3, Variable3};
use crate::structure::{IndexList, KindList, ModelStructure, Unknown, Unknowns};
use crate::units::{
    EnumerationItem, EnumerationType, IntegerType, NoAttributes, RealType, SimpleType,
    TypeDefinitions, UnitDefinitions,
};
use crate::variables::{
    BaseType, BooleanAttributes, EnumerationAttributes, IntegerAttributes, ModelVariables,
    RealAttributes, ScalarVariable, StringAttributes,
};

/// A variable of the FMI 3.0 file that the view leaves out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Excluded {
    pub name: String,
    /// E.g. "it is clocked", "its dimensions cannot be evaluated".
    pub why: String,
    /// Whether it is an output (a run that records every output names it).
    pub output: bool,
}

/// The view and what it leaves out.
#[derive(Debug, Clone)]
pub struct View3 {
    pub description: ModelDescription,
    pub excluded: Vec<Excluded>,
}

/// The most elements of one array the view gives variables of their own.
pub const MAX_ELEMENTS: usize = 1 << 20;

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

    /// The FMI 2.0 type element of a view variable of FMI 3.0 type `ty`
    /// (`start`: this element's start value as text).
    fn typed_attributes(
        &self,
        v: &Variable3,
        ty: Type3,
        start: Option<String>,
        sv: &mut ScalarVariable,
    ) {
        let a = v.attributes();
        match ty.base() {
            BaseType::Real => {
                sv.real = Some(RealAttributes {
                    declared_type: a.declared_type.clone(),
                    quantity: a.quantity.clone(),
                    unit: self.unit_of(v),
                    min: parse(a.min.as_deref()),
                    max: parse(a.max.as_deref()),
                    nominal: parse(a.nominal.as_deref()),
                    start: parse(start.as_deref()),
                    reinit: a.reinit,
                    ..Default::default()
                })
            }
            // Bounds and starts beyond 32 bits are not kept in the view
            // (the values themselves are exchanged in 64 bits).
            BaseType::Integer => {
                sv.integer = Some(IntegerAttributes {
                    declared_type: a.declared_type.clone(),
                    quantity: a.quantity.clone(),
                    min: parse(a.min.as_deref()),
                    max: parse(a.max.as_deref()),
                    start: parse(start.as_deref()),
                })
            }
            BaseType::Boolean => {
                sv.boolean = Some(BooleanAttributes {
                    declared_type: a.declared_type.clone(),
                    start: start.as_deref().map(|s| s == "true" || s == "1"),
                })
            }
            BaseType::String => {
                sv.string = Some(StringAttributes {
                    declared_type: a.declared_type.clone(),
                    start,
                })
            }
            BaseType::Enumeration => {
                sv.enumeration = Some(EnumerationAttributes {
                    declared_type: a.declared_type.clone().unwrap_or_default(),
                    quantity: a.quantity.clone(),
                    min: parse(a.min.as_deref()),
                    max: parse(a.max.as_deref()),
                    start: parse(start.as_deref()),
                })
            }
        }
    }

    /// The scalar FMI 2.0-shaped view (see the module documentation), with
    /// structural parameters at their start values.
    pub fn scalar_view(&self) -> View3 {
        self.scalar_view_with(&[])
    }

    /// The shape of an array variable (`Some(vec![])` for a scalar), with
    /// structural parameters set (`set`: value reference, value) or at
    /// their start values; `None` when a dimension cannot be evaluated.
    pub fn shape_with(&self, v: &Variable3, set: &[(u32, u64)]) -> Option<Vec<u64>> {
        v.attributes()
            .dimensions
            .iter()
            .map(|d| match (d.start, d.value_reference) {
                (Some(s), _) => Some(s),
                (None, Some(p)) => match set.iter().find(|(r, _)| *r == p) {
                    Some(&(_, value)) => Some(value),
                    None => self
                        .by_value_reference(p)?
                        .start_values()
                        .first()?
                        .parse()
                        .ok(),
                },
                (None, None) => None,
            })
            .collect()
    }

    /// The view's type and shape of a variable, or why the view leaves it out.
    fn exchanged(&self, v: &Variable3, set: &[(u32, u64)]) -> Result<(Type3, Vec<usize>), String> {
        if v.attributes().clocks.is_some() {
            return Err("it is clocked".into());
        }
        let ty = match v {
            Variable3::Float32(_) => Type3::Float32,
            Variable3::Float64(_) => Type3::Float64,
            Variable3::Int8(_) => Type3::Int8,
            Variable3::UInt8(_) => Type3::UInt8,
            Variable3::Int16(_) => Type3::Int16,
            Variable3::UInt16(_) => Type3::UInt16,
            Variable3::Int32(_) => Type3::Int32,
            Variable3::UInt32(_) => Type3::UInt32,
            Variable3::Int64(_) => Type3::Int64,
            Variable3::UInt64(_) => Type3::UInt64,
            Variable3::Boolean(_) => Type3::Boolean,
            Variable3::String(_) => Type3::String,
            Variable3::Binary(_) => Type3::Binary,
            Variable3::Enumeration(_) => Type3::Enumeration,
            Variable3::Clock(_) => return Err("it is a clock".into()),
        };
        if ty == Type3::Enumeration {
            if v.start_values().iter().any(|s| s.parse::<i32>().is_err()) {
                return Err("its start value does not fit 32 bits".into());
            }
            if self
                .declared(v)
                .is_some_and(|d| d.items.iter().any(|i| i32::try_from(i.value).is_err()))
            {
                return Err("the items of its type do not fit 32 bits".into());
            }
        }
        let shape = self
            .shape_with(v, set)
            .ok_or("its dimensions cannot be evaluated")?;
        let count = shape
            .iter()
            .try_fold(1u64, |n, &d| n.checked_mul(d))
            .filter(|&n| n <= MAX_ELEMENTS as u64)
            .ok_or(format!(
                "it has more than {MAX_ELEMENTS} elements, the most the master exchanges per array"
            ))?;
        if count == 0 {
            return Err("it has no elements (a dimension is 0)".into());
        }
        Ok((ty, shape.iter().map(|&d| d as usize).collect()))
    }

    /// The view with structural parameters set (`set`: value reference,
    /// value): arrays whose dimensions refer to them take that shape.
    pub fn scalar_view_with(&self, set: &[(u32, u64)]) -> View3 {
        let mut excluded = Vec::new();
        // FMI 3.0 value reference -> the 1-based view indices of its elements.
        let mut index_of: HashMap<u32, Vec<u32>> = HashMap::new();
        let mut variables: Vec<ScalarVariable> = Vec::new();
        let mut aliases = Vec::new();
        // (view position, the state's value reference, element) of Real
        // variables that are derivatives: filled once every index is known.
        let mut derivatives = Vec::new();
        // Array elements get value references of their own, unused by the FMU.
        let used: HashSet<u32> = self
            .variables()
            .iter()
            .map(|v| v.attributes().value_reference)
            .collect();
        let mut next = used.iter().max().map_or(0, |m| m.wrapping_add(1));
        let mut fresh = || {
            while used.contains(&next) {
                next = next.wrapping_add(1);
            }
            next = next.wrapping_add(1);
            next.wrapping_sub(1)
        };
        for v in self.variables() {
            let a = v.attributes();
            if a.causality == Some(crate::variables::Causality::Independent) {
                continue; // time: FMI 2.0 descriptions do not list it
            }
            let (ty, shape) = match self.exchanged(v, set) {
                Ok(x) => x,
                Err(why) => {
                    // Its aliases are left out with it, for the same reason.
                    for al in &a.aliases {
                        excluded.push(Excluded {
                            name: al.name.clone(),
                            why: format!("it is an alias of {}, and {why}", a.name),
                            output: false,
                        });
                    }
                    excluded.push(Excluded {
                        name: a.name.clone(),
                        why,
                        output: a.causality == Some(crate::variables::Causality::Output),
                    });
                    continue;
                }
            };
            let len: usize = shape.iter().product();
            let starts = v.start_values();
            let array = !shape.is_empty();
            for k in 0..len {
                let sub = if array {
                    subscript(&shape, k)
                } else {
                    String::new()
                };
                let start = match starts.len() {
                    n if n == len => Some(starts[k].to_string()),
                    1 => Some(starts[0].to_string()),
                    _ => None,
                };
                let mut sv = ScalarVariable {
                    name: format!("{}{sub}", a.name),
                    value_reference: if array { fresh() } else { a.value_reference },
                    description: a.description.clone(),
                    causality: a.causality,
                    variability: a.variability,
                    initial: a.initial,
                    can_handle_multiple_set_per_time_instant: a
                        .can_handle_multiple_set_per_time_instant,
                    fmi3: Some(Element3 {
                        ty,
                        vr: a.value_reference,
                        index: k,
                        len,
                        array: array.then(|| (a.name.clone(), shape.clone())),
                    }),
                    ..Default::default()
                };
                self.typed_attributes(v, ty, start, &mut sv);
                if let (Some(state), BaseType::Real) = (a.derivative, ty.base()) {
                    derivatives.push((variables.len(), state, k));
                }
                for al in &a.aliases {
                    aliases.push((format!("{}{sub}", al.name), sv.name.clone()));
                }
                variables.push(sv);
                index_of
                    .entry(a.value_reference)
                    .or_default()
                    .push(variables.len() as u32);
            }
        }
        for (at, state, k) in derivatives {
            let of = index_of.get(&state).and_then(|ix| ix.get(k)).copied();
            if let Some(r) = variables[at].real.as_mut() {
                r.derivative = of;
            }
        }
        let unknowns = |list: &[Unknown3]| -> Option<Unknowns> {
            let mut unknowns: Vec<Unknown> = Vec::new();
            for u in list {
                let Some(elements) = index_of.get(&u.value_reference) else {
                    continue;
                };
                // An array's dependencies are its elements' (each element
                // is taken to depend on every element of what it names).
                let (dependencies, dependencies_kind) = match &u.dependencies {
                    None => (None, None),
                    Some(deps) => {
                        let kinds = u.dependencies_kind.as_ref().map(|k| &k.0);
                        let mut d = Vec::new();
                        let mut k = Vec::new();
                        for (i, vr) in deps.0.iter().enumerate() {
                            for &ix in index_of.get(vr).into_iter().flatten() {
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
                for &index in elements {
                    unknowns.push(Unknown {
                        index,
                        dependencies: dependencies.clone(),
                        dependencies_kind: dependencies_kind.clone(),
                    });
                }
            }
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
