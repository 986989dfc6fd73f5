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
