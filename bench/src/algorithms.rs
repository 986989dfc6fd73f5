//! Jacobi on rayon's threads vs Gauss–Seidel on one: wall time of the
//! paper's loop (40 s at 1 ms) and of eight independent plant+controller
//! pairs, each run through `System::run` (issue: "Jacobi on 2 threads vs
//! Gauss–Seidel on 1").

use std::fmt::Write as _;

use anyhow::Result;
use cosim_engine::scenario::{Algorithm, Overrides, Scenario};

use crate::{repeat, Stat};

/// Eight copies of the paper's loop side by side, nothing between them.
fn pairs_text(pairs: usize) -> String {
    const MEASURED: [&str; 8] = [
        "x_M", "y_M", "theta", "dx_M", "dy_M", "dtheta", "dphi_R", "dphi_L",
    ];
    let mut conns = Vec::new();
    for k in 0..pairs {
        for m in MEASURED {
            conns.push(format!("\"p{k}.{m} -> c{k}.{m}\""));
        }
        for t in ["tau_R", "tau_L"] {
            conns.push(format!("\"c{k}.{t} -> p{k}.{t}\""));
        }
    }
    let mut text = format!(
        "name = \"pairs\"\nstop_time = 40.0\nstep = 0.001\nrecord_interval = 0.01\n\
         record = [\"c0.pos_error\"]\nconnections = [{}]\n",
        conns.join(", ")
    );
    for k in 0..pairs {
        let _ = write!(
            text,
            "[[instance]]\nname = \"p{k}\"\nfmu = \"wmr_plant.fmu\"\n\
             parameters = {{ slip_profile = 1, disturbance_profile = 1 }}\n\
             [[instance]]\nname = \"c{k}\"\nfmu = \"wmr_controller.fmu\"\n\
             parameters = {{ law = 0, trajectory = 0 }}\n"
        );
    }
    text
}

/// One timed run of `text` under `algorithm`; the recorded file's bytes
/// (the two algorithms' results are compared with themselves only).
fn timed(text: &str, algorithm: Algorithm, dir: &std::path::Path) -> Result<(f64, Vec<u8>)> {
    let mut s = Scenario::parse(text, "bench", None, &Overrides::default())?;
    s.algorithm = algorithm;
    let (dt, csv) = crate::timed_run(s, dir)?;
    Ok((dt, std::fs::read(&csv)?))
}

/// The section of the report: a table of medians, and a check that the
/// Jacobi runs are the same at every repeat (threads change no result).
pub fn section(n: usize, example1: &str, dir: &std::path::Path) -> Result<String> {
    let threads = rayon::current_num_threads();
    let mut md = format!(
        "\nJacobi (`algorithm = \"jacobi\"`, instances stepped at once on {threads} rayon threads) vs \
         Gauss–Seidel (one after another), 40 s at 1 ms; median of {n} runs (min–max):\n\n\
         | case | Gauss–Seidel | Jacobi | GS / Jacobi |\n|---|---|---|---|\n"
    );
    let pairs = pairs_text(8);
    for (name, text) in [
        ("the paper's loop (2 FMUs)", example1),
        (
            "8 independent plant+controller pairs (16 FMUs)",
            pairs.as_str(),
        ),
    ] {
        let (gs, _) = repeat(n, || timed(text, Algorithm::GaussSeidel, dir))?;
        let mut first: Option<Vec<u8>> = None;
        let mut same = true;
        let (jc, ()) = repeat(n, || {
            let (dt, bytes) = timed(text, Algorithm::Jacobi, dir)?;
            match &first {
                None => first = Some(bytes),
                Some(f) => same &= *f == bytes,
            }
            Ok((dt, ()))
        })?;
        if !same {
            anyhow::bail!("{name}: the Jacobi runs differ from one repeat to the next");
        }
        let cell = |s: &Stat| format!("{:.3} s ({:.3}–{:.3})", s.median, s.min, s.max);
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {:.2} |",
            cell(&gs),
            cell(&jc),
            gs.median / jc.median
        );
    }
    md += "\nThe Jacobi runs gave the same results at every repeat (checked).\n";
    Ok(md)
}
