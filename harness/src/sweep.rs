//! Sweeps: a grid (and optionally Monte-Carlo samples) of scenario
//! variations, run in parallel on all cores, one CSV row of parameters and
//! metrics per run, heat maps of the final error over two swept parameters,
//! and the findings (where tracking is lost).
//!
//! ```toml
//! name = "slip-disturbance"
//! base = "builtin:example2-nn"     # or a scenario file relative to this one
//! [grid]                           # first key varies slowest
//! "controller.law" = [0, 1]
//! "plant.slip_scale" = [0.0, 1.5, 3.0]
//! [random]                         # optional: uniform samples per grid point
//! samples = 4
//! seed = 1
//! "plant.noise_pos" = { min = 0.0, max = 0.01 }
//! [heatmap]
//! x = "plant.slip_scale"
//! y = "plant.disturbance_scale"
//! per = "controller.law"
//! threshold = 0.1                  # error above which tracking counts as lost
//! labels = ["NN law", "FL law"]    # optional names for the values of `per`
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{anyhow, bail, Context, Result};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use rayon::prelude::*;
use serde::Deserialize;

use crate::metrics::Metrics;
use cosim_engine::Results;
use cosim_engine::System;
use cosim_engine::Verbosity;
use cosim_engine::{Endpoint, MetricsSpec, Overrides, Scenario, Value};

mod findings;

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct HeatmapSpec {
    x: String,
    y: String,
    per: Option<String>,
    /// Final error above which tracking counts as lost [m].
    #[serde(default = "default_threshold")]
    threshold: f64,
    /// Max error after the transient (5 s) that counts as a lapse [m].
    #[serde(default = "default_max_error")]
    max_error: f64,
    /// Peak torque that counts as beyond what real motors give [N·m].
    #[serde(default = "default_torque_limit")]
    torque_limit: f64,
    /// Names for the values of `per`, in their order (`["NN law", "FL law"]`),
    /// used in the findings' headings and summary instead of `per = value`.
    #[serde(default)]
    labels: Vec<String>,
}

fn default_max_error() -> f64 {
    0.5
}

fn default_torque_limit() -> f64 {
    200.0
}

fn default_threshold() -> f64 {
    0.1
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: String,
    base: String,
    stop_time: Option<f64>,
    #[serde(default)]
    grid: toml::Table,
    random: Option<toml::Table>,
    heatmap: Option<HeatmapSpec>,
}

/// A varied parameter: `instance.variable`.
#[derive(Debug, Clone)]
pub struct Axis {
    pub name: String,
    pub values: Vec<Value>,
}

#[derive(Debug, Clone)]
struct RandomAxis {
    name: String,
    min: f64,
    max: f64,
}

/// A parsed, checked sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    pub name: String,
    /// SHA-256 of the sweep file's text (for the provenance block).
    digest: String,
    base_text: String,
    base_origin: String,
    base_dir: Option<PathBuf>,
    stop_time: Option<f64>,
    pub grid: Vec<Axis>,
    random: Vec<RandomAxis>,
    samples: usize,
    random_seed: u64,
    heatmap: Option<HeatmapSpec>,
    metrics: MetricsSpec,
}

/// One run: its index and the parameter values it sets.
#[derive(Debug, Clone)]
pub struct Run {
    pub index: usize,
    pub sets: Vec<(String, Value)>,
}

/// A run's outcome.
#[derive(Debug, Clone)]
pub struct Row {
    pub run: Run,
    pub outcome: Result<Metrics, String>,
}

/// The built-in sweep: slip × disturbance scales 0…3 for both laws on
/// Example 2, 10 seeds each.
pub const BUILTIN: &str = include_str!("../sweeps/slip-disturbance.toml");

/// The follow-up sweep of the main job: slip 3 … 5 × the paper's, to find
/// where the NN law itself loses tracking.
pub const NN_LIMIT: &str = include_str!("../sweeps/nn-limit.toml");

/// The main job's third sweep: the built-in one with the torques limited
/// to 100 N·m (`controller.tau_max`).
pub const TAU_LIMIT: &str = include_str!("../sweeps/tau-limit.toml");

/// A value as a `--set` or CSV field takes it (text without quotes).
fn text_of(v: &Value) -> String {
    match v {
        Value::Text(t) => t.clone(),
        other => other.to_string(),
    }
}

fn value(v: &toml::Value, what: &str) -> Result<Value> {
    Ok(match v {
        toml::Value::Integer(i) => Value::Int(*i),
        toml::Value::Float(f) => Value::Float(*f),
        toml::Value::Boolean(b) => Value::Bool(*b),
        toml::Value::String(s) => Value::Text(s.clone()),
        other => bail!("{what}: {other} is not a parameter value"),
    })
}

fn axis_values(name: &str, v: &toml::Value) -> Result<Vec<Value>> {
    match v {
        toml::Value::Array(a) if !a.is_empty() => a
            .iter()
            .map(|x| value(x, &format!("grid.{name:?}")))
            .collect(),
        toml::Value::Table(t) => {
            // { from, to, steps }: evenly spaced floats, ends included.
            let get = |k: &str| {
                t.get(k)
                    .and_then(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
                    .ok_or_else(|| anyhow!("grid.{name:?}: needs numeric {k:?}"))
            };
            let (from, to, steps) = (get("from")?, get("to")?, get("steps")? as usize);
            if steps < 1 {
                bail!("grid.{name:?}: steps must be at least 1");
            }
            Ok((0..steps)
                .map(|k| {
                    if steps == 1 {
                        Value::Float(from)
                    } else {
                        Value::Float(from + (to - from) * k as f64 / (steps - 1) as f64)
                    }
                })
                .collect())
        }
        _ => bail!("grid.{name:?}: expected a non-empty list or {{ from, to, steps }}"),
    }
}

impl Sweep {
    /// Parse a sweep file's text; `dir` is where a relative `base` is.
    pub fn parse(text: &str, origin: &str, dir: Option<&Path>) -> Result<Sweep> {
        let f: SweepFile =
            toml::from_str(text).map_err(|e| anyhow!("{origin}: {}", e.to_string().trim_end()))?;
        let (base_text, base_origin, base_dir) = match f.base.strip_prefix("builtin:") {
            Some(b) => (
                crate::builtin::get(b)
                    .ok_or_else(|| anyhow!("{origin}: base: no built-in scenario {b:?}"))?
                    .to_string(),
                format!("built-in {b}"),
                None,
            ),
            None => {
                let p = dir.map_or_else(|| PathBuf::from(&f.base), |d| d.join(&f.base));
                let text = std::fs::read_to_string(&p)
                    .with_context(|| format!("{origin}: base scenario {}", p.display()))?;
                (
                    text,
                    p.display().to_string(),
                    p.parent().map(Path::to_path_buf),
                )
            }
        };
        let grid = f
            .grid
            .iter()
            .map(|(k, v)| {
                Endpoint::parse(k).with_context(|| format!("{origin}: grid key"))?;
                Ok(Axis {
                    name: k.clone(),
                    values: axis_values(k, v).with_context(|| origin.to_string())?,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let (mut random, mut samples, mut random_seed) = (Vec::new(), 1, 1);
        if let Some(r) = &f.random {
            for (k, v) in r {
                match (k.as_str(), v) {
                    ("samples", toml::Value::Integer(n)) if *n >= 1 => samples = *n as usize,
                    ("seed", toml::Value::Integer(n)) if *n >= 0 => random_seed = *n as u64,
                    (_, toml::Value::Table(t)) => {
                        Endpoint::parse(k).with_context(|| format!("{origin}: random key"))?;
                        let num = |n: &str| {
                            t.get(n)
                                .and_then(|x| x.as_float().or(x.as_integer().map(|i| i as f64)))
                                .ok_or_else(|| {
                                    anyhow!("{origin}: random.{k:?} needs numeric {n:?}")
                                })
                        };
                        random.push(RandomAxis {
                            name: k.clone(),
                            min: num("min")?,
                            max: num("max")?,
                        });
                    }
                    _ => bail!(
                        "{origin}: random.{k}: expected samples = N, seed = N or {{ min, max }}"
                    ),
                }
            }
        }
        let sweep = Sweep {
            name: f.name,
            digest: cosim_engine::scenario::sha256_hex(text.as_bytes()),
            base_text,
            base_origin,
            base_dir,
            stop_time: f.stop_time,
            grid,
            random,
            samples,
            random_seed,
            heatmap: f.heatmap,
            metrics: MetricsSpec {
                error: String::new(),
                torques: vec![],
                finals: vec![],
            },
        };
        // The base must parse, and say which columns the metrics use.
        let base = sweep.base(&Overrides::default())?;
        let metrics = base
            .metrics
            .clone()
            .ok_or_else(|| anyhow!("{origin}: the base scenario has no [metrics]"))?;
        let mut sweep = sweep;
        sweep.metrics = metrics;
        if let Some(h) = &sweep.heatmap {
            for a in [Some(&h.x), Some(&h.y), h.per.as_ref()]
                .into_iter()
                .flatten()
            {
                if !sweep.grid.iter().any(|g| &g.name == a) {
                    bail!("{origin}: heatmap axis {a:?} is not a grid key");
                }
            }
            if !h.labels.is_empty() {
                let n = match &h.per {
                    Some(p) => sweep
                        .grid
                        .iter()
                        .find(|g| &g.name == p)
                        .map_or(0, |g| g.values.len()),
                    None => 0,
                };
                if n != h.labels.len() {
                    bail!(
                        "{origin}: heatmap labels has {} names for {} values of `per`",
                        h.labels.len(),
                        n
                    );
                }
            }
        }
        Ok(sweep)
    }

    pub fn load(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read sweep {}", path.display()))?;
        Self::parse(&text, &path.display().to_string(), path.parent())
    }

    fn base(&self, ov: &Overrides) -> cosim_engine::Result<Scenario> {
        let ov = Overrides {
            stop_time: self.stop_time,
            ..ov.clone()
        };
        Scenario::parse(
            &self.base_text,
            &self.base_origin,
            self.base_dir.as_deref(),
            &ov,
        )
    }

    /// The provenance block of `findings.md`: the master's commit and
    /// version, the date, the SHA-256 of the sweep file and of its base
    /// scenario, and each FMU's GUID, version and build.
    pub fn provenance(&self) -> Result<String> {
        let base = self.base(&Overrides::default())?;
        let fmus = base
            .instances
            .iter()
            .zip(&base.fmu_paths)
            .map(|(i, p)| {
                Ok(crate::report::fmu_row(
                    &i.name,
                    &cosim_engine::archive::read_description(p)?,
                ))
            })
            .collect::<Result<Vec<_>>>()?;
        let s = format!(
            "\n## Provenance\n\n- master: harness {} (commit {})\n- made: {}\n- sweep: {} \
             (SHA-256 {})\n- base scenario: {} (SHA-256 {})\n",
            env!("CARGO_PKG_VERSION"),
            crate::report::COMMIT,
            crate::report::now_rfc3339(),
            self.name,
            self.digest,
            self.base_origin,
            base.digest
        );
        let s = s + &crate::report::fmu_table(&fmus);
        Ok(s)
    }

    /// Every run, grid points in order (first key slowest), samples inside.
    pub fn runs(&self) -> Vec<Run> {
        let mut runs = Vec::new();
        let total: usize = self.grid.iter().map(|a| a.values.len()).product();
        let mut rng = ChaCha8Rng::seed_from_u64(self.random_seed);
        for flat in 0..total {
            let mut rest = flat;
            let mut sets = vec![(String::new(), Value::Int(0)); self.grid.len()];
            for (i, a) in self.grid.iter().enumerate().rev() {
                sets[i] = (a.name.clone(), a.values[rest % a.values.len()].clone());
                rest /= a.values.len();
            }
            for _ in 0..self.samples {
                let mut s = sets.clone();
                for r in &self.random {
                    let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
                    s.push((r.name.clone(), Value::Float(r.min + (r.max - r.min) * u)));
                }
                runs.push(Run {
                    index: runs.len(),
                    sets: s,
                });
            }
        }
        runs
    }

    /// The varied parameters' names, in column order.
    pub fn parameter_names(&self) -> Vec<String> {
        self.grid
            .iter()
            .map(|a| a.name.clone())
            .chain(self.random.iter().map(|r| r.name.clone()))
            .collect()
    }

    /// The CSV header of the sweep table.
    pub fn header(&self) -> String {
        let mut h = vec!["run".to_string()];
        h.extend(self.parameter_names());
        h.extend(
            [
                "final_error",
                "max_error_after_5s",
                "rms_error_after_10s",
                "max_abs_torque",
            ]
            .map(String::from),
        );
        h.extend(self.metrics.finals.iter().map(|f| format!("final_{f}")));
        h.push("status".into());
        h.join(",")
    }

    /// One CSV row (the same text whoever runs it: `harness sweep` or Dask).
    pub fn row_text(&self, row: &Row) -> String {
        let mut s = row.run.index.to_string();
        for (_, v) in &row.run.sets {
            let _ = write!(s, ",{}", text_of(v));
        }
        match &row.outcome {
            Ok(m) => {
                let _ = write!(
                    s,
                    ",{},{},{},{}",
                    m.final_error, m.max_error_after_5s, m.rms_error_after_10s, m.max_abs_torque
                );
                for (_, v) in &m.finals {
                    // NaN: constant over the run (see execute_with).
                    if v.is_nan() {
                        s.push(',');
                    } else {
                        let _ = write!(s, ",{v}");
                    }
                }
                s.push_str(",ok");
            }
            Err(e) => {
                for _ in 0..4 + self.metrics.finals.len() {
                    s.push_str(",NaN");
                }
                let _ = write!(s, ",\"failed: {}\"", e.replace('"', "'").replace('\n', " "));
            }
        }
        s
    }

    /// Run one variation in its own instances; results go to a temporary
    /// file that is removed afterwards.
    pub fn execute(&self, run: &Run) -> Row {
        self.execute_with(run, &cosim_engine::ArchiveCache::default())
    }

    /// One run with FMUs from a cache shared by the sweep's runs.
    pub fn execute_with(&self, run: &Run, cache: &cosim_engine::ArchiveCache) -> Row {
        let outcome = (|| -> Result<Metrics, String> {
            let s = self.scenario(&run.sets)?;
            let m = &self.metrics;
            let mut sys = System::build_with(s, Verbosity::Quiet, cache).map_err(|e| e.report())?;
            let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
            let csv = dir.path().join("run.csv");
            let mut rec = sys.recorder(&csv).map_err(|e| e.to_string())?;
            let r = sys.run(&mut rec, &AtomicU64::new(0));
            let kept = rec.take_results();
            drop(rec);
            match r {
                Ok(_) => sys.finish().map_err(|e| e.report())?,
                Err(e) => return Err(e.to_string()),
            }
            let results = match kept {
                Some(r) => r,
                None => Results::read(&csv).map_err(|e| e.to_string())?,
            };
            let mut metrics = Metrics::compute(&results, m).map_err(|e| e.to_string())?;
            // A run that diverged is a failure, not a point of good (or of
            // any) tracking: its NaN would drop out of every mean and max.
            for (what, v) in [
                ("final error", metrics.final_error),
                ("peak torque", metrics.max_abs_torque),
            ] {
                if !v.is_finite() {
                    return Err(format!("the run diverged: its {what} is {v}"));
                }
            }
            // Final values of columns that never changed (the FL law's
            // weight norms: it has no learning weights) say nothing: left
            // empty in the table.
            for (name, v) in &mut metrics.finals {
                let constant = results
                    .column(name)
                    .is_some_and(|c| c.iter().all(|x| x.to_bits() == c[0].to_bits()));
                if constant {
                    *v = f64::NAN;
                }
            }
            Ok(metrics)
        })();
        Row {
            run: run.clone(),
            outcome,
        }
    }

    /// Check the sweep as `run` checks a scenario, before the first run:
    /// the base scenario and every value of every grid axis (the other axes
    /// at their first values, random axes at their bounds) are built into a
    /// system, so a misspelt key, a value of the wrong type or a base that
    /// cannot run is an error naming it instead of a sweep of failed runs.
    pub fn check(&self, cache: &cosim_engine::ArchiveCache) -> Result<()> {
        let first: Vec<(String, Value)> = self
            .grid
            .iter()
            .map(|a| (a.name.clone(), a.values[0].clone()))
            .collect();
        let mut variations: Vec<(String, Vec<(String, Value)>)> = vec![(
            "the base scenario with each axis at its first value".into(),
            first.clone(),
        )];
        for (i, a) in self.grid.iter().enumerate() {
            for v in &a.values[1..] {
                let mut sets = first.clone();
                sets[i].1 = v.clone();
                variations.push((format!("grid {} = {}", a.name, text_of(v)), sets));
            }
        }
        for r in &self.random {
            for bound in [r.min, r.max] {
                let mut sets = first.clone();
                sets.push((r.name.clone(), Value::Float(bound)));
                variations.push((format!("random {} = {bound}", r.name), sets));
            }
        }
        for (what, sets) in variations {
            let s = self
                .scenario(&sets)
                .map_err(|e| anyhow!("sweep {}: {what}: {e}", self.name))?;
            let sys = System::build_with(s, Verbosity::Quiet, cache)
                .map_err(|e| anyhow!("sweep {}: {what}: {}", self.name, e.report()))?;
            sys.finish()
                .map_err(|e| anyhow!("sweep {}: {what}: {}", self.name, e.report()))?;
        }
        Ok(())
    }

    /// The base scenario with these parameters set and the metrics'
    /// columns recorded.
    fn scenario(&self, sets: &[(String, Value)]) -> std::result::Result<Scenario, String> {
        let set = sets
            .iter()
            .map(|(k, v)| format!("{k}={}", text_of(v)))
            .collect();
        let mut s = self
            .base(&Overrides {
                set,
                ..Default::default()
            })
            .map_err(|e| e.report())?;
        let m = &self.metrics;
        let mut cols: Vec<&String> = vec![&m.error];
        cols.extend(&m.torques);
        cols.extend(&m.finals);
        s.record = Some(
            cols.iter()
                .map(|c| Endpoint::parse(c))
                .collect::<Result<Vec<_>, _>>()
                .map_err(|e| e.to_string())?,
        );
        Ok(s)
    }

    /// Check ([`Sweep::check`]), then run everything on `jobs` threads (0 =
    /// all cores); `done` counts runs.
    pub fn run_all(&self, jobs: usize, done: &AtomicU64) -> Result<Vec<Row>> {
        let runs = self.runs();
        // Every run opens the same FMUs: extract them once.
        let cache = cosim_engine::ArchiveCache::default();
        self.check(&cache)?;
        // An FMU that can be instantiated only once per process allows one
        // run at a time (each run frees its instances before the next).
        let once = self.once_per_process(&cache)?;
        let jobs = if once.is_empty() {
            jobs
        } else {
            cosim_engine::say!(
                "sweep {}: {} can be instantiated only once per process: the runs go one at a time",
                self.name,
                once.join(", ")
            );
            1
        };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
        Ok(pool.install(|| {
            runs.par_iter()
                .map(|r| {
                    let row = self.execute_with(r, &cache);
                    done.fetch_add(1, Ordering::Relaxed);
                    row
                })
                .collect()
        }))
    }

    /// The base scenario's FMUs that declare canBeInstantiatedOnlyOncePerProcess
    /// (for either interface), by model name.
    fn once_per_process(&self, cache: &cosim_engine::ArchiveCache) -> Result<Vec<String>> {
        let s = self
            .scenario(&[])
            .map_err(|e| anyhow!("sweep {}: {e}", self.name))?;
        let mut out = Vec::new();
        for p in &s.fmu_paths {
            let md = &cache.open(p)?.description;
            let once =
                md.instantiable_once_per_process(false) || md.instantiable_once_per_process(true);
            if once && !out.contains(&md.model_name) {
                out.push(md.model_name.clone());
            }
        }
        Ok(out)
    }

    /// The table as CSV text.
    pub fn table(&self, rows: &[Row]) -> String {
        let mut s = self.header();
        s.push('\n');
        for r in rows {
            s.push_str(&self.row_text(r));
            s.push('\n');
        }
        s
    }
}
