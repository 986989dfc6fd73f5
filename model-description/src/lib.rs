//! Typed FMI 2.0 and FMI 3.0 model descriptions ([`fmi3`] for 3.0).
//!
//! The FMUs of this project fill these structs from their variable tables
//! and serialize them ([`to_xml`]); the master reads any exporter's
//! `modelDescription.xml` back into the same types ([`from_xml`]). Unknown
//! elements and attributes (vendor annotations, `<SourceFiles>`, …) are
//! skipped, never fatal; the attributes FMI 2.0 defines are all kept.

use serde::Serialize as _;

mod declared;
mod description;
mod element3;
pub mod fmi3;
mod structure;
mod units;
mod variables;
mod view3;

pub use description::{
    Category, CoSimulation, DefaultExperiment, LogCategories, ModelDescription, ModelExchange,
};
pub use element3::{subscript, Element3, Type3};
pub use structure::{DependencyKind, IndexList, KindList, ModelStructure, Unknown, Unknowns};
pub use units::{
    BaseUnit, DisplayUnit, EnumerationItem, EnumerationType, IntegerType, NoAttributes, RealType,
    SimpleType, TypeDefinitions, Unit, UnitDefinitions,
};
pub use variables::{
    BaseType, BooleanAttributes, Causality, EnumerationAttributes, Initial, IntegerAttributes,
    ModelVariables, RealAttributes, ScalarVariable, StartValue, StringAttributes, Variability,
};
pub use view3::{Excluded, View3};

/// What can go wrong reading or writing a model description.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The XML is not well-formed or does not have the FMI 2.0 shape; the
    /// message says where (line and column) when the XML itself is broken.
    #[error("malformed modelDescription.xml: {0}")]
    Parse(String),
    #[error("cannot write modelDescription.xml: {0}")]
    Write(#[from] quick_xml::SeError),
    #[error("not an FMI 2.0 model description: fmiVersion is {0:?}")]
    Version(String),
    #[error("modelDescription.xml is not valid: {0}")]
    Invalid(String),
}

/// One message for a failed parse: the first syntax error with its line and
/// column when the XML is not well-formed, else the deserializer's message.
/// (quick-xml's error repeats its cause in its own text, so it is turned
/// into a plain message rather than kept as a source.)
fn parse_error(xml: &str, e: &quick_xml::DeError) -> String {
    let mut reader = quick_xml::Reader::from_str(xml);
    reader.config_mut().check_end_names = true;
    loop {
        match reader.read_event() {
            Ok(quick_xml::events::Event::Eof) => break,
            Ok(_) => {}
            Err(syntax) => {
                let at = (reader.error_position() as usize).min(xml.len());
                let before = &xml.as_bytes()[..at];
                let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
                let column = at
                    - before
                        .iter()
                        .rposition(|&b| b == b'\n')
                        .map_or(0, |p| p + 1)
                    + 1;
                return format!("line {line}, column {column}: {syntax}");
            }
        }
    }
    match e {
        quick_xml::DeError::InvalidXml(inner) => inner.to_string(),
        other => other.to_string(),
    }
}

/// Parse a `modelDescription.xml`. Checks `fmiVersion` is 2.x and that every
/// variable has a type element and every ModelStructure index exists, so that
/// callers can index without further checks.
pub fn from_xml(xml: &str) -> Result<ModelDescription, Error> {
    if xml.contains("<!ENTITY") {
        // quick-xml does not expand entities; refuse DTD entity tricks
        // explicitly rather than silently reading something else.
        return Err(Error::Invalid(
            "DTD entity declarations are not allowed".into(),
        ));
    }
    let md: ModelDescription =
        quick_xml::de::from_str(xml).map_err(|e| Error::Parse(parse_error(xml, &e)))?;
    if !md.fmi_version.starts_with("2.") && md.fmi_version != "2" {
        return Err(Error::Version(md.fmi_version));
    }
    for v in md.variables() {
        if v.base_type().is_none() {
            return Err(Error::Invalid(format!(
                "variable {:?} has no Real, Integer, Boolean, String or Enumeration element",
                v.name
            )));
        }
    }
    let n = md.variables().len() as u32;
    let s = &md.model_structure;
    for u in s
        .outputs()
        .iter()
        .chain(s.derivatives())
        .chain(s.initial_unknowns())
    {
        let deps = u.dependencies.as_ref().map_or(&[][..], |d| &d.0[..]);
        for &i in std::iter::once(&u.index).chain(deps) {
            if i == 0 || i > n {
                return Err(Error::Invalid(format!(
                    "ModelStructure refers to variable index {i}, but there are {n} variables"
                )));
            }
        }
    }
    Ok(md)
}

/// Parse an FMI 3.0 `modelDescription.xml`. Checks `fmiVersion` is 3.x, that
/// there is exactly one independent variable, that value references are
/// unique (aliases aside: same reference, same type) and that every
/// ModelStructure entry and array dimension refers to a variable that exists.
pub fn from_xml3(xml: &str) -> Result<fmi3::ModelDescription3, Error> {
    if xml.contains("<!ENTITY") {
        return Err(Error::Invalid(
            "DTD entity declarations are not allowed".into(),
        ));
    }
    let md: fmi3::ModelDescription3 =
        quick_xml::de::from_str(xml).map_err(|e| Error::Parse(parse_error(xml, &e)))?;
    if !md.fmi_version.starts_with("3.") && md.fmi_version != "3" {
        return Err(Error::Version(md.fmi_version));
    }
    let independents = md
        .variables()
        .iter()
        .filter(|v| v.attributes().causality == Some(Causality::Independent))
        .count();
    if independents != 1 {
        return Err(Error::Invalid(format!(
            "{independents} independent variables; FMI 3.0 requires exactly one"
        )));
    }
    let mut types = std::collections::HashMap::new();
    for v in md.variables() {
        let vr = v.attributes().value_reference;
        if let Some(other) = types.insert(vr, v.type_name()) {
            if other != v.type_name() {
                return Err(Error::Invalid(format!(
                    "value reference {vr} is used by a {other} and a {} variable ({:?})",
                    v.type_name(),
                    v.name()
                )));
            }
        }
    }
    let s = &md.model_structure;
    for u in s
        .outputs
        .iter()
        .chain(&s.continuous_state_derivatives)
        .chain(&s.clocked_states)
        .chain(&s.initial_unknowns)
        .chain(&s.event_indicators)
    {
        let deps = u.dependencies.as_ref().map_or(&[][..], |d| &d.0[..]);
        for &vr in std::iter::once(&u.value_reference).chain(deps) {
            if !types.contains_key(&vr) {
                return Err(Error::Invalid(format!(
                    "ModelStructure refers to value reference {vr}, which no variable has"
                )));
            }
        }
    }
    for v in md.variables() {
        for d in &v.attributes().dimensions {
            if let Some(vr) = d.value_reference {
                if !types.contains_key(&vr) {
                    return Err(Error::Invalid(format!(
                        "a dimension of {:?} refers to value reference {vr}, which no variable has",
                        v.name()
                    )));
                }
            }
        }
    }
    Ok(md)
}

/// The `fmiVersion` of a model description without parsing the rest: the
/// master uses it to pick the 2.0 or 3.0 reader.
pub fn fmi_version(xml: &str) -> Option<String> {
    let mut reader = quick_xml::Reader::from_str(xml);
    loop {
        match reader.read_event().ok()? {
            quick_xml::events::Event::Start(e) | quick_xml::events::Event::Empty(e)
                if e.name().into_inner() == "fmiModelDescription" =>
            {
                let a = e.try_get_attribute("fmiVersion").ok()??;
                return Some(a.value.into_owned());
            }
            quick_xml::events::Event::Eof => return None,
            _ => {}
        }
    }
}

/// Serialize an FMI 3.0 description (UTF-8, with declaration, two-space
/// indentation).
pub fn to_xml3(md: &fmi3::ModelDescription3) -> Result<String, Error> {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let mut ser = quick_xml::se::Serializer::new(&mut out);
    ser.indent(' ', 2);
    md.serialize(ser)?;
    out.push('\n');
    Ok(out)
}

/// Serialize to a complete `modelDescription.xml` (UTF-8, with declaration,
/// two-space indentation).
pub fn to_xml(md: &ModelDescription) -> Result<String, Error> {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let mut ser = quick_xml::se::Serializer::new(&mut out);
    ser.indent(' ', 2);
    md.serialize(ser)?;
    out.push('\n');
    Ok(out)
}
