//! zig for the shipped libraries (the FMUs' binaries, the wheel's native
//! module): `xtask/link-gcc.sh`, the workspace's linker, runs cargo-zigbuild's
//! `zig cc` from this venv for them, and zig's C toolchain links
//! against the symbol versions of an old glibc (2.17), so the FMUs load on
//! old Linux distributions, using the Rust target already installed. Both
//! tools come from PyPI, pinned, in a venv of their own (`target/zigbuild`),
//! which is created the first time.

use anyhow::Result;
use std::path::PathBuf;
use std::process::Command;

use crate::python::bin;
use crate::{root, run};

/// Pinned: the portable build must not change under us.
const PACKAGES: &[&str] = &["cargo-zigbuild==0.24.0", "ziglang==0.17.0"];

/// The venv with cargo-zigbuild and zig (via the `ziglang` package).
pub fn venv() -> Result<PathBuf> {
    let venv = root().join("target/zigbuild");
    let python = bin(&venv, "python");
    let stamp = venv.join(".installed");
    let wanted = PACKAGES.join("\n");
    if !python.exists() {
        let host = std::env::var("PYTHON").unwrap_or_else(|_| "python3".into());
        run(Command::new(host).args(["-m", "venv"]).arg(&venv))?;
    }
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(wanted.as_str()) {
        run(Command::new(&python)
            .args(["-m", "pip", "install", "-q"])
            .args(PACKAGES))?;
        std::fs::write(&stamp, &wanted)?;
    }
    Ok(venv)
}
