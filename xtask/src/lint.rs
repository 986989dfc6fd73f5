//! clippy as the compiler of the workspace's own crates.
//!
//! `cargo clippy` is `cargo check` with clippy's driver for the workspace's
//! crates: it makes a check build of every dependency (some 300 CPU-s here,
//! a third of a fresh `cargo xtask test`) that no real build can use. The
//! driver is rustc with clippy's lints added, and cargo hands it only the
//! workspace's own crates when it is `RUSTC_WORKSPACE_WRAPPER`; so every
//! build of `cargo xtask` (the release build, the tests, the wheel) runs
//! under it: our crates are linted while they are compiled, the
//! dependencies are built once by plain rustc, and nothing is built only to
//! be linted. The lint levels reach the driver as cargo-clippy hands them
//! over, in `CLIPPY_ARGS` (the arguments joined by `__CLIPPY_HACKERY__`);
//! the test below checks that this toolchain's driver still reads them.

use std::path::{Path, PathBuf};
use std::process::Command;

/// What `cargo clippy -- -D warnings` asks for: every warning (rustc's and
/// clippy's) is an error.
const CLIPPY_ARGS: &str = "-D__CLIPPY_HACKERY__warnings__CLIPPY_HACKERY__";

/// clippy's driver of the toolchain that runs xtask (beside its cargo), if
/// the clippy component is installed.
pub fn driver() -> Option<PathBuf> {
    let cargo = PathBuf::from(std::env::var_os("CARGO")?);
    let driver = cargo.with_file_name(format!("clippy-driver{}", std::env::consts::EXE_SUFFIX));
    driver.is_file().then_some(driver)
}

/// `cmd` (a cargo build, or a process that runs one) compiles the
/// workspace's crates with `driver`, warnings denied.
pub fn apply<'a>(cmd: &'a mut Command, driver: &Path) -> &'a mut Command {
    cmd.env("RUSTC_WORKSPACE_WRAPPER", driver)
        .env("CLIPPY_ARGS", CLIPPY_ARGS)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The driver, given [`CLIPPY_ARGS`] as `cargo xtask test` gives it,
    /// refuses code with a clippy warning and compiles code without one.
    #[test]
    fn the_driver_denies_clippy_warnings() {
        let Some(driver) = driver() else {
            eprintln!("clippy is not installed: nothing to check");
            return;
        };
        let dir = tempfile::tempdir().unwrap();
        let compile = |code: &str| {
            let src = dir.path().join("lib.rs");
            std::fs::write(&src, code).unwrap();
            let rustc = PathBuf::from(std::env::var_os("CARGO").unwrap()).with_file_name("rustc");
            Command::new(&driver)
                .arg(rustc)
                .args(["--crate-type", "lib", "--emit", "metadata", "--out-dir"])
                .arg(dir.path())
                .arg(&src)
                .env("CLIPPY_ARGS", CLIPPY_ARGS)
                .output()
                .unwrap()
        };
        let out = compile("pub fn n(v: &Vec<u8>) -> usize { v.iter().count() }\n");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "a clippy warning passed: {stderr}");
        assert!(
            stderr.contains("clippy::iter_count") || stderr.contains("iter().count()"),
            "{stderr}"
        );
        let out = compile("pub fn n(v: &[u8]) -> usize { v.len() }\n");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
