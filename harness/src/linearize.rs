//! `harness linearize`: a scenario simulated to a time, then one Model
//! Exchange group linearized there (the engine's [`Linearization`]):
//! `A.csv`, `B.csv`, `C.csv`, `D.csv` (rows and columns named
//! `instance.variable`) and `linearization.json` (the same, with the
//! eigenvalues of A) in the output folder, beside `results.csv` of the
//! run that led there.

use std::path::Path;
use std::sync::atomic::AtomicU64;

use anyhow::{bail, Context, Result};
use cosim_engine::{Linearization, VarId};
use cosim_engine::{Scenario, System, Verbosity};
use serde::Serialize;

/// What `linearization.json` holds.
#[derive(Serialize)]
struct Json<'a> {
    time: f64,
    /// "directional derivatives" or "central differences".
    method: &'a str,
    states: Vec<String>,
    inputs: Vec<String>,
    outputs: Vec<String>,
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    b: Vec<Vec<f64>>,
    #[serde(rename = "C")]
    c: Vec<Vec<f64>>,
    #[serde(rename = "D")]
    d: Vec<Vec<f64>>,
    /// Of A: [real, imaginary], sorted by real part; null where the
    /// Schur decomposition did not converge.
    eigenvalues: Option<Vec<[f64; 2]>>,
}

/// `instance.variable` of each variable.
fn names(system: &System, vars: &[VarId]) -> Vec<String> {
    vars.iter()
        .map(|&(inst, vr)| {
            let s = &system.slaves[inst];
            let var = s
                .description
                .variables()
                .iter()
                .find(|v| v.value_reference == vr)
                .map_or_else(|| format!("vr{vr}"), |v| v.name.clone());
            format!("{}.{var}", s.name)
        })
        .collect()
}

fn rows(m: &[f64], n_rows: usize, n_cols: usize) -> Vec<Vec<f64>> {
    (0..n_rows)
        .map(|i| m[i * n_cols..(i + 1) * n_cols].to_vec())
        .collect()
}

/// A matrix as CSV: a header of the column names, each row its name first
/// (names with commas, as `W_hat[1,1]`, quoted by the csv crate).
fn csv(m: &[f64], rows_named: &[String], cols_named: &[String]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(std::iter::once("").chain(cols_named.iter().map(String::as_str)))?;
    let mut buf = ryu::Buffer::new();
    for (i, r) in rows_named.iter().enumerate() {
        let mut rec = vec![r.clone()];
        for j in 0..cols_named.len() {
            rec.push(buf.format(m[i * cols_named.len() + j]).to_string());
        }
        w.write_record(&rec)?;
    }
    w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))
}

/// What [`linearize`] found, for the caller's summary.
pub struct Linearized {
    pub lin: Linearization,
    /// The names of the states, inputs and outputs.
    pub names: [Vec<String>; 3],
    /// Of A (see [`Linearization::eigenvalues`]).
    pub eigenvalues: Option<Vec<(f64, f64)>>,
}

/// Simulate `scenario` (its stop time already the point) and linearize
/// group `group` there; the files go to `out`.
pub fn linearize(scenario: Scenario, out: &Path, group: usize, exact: bool) -> Result<Linearized> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut system = System::build(scenario, Verbosity::Quiet)?;
    if system.groups.is_empty() {
        bail!(
            "the scenario has no Model Exchange instance: `linearize` linearizes a group of them \
             (give an [[instance]] `interface = \"me\"`)"
        );
    }
    if group >= system.groups.len() {
        bail!(
            "--group {group}: the scenario has {} Model Exchange group(s), numbered from 0",
            system.groups.len()
        );
    }
    let csv_path = out.join("results.csv");
    let mut rec = system
        .recorder(&csv_path)
        .with_context(|| format!("cannot write {}", csv_path.display()))?;
    let summary = system.run(&mut rec, &AtomicU64::new(0))?;
    drop(rec);
    if !matches!(summary.ending, cosim_engine::Ending::Completed) {
        bail!(
            "the run ended early ({:?}): nothing to linearize at the requested time",
            summary.ending
        );
    }
    let busy = system.busy.clone();
    let lin = system.groups[group].linearize(&mut system.slaves, &busy, exact)?;
    let named = [
        names(&system, &lin.states),
        names(&system, &lin.inputs),
        names(&system, &lin.outputs),
    ];
    system.finish()?;
    let [st, inp, outp] = &named;
    let eigenvalues = lin.eigenvalues();
    let (nx, nu, ny) = (st.len(), inp.len(), outp.len());
    for (file, m, r, c) in [
        ("A.csv", &lin.a, st, st),
        ("B.csv", &lin.b, st, inp),
        ("C.csv", &lin.c, outp, st),
        ("D.csv", &lin.d, outp, inp),
    ] {
        let p = out.join(file);
        std::fs::write(&p, csv(m, r, c)?)
            .with_context(|| format!("cannot write {}", p.display()))?;
    }
    let json = Json {
        time: lin.time,
        method: if lin.exact {
            "directional derivatives"
        } else {
            "central differences"
        },
        states: st.clone(),
        inputs: inp.clone(),
        outputs: outp.clone(),
        a: rows(&lin.a, nx, nx),
        b: rows(&lin.b, nx, nu),
        c: rows(&lin.c, ny, nx),
        d: rows(&lin.d, ny, nu),
        eigenvalues: eigenvalues
            .as_ref()
            .map(|ev| ev.iter().map(|&(re, im)| [re, im]).collect()),
    };
    let p = out.join("linearization.json");
    std::fs::write(&p, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("cannot write {}", p.display()))?;
    Ok(Linearized {
        lin,
        names: named,
        eigenvalues,
    })
}
