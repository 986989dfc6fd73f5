//! The TOML reader: a scenario file's text into the neutral
//! [`ScenarioFile`], checked and resolved by [`Scenario::from_file`] as the
//! SSP reader's is.

use std::path::Path;

use super::model::{sha256_hex, Overrides, Scenario, ScenarioFile};
use crate::error::{error, Result};

impl Scenario {
    /// Parse TOML text; `base` is the folder relative FMU paths start from.
    pub fn parse(
        text: &str,
        origin: &str,
        base: Option<&Path>,
        ov: &Overrides,
    ) -> Result<Scenario> {
        let file: ScenarioFile = toml::from_str(text)
            .map_err(|e| error!(Scenario, "{origin}: {}", e.to_string().trim_end()))?;
        let mut s = Self::from_file(file, origin, base, ov)?;
        s.digest = sha256_hex(text.as_bytes());
        Ok(s)
    }
}
