//! `<ModelStructure>`: outputs, derivatives and initial unknowns with their
//! dependencies (FMI 2.0 standard §2.2.8).

use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A whitespace-separated list of 1-based ModelVariables indices, the form
/// of the `dependencies` attribute. An empty list (`dependencies=""`) means
/// "depends on nothing" and is distinct from an absent attribute, which means
/// "may depend on everything".
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct IndexList(pub Vec<u32>);

impl Serialize for IndexList {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let text: Vec<String> = self.0.iter().map(u32::to_string).collect();
        s.serialize_str(&text.join(" "))
    }
}

impl<'de> Deserialize<'de> for IndexList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.split_whitespace()
            .map(|t| {
                t.parse::<u32>()
                    .map_err(|_| D::Error::custom(format!("invalid index {t:?} in dependencies")))
            })
            .collect::<Result<Vec<_>, _>>()
            .map(IndexList)
    }
}

/// A whitespace-separated list of dependency kinds (`dependenciesKind`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct KindList(pub Vec<DependencyKind>);

/// One entry of `dependenciesKind` (FMI 2.0 §2.2.8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DependencyKind {
    Dependent,
    Constant,
    Fixed,
    Tunable,
    Discrete,
}

impl DependencyKind {
    fn as_str(self) -> &'static str {
        match self {
            DependencyKind::Dependent => "dependent",
            DependencyKind::Constant => "constant",
            DependencyKind::Fixed => "fixed",
            DependencyKind::Tunable => "tunable",
            DependencyKind::Discrete => "discrete",
        }
    }

    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "dependent" => DependencyKind::Dependent,
            "constant" => DependencyKind::Constant,
            "fixed" => DependencyKind::Fixed,
            "tunable" => DependencyKind::Tunable,
            "discrete" => DependencyKind::Discrete,
            _ => return None,
        })
    }
}

impl Serialize for KindList {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let text: Vec<&str> = self.0.iter().map(|k| k.as_str()).collect();
        s.serialize_str(&text.join(" "))
    }
}

impl<'de> Deserialize<'de> for KindList {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.split_whitespace()
            .map(|t| {
                DependencyKind::parse(t)
                    .ok_or_else(|| D::Error::custom(format!("unknown dependency kind {t:?}")))
            })
            .collect::<Result<Vec<_>, _>>()
            .map(KindList)
    }
}

/// One `<Unknown>` of Outputs, Derivatives or InitialUnknowns.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Unknown {
    /// 1-based index into ModelVariables.
    #[serde(rename = "@index")]
    pub index: u32,
    /// `None`: may depend on all knowns; `Some(empty)`: depends on none.
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    pub dependencies: Option<IndexList>,
    #[serde(rename = "@dependenciesKind", skip_serializing_if = "Option::is_none")]
    pub dependencies_kind: Option<KindList>,
}

/// A list of `<Unknown>` elements.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Unknowns {
    #[serde(rename = "Unknown")]
    pub unknowns: Vec<Unknown>,
}

fn unknowns_empty(u: &Option<Unknowns>) -> bool {
    u.as_ref().is_none_or(|u| u.unknowns.is_empty())
}

/// `<ModelStructure>`; the element order Outputs, Derivatives,
/// InitialUnknowns is the one the XSD requires and is kept on write.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelStructure {
    #[serde(rename = "Outputs", skip_serializing_if = "unknowns_empty")]
    pub outputs: Option<Unknowns>,
    #[serde(rename = "Derivatives", skip_serializing_if = "unknowns_empty")]
    pub derivatives: Option<Unknowns>,
    #[serde(rename = "InitialUnknowns", skip_serializing_if = "unknowns_empty")]
    pub initial_unknowns: Option<Unknowns>,
}

impl ModelStructure {
    /// The `<Outputs>` entries (empty when the element is absent).
    pub fn outputs(&self) -> &[Unknown] {
        self.outputs.as_ref().map_or(&[], |u| &u.unknowns)
    }

    /// The `<Derivatives>` entries.
    pub fn derivatives(&self) -> &[Unknown] {
        self.derivatives.as_ref().map_or(&[], |u| &u.unknowns)
    }

    /// The `<InitialUnknowns>` entries.
    pub fn initial_unknowns(&self) -> &[Unknown] {
        self.initial_unknowns.as_ref().map_or(&[], |u| &u.unknowns)
    }
}
