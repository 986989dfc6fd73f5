//! `<ModelVariables>`: the scalar variables and their type-specific attributes
//! (FMI 2.0 standard §2.2.7).

use serde::{Deserialize, Serialize};

/// `causality` of a scalar variable (FMI 2.0 §2.2.7, default `local`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "camelCase")]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    #[default]
    Local,
    Independent,
    /// FMI 3.0 only: a parameter that array dimensions may refer to.
    StructuralParameter,
}

impl std::fmt::Display for Causality {
    /// The attribute value as FMI 2.0 spells it (`input`, `calculatedParameter`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
            Causality::StructuralParameter => "structuralParameter",
        })
    }
}

/// `variability` of a scalar variable (FMI 2.0 §2.2.7, default `continuous`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "camelCase")]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    #[default]
    Continuous,
}

impl std::fmt::Display for Variability {
    /// The attribute value as FMI 2.0 spells it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        })
    }
}

/// `initial` of a scalar variable (FMI 2.0 §2.2.7; when absent it follows
/// from causality and variability, see [`ScalarVariable::effective_initial`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

/// The five FMI 2.0 base types a scalar variable can have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BaseType {
    Real,
    Integer,
    Boolean,
    String,
    Enumeration,
}

impl std::fmt::Display for BaseType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BaseType::Real => "Real",
            BaseType::Integer => "Integer",
            BaseType::Boolean => "Boolean",
            BaseType::String => "String",
            BaseType::Enumeration => "Enumeration",
        })
    }
}

impl crate::element3::Type3 {
    /// The base type the view gives it.
    pub fn base(self) -> BaseType {
        use crate::element3::Type3::*;
        match self {
            Float32 | Float64 => BaseType::Real,
            Int8 | UInt8 | Int16 | UInt16 | Int32 | UInt32 | Int64 | UInt64 => BaseType::Integer,
            Boolean => BaseType::Boolean,
            String | Binary => BaseType::String,
            Enumeration => BaseType::Enumeration,
        }
    }
}

/// `<Real>` inside a `<ScalarVariable>`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct RealAttributes {
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none")]
    pub declared_type: Option<String>,
    #[serde(rename = "@quantity", skip_serializing_if = "Option::is_none")]
    pub quantity: Option<String>,
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    #[serde(rename = "@displayUnit", skip_serializing_if = "Option::is_none")]
    pub display_unit: Option<String>,
    #[serde(rename = "@relativeQuantity", skip_serializing_if = "Option::is_none")]
    pub relative_quantity: Option<bool>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    #[serde(rename = "@nominal", skip_serializing_if = "Option::is_none")]
    pub nominal: Option<f64>,
    #[serde(rename = "@unbounded", skip_serializing_if = "Option::is_none")]
    pub unbounded: Option<bool>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    pub derivative: Option<u32>,
    #[serde(rename = "@reinit", skip_serializing_if = "Option::is_none")]
    pub reinit: Option<bool>,
}

/// `<Integer>` inside a `<ScalarVariable>`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct IntegerAttributes {
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none")]
    pub declared_type: Option<String>,
    #[serde(rename = "@quantity", skip_serializing_if = "Option::is_none")]
    pub quantity: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    pub min: Option<i32>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    pub max: Option<i32>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    pub start: Option<i32>,
}

/// `<Boolean>` inside a `<ScalarVariable>`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct BooleanAttributes {
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none")]
    pub declared_type: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    pub start: Option<bool>,
}

/// `<String>` inside a `<ScalarVariable>`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct StringAttributes {
    #[serde(rename = "@declaredType", skip_serializing_if = "Option::is_none")]
    pub declared_type: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    pub start: Option<String>,
}

/// `<Enumeration>` inside a `<ScalarVariable>`; `declaredType` is required
/// by the standard but tolerated missing on read.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct EnumerationAttributes {
    #[serde(rename = "@declaredType")]
    pub declared_type: String,
    #[serde(rename = "@quantity", skip_serializing_if = "Option::is_none")]
    pub quantity: Option<String>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    pub min: Option<i32>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    pub max: Option<i32>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    pub start: Option<i32>,
}

/// A start value of any base type, as [`ScalarVariable::start`] returns it.
#[derive(Debug, Clone, PartialEq)]
pub enum StartValue {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// One `<ScalarVariable>`. Exactly one of the type elements is present in a
/// valid file; [`ScalarVariable::base_type`] says which. Unknown children
/// (`<Annotations>`, vendor tags) are skipped on read.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ScalarVariable {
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
    #[serde(rename = "Real", skip_serializing_if = "Option::is_none")]
    pub real: Option<RealAttributes>,
    #[serde(rename = "Integer", skip_serializing_if = "Option::is_none")]
    pub integer: Option<IntegerAttributes>,
    #[serde(rename = "Boolean", skip_serializing_if = "Option::is_none")]
    pub boolean: Option<BooleanAttributes>,
    #[serde(rename = "String", skip_serializing_if = "Option::is_none")]
    pub string: Option<StringAttributes>,
    #[serde(rename = "Enumeration", skip_serializing_if = "Option::is_none")]
    pub enumeration: Option<EnumerationAttributes>,
    /// In the scalar view of an FMI 3.0 description: the variable's FMI 3.0
    /// type and, for an array element, its array (not part of any file).
    #[serde(skip)]
    pub fmi3: Option<crate::element3::Element3>,
}

impl ScalarVariable {
    /// The variable's base type, `None` when the file gave no type element.
    pub fn base_type(&self) -> Option<BaseType> {
        if self.real.is_some() {
            Some(BaseType::Real)
        } else if self.integer.is_some() {
            Some(BaseType::Integer)
        } else if self.boolean.is_some() {
            Some(BaseType::Boolean)
        } else if self.string.is_some() {
            Some(BaseType::String)
        } else if self.enumeration.is_some() {
            Some(BaseType::Enumeration)
        } else {
            None
        }
    }

    /// Causality with the standard's default (`local`) applied.
    pub fn causality(&self) -> Causality {
        self.causality.unwrap_or_default()
    }

    /// Variability with the standard's default (`continuous`) applied.
    pub fn variability(&self) -> Variability {
        self.variability.unwrap_or_default()
    }

    /// `initial` as given, or the default the FMI 2.0 table (§2.2.7, Table
    /// "initial") assigns to this causality/variability pair.
    pub fn effective_initial(&self) -> Option<Initial> {
        if self.initial.is_some() {
            return self.initial;
        }
        use Causality as C;
        use Variability as V;
        match (self.causality(), self.variability()) {
            (C::Parameter | C::StructuralParameter, _) => Some(Initial::Exact),
            (C::CalculatedParameter, _) => Some(Initial::Calculated),
            (C::Input, _) | (C::Independent, _) => None,
            (C::Output | C::Local, V::Constant) => Some(Initial::Exact),
            (C::Output | C::Local, _) => Some(Initial::Calculated),
        }
    }

    /// The unit of a Real variable, if declared on the variable itself.
    pub fn unit(&self) -> Option<&str> {
        self.real.as_ref().and_then(|r| r.unit.as_deref())
    }

    /// The start value, whatever its type.
    pub fn start(&self) -> Option<StartValue> {
        if let Some(r) = &self.real {
            return r.start.map(StartValue::Real);
        }
        if let Some(i) = &self.integer {
            return i.start.map(StartValue::Integer);
        }
        if let Some(e) = &self.enumeration {
            return e.start.map(StartValue::Integer);
        }
        if let Some(b) = &self.boolean {
            return b.start.map(StartValue::Boolean);
        }
        if let Some(s) = &self.string {
            return s.start.clone().map(StartValue::String);
        }
        None
    }
}

/// `<ModelVariables>`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelVariables {
    #[serde(rename = "ScalarVariable")]
    pub variables: Vec<ScalarVariable>,
}
