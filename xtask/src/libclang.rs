//! libclang for the `fmi` crate's bindgen build: found, or installed from
//! Debian's packages (`libclang-dev`) when this machine can.

use std::path::Path;
use std::process::Command;

fn present() -> bool {
    if std::env::var_os("LIBCLANG_PATH").is_some() {
        return true;
    }
    let dirs = ["/usr/lib", "/usr/lib/x86_64-linux-gnu", "/usr/local/lib"];
    let llvm = std::fs::read_dir("/usr/lib")
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("llvm-"))
        .map(|e| e.path().join("lib"));
    dirs.iter()
        .map(|d| Path::new(d).to_path_buf())
        .chain(llvm)
        .any(|d| {
            std::fs::read_dir(d)
                .into_iter()
                .flatten()
                .flatten()
                .any(|e| {
                    let n = e.file_name().to_string_lossy().into_owned();
                    n.starts_with("libclang") && n.contains(".so") && !n.starts_with("libclang-cpp")
                })
        })
}

/// Whether libclang is available, installing it with apt-get if missing.
pub fn ensure() -> bool {
    if present() {
        return true;
    }
    crate::say!(
        "xtask: libclang not found; installing Debian's libclang-dev for the rust-fmi test"
    );
    let apt = |args: &[&str]| {
        Command::new("apt-get")
            .args(args)
            .env("DEBIAN_FRONTEND", "noninteractive")
            .status()
            .map(|s| s.success())
            .unwrap_or(false)
    };
    apt(&["update", "-qq"]) && apt(&["install", "-y", "-qq", "libclang-dev"]) && present()
}
