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
//! zig links the extension module ([`linker`]), as cargo-zigbuild links the
//! FMUs; maturin's own audit then refuses the manylinux2014 tag if a symbol
//! is newer.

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
        .arg(&wheels)
        // rustc's arguments for the extension crate alone.
        .arg("--")
        .arg("-C")
        .arg(format!("linker={}", linker()?.display())))?;
    std::fs::read_dir(&wheels)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "whl"))
        .context("maturin wrote no wheel")
}

/// A C compiler driver that links for x86-64 Linux with glibc 2.17 symbol
/// versions: zig's, through the pinned cargo-zigbuild of the FMU build
/// (which passes rustc's linker arguments on as zig understands them), as
/// a script in its venv.
fn linker() -> Result<PathBuf> {
    let venv = crate::zig::venv()?;
    let script = venv.join("link-glibc-2.17.sh");
    let text = format!(
        "#!/bin/sh\n\
         # Written by `cargo xtask` (xtask/src/wheel.rs): the wheel's linker.\n\
         export CARGO_ZIGBUILD_ZIG_COMMAND='{python}'\n\
         export CARGO_ZIGBUILD_ZIG_COMMAND_ARGS='-m ziglang'\n\
         exec '{zigbuild}' zig cc -- -g -fno-sanitize=all -target x86_64-linux-gnu.2.17 \"$@\"\n",
        python = bin(&venv, "python").display(),
        zigbuild = bin(&venv, "cargo-zigbuild").display(),
    );
    if std::fs::read_to_string(&script).ok().as_deref() != Some(text.as_str()) {
        std::fs::write(&script, text)?;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&script, std::fs::Permissions::from_mode(0o755))?;
    }
    Ok(script)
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
