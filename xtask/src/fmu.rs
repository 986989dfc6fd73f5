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

/// Build every FMU crate in release mode and package it.
pub fn package_all() -> Result<Vec<Packaged>> {
    let mut build = cargo();
    build.args(["build", "--release"]);
    for f in FMUS {
        build.args(["-p", f.package]);
    }
    run(&mut build)?;
    let target = root().join("target");
    let out_dir = target.join("fmu");
    std::fs::create_dir_all(&out_dir)?;
    FMUS.iter()
        .map(|f| {
            let path = package(f, &target.join("release"), &out_dir)?;
            eprintln!("xtask: wrote {}", path.display());
            Ok(Packaged {
                identifier: f.identifier,
                path,
            })
        })
        .collect()
}

fn package(f: &FmuCrate, release: &Path, out_dir: &Path) -> Result<PathBuf> {
    let staging = out_dir.join(format!("{}.staging", f.identifier));
    if staging.exists() {
        std::fs::remove_dir_all(&staging)?;
    }
    let describe = release.join(format!(
        "{}-describe{}",
        f.identifier,
        std::env::consts::EXE_SUFFIX
    ));
    run(std::process::Command::new(&describe).arg(&staging))?;

    // The cdylib carries the crate's library name; the FMU wants
    // binaries/<platform>/<modelIdentifier>.<ext> (no "lib" prefix).
    let built = release.join(shared_library_name(f.identifier));
    let so_name = format!("{}{}", f.identifier, std::env::consts::DLL_SUFFIX);
    let bin_dir = format!("binaries/{}", platform()?);

    let fmu_path = out_dir.join(format!("{}.fmu", f.identifier));
    let file = std::fs::File::create(&fmu_path)
        .with_context(|| format!("cannot create {}", fmu_path.display()))?;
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
        let data = std::fs::read(&src).with_context(|| format!("cannot read {}", src.display()))?;
        zip.start_file(name, opts)?;
        zip.write_all(&data)?;
    }
    zip.finish()?;
    std::fs::remove_dir_all(&staging)?;
    Ok(fmu_path)
}
