//! The packaged FMU binaries load on old Linux systems and carry nothing but
//! the FMI API: every `.so` in every `target/fmu/*.fmu` (or `$WMR_FMU_DIR`)
//! needs no glibc symbol version newer than 2.17, no library beyond the C
//! runtime's, exports only FMI functions, and has no debug information or
//! symbol table.

use std::io::Read;
use std::path::PathBuf;

/// Every function of FMI 2.0's `fmi2Functions.h` (both interfaces).
const FMI2_API: &[&str] = &[
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// Every function of FMI 3.0's `fmi3Functions.h` (all three interfaces:
/// Scheduled Execution's are exported to refuse with a reason).
const FMI3_API: &[&str] = &[
    "fmi3GetVersion",
    "fmi3SetDebugLogging",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterEventMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt8",
    "fmi3GetUInt8",
    "fmi3GetInt16",
    "fmi3GetUInt16",
    "fmi3GetInt32",
    "fmi3GetUInt32",
    "fmi3GetInt64",
    "fmi3GetUInt64",
    "fmi3GetBoolean",
    "fmi3GetString",
    "fmi3GetBinary",
    "fmi3GetClock",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt8",
    "fmi3SetUInt8",
    "fmi3SetInt16",
    "fmi3SetUInt16",
    "fmi3SetInt32",
    "fmi3SetUInt32",
    "fmi3SetInt64",
    "fmi3SetUInt64",
    "fmi3SetBoolean",
    "fmi3SetString",
    "fmi3SetBinary",
    "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives",
    "fmi3DoStep",
    "fmi3ActivateModelPartition",
];

/// The C runtime an FMU may need (the manylinux policy's list, less the X11
/// and GL libraries no FMU of ours has any use for).
const ALLOWED_LIBRARIES: &[&str] = &[
    "libc.so.6",
    "libm.so.6",
    "libdl.so.2",
    "libpthread.so.0",
    "librt.so.1",
    "libgcc_s.so.1",
    "ld-linux-x86-64.so.2",
];

const NEWEST_GLIBC: (u32, u32) = (2, 17);

fn fmu_dir() -> PathBuf {
    std::env::var_os("WMR_FMU_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/fmu"))
}

/// (FMU file, entry name, bytes) of every shared library in every FMU.
fn libraries() -> Vec<(String, String, Vec<u8>)> {
    let dir = fmu_dir();
    let mut out = Vec::new();
    let mut fmus: Vec<PathBuf> = [dir.clone(), dir.join("fmi3")]
        .iter()
        .flat_map(|d| {
            std::fs::read_dir(d)
                .unwrap_or_else(|e| panic!("{}: {e}; run `cargo xtask fmu` first", d.display()))
        })
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "fmu"))
        .collect();
    fmus.sort();
    assert!(fmus.len() >= 4, "not all four FMUs in {}", dir.display());
    for fmu in fmus {
        let mut zip = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
        for i in 0..zip.len() {
            let mut e = zip.by_index(i).unwrap();
            if e.name().starts_with("binaries/") && e.name().ends_with(".so") {
                let mut bytes = Vec::new();
                e.read_to_end(&mut bytes).unwrap();
                out.push((fmu.display().to_string(), e.name().to_string(), bytes));
            }
        }
    }
    out
}

fn glibc_version(name: &str) -> Option<(u32, u32)> {
    let v = name.strip_prefix("GLIBC_")?;
    let mut parts = v.split('.').map(|p| p.parse::<u32>().ok());
    Some((parts.next()??, parts.next().flatten().unwrap_or(0)))
}

/// Assert that the shared library `elf` (named `what` in messages) needs
/// nothing beyond the C runtime and no glibc symbol version newer than
/// 2.17 (nor GLIBC_PRIVATE); the newest version it needs.
fn assert_loads_on_glibc_2_17(elf: &goblin::elf::Elf, what: &str) -> (u32, u32) {
    for lib in &elf.libraries {
        assert!(
            ALLOWED_LIBRARIES.contains(lib),
            "{what} needs {lib}, which is not part of the C runtime"
        );
    }
    let mut newest = (0, 0);
    for need in elf.verneed.iter().flat_map(|v| v.iter()) {
        for aux in need.iter() {
            let name = elf.dynstrtab.get_at(aux.vna_name).unwrap_or("?");
            assert_ne!(name, "GLIBC_PRIVATE", "{what} needs GLIBC_PRIVATE symbols");
            if let Some(v) = glibc_version(name) {
                assert!(
                    v <= NEWEST_GLIBC,
                    "{what} needs {name}, newer than GLIBC_2.17"
                );
                newest = newest.max(v);
            }
        }
    }
    newest
}

/// The names of the symbols `elf` exports (defined, not local).
fn exported<'a>(elf: &'a goblin::elf::Elf) -> Vec<&'a str> {
    elf.dynsyms
        .iter()
        .filter(|s| s.st_shndx != 0 && s.st_bind() != goblin::elf::sym::STB_LOCAL)
        .filter_map(|s| elf.dynstrtab.get_at(s.st_name))
        .filter(|n| !n.is_empty())
        .collect()
}

#[test]
fn packaged_binaries_load_on_glibc_2_17_and_export_only_the_fmi_api() {
    let libs = libraries();
    assert!(!libs.is_empty());
    for (fmu, entry, bytes) in &libs {
        let elf = goblin::elf::Elf::parse(bytes).unwrap();
        let what = format!("{fmu}: {entry}");
        let newest = assert_loads_on_glibc_2_17(&elf, &what);
        eprintln!(
            "{what}: newest glibc symbol version GLIBC_{}.{}, {} bytes",
            newest.0,
            newest.1,
            bytes.len()
        );
        let exported = exported(&elf);
        // One binary serves the FMI 2.0 and the FMI 3.0 FMU: both APIs,
        // complete, and nothing else.
        for name in FMI2_API.iter().chain(FMI3_API) {
            assert!(exported.contains(name), "{what} does not export {name}");
        }
        for name in &exported {
            assert!(
                FMI2_API.contains(name) || FMI3_API.contains(name),
                "{what} exports {name}, which is not an FMI 2.0 or 3.0 function"
            );
        }
        for sh in &elf.section_headers {
            let name = elf.shdr_strtab.get_at(sh.sh_name).unwrap_or("");
            assert!(
                !name.starts_with(".debug") && name != ".symtab",
                "{what} is not stripped: it has a {name} section"
            );
        }
    }
}

/// The Python package's wheel (`cargo xtask wheel`, passed in WMR_WHEEL by
/// `cargo xtask test`; else the one in target/wheels).
fn wheel() -> PathBuf {
    if let Some(w) = std::env::var_os("WMR_WHEEL") {
        return PathBuf::from(w);
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/wheels");
    std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}; run `cargo xtask wheel` first", dir.display()))
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .unwrap_or_else(|| {
            panic!(
                "no wheel in {}; run `cargo xtask wheel` first",
                dir.display()
            )
        })
}

/// The wheel is what its name promises: abi3 from CPython 3.9, manylinux2014
/// (glibc 2.17, the FMUs' baseline); its native module needs nothing newer
/// than glibc 2.17 and nothing beyond the C runtime (an abi3 extension
/// takes Python's symbols from the interpreter that loads it), and it
/// carries the FMUs it was built with.
#[test]
fn the_wheel_is_abi3_and_its_native_module_loads_on_glibc_2_17() {
    let wheel = wheel();
    let name = wheel.file_name().unwrap().to_string_lossy().into_owned();
    assert!(
        name.contains("-cp39-abi3-") && name.contains("manylinux2014_x86_64"),
        "{name}: not an abi3 manylinux2014 wheel"
    );
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&wheel).unwrap()).unwrap();
    let names: Vec<String> = zip.file_names().map(str::to_string).collect();
    for fmu in [
        "wmr_fmu/fmus/wmr_plant.fmu",
        "wmr_fmu/fmus/fmi3/wmr_controller.fmu",
    ] {
        assert!(
            names.iter().any(|n| n == fmu),
            "{name} lacks {fmu}: {names:?}"
        );
    }
    let module = names
        .iter()
        .find(|n| n.starts_with("wmr_fmu/_native") && n.ends_with(".abi3.so"))
        .unwrap_or_else(|| panic!("{name} has no wmr_fmu/_native*.abi3.so: {names:?}"))
        .clone();
    let mut bytes = Vec::new();
    zip.by_name(&module)
        .unwrap()
        .read_to_end(&mut bytes)
        .unwrap();
    let elf = goblin::elf::Elf::parse(&bytes).unwrap();
    let what = format!("{name}: {module}");
    let newest = assert_loads_on_glibc_2_17(&elf, &what);
    assert!(newest > (2, 0), "{what}: no glibc symbol versions read");
    assert!(
        exported(&elf).contains(&"PyInit__native"),
        "{what} does not export PyInit__native"
    );
    eprintln!(
        "{what}: newest glibc symbol version GLIBC_{}.{}",
        newest.0, newest.1
    );
}

/// The README states the libraries' sizes between `<!-- library-sizes -->`
/// markers, in MB; each must be within 2 % of what was packaged (a
/// figure typed by hand and never checked went stale before).
#[test]
fn readme_states_the_packaged_library_sizes() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let block = readme
        .split("<!-- library-sizes -->")
        .nth(1)
        .and_then(|r| r.split("<!-- /library-sizes -->").next())
        .expect("README has a library-sizes block");
    let libs = libraries();
    let mut exact = Vec::new();
    for id in ["wmr_plant", "wmr_controller"] {
        let so = format!("{id}.so");
        let bytes = libs
            .iter()
            .filter(|(_, e, _)| e.ends_with(&format!("/{so}")))
            .map(|(_, _, b)| b.len())
            .max()
            .unwrap_or_else(|| panic!("no {so} packaged"));
        exact.push(format!("`{so}` {:.2} MB", bytes as f64 / 1e6));
        let stated: f64 = block
            .split(&format!("`{so}` "))
            .nth(1)
            .and_then(|r| r.split(" MB").next())
            .and_then(|n| n.trim().parse().ok())
            .unwrap_or_else(|| panic!("the README block names no size for {so}: {block}"));
        let actual = bytes as f64 / 1e6;
        eprintln!("{so}: {bytes} bytes ({actual:.3} MB); the README says {stated} MB");
        assert!(
            (stated - actual).abs() <= 0.02 * actual,
            "README says {so} is {stated} MB, the packaged one is {actual:.3} MB; put this \
             in the library-sizes block: {}",
            exact.join(", ")
        );
    }
}
