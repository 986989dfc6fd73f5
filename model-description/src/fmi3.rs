//! Typed FMI 3.0 model description (FMI 3.0 standard §2.4): written by the
//! FMI 3.0 FMUs of this project from the same variable tables as their FMI
//! 2.0 descriptions, and read back from any exporter's file. As for 2.0,
//! unknown elements and attributes (annotations, terminals, build
//! descriptions) are skipped, never fatal.
//!
//! Differences from FMI 2.0 that shape these types: variables are elements
//! named for their type (`<Float64>`, `<Int32>`, `<Enumeration>` …) rather
//! than `<ScalarVariable>` with a type child; they may be arrays
//! (`<Dimension>` children, space-separated `start` lists); ModelStructure
//! refers to variables by value reference, not by index; there is exactly
//! one `independent` variable (time).

use serde::{Deserialize, Serialize};

use crate::structure::{IndexList, KindList};
use crate::units::Unit;
use crate::variables::{Causality, Initial, Variability};

/// `<ModelExchange>` (FMI 3.0 §3.4).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelExchange3 {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
    #[serde(rename = "@needsExecutionTool")]
    pub needs_execution_tool: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    pub can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@canGetAndSetFMUState")]
    pub can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUState")]
    pub can_serialize_fmu_state: bool,
    #[serde(rename = "@providesDirectionalDerivatives")]
    pub provides_directional_derivatives: bool,
    #[serde(rename = "@providesAdjointDerivatives")]
    pub provides_adjoint_derivatives: bool,
    #[serde(rename = "@needsCompletedIntegratorStep")]
    pub needs_completed_integrator_step: bool,
    #[serde(rename = "@providesEvaluateDiscreteStates")]
    pub provides_evaluate_discrete_states: bool,
}

/// `<CoSimulation>` (FMI 3.0 §4.4).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct CoSimulation3 {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
    #[serde(rename = "@needsExecutionTool")]
    pub needs_execution_tool: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    pub can_be_instantiated_only_once_per_process: bool,
    #[serde(rename = "@canGetAndSetFMUState")]
    pub can_get_and_set_fmu_state: bool,
    #[serde(rename = "@canSerializeFMUState")]
    pub can_serialize_fmu_state: bool,
    #[serde(rename = "@providesDirectionalDerivatives")]
    pub provides_directional_derivatives: bool,
    #[serde(rename = "@providesAdjointDerivatives")]
    pub provides_adjoint_derivatives: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    pub can_handle_variable_communication_step_size: bool,
    #[serde(
        rename = "@fixedInternalStepSize",
        skip_serializing_if = "Option::is_none"
    )]
    pub fixed_internal_step_size: Option<f64>,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    pub max_output_derivative_order: u32,
    #[serde(rename = "@providesIntermediateUpdate")]
    pub provides_intermediate_update: bool,
    #[serde(rename = "@mightReturnEarlyFromDoStep")]
    pub might_return_early_from_do_step: bool,
    #[serde(rename = "@canReturnEarlyAfterIntermediateUpdate")]
    pub can_return_early_after_intermediate_update: bool,
    #[serde(rename = "@hasEventMode")]
    pub has_event_mode: bool,
}

/// `<ScheduledExecution>`: read so that such FMUs parse (and can be
/// refused by name); only the identifier is kept.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ScheduledExecution3 {
    #[serde(rename = "@modelIdentifier")]
    pub model_identifier: String,
}

/// `<Item>` of an `<EnumerationType>` (values are Int64 in FMI 3.0).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Item3 {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@value")]
    pub value: i64,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
}

/// A type definition: one shape for every kind (the element name says
/// which); float-only and integer-only attributes are absent elsewhere.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct TypeDefinition3 {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(rename = "@quantity", skip_serializing_if = "Option::is_none")]
    pub quantity: Option<String>,
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    #[serde(rename = "@displayUnit", skip_serializing_if = "Option::is_none")]
    pub display_unit: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    pub min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    pub max: Option<String>,
    #[serde(rename = "@nominal", skip_serializing_if = "Option::is_none")]
    pub nominal: Option<String>,
    #[serde(rename = "Item", skip_serializing_if = "Vec::is_empty")]
    pub items: Vec<Item3>,
}

/// One element of `<TypeDefinitions>`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum TypeDefinitionKind3 {
    Float32Type(TypeDefinition3),
    Float64Type(TypeDefinition3),
    Int8Type(TypeDefinition3),
    UInt8Type(TypeDefinition3),
    Int16Type(TypeDefinition3),
    UInt16Type(TypeDefinition3),
    Int32Type(TypeDefinition3),
    UInt32Type(TypeDefinition3),
    Int64Type(TypeDefinition3),
    UInt64Type(TypeDefinition3),
    BooleanType(TypeDefinition3),
    StringType(TypeDefinition3),
    BinaryType(TypeDefinition3),
    EnumerationType(TypeDefinition3),
    ClockType(TypeDefinition3),
}

impl TypeDefinitionKind3 {
    /// The definition, whatever its kind.
    pub fn definition(&self) -> &TypeDefinition3 {
        use TypeDefinitionKind3::*;
        match self {
            Float32Type(d) | Float64Type(d) | Int8Type(d) | UInt8Type(d) | Int16Type(d)
            | UInt16Type(d) | Int32Type(d) | UInt32Type(d) | Int64Type(d) | UInt64Type(d)
            | BooleanType(d) | StringType(d) | BinaryType(d) | EnumerationType(d)
            | ClockType(d) => d,
        }
    }
}

/// `<TypeDefinitions>`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct TypeDefinitions3 {
    #[serde(rename = "$value")]
    pub types: Vec<TypeDefinitionKind3>,
}

/// `<UnitDefinitions>` (the `<Unit>` shape is FMI 2.0's).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct UnitDefinitions3 {
    #[serde(rename = "Unit")]
    pub units: Vec<Unit>,
}

/// `<Category>` of `<LogCategories>`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Category3 {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
}

/// `<LogCategories>`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct LogCategories3 {
    #[serde(rename = "Category")]
    pub categories: Vec<Category3>,
}

/// `<DefaultExperiment>`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct DefaultExperiment3 {
    #[serde(rename = "@startTime", skip_serializing_if = "Option::is_none")]
    pub start_time: Option<f64>,
    #[serde(rename = "@stopTime", skip_serializing_if = "Option::is_none")]
    pub stop_time: Option<f64>,
    #[serde(rename = "@tolerance", skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    #[serde(rename = "@stepSize", skip_serializing_if = "Option::is_none")]
    pub step_size: Option<f64>,
}

/// `<Dimension>` of an array variable: a fixed `start` or the value
/// reference of a structural parameter.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Dimension3 {
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    pub start: Option<u64>,
    #[serde(rename = "@valueReference", skip_serializing_if = "Option::is_none")]
    pub value_reference: Option<u32>,
}

/// `<Start value="…"/>` of String and Binary variables.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct StartElement3 {
    #[serde(rename = "@value")]
    pub value: String,
}

/// The attributes and children every variable element may carry. Numbers
/// stay text (`start` may be a space-separated list for arrays, and the
/// integer types range up to 64 bits); [`Variable3::start_values`] parses.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct VariableAttributes3 {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@valueReference")]
    pub value_reference: u32,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(rename = "@causality", skip_serializing_if = "Option::is_none")]
    pub causality: Option<Causality>,
    #[serde(rename = "@variability", skip_serializing_if = "Option::is_none")]
    pub variability: Option<Variability>,
    #[serde(rename = "@initial", skip_serializing_if = "Option::is_none")]
    pub initial: Option<Initial>,
    #[serde(
        rename = "@canHandleMultipleSetPerTimeInstant",
        skip_serializing_if = "Option::is_none"
    )]
    pub can_handle_multiple_set_per_time_instant: Option<bool>,
    #[serde(rename = "@clocks", skip_serializing_if = "Option::is_none")]
    pub clocks: Option<String>,
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none")]
    pub declared_type: Option<String>,
    #[serde(rename = "@quantity", skip_serializing_if = "Option::is_none")]
    pub quantity: Option<String>,
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    pub min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    pub max: Option<String>,
    #[serde(rename = "@nominal", skip_serializing_if = "Option::is_none")]
    pub nominal: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    pub start: Option<String>,
    /// Value reference of the state this variable is the derivative of.
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    pub derivative: Option<u32>,
    #[serde(rename = "@reinit", skip_serializing_if = "Option::is_none")]
    pub reinit: Option<bool>,
    #[serde(rename = "Dimension", skip_serializing_if = "Vec::is_empty")]
    pub dimensions: Vec<Dimension3>,
    #[serde(rename = "Start", skip_serializing_if = "Vec::is_empty")]
    pub start_elements: Vec<StartElement3>,
    /// Other names of this variable (FMI 3.0 §2.4.7.5).
    #[serde(rename = "Alias", skip_serializing_if = "Vec::is_empty")]
    pub aliases: Vec<Alias3>,
}

/// `<Alias>`: another name for the variable it is in.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Alias3 {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(rename = "@displayUnit", skip_serializing_if = "Option::is_none")]
    pub display_unit: Option<String>,
}

/// One variable element of `<ModelVariables>`, named for its type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Variable3 {
    Float32(VariableAttributes3),
    Float64(VariableAttributes3),
    Int8(VariableAttributes3),
    UInt8(VariableAttributes3),
    Int16(VariableAttributes3),
    UInt16(VariableAttributes3),
    Int32(VariableAttributes3),
    UInt32(VariableAttributes3),
    Int64(VariableAttributes3),
    UInt64(VariableAttributes3),
    Boolean(VariableAttributes3),
    String(VariableAttributes3),
    Binary(VariableAttributes3),
    Enumeration(VariableAttributes3),
    Clock(VariableAttributes3),
}

impl Variable3 {
    /// The attributes, whatever the type.
    pub fn attributes(&self) -> &VariableAttributes3 {
        use Variable3::*;
        match self {
            Float32(a) | Float64(a) | Int8(a) | UInt8(a) | Int16(a) | UInt16(a) | Int32(a)
            | UInt32(a) | Int64(a) | UInt64(a) | Boolean(a) | String(a) | Binary(a)
            | Enumeration(a) | Clock(a) => a,
        }
    }

    /// The element name (`Float64`, `Int32`, …).
    pub fn type_name(&self) -> &'static str {
        use Variable3::*;
        match self {
            Float32(_) => "Float32",
            Float64(_) => "Float64",
            Int8(_) => "Int8",
            UInt8(_) => "UInt8",
            Int16(_) => "Int16",
            UInt16(_) => "UInt16",
            Int32(_) => "Int32",
            UInt32(_) => "UInt32",
            Int64(_) => "Int64",
            UInt64(_) => "UInt64",
            Boolean(_) => "Boolean",
            String(_) => "String",
            Binary(_) => "Binary",
            Enumeration(_) => "Enumeration",
            Clock(_) => "Clock",
        }
    }

    /// The variable's name.
    pub fn name(&self) -> &str {
        &self.attributes().name
    }

    /// Whether the variable is an array (has `<Dimension>` children).
    pub fn is_array(&self) -> bool {
        !self.attributes().dimensions.is_empty()
    }

    /// The start value(s) as text: the `start` list split at whitespace, or
    /// the `<Start>` elements of String and Binary variables.
    pub fn start_values(&self) -> Vec<&str> {
        let a = self.attributes();
        match &a.start {
            Some(s) => s.split_whitespace().collect(),
            None => a.start_elements.iter().map(|s| s.value.as_str()).collect(),
        }
    }
}

/// `<ModelVariables>`: variable elements in file order.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelVariables3 {
    #[serde(rename = "$value")]
    pub variables: Vec<Variable3>,
}

/// One `<Output>`, `<ContinuousStateDerivative>`, `<InitialUnknown>` …:
/// a value reference and the value references it depends on (`None`: on
/// every known; an empty list: on none).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Unknown3 {
    #[serde(rename = "@valueReference")]
    pub value_reference: u32,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    pub dependencies: Option<IndexList>,
    #[serde(rename = "@dependenciesKind", skip_serializing_if = "Option::is_none")]
    pub dependencies_kind: Option<KindList>,
}

/// `<ModelStructure>` in the XSD's element order.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelStructure3 {
    #[serde(rename = "Output", skip_serializing_if = "Vec::is_empty")]
    pub outputs: Vec<Unknown3>,
    #[serde(
        rename = "ContinuousStateDerivative",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub continuous_state_derivatives: Vec<Unknown3>,
    #[serde(rename = "ClockedState", skip_serializing_if = "Vec::is_empty")]
    pub clocked_states: Vec<Unknown3>,
    #[serde(rename = "InitialUnknown", skip_serializing_if = "Vec::is_empty")]
    pub initial_unknowns: Vec<Unknown3>,
    #[serde(rename = "EventIndicator", skip_serializing_if = "Vec::is_empty")]
    pub event_indicators: Vec<Unknown3>,
}

/// The whole FMI 3.0 `modelDescription.xml`. Child order follows the XSD.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename = "fmiModelDescription", default)]
pub struct ModelDescription3 {
    #[serde(rename = "@fmiVersion")]
    pub fmi_version: String,
    #[serde(rename = "@modelName")]
    pub model_name: String,
    #[serde(rename = "@instantiationToken")]
    pub instantiation_token: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(rename = "@author", skip_serializing_if = "Option::is_none")]
    pub author: Option<String>,
    #[serde(rename = "@version", skip_serializing_if = "Option::is_none")]
    pub version: Option<String>,
    #[serde(rename = "@copyright", skip_serializing_if = "Option::is_none")]
    pub copyright: Option<String>,
    #[serde(rename = "@license", skip_serializing_if = "Option::is_none")]
    pub license: Option<String>,
    #[serde(rename = "@generationTool", skip_serializing_if = "Option::is_none")]
    pub generation_tool: Option<String>,
    #[serde(
        rename = "@generationDateAndTime",
        skip_serializing_if = "Option::is_none"
    )]
    pub generation_date_and_time: Option<String>,
    #[serde(
        rename = "@variableNamingConvention",
        skip_serializing_if = "Option::is_none"
    )]
    pub variable_naming_convention: Option<String>,
    #[serde(rename = "ModelExchange", skip_serializing_if = "Option::is_none")]
    pub model_exchange: Option<ModelExchange3>,
    #[serde(rename = "CoSimulation", skip_serializing_if = "Option::is_none")]
    pub co_simulation: Option<CoSimulation3>,
    #[serde(rename = "ScheduledExecution", skip_serializing_if = "Option::is_none")]
    pub scheduled_execution: Option<ScheduledExecution3>,
    #[serde(rename = "UnitDefinitions", skip_serializing_if = "Option::is_none")]
    pub unit_definitions: Option<UnitDefinitions3>,
    #[serde(rename = "TypeDefinitions", skip_serializing_if = "Option::is_none")]
    pub type_definitions: Option<TypeDefinitions3>,
    #[serde(rename = "LogCategories", skip_serializing_if = "Option::is_none")]
    pub log_categories: Option<LogCategories3>,
    #[serde(rename = "DefaultExperiment", skip_serializing_if = "Option::is_none")]
    pub default_experiment: Option<DefaultExperiment3>,
    #[serde(rename = "ModelVariables")]
    pub model_variables: ModelVariables3,
    #[serde(rename = "ModelStructure")]
    pub model_structure: ModelStructure3,
}

impl ModelDescription3 {
    /// All variables in file order.
    pub fn variables(&self) -> &[Variable3] {
        &self.model_variables.variables
    }

    /// The variable of that name.
    pub fn variable(&self, name: &str) -> Option<&Variable3> {
        self.variables().iter().find(|v| v.name() == name)
    }

    /// The variable with that value reference (aliases share one; the first
    /// in file order is returned).
    pub fn by_value_reference(&self, vr: u32) -> Option<&Variable3> {
        self.variables()
            .iter()
            .find(|v| v.attributes().value_reference == vr)
    }

    /// The number of scalar elements of the variable with value reference
    /// `vr`: 1 for a scalar, the product of its dimensions for an array (a
    /// dimension given by a structural parameter takes that parameter's
    /// start value). `None` when a dimension cannot be evaluated or the
    /// product overflows.
    pub fn element_count(&self, vr: u32) -> Option<u64> {
        self.element_count_with(vr, &[])
    }

    /// The same with structural parameters set to other values than their
    /// start values (`set`: value reference, value).
    pub fn element_count_with(&self, vr: u32, set: &[(u32, u64)]) -> Option<u64> {
        let v = self.by_value_reference(vr)?;
        self.shape_with(v, set)?
            .iter()
            .try_fold(1u64, |n, &d| n.checked_mul(d))
    }

    /// The numbers of continuous states and of event indicators the
    /// description declares (array elements counted, structural parameters
    /// at their start values); `None` where a size cannot be evaluated.
    pub fn declared_state_sizes(&self) -> Option<(u64, u64)> {
        self.declared_state_sizes_with(&[])
    }

    /// The same with structural parameters set (value reference, value).
    pub fn declared_state_sizes_with(&self, set: &[(u32, u64)]) -> Option<(u64, u64)> {
        let count = |list: &[Unknown3]| {
            list.iter().try_fold(0u64, |n, u| {
                n.checked_add(self.element_count_with(u.value_reference, set)?)
            })
        };
        let s = &self.model_structure;
        Some((
            count(&s.continuous_state_derivatives)?,
            count(&s.event_indicators)?,
        ))
    }

    /// The `independent` variable (time).
    pub fn independent(&self) -> Option<&Variable3> {
        self.variables()
            .iter()
            .find(|v| v.attributes().causality == Some(Causality::Independent))
    }
}
