//! The Debian packages the builds use, found or installed with apt-get
//! when this machine can (one `apt-get update` and one install for all):
//!
//! - `libclang-dev`, for the `fmi` crate's bindgen build (rust-fmi, the
//!   tests' independent importer);
//! - `libzstd-dev`, so that rust-fmi's zip links the system's zstd
//!   (zstd-sys with `ZSTD_SYS_USE_PKG_CONFIG`) instead of compiling its
//!   vendored copy, 43 CPU-seconds of a fresh release build and 7 of the
//!   check build (`cargo build --timings`).

use std::path::Path;
use std::process::Command;
use std::sync::OnceLock;

/// What this machine has, after [`ensure`].
#[derive(Debug, Clone, Copy)]
pub struct Packages {
    pub libclang: bool,
    pub libzstd: bool,
}

fn libclang_present() -> bool {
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

/// The static libzstd that pkg-config names (zstd-sys links it statically).
fn libzstd_present() -> bool {
    Command::new("pkg-config")
        .args(["--variable=libdir", "libzstd"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .is_some_and(|dir| Path::new(&dir).join("libzstd.a").is_file())
}

fn present() -> Packages {
    Packages {
        libclang: libclang_present(),
        libzstd: libzstd_present(),
    }
}

/// What is there, installing what is missing with apt-get first (once per
/// process).
pub fn ensure() -> Packages {
    static PACKAGES: OnceLock<Packages> = OnceLock::new();
    *PACKAGES.get_or_init(|| {
        let have = present();
        let missing: Vec<&str> = [
            (!have.libclang).then_some("libclang-dev"),
            (!have.libzstd).then_some("libzstd-dev"),
        ]
        .into_iter()
        .flatten()
        .collect();
        if missing.is_empty() {
            return have;
        }
        crate::say!("xtask: installing Debian's {}", missing.join(" "));
        let apt = |args: &[&str]| {
            Command::new("apt-get")
                .args(args)
                .env("DEBIAN_FRONTEND", "noninteractive")
                .status()
                .map(|s| s.success())
                .unwrap_or(false)
        };
        let _ = apt(&["update", "-qq"])
            && apt(&[["install", "-y", "-qq", "pkg-config"].as_slice(), &missing].concat());
        present()
    })
}
