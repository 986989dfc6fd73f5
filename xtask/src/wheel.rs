//! The Python package (`python/`, `wmr_fmu`) built into a wheel by maturin
//! (from the test venv) with the packaged FMUs inside, and installed into
//! `target/wheel-venv` beside numpy and FMPy: the Python the bench times
//! `wmr_fmu` in. (The test suite builds its own wheel into a fresh venv:
//! `tests/test_python_package.py`.)

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::fmu::Packaged;
use crate::python::bin;
use crate::{root, run};

/// Build the wheel with `fmus` inside and install it into the bench's venv;
/// its path.
pub fn venv(test_venv: &Path, fmus: &[Packaged]) -> Result<PathBuf> {
    let inside = root().join("python/wmr_fmu/fmus");
    std::fs::create_dir_all(inside.join("fmi3"))?;
    for f in fmus {
        let to = inside
            .join(if f.fmi3 { "fmi3" } else { "" })
            .join(format!("{}.fmu", f.identifier));
        std::fs::copy(&f.path, &to).with_context(|| format!("copying {}", f.path.display()))?;
    }
    let wheels = root().join("target/wheels");
    let _ = std::fs::remove_dir_all(&wheels);
    run(Command::new(bin(test_venv, "maturin"))
        .args(["build", "--release", "-q", "-m"])
        .arg(root().join("python/Cargo.toml"))
        .arg("-o")
        .arg(&wheels))?;
    let wheel = std::fs::read_dir(&wheels)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "whl"))
        .context("maturin wrote no wheel")?;
    let venv = root().join("target/wheel-venv");
    if !bin(&venv, "python").exists() {
        run(Command::new(bin(test_venv, "python"))
            .args(["-m", "venv"])
            .arg(&venv))?;
    }
    let pins: Vec<String> = std::fs::read_to_string(root().join("tests/requirements.txt"))?
        .lines()
        .filter(|l| l.starts_with("numpy==") || l.starts_with("fmpy=="))
        .map(str::to_string)
        .collect();
    run(Command::new(bin(&venv, "python"))
        .args([
            "-m",
            "pip",
            "install",
            "-q",
            "--force-reinstall",
            "--no-deps",
        ])
        .arg(&wheel))?;
    run(Command::new(bin(&venv, "python"))
        .args(["-m", "pip", "install", "-q"])
        .args(&pins))?;
    Ok(venv)
}
