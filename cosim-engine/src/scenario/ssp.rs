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

use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{error, fail, Context, Result};
use model_description::{BaseType, Causality, ModelDescription};
use serde::{Deserialize, Serialize};

use super::model::{Endpoint, InstanceSpec, Scenario, Value};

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
        if xml.contains("<!ENTITY") {
            fail!(
                Scenario,
                "DTD entity declarations are not allowed in an SSD"
            );
        }
        // The deserializer matches local names; check the root element here.
        let mut reader = quick_xml::Reader::from_str(xml);
        let root = loop {
            match reader.read_event() {
                Ok(quick_xml::events::Event::Start(e) | quick_xml::events::Event::Empty(e)) => {
                    break e.local_name().into_inner().to_string()
                }
                Ok(quick_xml::events::Event::Eof) => {
                    fail!(Scenario, "malformed SystemStructure.ssd: no element")
                }
                Ok(_) => {}
                Err(e) => fail!(Scenario, "malformed SystemStructure.ssd: {e}"),
            }
        };
        if root != "SystemStructureDescription" {
            fail!(Scenario, "malformed SystemStructure.ssd: the root element is {root:?}, not ssd:SystemStructureDescription");
        }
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

/// The SSD unit definition of an FMU unit, from the FMU's UnitDefinitions.
fn unit_definition(md: &ModelDescription, name: &str) -> Option<Unit> {
    let u = md
        .unit_definitions
        .as_ref()?
        .units
        .iter()
        .find(|u| u.name == name)?;
    Some(Unit {
        name: name.into(),
        base_unit: u.base_unit.clone()?,
    })
}

fn connector(v: &model_description::ScalarVariable) -> Option<Connector> {
    let kind = match v.causality() {
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Parameter => "parameter",
        _ => return None,
    };
    let t = TypeElement {
        unit: v.unit().map(str::to_string),
    };
    let mut c = Connector {
        name: v.name.clone(),
        kind: kind.into(),
        ..Default::default()
    };
    match v.base_type()? {
        BaseType::Real => c.real = Some(t),
        BaseType::Integer | BaseType::Enumeration => c.integer = Some(TypeElement::default()),
        BaseType::Boolean => c.boolean = Some(TypeElement::default()),
        BaseType::String => c.string = Some(TypeElement::default()),
    }
    Some(c)
}

fn parameter(name: &str, v: &Value, md: &ModelDescription) -> Parameter {
    let ty = md.variable(name).and_then(|x| x.base_type());
    let text = ValueAttr {
        value: match v {
            Value::Bool(b) => b.to_string(),
            Value::Int(i) => i.to_string(),
            Value::Float(x) => x.to_string(),
            Value::Text(s) => s.clone(),
        },
    };
    let mut p = Parameter {
        name: name.into(),
        ..Default::default()
    };
    match (ty, v) {
        (Some(BaseType::Real), _) | (None, Value::Float(_)) => p.real = Some(text),
        (Some(BaseType::Integer | BaseType::Enumeration), _) | (None, Value::Int(_)) => {
            p.integer = Some(text)
        }
        (Some(BaseType::Boolean), _) | (None, Value::Bool(_)) => p.boolean = Some(text),
        _ => p.string = Some(text),
    }
    p
}

/// The SSD of a scenario whose connections (explicit and auto) are resolved.
pub fn ssd_of(
    s: &Scenario,
    mds: &[&ModelDescription],
    connections: &[(Endpoint, Endpoint)],
    sources: &[String],
) -> Ssd {
    let components: Vec<Component> = s
        .instances
        .iter()
        .zip(mds)
        .zip(sources)
        .map(|((i, md), src)| {
            let connectors: Vec<Connector> = md
                .variables()
                .iter()
                .filter(|v| matches!(v.causality(), Causality::Input | Causality::Output))
                .filter_map(connector)
                .collect();
            let params: Vec<Parameter> = i
                .parameters
                .iter()
                .map(|(n, v)| parameter(n, v, md))
                .collect();
            Component {
                name: i.name.clone(),
                kind: Some("application/x-fmu-sharedlibrary".into()),
                source: src.clone(),
                connectors: Some(Connectors { connectors }),
                parameter_bindings: (!params.is_empty()).then(|| ParameterBindings {
                    bindings: vec![ParameterBinding {
                        source: None,
                        values: Some(ParameterValues {
                            set: ParameterSet {
                                version: "1.0".into(),
                                name: format!("{}-parameters", i.name),
                                parameters: Parameters { parameters: params },
                            },
                        }),
                    }],
                }),
            }
        })
        .collect();
    // A connector's unit must be defined in ssd:Units; units the FMU does not
    // define are left off the connector.
    let mut units: Vec<Unit> = Vec::new();
    let mut components: Vec<Component> = components;
    for (c, md) in components.iter_mut().zip(mds) {
        for con in c
            .connectors
            .iter_mut()
            .flat_map(|c| c.connectors.iter_mut())
        {
            if let Some(t) = con.real.as_mut() {
                if let Some(u) = t.unit.clone() {
                    match unit_definition(md, &u) {
                        Some(def) if !units.iter().any(|x| x.name == u) => units.push(def),
                        Some(_) => {}
                        None => t.unit = None,
                    }
                }
            }
        }
    }
    Ssd {
        xmlns_ssd: NS_SSD.into(),
        xmlns_ssc: NS_SSC.into(),
        xmlns_ssv: NS_SSV.into(),
        xmlns_osp: NS_OSP.into(),
        xmlns_harness: NS_HARNESS.into(),
        version: "1.0".into(),
        name: s.name.clone(),
        system: System {
            name: s.name.clone(),
            description: s.description.clone(),
            elements: Elements { components },
            connections: Some(Connections {
                connections: connections
                    .iter()
                    .map(|(a, b)| Connection {
                        start_element: a.instance.clone(),
                        start_connector: a.variable.clone(),
                        end_element: b.instance.clone(),
                        end_connector: b.variable.clone(),
                    })
                    .collect(),
            }),
        },
        units: (!units.is_empty()).then_some(Units { units }),
        default_experiment: Some(DefaultExperiment {
            start_time: Some(s.start_time),
            stop_time: Some(s.stop_time),
            annotations: Some(Annotations {
                annotations: vec![
                    Annotation {
                        kind: "com.opensimulationplatform".into(),
                        algorithm: Some(OspAlgorithm {
                            fixed_step: Some(FixedStep {
                                base_step_size: s.step,
                            }),
                        }),
                        ..Default::default()
                    },
                    Annotation {
                        kind: HARNESS_ANNOTATION.into(),
                        harness_run: Some(HarnessRun {
                            record_interval: s.record_interval,
                            record: s.record.as_ref().map(|r| {
                                r.iter()
                                    .map(|e| e.to_string())
                                    .collect::<Vec<_>>()
                                    .join(" ")
                            }),
                            solver: s
                                .solver
                                .method_given
                                .then(|| s.solver.method.name().to_string()),
                            rtol: s.solver.rtol,
                            atol: s.solver.atol,
                            max_step: s.solver.max_step,
                            instances: s
                                .instances
                                .iter()
                                .filter(|i| i.interface.is_some() || i.direct_feedthrough.is_some())
                                .map(|i| HarnessInstance {
                                    name: i.name.clone(),
                                    interface: i.interface.clone(),
                                    direct_feedthrough: i.direct_feedthrough,
                                })
                                .collect(),
                        }),
                        harness_metrics: s.metrics.as_ref().map(|m| HarnessMetrics {
                            error: m.error.clone(),
                            torques: m.torques.join(" "),
                            finals: m.finals.join(" "),
                        }),
                        ..Default::default()
                    },
                ],
            }),
        }),
    }
}

/// Write `out` (a `.ssp` archive): the SSD and each distinct FMU file
/// under `resources/`.
pub fn write_archive(
    out: &Path,
    s: &Scenario,
    mds: &[&ModelDescription],
    connections: &[(Endpoint, Endpoint)],
) -> Result<()> {
    let mut names: Vec<String> = Vec::new();
    let mut files: Vec<(String, &PathBuf)> = Vec::new();
    for p in &s.fmu_paths {
        let file = p
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let existing = files.iter().find(|(_, q)| *q == p).map(|(n, _)| n.clone());
        let name = match existing {
            Some(n) => n,
            None => {
                let mut n = format!("resources/{file}");
                let mut k = 1;
                while files.iter().any(|(m, _)| *m == n) {
                    k += 1;
                    n = format!("resources/{k}-{file}");
                }
                files.push((n.clone(), p));
                n
            }
        };
        names.push(name);
    }
    let ssd = ssd_of(s, mds, connections, &names);
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let f =
        std::fs::File::create(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut zip = zip::ZipWriter::new(f);
    let opts = zip::write::SimpleFileOptions::default();
    zip.start_file("SystemStructure.ssd", opts)?;
    zip.write_all(ssd.to_xml()?.as_bytes())?;
    for (name, path) in files {
        zip.start_file(name, opts)?;
        zip.write_all(
            &std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?,
        )?;
    }
    zip.finish()?;
    Ok(())
}

fn value_of(p: &Parameter) -> Result<Value> {
    let bad = |t: &str, v: &str| error!(Scenario, "parameter {}: {v:?} is not a valid {t}", p.name);
    if let Some(v) = &p.real {
        return v
            .value
            .trim()
            .parse()
            .map(Value::Float)
            .map_err(|_| bad("Real", &v.value));
    }
    if let Some(v) = &p.integer {
        return v
            .value
            .trim()
            .parse()
            .map(Value::Int)
            .map_err(|_| bad("Integer", &v.value));
    }
    if let Some(v) = &p.boolean {
        return match v.value.trim() {
            "true" | "1" => Ok(Value::Bool(true)),
            "false" | "0" => Ok(Value::Bool(false)),
            other => Err(bad("Boolean", other)),
        };
    }
    if let Some(v) = &p.string {
        return Ok(Value::Text(v.value.clone()));
    }
    fail!(
        Scenario,
        "parameter {} has no value of a supported type",
        p.name
    )
}

/// The scenario an SSD describes. `dir` is where its `source`s are
/// relative to; `step`/`stop` fill what the SSD leaves out.
pub fn scenario_of(
    ssd: &Ssd,
    dir: &Path,
    origin: &str,
    ov: &super::model::Overrides,
) -> Result<Scenario> {
    // This master's own settings, when the SSD was written by it.
    let run = ssd
        .harness_annotation()
        .and_then(|a| a.harness_run.as_ref());
    if let Some(r) = run {
        for i in &r.instances {
            if !ssd
                .system
                .elements
                .components
                .iter()
                .any(|c| c.name == i.name)
            {
                fail!(
                    Scenario,
                    "{origin}: the harness annotation names instance {:?}, which is not a \
                     component of the system",
                    i.name
                );
            }
        }
    }
    let mut instances = Vec::new();
    for c in &ssd.system.elements.components {
        let mut parameters = std::collections::BTreeMap::new();
        for b in c.parameter_bindings.iter().flat_map(|p| &p.bindings) {
            if let Some(src) = &b.source {
                fail!(Scenario, "{origin}: component {}: external parameter file {src:?} is not supported; inline the values", c.name);
            }
            // The first parameter set applies, as in libcosim.
            if let Some(v) = &b.values {
                for p in &v.set.parameters.parameters {
                    parameters.entry(p.name.clone()).or_insert(
                        value_of(p).with_context(|| format!("{origin}: component {}", c.name))?,
                    );
                }
                break;
            }
        }
        let own = run
            .iter()
            .flat_map(|r| &r.instances)
            .find(|i| i.name == c.name);
        instances.push(InstanceSpec {
            name: c.name.clone(),
            fmu: c.source.trim_start_matches("./").to_string(),
            parameters,
            direct_feedthrough: own.and_then(|i| i.direct_feedthrough),
            interface: own.and_then(|i| i.interface.clone()),
        });
    }
    let connections = ssd
        .system
        .connections
        .iter()
        .flat_map(|c| &c.connections)
        .map(|c| {
            format!(
                "{}.{} -> {}.{}",
                c.start_element, c.start_connector, c.end_element, c.end_connector
            )
        })
        .collect::<Vec<_>>();
    let de = ssd.default_experiment.clone().unwrap_or_default();
    let stop = ov.stop_time.or(de.stop_time).ok_or_else(|| {
        error!(
            Scenario,
            "{origin}: no stopTime in ssd:DefaultExperiment; pass --stop"
        )
    })?;
    let step = ov.step.or(ssd.step_size()).ok_or_else(|| {
        error!(
            Scenario,
            "{origin}: no fixed step (osp:FixedStepAlgorithm baseStepSize) in the SSD; pass --step"
        )
    })?;
    let file = super::model::ScenarioFile {
        name: Some(ssd.name.clone()),
        description: ssd.system.description.clone(),
        start_time: Some(de.start_time.unwrap_or(0.0)),
        stop_time: Some(stop),
        step: Some(step),
        record_interval: run.and_then(|r| r.record_interval),
        auto_connect: false,
        instances,
        connections,
        record: run
            .and_then(|r| r.record.as_ref())
            .map(|r| r.split_whitespace().map(str::to_string).collect()),
        metrics: ssd
            .harness_annotation()
            .and_then(|a| a.harness_metrics.as_ref())
            .map(|m| super::model::MetricsSpec {
                error: m.error.clone(),
                torques: m.torques.split_whitespace().map(str::to_string).collect(),
                finals: m.finals.split_whitespace().map(str::to_string).collect(),
            }),
        // SSP 1.0 has no place for an ME integrator's settings: this
        // master's annotation carries them (else the defaults); the
        // command line's win either way.
        solver: run.and_then(|r| r.solver.clone()),
        rtol: run.and_then(|r| r.rtol),
        atol: run.and_then(|r| r.atol),
        max_step: run.and_then(|r| r.max_step),
    };
    Scenario::from_file(file, origin, Some(dir), ov)
}

#[cfg(test)]
mod tests {
    use super::*;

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
