//! The Python package (`python/`, `wmr_fmu`) as the wheel users install:
//! abi3 for CPython ≥ 3.9, the paper's FMUs inside, and its native module
//! linked against glibc 2.17's symbol versions like the FMUs (the
//! manylinux2014 baseline), written to `target/wheels/`. The test suite
//! installs it into a fresh venv (`tests/test_python_package.py`, which also
//! builds one the way `pip install ./python` does) and the bench times it
//! (installed into `target/wheel-venv` beside numpy and FMPy).
//!
//! Only the final link needs the old glibc: the Rust code compiles as in
//! every other build (so maturin's cargo finds the dependencies built) and
//! zig links the extension module (`xtask/link-gcc.sh`, as it links the FMUs);
//! maturin's own audit then refuses the manylinux2014 tag if a symbol is
//! newer.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::fmu::Packaged;
use crate::python::bin;
use crate::{root, run};

/// Build the wheel with `fmus` inside, with the test venv's maturin; its
/// path.
pub fn build(test_venv: &Path, fmus: &[Packaged]) -> Result<PathBuf> {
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
    // xtask/link-gcc.sh links the module with zig once its venv is there.
    crate::zig::venv()?;
    let mut maturin = Command::new(bin(test_venv, "maturin"));
    // Our crates compiled as every other build compiles them (crate::lint).
    if let Some(driver) = crate::lint::driver() {
        crate::lint::apply(&mut maturin, &driver);
    }
    run(maturin
        .args([
            "build",
            "--release",
            "-q",
            "--compatibility",
            "manylinux2014",
        ])
        .arg("-m")
        .arg(root().join("python/Cargo.toml"))
        .arg("-o")
        .arg(&wheels))?;
    std::fs::read_dir(&wheels)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "whl"))
        .context("maturin wrote no wheel")
}

/// The wheel installed into the bench's venv beside numpy and FMPy; the
/// venv's path.
pub fn venv(test_venv: &Path, fmus: &[Packaged]) -> Result<PathBuf> {
    let wheel = build(test_venv, fmus)?;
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
