//! Packaging: release cdylib + generated model description + generated
//! documentation, zipped as `target/fmu/<modelIdentifier>.fmu`.

use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::{root, run};

/// One FMU crate: its model identifier (= library name); its package is
/// among [`crate::RELEASE_PACKAGES`].
pub struct FmuCrate {
    pub identifier: &'static str,
}

/// Every FMU this workspace ships.
pub const FMUS: &[FmuCrate] = &[
    FmuCrate {
        identifier: "wmr_plant",
    },
    FmuCrate {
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
    /// For glibc 2.17 and later, linked by zig (xtask/link-gcc.sh; the
    /// default: the FMUs load on every Linux x86-64 an FMI user still runs).
    Portable,
    /// Whatever the build linked, without making zig's venv or checking the
    /// glibc baseline (`--native`, for development).
    Native,
}

/// The newest glibc symbol version a portable library may need: 2.17
/// (CentOS/RHEL 7, the manylinux2014 baseline).
pub const PORTABLE_GLIBC: (u32, u32) = (2, 17);

/// The newest `GLIBC_x.y` symbol version the shared library `path` needs
/// ((0, 0) for none).
pub fn newest_glibc(path: &Path) -> Result<(u32, u32)> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let elf = goblin::elf::Elf::parse(&bytes)
        .with_context(|| format!("{} is not an ELF library", path.display()))?;
    let mut newest = (0, 0);
    for need in elf.verneed.iter().flat_map(|v| v.iter()) {
        for aux in need.iter() {
            let name = elf.dynstrtab.get_at(aux.vna_name).unwrap_or("");
            if let Some(v) = name.strip_prefix("GLIBC_") {
                let mut parts = v.split('.').map(|p| p.parse::<u32>().ok());
                if let Some(Some(major)) = parts.next() {
                    newest = newest.max((major, parts.next().flatten().unwrap_or(0)));
                }
            }
        }
    }
    Ok(newest)
}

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
                "x86_64-linux-gnu, glibc 2.17 symbol versions (linked by zig)",
                "Linux x86-64 with glibc 2.17 or newer: RHEL/CentOS 7 and later, \
                 Ubuntu 14.04 and later, Debian 8 and later, SLES 12 and later",
            ),
            Build::Native => (
                "development build, not checked for the glibc 2.17 baseline",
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
    // One build: the FMU libraries come out of the release binaries' build
    // (the describe programs, which write the model descriptions, depend
    // on them), linked by xtask/link-gcc.sh — with zig against glibc 2.17 once
    // zig's venv is there, which is made first.
    if how == Build::Portable {
        crate::zig::venv()?;
    }
    crate::build_release_bins()?;
    let target = root().join("target");
    let lib_dir = target.join("release");
    if how == Build::Portable {
        for f in FMUS {
            let lib = lib_dir.join(shared_library_name(f.identifier));
            if newest_glibc(&lib)? > PORTABLE_GLIBC {
                // Linked before the venv existed (a plain `cargo build`):
                // without its output cargo links it again, now with zig.
                crate::say!(
                    "xtask: {} was linked without zig; linking it again",
                    lib.display()
                );
                for stale in [
                    lib.clone(),
                    lib_dir.join("deps").join(shared_library_name(f.identifier)),
                ] {
                    let _ = std::fs::remove_file(stale);
                }
                crate::build_release_bins()?;
                let newest = newest_glibc(&lib)?;
                if newest > PORTABLE_GLIBC {
                    bail!(
                        "{} needs GLIBC_{}.{} (newer than 2.17) although xtask/link-gcc.sh linked it with zig",
                        lib.display(),
                        newest.0,
                        newest.1
                    );
                }
            }
        }
    }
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
