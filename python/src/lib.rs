//! The `wmr_fmu` package's native module: the co-simulation engine run
//! in-process from Python (`wmr_fmu/__init__.py` is the user's side and
//! documents the functions). A run happens on a thread of its own while
//! the caller's thread waits without the GIL, looking for signals every
//! 50 ms: two Python threads run two simulations at once, and Ctrl-C
//! stops a run after its running step with the rows so far kept.
//! Errors arrive as the package's exceptions with the engine's messages.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use cosim_engine::{
    Ending, Endpoint, Error, Overrides, Results, RunError, Scenario, Summary, System, Verbosity,
};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};

create_exception!(
    _native,
    WmrFmuError,
    PyException,
    "Every error of the wmr_fmu package."
);
create_exception!(
    _native,
    ScenarioError,
    WmrFmuError,
    "A scenario is not valid or does not fit the FMUs it names."
);
create_exception!(
    _native,
    FmuError,
    WmrFmuError,
    "An FMU cannot be used, or one of its calls failed while the system was built."
);
create_exception!(
    _native,
    SimulationError,
    WmrFmuError,
    "The run failed (an FMU call, the integrator, an algebraic loop); `.result` holds the rows computed before."
);

/// What kind of error the engine's is, looking through its contexts.
#[derive(Clone, Copy)]
enum Kind {
    Scenario,
    Fmu,
    Other,
}

fn kind_of(e: &Error) -> Kind {
    match e {
        Error::Scenario(_) | Error::Plan(_) => Kind::Scenario,
        Error::Fmu(_) | Error::Call(_) | Error::Zip(_) => Kind::Fmu,
        Error::Context { source, .. } if source.is::<zip::result::ZipError>() => Kind::Fmu,
        Error::Context { source, .. } => {
            source.downcast_ref::<Error>().map_or(Kind::Other, kind_of)
        }
        _ => Kind::Other,
    }
}

/// The engine's error as the package's exception, with the engine's
/// message and its causes.
fn engine_error(e: &Error) -> PyErr {
    let text = e.report();
    match kind_of(e) {
        Kind::Scenario => ScenarioError::new_err(text),
        Kind::Fmu => FmuError::new_err(text),
        Kind::Other => WmrFmuError::new_err(text),
    }
}

/// What the run's thread hands back: only plain data crosses threads (the
/// system, with its FMU instances, lives and dies on that thread).
struct Done {
    results: Option<Results>,
    outcome: Result<Summary, RunError>,
    events: Vec<(f64, &'static str)>,
    notes: Vec<String>,
    /// What the FMUs logged (each instance's last lines, kept by the
    /// engine).
    log: Vec<String>,
    finish: Result<(), Error>,
}

/// Build and run `scenario` on this thread, the results kept in memory.
fn execute(
    scenario: Scenario,
    verbosity: Verbosity,
    interrupt: Arc<AtomicBool>,
    counter: &AtomicU64,
    total: &AtomicU64,
) -> Result<Done, Error> {
    let mut notes = scenario.notes.clone();
    let mut system = System::build(scenario, verbosity)?;
    notes.extend(system.notes.iter().cloned());
    system.interrupt = interrupt;
    total.store(system.timeline.steps, Ordering::Relaxed);
    let mut rec = system.memory_recorder();
    let outcome = system.run(&mut rec, counter);
    let results = rec.take_results();
    drop(rec);
    let events = system
        .groups
        .iter()
        .flat_map(|g| g.events().iter().map(|e| (e.time, e.kind)))
        .collect();
    let log = system.slaves.iter().flat_map(|s| s.log_tail()).collect();
    let finish = match outcome {
        Ok(_) => system.finish(),
        Err(_) => Ok(()),
    };
    Ok(Done {
        results,
        outcome,
        events,
        notes,
        log,
        finish,
    })
}

/// Run a scenario and return its results as a dict (`names`, `units`,
/// `columns` as bytes of native f64 or lists of str, `summary`, `events`,
/// `notes`, `log`, `metrics`, `interrupted`). `text` is a scenario's TOML (with
/// `base`, the folder its relative paths start from); otherwise `path`
/// (one FMU's with its `interface` and `inputs` table, as `harness run`'s
/// `--interface` and `--input`). `grid_steps`: each step's size as FMPy
/// computes it ([`Scenario::grid_steps`]). `debug_logging`: the FMUs'
/// debug logging on and every message printed, as `harness run -v`
/// (otherwise their warnings and errors are printed, as `harness run`
/// prints them; every message is in `log` either way).
#[pyfunction]
#[pyo3(signature = (path=None, text=None, base=None, origin="scenario", overrides=None, record=None, progress=None, interface=None, inputs=None, grid_steps=false, debug_logging=false))]
#[allow(clippy::too_many_arguments)]
fn run(
    py: Python<'_>,
    path: Option<PathBuf>,
    text: Option<&str>,
    base: Option<PathBuf>,
    origin: &str,
    overrides: Option<&Bound<'_, PyDict>>,
    record: Option<Vec<String>>,
    progress: Option<Bound<'_, PyAny>>,
    interface: Option<&str>,
    inputs: Option<PathBuf>,
    grid_steps: bool,
    debug_logging: bool,
) -> PyResult<Py<PyDict>> {
    let ov = overrides_of(overrides)?;
    let mut scenario = match (path, text) {
        (Some(p), None) => {
            let one_fmu = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("fmu"))
                || p.join("modelDescription.xml").is_file();
            if one_fmu {
                Scenario::of_fmu(&p, interface, inputs.as_deref(), &ov)
            } else if interface.is_some() || inputs.is_some() {
                return Err(ScenarioError::new_err(
                    "an interface and an input table are a single FMU's; a scenario gives each \
                     instance its own",
                ));
            } else {
                Scenario::load(&p, &ov)
            }
        }
        (None, Some(t)) => Scenario::parse(t, origin, base.as_deref(), &ov),
        _ => return Err(ScenarioError::new_err("give a scenario's path or its text")),
    }
    .map_err(|e| engine_error(&e))?;
    if let Some(names) = record {
        let ends = names
            .iter()
            .map(|n| Endpoint::parse(n))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| engine_error(&e))?;
        scenario.record = Some(ends);
    }
    scenario.grid_steps = grid_steps;
    let metrics_spec = scenario.metrics.clone();
    let interrupt = Arc::new(AtomicBool::new(false));
    let (counter, total) = (AtomicU64::new(0), AtomicU64::new(0));
    let mut interrupted_by = None;
    let done = std::thread::scope(|s| {
        let flag = interrupt.clone();
        // As `harness run`: the FMUs' warnings and errors printed (as
        // FMPy's logger prints them), everything with debug logging.
        let verbosity = if debug_logging {
            Verbosity::Debug
        } else {
            Verbosity::Normal
        };
        let (done, steps) = (&counter, &total);
        let worker = s.spawn(move || execute(scenario, verbosity, flag, done, steps));
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
            if let Err(e) = py.check_signals() {
                // Stop after the running step; the rows so far are kept.
                interrupt.store(true, Ordering::Relaxed);
                interrupted_by.get_or_insert(e);
            }
            if let Some(cb) = &progress {
                let done = (
                    counter.load(Ordering::Relaxed),
                    total.load(Ordering::Relaxed),
                );
                if let Err(e) = cb.call1(done) {
                    interrupt.store(true, Ordering::Relaxed);
                    interrupted_by.get_or_insert(e);
                }
            }
        }
        worker.join()
    })
    .map_err(|_| WmrFmuError::new_err("the run's thread panicked"))?;
    let done = match (done, interrupted_by.take()) {
        (Ok(d), i) => {
            interrupted_by = i;
            d
        }
        (Err(e), _) => return Err(engine_error(&e)),
    };
    let out = PyDict::new(py);
    if let Some(r) = &done.results {
        put_results(py, &out, r)?;
    }
    out.set_item("events", &done.events)?;
    out.set_item("notes", &done.notes)?;
    out.set_item("log", &done.log)?;
    let summary = match &done.outcome {
        Ok(s) => {
            let d = PyDict::new(py);
            d.set_item("steps", s.steps)?;
            d.set_item("rows", s.rows)?;
            d.set_item("end_time", s.end_time)?;
            d.set_item(
                "ending",
                match &s.ending {
                    Ending::Completed => "completed".to_string(),
                    Ending::Interrupted => "interrupted".to_string(),
                    Ending::Terminated { instance, how } => {
                        format!("terminated by {instance} ({how})")
                    }
                },
            )?;
            Some(d)
        }
        Err(_) => None,
    };
    out.set_item("summary", summary)?;
    let metrics = match (&done.results, &metrics_spec, &done.outcome) {
        (Some(r), Some(spec), Ok(_)) => Some(harness::metrics::Metrics::compute(r, spec)),
        (Some(r), None, Ok(_)) => harness::metrics::Metrics::by_default(r).transpose(),
        _ => None,
    };
    match metrics {
        Some(Ok(m)) => {
            let d = PyDict::new(py);
            d.set_item("final_error", m.final_error)?;
            d.set_item("max_error_after_5s", m.max_error_after_5s)?;
            d.set_item("rms_error_after_10s", m.rms_error_after_10s)?;
            d.set_item("max_abs_torque", m.max_abs_torque)?;
            d.set_item("finals", m.finals)?;
            out.set_item("metrics", d)?;
        }
        Some(Err(e)) => return Err(ScenarioError::new_err(format!("{e:#}"))),
        None => out.set_item("metrics", py.None())?,
    }
    out.set_item("interrupted", interrupted_by.is_some())?;
    if let Some(e) = interrupted_by {
        // The caller's KeyboardInterrupt (or the progress callback's
        // error), with the rows so far on it.
        e.value(py).setattr("result", &out)?;
        return Err(e);
    }
    if let Err(e) = &done.outcome {
        let err = SimulationError::new_err(e.to_string());
        err.value(py).setattr("result", &out)?;
        return Err(err);
    }
    done.finish.map_err(|e| engine_error(&e))?;
    Ok(out.unbind())
}

/// The keyword overrides (`stop_time`, `step`, `set`, …) as the engine's.
fn overrides_of(d: Option<&Bound<'_, PyDict>>) -> PyResult<Overrides> {
    let mut ov = Overrides::default();
    let Some(d) = d else { return Ok(ov) };
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        if v.is_none() {
            continue;
        }
        match key.as_str() {
            "start_time" => ov.start_time = Some(v.extract()?),
            "stop_time" => ov.stop_time = Some(v.extract()?),
            "step" => ov.step = Some(v.extract()?),
            "record_interval" => ov.record_interval = Some(v.extract()?),
            "set" => ov.set = v.extract()?,
            "solver" => ov.solver = Some(v.extract()?),
            "rtol" => ov.rtol = Some(v.extract()?),
            "atol" => ov.atol = Some(v.extract()?),
            "max_step" => ov.max_step = Some(v.extract()?),
            "input_extrapolation" => ov.input_extrapolation = Some(v.extract()?),
            other => return Err(ScenarioError::new_err(format!("no override {other:?}"))),
        }
    }
    Ok(ov)
}

/// The recorded columns into `out`: names, units, and each column as the
/// bytes of its native-endian f64 values (numpy reads them without a
/// copy per value) or, for text columns, a list of str.
fn put_results(py: Python<'_>, out: &Bound<'_, PyDict>, r: &Results) -> PyResult<()> {
    out.set_item("names", &r.names)?;
    out.set_item("units", &r.units)?;
    let cols = PyList::empty(py);
    for (c, col) in r.columns.iter().enumerate() {
        match &r.texts[c] {
            Some(t) => cols.append(t)?,
            None => {
                let bytes: Vec<u8> = col.iter().flat_map(|x| x.to_ne_bytes()).collect();
                cols.append(PyBytes::new(py, &bytes))?;
            }
        }
    }
    out.set_item("columns", cols)
}

/// The instance name of an FMU run alone (`instance.variable` columns).
#[pyfunction]
fn fmu_instance_name(path: PathBuf) -> String {
    Scenario::instance_name_of(&path)
}

/// A built-in scenario's TOML text (`harness list-builtins`), or None.
#[pyfunction]
fn builtin_text(name: &str) -> Option<&'static str> {
    harness::builtin::get(name)
}

/// The built-in scenarios' names.
#[pyfunction]
fn builtin_names() -> Vec<&'static str> {
    harness::builtin::BUILTINS.iter().map(|(n, _)| *n).collect()
}

/// A scenario dict (as `json.dumps` wrote it) as TOML text.
#[pyfunction]
fn toml_of_json(json: &str) -> PyResult<String> {
    let v: toml::Value = serde_json::from_str(json)
        .map_err(|e| ScenarioError::new_err(format!("scenario dict: {e}")))?;
    toml::to_string(&v).map_err(|e| ScenarioError::new_err(format!("scenario dict: {e}")))
}

/// Write a scenario (its TOML text, relative paths from `base`) as an SSP
/// archive at `out`, as `harness export-ssp` does.
#[pyfunction]
#[pyo3(signature = (text, base, out))]
fn export_ssp(py: Python<'_>, text: &str, base: Option<PathBuf>, out: PathBuf) -> PyResult<()> {
    py.detach(|| {
        let s = Scenario::parse(text, "scenario", base.as_deref(), &Overrides::default())?;
        let (archives, connections) = cosim_engine::system::resolved_connections(&s)?;
        let mds: Vec<_> = archives.iter().map(|a| &a.description).collect();
        cosim_engine::scenario::ssp::write_archive(&out, &s, &mds, &connections)
    })
    .map_err(|e| engine_error(&e))
}

/// Run a sweep (its TOML text, as `harness sweep` reads it; a relative
/// base from `dir`) on `workers` threads (0: every core) without the GIL:
/// the parameter names, then one row per run of the parameters' values,
/// the metrics and the failure's message (empty for a run that worked).
#[pyfunction]
#[pyo3(signature = (text, dir, workers))]
fn sweep(
    py: Python<'_>,
    text: &str,
    dir: Option<PathBuf>,
    workers: usize,
) -> PyResult<(Vec<String>, Vec<String>, Vec<SweepRow>)> {
    let sw = harness::sweep::Sweep::parse(text, "sweep", dir.as_deref())
        .map_err(|e| ScenarioError::new_err(format!("{e:#}")))?;
    let done = AtomicU64::new(0);
    let rows = py
        .detach(|| sw.run_all(workers, &done))
        .map_err(|e| ScenarioError::new_err(format!("{e:#}")))?;
    let finals: Vec<String> = rows
        .iter()
        .find_map(|r| r.outcome.as_ref().ok())
        .map(|m| m.finals.iter().map(|(n, _)| n.clone()).collect())
        .unwrap_or_default();
    let out = rows
        .iter()
        .map(|r| {
            let params = r.run.sets.iter().map(|(_, v)| value_of(v)).collect();
            match &r.outcome {
                Ok(m) => {
                    let mut ms = vec![
                        m.final_error,
                        m.max_error_after_5s,
                        m.rms_error_after_10s,
                        m.max_abs_torque,
                    ];
                    ms.extend(m.finals.iter().map(|(_, v)| *v));
                    (params, ms, String::new())
                }
                Err(e) => (params, vec![f64::NAN; 4 + finals.len()], e.clone()),
            }
        })
        .collect();
    Ok((sw.parameter_names(), finals, out))
}

/// A sweep file (`path`, or None for the built-in sweep) for a
/// distributed sweep: its number of runs and its CSV header, as
/// `harness sweep --count` and `--header` print them.
#[pyfunction]
#[pyo3(signature = (path=None))]
fn sweep_file_plan(path: Option<PathBuf>) -> PyResult<(usize, String)> {
    let sw = sweep_file(path.as_deref())?;
    Ok((sw.runs().len(), sw.header()))
}

/// Run `index` of a sweep file (None: the built-in sweep) in this process,
/// without the GIL: its CSV row, as `harness sweep --run K` prints it.
#[pyfunction]
#[pyo3(signature = (path, index))]
fn sweep_file_run(py: Python<'_>, path: Option<PathBuf>, index: usize) -> PyResult<String> {
    let sw = sweep_file(path.as_deref())?;
    let runs = sw.runs();
    let run = runs.get(index).ok_or_else(|| {
        ScenarioError::new_err(format!("run {index}: the sweep has {} runs", runs.len()))
    })?;
    Ok(py.detach(|| sw.row_text(&sw.execute(run))))
}

fn sweep_file(path: Option<&std::path::Path>) -> PyResult<harness::sweep::Sweep> {
    match path {
        Some(p) => harness::sweep::Sweep::load(p),
        None => harness::sweep::Sweep::parse(harness::sweep::BUILTIN, "built-in sweep", None),
    }
    .map_err(|e| ScenarioError::new_err(format!("{e:#}")))
}

/// A sweep's row: parameter values, metrics, the failure (or "").
type SweepRow = (Vec<SweepValue>, Vec<f64>, String);

/// A swept parameter's value as Python takes it.
#[derive(IntoPyObject)]
enum SweepValue {
    Float(f64),
    Text(String),
}

fn value_of(v: &cosim_engine::Value) -> SweepValue {
    use cosim_engine::Value as V;
    match v {
        V::Bool(b) => SweepValue::Float(f64::from(u8::from(*b))),
        V::Int(i) => SweepValue::Float(*i as f64),
        V::Float(x) => SweepValue::Float(*x),
        V::Text(t) => SweepValue::Text(t.clone()),
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_text, m)?)?;
    m.add_function(wrap_pyfunction!(fmu_instance_name, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_names, m)?)?;
    m.add_function(wrap_pyfunction!(toml_of_json, m)?)?;
    m.add_function(wrap_pyfunction!(export_ssp, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_file_plan, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_file_run, m)?)?;
    m.add("WmrFmuError", py.get_type::<WmrFmuError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("FmuError", py.get_type::<FmuError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    Ok(())
}
