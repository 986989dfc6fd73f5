//! The SSD file as typed elements (serde + quick-xml): what both the
//! writer and the reader of this folder exchange, and nothing that knows
//! a scenario.

use serde::{Deserialize, Serialize};

use crate::error::{error, fail, Result};

pub const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
pub const NS_SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
pub const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
pub const NS_OSP: &str = "https://opensimulationplatform.com/SSP/OSPAnnotations";
/// The namespace of this master's own annotation (record interval and the
/// report's metrics, which SSP has no element for).
pub const NS_HARNESS: &str = "https://example.invalid/wmr-fmu/harness";
/// The `type` of that annotation.
pub const HARNESS_ANNOTATION: &str = "org.wmr-fmu.harness";

/// `ssc:Real` / `ssc:Integer` / … inside a connector (type and unit).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct TypeElement {
    #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Connector {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@kind")]
    pub kind: String,
    #[serde(
        rename = "ssc:Real",
        alias = "Real",
        skip_serializing_if = "Option::is_none"
    )]
    pub real: Option<TypeElement>,
    #[serde(
        rename = "ssc:Integer",
        alias = "Integer",
        skip_serializing_if = "Option::is_none"
    )]
    pub integer: Option<TypeElement>,
    #[serde(
        rename = "ssc:Boolean",
        alias = "Boolean",
        skip_serializing_if = "Option::is_none"
    )]
    pub boolean: Option<TypeElement>,
    #[serde(
        rename = "ssc:String",
        alias = "String",
        skip_serializing_if = "Option::is_none"
    )]
    pub string: Option<TypeElement>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Connectors {
    #[serde(rename = "ssd:Connector", alias = "Connector")]
    pub connectors: Vec<Connector>,
}

/// `value` of a typed parameter.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ValueAttr {
    #[serde(rename = "@value")]
    pub value: String,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Parameter {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(
        rename = "ssv:Real",
        alias = "Real",
        skip_serializing_if = "Option::is_none"
    )]
    pub real: Option<ValueAttr>,
    #[serde(
        rename = "ssv:Integer",
        alias = "Integer",
        skip_serializing_if = "Option::is_none"
    )]
    pub integer: Option<ValueAttr>,
    #[serde(
        rename = "ssv:Boolean",
        alias = "Boolean",
        skip_serializing_if = "Option::is_none"
    )]
    pub boolean: Option<ValueAttr>,
    #[serde(
        rename = "ssv:String",
        alias = "String",
        skip_serializing_if = "Option::is_none"
    )]
    pub string: Option<ValueAttr>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Parameters {
    #[serde(rename = "ssv:Parameter", alias = "Parameter")]
    pub parameters: Vec<Parameter>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ParameterSet {
    #[serde(rename = "@version")]
    pub version: String,
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "ssv:Parameters", alias = "Parameters")]
    pub parameters: Parameters,
}

impl ParameterSet {
    /// An `.ssv` file (SSP 1.0 §6): a `ssv:ParameterSet`.
    pub fn from_xml(xml: &str, what: &str) -> Result<ParameterSet> {
        check_root(xml, what, "ParameterSet", "ssv")?;
        quick_xml::de::from_str(xml).map_err(|e| error!(Scenario, "malformed {what}: {e}"))
    }
}

/// Refuse entity declarations (no expansion bombs) and a document whose
/// root is not `prefix:root` (the deserializer matches local names only).
fn check_root(xml: &str, what: &str, root: &str, prefix: &str) -> Result<()> {
    if xml.contains("<!ENTITY") {
        fail!(
            Scenario,
            "DTD entity declarations are not allowed in {what}"
        );
    }
    let mut reader = quick_xml::Reader::from_str(xml);
    let found = loop {
        match reader.read_event() {
            Ok(quick_xml::events::Event::Start(e) | quick_xml::events::Event::Empty(e)) => {
                break e.local_name().into_inner().to_string()
            }
            Ok(quick_xml::events::Event::Eof) => fail!(Scenario, "malformed {what}: no element"),
            Ok(_) => {}
            Err(e) => fail!(Scenario, "malformed {what}: {e}"),
        }
    };
    if found != root {
        fail!(
            Scenario,
            "malformed {what}: the root element is {found:?}, not {prefix}:{root}"
        );
    }
    Ok(())
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ParameterValues {
    #[serde(rename = "ssv:ParameterSet", alias = "ParameterSet")]
    pub set: ParameterSet,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ParameterBinding {
    /// External `.ssv` file (read, never written).
    #[serde(rename = "@source", skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    #[serde(
        rename = "ssd:ParameterValues",
        alias = "ParameterValues",
        skip_serializing_if = "Option::is_none"
    )]
    pub values: Option<ParameterValues>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ParameterBindings {
    #[serde(rename = "ssd:ParameterBinding", alias = "ParameterBinding")]
    pub bindings: Vec<ParameterBinding>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Component {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@type", skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
    #[serde(rename = "@source")]
    pub source: String,
    #[serde(
        rename = "ssd:Connectors",
        alias = "Connectors",
        skip_serializing_if = "Option::is_none"
    )]
    pub connectors: Option<Connectors>,
    #[serde(
        rename = "ssd:ParameterBindings",
        alias = "ParameterBindings",
        skip_serializing_if = "Option::is_none"
    )]
    pub parameter_bindings: Option<ParameterBindings>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Elements {
    #[serde(rename = "ssd:Component", alias = "Component")]
    pub components: Vec<Component>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Connection {
    #[serde(rename = "@startElement")]
    pub start_element: String,
    #[serde(rename = "@startConnector")]
    pub start_connector: String,
    #[serde(rename = "@endElement")]
    pub end_element: String,
    #[serde(rename = "@endConnector")]
    pub end_connector: String,
    /// SSP 1.0 §5.3.5: input = factor · output + offset.
    #[serde(
        rename = "ssc:LinearTransformation",
        alias = "LinearTransformation",
        skip_serializing_if = "Option::is_none"
    )]
    pub linear_transformation: Option<LinearTransformation>,
    /// SSP 1.0 §5.3.5: convert through the named unit's definition.
    #[serde(
        rename = "ssc:UnitConversion",
        alias = "UnitConversion",
        skip_serializing_if = "Option::is_none"
    )]
    pub unit_conversion: Option<UnitConversion>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct LinearTransformation {
    #[serde(rename = "@factor", skip_serializing_if = "Option::is_none")]
    pub factor: Option<f64>,
    #[serde(rename = "@offset", skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct UnitConversion {
    #[serde(rename = "@unit")]
    pub unit: String,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Connections {
    #[serde(rename = "ssd:Connection", alias = "Connection")]
    pub connections: Vec<Connection>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct System {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "@description", skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    #[serde(rename = "ssd:Elements", alias = "Elements")]
    pub elements: Elements,
    #[serde(
        rename = "ssd:Connections",
        alias = "Connections",
        skip_serializing_if = "Option::is_none"
    )]
    pub connections: Option<Connections>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct FixedStep {
    #[serde(rename = "@baseStepSize")]
    pub base_step_size: f64,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct OspAlgorithm {
    #[serde(
        rename = "osp:FixedStepAlgorithm",
        alias = "FixedStepAlgorithm",
        skip_serializing_if = "Option::is_none"
    )]
    pub fixed_step: Option<FixedStep>,
}

/// `harness:Run`: the master's own settings that SSP 1.0 has no element
/// for (how the run is recorded, the Model Exchange integrator, each
/// instance's interface and feedthrough assertion), so that an exported
/// scenario runs as the TOML one did.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct HarnessRun {
    #[serde(rename = "@recordInterval", skip_serializing_if = "Option::is_none")]
    pub record_interval: Option<f64>,
    /// Recorded columns, space-separated `instance.variable` (all when absent).
    #[serde(rename = "@record", skip_serializing_if = "Option::is_none")]
    pub record: Option<String>,
    #[serde(rename = "@solver", skip_serializing_if = "Option::is_none")]
    pub solver: Option<String>,
    #[serde(rename = "@rtol", skip_serializing_if = "Option::is_none")]
    pub rtol: Option<f64>,
    #[serde(rename = "@atol", skip_serializing_if = "Option::is_none")]
    pub atol: Option<f64>,
    #[serde(rename = "@maxStep", skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    /// `jacobi` (absent: Gauss–Seidel).
    #[serde(rename = "@algorithm", skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<String>,
    /// `linear` (absent: inputs held).
    #[serde(
        rename = "@inputExtrapolation",
        skip_serializing_if = "Option::is_none"
    )]
    pub input_extrapolation: Option<String>,
    #[serde(
        rename = "harness:Instance",
        alias = "Instance",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub instances: Vec<HarnessInstance>,
}

/// `harness:Instance`: one component's settings beyond SSP's.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct HarnessInstance {
    #[serde(rename = "@name")]
    pub name: String,
    /// `cs` or `me`.
    #[serde(rename = "@interface", skip_serializing_if = "Option::is_none")]
    pub interface: Option<String>,
    #[serde(rename = "@directFeedthrough", skip_serializing_if = "Option::is_none")]
    pub direct_feedthrough: Option<bool>,
    /// Multi-rate: base steps per step of this instance.
    #[serde(rename = "@stepMultiple", skip_serializing_if = "Option::is_none")]
    pub step_multiple: Option<u64>,
}

/// `harness:Metrics`: the report's metric columns (space-separated lists).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct HarnessMetrics {
    #[serde(rename = "@error")]
    pub error: String,
    #[serde(rename = "@torques")]
    pub torques: String,
    #[serde(rename = "@finals")]
    pub finals: String,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Annotation {
    #[serde(rename = "@type")]
    pub kind: String,
    #[serde(
        rename = "osp:Algorithm",
        alias = "Algorithm",
        skip_serializing_if = "Option::is_none"
    )]
    pub algorithm: Option<OspAlgorithm>,
    #[serde(
        rename = "harness:Run",
        alias = "Run",
        skip_serializing_if = "Option::is_none"
    )]
    pub harness_run: Option<HarnessRun>,
    #[serde(
        rename = "harness:Metrics",
        alias = "Metrics",
        skip_serializing_if = "Option::is_none"
    )]
    pub harness_metrics: Option<HarnessMetrics>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Annotations {
    #[serde(rename = "ssd:Annotation", alias = "Annotation")]
    pub annotations: Vec<Annotation>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct DefaultExperiment {
    #[serde(rename = "@startTime", skip_serializing_if = "Option::is_none")]
    pub start_time: Option<f64>,
    #[serde(rename = "@stopTime", skip_serializing_if = "Option::is_none")]
    pub stop_time: Option<f64>,
    #[serde(
        rename = "ssd:Annotations",
        alias = "Annotations",
        skip_serializing_if = "Option::is_none"
    )]
    pub annotations: Option<Annotations>,
}

/// `ssc:BaseUnit`: the same attributes as FMI's `<BaseUnit>`, so the
/// model-description type serves.
pub use model_description::BaseUnit;

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Unit {
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "ssc:BaseUnit", alias = "BaseUnit")]
    pub base_unit: BaseUnit,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Units {
    #[serde(rename = "ssc:Unit", alias = "Unit")]
    pub units: Vec<Unit>,
}

/// `SystemStructure.ssd`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename = "ssd:SystemStructureDescription", default)]
pub struct Ssd {
    #[serde(rename = "@xmlns:ssd", skip_serializing_if = "String::is_empty")]
    pub xmlns_ssd: String,
    #[serde(rename = "@xmlns:ssc", skip_serializing_if = "String::is_empty")]
    pub xmlns_ssc: String,
    #[serde(rename = "@xmlns:ssv", skip_serializing_if = "String::is_empty")]
    pub xmlns_ssv: String,
    #[serde(rename = "@xmlns:osp", skip_serializing_if = "String::is_empty")]
    pub xmlns_osp: String,
    #[serde(rename = "@xmlns:harness", skip_serializing_if = "String::is_empty")]
    pub xmlns_harness: String,
    #[serde(rename = "@version")]
    pub version: String,
    #[serde(rename = "@name")]
    pub name: String,
    #[serde(rename = "ssd:System", alias = "System")]
    pub system: System,
    #[serde(
        rename = "ssd:Units",
        alias = "Units",
        skip_serializing_if = "Option::is_none"
    )]
    pub units: Option<Units>,
    #[serde(
        rename = "ssd:DefaultExperiment",
        alias = "DefaultExperiment",
        skip_serializing_if = "Option::is_none"
    )]
    pub default_experiment: Option<DefaultExperiment>,
}

impl Ssd {
    pub fn from_xml(xml: &str) -> Result<Ssd> {
        check_root(
            xml,
            "SystemStructure.ssd",
            "SystemStructureDescription",
            "ssd",
        )?;
        quick_xml::de::from_str(xml)
            .map_err(|e| error!(Scenario, "malformed SystemStructure.ssd: {e}"))
    }

    pub fn to_xml(&self) -> Result<String> {
        let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
        let mut ser = quick_xml::se::Serializer::new(&mut out);
        ser.indent(' ', 2);
        self.serialize(ser)?;
        out.push('\n');
        Ok(out)
    }

    /// The annotations of the DefaultExperiment (none when it has none).
    fn annotations(&self) -> impl Iterator<Item = &Annotation> {
        self.default_experiment
            .iter()
            .filter_map(|d| d.annotations.as_ref())
            .flat_map(|a| &a.annotations)
    }

    /// This master's own annotation, if the SSD has one.
    pub fn harness_annotation(&self) -> Option<&Annotation> {
        self.annotations().find(|a| a.kind == HARNESS_ANNOTATION)
    }

    /// The fixed step of the OSP annotation, if any.
    pub fn step_size(&self) -> Option<f64> {
        self.annotations()
            .filter(|a| a.kind == "com.opensimulationplatform")
            .find_map(|a| {
                a.algorithm
                    .as_ref()?
                    .fixed_step
                    .as_ref()
                    .map(|f| f.base_step_size)
            })
    }
}
