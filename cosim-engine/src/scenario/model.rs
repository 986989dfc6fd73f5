//! Scenario files (TOML): which FMUs, their parameters, the connections,
//! the experiment, what to record. Parsing is strict — unknown keys and
//! wrong types are errors that name the key and line.
//!
//! ```toml
//! name = "example1-nn"
//! stop_time = 40.0
//! step = 0.001
//! record_interval = 0.01      # optional, default: every step
//! auto_connect = true         # outputs to inputs of the same name
//! connections = ["ctrl.tau_R -> plant.tau_R"]   # explicit, with any names
//! record = ["ctrl.pos_error"] # optional, default: all outputs
//! algorithm = "jacobi"        # optional, default "gauss_seidel"
//! input_extrapolation = "linear" # optional, default "hold": inputs ramp
//!                             # with their sources' output derivatives
//! step_control = { tol = 1e-4 } # optional: error-controlled steps (`step`
//!                             # is the first; min_step, max_step)
//!
//! [[instance]]
//! name = "plant"
//! fmu = "wmr_plant.fmu"       # relative to this file, else the FMU search path
//! parameters = { slip_profile = 1 }
//! direct_feedthrough = false  # optional: override a ModelStructure that
//!                             # declares no dependencies (true: every
//!                             # output on every input)
//! step_multiple = 5           # optional multi-rate: a step every 5 base steps
//!
//! [loops]                     # optional: how algebraic loops are solved
//! method = "newton"           # or "fixed_point"; tolerance, max_iterations,
//!                             # relaxation
//! ```
//!
//! Over 1000 lines with its unit tests (about 800 of code): one cohesive thing, the
//! neutral scenario model both readers produce.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{error, fail, Context, Result};
use crate::fmu::slave::Interface;
use serde::Deserialize;

use crate::loops::{LoopMethod, LoopSettings};

/// A parameter or start value as written in the scenario.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Float(f64),
    Text(String),
}

impl Value {
    /// `--set` values: integer, float, bool, else text.
    pub fn parse(s: &str) -> Value {
        if let Ok(i) = s.parse::<i64>() {
            Value::Int(i)
        } else if let Ok(f) = s.parse::<f64>() {
            Value::Float(f)
        } else if let Ok(b) = s.parse::<bool>() {
            Value::Bool(b)
        } else {
            Value::Text(s.to_string())
        }
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(i) => write!(f, "{i}"),
            Value::Float(x) => write!(f, "{x}"),
            Value::Text(s) => write!(f, "{s:?}"),
        }
    }
}

/// `[[instance]]`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstanceSpec {
    pub name: String,
    pub fmu: String,
    #[serde(default)]
    pub parameters: BTreeMap<String, Value>,
    /// `false` asserts that no output depends directly on an input, for
    /// FMUs whose ModelStructure omits dependencies (FMI then means "may
    /// depend on all inputs", e.g. pythonfmu's); `true` takes every output
    /// to depend on every input (an FMU as such exporters describe it).
    /// Default: as declared.
    pub direct_feedthrough: Option<bool>,
    /// `"cs"` or `"me"`: which interface of an FMU that has both (default:
    /// Co-Simulation where present).
    pub interface: Option<String>,
    /// Input signals for this instance's inputs: a CSV file (relative to
    /// the scenario), `time` then one column per input (see `signals`).
    pub inputs: Option<String>,
    /// Multi-rate: a Co-Simulation instance steps every `step_multiple`
    /// base steps over that many steps at once (libcosim's decimation
    /// factor); its inputs hold between its steps. Default 1.
    pub step_multiple: Option<u64>,
}

/// `[metrics]`: which recorded columns the report's metrics use.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// The tracking error ‖P − D‖, e.g. "controller.pos_error".
    pub error: String,
    /// The torque columns, e.g. ["controller.tau_R", "controller.tau_L"].
    #[serde(default)]
    pub torques: Vec<String>,
    /// Weight norms to report at the final time.
    #[serde(default)]
    pub finals: Vec<String>,
}

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub name: Option<String>,
    pub description: Option<String>,
    /// Start, stop and step default to the first FMU's DefaultExperiment
    /// that gives them (start: 0).
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub step: Option<f64>,
    pub record_interval: Option<f64>,
    #[serde(default)]
    pub auto_connect: bool,
    #[serde(rename = "instance")]
    pub instances: Vec<InstanceSpec>,
    #[serde(default)]
    pub connections: Vec<ConnectionSpec>,
    pub record: Option<Vec<String>>,
    pub metrics: Option<MetricsSpec>,
    /// The Model Exchange integrator: `"bdf"` (default), `"esdirk34"`,
    /// `"tr_bdf2"` or `"tsit45"`.
    pub solver: Option<String>,
    /// Relative tolerance (default: the ME FMUs' DefaultExperiment
    /// tolerance, else 1e-6).
    pub rtol: Option<f64>,
    /// Absolute tolerance, multiplied by each state's nominal value
    /// (default: rtol).
    pub atol: Option<f64>,
    /// Largest integrator step in seconds (default: none).
    pub max_step: Option<f64>,
    /// How algebraic loops are solved (default: Newton, tolerance 1e-10).
    pub loops: Option<LoopsSpec>,
    /// The co-simulation algorithm: `"gauss_seidel"` (default) or
    /// `"jacobi"`.
    pub algorithm: Option<String>,
    /// `"hold"` (default) or `"linear"` ([`Extrapolation`]).
    pub input_extrapolation: Option<String>,
    /// Error-controlled communication steps ([`StepControl`]).
    pub step_control: Option<StepControlSpec>,
}

/// `step_control = { tol = …, min_step = …, max_step = … }`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepControlSpec {
    pub tol: f64,
    pub min_step: Option<f64>,
    pub max_step: Option<f64>,
}

/// Error-controlled communication steps: after a step the master compares
/// every coupling output (a Real output that feeds an input) with what its
/// input assumed over the step — the value held at the step's start, or
/// its ramp with input extrapolation — and rejects the step, rolls every
/// instance back (FMU states) and retries smaller when the scaled
/// difference |y − ŷ| / (1 + |y|) exceeds `tol`; the next step follows from
/// it (a first-order estimate when held, second-order when ramped).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepControl {
    pub tol: f64,
    /// The smallest step: one that still misses `tol` there is accepted
    /// and counted (default: the first step / 1000).
    pub min_step: f64,
    /// The largest step (default: the recording interval, on whose points
    /// the steps land).
    pub max_step: f64,
}

/// What a Co-Simulation input does between communication points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Extrapolation {
    /// Held at the value set (zero-order hold).
    #[default]
    Hold,
    /// A ramp: where the source FMU gives output derivatives
    /// (`maxOutputDerivativeOrder` ≥ 1) and the target interpolates its
    /// inputs (FMI 2.0 `canInterpolateInputs`), the master passes the
    /// output's first derivative as the input's (`fmi2GetRealOutputDerivatives`
    /// → `fmi2SetRealInputDerivatives`); other connections hold.
    Linear,
}

impl Extrapolation {
    pub fn name(self) -> &'static str {
        match self {
            Extrapolation::Hold => "hold",
            Extrapolation::Linear => "linear",
        }
    }

    /// From the scenario's or the command line's text.
    pub fn parse(s: &str) -> std::result::Result<Extrapolation, String> {
        match s {
            "hold" => Ok(Extrapolation::Hold),
            "linear" => Ok(Extrapolation::Linear),
            other => Err(format!(
                "input_extrapolation {other:?} is not \"hold\" or \"linear\""
            )),
        }
    }
}

/// The order of a communication point's exchange and steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Algorithm {
    /// Outputs read in dependency order, each after the inputs it depends
    /// on are set; instances step one after another.
    #[default]
    GaussSeidel,
    /// After the start: every output read before any input is set, then
    /// all inputs set and every instance stepped, in parallel.
    Jacobi,
}

impl Algorithm {
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::GaussSeidel => "gauss_seidel",
            Algorithm::Jacobi => "jacobi",
        }
    }
}

/// `[loops]`: how the master solves algebraic loops ([`LoopSettings`]).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopsSpec {
    pub tolerance: Option<f64>,
    pub max_iterations: Option<u32>,
    /// `"newton"` (default; the fixed point as fallback) or `"fixed_point"`.
    pub method: Option<String>,
    /// The fixed point's step in (0, 1] (default 0.5).
    pub relaxation: Option<f64>,
}

/// A connection as written: `"a.y -> b.u"`, or a table that adds a
/// transformation: `{ from = "a.y", to = "b.u", gain = 2.0, offset = 0.5,
/// convert_units = true }` (input = gain · output + offset, after the unit
/// conversion; SSP's LinearTransformation and UnitConversion), and
/// `convert_type = true` to let an FMI 3.0 output feed an input of a wider
/// type.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ConnectionSpec {
    Text(String),
    Table(ConnectionTable),
}

/// The table form of a connection.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConnectionTable {
    pub from: String,
    pub to: String,
    pub gain: Option<f64>,
    pub offset: Option<f64>,
    #[serde(default)]
    pub convert_units: bool,
    #[serde(default)]
    pub convert_type: bool,
}

/// What a connection does to the value on its way (Real connections only).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Transform {
    pub gain: Option<f64>,
    pub offset: Option<f64>,
    /// Convert from the output's unit to the input's (both declared by the
    /// FMUs, of the same dimension): a lossless scale and offset.
    pub convert_units: bool,
    /// Let an FMI 3.0 output feed an input of a wider type (Float32 into
    /// Float64, Int8 into Int32 …): no value changes.
    pub convert_type: bool,
}

impl Transform {
    pub fn is_identity(&self) -> bool {
        self.gain.is_none() && self.offset.is_none() && !self.convert_units
    }
}

/// `instance.variable` as written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Endpoint {
    pub instance: String,
    pub variable: String,
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.instance, self.variable)
    }
}

impl Endpoint {
    /// Split at the first dot: instance names have none, variable names may.
    pub fn parse(s: &str) -> Result<Endpoint> {
        let (i, v) = s
            .trim()
            .split_once('.')
            .ok_or_else(|| error!(Scenario, "{s:?} is not of the form instance.variable"))?;
        if i.is_empty() || v.is_empty() {
            fail!(Scenario, "{s:?} is not of the form instance.variable");
        }
        Ok(Endpoint {
            instance: i.to_string(),
            variable: v.to_string(),
        })
    }
}

/// A scenario after parsing and the checks that need no FMU.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub description: Option<String>,
    pub start_time: f64,
    pub stop_time: f64,
    pub step: f64,
    pub record_interval: Option<f64>,
    pub auto_connect: bool,
    pub instances: Vec<InstanceSpec>,
    /// Where each instance's FMU was found.
    pub fmu_paths: Vec<PathBuf>,
    /// Where each instance's input signals are, if it has any.
    pub input_paths: Vec<Option<PathBuf>>,
    pub connections: Vec<(Endpoint, Endpoint)>,
    /// Per connection (in the same order), what it does to the value.
    pub transforms: Vec<Transform>,
    pub record: Option<Vec<Endpoint>>,
    pub metrics: Option<MetricsSpec>,
    /// The integrator of the Model Exchange instances.
    pub solver: SolverOptions,
    /// How algebraic loops are solved.
    pub loops: LoopSettings,
    pub algorithm: Algorithm,
    pub input_extrapolation: Extrapolation,
    pub step_control: Option<StepControl>,
    /// Keeps an extracted `.ssp` alive while its FMUs are in use.
    pub extracted: Option<std::sync::Arc<tempfile::TempDir>>,
    /// What was taken from the FMUs rather than the file (for the log).
    pub notes: Vec<String>,
    /// SHA-256 of the scenario's source (the TOML text, or the SSD), for
    /// the reports' provenance.
    pub digest: String,
    /// The command-line overrides applied to the source, as given.
    pub overrides: Vec<String>,
    /// How each fixed step's size is computed: the step itself (false, the
    /// master's), or the difference of the grid's times t_{k+1} − t_k,
    /// which is what FMPy's `simulate_fmu` passes to doStep (the two differ
    /// in the last bits; the Python package's `simulate_fmu` sets it).
    pub grid_steps: bool,
}

/// The integration methods of Model Exchange instances (diffsol's).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Variable-order BDF (1–5), for stiff systems; the default.
    Bdf,
    /// Singly diagonally implicit Runge–Kutta, order 3(4), L-stable.
    Esdirk34,
    /// TR-BDF2, order 2(3), L-stable.
    TrBdf2,
    /// Tsitouras 5(4), explicit (a Dormand–Prince-like pair).
    Tsit45,
}

impl Method {
    pub const NAMES: &'static str = "\"bdf\", \"esdirk34\", \"tr_bdf2\", \"tsit45\"";

    pub fn parse(s: &str) -> Option<Method> {
        Some(match s {
            "bdf" => Method::Bdf,
            "esdirk34" => Method::Esdirk34,
            "tr_bdf2" => Method::TrBdf2,
            "tsit45" => Method::Tsit45,
            _ => return None,
        })
    }

    pub fn name(self) -> &'static str {
        match self {
            Method::Bdf => "bdf",
            Method::Esdirk34 => "esdirk34",
            Method::TrBdf2 => "tr_bdf2",
            Method::Tsit45 => "tsit45",
        }
    }

    /// Whether the method is explicit (and so unsuited to stiff systems).
    pub fn is_explicit(self) -> bool {
        self == Method::Tsit45
    }
}

/// The solver keys as given (file, then command line); the defaults that
/// depend on the FMUs are filled in when the system is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverOptions {
    pub method: Method,
    /// Whether a solver was named (file or command line), not defaulted.
    pub method_given: bool,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    pub max_step: Option<f64>,
}

impl SolverOptions {
    /// The settings that were given (file or command line), as text.
    pub fn given(&self) -> Vec<String> {
        [
            self.method_given
                .then(|| format!("solver {}", self.method.name())),
            self.rtol.map(|r| format!("rtol {r:e}")),
            self.atol.map(|a| format!("atol {a:e}")),
            self.max_step.map(|h| format!("max_step {h}")),
        ]
        .into_iter()
        .flatten()
        .collect()
    }
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            method: Method::Bdf,
            method_given: false,
            rtol: None,
            atol: None,
            max_step: None,
        }
    }
}

/// SHA-256 of a text, in hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Overrides from the command line.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub step: Option<f64>,
    pub record_interval: Option<f64>,
    /// `instance.variable=value`.
    pub set: Vec<String>,
    pub solver: Option<String>,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    pub max_step: Option<f64>,
    pub input_extrapolation: Option<String>,
}

/// Folders searched for an FMU named by a relative path that is not found
/// next to the scenario: `$WMR_FMU_DIR`, `<exe>/../fmu` (target/fmu next to
/// target/release/harness), `./target/fmu`.
pub fn fmu_search_path() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(d) = std::env::var_os("WMR_FMU_DIR") {
        dirs.push(PathBuf::from(d));
    }
    if let Ok(exe) = std::env::current_exe() {
        if let Some(p) = exe.parent().and_then(Path::parent) {
            dirs.push(p.join("fmu"));
        }
    }
    dirs.push(PathBuf::from("target/fmu"));
    dirs
}

fn resolve_fmu(fmu: &str, base: Option<&Path>) -> Result<PathBuf> {
    let p = Path::new(fmu);
    if p.is_absolute() {
        return if p.exists() {
            Ok(p.to_path_buf())
        } else {
            fail!(Scenario, "FMU {fmu} does not exist")
        };
    }
    let mut tried = Vec::new();
    if let Some(b) = base {
        let c = b.join(p);
        if c.exists() {
            return Ok(c);
        }
        tried.push(c);
    }
    for d in fmu_search_path() {
        let c = d.join(p);
        if c.exists() {
            return Ok(c);
        }
        tried.push(c);
    }
    let tried: Vec<String> = tried.iter().map(|t| t.display().to_string()).collect();
    fail!(
        Scenario,
        "FMU {fmu} not found (looked at {}); build ours with `cargo xtask fmu` or set WMR_FMU_DIR",
        tried.join(", ")
    )
}

impl Scenario {
    /// Check a parsed file (and apply the overrides).
    pub fn from_file(
        f: ScenarioFile,
        origin: &str,
        base: Option<&Path>,
        ov: &Overrides,
    ) -> Result<Scenario> {
        let err = |what: String| error!(Scenario, "{origin}: {what}");
        if f.instances.is_empty() {
            return Err(err("no [[instance]]".into()));
        }
        if f.instances.is_empty() {
            return Err(err("no [[instance]]".into()));
        }
        let mut instances = f.instances;
        for (k, i) in instances.iter().enumerate() {
            if i.name.is_empty() || i.name.contains('.') {
                return Err(err(format!(
                    "instance[{k}]: name {:?} must be non-empty without dots",
                    i.name
                )));
            }
            if instances[..k].iter().any(|j| j.name == i.name) {
                return Err(err(format!(
                    "instance[{k}]: duplicate instance name {:?}",
                    i.name
                )));
            }
        }
        for s in &ov.set {
            let (target, value) = s
                .split_once('=')
                .ok_or_else(|| error!(Scenario, "--set {s:?}: expected instance.variable=value"))?;
            let e = Endpoint::parse(target).with_context(|| format!("--set {s:?}"))?;
            let inst = instances
                .iter_mut()
                .find(|i| i.name == e.instance)
                .ok_or_else(|| {
                    error!(
                        Scenario,
                        "--set {s:?}: no instance {:?} in the scenario", e.instance
                    )
                })?;
            inst.parameters
                .insert(e.variable, Value::parse(value.trim()));
        }
        let fmu_paths = instances
            .iter()
            .map(|i| {
                resolve_fmu(&i.fmu, base).map_err(|e| err(format!("instance {}: {e}", i.name)))
            })
            .collect::<Result<Vec<_>>>()?;
        let input_paths = instances
            .iter()
            .map(|i| {
                i.inputs.as_ref().map(|p| {
                    let p = Path::new(p);
                    match base {
                        Some(b) if p.is_relative() => b.join(p),
                        _ => p.to_path_buf(),
                    }
                })
            })
            .collect();
        let mut notes = Vec::new();
        let (start, stop, step) = experiment(
            [f.start_time, f.stop_time, f.step],
            ov,
            &instances,
            &fmu_paths,
            &mut notes,
        )
        .map_err(|e| err(e.report()))?;
        if !start.is_finite() || !stop.is_finite() || stop <= start {
            return Err(err(format!(
                "stop_time {stop} must be finite and after start_time {start}"
            )));
        }
        if !(step.is_finite() && step > 0.0) {
            return Err(err(format!("step {step} must be a positive number")));
        }
        let record_interval = ov.record_interval.or(f.record_interval);
        if let Some(r) = record_interval {
            if !(r.is_finite() && r >= step) {
                return Err(err(format!(
                    "record_interval {r} must be at least the step {step}"
                )));
            }
            // Rows are taken every k steps: an interval that is not a whole
            // number of steps would silently become another one.
            let k = r / step;
            if (k - k.round()).abs() > 1e-9 * k {
                return Err(err(format!(
                    "record_interval {r} s is not a whole number of steps of {step} s \
                     ({k} steps); choose a multiple of the step"
                )));
            }
        }
        let known = |e: &Endpoint, what: &str| -> Result<()> {
            if instances.iter().any(|i| i.name == e.instance) {
                Ok(())
            } else {
                Err(err(format!("{what}: unknown instance {:?}", e.instance)))
            }
        };
        let mut connections = Vec::new();
        let mut transforms = Vec::new();
        for (k, spec) in f.connections.iter().enumerate() {
            let (c, transform) = match spec {
                ConnectionSpec::Text(c) => (c.clone(), Transform::default()),
                ConnectionSpec::Table(t) => {
                    for (key, v) in [("gain", t.gain), ("offset", t.offset)] {
                        if v.is_some_and(|x| !x.is_finite()) {
                            return Err(err(format!(
                                "connections[{k}] ({} -> {}): {key} must be a finite number",
                                t.from, t.to
                            )));
                        }
                    }
                    (
                        format!("{} -> {}", t.from, t.to),
                        Transform {
                            gain: t.gain,
                            offset: t.offset,
                            convert_units: t.convert_units,
                            convert_type: t.convert_type,
                        },
                    )
                }
            };
            transforms.push(transform);
            let what = format!("connections[{k}] {c:?}");
            let (a, b) = c.split_once("->").ok_or_else(|| {
                err(format!(
                    "{what}: expected \"instance.output -> instance.input\""
                ))
            })?;
            let (a, b) = (
                Endpoint::parse(a).map_err(|e| err(format!("{what}: {e}")))?,
                Endpoint::parse(b).map_err(|e| err(format!("{what}: {e}")))?,
            );
            known(&a, &what)?;
            known(&b, &what)?;
            connections.push((a, b));
        }
        let solver = {
            let name = ov.solver.as_deref().or(f.solver.as_deref());
            let method = match name {
                None => Method::Bdf,
                Some(n) => Method::parse(n)
                    .ok_or_else(|| err(format!("solver {n:?} is not one of {}", Method::NAMES)))?,
            };
            let positive = |key: &str, v: Option<f64>| -> Result<Option<f64>> {
                match v {
                    Some(x) if !(x.is_finite() && x > 0.0) => {
                        Err(err(format!("{key} {x} must be a positive number")))
                    }
                    _ => Ok(v),
                }
            };
            SolverOptions {
                method,
                method_given: name.is_some(),
                rtol: positive("rtol", ov.rtol.or(f.rtol))?,
                atol: positive("atol", ov.atol.or(f.atol))?,
                max_step: positive("max_step", ov.max_step.or(f.max_step))?,
            }
        };
        let loops = {
            let d = LoopSettings::default();
            let l = f.loops.clone().unwrap_or_default();
            let method = match l.method.as_deref() {
                None | Some("newton") => LoopMethod::Newton,
                Some("fixed_point") => LoopMethod::FixedPoint,
                Some(m) => {
                    return Err(err(format!(
                        "[loops] method {m:?} is not \"newton\" or \"fixed_point\""
                    )))
                }
            };
            let tolerance = l.tolerance.unwrap_or(d.tolerance);
            if !(tolerance.is_finite() && tolerance > 0.0) {
                return Err(err(format!(
                    "[loops] tolerance {tolerance} must be a positive number"
                )));
            }
            let relaxation = l.relaxation.unwrap_or(d.relaxation);
            if !(relaxation > 0.0 && relaxation <= 1.0) {
                return Err(err(format!(
                    "[loops] relaxation {relaxation} must be in (0, 1]"
                )));
            }
            let max_iterations = l.max_iterations.unwrap_or(d.max_iterations);
            if max_iterations == 0 {
                return Err(err("[loops] max_iterations must be at least 1".into()));
            }
            LoopSettings {
                tolerance,
                max_iterations,
                method,
                relaxation,
            }
        };
        let algorithm = match f.algorithm.as_deref() {
            None | Some("gauss_seidel") => Algorithm::GaussSeidel,
            Some("jacobi") => Algorithm::Jacobi,
            Some(a) => {
                return Err(err(format!(
                    "algorithm {a:?} is not \"gauss_seidel\" or \"jacobi\""
                )))
            }
        };
        let step_control = match f.step_control {
            None => None,
            Some(sc) => {
                let max_step = sc.max_step.unwrap_or(record_interval.unwrap_or(step));
                let min_step = sc.min_step.unwrap_or(step / 1000.0);
                if !(sc.tol.is_finite() && sc.tol > 0.0) {
                    return Err(err(format!("step_control tol {} must be positive", sc.tol)));
                }
                let ordered = min_step > 0.0 && min_step <= step && step <= max_step;
                if !(ordered && min_step.is_finite() && max_step.is_finite()) {
                    return Err(err(format!(
                        "step_control needs 0 < min_step <= step <= max_step (min_step \
                         {min_step}, step {step}, max_step {max_step})"
                    )));
                }
                Some(StepControl {
                    tol: sc.tol,
                    min_step,
                    max_step,
                })
            }
        };
        let input_extrapolation = ov
            .input_extrapolation
            .as_deref()
            .or(f.input_extrapolation.as_deref())
            .map(Extrapolation::parse)
            .transpose()
            .map_err(err)?
            .unwrap_or_default();
        let record = match f.record {
            None => None,
            Some(list) => Some(
                list.iter()
                    .enumerate()
                    .map(|(k, r)| {
                        let what = format!("record[{k}] {r:?}");
                        let e = Endpoint::parse(r).map_err(|e| err(format!("{what}: {e}")))?;
                        known(&e, &what)?;
                        Ok(e)
                    })
                    .collect::<Result<Vec<_>>>()?,
            ),
        };
        Ok(Scenario {
            name: f.name.unwrap_or_else(|| "scenario".into()),
            description: f.description,
            start_time: start,
            stop_time: stop,
            step,
            record_interval,
            auto_connect: f.auto_connect,
            instances,
            fmu_paths,
            input_paths,
            connections,
            transforms,
            record,
            metrics: f.metrics,
            solver,
            loops,
            algorithm,
            input_extrapolation,
            step_control,
            extracted: None,
            notes,
            digest: String::new(),
            overrides: [
                ov.start_time.map(|t| format!("--start {t}")),
                ov.stop_time.map(|t| format!("--stop {t}")),
                ov.step.map(|h| format!("--step {h}")),
                ov.record_interval.map(|r| format!("--record-interval {r}")),
                ov.solver.as_ref().map(|m| format!("--solver {m}")),
                ov.rtol.map(|r| format!("--rtol {r}")),
                ov.atol.map(|a| format!("--atol {a}")),
                ov.max_step.map(|h| format!("--max-step {h}")),
                ov.input_extrapolation
                    .as_ref()
                    .map(|e| format!("--input-extrapolation {e}")),
            ]
            .into_iter()
            .flatten()
            .chain(ov.set.iter().map(|s| format!("--set {s}")))
            .collect(),
            grid_steps: false,
        })
    }
}

/// Start, stop and step: the command line, else the file, else the first
/// FMU (in instance order) whose DefaultExperiment gives the value (as FMPy
/// does); start defaults to 0 where no FMU gives one. What came from an
/// FMU is noted.
fn experiment(
    [start, stop, step]: [Option<f64>; 3],
    ov: &Overrides,
    instances: &[InstanceSpec],
    fmu_paths: &[PathBuf],
    notes: &mut Vec<String>,
) -> Result<(f64, f64, f64)> {
    let start = ov.start_time.or(start);
    let stop = ov.stop_time.or(stop);
    let step = ov.step.or(step);
    if let (Some(start), Some(stop), Some(step)) = (start, stop, step) {
        return Ok((start, stop, step));
    }
    let mut experiments = Vec::new();
    // Whether every instance runs as Model Exchange (an interface the FMU
    // lacks is left to the build, which names the problem).
    let mut only_me = true;
    for (i, p) in instances.iter().zip(fmu_paths) {
        let md = crate::fmu::archive::read_description(p)
            .with_context(|| format!("instance {}", i.name))?;
        only_me &= Interface::choose(&md, i.interface.as_deref(), &i.name)
            .is_ok_and(|f| f == Interface::ModelExchange);
        experiments.push((i.name.as_str(), md.default_experiment));
    }
    let mut pick =
        |key: &str,
         given: Option<f64>,
         get: fn(&model_description::DefaultExperiment) -> Option<f64>| {
            given.or_else(|| {
                experiments.iter().find_map(|(inst, de)| {
                    let v = get(de.as_ref()?)?;
                    // A start at 0 is what everyone assumes: not worth a line.
                    if key != "start_time" || v != 0.0 {
                        notes.push(format!(
                            "{key} = {v} from the DefaultExperiment of instance {inst}"
                        ));
                    }
                    Some(v)
                })
            })
        };
    let start = pick("start_time", start, |d| d.start_time).unwrap_or(0.0);
    let stop = pick("stop_time", stop, |d| d.stop_time).ok_or_else(|| {
        error!(Scenario, "no stop_time: the scenario gives none and no FMU's DefaultExperiment has a stopTime (pass --stop)")
    })?;
    let step = match pick("step", step, |d| d.step_size) {
        Some(h) => h,
        // Model Exchange alone needs no communication step, only an output
        // interval: FMPy's default for one.
        None if only_me && !instances.is_empty() => {
            let h = auto_interval(stop - start);
            notes.push(format!(
                "step = {h} s, FMPy's output interval for a {} s run (at most 1000 rows): \
                 the scenario and the DefaultExperiments give none, and every instance is \
                 Model Exchange",
                stop - start
            ));
            h
        }
        None => fail!(
            Scenario,
            "no step: the scenario gives none and no FMU's DefaultExperiment has a stepSize (pass --step)"
        ),
    };
    Ok((start, stop, step))
}

/// FMPy's output interval for a Model Exchange run of `t` seconds that
/// gives none (`fmpy.simulate_fmu`, 0.3.32): the power of ten nearest
/// t/1000 (NumPy rounds half to even), doubled until the run has at most
/// 1000 intervals. Following it puts our rows where FMPy's are.
fn auto_interval(t: f64) -> f64 {
    let mut h = 10f64.powf(t.log10().round_ties_even() - 3.0);
    while t / h > 1000.0 {
        h *= 2.0;
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An FMU file with only a model description (enough for parsing).
    fn fake_fmu(path: &Path, experiment: &str) {
        fake_fmu_of(path, r#"<CoSimulation modelIdentifier="a"/>"#, experiment)
    }

    /// The same with the interfaces given.
    fn fake_fmu_of(path: &Path, interfaces: &str, experiment: &str) {
        use std::io::Write;
        let md = format!(
            r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="a" guid="{{a}}">
  {interfaces}
  {experiment}
  <ModelVariables/>
  <ModelStructure/>
</fmiModelDescription>"#
        );
        let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
        zip.start_file(
            "modelDescription.xml",
            zip::write::SimpleFileOptions::default(),
        )
        .unwrap();
        zip.write_all(md.as_bytes()).unwrap();
        zip.finish().unwrap();
    }

    fn parse(text: &str) -> Result<Scenario> {
        let dir = tempfile::tempdir().unwrap();
        fake_fmu(&dir.path().join("a.fmu"), "");
        Scenario::parse(text, "test.toml", Some(dir.path()), &Overrides::default())
    }

    /// Without a stop time or step in the scenario
    /// (or on the command line), the FMU's DefaultExperiment gives them.
    #[test]
    fn the_default_experiment_fills_what_the_scenario_leaves_out() {
        let dir = tempfile::tempdir().unwrap();
        fake_fmu(
            &dir.path().join("a.fmu"),
            r#"<DefaultExperiment startTime="0.5" stopTime="9" stepSize="0.1"/>"#,
        );
        let text = "[[instance]]\nname = \"a\"\nfmu = \"a.fmu\"\n";
        let s = Scenario::parse(text, "t", Some(dir.path()), &Overrides::default()).unwrap();
        assert_eq!((s.start_time, s.stop_time, s.step), (0.5, 9.0, 0.1));
        assert_eq!(s.notes.len(), 3, "{:?}", s.notes);
        let ov = Overrides {
            stop_time: Some(2.0),
            ..Default::default()
        };
        let s =
            Scenario::parse(&format!("step = 0.25\n{text}"), "t", Some(dir.path()), &ov).unwrap();
        assert_eq!((s.start_time, s.stop_time, s.step), (0.5, 2.0, 0.25));
        fake_fmu(&dir.path().join("a.fmu"), "");
        let e = Scenario::parse(text, "t", Some(dir.path()), &Overrides::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("no stop_time") && e.contains("--stop"), "{e}");
    }

    /// FMPy's intervals, as `fmpy.simulate_fmu` chooses them for Model
    /// Exchange (measured: its rows for these run lengths).
    #[test]
    fn the_output_interval_is_fmpys() {
        let fmpy = [
            (1.0, 0.001),
            (3.0, 0.004),
            (4.0, 0.01),
            (10.0, 0.01),
            (20.0, 0.02),
            (40.0, 0.1),
            (1000.0, 1.0),
            (0.5, 0.001),
        ];
        for (t, h) in fmpy {
            let got = auto_interval(t);
            assert!((got - h).abs() <= 1e-12 * h, "t = {t}: {got}, FMPy {h}");
        }
    }

    /// Model Exchange alone takes FMPy's output interval where nothing gives
    /// a step; a Co-Simulation instance still needs one.
    #[test]
    fn model_exchange_alone_needs_no_step() {
        let dir = tempfile::tempdir().unwrap();
        let both = r#"<ModelExchange modelIdentifier="a"/><CoSimulation modelIdentifier="a"/>"#;
        let parse =
            |text: &str| Scenario::parse(text, "t", Some(dir.path()), &Overrides::default());
        let me =
            "stop_time = 4.0\n[[instance]]\nname = \"a\"\nfmu = \"a.fmu\"\ninterface = \"me\"\n";
        fake_fmu_of(
            &dir.path().join("a.fmu"),
            both,
            r#"<DefaultExperiment startTime="1"/>"#,
        );
        let s = parse(me).unwrap();
        assert_eq!((s.start_time, s.stop_time, s.step), (1.0, 4.0, 0.004));
        assert!(
            s.notes.iter().any(|n| n.contains("FMPy's output interval")),
            "{:?}",
            s.notes
        );
        // The DefaultExperiment's stepSize comes first.
        fake_fmu_of(
            &dir.path().join("a.fmu"),
            both,
            r#"<DefaultExperiment stepSize="0.5"/>"#,
        );
        assert_eq!(parse(me).unwrap().step, 0.5);
        // An FMU with only Model Exchange is run as Model Exchange.
        fake_fmu_of(
            &dir.path().join("a.fmu"),
            r#"<ModelExchange modelIdentifier="a"/>"#,
            "",
        );
        let only = "stop_time = 4.0\n[[instance]]\nname = \"a\"\nfmu = \"a.fmu\"\n";
        assert_eq!(parse(only).unwrap().step, 0.01);
        // Co-Simulation (the default of an FMU that has both) needs a step.
        fake_fmu_of(&dir.path().join("a.fmu"), both, "");
        let e = parse(only).unwrap_err().to_string();
        assert!(e.contains("no step") && e.contains("--step"), "{e}");
    }

    const OK: &str = r#"
        stop_time = 1.0
        step = 0.1
        connections = ["a.y -> b.u"]
        [[instance]]
        name = "a"
        fmu = "a.fmu"
        parameters = { k = 2, g = 0.5, on = true, label = "x" }
        [[instance]]
        name = "b"
        fmu = "a.fmu"
    "#;

    #[test]
    fn a_valid_file_parses() {
        let s = parse(OK).unwrap();
        assert_eq!(s.instances.len(), 2);
        assert_eq!(s.instances[0].parameters["k"], Value::Int(2));
        assert_eq!(s.instances[0].parameters["label"], Value::Text("x".into()));
        assert_eq!(s.connections[0].1.to_string(), "b.u");
    }

    #[test]
    fn errors_name_the_key_or_line() {
        let cases = [
            ("stop_time = 1.0\nstep = 0.1\nbogus = 3\n[[instance]]\nname=\"a\"\nfmu=\"a.fmu\"", "bogus"),
            ("stop_time = \"soon\"\nstep = 0.1", "line 1"),
            ("stop_time = 1.0\nstep = 0.1\n[[instance]]\nname=\"a\"\nfmu=\"a.fmu\"\ncolour=1", "colour"),
            ("stop_time = 1.0\nstep = 0.1\nconnections=[\"a.y -> c.u\"]\n[[instance]]\nname=\"a\"\nfmu=\"a.fmu\"", "unknown instance \"c\""),
            ("stop_time = 1.0\nstep = 0.1\nconnections=[\"a.y => a.u\"]\n[[instance]]\nname=\"a\"\nfmu=\"a.fmu\"", "connections[0]"),
            ("stop_time = 1.0\nstep = 0.1\n[[instance]]\nname=\"a\"\nfmu=\"missing.fmu\"", "FMU missing.fmu not found"),
            ("stop_time = 1.0\nstep = -0.1\n[[instance]]\nname=\"a\"\nfmu=\"a.fmu\"", "step -0.1"),
            ("stop_time = [1\n", "line 1"),
            ("stop_time = 1.0\nstep = 0.1\n[[instance]]\nname=\"a\"\nfmu=\"a.fmu\"\n[[instance]]\nname=\"a\"\nfmu=\"a.fmu\"", "duplicate instance name"),
        ];
        for (text, needle) in cases {
            let e = parse(text).unwrap_err();
            // Typed: a scenario error, or a reader's error under the
            // scenario's context (the TOML parser's, for a syntax error).
            assert!(
                matches!(
                    e,
                    crate::error::Error::Scenario(_) | crate::error::Error::Context { .. }
                ),
                "{e:?}"
            );
            let e = e.report();
            assert!(e.contains(needle), "{e:?} should mention {needle:?}");
        }
    }

    #[test]
    fn solver_keys_parse_override_and_are_checked() {
        let dir = tempfile::tempdir().unwrap();
        fake_fmu(&dir.path().join("a.fmu"), "");
        let text = |head: &str| {
            format!("stop_time = 1.0\nstep = 0.1\n{head}\n[[instance]]\nname = \"a\"\nfmu = \"a.fmu\"\ninterface = \"me\"\n")
        };
        let parse =
            |head: &str, ov: &Overrides| Scenario::parse(&text(head), "t", Some(dir.path()), ov);
        let s = parse("", &Overrides::default()).unwrap();
        assert_eq!(s.solver, SolverOptions::default());
        assert_eq!(s.instances[0].interface.as_deref(), Some("me"));
        let s = parse(
            "solver = \"tsit45\"\nrtol = 1e-9\natol = 1e-12\nmax_step = 0.01",
            &Overrides::default(),
        )
        .unwrap();
        assert_eq!(
            s.solver,
            SolverOptions {
                method: Method::Tsit45,
                method_given: true,
                rtol: Some(1e-9),
                atol: Some(1e-12),
                max_step: Some(0.01)
            }
        );
        let ov = Overrides {
            solver: Some("esdirk34".into()),
            rtol: Some(1e-4),
            max_step: Some(0.5),
            ..Default::default()
        };
        let s = parse("solver = \"tsit45\"\nrtol = 1e-9", &ov).unwrap();
        assert_eq!(s.solver.method, Method::Esdirk34);
        assert_eq!((s.solver.rtol, s.solver.max_step), (Some(1e-4), Some(0.5)));
        assert!(s.overrides.contains(&"--solver esdirk34".to_string()));
        let e = parse("solver = \"euler\"", &Overrides::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("solver \"euler\" is not one of") && e.contains("tsit45"),
            "{e}"
        );
        for bad in ["rtol = -1.0", "atol = 0.0", "max_step = nan"] {
            let e = parse(bad, &Overrides::default()).unwrap_err().to_string();
            assert!(e.contains("must be a positive number"), "{bad}: {e}");
        }
        for m in [
            Method::Bdf,
            Method::Esdirk34,
            Method::TrBdf2,
            Method::Tsit45,
        ] {
            assert_eq!(Method::parse(m.name()), Some(m));
        }
    }

    #[test]
    fn command_line_overrides_apply() {
        let dir = tempfile::tempdir().unwrap();
        fake_fmu(&dir.path().join("a.fmu"), "");
        let ov = Overrides {
            stop_time: Some(5.0),
            step: None,
            record_interval: Some(0.5),
            set: vec!["a.k=7".into(), "b.g=1e-3".into()],
            ..Default::default()
        };
        let s = Scenario::parse(OK, "t", Some(dir.path()), &ov).unwrap();
        assert_eq!(s.stop_time, 5.0);
        assert_eq!(s.record_interval, Some(0.5));
        // A record interval that is not a whole number of steps is refused,
        // not silently rounded.
        let odd = Overrides {
            record_interval: Some(0.25),
            ..Default::default()
        };
        let e = Scenario::parse(OK, "t", Some(dir.path()), &odd)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a whole number of steps"), "{e}");
        assert_eq!(s.instances[0].parameters["k"], Value::Int(7));
        assert_eq!(s.instances[1].parameters["g"], Value::Float(1e-3));
        let bad = Overrides {
            set: vec!["zz.k=1".into()],
            ..Default::default()
        };
        let e = Scenario::parse(OK, "t", Some(dir.path()), &bad)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no instance \"zz\""), "{e}");
    }
}
