//! Scenarios: which FMUs, their parameters, the connections, the
//! experiment, what to record. Two readers — TOML (`toml_file`) and SSP
//! ([`ssp`]) — produce the one neutral model (`model`: a
//! [`ScenarioFile`] resolved into a [`Scenario`]); no reader knows the
//! other, and [`Scenario::load`] picks one by the file's extension.

mod model;
pub mod ssp;
mod toml_file;

use std::path::Path;

pub use model::*;

use crate::error::{Context, Result};

impl Scenario {
    /// The instance name [`Scenario::of_fmu`] gives an FMU run alone: its
    /// file's stem, each character that is not alphanumeric or `_` made `_`.
    pub fn instance_name_of(path: &Path) -> String {
        path.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("fmu")
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    }

    /// One FMU run alone, as `fmpy simulate` runs it: an instance named for
    /// the file (its stem, dots made underscores), Co-Simulation where the
    /// FMU has it else Model Exchange (`interface` chooses), start, stop and
    /// step from `ov`, else its DefaultExperiment (stop else start + 1 s,
    /// FMPy's default), every output recorded. `ov.set` may name the
    /// variables without the instance, as FMPy's start values do; `inputs`,
    /// a signal table for its inputs (as FMPy's `input=`).
    pub fn of_fmu(
        path: &Path,
        interface: Option<&str>,
        inputs: Option<&Path>,
        ov: &Overrides,
    ) -> Result<Scenario> {
        let origin = path.display().to_string();
        let md = crate::fmu::archive::read_description(path)?;
        let name = Self::instance_name_of(path);
        let absolute = std::path::absolute(path).with_context(|| origin.clone())?;
        let mut text = format!("name = {}\n", toml::Value::String(name.clone()));
        let de = md.default_experiment.as_ref();
        let mut notes = Vec::new();
        if ov.stop_time.is_none() && de.and_then(|d| d.stop_time).is_none() {
            let start = ov
                .start_time
                .or(de.and_then(|d| d.start_time))
                .unwrap_or(0.0);
            text += &format!("stop_time = {:?}\n", start + 1.0);
            notes.push(
                "stop_time = start_time + 1 s: neither --stop nor the DefaultExperiment gives \
                 one (FMPy's default)"
                    .to_string(),
            );
        }
        text += &format!(
            "[[instance]]\nname = {}\nfmu = {}\n",
            toml::Value::String(name.clone()),
            toml::Value::String(absolute.display().to_string())
        );
        if let Some(i) = interface {
            text += &format!("interface = {}\n", toml::Value::String(i.to_string()));
        }
        if let Some(p) = inputs {
            let p = std::path::absolute(p).with_context(|| p.display().to_string())?;
            text += &format!(
                "inputs = {}\n",
                toml::Value::String(p.display().to_string())
            );
        }
        let mut ov = ov.clone();
        let prefix = format!("{name}.");
        for s in &mut ov.set {
            if !s.starts_with(&prefix) {
                *s = format!("{prefix}{s}");
            }
        }
        let mut s = Scenario::parse(&text, &origin, None, &ov)?;
        s.notes.extend(notes);
        Ok(s)
    }

    /// Read a scenario: TOML, or SSP (`.ssp` archive, `.ssd` file).
    pub fn load(path: &Path, ov: &Overrides) -> Result<Scenario> {
        let origin = path.display().to_string();
        match path.extension().and_then(|e| e.to_str()) {
            Some("ssp") => {
                let dir = tempfile::Builder::new().prefix("harness-ssp-").tempdir()?;
                crate::fmu::archive::extract(path, dir.path())?;
                let ssd_path = dir.path().join("SystemStructure.ssd");
                let xml = std::fs::read_to_string(&ssd_path)
                    .with_context(|| format!("{origin}: no SystemStructure.ssd in the archive"))?;
                let ssd = ssp::Ssd::from_xml(&xml).with_context(|| origin.clone())?;
                let mut s = ssp::scenario_of(&ssd, dir.path(), &origin, ov)?;
                s.extracted = Some(std::sync::Arc::new(dir));
                s.digest = sha256_hex(xml.as_bytes());
                Ok(s)
            }
            Some("ssd") => {
                let xml = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read {origin}"))?;
                let ssd = ssp::Ssd::from_xml(&xml).with_context(|| origin.clone())?;
                let dir = path.parent().unwrap_or(Path::new("."));
                let mut s = ssp::scenario_of(&ssd, dir, &origin, ov)?;
                s.digest = sha256_hex(xml.as_bytes());
                Ok(s)
            }
            _ => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read scenario {origin}"))?;
                Scenario::parse(&text, &origin, path.parent(), ov)
            }
        }
    }
}
