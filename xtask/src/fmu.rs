//! Packaging: release cdylib + generated model description + generated
//! documentation, zipped as `target/fmu/<modelIdentifier>.fmu`.

use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::{cargo, root, run};

/// One FMU crate: its package, its model identifier (= library name).
pub struct FmuCrate {
    pub package: &'static str,
    pub identifier: &'static str,
}

/// Every FMU this workspace ships.
pub const FMUS: &[FmuCrate] = &[
    FmuCrate {
        package: "fmu-plant",
        identifier: "wmr_plant",
    },
    FmuCrate {
        package: "fmu-controller",
        identifier: "wmr_controller",
    },
];

/// A packaged FMU.
pub struct Packaged {
    pub identifier: &'static str,
    pub path: PathBuf,
    /// The FMI 3.0 FMU (in `target/fmu/fmi3/`), else the FMI 2.0 one.
    pub fmi3: bool,
}

/// The platform folder of FMI 3.0 (standard §2.5.1.4, `<arch>-<sys>`).
fn platform3() -> Result<&'static str> {
    Ok(match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => "x86_64-linux",
        ("linux", "aarch64") => "aarch64-linux",
        ("windows", "x86_64") => "x86_64-windows",
        ("macos", "x86_64") => "x86_64-darwin",
        ("macos", "aarch64") => "aarch64-darwin",
        (os, arch) => bail!("no FMI 3.0 platform folder for {os}/{arch}"),
    })
}

/// The platform folder FMI 2.0 tools look in (standard §2.4, "binaries").
fn platform() -> Result<&'static str> {
    Ok(match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => "linux64",
        ("linux", "x86") => "linux32",
        ("windows", "x86_64") => "win64",
        ("windows", "x86") => "win32",
        ("macos", _) => "darwin64",
        (os, arch) => bail!("no FMI 2.0 platform folder for {os}/{arch}"),
    })
}

fn shared_library_name(identifier: &str) -> String {
    format!(
        "{}{identifier}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    )
}

/// How the FMU binaries are built.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Build {
    /// For glibc 2.17 and later with cargo-zigbuild (the default: the FMUs
    /// load on every Linux x86-64 an FMI user still runs).
    Portable,
    /// Against this machine's glibc (`--native`, for development).
    Native,
}

/// The Rust target triple of the portable build: x86-64 Linux with glibc
/// 2.17 symbol versions (CentOS/RHEL 7, the manylinux2014 baseline).
pub const PORTABLE_TARGET: &str = "x86_64-unknown-linux-gnu.2.17";

impl Build {
    /// From `cargo xtask fmu [--native]`.
    pub fn from_args(args: &[String]) -> Result<Build> {
        match args {
            [] => Ok(Build::Portable),
            [a] if a == "--native" => Ok(Build::Native),
            other => bail!("cargo xtask fmu: unknown arguments {other:?} (only --native)"),
        }
    }

    /// What `generationTool` and the documentation say about the build.
    fn describe(self) -> (&'static str, &'static str) {
        match self {
            Build::Portable => (
                "x86_64-linux-gnu, glibc 2.17 symbol versions (cargo-zigbuild)",
                "Linux x86-64 with glibc 2.17 or newer: RHEL/CentOS 7 and later, \
                 Ubuntu 14.04 and later, Debian 8 and later, SLES 12 and later",
            ),
            Build::Native => (
                "native development build against the build machine's glibc",
                "Linux x86-64 with the build machine's glibc or newer",
            ),
        }
    }
}

/// Build every FMU crate in release mode and package it. Tests, the bench
/// and the demo all package, sometimes at once: the whole of it runs under
/// an exclusive lock on `target/fmu/.lock` (the zig venv's set-up
/// included), each run stages in a folder of its own, and each `.fmu` is
/// written to a temporary file that is renamed over the old one, so that a
/// reader never sees a half-written archive.
pub fn package_all(how: Build) -> Result<Vec<Packaged>> {
    if how == Build::Portable && !(cfg!(target_os = "linux") && cfg!(target_arch = "x86_64")) {
        bail!("the portable build is for Linux x86-64 hosts; use `cargo xtask fmu --native`");
    }
    let lock_dir = root().join("target/fmu");
    std::fs::create_dir_all(&lock_dir)?;
    locked(&lock_dir.join(".lock"), || package_all_locked(how))?
}

/// `f` run under an exclusive lock on the file `path` (created if need
/// be): other processes, and other threads with their own handle, wait.
fn locked<T>(path: &Path, f: impl FnOnce() -> T) -> Result<T> {
    let lock =
        std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    lock.lock()
        .with_context(|| format!("cannot lock {}", path.display()))?;
    let out = f();
    drop(lock);
    Ok(out)
}

/// Write `path` through `write` into a temporary file of this process
/// beside it, then rename it over `path`: atomic on one file system, so a
/// reader sees the old file or the new one, never a half-written one.
fn write_replacing(
    path: &Path,
    write: impl FnOnce(std::fs::File) -> Result<std::fs::File>,
) -> Result<()> {
    let mut partial = path.as_os_str().to_owned();
    partial.push(format!(".partial-{}", std::process::id()));
    let partial = PathBuf::from(partial);
    let file = std::fs::File::create(&partial)
        .with_context(|| format!("cannot create {}", partial.display()))?;
    write(file)?.sync_all()?;
    std::fs::rename(&partial, path)
        .with_context(|| format!("cannot move {} to {}", partial.display(), path.display()))
}

fn package_all_locked(how: Build) -> Result<Vec<Packaged>> {
    let (build_info, loads_on) = how.describe();
    // The describe programs (which write the model descriptions) run here,
    // so they are always native; they are built with the master's release
    // binaries in one command (one feature resolution, one build of the
    // dependencies they share).
    let mut libs = cargo();
    libs.args(["build", "--release", "--lib"]);
    for f in FMUS {
        libs.args(["-p", f.package]);
    }
    crate::build_release_bins()?;
    let target = root().join("target");
    let lib_dir = match how {
        Build::Native => {
            run(&mut libs)?;
            target.join("release")
        }
        Build::Portable => {
            crate::zig::build(&[
                "--release",
                "--lib",
                "-p",
                "fmu-plant",
                "-p",
                "fmu-controller",
                "--target",
                PORTABLE_TARGET,
            ])?;
            target.join("x86_64-unknown-linux-gnu/release")
        }
    };
    let out_dir = target.join("fmu");
    // The same binary, which exports both APIs, goes into both FMUs.
    let mut packaged = Vec::new();
    for fmi3 in [false, true] {
        let dir = if fmi3 {
            out_dir.join("fmi3")
        } else {
            out_dir.clone()
        };
        std::fs::create_dir_all(&dir)?;
        for f in FMUS {
            let path = package(
                f,
                &target.join("release"),
                &lib_dir,
                &dir,
                (build_info, loads_on),
                fmi3,
            )?;
            crate::say!("xtask: wrote {}", path.display());
            packaged.push(Packaged {
                identifier: f.identifier,
                path,
                fmi3,
            });
        }
    }
    Ok(packaged)
}

fn package(
    f: &FmuCrate,
    release: &Path,
    lib_dir: &Path,
    out_dir: &Path,
    (build_info, loads_on): (&str, &str),
    fmi3: bool,
) -> Result<PathBuf> {
    // This process's own staging folder (a leftover of a killed run with
    // the same process id is ours to remove).
    let staging = out_dir.join(format!("{}.staging-{}", f.identifier, std::process::id()));
    match std::fs::remove_dir_all(&staging) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e.into()),
        _ => {}
    }
    let describe = release.join(format!(
        "{}-describe{}",
        f.identifier,
        std::env::consts::EXE_SUFFIX
    ));
    let mut describe = std::process::Command::new(&describe);
    if fmi3 {
        describe.arg("--fmi3");
    }
    run(describe
        .arg(&staging)
        .env("WMR_FMU_BUILD", build_info)
        .env("WMR_FMU_LOADS_ON", loads_on))?;

    // The cdylib carries the crate's library name; the FMU wants
    // binaries/<platform>/<modelIdentifier>.<ext> (no "lib" prefix).
    let built = lib_dir.join(shared_library_name(f.identifier));
    let so_name = format!("{}{}", f.identifier, std::env::consts::DLL_SUFFIX);
    let bin_dir = format!("binaries/{}", if fmi3 { platform3()? } else { platform()? });

    let fmu_path = out_dir.join(format!("{}.fmu", f.identifier));
    write_replacing(&fmu_path, |file| {
        let mut zip = zip::ZipWriter::new(file);
        // Fixed timestamps: the same sources give the same archive.
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .last_modified_time(zip::DateTime::default());
        let entries: [(String, PathBuf); 3] = [
            (
                "modelDescription.xml".into(),
                staging.join("modelDescription.xml"),
            ),
            (
                "documentation/index.html".into(),
                staging.join("documentation/index.html"),
            ),
            (format!("{bin_dir}/{so_name}"), built),
        ];
        for (name, src) in entries {
            let data =
                std::fs::read(&src).with_context(|| format!("cannot read {}", src.display()))?;
            zip.start_file(name, opts)?;
            zip.write_all(&data)?;
        }
        Ok(zip.finish()?)
    })?;
    std::fs::remove_dir_all(&staging)?;
    Ok(fmu_path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::Duration;

    /// Two packagers at once wait for each other: the lock's holders never
    /// overlap (here threads, each with its own handle on the lock file).
    #[test]
    fn packaging_runs_one_at_a_time_under_the_lock() {
        let dir = tempfile::tempdir().unwrap();
        let lock = dir.path().join(".lock");
        let inside = AtomicBool::new(false);
        let overlaps = std::sync::atomic::AtomicU32::new(0);
        std::thread::scope(|s| {
            for _ in 0..4 {
                s.spawn(|| {
                    for _ in 0..5 {
                        locked(&lock, || {
                            if inside.swap(true, Ordering::SeqCst) {
                                overlaps.fetch_add(1, Ordering::SeqCst);
                            }
                            std::thread::sleep(Duration::from_millis(5));
                            inside.store(false, Ordering::SeqCst);
                        })
                        .unwrap();
                    }
                });
            }
        });
        assert_eq!(overlaps.load(Ordering::SeqCst), 0);
    }

    /// A reader of the archive while it is rewritten sees a whole file,
    /// the old or the new, never a truncated or mixed one (the `.fmu` was
    /// truncated in place by `File::create` before).
    #[test]
    fn a_reader_never_sees_a_half_written_archive() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("x.fmu");
        const LEN: usize = 1 << 20;
        write_replacing(&path, |mut f| {
            f.write_all(&vec![0u8; LEN])?;
            Ok(f)
        })
        .unwrap();
        let done = AtomicBool::new(false);
        let seen = std::thread::scope(|s| {
            let reader = s.spawn(|| {
                let mut seen = 0;
                while !done.load(Ordering::SeqCst) {
                    let data = std::fs::read(&path).unwrap();
                    assert_eq!(data.len(), LEN, "a partial archive");
                    assert!(data.iter().all(|b| *b == data[0]), "a mixed archive");
                    seen += 1;
                }
                seen
            });
            for k in 1..=40u8 {
                write_replacing(&path, |mut f| {
                    // In pieces, as the zip writer writes.
                    for _ in 0..16 {
                        f.write_all(&vec![k; LEN / 16])?;
                    }
                    Ok(f)
                })
                .unwrap();
            }
            done.store(true, Ordering::SeqCst);
            reader.join().unwrap()
        });
        assert!(seen > 0);
        assert_eq!(std::fs::read(&path).unwrap()[0], 40);
        // No temporary file is left beside it.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
