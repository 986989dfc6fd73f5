//! `cargo xtask <task>` (alias in `.cargo/config.toml`):
//!
//! - `fmu [--native]`: build the release cdylibs (linked by zig for glibc
//!   2.17: xtask/link-gcc.sh; `--native` packages them as linked, unchecked)
//!   and write `target/fmu/<id>.fmu`
//! - `test`: everything CI runs — fmt, clippy, Rust tests, packaging,
//!   the Python suite in a venv it creates itself
//! - `demo`: the main job (the paper's examples)
//! - `bench`: the benchmark table of PERFORMANCE.md
//! - `wheel`: the Python package's wheel for glibc 2.17 with the FMUs
//!   inside, in `target/wheels/` ([`wheel`])
//! - `unify`: check that the wheel's build resolves its shared dependencies'
//!   features as the release build does ([`unify`])

mod cofmupy;
mod debian;
mod fmu;
mod lint;
mod python;
mod unify;
mod wheel;
mod zig;

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// `eprintln!` that never panics: tests, the bench and the demo run xtask
/// with stderr as a pipe or a non-blocking descriptor, where a failed
/// write would otherwise abort the packaging halfway.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($t)*);
    }};
}
pub(crate) use say;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("fmu") => fmu::package_all(fmu::Build::from_args(&args[1..])?).map(|_| ()),
        Some("test") => test(),
        Some("demo") => demo(),
        Some("bench") => bench(&args[1..]),
        Some("unify") => unify::check(&features()),
        Some("wheel") => {
            let fmus = fmu::package_all(fmu::Build::Portable)?;
            let wheel = wheel::build(&python::venv()?, &fmus)?;
            say!("xtask: wrote {}", wheel.display());
            Ok(())
        }
        _ => {
            say!("usage: cargo xtask <fmu [--native]|test|demo|bench [--repeat N]|unify|wheel>");
            std::process::exit(2);
        }
    }
}

/// The workspace root (the parent of this crate's folder).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .into()
}

/// Run a command in the workspace root; fail naming it if it fails.
pub fn run(cmd: &mut Command) -> Result<()> {
    cmd.current_dir(root());
    say!("xtask: running {cmd:?}");
    let status = cmd
        .status()
        .with_context(|| format!("cannot start {cmd:?}"))?;
    if !status.success() {
        bail!("{cmd:?} failed with {status}");
    }
    Ok(())
}

/// Cargo, with the system's zstd for rust-fmi's zip where Debian's
/// libzstd-dev is there ([`debian`]). Every build of xtask goes through
/// this, so that no two of them differ in zstd-sys's environment (which
/// would rebuild it).
///
/// Every one of them also compiles the workspace's own crates under
/// clippy, warnings denied ([`lint`]), when clippy is installed: the lints
/// need no build of their own, and no two builds differ in their compiler.
pub fn cargo() -> Command {
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    if debian::ensure().libzstd {
        cmd.env("ZSTD_SYS_USE_PKG_CONFIG", "1");
    }
    if let Some(driver) = lint::driver() {
        lint::apply(&mut cmd, &driver);
    }
    cmd
}

/// Everything CI runs. The FMUs are packaged before the Rust tests because
/// the master's integration tests load them.
fn test() -> Result<()> {
    let mut phases = Phases::default();
    let done = test_phases(&mut phases);
    phases.print();
    done
}

/// The phases of [`test`], each timed. One feature set ([`features`]) and
/// one profile (release) for every build, so nothing is built twice.
fn test_phases(phases: &mut Phases) -> Result<()> {
    // pip waits on the network and the disk, the builds on the cores: the
    // venvs (the tests', CoFmuPy's and zig's) are made while
    // they run.
    let venv = std::thread::spawn(python::venv);
    let cofmupy = std::thread::spawn(cofmupy::venv);
    let zig = std::thread::spawn(zig::venv);
    let features = phases.time("Debian packages", || Ok(features()))?;
    // Before the first build: it links the FMUs' binaries with zig
    // (xtask/link-gcc.sh).
    phases.time("zig venv", || {
        zig.join()
            .unwrap_or_else(|_| Err(anyhow::anyhow!("the zig venv's set-up panicked")))
    })?;
    // Before any build: a drifted dependency would be compiled twice.
    phases.time("feature unification", || unify::check(&features))?;
    phases.time("rustfmt", || {
        run(cargo().args(["fmt", "--all", "--", "--check"]))
    })?;
    // The lints are compiled in ([`lint`]): one release build of the whole
    // workspace and every target (the tests, the examples), linted as it
    // is compiled; packaging, the tests and the wheel find it built.
    if lint::driver().is_none() {
        bail!("clippy is not installed for this toolchain (`rustup component add clippy`): CI lints every crate");
    }
    phases.time("build and lint", || {
        run(cargo().args([
            "build",
            "--release",
            "--workspace",
            "--all-targets",
            "--features",
            &features,
        ]))
    })?;
    let fmus = phases.time("package the FMUs", || {
        fmu::package_all(fmu::Build::Portable)
    })?;
    let fmu_dir = root().join("target/fmu");
    let venv = phases.time("Python venv (the rest)", || {
        venv.join()
            .unwrap_or_else(|_| Err(anyhow::anyhow!("the venv's set-up panicked")))
    })?;
    // Before the Rust tests, which check its native module's glibc symbols
    // as they check the FMUs'.
    let wheel = phases.time("the wheel", || wheel::build(&venv, &fmus))?;
    // Built by the first build (the examples too: the C life cycle below).
    // The Python suite runs the binaries the Rust tests ran.
    phases.time("Rust tests", || {
        run(cargo()
            .args(["test", "--release", "--workspace", "--features", &features])
            .env("WMR_FMU_DIR", &fmu_dir)
            .env("WMR_WHEEL", &wheel))
    })?;
    // One memcheck run of the C life cycle (no host but the FMU's own symbols).
    phases.time("memcheck", || {
        if Command::new("valgrind").arg("--version").output().is_ok() {
            run(Command::new("valgrind")
                .args([
                    "-q",
                    "--error-exitcode=1",
                    "--leak-check=full",
                    "--errors-for-leak-kinds=definite",
                ])
                .arg(root().join("target/release/examples/lifecycle")))
        } else {
            say!("xtask: NOTE: valgrind is not installed; the memcheck run of the life cycle was skipped");
            Ok(())
        }
    })?;
    // The Python suite compares other tools with the master's results, and
    // the Model Exchange loop with the monolithic continuous-time reference.
    // Built by packaging already: this only checks that nothing changed.
    phases.time("release binaries", build_release_bins)?;
    let cofmupy = phases.time("CoFmuPy venv (the rest)", || {
        cofmupy
            .join()
            .unwrap_or_else(|_| Err(anyhow::anyhow!("the CoFmuPy venv's set-up panicked")))
    })?;
    let mut pytest = Command::new(python::bin(&venv, "python"));
    pytest.env("WMR_HARNESS", release_bin("harness")).env(
        "WMR_CONTINUOUS_REFERENCE",
        release_bin("continuous-reference"),
    );
    // On every core (pytest-xdist; at most four workers, each of which
    // builds its own session fixtures).
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get().min(4));
    // The wheel's cargo build (tests/test_python_package.py) compiles the
    // workspace's crates with the same driver as every build above, so
    // that it finds them built.
    if let Some(driver) = lint::driver() {
        lint::apply(&mut pytest, &driver);
    }
    pytest
        .args([
            "-m",
            "pytest",
            "-q",
            "--durations=12",
            "-n",
            &workers.to_string(),
            "tests",
        ])
        .env("WMR_FMU_DIR", &fmu_dir)
        .env("WMR_WHEEL", &wheel)
        .env("WMR_COFMUPY_PYTHON", &cofmupy);
    for f in &fmus {
        let var = if f.fmi3 { "WMR_FMU3_" } else { "WMR_FMU_" };
        pytest.env(format!("{var}{}", f.identifier.to_uppercase()), &f.path);
    }
    phases.time("Python tests", || run(&mut pytest))
}

/// Every native release binary — the FMUs' describe programs, the master,
/// the bench and the continuous reference — and the FMUs' libraries, built
/// by one command with one feature set: packaging builds them, and the
/// Python suite, the main job and the bench find them built (`cargo xtask
/// demo` after `cargo xtask test` builds nothing).
pub fn build_release_bins() -> Result<()> {
    let mut cmd = cargo();
    // The libraries too: the FMUs' binaries are packaged from where cargo
    // puts a requested library (a dependency's is left in `deps/` only).
    cmd.args([
        "build",
        "--release",
        "--bins",
        "--lib",
        "--features",
        &features(),
    ]);
    for p in RELEASE_PACKAGES {
        cmd.args(["-p", p]);
    }
    run(&mut cmd)
}

/// The packages whose binaries [`build_release_bins`] builds.
pub const RELEASE_PACKAGES: &[&str] = &["fmu-plant", "fmu-controller", "harness", "wmr-bench"];

/// The one feature set of every build of `cargo xtask test`, `demo` and
/// `bench` (cargo builds a crate once per feature set, so two sets would
/// build most of the dependencies twice): rust-fmi, the independent
/// importer of the tests, whenever libclang is there or apt-get installs
/// it (its bindgen build needs it). The shipped binaries do not call it.
pub fn features() -> String {
    static FEATURES: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    FEATURES
        .get_or_init(|| {
            if debian::ensure().libclang {
                "harness/rust-fmi".into()
            } else {
                say!(
                    "xtask: NOTE: the rust-fmi import tests will not run: libclang is missing and \
                     `apt-get install libclang-dev` failed (see above)"
                );
                String::new()
            }
        })
        .clone()
}

fn release_bin(name: &str) -> PathBuf {
    root()
        .join("target/release")
        .join(format!("{name}{}", std::env::consts::EXE_SUFFIX))
}

/// Wall time per phase of `cargo xtask test`, printed at the end (also
/// when a phase failed: the phases up to it).
#[derive(Default)]
struct Phases(Vec<(&'static str, std::time::Duration)>);

impl Phases {
    fn time<T>(&mut self, name: &'static str, f: impl FnOnce() -> Result<T>) -> Result<T> {
        let started = std::time::Instant::now();
        let out = f();
        self.0.push((name, started.elapsed()));
        out
    }

    fn print(&self) {
        let total: std::time::Duration = self.0.iter().map(|(_, d)| *d).sum();
        say!("xtask: phase times");
        for (name, d) in &self.0 {
            say!("  {name:<24} {:>7.1} s", d.as_secs_f64());
        }
        say!("  {:<24} {:>7.1} s", "total", total.as_secs_f64());
    }
}

/// The main job: package the FMUs, build the master, run the paper's four
/// built-in scenarios into `results/` with plots and `results/report.md`.
fn demo() -> Result<()> {
    fmu::package_all(fmu::Build::Portable)?;
    run(Command::new(release_bin("harness"))
        .args(["demo", "--out"])
        .arg(root().join("results"))
        .env("WMR_FMU_DIR", root().join("target/fmu")))?;
    // The README's figures: its marked blocks from the report.
    let readme = root().join("README.md");
    let report = std::fs::read_to_string(root().join("results/report.md"))?;
    let text = splice_blocks(&std::fs::read_to_string(&readme)?, &report);
    std::fs::write(&readme, text)?;
    std::fs::create_dir_all(root().join("docs"))?;
    for figure in ["example2-trajectory.png", "coupling-error.png"] {
        std::fs::copy(
            root().join("results").join(figure),
            root().join("docs").join(figure),
        )?;
    }
    Ok(())
}

/// `into` with every block `<!-- NAME -->…<!-- /NAME -->` that `from` also
/// has replaced by `from`'s (the report's results table, claims and sweep
/// summary into the README). A block the report lacks stays as it is.
fn splice_blocks(into: &str, from: &str) -> String {
    let block = |text: &str, name: &str| -> Option<(usize, usize)> {
        let open = format!("<!-- {name} -->\n");
        let start = text.find(&open)? + open.len();
        let end = start + text[start..].find(&format!("<!-- /{name} -->"))?;
        Some((start, end))
    };
    let mut out = into.to_string();
    let mut names = Vec::new();
    let mut rest = into;
    while let Some(i) = rest.find("<!-- /") {
        let tail = &rest[i + 6..];
        let Some(j) = tail.find(" -->") else { break };
        names.push(tail[..j].to_string());
        rest = &tail[j..];
    }
    for name in names {
        if let (Some((a, b)), Some((c, d))) = (block(&out, &name), block(from, &name)) {
            out.replace_range(a..b, &from[c..d]);
        }
    }
    out
}

/// The benchmarks: package, build the bench binary in release, run it with
/// the venv's Python for the FMPy and libcosim rows.
fn bench(extra: &[String]) -> Result<()> {
    let fmus = fmu::package_all(fmu::Build::Portable)?;
    let venv = python::venv()?;
    // Packaging built the bench and the master (the Model Exchange section
    // runs it) with the other release binaries.
    run(Command::new(release_bin("wmr-bench"))
        .arg("--fmu-dir")
        .arg(root().join("target/fmu"))
        .arg("--python")
        .arg(python::bin(&venv, "python"))
        .args(extra))?;
    // The accuracy tables beside CoFmuPy (README, *Beside CoFmuPy*) are
    // measured by the tests that check them: run with their output shown.
    say!("xtask: the two-mass oscillator and the two gains, ours beside CoFmuPy");
    run(Command::new(python::bin(&venv, "python"))
        .args(["-m", "pytest", "-q", "-s", "-p", "no:cacheprovider"])
        .args(PEER_TABLES)
        .current_dir(root())
        .env("WMR_HARNESS", release_bin("harness"))
        .env("WMR_COFMUPY_PYTHON", cofmupy::venv()?))?;
    // The Python package beside FMPy on the same work (README "From Python").
    say!("xtask: wmr_fmu (the master from Python) beside FMPy");
    let wheel_venv = wheel::venv(&venv, &fmus)?;
    run(Command::new(python::bin(&wheel_venv, "python"))
        .arg(root().join("python/bench_python.py"))
        .current_dir(std::env::temp_dir()))
}

/// The tests that print the tables beside CoFmuPy.
const PEER_TABLES: &[&str] = &[
    "tests/test_oscillator.py::test_ours_beside_cofmupy_against_the_exact_solution",
    "tests/test_oscillator.py::test_step_control_lands_on_the_rows_and_tightens_with_the_tolerance",
    "tests/test_loops.py::test_two_gains_beside_cofmupy",
];

#[cfg(test)]
mod tests {
    /// The README's blocks take the report's; text outside them, and a
    /// block the report lacks, stay.
    #[test]
    fn splice_blocks_replaces_only_the_blocks_both_have() {
        let readme =
            "intro\n<!-- a -->\nold a\n<!-- /a -->\nmiddle\n<!-- b -->\nold b\n<!-- /b -->\nend\n";
        let report = "x\n<!-- a -->\nnew a\nmore\n<!-- /a -->\ny\n";
        assert_eq!(
            super::splice_blocks(readme, report),
            "intro\n<!-- a -->\nnew a\nmore\n<!-- /a -->\nmiddle\n<!-- b -->\nold b\n<!-- /b -->\nend\n"
        );
    }
}
