//! An SSD of any tool read back as a scenario (the same neutral model the
//! TOML reader produces).

use std::path::Path;

use crate::error::{error, fail, Context, Result};

use super::format::*;
use crate::scenario::model::{ConnectionSpec, ConnectionTable, InstanceSpec, Scenario, Value};

pub(super) fn value_of(p: &Parameter) -> Result<Value> {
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
    ov: &crate::scenario::model::Overrides,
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
            // An external `.ssv` file (relative to the SSD), else the values
            // inline; the first parameter set applies, as in libcosim.
            let external;
            let set = match (&b.source, &b.values) {
                (Some(src), _) => {
                    let path = dir.join(src);
                    let what = format!("{origin}: component {}: parameter set {src}", c.name);
                    let xml = std::fs::read_to_string(&path)
                        .with_context(|| format!("{what}: cannot read {}", path.display()))?;
                    external = ParameterSet::from_xml(&xml, &what)?;
                    &external
                }
                (None, Some(v)) => &v.set,
                (None, None) => continue,
            };
            for p in &set.parameters.parameters {
                parameters.entry(p.name.clone()).or_insert(
                    value_of(p).with_context(|| format!("{origin}: component {}", c.name))?,
                );
            }
            break;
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
            inputs: None,
            step_multiple: own.and_then(|i| i.step_multiple),
        });
    }
    let connections = ssd
        .system
        .connections
        .iter()
        .flat_map(|c| &c.connections)
        .map(|c| {
            let (from, to) = (
                format!("{}.{}", c.start_element, c.start_connector),
                format!("{}.{}", c.end_element, c.end_connector),
            );
            let lt = c.linear_transformation.as_ref();
            // SSP 1.0's connector types do not tell Float32 from Float64
            // or Int8 from Int32: a connection between them is one SSP
            // allows, converted when it keeps every value.
            ConnectionSpec::Table(ConnectionTable {
                from,
                to,
                gain: lt.and_then(|l| l.factor),
                offset: lt.and_then(|l| l.offset),
                convert_units: c.unit_conversion.is_some(),
                convert_type: true,
            })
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
    let file = crate::scenario::model::ScenarioFile {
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
            .map(|m| crate::scenario::model::MetricsSpec {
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
        // The export refuses scenarios that set them.
        loops: None,
        algorithm: run.and_then(|r| r.algorithm.clone()),
        input_extrapolation: run.and_then(|r| r.input_extrapolation.clone()),
        // The export refuses scenarios that set it.
        step_control: None,
    };
    Scenario::from_file(file, origin, Some(dir), ov)
}
