//! The main job's coupling study: Example 1 (NN law) for 10 s at fixed
//! communication steps with the inputs held and ramped (input
//! extrapolation), and with error-controlled steps at three tolerances,
//! each against the loop in continuous time — one table and one log-log
//! figure of the error against the number of steps (README, "Input
//! extrapolation" and "Error-controlled steps", whose tables the tests
//! check).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use cosim_engine::Results;

use crate::plot::{self, Chart, Series};

/// How the study's runs step, beside the continuous loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stepping {
    /// A fixed step [s], inputs held (false) or ramped (true).
    Fixed(f64, bool),
    /// Step control at this tolerance, inputs ramped.
    Controlled(f64),
}

/// The study's runs, in the table's order.
pub const RUNS: [Stepping; 11] = [
    Stepping::Fixed(0.01, false),
    Stepping::Fixed(0.005, false),
    Stepping::Fixed(0.001, false),
    Stepping::Fixed(0.0005, false),
    Stepping::Fixed(0.01, true),
    Stepping::Fixed(0.005, true),
    Stepping::Fixed(0.001, true),
    Stepping::Fixed(0.0005, true),
    Stepping::Controlled(1e-3),
    Stepping::Controlled(1e-4),
    Stepping::Controlled(1e-5),
];

/// The study's span [s] (the continuous loop runs longer; its first rows
/// are compared).
pub const STOP: f64 = 10.0;

impl Stepping {
    /// Its series in the figure.
    fn series(self) -> &'static str {
        match self {
            Stepping::Fixed(_, false) => "fixed step, inputs held",
            Stepping::Fixed(_, true) => "fixed step, inputs ramped",
            Stepping::Controlled(_) => "step control, inputs ramped",
        }
    }

    /// Its row in the table.
    pub fn label(self) -> String {
        match self {
            Stepping::Fixed(h, ramp) => format!(
                "fixed {} ms, {}",
                h * 1e3,
                if ramp { "ramped" } else { "held" }
            ),
            Stepping::Controlled(tol) => format!("step control, tol {tol:e}, ramped"),
        }
    }
}

/// One run of the study: how it stepped, its steps, its distance from the
/// continuous loop.
#[derive(Debug, Clone)]
pub struct Point {
    pub stepping: Stepping,
    pub steps: u64,
    /// max ‖P − P_continuous‖ over the rows both have [m].
    pub error: f64,
}

/// max ‖P − P_reference‖ over the rows of `run`, each matched with the
/// reference's row at the same time (to 1e-9 s); NaN when a row has none.
pub fn max_gap(run: &Results, reference: &Results) -> f64 {
    let (Some(x), Some(y), Some(rx), Some(ry)) = (
        run.column("plant.x_P"),
        run.column("plant.y_P"),
        reference.column("plant.x_P"),
        reference.column("plant.y_P"),
    ) else {
        return f64::NAN;
    };
    let rt = reference.time();
    let mut j = 0;
    let mut worst = 0.0_f64;
    for (k, &t) in run.time().iter().enumerate() {
        while j < rt.len() && rt[j] < t - 1e-9 {
            j += 1;
        }
        if j == rt.len() || (rt[j] - t).abs() > 1e-9 {
            return f64::NAN;
        }
        worst = worst.max((x[k] - rx[j]).hypot(y[k] - ry[j]));
    }
    worst
}

/// The report's section (its table in the block `coupling`) and the
/// figure `coupling-error.png` in `dir`.
pub fn section(points: &[Point], dir: &Path) -> Result<String> {
    let mut table = String::from("| run | steps | max ‖P − P_continuous‖ [mm] |\n|---|---|---|\n");
    for p in points {
        let _ = writeln!(
            table,
            "| {} | {} | {:.4} |",
            p.stepping.label(),
            p.steps,
            p.error * 1e3
        );
    }
    let mut series: Vec<Series> = Vec::new();
    for p in points {
        let name = p.stepping.series();
        let s = match series.iter_mut().position(|s| s.label == name) {
            Some(i) => &mut series[i],
            None => {
                series.push(Series {
                    label: name.to_string(),
                    xs: Vec::new(),
                    ys: Vec::new(),
                });
                series.last_mut().expect("pushed")
            }
        };
        s.xs.push(p.steps as f64);
        s.ys.push(p.error);
    }
    for s in &mut series {
        // A line from the fewest steps to the most.
        let mut pts: Vec<(f64, f64)> = s.xs.iter().copied().zip(s.ys.iter().copied()).collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        (s.xs, s.ys) = pts.into_iter().unzip();
    }
    let chart = Chart {
        title: "Example 1, 10 s: error against the continuous loop".into(),
        x_label: "communication steps".into(),
        y_label: "max |P - P_continuous| [m]".into(),
        series,
        log_y: true,
        log_x: true,
        ..Default::default()
    };
    plot::write(&chart, dir, "coupling-error")?;
    Ok(format!(
        "\n## Coupling error against the continuous loop\n\nExample 1, NN law, the first {STOP} s: \
         the co-simulation at fixed steps with the inputs held (zero-order hold) or ramped with \
         their sources' output derivatives (`input_extrapolation = \"linear\"`), and with \
         error-controlled steps (`step_control`, min_step 1 µs), against the loop in continuous \
         time above, at the recorded rows (every 10 ms).\n\n{}\n![coupling-error](coupling-error.png)\n",
        crate::report::block("coupling", &table)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn results(times: &[f64], x: &[f64]) -> Results {
        Results {
            names: vec!["time".into(), "plant.x_P".into(), "plant.y_P".into()],
            units: vec![None, None, None],
            columns: vec![times.to_vec(), x.to_vec(), vec![0.0; x.len()]],
            texts: vec![None, None, None],
        }
    }

    #[test]
    fn the_gap_is_taken_at_the_same_times_and_refuses_a_missing_row() {
        let reference = results(&[0.0, 0.01, 0.02, 0.03], &[0.0, 1.0, 2.0, 3.0]);
        let run = results(&[0.0, 0.01 + 1e-12, 0.02], &[0.0, 1.5, 2.0]);
        assert_eq!(max_gap(&run, &reference), 0.5);
        let off = results(&[0.0, 0.015], &[0.0, 1.0]);
        assert!(max_gap(&off, &reference).is_nan());
    }
}
