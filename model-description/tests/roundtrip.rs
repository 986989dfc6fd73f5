//! Round trips of the typed model description against fixture files shaped
//! like other exporters' output.

use model_description::{
    from_xml, to_xml, BaseType, Causality, DependencyKind, Initial, StartValue, Variability,
};

const DYMOLA_STYLE: &str = include_str!("fixtures/dymola_style.xml");
const MINIMAL: &str = include_str!("fixtures/minimal_cs.xml");

#[test]
fn reads_vendor_shaped_file_and_keeps_every_attribute() {
    let md = from_xml(DYMOLA_STYLE).expect("parse");
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, "Vehicle.Drive");
    assert_eq!(md.number_of_event_indicators, Some(2));
    assert_eq!(md.variable_naming_convention.as_deref(), Some("structured"));
    let cs = md.co_simulation.as_ref().expect("CoSimulation");
    assert_eq!(cs.model_identifier, "Vehicle_Drive");
    assert!(cs.can_handle_variable_communication_step_size);
    assert!(cs.can_interpolate_inputs, "xs:boolean '1' reads as true");
    assert_eq!(cs.max_output_derivative_order, 1);
    assert!(cs.can_get_and_set_fmu_state);
    assert!(!cs.can_serialize_fmu_state);
    assert_eq!(
        md.model_exchange.as_ref().unwrap().model_identifier,
        "Vehicle_Drive"
    );

    let units = &md.unit_definitions.as_ref().unwrap().units;
    assert_eq!(units.len(), 2);
    assert_eq!(units[0].base_unit.as_ref().unwrap().rad, 1);
    assert_eq!(units[0].base_unit.as_ref().unwrap().s, -1);
    assert_eq!(units[0].display_units[0].name, "rpm");
    assert_eq!(units[1].base_unit.as_ref().unwrap().offset, Some(273.15));

    let types = &md.type_definitions.as_ref().unwrap().types;
    assert_eq!(types[1].enumeration.as_ref().unwrap().items.len(), 3);
    assert_eq!(types[1].enumeration.as_ref().unwrap().items[0].value, -1);

    let cats = &md.log_categories.as_ref().unwrap().categories;
    assert_eq!(cats[1].description.as_deref(), Some("errors"));
    assert_eq!(
        md.default_experiment.as_ref().unwrap().tolerance,
        Some(1e-6)
    );

    let v = md.variables();
    assert_eq!(v.len(), 8);
    assert_eq!(v[0].value_reference, 16777216);
    assert_eq!(v[0].causality(), Causality::Output);
    assert_eq!(v[0].initial, Some(Initial::Calculated));
    let w = v[0].real.as_ref().unwrap();
    assert_eq!(
        (w.min, w.max, w.nominal),
        (Some(-1e3), Some(1e3), Some(100.0))
    );
    assert_eq!(w.display_unit.as_deref(), Some("rpm"));
    assert_eq!(v[1].real.as_ref().unwrap().derivative, Some(1));
    assert_eq!(v[1].causality(), Causality::Local);
    assert_eq!(v[1].variability(), Variability::Continuous);
    assert_eq!(v[2].can_handle_multiple_set_per_time_instant, Some(false));
    assert_eq!(v[2].unit(), Some("N.m"));
    assert_eq!(v[2].start(), Some(StartValue::Real(0.0)));
    assert_eq!(v[3].base_type(), Some(BaseType::Enumeration));
    assert_eq!(v[3].start(), Some(StartValue::Integer(1)));
    assert_eq!(v[4].integer.as_ref().unwrap().max, Some(200));
    assert_eq!(v[4].start(), Some(StartValue::Integer(42)));
    assert_eq!(v[5].start(), Some(StartValue::Boolean(false)));
    assert_eq!(v[6].start(), Some(StartValue::String("a & b <c>".into())));
    assert_eq!(v[7].effective_initial(), Some(Initial::Calculated));

    let s = &md.model_structure;
    assert_eq!(s.outputs().len(), 1);
    assert_eq!(
        s.outputs()[0].dependencies.as_ref().map(|d| d.0.clone()),
        Some(vec![]),
        "dependencies=\"\" means no dependencies, not absent"
    );
    assert_eq!(
        s.derivatives()[0].dependencies.as_ref().unwrap().0,
        vec![1, 3]
    );
    assert_eq!(
        s.derivatives()[0].dependencies_kind.as_ref().unwrap().0,
        vec![DependencyKind::Dependent, DependencyKind::Constant]
    );
    assert_eq!(
        s.initial_unknowns()[0].dependencies,
        None,
        "absent stays absent"
    );
    assert_eq!(md.index_of("torque"), Some(3));
    assert_eq!(md.variable_by_index(3).unwrap().name, "torque");
    assert!(md.variable_by_index(0).is_none());
}

#[test]
fn write_then_read_is_identity() {
    for xml in [DYMOLA_STYLE, MINIMAL] {
        let md = from_xml(xml).unwrap();
        let written = to_xml(&md).unwrap();
        let again = from_xml(&written).unwrap_or_else(|e| panic!("{e}\n{written}"));
        assert_eq!(md, again, "round trip changed the description:\n{written}");
        // A second write is byte-identical: the writer is deterministic.
        assert_eq!(written, to_xml(&again).unwrap());
    }
}

#[test]
fn writer_keeps_xsd_element_order_and_empty_dependencies() {
    let md = from_xml(DYMOLA_STYLE).unwrap();
    let xml = to_xml(&md).unwrap();
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription"));
    let pos = |tag: &str| {
        xml.find(tag)
            .unwrap_or_else(|| panic!("{tag} missing:\n{xml}"))
    };
    assert!(pos("<ModelExchange") < pos("<CoSimulation"));
    assert!(pos("<CoSimulation") < pos("<UnitDefinitions"));
    assert!(pos("<UnitDefinitions") < pos("<TypeDefinitions"));
    assert!(pos("<TypeDefinitions") < pos("<LogCategories"));
    assert!(pos("<LogCategories") < pos("<DefaultExperiment"));
    assert!(pos("<DefaultExperiment") < pos("<ModelVariables"));
    assert!(pos("<Outputs") < pos("<Derivatives"));
    assert!(pos("<Derivatives") < pos("<InitialUnknowns"));
    assert!(xml.contains("dependencies=\"\""), "{xml}");
    assert!(
        xml.contains("a &amp; b &lt;c&gt;"),
        "strings are escaped: {xml}"
    );
    assert!(
        !xml.contains("someVendorAttribute"),
        "unknown attributes are dropped"
    );
}

#[test]
fn minimal_file_reads_with_defaults() {
    let md = from_xml(MINIMAL).unwrap();
    let cs = md.co_simulation.unwrap();
    assert!(
        !cs.can_get_and_set_fmu_state,
        "absent flags default to false"
    );
    assert_eq!(
        md.model_variables.variables[1].causality(),
        Causality::Parameter
    );
    assert_eq!(
        md.model_variables.variables[1].variability(),
        Variability::Fixed
    );
    assert_eq!(
        md.model_variables.variables[1].effective_initial(),
        Some(Initial::Exact)
    );
    assert_eq!(md.model_variables.variables[0].effective_initial(), None);
}

#[test]
fn rejects_garbage_with_clear_errors() {
    let cases: &[(&str, &str)] = &[
        ("not xml at all", "malformed"),
        ("<fmiModelDescription fmiVersion=\"1.0\" modelName=\"x\" guid=\"g\"><ModelVariables/><ModelStructure/></fmiModelDescription>", "fmiVersion"),
        ("<fmiModelDescription fmiVersion=\"2.0\" modelName=\"x\" guid=\"g\"><ModelVariables><ScalarVariable name=\"a\" valueReference=\"0\"/></ModelVariables><ModelStructure/></fmiModelDescription>", "no Real"),
        ("<fmiModelDescription fmiVersion=\"2.0\" modelName=\"x\" guid=\"g\"><ModelVariables/><ModelStructure><Outputs><Unknown index=\"4\"/></Outputs></ModelStructure></fmiModelDescription>", "index 4"),
        ("<fmiModelDescription fmiVersion=\"2.0\" modelName=\"x\" guid=\"g\"><ModelVariables><ScalarVariable name=\"a\" valueReference=\"zz\"><Real/></ScalarVariable></ModelVariables><ModelStructure/></fmiModelDescription>", "malformed"),
        ("<?xml version=\"1.0\"?><!DOCTYPE lolz [<!ENTITY lol \"lol\"><!ENTITY lol2 \"&lol;&lol;\">]><fmiModelDescription fmiVersion=\"2.0\" modelName=\"&lol2;\" guid=\"g\"/>", "entity"),
    ];
    for (xml, needle) in cases {
        let err = from_xml(xml).expect_err(xml).to_string();
        assert!(
            err.contains(needle),
            "error {err:?} should mention {needle:?}"
        );
    }
}
