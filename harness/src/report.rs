//! The main job's report: the paper's two examples with both laws (and the
//! NN law from constant initial weights), comparison figures in the kind of
//! the paper's, the metrics table, the paper's claim beside our numbers,
//! and the sweep's findings.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;

use crate::metrics::Metrics;
use crate::plot::{self, Chart, Series};
use cosim_engine::Results;

/// One run of the main job: which built-in, what it overrides, how the
/// report groups and labels it.
pub struct DemoRun {
    pub name: &'static str,
    pub builtin: &'static str,
    pub set: &'static [&'static str],
    pub example: &'static str,
    pub label: &'static str,
}

/// The main job's runs (docs/model.md §11; constant initial weights 0.5 make the
/// NN runs comparable across implementations, docs/model.md §7).
pub const DEMO_RUNS: &[DemoRun] = &[
    DemoRun {
        name: "example1-nn",
        builtin: "example1-nn",
        set: &[],
        example: "example1",
        label: "NN (seed 1)",
    },
    DemoRun {
        name: "example1-nn-const",
        builtin: "example1-nn",
        set: &["controller.w_init_min=0.5", "controller.w_init_max=0.5"],
        example: "example1",
        label: "NN (weights 0.5)",
    },
    DemoRun {
        name: "example1-fl",
        builtin: "example1-fl",
        set: &[],
        example: "example1",
        label: "FL",
    },
    DemoRun {
        name: "example2-nn",
        builtin: "example2-nn",
        set: &[],
        example: "example2",
        label: "NN (seed 1)",
    },
    DemoRun {
        name: "example2-nn-const",
        builtin: "example2-nn",
        set: &["controller.w_init_min=0.5", "controller.w_init_max=0.5"],
        example: "example2",
        label: "NN (weights 0.5)",
    },
    DemoRun {
        name: "example2-fl",
        builtin: "example2-fl",
        set: &[],
        example: "example2",
        label: "FL",
    },
];

/// Where a run's results come from: enough to reproduce them.
#[derive(Debug, Clone, Default)]
pub struct Provenance {
    /// The master's commit (set at build time).
    pub commit: String,
    pub master_version: String,
    /// When the run was made (UTC, RFC 3339).
    pub date: String,
    pub scenario: String,
    /// SHA-256 of the scenario's source.
    pub scenario_digest: String,
    /// Overrides of the source (`--set`, `--stop`, …).
    pub overrides: Vec<String>,
    /// (instance, model name, GUID, version, generation tool).
    pub fmus: Vec<[String; 5]>,
}

impl Provenance {
    /// A run made now, by this build of the master.
    pub fn now(
        scenario: String,
        scenario_digest: String,
        overrides: Vec<String>,
        fmus: Vec<[String; 5]>,
    ) -> Provenance {
        Provenance {
            commit: COMMIT.to_string(),
            master_version: env!("CARGO_PKG_VERSION").to_string(),
            date: now_rfc3339(),
            scenario,
            scenario_digest,
            overrides,
            fmus,
        }
    }

    /// The block at the end of every report.
    pub fn markdown(&self) -> String {
        let s = format!(
            "\n## Provenance\n\n- master: harness {} (commit {})\n- run: {}\n- scenario: {} \
             (SHA-256 {})\n- overrides: {}\n",
            self.master_version,
            self.commit,
            self.date,
            self.scenario,
            self.scenario_digest,
            if self.overrides.is_empty() {
                "none".to_string()
            } else {
                self.overrides.join(" ")
            }
        );
        s + &fmu_table(&self.fmus)
    }
}

/// The current time, RFC 3339 in UTC (for provenance blocks).
pub fn now_rfc3339() -> String {
    humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string()
}

/// One row of the provenance FMU table: instance, model, GUID, version,
/// generation tool.
pub fn fmu_row(instance: &str, md: &model_description::ModelDescription) -> [String; 5] {
    [
        instance.to_string(),
        md.model_name.clone(),
        md.guid.clone(),
        md.version.clone().unwrap_or_default(),
        md.generation_tool.clone().unwrap_or_default(),
    ]
}

/// The provenance table of FMUs (empty text for none).
pub fn fmu_table(fmus: &[[String; 5]]) -> String {
    let mut s = String::new();
    if !fmus.is_empty() {
        s += "\n| instance | model | GUID | version | generation tool |\n|---|---|---|---|---|\n";
        for f in fmus {
            let _ = writeln!(
                s,
                "| {} | {} | `{}` | {} | {} |",
                f[0], f[1], f[2], f[3], f[4]
            );
        }
    }
    s
}

/// The commit the master was built from.
pub const COMMIT: &str = env!("WMR_GIT_COMMIT");

/// One finished run for the report.
pub struct RunRecord {
    pub name: String,
    pub description: String,
    pub example: String,
    pub label: String,
    pub results: Results,
    pub metrics: Option<Metrics>,
    pub provenance: Provenance,
    /// The communication steps the run took (accepted ones, with step
    /// control).
    pub steps: u64,
}

/// The metrics as a Markdown table. The peak torque is the largest |τ| of
/// the recorded rows (every `record_interval`, 0.01 s for the built-ins),
/// and the header says so. Final weight norms are shown for runs whose
/// weights learn; a run whose weights never changed (the FL law has none)
/// says that instead of printing norms that mean nothing.
pub fn table(runs: &[RunRecord]) -> String {
    let mut s = String::from(
        "| run | final error [m] | max error after 5 s [m] | RMS error [10 s, end] [m] | max abs torque (recorded rows) [N·m] | final values |\n|---|---|---|---|---|---|\n",
    );
    for r in runs {
        let Some(m) = &r.metrics else {
            let _ = writeln!(
                s,
                "| {} | no metrics (no pos_error recorded) | | | | |",
                r.name
            );
            continue;
        };
        let learns = |n: &str| {
            r.results
                .column(n)
                .is_none_or(|c| c.iter().any(|x| x.to_bits() != c[0].to_bits()))
        };
        let finals: Vec<String> = m
            .finals
            .iter()
            .filter(|(n, _)| learns(n))
            .map(|(n, v)| format!("{} = {v:.4}", n.rsplit('.').next().unwrap_or(n)))
            .collect();
        let finals = if finals.is_empty() && !m.finals.is_empty() {
            "no learned weights (constant over the run)".to_string()
        } else {
            finals.join(", ")
        };
        // A run shorter than 5 s (10 s) has no error after the transient
        // (no RMS error): say so instead of printing NaN.
        let or_na = |x: f64, why: &str| {
            if x.is_nan() {
                format!("n/a ({why})")
            } else {
                format!("{x:.4}")
            }
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.2} | {} |",
            r.name,
            or_na(m.final_error, "no rows"),
            or_na(m.max_error_after_5s, "the run is shorter than 5 s"),
            or_na(m.rms_error_after_10s, "the run is shorter than 10 s"),
            m.max_abs_torque,
            finals
        );
    }
    s
}

/// A summary of any results (a scenario without the robot's metrics): per
/// recorded variable its final value, minimum and maximum.
pub fn summary_table(r: &Results) -> String {
    let mut s = String::from("| variable | unit | final | min | max |\n|---|---|---|---|---|\n");
    for k in 1..r.names.len() {
        let unit = r.units[k].as_deref().unwrap_or("");
        if let Some(texts) = &r.texts[k] {
            let last = texts.last().map_or("", String::as_str);
            let _ = writeln!(s, "| {} | {unit} | {last:?} | | |", r.names[k]);
            continue;
        }
        let col = &r.columns[k];
        let (lo, hi) = col
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let last = col.last().copied().unwrap_or(f64::NAN);
        let _ = writeln!(s, "| {} | {unit} | {last} | {lo} | {hi} |", r.names[k]);
    }
    s
}

/// The Markdown of one run's report: the robot's metrics when the run has
/// them, else the summary of every recorded variable.
pub fn run_report(r: &RunRecord) -> String {
    let body = if r.metrics.is_some() {
        table(std::slice::from_ref(r))
    } else {
        summary_table(&r.results)
    };
    format!(
        "# {}\n\n{}\n\n{}{}",
        r.name,
        r.description,
        body,
        r.provenance.markdown()
    )
}

fn xy(r: &Results, x: &str, y: &str) -> Option<(Vec<f64>, Vec<f64>)> {
    Some((r.find(x)?.1.to_vec(), r.find(y)?.1.to_vec()))
}

/// The comparison figures of one example: paths in the plane (Figs. 4, 7
/// in kind) and the error components over time (Figs. 5, 8).
fn comparison(dir: &Path, example: &str, runs: &[&RunRecord]) -> Result<Vec<String>> {
    let mut plane = Vec::new();
    if let Some((xs, ys)) = runs.first().and_then(|r| xy(&r.results, "x_D", "y_D")) {
        plane.push(Series {
            label: "desired D".into(),
            xs,
            ys,
        });
    }
    let mut err = Vec::new();
    let mut comps = Vec::new();
    for r in runs {
        if let Some((xs, ys)) = xy(&r.results, "x_P", "y_P") {
            plane.push(Series {
                label: format!("P, {}", r.label),
                xs,
                ys,
            });
        }
        let t = r.results.time().to_vec();
        if let Some((_, e)) = r.results.find("pos_error") {
            err.push(Series {
                label: format!("|P - D|, {}", r.label),
                xs: t.clone(),
                ys: e.to_vec(),
            });
        }
        for c in ["e_1", "e_2"] {
            if let Some((_, e)) = r.results.find(c) {
                comps.push(Series {
                    label: format!("{c}, {}", r.label),
                    xs: t.clone(),
                    ys: e.to_vec(),
                });
            }
        }
    }
    let charts = [
        (
            "trajectory",
            Chart {
                title: format!("{example}: paths in the plane"),
                x_label: "x [m]".into(),
                y_label: "y [m]".into(),
                series: plane,
                equal: true,
                log_y: false,
                log_x: false,
            },
        ),
        (
            "error",
            Chart {
                title: format!("{example}: tracking error"),
                x_label: "t [s]".into(),
                y_label: "|P - D| [m]".into(),
                series: err,
                equal: false,
                // Millimetres (NN) beside decimetres (FL).
                log_y: true,
                log_x: false,
            },
        ),
        (
            "error-components",
            Chart {
                title: format!("{example}: error components e = zeta - [C, 0]"),
                x_label: "t [s]".into(),
                y_label: "e [m]".into(),
                series: comps,
                equal: false,
                log_y: false,
                log_x: false,
            },
        ),
    ];
    let mut files = Vec::new();
    for (stem, c) in charts {
        let stem = format!("{example}-{stem}");
        plot::write(&c, dir, &stem)?;
        files.push(format!("{stem}.png"));
    }
    Ok(files)
}

/// The paper's loop in continuous time (both FMUs as Model Exchange in one
/// group: the torques follow the measurements at every right-hand side)
/// beside the 1 ms co-simulation (torques held over each step), example by
/// example: final errors and how far apart the two paths of P are.
pub fn continuous_section(runs: &[RunRecord], continuous: &[RunRecord]) -> String {
    if continuous.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n## The loop in continuous time\n\nBoth FMUs imported as Model Exchange and integrated by \
         the master as one group (`harness/scenarios/model-exchange/example1-me.toml`: Tsitouras \
         5(4) at rtol 1e-10; measurements and torques exchanged at every right-hand side, no hold), \
         beside the 1 ms co-simulation (the torques held over each step), NN law, seed 1:\n\n\
         | example | final error, continuous [m] | final error, 1 ms co-simulation [m] | max ‖P_continuous − P_1 ms‖ [m] |\n|---|---|---|---|\n",
    );
    for c in continuous {
        let Some(cs) = runs
            .iter()
            .find(|r| r.example == c.example && r.label == "NN (seed 1)")
        else {
            continue;
        };
        let col = |r: &RunRecord, n: &str| r.results.column(n).map(<[f64]>::to_vec);
        let apart = match (
            col(c, "plant.x_P"),
            col(c, "plant.y_P"),
            col(cs, "plant.x_P"),
            col(cs, "plant.y_P"),
        ) {
            (Some(x1), Some(y1), Some(x2), Some(y2)) if x1.len() == x2.len() => x1
                .iter()
                .zip(&y1)
                .zip(x2.iter().zip(&y2))
                .map(|((a, b), (c, d))| (a - c).hypot(b - d))
                .fold(0.0_f64, f64::max),
            _ => f64::NAN,
        };
        let fe = |r: &RunRecord| r.metrics.as_ref().map_or(f64::NAN, |m| m.final_error);
        let _ = writeln!(
            s,
            "| {} | {:.4} | {:.4} | {:.2e} |",
            c.example,
            fe(c),
            fe(cs),
            apart
        );
    }
    s
}

/// A block of `report.md` between `<!-- NAME -->` and `<!-- /NAME -->`:
/// `cargo xtask demo` copies every such block into the README block of the
/// same name, so the README's figures are the last main job's, never typed.
pub fn block(name: &str, text: &str) -> String {
    format!("<!-- {name} -->\n{text}<!-- /{name} -->\n")
}

/// The main job's sweeps: their findings (heat maps, tables) and the
/// summary lines of each, in the order run.
pub struct Sweeps {
    pub findings: String,
    pub summaries: Vec<String>,
    /// The sweep files' texts, for the fingerprint.
    pub definitions: Vec<&'static str>,
    /// The wall time [s] of `harness demo` (the runs and sweeps, without
    /// packaging and building) and the cores it ran on.
    pub elapsed: f64,
    pub cores: usize,
}

impl Sweeps {
    /// The summary lines, the main job's time, and the fingerprint that
    /// ties them to the results table and the sweep files they came from:
    /// the README test recomputes it, so a README whose table or sweep
    /// files changed after its summary was written fails the suite.
    pub fn summary_block(&self, table: &str) -> String {
        let mut s: String = self.summaries.concat();
        let _ = writeln!(
            s,
            "\nThe main job's runs and sweeps took {:.1} minutes on {} cores here.\n",
            self.elapsed / 60.0,
            self.cores
        );
        let _ = writeln!(
            s,
            "<!-- fingerprint: {} -->",
            fingerprint(table, &self.definitions)
        );
        s
    }
}

/// SHA-256 of the results table followed by the sweep files' texts.
pub fn fingerprint(table: &str, definitions: &[&str]) -> String {
    let mut all = table.to_string();
    for d in definitions {
        all += d;
    }
    cosim_engine::scenario::sha256_hex(all.as_bytes())
}

/// Write `dir/report.md`; returns its text.
/// `coupling`: the coupling study's section ([`crate::coupling::section`]),
/// after the continuous loop's.
pub fn write(
    dir: &Path,
    runs: &[RunRecord],
    continuous: &[RunRecord],
    coupling: &str,
    sweeps: Option<&Sweeps>,
) -> Result<String> {
    let mut s = String::from("# Results: the paper's examples\n\n");
    s += "Generated by `cargo xtask demo` (`harness demo`). Each run: 40 s at a 1 ms \
          communication step, the paper's slip from t = 2 s and its torque disturbance \
          (docs/model.md §4, §11). Error = ‖P − D‖ with P from the measured pose; final error = \
          its mean over the last 5 s.\n\n";
    let results_table = table(runs);
    s += &block("results-table", &results_table);
    s += "\n**The paper's claim** (docs/model.md §11): the NN law drives the position error of P \
          to a small neighbourhood of zero, while the feedback-linearization baseline keeps a \
          visibly larger error once the slips start.\n\n**Our numbers:**\n\n";
    let mut examples: Vec<&str> = runs.iter().map(|r| r.example.as_str()).collect();
    examples.dedup();
    let mut claims = String::new();
    for ex in &examples {
        let of = |label: &str| {
            runs.iter()
                .find(|r| r.example == *ex && r.label == label)
                .and_then(|r| r.metrics.clone())
        };
        if let (Some(nn), Some(fl)) = (of("NN (seed 1)"), of("FL")) {
            let _ = write!(
                claims,
                "- {ex}: NN final error {:.4} m, FL {:.4} m ({:.0}× larger); NN max error after 5 s {:.4} m",
                nn.final_error,
                fl.final_error,
                fl.final_error / nn.final_error,
                nn.max_error_after_5s
            );
            if let Some(c) = of("NN (weights 0.5)") {
                let _ = write!(
                    claims,
                    "; from constant initial weights 0.5 the NN final error is {:.4} m",
                    c.final_error
                );
            }
            claims += ".\n";
        }
    }
    s += &block("claims", &claims);
    if let Some(sw) = sweeps {
        s += "\n**Beyond the paper, in short** (the sweeps' findings below):\n\n";
        s += &block("sweep-summary", &sw.summary_block(&results_table));
    }
    s += &continuous_section(runs, continuous);
    s += coupling;
    s += "\n## Figures\n\n";
    for ex in &examples {
        let group: Vec<&RunRecord> = runs.iter().filter(|r| r.example == *ex).collect();
        for f in comparison(dir, ex, &group)? {
            let _ = writeln!(s, "![{f}]({f})\n");
        }
        for r in &group {
            let _ = write!(s, "{} ({}): ", r.name, r.description);
            for f in [
                "trajectory",
                "errors",
                "error-components",
                "torques",
                "weights",
            ] {
                if dir.join(&r.name).join(format!("{f}.png")).exists() {
                    let _ = write!(s, "[{f}]({}/{f}.png) ", r.name);
                }
            }
            s += "\n\n";
        }
    }
    if let Some(sw) = sweeps {
        s += "\n";
        s += &sw.findings.replace("](heatmap", "](sweep/heatmap");
    }
    if let Some(first) = runs.first() {
        let p = &first.provenance;
        let _ = write!(
            s,
            "\n## Provenance\n\n- master: harness {} (commit {})\n- made: {}\n\n\
             | run | scenario | SHA-256 of the scenario | overrides |\n|---|---|---|---|\n",
            p.master_version, p.commit, p.date
        );
        for r in runs {
            let _ = writeln!(
                s,
                "| {} | {} | `{}` | {} |",
                r.name,
                r.provenance.scenario,
                r.provenance.scenario_digest,
                r.provenance.overrides.join(" ")
            );
        }
        // The runs share the FMUs: one table.
        s += &fmu_table(&p.fmus);
    }
    std::fs::write(dir.join("report.md"), &s)?;
    Ok(s)
}
