//! A sweep's findings: every grid point judged by three criteria (mean
//! final error, worst max error after the transient, worst peak torque),
//! the heat maps, the per-row onset table, and the summary in one line per
//! group that the main job writes into the README. One judging pass
//! ([`Sweep::judge`]) serves all three, so the summary cannot say other
//! than the maps and tables.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;

use super::{HeatmapSpec, Row, Sweep};
use crate::metrics::Metrics;
use cosim_engine::Value;

/// One criterion of the findings: how a grid point is summarised.
struct Criterion {
    stem: &'static str,
    title: &'static str,
    unit: &'static str,
    threshold: f64,
    value: fn(&Metrics) -> f64,
    /// Mean over the runs of a grid point (else the worst).
    mean: bool,
    /// Decimals of the summary's worst value.
    digits: usize,
}

fn criteria(h: &HeatmapSpec) -> [Criterion; 3] {
    [
        Criterion {
            stem: "",
            title: "mean final error (last 5 s)",
            unit: "m",
            threshold: h.threshold,
            value: |m| m.final_error,
            mean: true,
            digits: 3,
        },
        Criterion {
            stem: "-max-error",
            title: "worst max error after 5 s",
            unit: "m",
            threshold: h.max_error,
            value: |m| m.max_error_after_5s,
            mean: false,
            digits: 2,
        },
        Criterion {
            stem: "-peak-torque",
            title: "worst peak torque (recorded rows)",
            unit: "N·m",
            threshold: h.torque_limit,
            value: |m| m.max_abs_torque,
            mean: false,
            digits: 0,
        },
    ]
}

/// A failed run's cause in a line: what failed, and the FMU's last word.
fn plain_cause(e: &str) -> String {
    let mut lines = e.lines();
    let first = lines.next().unwrap_or("unknown failure").trim();
    let first = first.strip_prefix("failed: ").unwrap_or(first);
    let last_log = e
        .lines()
        .rfind(|l| l.trim_start().starts_with('['))
        .and_then(|l| l.split_once("): ").map(|(_, m)| m.trim().to_string()));
    match last_log {
        Some(m) => format!("{first} — the FMU said: {m}"),
        None => first.to_string(),
    }
}

/// One group of runs (a value of `per`, or all runs) judged on the grid.
struct Judged {
    /// "NN law", "controller.law = 0" or "all runs".
    label: String,
    /// The heat maps' file stem.
    base: String,
    runs: usize,
    failed_runs: usize,
    /// Per criterion, `[y][x]`: the mean or worst over the cell's
    /// successful runs (NaN: none had a value).
    grids: [Vec<Vec<f64>>; 3],
    /// Failed runs per cell, `[y][x]`: they count against every criterion.
    failed: Vec<Vec<u32>>,
}

impl Judged {
    /// Grid points above the criterion's bound or with a failed run.
    fn lost(&self, c: usize, threshold: f64) -> usize {
        self.grids[c]
            .iter()
            .flatten()
            .zip(self.failed.iter().flatten())
            .filter(|(e, f)| **e > threshold || **f > 0)
            .count()
    }

    fn worst(&self, c: usize) -> f64 {
        self.grids[c]
            .iter()
            .flatten()
            .cloned()
            .filter(|v| !v.is_nan())
            .fold(f64::NAN, f64::max)
    }

    fn failed_cells(&self) -> usize {
        self.failed.iter().flatten().filter(|n| **n > 0).count()
    }
}

fn num(v: &Value) -> f64 {
    match v {
        Value::Float(f) => *f,
        Value::Int(i) => *i as f64,
        _ => f64::NAN,
    }
}

/// The index of the smallest `x` in row `iy` where the final error is
/// lost (above its bound or a failed run).
fn onset(j: &Judged, iy: usize, threshold: f64) -> Option<usize> {
    (0..j.grids[0][iy].len()).find(|&ix| j.grids[0][iy][ix] > threshold || j.failed[iy][ix] > 0)
}

impl Sweep {
    /// The grid's axes (x values, y values) and every group judged.
    fn judge(&self, h: &HeatmapSpec, rows: &[Row]) -> (Vec<Value>, Vec<Value>, Vec<Judged>) {
        let pos = |name: &str| {
            self.grid
                .iter()
                .position(|a| a.name == name)
                .expect("checked")
        };
        let (xi, yi) = (pos(&h.x), pos(&h.y));
        let per_i = h.per.as_deref().map(pos);
        let groups: Vec<Option<Value>> = match per_i {
            Some(p) => self.grid[p].values.iter().cloned().map(Some).collect(),
            None => vec![None],
        };
        let (xs, ys) = (self.grid[xi].values.clone(), self.grid[yi].values.clone());
        let criteria = criteria(h);
        let judged = groups
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let label = match (&h.per, g) {
                    (Some(_), Some(_)) if !h.labels.is_empty() => h.labels[k].clone(),
                    (Some(p), Some(v)) => format!("{p} = {v}"),
                    _ => "all runs".into(),
                };
                let base = match g {
                    Some(v) => format!("heatmap-{}", v.to_string().replace('"', "")),
                    None => "heatmap".into(),
                };
                let in_group =
                    |r: &&Row| per_i.is_none_or(|p| Some(&r.run.sets[p].1) == g.as_ref());
                let in_cell = |r: &&Row, xv: &Value, yv: &Value| {
                    r.run.sets[xi].1 == *xv && r.run.sets[yi].1 == *yv && in_group(r)
                };
                let failed: Vec<Vec<u32>> = ys
                    .iter()
                    .map(|yv| {
                        xs.iter()
                            .map(|xv| {
                                rows.iter()
                                    .filter(|r| in_cell(r, xv, yv) && r.outcome.is_err())
                                    .count() as u32
                            })
                            .collect()
                    })
                    .collect();
                let grids = criteria.each_ref().map(|c| {
                    ys.iter()
                        .map(|yv| {
                            xs.iter()
                                .map(|xv| {
                                    let vals: Vec<f64> = rows
                                        .iter()
                                        .filter(|r| in_cell(r, xv, yv))
                                        .filter_map(|r| r.outcome.as_ref().ok().map(c.value))
                                        .filter(|v| !v.is_nan())
                                        .collect();
                                    if vals.is_empty() {
                                        f64::NAN
                                    } else if c.mean {
                                        vals.iter().sum::<f64>() / vals.len() as f64
                                    } else {
                                        vals.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                                    }
                                })
                                .collect()
                        })
                        .collect()
                });
                Judged {
                    label,
                    base,
                    runs: rows.iter().filter(in_group).count(),
                    failed_runs: rows
                        .iter()
                        .filter(in_group)
                        .filter(|r| r.outcome.is_err())
                        .count(),
                    grids,
                    failed,
                }
            })
            .collect();
        (xs, ys, judged)
    }

    /// One Markdown line per group: its runs, and per criterion how many
    /// grid points are lost and the worst value; where the final error is
    /// first lost in the grid's first row. The main job writes these into
    /// the README (`<!-- sweep-summary -->`), so no figure there is typed
    /// by hand. Empty without a `[heatmap]`.
    pub fn summary(&self, rows: &[Row]) -> String {
        let Some(h) = &self.heatmap else {
            return String::new();
        };
        let (xs, ys, judged) = self.judge(h, rows);
        self.summary_of(h, &xs, &ys, &judged)
    }

    /// The summary lines of groups already judged.
    fn summary_of(&self, h: &HeatmapSpec, xs: &[Value], ys: &[Value], judged: &[Judged]) -> String {
        let points = xs.len() * ys.len();
        let mut md = String::new();
        for j in judged {
            let _ = write!(
                md,
                "- **{}, {}** ({} runs, {points} grid points of {} × {}):",
                self.name, j.label, j.runs, h.x, h.y
            );
            for (k, c) in criteria(h).iter().enumerate() {
                let w = j.worst(k);
                let worst = if w.is_nan() {
                    "no value".to_string()
                } else {
                    format!("worst {w:.*} {}", c.digits, c.unit)
                };
                let _ = write!(
                    md,
                    "{} {} above {} {} at {} of {points} ({worst})",
                    if k == 0 { "" } else { ";" },
                    c.title,
                    c.threshold,
                    c.unit,
                    j.lost(k, c.threshold)
                );
            }
            let _ = match onset(j, 0, h.threshold) {
                Some(ix) => write!(
                    md,
                    "; at {} = {} the final error is lost from {} = {}",
                    h.y, ys[0], h.x, xs[ix]
                ),
                None => write!(
                    md,
                    "; at {} = {} the final error is not lost up to {} = {}",
                    h.y,
                    ys[0],
                    h.x,
                    xs[xs.len() - 1]
                ),
            };
            if j.failed_runs > 0 {
                let _ = write!(md, "; {} runs failed (counted as lost)", j.failed_runs);
            }
            md += ".\n";
        }
        md
    }

    /// Heat maps (one per value of `per`) and the findings, in Markdown.
    pub fn findings(&self, rows: &[Row], dir: &Path) -> Result<String> {
        let Some(h) = &self.heatmap else {
            return Ok(String::new());
        };
        let (xs, ys, judged) = self.judge(h, rows);
        let criteria = criteria(h);
        let mut md = format!(
            "## Sweep {}: where tracking is lost\n\nThree criteria per grid point of {} × {} \
             (every other swept parameter pooled): the mean final error (mean ‖P − D‖ over the \
             last 5 s; tracking counts as lost above {} m), the worst maximum error after the \
             5 s transient (a lapse above {} m) and the worst peak torque over the recorded rows \
             (above {} N·m is beyond what the robot's motors can be expected to give). Cells \
             above a criterion's bound are outlined in red, cells with failed runs crossed out. {} runs.\n\n",
            self.name,
            h.x,
            h.y,
            h.threshold,
            h.max_error,
            h.torque_limit,
            rows.len()
        );
        md += &self.summary_of(h, &xs, &ys, &judged);
        md.push('\n');
        let short = rows
            .iter()
            .filter_map(|r| r.outcome.as_ref().ok())
            .any(|m| m.max_error_after_5s.is_nan());
        if short {
            md += "Runs shorter than 5 s have no error after the transient (shown as —).\n\n";
        }
        let mut causes: Vec<(String, usize)> = Vec::new();
        for f in rows
            .iter()
            .filter_map(|r| r.outcome.as_ref().err())
            .map(|e| plain_cause(e))
        {
            match causes.iter_mut().find(|(c, _)| *c == f) {
                Some((_, n)) => *n += 1,
                None => causes.push((f, 1)),
            }
        }
        if !causes.is_empty() {
            md += "Failed runs (counted as lost tracking and crossed out on the maps; their rows \
                   in sweep.csv say why):\n\n";
            for (c, n) in &causes {
                let _ = writeln!(md, "- {n} × {c}");
            }
            md.push('\n');
        }
        let edge_low = |ix: usize, v: &Value| {
            if ix == 0 {
                format!("≤ {v} (the grid's smallest value)")
            } else {
                v.to_string()
            }
        };
        let (xn, yn): (Vec<f64>, Vec<f64>) =
            (xs.iter().map(num).collect(), ys.iter().map(num).collect());
        for j in &judged {
            let _ = writeln!(md, "### {}\n", j.label);
            let failed_cells = j.failed_cells();
            for (k, c) in criteria.iter().enumerate() {
                let stem = format!("{}{}", j.base, c.stem);
                crate::plot::heatmap(
                    dir,
                    &stem,
                    &format!("{}: {}, {}", self.name, c.title, j.label),
                    (&h.x, &xn),
                    (&h.y, &yn),
                    &j.grids[k],
                    &j.failed,
                    c.threshold,
                    c.unit,
                )?;
                let failed_note = if failed_cells > 0 {
                    format!(" ({failed_cells} of them with failed runs, marked with a red cross)")
                } else {
                    String::new()
                };
                let _ = writeln!(
                    md,
                    "![{stem}]({stem}.png)\n\n{}: above {} {} or failed at {} of {} grid \
                     points{failed_note}.\n",
                    c.title,
                    c.threshold,
                    c.unit,
                    j.lost(k, c.threshold),
                    xs.len() * ys.len()
                );
            }
            let [fin, maxe, tau] = &j.grids;
            let _ = writeln!(
                md,
                "| {} | smallest {} with final error > {} m or a failed run | final error there [m] | worst max error after 5 s over the row [m] | worst peak torque over the row [N·m] |\n|---|---|---|---|---|",
                h.y, h.x, h.threshold
            );
            for (iy, yv) in ys.iter().enumerate() {
                let worst = |g: &Vec<Vec<f64>>| {
                    g[iy]
                        .iter()
                        .cloned()
                        .filter(|v| !v.is_nan())
                        .fold(f64::NAN, f64::max)
                };
                let shown = |v: f64, digits: usize| {
                    if v.is_nan() {
                        "—".to_string()
                    } else {
                        format!("{v:.digits$}")
                    }
                };
                let (me, pt) = (shown(worst(maxe), 3), shown(worst(tau), 0));
                match onset(j, iy, h.threshold) {
                    Some(ix) if j.failed[iy][ix] > 0 => {
                        let _ = writeln!(
                            md,
                            "| {yv} | {} | {} of its runs failed | {me} | {pt} |",
                            edge_low(ix, &xs[ix]),
                            j.failed[iy][ix]
                        );
                    }
                    Some(ix) => {
                        let _ = writeln!(
                            md,
                            "| {yv} | {} | {:.4} | {me} | {pt} |",
                            edge_low(ix, &xs[ix]),
                            fin[iy][ix]
                        );
                    }
                    None => {
                        let max = fin[iy].iter().cloned().fold(f64::NAN, f64::max);
                        let _ = writeln!(
                            md,
                            "| {yv} | none up to {} (the grid's largest value; max final error {max:.4}) | | {me} | {pt} |",
                            xs[xs.len() - 1]
                        );
                    }
                }
            }
            md.push('\n');
        }
        Ok(md)
    }
}
