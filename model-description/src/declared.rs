//! Declared types (FMI 2.0 §2.2.3, FMI 3.0 §2.4.4): a `<SimpleType>` of
//! `<TypeDefinitions>` gives the variables that name it in `declaredType`
//! the attributes they leave out (quantity, unit, display unit, min, max,
//! nominal) and, for an Enumeration, its items. An importer that reads the
//! variable alone loses them: headers without units, a unit check on
//! connections that sees nothing, enumeration items nobody can name.

use crate::description::ModelDescription;
use crate::units::{EnumerationItem, SimpleType};
use crate::variables::{BaseType, ScalarVariable};

impl ScalarVariable {
    /// The name in `declaredType`, if the variable gives one.
    pub fn declared_type(&self) -> Option<&str> {
        let name = match self.base_type()? {
            BaseType::Real => self.real.as_ref()?.declared_type.as_deref(),
            BaseType::Integer => self.integer.as_ref()?.declared_type.as_deref(),
            BaseType::Boolean => self.boolean.as_ref()?.declared_type.as_deref(),
            BaseType::String => self.string.as_ref()?.declared_type.as_deref(),
            BaseType::Enumeration => Some(self.enumeration.as_ref()?.declared_type.as_str()),
        }?;
        (!name.is_empty()).then_some(name)
    }
}

/// The base type a `<SimpleType>` defines.
fn kind(t: &SimpleType) -> Option<BaseType> {
    if t.real.is_some() {
        Some(BaseType::Real)
    } else if t.integer.is_some() {
        Some(BaseType::Integer)
    } else if t.boolean.is_some() {
        Some(BaseType::Boolean)
    } else if t.string.is_some() {
        Some(BaseType::String)
    } else if t.enumeration.is_some() {
        Some(BaseType::Enumeration)
    } else {
        None
    }
}

impl ModelDescription {
    /// The `<SimpleType>` of that name.
    pub fn simple_type(&self, name: &str) -> Option<&SimpleType> {
        self.type_definitions
            .as_ref()?
            .types
            .iter()
            .find(|t| t.name == name)
    }

    /// The items of an Enumeration variable's declared type (empty for any
    /// other variable, or when the file defines none).
    pub fn enumeration_items(&self, v: &ScalarVariable) -> &[EnumerationItem] {
        v.declared_type()
            .and_then(|t| self.simple_type(t))
            .and_then(|t| t.enumeration.as_ref())
            .map_or(&[], |e| e.items.as_slice())
    }

    /// Give every variable what its declared type says and it does not:
    /// the variable's own attributes win (the standard's rule). A
    /// `declaredType` that names no type of its base type is a malformed
    /// file; the problems are returned, one line each, for the caller to
    /// refuse the FMU with.
    pub fn apply_declared_types(&mut self) -> Vec<String> {
        let mut problems = Vec::new();
        let types = self.type_definitions.clone().unwrap_or_default();
        for v in &mut self.model_variables.variables {
            let Some(name) = v.declared_type().map(str::to_string) else {
                continue;
            };
            let Some(t) = types.types.iter().find(|t| t.name == name) else {
                problems.push(format!(
                    "variable {:?} declares type {name:?}, which TypeDefinitions does not define",
                    v.name
                ));
                continue;
            };
            if kind(t) != v.base_type() {
                problems.push(format!(
                    "variable {:?} is {} but declares type {name:?}, which is {}",
                    v.name,
                    v.base_type().map_or("untyped".into(), |b| b.to_string()),
                    kind(t).map_or("of no type".into(), |b| b.to_string()),
                ));
                continue;
            }
            if let (Some(a), Some(d)) = (v.real.as_mut(), t.real.as_ref()) {
                a.quantity = a.quantity.take().or_else(|| d.quantity.clone());
                a.unit = a.unit.take().or_else(|| d.unit.clone());
                a.display_unit = a.display_unit.take().or_else(|| d.display_unit.clone());
                a.min = a.min.or(d.min);
                a.max = a.max.or(d.max);
                a.nominal = a.nominal.or(d.nominal);
            }
            if let (Some(a), Some(d)) = (v.integer.as_mut(), t.integer.as_ref()) {
                a.quantity = a.quantity.take().or_else(|| d.quantity.clone());
                a.min = a.min.or(d.min);
                a.max = a.max.or(d.max);
            }
            if let (Some(a), Some(d)) = (v.enumeration.as_mut(), t.enumeration.as_ref()) {
                a.quantity = a.quantity.take().or_else(|| d.quantity.clone());
                // FMI 2.0 §2.2.3: min and max default to the smallest and
                // largest item.
                a.min = a.min.or_else(|| d.items.iter().map(|i| i.value).min());
                a.max = a.max.or_else(|| d.items.iter().map(|i| i.value).max());
            }
        }
        problems
    }
}

#[cfg(test)]
mod tests {
    use crate::from_xml;

    const MD: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{m}">
  <CoSimulation modelIdentifier="m"/>
  <TypeDefinitions>
    <SimpleType name="Torque"><Real quantity="Torque" unit="N.m" displayUnit="kN.m" min="-50" max="50" nominal="10"/></SimpleType>
    <SimpleType name="Count"><Integer min="0" max="9"/></SimpleType>
    <SimpleType name="Mode"><Enumeration><Item name="off" value="1"/><Item name="on" value="4"/></Enumeration></SimpleType>
  </TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="tau" valueReference="0" causality="output"><Real declaredType="Torque"/></ScalarVariable>
    <ScalarVariable name="own" valueReference="1" causality="output"><Real declaredType="Torque" unit="mN.m" max="3"/></ScalarVariable>
    <ScalarVariable name="n" valueReference="2" causality="parameter" variability="fixed"><Integer declaredType="Count" start="1"/></ScalarVariable>
    <ScalarVariable name="mode" valueReference="3" causality="parameter" variability="fixed"><Enumeration declaredType="Mode" start="1"/></ScalarVariable>
    <ScalarVariable name="bare" valueReference="4" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="1"/><Unknown index="2"/><Unknown index="5"/></Outputs></ModelStructure>
</fmiModelDescription>"#;

    #[test]
    fn a_declared_type_gives_what_the_variable_leaves_out() {
        let mut md = from_xml(MD).unwrap();
        assert_eq!(md.variable("tau").unwrap().unit(), None, "not applied yet");
        assert!(md.apply_declared_types().is_empty());
        let tau = md.variable("tau").unwrap().real.clone().unwrap();
        assert_eq!(tau.unit.as_deref(), Some("N.m"));
        assert_eq!(tau.display_unit.as_deref(), Some("kN.m"));
        assert_eq!(tau.quantity.as_deref(), Some("Torque"));
        assert_eq!(
            (tau.min, tau.max, tau.nominal),
            (Some(-50.0), Some(50.0), Some(10.0))
        );
        // The variable's own attributes win.
        let own = md.variable("own").unwrap().real.clone().unwrap();
        assert_eq!(
            (own.unit.as_deref(), own.max, own.min),
            (Some("mN.m"), Some(3.0), Some(-50.0))
        );
        let n = md.variable("n").unwrap().integer.clone().unwrap();
        assert_eq!((n.min, n.max), (Some(0), Some(9)));
        let mode = md.variable("mode").unwrap();
        let items: Vec<_> = md
            .enumeration_items(mode)
            .iter()
            .map(|i| (i.name.as_str(), i.value))
            .collect();
        assert_eq!(items, [("off", 1), ("on", 4)]);
        let e = mode.enumeration.as_ref().unwrap();
        assert_eq!((e.min, e.max), (Some(1), Some(4)));
        assert!(md.enumeration_items(md.variable("tau").unwrap()).is_empty());
        assert_eq!(md.variable("bare").unwrap().unit(), None);
    }

    #[test]
    fn a_declared_type_that_is_missing_or_of_another_kind_is_a_problem() {
        let text = MD
            .replace(
                r#"<Integer declaredType="Count""#,
                r#"<Integer declaredType="Torque""#,
            )
            .replace(r#"<Real/>"#, r#"<Real declaredType="Nowhere"/>"#);
        let mut md = from_xml(&text).unwrap();
        let problems = md.apply_declared_types();
        assert_eq!(problems.len(), 2, "{problems:?}");
        assert!(
            problems[0].contains("\"n\" is Integer but declares type \"Torque\", which is Real"),
            "{problems:?}"
        );
        assert!(
            problems[1].contains(
                "\"bare\" declares type \"Nowhere\", which TypeDefinitions does not define"
            ),
            "{problems:?}"
        );
    }
}
