//! The FMI 3.0 reader and writer: a description in the shapes other
//! exporters write (arrays with structural parameters, String starts,
//! enumerations, clocks, annotations, terminals' references), read, written
//! and read again unchanged; malformed ones refused with a reason.

use model_description::fmi3::*;
use model_description::{fmi_version, from_xml3, to_xml3, Causality, Error};

/// Written for this test in the layout the FMI 3.0 standard's examples use.
const THIRD_PARTY: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Tank" instantiationToken="{00000000-0000-0000-0000-000000000001}"
    generationTool="hand" variableNamingConvention="structured">
  <ModelExchange modelIdentifier="tank" canGetAndSetFMUState="true" needsCompletedIntegratorStep="true">
    <Annotations><Annotation type="com.example"><x/></Annotation></Annotations>
  </ModelExchange>
  <CoSimulation modelIdentifier="tank" canHandleVariableCommunicationStepSize="true" hasEventMode="true"
      fixedInternalStepSize="0.01"/>
  <UnitDefinitions><Unit name="m"><BaseUnit m="1"/></Unit></UnitDefinitions>
  <TypeDefinitions>
    <Float64Type name="Length" unit="m"/>
    <EnumerationType name="Mode">
      <Item name="off" value="0"/>
      <Item name="on" value="1" description="running"/>
    </EnumerationType>
  </TypeDefinitions>
  <LogCategories><Category name="logEvents"/></LogCategories>
  <DefaultExperiment startTime="0" stopTime="10" tolerance="1e-6"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <UInt64 name="n" valueReference="1" causality="structuralParameter" variability="fixed" start="3"/>
    <Float64 name="h" valueReference="2" causality="output" variability="continuous" initial="exact" start="1 2 3" declaredType="Length">
      <Dimension valueReference="1"/>
    </Float64>
    <Float64 name="der(h)" valueReference="3" causality="local" variability="continuous" derivative="2">
      <Dimension valueReference="1"/>
    </Float64>
    <Enumeration name="mode" valueReference="4" declaredType="Mode" causality="parameter" variability="fixed" start="1"/>
    <String name="label" valueReference="5" causality="parameter" variability="fixed"><Start value="tank A"/></String>
    <Clock name="tick" valueReference="6" causality="input" intervalVariability="constant" intervalDecimal="0.1"/>
    <Int32 name="count" valueReference="7" causality="output" variability="discrete" clocks="6"/>
    <Float64 name="h_alias" valueReference="2" causality="local" variability="continuous"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="2"/>
    <Output valueReference="7" dependencies="" />
    <ContinuousStateDerivative valueReference="3" dependencies="2" dependenciesKind="dependent"/>
    <InitialUnknown valueReference="3"/>
  </ModelStructure>
  <Annotations><Annotation type="x"/></Annotations>
</fmiModelDescription>
"#;

#[test]
fn third_party_shapes_read_write_and_read_again_unchanged() {
    assert_eq!(fmi_version(THIRD_PARTY).as_deref(), Some("3.0"));
    let md = from_xml3(THIRD_PARTY).expect("reads");
    assert_eq!(md.model_exchange.as_ref().unwrap().model_identifier, "tank");
    assert!(
        md.model_exchange
            .as_ref()
            .unwrap()
            .needs_completed_integrator_step
    );
    let cs = md.co_simulation.as_ref().unwrap();
    assert!(cs.has_event_mode && cs.fixed_internal_step_size == Some(0.01));
    assert_eq!(md.independent().unwrap().name(), "time");
    let h = md.variable("h").unwrap();
    assert!(h.is_array() && h.start_values() == ["1", "2", "3"]);
    assert_eq!(h.attributes().dimensions[0].value_reference, Some(1));
    assert_eq!(
        md.variable("n").unwrap().attributes().causality,
        Some(Causality::StructuralParameter)
    );
    assert_eq!(md.variable("label").unwrap().start_values(), ["tank A"]);
    assert!(matches!(md.variable("tick"), Some(Variable3::Clock(_))));
    assert!(matches!(
        md.variable("mode"),
        Some(Variable3::Enumeration(_))
    ));
    assert_eq!(md.by_value_reference(2).unwrap().name(), "h");
    let types = &md.type_definitions.as_ref().unwrap().types;
    assert_eq!(types[1].definition().items[1].name, "on");
    let s = &md.model_structure;
    assert_eq!(s.outputs.len(), 2);
    assert!(s.outputs[0].dependencies.is_none());
    assert_eq!(
        s.outputs[1].dependencies.as_ref().unwrap().0,
        Vec::<u32>::new()
    );
    assert_eq!(
        s.continuous_state_derivatives[0]
            .dependencies
            .as_ref()
            .unwrap()
            .0,
        vec![2]
    );
    let again = from_xml3(&to_xml3(&md).unwrap()).unwrap();
    assert_eq!(again, md);
}

#[test]
fn malformed_fmi3_descriptions_are_refused_with_a_reason() {
    let no_time = THIRD_PARTY.replace("causality=\"independent\"", "causality=\"local\"");
    match from_xml3(&no_time) {
        Err(Error::Invalid(m)) => assert!(m.contains("0 independent variables"), "{m}"),
        other => panic!("{other:?}"),
    }
    let dangling = THIRD_PARTY.replace(
        "<InitialUnknown valueReference=\"3\"/>",
        "<InitialUnknown valueReference=\"42\"/>",
    );
    match from_xml3(&dangling) {
        Err(Error::Invalid(m)) => assert!(m.contains("value reference 42"), "{m}"),
        other => panic!("{other:?}"),
    }
    let clash = THIRD_PARTY
        .replace(
            "<Float64 name=\"h_alias\" valueReference=\"2\"",
            "<Int32 name=\"h_alias\" valueReference=\"2\"",
        )
        .replace(
            "variability=\"continuous\"/>\n  </ModelVariables>",
            "variability=\"discrete\"/>\n  </ModelVariables>",
        );
    match from_xml3(&clash) {
        Err(Error::Invalid(m)) => assert!(m.contains("value reference 2 is used by"), "{m}"),
        other => panic!("{other:?}"),
    }
    let v2 = THIRD_PARTY.replace("fmiVersion=\"3.0\"", "fmiVersion=\"2.0\"");
    assert!(matches!(from_xml3(&v2), Err(Error::Version(v)) if v == "2.0"));
    let broken = THIRD_PARTY.replace("</ModelVariables>", "</ModelVariable>");
    match from_xml3(&broken) {
        Err(Error::Parse(m)) => assert!(m.contains("line "), "{m}"),
        other => panic!("{other:?}"),
    }
}
