//! `cargo xtask bench`: what the FMI boundary costs. Example 1 with the NN
//! law, 40 s at 1 ms (40 000 steps), measured in one run on this machine:
//!
//! - (a) monolithic: the plant and controller math stepped in one process
//!   (`wmr_model::closed_loop`), same zero-order hold, no FMI — the floor;
//! - (b) the Rust master with the two packaged FMUs;
//! - (c) a minimal FMPy `FMU2Slave` loop on the same FMUs;
//! - (d) libcosim (libcosimpy) on the exported SSP;
//! - (e) one FMU through the master's `Slave` (doStep + getReal) vs (f) the
//!   same calls on the raw dlopen'ed symbols.
//!
//! Each figure is the median of `--repeat` runs (default 5) with min–max.
//! (a) and (b) must produce identical torques, which is checked. Then a
//! breakdown of where the time goes and an accuracy study of the substeps.
//!
//! Usage: wmr-bench --fmu-dir target/fmu --python .venv/bin/python [--repeat 5]
//!
//! Over 700 lines on purpose: one program, the benchmark table's sections in
//! the order PERFORMANCE.md prints them.

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

use std::ffi::c_void;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::AtomicU64;
use std::time::Instant;

use anyhow::{anyhow, bail, Context, Result};

mod algorithms;
use cosim_engine::scenario::{Endpoint, Overrides, Scenario};
use cosim_engine::FmuArchive;
use cosim_engine::System;
use cosim_engine::{Recorder, Results};
use cosim_engine::{Slave, Verbosity};
use wmr_model::closed_loop::{measurement, ClosedLoop};
use wmr_model::controller::{Controller, ControllerConfig, Target, Weights};
use wmr_model::plant::{InitialCondition, Input, Plant};

const STEPS: usize = 40_000;
const H: f64 = 1e-3;

/// Median and spread of repeated timings [s].
#[derive(Clone, Copy)]
struct Stat {
    median: f64,
    min: f64,
    max: f64,
}

fn stat(mut v: Vec<f64>) -> Stat {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    };
    Stat {
        median,
        min: v[0],
        max: v[n - 1],
    }
}

fn repeat<R>(n: usize, mut f: impl FnMut() -> Result<(f64, R)>) -> Result<(Stat, R)> {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..n {
        let (t, r) = f()?;
        times.push(t);
        last = Some(r);
    }
    Ok((stat(times), last.expect("n >= 1")))
}

fn paper_plant() -> Plant {
    Plant::new(
        Default::default(),
        Default::default(),
        Default::default(),
        InitialCondition::default(),
    )
}

/// (a) The monolithic loop; returns its τ_R at every communication point.
fn monolithic() -> Result<(f64, Vec<f64>)> {
    let mut cl = ClosedLoop::new(
        paper_plant(),
        Controller::new(ControllerConfig::default()),
        Weights::init(10, 0.0, 1.0, 1),
    );
    let mut taus = Vec::with_capacity(STEPS);
    let t0 = Instant::now();
    cl.run(H, STEPS, |_, x| taus.push(x.control.tau[0]));
    Ok((t0.elapsed().as_secs_f64(), taus))
}

fn example1(record: Option<Vec<&str>>) -> Result<Scenario> {
    let mut s = Scenario::parse(
        harness::builtin::get("example1-nn").expect("built-in"),
        "example1-nn",
        None,
        &Overrides::default(),
    )?;
    s.record_interval = None;
    s.record = record
        .map(|r| {
            r.iter()
                .map(|e| Endpoint::parse(e))
                .collect::<Result<_, _>>()
        })
        .transpose()?;
    Ok(s)
}

/// Instructions per communication step of `which` (monolithic or master),
/// counted by callgrind: the run of 2000 steps minus the run of 1000, over
/// 1000 (start-up cancels out). `None` without valgrind.
fn instructions(which: &str, fmu_dir: &Path, dir: &Path) -> Result<Option<f64>> {
    if std::process::Command::new("valgrind")
        .arg("--version")
        .output()
        .is_err()
    {
        return Ok(None);
    }
    let exe = std::env::current_exe()?;
    let mut totals = Vec::new();
    for k in [1000, 2000] {
        let out = dir.join(format!("callgrind.{which}.{k}"));
        let status = std::process::Command::new("valgrind")
            .arg("--tool=callgrind")
            .arg(format!("--callgrind-out-file={}", out.display()))
            .arg(&exe)
            .args(["--fmu-dir"])
            .arg(fmu_dir)
            .args(["--steps-only", which, &k.to_string()])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .status()?;
        if !status.success() {
            bail!("callgrind run of {which} failed: {status}");
        }
        let text = std::fs::read_to_string(&out)?;
        let total: f64 = text
            .lines()
            .find_map(|l| l.strip_prefix("totals: "))
            .context("no totals in the callgrind output")?
            .trim()
            .parse()?;
        totals.push(total);
    }
    Ok(Some((totals[1] - totals[0]) / 1000.0))
}

/// The built-in 980-run sweep on two worker threads and on one: wall time
/// and the scaling between them (each run on its own FMU instances; the
/// extracted FMUs are shared).
fn sweep_timings() -> Result<String> {
    let sweep = harness::sweep::Sweep::parse(harness::sweep::BUILTIN, "built-in sweep", None)?;
    let mut times = Vec::new();
    let mut runs = 0;
    for jobs in [2, 1] {
        eprintln!("bench: the built-in sweep on {jobs} worker thread(s)");
        let t0 = Instant::now();
        let rows = sweep.run_all(jobs, &AtomicU64::new(0))?;
        times.push(t0.elapsed().as_secs_f64());
        runs = rows.len();
    }
    let (two, one) = (times[0], times[1]);
    let check = |ok: bool| if ok { "met" } else { "NOT met" };
    Ok(format!(
        "\nThe built-in sweep ({runs} runs of 40 s at 1 ms, `harness sweep --builtin`):\n\n\
         | case | time | target |\n|---|---|---|\n\
         | 2 worker threads | {two:.1} s | ≤ 90 s: {} |\n\
         | 1 worker thread | {one:.1} s | |\n\
         | scaling 1 → 2 threads | {:.2}× | ≥ 1.8×: {} |\n",
        check(two <= 90.0),
        one / two,
        check(one / two >= 1.8)
    ))
}

/// K steps of Example 1 (NN) in one of the two setups, nothing else.
fn steps_only(which: &str, k: usize, dir: &Path) -> Result<()> {
    match which {
        "monolithic" => {
            let mut cl = ClosedLoop::new(
                paper_plant(),
                Controller::new(ControllerConfig::default()),
                Weights::init(10, 0.0, 1.0, 1),
            );
            let mut last = 0.0;
            cl.run(H, k, |_, x| last = x.control.tau[0]);
            std::hint::black_box(last);
        }
        "master" => {
            let mut s = example1(Some(vec!["controller.tau_R"]))?;
            s.stop_time = k as f64 * H;
            let mut sys = System::build(s, Verbosity::Quiet)?;
            let mut rec = Recorder::create(&dir.join("steps.csv"), &sys.columns())?;
            sys.run(&mut rec, &AtomicU64::new(0))
                .map_err(|e| anyhow!("{e}"))?;
            drop(rec);
            sys.finish()?;
        }
        other => anyhow::bail!("--steps-only {other}: monolithic or master"),
    }
    Ok(())
}

/// (b) The master; returns the recorded columns.
fn master(record: Option<Vec<&str>>, dir: &Path) -> Result<(f64, Results)> {
    let (dt, csv) = timed_run(example1(record)?, dir)?;
    Ok((dt, Results::read(&csv)?))
}

/// `System::run` of `s`, timed; the results file it wrote.
fn timed_run(s: Scenario, dir: &Path) -> Result<(f64, PathBuf)> {
    let mut sys = System::build(s, Verbosity::Quiet)?;
    let csv = dir.join("master.csv");
    let mut rec = Recorder::create(&csv, &sys.columns())?;
    let t0 = Instant::now();
    sys.run(&mut rec, &AtomicU64::new(0))
        .map_err(|e| anyhow!("{e}"))?;
    let dt = t0.elapsed().as_secs_f64();
    drop(rec);
    sys.finish()?;
    Ok((dt, csv))
}

const PLANT_OUTPUTS: [&str; 13] = [
    "x_M", "y_M", "theta", "dx_M", "dy_M", "dtheta", "dphi_R", "dphi_L", "x_P", "y_P", "slip_R",
    "slip_L", "slip_lat",
];

fn plant_vrs(archive: &FmuArchive) -> Vec<u32> {
    PLANT_OUTPUTS
        .iter()
        .map(|n| {
            archive
                .description
                .variable(n)
                .expect("plant output")
                .value_reference
        })
        .collect()
}

/// (e) One FMU (the plant) stepped through the master's `Slave`.
fn one_fmu_master(fmu: &Path) -> Result<(f64, f64)> {
    let archive = FmuArchive::open(fmu)?;
    let vrs = plant_vrs(&archive);
    let mut s = Slave::instantiate(archive, "plant", Verbosity::Quiet)?;
    s.setup_experiment(0.0, None)
        .map_err(|e| anyhow!("{e:?}"))?;
    s.enter_initialization_mode(0.0)
        .map_err(|e| anyhow!("{e:?}"))?;
    s.exit_initialization_mode(0.0)
        .map_err(|e| anyhow!("{e:?}"))?;
    s.set_real(&[0, 1], &[1.0, 0.8], 0.0)
        .map_err(|e| anyhow!("{e:?}"))?;
    let mut out = vec![0.0; vrs.len()];
    let t0 = Instant::now();
    for k in 0..STEPS {
        let t = k as f64 * H;
        s.do_step(t, H).map_err(|e| anyhow!("{e:?}"))?;
        s.get_real(&vrs, &mut out, t)
            .map_err(|e| anyhow!("{e:?}"))?;
    }
    let dt = t0.elapsed().as_secs_f64();
    Ok((dt, out[8]))
}

/// (f) The same calls on the raw symbols of the dlopen'ed library.
fn one_fmu_raw(fmu: &Path) -> Result<(f64, f64)> {
    use fmi_ctypes::*;
    let archive = FmuArchive::open(fmu)?;
    let vrs = plant_vrs(&archive);
    let so = archive.dir.join("binaries/linux64/wmr_plant.so");
    type Inst = unsafe extern "C" fn(
        fmi2String,
        i32,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        i32,
        i32,
    ) -> fmi2Component;
    type Simple = unsafe extern "C" fn(fmi2Component) -> i32;
    type Setup = unsafe extern "C" fn(fmi2Component, i32, f64, f64, i32, f64) -> i32;
    type Real = unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut f64) -> i32;
    type SetReal = unsafe extern "C" fn(fmi2Component, *const u32, usize, *const f64) -> i32;
    type Step = unsafe extern "C" fn(fmi2Component, f64, f64, i32) -> i32;
    type Free = unsafe extern "C" fn(fmi2Component);
    // SAFETY: the FMU's exported functions, resolved with their FMI 2.0 types, called with
    // live instances and arrays of the lengths passed.
    unsafe {
        let lib = libloading::Library::new(&so)?;
        let inst: Inst = *lib.get(b"fmi2Instantiate\0")?;
        let setup: Setup = *lib.get(b"fmi2SetupExperiment\0")?;
        let enter: Simple = *lib.get(b"fmi2EnterInitializationMode\0")?;
        let exit: Simple = *lib.get(b"fmi2ExitInitializationMode\0")?;
        let get: Real = *lib.get(b"fmi2GetReal\0")?;
        let set: SetReal = *lib.get(b"fmi2SetReal\0")?;
        let step: Step = *lib.get(b"fmi2DoStep\0")?;
        let free: Free = *lib.get(b"fmi2FreeInstance\0")?;
        let guid = std::ffi::CString::new(archive.description.guid.clone())?;
        let cb = fmi2CallbackFunctions {
            logger: None,
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: std::ptr::null_mut::<c_void>(),
        };
        let c = inst(
            c"raw".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            &cb,
            0,
            0,
        );
        if c.is_null() {
            bail!("raw fmi2Instantiate failed");
        }
        setup(c, 0, 0.0, 0.0, 0, 0.0);
        enter(c);
        exit(c);
        set(c, [0u32, 1].as_ptr(), 2, [1.0, 0.8].as_ptr());
        let mut out = vec![0.0; vrs.len()];
        let t0 = Instant::now();
        for k in 0..STEPS {
            let t = k as f64 * H;
            if step(c, t, H, 1) > 1 || get(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) > 1 {
                bail!("raw call failed at t = {t}");
            }
        }
        let dt = t0.elapsed().as_secs_f64();
        free(c);
        Ok((dt, out[8]))
    }
}

/// Where the time of (a) goes: each part alone, replaying the inputs it
/// saw in the closed loop (so the weights learn as they do there).
fn breakdown() -> Vec<(&'static str, f64)> {
    use wmr_model::controller::Measurement;
    let plant = paper_plant();
    let mut cl = ClosedLoop::new(
        paper_plant(),
        Controller::new(ControllerConfig::default()),
        Weights::init(10, 0.0, 1.0, 1),
    );
    let mut seen: Vec<(Measurement, wmr_model::nalgebra::Vector2<f64>)> = Vec::with_capacity(STEPS);
    cl.run(H, STEPS, |_, x| {
        seen.push((measurement(&x.plant), x.control.tau))
    });
    let t0 = Instant::now();
    let mut x = plant.initial_state();
    for (k, (_, tau)) in seen.iter().enumerate() {
        let u = Input {
            tau: *tau,
            ..Default::default()
        };
        x = plant.advance(k as f64 * H, H, &x, &u, 1e-4);
    }
    let plant_rk4 = t0.elapsed().as_secs_f64();
    let u = Input::default();
    let t0 = Instant::now();
    let mut acc = 0.0;
    for k in 0..STEPS {
        acc += plant.outputs(k as f64 * H, &x, &u).x_p;
    }
    let plant_out = t0.elapsed().as_secs_f64();
    std::hint::black_box((x, acc));
    let mut ctrl = Controller::new(ControllerConfig::default());
    let mut w = Weights::init(10, 0.0, 1.0, 1);
    let t0 = Instant::now();
    for (k, (m, _)) in seen.iter().enumerate() {
        ctrl.advance(k as f64 * H, H, m, &Target::default(), &mut w, 1e-4);
    }
    let nn_update = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let mut tau = 0.0;
    for (k, (m, _)) in seen.iter().enumerate() {
        tau += ctrl.evaluate(k as f64 * H, m, &Target::default(), &w).tau[0];
    }
    let nn_eval = t0.elapsed().as_secs_f64();
    std::hint::black_box(tau);
    vec![
        ("plant RK4 (10 substeps per step)", plant_rk4),
        ("plant outputs", plant_out),
        (
            "controller NN weight update (RK4, 10 substeps of 4 NN evaluations)",
            nn_update,
        ),
        ("controller law evaluation (outputs)", nn_eval),
    ]
}

/// Richardson estimate of the error of a substep size h: |y(h) − y(h/2)|·16/15
/// for a 4th-order method, on P after 40 s of the closed loop.
fn accuracy() -> Vec<(String, f64, f64)> {
    let run = |plant_h: f64, ctrl_h: f64| {
        let mut cl = ClosedLoop::new(
            paper_plant(),
            Controller::new(ControllerConfig::default()),
            Weights::init(10, 0.0, 1.0, 1),
        );
        cl.plant_substep = plant_h;
        cl.ctrl_substep = ctrl_h;
        let mut last = (0.0, 0.0, 0.0);
        cl.run(H, STEPS, |_, x| {
            last = (x.plant.x_p, x.plant.y_p, x.control.tau[0])
        });
        (last, cl.weights.w.norm())
    };
    let (base, wn) = run(1e-4, 1e-4);
    let (p2, wp) = run(5e-5, 1e-4);
    let (c2, wc) = run(1e-4, 5e-5);
    let d = |a: (f64, f64, f64), b: (f64, f64, f64)| ((a.0 - b.0).hypot(a.1 - b.1)) * 16.0 / 15.0;
    vec![
        (
            "solver_step = 1e-4 s (plant)".into(),
            d(base, p2),
            (wn - wp).abs() * 16.0 / 15.0,
        ),
        (
            "ctrl_substep = 1e-4 s (controller)".into(),
            d(base, c2),
            (wn - wc).abs() * 16.0 / 15.0,
        ),
    ]
}

fn python_tools(python: &Path, fmu_dir: &Path, ssp: &Path, n: usize) -> Result<(Stat, Stat)> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../python/bench_tools.py");
    let out = Command::new(python)
        .arg(&script)
        .arg(fmu_dir.join("wmr_plant.fmu"))
        .arg(fmu_dir.join("wmr_controller.fmu"))
        .arg(ssp)
        .arg(n.to_string())
        .output()
        .with_context(|| format!("cannot run {}", python.display()))?;
    if !out.status.success() {
        bail!(
            "bench_tools.py failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    #[derive(serde::Deserialize)]
    struct Py {
        fmpy: Vec<f64>,
        libcosim: Vec<f64>,
    }
    let py: Py = serde_json::from_slice(&out.stdout).context("reading bench_tools.py output")?;
    Ok((stat(py.fmpy), stat(py.libcosim)))
}

/// The Model Exchange section (python/bench_me.py): the plant alone and the
/// closed loop, the master's integrators and FMPy, time, right-hand sides
/// and error at several tolerances.
fn model_exchange(python: &Path, fmu_dir: &Path) -> Result<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let release = root.join("target/release");
    let bin = |name: &str| release.join(format!("{name}{}", std::env::consts::EXE_SUFFIX));
    let out = Command::new(python)
        .arg(root.join("python/bench_me.py"))
        .arg(bin("harness"))
        .arg(bin("continuous-reference"))
        .arg(fmu_dir)
        .output()
        .with_context(|| format!("cannot run {}", python.display()))?;
    if !out.status.success() {
        bail!(
            "bench_me.py failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(String::from_utf8(out.stdout)?)
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let n: usize = arg("--repeat")
        .map_or(Ok(5), |s| s.parse())
        .context("--repeat")?;
    let fmu_dir = PathBuf::from(arg("--fmu-dir").unwrap_or_else(|| "target/fmu".into()));
    let python = arg("--python").map(PathBuf::from);
    std::env::set_var("WMR_FMU_DIR", &fmu_dir);
    let dir = tempfile::tempdir()?;
    // `--steps-only monolithic|master K`: run K steps of Example 1 and exit,
    // for instruction counts under callgrind (see `instructions`).
    if let Some(which) = arg("--steps-only") {
        let k: usize = args
            .iter()
            .position(|a| a == "--steps-only")
            .and_then(|i| args.get(i + 2))
            .context("--steps-only WHICH K")?
            .parse()
            .context("--steps-only K")?;
        return steps_only(&which, k, dir.path());
    }

    eprintln!("bench: (a) monolithic ×{n}");
    let (a, taus) = repeat(n, monolithic)?;
    eprintln!("bench: (b) Rust master ×{n}");
    let (b, res) = repeat(n, || master(Some(vec!["controller.tau_R"]), dir.path()))?;
    let master_taus = &res.column("controller.tau_R").expect("recorded")[..STEPS];
    if master_taus != taus.as_slice() {
        let k = master_taus
            .iter()
            .zip(&taus)
            .position(|(x, y)| x != y)
            .unwrap_or(0);
        bail!(
            "(a) and (b) differ first at step {k}: {} vs {}",
            taus[k],
            master_taus[k]
        );
    }
    let (b_all, _) = repeat(n, || master(None, dir.path()))?;
    eprintln!("bench: (e)/(f) one FMU ×{n}");
    let plant_fmu = fmu_dir.join("wmr_plant.fmu");
    let (e, pe) = repeat(n, || one_fmu_master(&plant_fmu))?;
    let (f, pf) = repeat(n, || one_fmu_raw(&plant_fmu))?;
    if pe != pf {
        bail!("(e) and (f) differ: {pe} vs {pf}");
    }
    let tools = match &python {
        Some(py) => {
            eprintln!("bench: (c) FMPy and (d) libcosim ×{n} (Python)");
            let s = example1(None)?;
            let (archives, conns) = cosim_engine::system::resolved_connections(&s)?;
            let mds: Vec<_> = archives.iter().map(|a| &a.description).collect();
            let ssp = dir.path().join("example1-nn.ssp");
            cosim_engine::scenario::ssp::write_archive(&ssp, &s, &mds, &conns)?;
            Some(python_tools(py, &fmu_dir, &ssp, n)?)
        }
        None => None,
    };

    let rt = |s: &Stat| 40.0 / s.median;
    let sps = |s: &Stat| STEPS as f64 / s.median;
    let row = |name: &str, s: &Stat| {
        format!(
            "| {name} | {:.3} s ({:.3}–{:.3}) | {:.0} | {:.0}× |\n",
            s.median,
            s.min,
            s.max,
            sps(s),
            rt(s)
        )
    };
    let mut md = format!(
        "Example 1, NN law, 40 s at 1 ms ({STEPS} steps); median of {n} runs (min–max).\n\n\
         | case | time | steps/s | real-time factor |\n|---|---|---|---|\n"
    );
    md += &row("(a) monolithic (no FMI)", &a);
    md += &row("(b) Rust master, 2 FMUs, τ_R recorded every step", &b);
    md += &row(
        "(b') Rust master, all 33 outputs recorded every step",
        &b_all,
    );
    if let Some((c, d)) = &tools {
        md += &row("(c) FMPy FMU2Slave loop", c);
        md += &row("(d) libcosim (libcosimpy) on the exported SSP", d);
    }
    md += &row(
        "(e) one FMU: doStep + getReal through the master's Slave",
        &e,
    );
    md += &row("(f) one FMU: doStep + getReal on raw dlopen symbols", &f);
    eprintln!("bench: instruction counts (callgrind)");
    let ia = instructions("monolithic", &fmu_dir, dir.path())?;
    let ib = instructions("master", &fmu_dir, dir.path())?;
    let check = |ok: bool| if ok { "met" } else { "NOT met" };
    match (ia, ib) {
        (Some(ia), Some(ib)) => {
            md += &format!(
                "\nInstructions per 1 ms communication step (callgrind; the 2000-step run minus the \
                 1000-step run, over 1000):\n\n| case | instructions per step | target |\n|---|---|---|\n\
                 | (a) monolithic | {ia:.0} | ≤ 65 000: {} |\n\
                 | (b) Rust master, 2 FMUs | {ib:.0} | ≤ 65 000: {} |\n\
                 | the master's own share (b − a) | {:.0} | |\n",
                check(ia <= 65_000.0),
                check(ib <= 65_000.0),
                ib - ia
            );
        }
        _ => md += "\nInstruction counts skipped: valgrind is not installed.\n",
    }
    // The masters compared by what each adds per step beyond the model
    // (the same FMUs, the same model work). The Rust master's share is
    // taken from its instruction count at the monolithic loop's rate:
    // b − a in seconds is smaller than this machine's noise.
    let per_step = |x: f64| x / STEPS as f64 * 1e6;
    let ours = match (ia, ib) {
        (Some(ia), Some(ib)) => per_step(a.median) * (ib - ia) / ia,
        _ => per_step(b.median - a.median),
    };
    md += "\nWhat each master adds per step beyond the model (the same two FMUs):\n\n\
           | master | added per step | vs the Rust master |\n|---|---|---|\n";
    let _ = writeln!(
        md,
        "| Rust master (b − a: its instructions at the monolithic loop's rate) | {ours:.2} µs | 1× |"
    );
    if let Some((c, d)) = &tools {
        let (fc, fd) = (per_step(c.median - a.median), per_step(d.median - a.median));
        let _ = writeln!(
            md,
            "| FMPy FMU2Slave loop (c − a) | {fc:.2} µs | {:.0}× |",
            fc / ours
        );
        let _ = writeln!(
            md,
            "| libcosim on the exported SSP (d − a) | {fd:.2} µs | {:.0}× |",
            fd / ours
        );
    }
    md += "\n| ratio | value | target |\n|---|---|---|\n";
    // The cost of the FMI boundary in instructions (repeatable) where
    // callgrind counted them; in seconds it is within this machine's noise.
    let ba = b.median / a.median;
    match (ia, ib) {
        (Some(ia), Some(ib)) => {
            let _ = writeln!(
                md,
                "| b/a (cost of the FMI boundary, instructions) | {:.3} | ≤ 1.10: {} |",
                ib / ia,
                check(ib / ia <= 1.10)
            );
            let _ = writeln!(md, "| b/a in seconds (this run) | {ba:.3} | |");
        }
        _ => {
            let _ = writeln!(
                md,
                "| b/a (cost of the FMI boundary, seconds) | {ba:.3} | ≤ 1.10: {} |",
                check(ba <= 1.10)
            );
        }
    }
    let ef = e.median / f.median;
    let _ = writeln!(
        md,
        "| e/f (master's call path vs raw calls) | {ef:.3} | ≤ 3: {} |",
        check(ef <= 3.0)
    );
    md += "\n(a) and (b) produced identical torques at every step (checked).\n";
    let _ = writeln!(
        md,
        "\nPer step: the model math costs {:.1} µs (a); the Rust master adds {:.2} µs (b − a){}.",
        per_step(a.median),
        per_step(b.median - a.median),
        match &tools {
            Some((c, d)) => format!(
                ", FMPy's loop adds {:.2} µs (c − a) and libcosim {:.2} µs (d − a)",
                per_step(c.median - a.median),
                per_step(d.median - a.median)
            ),
            None => String::new(),
        }
    );

    md += "\nWhere the time goes (each part alone, 40 000 times):\n\n| part | time |\n|---|---|\n";
    let parts = breakdown();
    for (name, t) in &parts {
        let _ = writeln!(md, "| {name} | {t:.3} s |");
    }
    let sum: f64 = parts.iter().map(|p| p.1).sum();
    let _ = writeln!(
        md,
        "| FMI calls, exchange and master loop (b − a) | {:.3} s |",
        b.median - a.median
    );
    let _ = writeln!(
        md,
        "| recording 33 columns every step (b' − b) | {:.3} s |",
        b_all.median - b.median
    );
    let _ = writeln!(
        md,
        "| sum of the model parts vs (a) | {sum:.3} s vs {:.3} s |",
        a.median
    );

    md += "\nAccuracy of the substeps (Richardson: |y(h) − y(h/2)| · 16/15 after 40 s of Example 1):\n\n\
           | substep | error of P [m] | error of ‖Ŵ‖ |\n|---|---|---|\n";
    for (name, ep, ew) in accuracy() {
        let _ = writeln!(md, "| {name} | {ep:.2e} | {ew:.2e} |");
    }
    if tools.is_none() {
        md += "\n(c) and (d) were skipped: no --python given.\n";
    }
    if let Some(py) = &python {
        eprintln!("bench: Model Exchange, the master's integrators and FMPy (Python)");
        md += &model_exchange(py, &fmu_dir)?;
    }
    eprintln!("bench: Jacobi vs Gauss–Seidel ×{n}");
    let example1 = harness::builtin::get("example1-nn").expect("built-in");
    md += &algorithms::section(n, example1, dir.path())?;
    if args.iter().any(|a| a == "--no-sweep") {
        md += "\nThe sweep timings were skipped (--no-sweep).\n";
    } else {
        md += &sweep_timings()?;
    }
    println!("{md}");
    let out = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench");
    std::fs::create_dir_all(&out)?;
    std::fs::write(out.join("report.md"), &md)?;
    eprintln!("bench: wrote {}", out.join("report.md").display());
    Ok(())
}
