//! Test support: our packaged FMUs, and third-party FMUs built here from C
//! (tests/fmus/cs/gain.c at the workspace root) with hand-written model descriptions.

#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

// The engine's test support (our FMUs, in-process runs), one file for both
// crates' tests.
#[path = "../../../cosim-engine/tests/support/mod.rs"]
mod engine;
pub use engine::{our_fmu, run_in};

/// How to build the test gain FMU.
#[derive(Default, Clone)]
pub struct Gain<'a> {
    /// GUID compiled into the binary (default: the one in gain.xml).
    pub binary_guid: Option<&'a str>,
    /// Leave fmi2DoStep out of the library.
    pub omit_do_step: bool,
    /// Leave modelDescription.xml out of the archive.
    pub no_description: bool,
    /// Leave the binary out of the archive.
    pub no_binary: bool,
    /// Extra preprocessor symbols (NULL_VERSION, NULL_PLATFORM).
    pub defines: &'a [&'a str],
    /// Text replacements in gain.xml (another unit, more definitions).
    pub xml_replace: &'a [(&'a str, &'a str)],
}

pub const GAIN_GUID: &str = "{3rd-party-gain-0001}";

/// Build `dir/<name>.fmu` from tests/fmus/cs/gain.c.
pub fn gain_fmu(dir: &Path, name: &str, opts: &Gain) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fmus/cs");
    let so = dir.join(format!("{name}.so"));
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let mut cmd = Command::new(cc);
    cmd.args(["-shared", "-fPIC", "-O1", "-fvisibility=hidden", "-o"])
        .arg(&so)
        .arg(src.join("gain.c"))
        .arg(format!(
            "-DGUID=\"{}\"",
            opts.binary_guid.unwrap_or(GAIN_GUID)
        ))
        .arg("-lm");
    if opts.omit_do_step {
        cmd.arg("-DOMIT_DOSTEP");
    }
    for d in opts.defines {
        cmd.arg(format!("-D{d}"));
    }
    let out = cmd
        .output()
        .expect("a C compiler (cc) is needed to build the test FMU");
    assert!(
        out.status.success(),
        "cc failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut xml = std::fs::read_to_string(src.join("gain.xml"))
        .unwrap()
        .replace("GUID_PLACEHOLDER", GAIN_GUID);
    for (from, to) in opts.xml_replace {
        assert!(xml.contains(from), "gain.xml has no {from:?}");
        xml = xml.replace(from, to);
    }
    let fmu = dir.join(format!("{name}.fmu"));
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
    let o = zip::write::SimpleFileOptions::default();
    if !opts.no_description {
        zip.start_file("modelDescription.xml", o).unwrap();
        zip.write_all(xml.as_bytes()).unwrap();
    }
    if !opts.no_binary {
        zip.start_file("binaries/linux64/gain.so", o).unwrap();
        zip.write_all(&std::fs::read(&so).unwrap()).unwrap();
    }
    zip.finish().unwrap();
    fmu
}

/// Run the harness binary.
pub fn harness(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(args)
        .current_dir(cwd)
        .env("WMR_FMU_DIR", our_fmu("wmr_plant").parent().unwrap())
        .output()
        .expect("harness runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A scenario file in `dir`.
pub fn scenario(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A built-in scenario with our FMUs found through WMR_FMU_DIR; with a stop
/// override it records every step, for exact comparisons.
pub fn builtin_with(name: &str, ov: &cosim_engine::Overrides) -> cosim_engine::Scenario {
    let mut s = cosim_engine::Scenario::parse(harness::builtin::get(name).unwrap(), name, None, ov)
        .unwrap();
    if ov.stop_time.is_some() {
        s.record_interval = None;
    }
    s
}

/// An importer's Example 1 rows (τ_R, pos_error, x_P at every 1 ms point
/// up to `stop`) equal the master's own run value for value.
pub fn assert_rows_match_master_example1(rows: &[(f64, f64, f64)], stop: f64) {
    let ov = cosim_engine::Overrides {
        stop_time: Some(stop),
        ..Default::default()
    };
    let s = builtin_with("example1-nn", &ov);
    let dir = tempfile::tempdir().unwrap();
    let r = run_in(dir.path(), s).unwrap();
    let (tau, err, x) = (
        r.column("controller.tau_R").unwrap(),
        r.column("controller.pos_error").unwrap(),
        r.column("plant.x_P").unwrap(),
    );
    assert_eq!(rows.len(), tau.len());
    for (k, (a, b, c)) in rows.iter().enumerate() {
        assert_eq!((*a, *b, *c), (tau[k], err[k], x[k]), "row {k}");
    }
}
