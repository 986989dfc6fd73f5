//! SSP 1.0 (System Structure and Parameterization): scenarios written as
//! `.ssp` archives (`SystemStructure.ssd` plus the FMUs under `resources/`),
//! and `.ssp`/`.ssd` files of other tools read back as scenarios.
//!
//! Written: components with their input/output connectors, inline parameter
//! bindings (`ssd:ParameterValues` with an `ssv:ParameterSet`), connections,
//! `ssd:DefaultExperiment` with start and stop time and the fixed step as an
//! Open Simulation Platform annotation (`osp:FixedStepAlgorithm
//! baseStepSize`), which libcosim reads; OMSimulator reads the same file.
//! Read: the same elements; other annotations and elements are skipped.
//!
//! Three rooms: the typed SSD elements (`format`), the writer (`write`)
//! and the reader (`read`), which never import each other.

mod format;
mod read;
mod write;

pub use format::*;
pub use read::scenario_of;
pub use write::{ssd_of, write_archive};

#[cfg(test)]
mod tests {
    use super::read::value_of;
    use super::*;
    use crate::scenario::model::Value;

    /// An SSD in the shape other tools write (default namespace prefixes,
    /// annotations of unknown types, extra elements).
    const OTHER: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
    xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
    xmlns:osp="https://opensimulationplatform.com/SSP/OSPAnnotations"
    xmlns:oms="https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
    name="loop" version="1.0">
  <ssd:System name="loop" description="two gains">
    <ssd:Connectors/>
    <ssd:Elements>
      <ssd:Component name="a" type="application/x-fmu-sharedlibrary" source="resources/gain.fmu">
        <ssd:Connectors>
          <ssd:Connector name="u" kind="input"><ssc:Real/></ssd:Connector>
          <ssd:Connector name="y" kind="output"><ssc:Real unit="N.m"/></ssd:Connector>
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding>
            <ssd:ParameterValues>
              <ssv:ParameterSet version="1.0" name="p">
                <ssv:Parameters>
                  <ssv:Parameter name="k"><ssv:Real value="0.5"/></ssv:Parameter>
                  <ssv:Parameter name="mode"><ssv:Integer value="0"/></ssv:Parameter>
                </ssv:Parameters>
              </ssv:ParameterSet>
            </ssd:ParameterValues>
          </ssd:ParameterBinding>
        </ssd:ParameterBindings>
        <ssd:Annotations><ssc:Annotation type="org.openmodelica"><oms:Thing/></ssc:Annotation></ssd:Annotations>
      </ssd:Component>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="a" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="2">
    <ssd:Annotations>
      <ssd:Annotation type="com.opensimulationplatform">
        <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.01"/></osp:Algorithm>
      </ssd:Annotation>
    </ssd:Annotations>
  </ssd:DefaultExperiment>
</ssd:SystemStructureDescription>
"#;

    #[test]
    fn reads_an_ssd_written_by_another_tool() {
        let ssd = Ssd::from_xml(OTHER).unwrap();
        assert_eq!(ssd.version, "1.0");
        let c = &ssd.system.elements.components[0];
        assert_eq!(c.source, "resources/gain.fmu");
        let conns = &c.connectors.as_ref().unwrap().connectors;
        assert_eq!(conns[1].real.as_ref().unwrap().unit.as_deref(), Some("N.m"));
        let set = &c.parameter_bindings.as_ref().unwrap().bindings[0]
            .values
            .as_ref()
            .unwrap()
            .set;
        assert_eq!(
            value_of(&set.parameters.parameters[0]).unwrap(),
            Value::Float(0.5)
        );
        assert_eq!(
            value_of(&set.parameters.parameters[1]).unwrap(),
            Value::Int(0)
        );
        assert_eq!(ssd.step_size(), Some(0.01));
        assert_eq!(
            ssd.system.connections.as_ref().unwrap().connections[0].end_connector,
            "u"
        );
    }

    #[test]
    fn write_read_round_trip() {
        let ssd = Ssd::from_xml(OTHER).unwrap();
        let xml = ssd.to_xml().unwrap();
        assert!(xml.contains("<ssd:SystemStructureDescription"), "{xml}");
        assert!(xml.contains("baseStepSize=\"0.01\""), "{xml}");
        let mut again = Ssd::from_xml(&xml).unwrap();
        again.xmlns_ssd = ssd.xmlns_ssd.clone();
        assert_eq!(ssd.system, again.system);
        assert_eq!(ssd.default_experiment, again.default_experiment);
    }

    #[test]
    fn garbage_is_a_clear_error() {
        assert!(Ssd::from_xml("<nope/>")
            .unwrap_err()
            .to_string()
            .contains("malformed"));
        let bomb = "<!DOCTYPE x [<!ENTITY a \"aaaa\">]><ssd:SystemStructureDescription/>";
        assert!(Ssd::from_xml(bomb)
            .unwrap_err()
            .to_string()
            .contains("entity"));
    }
}
