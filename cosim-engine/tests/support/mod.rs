//! Test support of the engine's own tests: our packaged FMUs, the
//! scenarios of the paper's examples (the files `harness` ships built in),
//! and a whole run in this process. The CLI's tests include this file and
//! add their own helpers beside it.

#![allow(dead_code)]

use std::path::{Path, PathBuf};

use cosim_engine::record::{Recorder, Results};
use cosim_engine::scenario::{Overrides, Scenario};
use cosim_engine::slave::Verbosity;
use cosim_engine::system::System;

/// A packaged FMU of this workspace (built by `cargo xtask fmu`).
pub fn our_fmu(id: &str) -> PathBuf {
    let dir = std::env::var_os("WMR_FMU_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu"));
    let p = dir.join(format!("{id}.fmu"));
    assert!(
        p.is_file(),
        "{} is missing: run `cargo xtask fmu` (or `cargo xtask test`) first",
        p.display()
    );
    p
}

/// The TOML of one of the paper's example scenarios (`example1-nn`, …),
/// read from `harness/scenarios/`, where the CLI's built-ins come from.
pub fn example_text(name: &str) -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../harness/scenarios")
        .join(format!("{name}.toml"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// An example scenario with our FMUs found through WMR_FMU_DIR; with a
/// stop override it records every step, for exact comparisons.
pub fn example_with(name: &str, ov: &Overrides) -> Scenario {
    let mut s = Scenario::parse(&example_text(name), name, None, ov).unwrap();
    if ov.stop_time.is_some() {
        s.record_interval = None;
    }
    s
}

/// Run a scenario in-process to completion; its results (written to a
/// fresh CSV in `dir`), or the run's error as text.
pub fn run_in(dir: &Path, s: Scenario) -> Result<Results, String> {
    use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
    static RUN: AtomicUsize = AtomicUsize::new(0);
    let mut sys = System::build(s, Verbosity::Quiet).map_err(|e| format!("{e:#}"))?;
    let csv = dir.join(format!("run{}.csv", RUN.fetch_add(1, Ordering::Relaxed)));
    let mut rec = Recorder::create(&csv, &sys.columns()).unwrap();
    let r = sys.run(&mut rec, &AtomicU64::new(0));
    drop(rec);
    match r {
        Ok(_) => {
            sys.finish().unwrap();
            Ok(Results::read(&csv).unwrap())
        }
        Err(e) => Err(e.to_string()),
    }
}
