//! The Python virtual environment of the test suite, created on demand.

use anyhow::Result;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::{root, run};

/// The path of an executable inside the venv.
pub fn bin(venv: &Path, name: &str) -> PathBuf {
    if cfg!(windows) {
        venv.join("Scripts").join(format!("{name}.exe"))
    } else {
        venv.join("bin").join(name)
    }
}

/// `.venv` at the workspace root with `tests/requirements.txt` installed.
/// Re-installs only when the requirements file changed.
pub fn venv() -> Result<PathBuf> {
    let venv = root().join(".venv");
    let python = bin(&venv, "python");
    if !python.exists() {
        let host = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        run(Command::new(host).args(["-m", "venv"]).arg(&venv))?;
    }
    let req = root().join("tests/requirements.txt");
    let wanted = std::fs::read_to_string(&req)?;
    let stamp = venv.join(".requirements-installed");
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(wanted.as_str()) {
        run(Command::new(&python).args(["-m", "pip", "install", "-q", "--upgrade", "pip"]))?;
        run(Command::new(&python)
            .args(["-m", "pip", "install", "-q", "-r"])
            .arg(&req))?;
        std::fs::write(&stamp, wanted)?;
    }
    Ok(venv)
}
