//! The scalar FMI 2.0-shaped view of an FMI 3.0 description, as the master
//! imports it.

use model_description::{from_xml3, BaseType, Causality, Element3, Type3};

const XML: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{tok}">
  <ModelExchange modelIdentifier="m" needsCompletedIntegratorStep="true"/>
  <CoSimulation modelIdentifier="m" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions><Unit name="m"/></UnitDefinitions>
  <TypeDefinitions><Float64Type name="Length" unit="m"/></TypeDefinitions>
  <DefaultExperiment stopTime="2" tolerance="1e-7"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x" valueReference="1" causality="output" declaredType="Length" start="1"/>
    <Float64 name="der(x)" valueReference="2" derivative="1"/>
    <UInt64 name="n" valueReference="3" causality="structuralParameter" variability="fixed" start="3"/>
    <Float64 name="w" valueReference="4" causality="local" start="0 0 0"><Dimension valueReference="3"/></Float64>
    <Int32 name="k" valueReference="5" causality="input" start="2"/>
    <Enumeration name="mode" valueReference="6" causality="parameter" variability="fixed" start="1" declaredType="Modes"/>
    <Boolean name="on" valueReference="7" causality="output" variability="discrete" start="true"/>
    <Float32 name="f" valueReference="8" causality="output"/>
    <Float64 name="lost" valueReference="9"><Dimension valueReference="7"/></Float64>
    <UInt8 name="m" valueReference="10" causality="output" start="1 2 3 4 5 6"><Dimension start="2"/><Dimension start="3"/></UInt8>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="1" dependencies="1 5 8"/>
    <Output valueReference="7" dependencies=""/>
    <Output valueReference="8"/>
    <ContinuousStateDerivative valueReference="2" dependencies="1"/>
    <InitialUnknown valueReference="2"/>
    <EventIndicator valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
"#;

#[test]
fn the_view_keeps_the_scalars_and_names_what_it_leaves_out() {
    let md3 = from_xml3(XML).unwrap();
    let view = md3.scalar_view();
    let md = &view.description;
    let names: Vec<&str> = md.variables().iter().map(|v| v.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "x", "der(x)", "n", "w[1]", "w[2]", "w[3]", "k", "mode", "on", "f", "m[1,1]", "m[1,2]",
            "m[1,3]", "m[2,1]", "m[2,2]", "m[2,3]"
        ]
    );
    let why: Vec<(&str, &str)> = view
        .excluded
        .iter()
        .map(|e| (e.name.as_str(), e.why.as_str()))
        .collect();
    assert_eq!(why, [("lost", "its dimensions cannot be evaluated")]);
    // Every type is reached in its own FMI 3.0 type; elements name their array.
    let f = md.variable("f").unwrap();
    assert_eq!(f.base_type(), Some(BaseType::Real));
    assert_eq!(f.fmi3.as_ref().unwrap().ty, Type3::Float32);
    let n = md.variable("n").unwrap();
    assert_eq!(n.base_type(), Some(BaseType::Integer));
    assert_eq!(n.fmi3.as_ref().unwrap().ty, Type3::UInt64);
    let m = md.variable("m[2,1]").unwrap();
    assert_eq!(
        m.fmi3,
        Some(Element3 {
            ty: Type3::UInt8,
            vr: 10,
            index: 3,
            len: 6,
            array: Some(("m".into(), vec![2, 3]))
        })
    );
    assert_eq!(
        m.integer.as_ref().unwrap().start,
        Some(4),
        "its own start value"
    );
    assert_eq!(
        md.variable("w[2]").unwrap().real.as_ref().unwrap().start,
        Some(0.0)
    );
    // Elements get value references of their own, none the FMU uses.
    let mut vrs: Vec<u32> = md.variables().iter().map(|v| v.value_reference).collect();
    vrs.sort();
    vrs.dedup();
    assert_eq!(vrs.len(), md.variables().len());
    assert!(md
        .variables()
        .iter()
        .filter(|v| v.fmi3.as_ref().unwrap().array.is_some())
        .all(|v| v.value_reference > 10));
    // A structural parameter's value reshapes the arrays that follow it.
    let two = md3.scalar_view_with(&[(3, 2)]);
    let ws: Vec<&str> = two
        .description
        .variables()
        .iter()
        .filter(|v| v.name.starts_with("w["))
        .map(|v| v.name.as_str())
        .collect();
    assert_eq!(ws, ["w[1]", "w[2]"]);
    let x = md.variable("x").unwrap();
    assert_eq!(x.base_type(), Some(BaseType::Real));
    assert_eq!(x.unit(), Some("m"), "the declared type's unit");
    assert_eq!(x.real.as_ref().unwrap().start, Some(1.0));
    // derivative="1" (a value reference) becomes index 1 (x, first in the view).
    assert_eq!(
        md.variable("der(x)")
            .unwrap()
            .real
            .as_ref()
            .unwrap()
            .derivative,
        Some(1)
    );
    assert_eq!(
        md.variable("k").unwrap().base_type(),
        Some(BaseType::Integer)
    );
    assert_eq!(
        md.variable("mode").unwrap().base_type(),
        Some(BaseType::Enumeration)
    );
    assert_eq!(md.variable("on").unwrap().causality(), Causality::Output);
    let s = &md.model_structure;
    // Outputs by index (the Float32 one and the dependency on it kept).
    let outs: Vec<(u32, Option<Vec<u32>>)> = s
        .outputs()
        .iter()
        .map(|u| (u.index, u.dependencies.as_ref().map(|d| d.0.clone())))
        .collect();
    assert_eq!(
        outs,
        [(1, Some(vec![1, 7, 10])), (9, Some(vec![])), (10, None)]
    );
    assert_eq!(s.derivatives().len(), 1);
    assert_eq!(s.derivatives()[0].index, 2);
    assert_eq!(md.number_of_event_indicators, Some(1));
    let me = md.model_exchange.as_ref().unwrap();
    assert!(!me.completed_integrator_step_not_needed);
    assert!(
        md.co_simulation
            .as_ref()
            .unwrap()
            .can_handle_variable_communication_step_size
    );
    assert_eq!(md.guid, "{tok}");
    assert_eq!(
        md.default_experiment.as_ref().unwrap().tolerance,
        Some(1e-7)
    );
}

/// `<Alias>` names resolve to their variable in the view; an alias of a
/// variable the view leaves out is left out with it, saying whose.
#[test]
fn aliases_resolve_and_follow_their_variable() {
    let xml = XML
        .replace(
            r#"<Float64 name="x" valueReference="1" causality="output" declaredType="Length" start="1"/>"#,
            r#"<Float64 name="x" valueReference="1" causality="output" declaredType="Length" start="1"><Alias name="position"/></Float64>"#,
        )
        .replace(
            r#"<Float32 name="f" valueReference="8" causality="output"/>"#,
            r#"<Float32 name="f" valueReference="8" causality="output"><Alias name="force"/></Float32>"#,
        );
    let view = from_xml3(&xml).unwrap().scalar_view();
    let md = &view.description;
    assert_eq!(md.resolve("position"), "x");
    assert_eq!(md.variable("position").unwrap().value_reference, 1);
    assert_eq!(md.index_of("position"), md.index_of("x"));
    // No variable of the alias's name is added (no second column).
    assert!(md.variables().iter().all(|v| v.name != "position"));
    assert_eq!(md.resolve("force"), "f");
    let xml = xml.replace(
        r#"<Float64 name="lost" valueReference="9">"#,
        r#"<Float64 name="lost" valueReference="9"><Alias name="gone"/>"#,
    );
    let view = from_xml3(&xml).unwrap().scalar_view();
    let gone = view.excluded.iter().find(|x| x.name == "gone").unwrap();
    assert_eq!(
        gone.why,
        "it is an alias of lost, and its dimensions cannot be evaluated"
    );
}
