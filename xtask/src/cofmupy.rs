//! The venv of CoFmuPy (`target/cofmupy`), the peer master the Python
//! loop and oscillator tests compare ours with: its own, because CoFmuPy
//! pins an older FMPy than the test suite's. `tests/requirements-cofmupy.txt`
//! lists what its master imports, pinned; the packages after its
//! `# no-deps:` line are installed without their dependencies (CoFmuPy's
//! own would pull a web front end and a dashboard the tests never load).

use anyhow::{Context, Result};
use std::path::PathBuf;
use std::process::Command;

use crate::python::bin;
use crate::{root, run};

/// The venv, made or brought up to date with the requirements file.
pub fn venv() -> Result<PathBuf> {
    let venv = root().join("target/cofmupy");
    let python = bin(&venv, "python");
    let req = root().join("tests/requirements-cofmupy.txt");
    let wanted = std::fs::read_to_string(&req).with_context(|| format!("{}", req.display()))?;
    let stamp = venv.join(".installed");
    if !python.exists() {
        let host = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        run(Command::new(host).args(["-m", "venv"]).arg(&venv))?;
    }
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(wanted.as_str()) {
        let (with_deps, without) = wanted
            .split_once("# no-deps:")
            .context("tests/requirements-cofmupy.txt has no `# no-deps:` line")?;
        let pins = |text: &str| -> Vec<String> {
            text.lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with('#'))
                .map(String::from)
                .collect()
        };
        run(Command::new(&python)
            .args(["-m", "pip", "install", "-q"])
            .args(pins(with_deps)))?;
        run(Command::new(&python)
            .args(["-m", "pip", "install", "-q", "--no-deps"])
            .args(pins(without)))?;
        std::fs::write(&stamp, &wanted)?;
    }
    Ok(python)
}
