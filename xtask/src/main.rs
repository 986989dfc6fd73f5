//! `cargo xtask <task>` (alias in `.cargo/config.toml`):
//!
//! - `fmu`:  build the release cdylibs and write `target/fmu/<id>.fmu`
//! - `test`: everything CI runs — fmt, clippy, Rust tests, packaging,
//!   the Python suite in a venv it creates itself
//! - `demo`: the main job (the paper's examples)

mod fmu;
mod python;

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("fmu") => fmu::package_all().map(|_| ()),
        Some("test") => test(),
        Some("demo") => demo(),
        _ => {
            eprintln!("usage: cargo xtask <fmu|test|demo>");
            std::process::exit(2);
        }
    }
}

/// The workspace root (the parent of this crate's folder).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .into()
}

/// Run a command in the workspace root; fail naming it if it fails.
pub fn run(cmd: &mut Command) -> Result<()> {
    cmd.current_dir(root());
    eprintln!("xtask: running {cmd:?}");
    let status = cmd
        .status()
        .with_context(|| format!("cannot start {cmd:?}"))?;
    if !status.success() {
        bail!("{cmd:?} failed with {status}");
    }
    Ok(())
}

pub fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

fn test() -> Result<()> {
    run(cargo().args(["fmt", "--all", "--", "--check"]))?;
    run(cargo().args([
        "clippy",
        "--workspace",
        "--all-targets",
        "--",
        "-D",
        "warnings",
    ]))?;
    run(cargo().args(["test", "--workspace"]))?;
    let fmus = fmu::package_all()?;
    let venv = python::venv()?;
    let mut pytest = Command::new(python::bin(&venv, "python"));
    pytest.args(["-m", "pytest", "-q", "tests"]);
    for f in &fmus {
        pytest.env(format!("WMR_FMU_{}", f.identifier.to_uppercase()), &f.path);
    }
    run(&mut pytest)
}

fn demo() -> Result<()> {
    let fmus = fmu::package_all()?;
    let venv = python::venv()?;
    let out = root().join("results");
    std::fs::create_dir_all(&out)?;
    let mut cmd = Command::new(python::bin(&venv, "python"));
    cmd.arg(root().join("tests/plant_demo.py")).arg(&out);
    for f in &fmus {
        cmd.env(format!("WMR_FMU_{}", f.identifier.to_uppercase()), &f.path);
    }
    run(&mut cmd)
}
