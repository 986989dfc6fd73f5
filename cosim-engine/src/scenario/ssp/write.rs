//! A scenario as an SSD, and as an `.ssp` archive with its FMUs.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use crate::error::{Context, Result};
use model_description::{BaseType, Causality, ModelDescription};

use super::format::*;
use crate::scenario::model::{Algorithm, Endpoint, Extrapolation, Scenario, Value};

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
    let var = md.variable(name);
    let ty = var.and_then(|x| x.base_type());
    // An Enumeration item given by name is written as its value, which is
    // what SSP's Integer parameters of other tools read.
    let item = var
        .zip(match v {
            Value::Text(s) => Some(s),
            _ => None,
        })
        .and_then(|(x, s)| md.enumeration_items(x).iter().find(|i| i.name == *s));
    let text = ValueAttr {
        value: match (v, item) {
            (_, Some(i)) => i.value.to_string(),
            (Value::Bool(b), _) => b.to_string(),
            (Value::Int(i), _) => i.to_string(),
            (Value::Float(x), _) => x.to_string(),
            (Value::Text(s), _) => s.clone(),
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
                    .map(|(a, b)| {
                        // An explicit connection's transformation (auto
                        // connections have none).
                        let tf = s
                            .connections
                            .iter()
                            .zip(&s.transforms)
                            .find(|((x, y), _)| x == a && y == b)
                            .map(|(_, t)| *t)
                            .unwrap_or_default();
                        let unit = mds
                            .get(
                                s.instances
                                    .iter()
                                    .position(|i| i.name == b.instance)
                                    .unwrap_or(usize::MAX),
                            )
                            .and_then(|md| md.variable(&b.variable))
                            .and_then(|v| v.unit())
                            .map(str::to_string);
                        Connection {
                            start_element: a.instance.clone(),
                            start_connector: a.variable.clone(),
                            end_element: b.instance.clone(),
                            end_connector: b.variable.clone(),
                            linear_transformation: (tf.gain.is_some() || tf.offset.is_some())
                                .then_some(LinearTransformation {
                                    factor: tf.gain,
                                    offset: tf.offset,
                                }),
                            unit_conversion: tf.convert_units.then(|| UnitConversion {
                                unit: unit.unwrap_or_default(),
                            }),
                        }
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
                            algorithm: (s.algorithm != Algorithm::GaussSeidel)
                                .then(|| s.algorithm.name().to_string()),
                            input_extrapolation: (s.input_extrapolation != Extrapolation::Hold)
                                .then(|| s.input_extrapolation.name().to_string()),
                            instances: s
                                .instances
                                .iter()
                                .filter(|i| {
                                    i.interface.is_some()
                                        || i.direct_feedthrough.is_some()
                                        || i.step_multiple.is_some()
                                })
                                .map(|i| HarnessInstance {
                                    name: i.name.clone(),
                                    interface: i.interface.clone(),
                                    direct_feedthrough: i.direct_feedthrough,
                                    step_multiple: i.step_multiple,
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
    // SSP gives a connection one transformation: a gain or offset with a
    // unit conversion cannot be written as one.
    for ((a, b), t) in s.connections.iter().zip(&s.transforms) {
        if t.convert_units && (t.gain.is_some() || t.offset.is_some()) {
            crate::error::fail!(
                Scenario,
                "connection {a} -> {b}: SSP gives a connection either a LinearTransformation \
                 or a UnitConversion, and this one has both; export it with one"
            );
        }
    }
    // SSP has no place for a signal table that this writer fills; leaving
    // the inputs out would export another experiment without a word.
    if let Some(i) = s.instances.iter().find(|i| i.inputs.is_some()) {
        crate::error::fail!(
            Scenario,
            "instance {} has input signals (inputs = {:?}): the SSP export does not carry them \
             yet; export the scenario without them",
            i.name,
            i.inputs.as_deref().unwrap_or("")
        );
    }
    // Nor for the loop solver's settings: the import would solve with the
    // defaults, another experiment.
    if s.loops != crate::loops::LoopSettings::default() {
        crate::error::fail!(
            Scenario,
            "the scenario sets [loops] (how algebraic loops are solved): the SSP export does not \
             carry it yet; export it with the default settings"
        );
    }
    if s.step_control.is_some() {
        crate::error::fail!(
            Scenario,
            "the scenario sets step_control: the SSP export does not carry it yet; export it \
             with fixed steps"
        );
    }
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
