//! PNG and SVG plots of results (plotters, DejaVu Sans embedded so that no
//! system font is needed): the paper's figures in kind — P against the
//! target in the plane, errors against time, torques, weights.
//!
//! Over 700 lines on purpose: one cohesive thing, the figures of a run, each a
//! short function over the same drawing helpers.

use std::path::{Path, PathBuf};
use std::sync::Once;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

use cosim_engine::Results;

/// One line of a chart.
pub struct Series {
    pub label: String,
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
}

/// A chart: title, axis labels, lines; `equal` keeps one metre the same
/// length on both axes (for paths in the plane); `log_y` puts the values on
/// a logarithmic axis (errors of millimetres beside decimetres), `log_x`
/// with it the abscissae too (error against the number of steps).
#[derive(Default)]
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub equal: bool,
    pub log_y: bool,
    pub log_x: bool,
}

/// The Okabe–Ito palette (distinguishable with the common colour-vision
/// deficiencies), without its yellow, which is too pale on white.
const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(230, 159, 0),   // orange
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
];

/// Line `i`'s colour and dash (none, long, short): a curve that lies on
/// another stays visible through the gaps of the one drawn over it.
fn line_style(i: usize) -> (RGBColor, Option<(u32, u32)>) {
    let dash = match i % 3 {
        0 => None,
        1 => Some((10, 6)),
        _ => Some((3, 4)),
    };
    (PALETTE[i % PALETTE.len()], dash)
}

/// Width of the legend column at the right of every chart (outside the
/// data).
const LEGEND_WIDTH: u32 = 230;

const MAX_POINTS: usize = 4000;

/// Every n-th point, so plots stay small; the last point is kept.
fn thin(xs: &[f64], ys: &[f64]) -> Vec<(f64, f64)> {
    let n = xs.len().min(ys.len());
    let stride = n.div_ceil(MAX_POINTS).max(1);
    let mut pts: Vec<(f64, f64)> = (0..n).step_by(stride).map(|i| (xs[i], ys[i])).collect();
    if n > 0 && !(n - 1).is_multiple_of(stride) {
        pts.push((xs[n - 1], ys[n - 1]));
    }
    pts
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

/// The range of the positive finite values on a log axis, half a
/// decade-ish of margin (1.5×) on each side; 1e-6 to 1 without any.
fn positive_range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if lo.is_finite() {
        (lo / 1.5, hi * 1.5)
    } else {
        (1e-6, 1.0)
    }
}

fn draw<DB: DrawingBackend>(area: DrawingArea<DB, Shift>, chart: &Chart) -> Result<()>
where
    DB::ErrorType: 'static,
{
    area.fill(&WHITE).map_err(|e| anyhow!("{e:?}"))?;
    let (w, _) = area.dim_in_pixel();
    let (plot, legend) = area.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
    let xs = || chart.series.iter().flat_map(|s| s.xs.iter().copied());
    let ys = || chart.series.iter().flat_map(|s| s.ys.iter().copied());
    let log = |(lo, hi): (f64, f64)| (lo..hi).log_scale();
    let (mut x0, mut x1) = range(xs());
    let (mut y0, mut y1) = range(ys());
    match (chart.log_x, chart.log_y) {
        (true, true) => draw_on(
            &plot,
            chart,
            log(positive_range(xs())),
            log(positive_range(ys())),
        )?,
        (true, false) => draw_on(&plot, chart, log(positive_range(xs())), y0..y1)?,
        (false, true) => draw_on(&plot, chart, x0..x1, log(positive_range(ys())))?,
        (false, false) => {
            if chart.equal {
                let (w, h) = plot.dim_in_pixel();
                let scale = ((x1 - x0) / w as f64).max((y1 - y0) / h as f64);
                let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
                (x0, x1) = (cx - scale * w as f64 / 2.0, cx + scale * w as f64 / 2.0);
                (y0, y1) = (cy - scale * h as f64 / 2.0, cy + scale * h as f64 / 2.0);
            }
            draw_on(&plot, chart, x0..x1, y0..y1)?;
        }
    }
    // The legend, beside the data rather than over it.
    for (i, s) in chart.series.iter().enumerate() {
        let (color, dash) = line_style(i);
        let y = 60 + 24 * i as i32;
        let style = color.stroke_width(3);
        match dash {
            None => legend.draw(&PathElement::new(vec![(8, y), (44, y)], style)),
            Some((on, off)) => {
                let mut x = 8;
                while x < 44 {
                    let end = (x + on as i32).min(44);
                    legend
                        .draw(&PathElement::new(vec![(x, y), (end, y)], style))
                        .map_err(|e| anyhow!("{e:?}"))?;
                    x = end + off as i32;
                }
                Ok(())
            }
        }
        .map_err(|e| anyhow!("{e:?}"))?;
        legend
            .draw(&Text::new(s.label.clone(), (52, y - 8), ("sans-serif", 14)))
            .map_err(|e| anyhow!("{e:?}"))?;
    }
    // Samples that could not be drawn are said, not hidden.
    let gaps = left_out(chart);
    let why = if chart.log_x || chart.log_y {
        "≤ 0 or not finite"
    } else {
        "not finite"
    };
    for (k, (label, n)) in gaps.iter().enumerate() {
        let y = 72 + 24 * chart.series.len() as i32 + 18 * k as i32;
        legend
            .draw(&Text::new(
                format!("{label}: {n} samples {why}, not drawn (gaps)"),
                (8, y),
                ("sans-serif", 11),
            ))
            .map_err(|e| anyhow!("{e:?}"))?;
    }
    area.present().map_err(|e| anyhow!("{e:?}"))?;
    Ok(())
}

/// The axes and lines of `chart` in `area` on the given coordinates.
fn draw_on<DB, X, Y>(area: &DrawingArea<DB, Shift>, chart: &Chart, x: X, y: Y) -> Result<()>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    <X as plotters::coord::ranged1d::AsRangedCoord>::CoordDescType:
        plotters::coord::ranged1d::ValueFormatter<f64>,
    Y: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    <Y as plotters::coord::ranged1d::AsRangedCoord>::CoordDescType:
        plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let mut ctx = ChartBuilder::on(area)
        .caption(&chart.title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x, y)
        .map_err(|e| anyhow!("{e:?}"))?;
    let y_label = if chart.log_y {
        format!("{} (log scale)", chart.y_label)
    } else {
        chart.y_label.clone()
    };
    let x_label = if chart.log_x {
        format!("{} (log scale)", chart.x_label)
    } else {
        chart.x_label.clone()
    };
    let whole = |v: &f64| format!("{v:.0}");
    let mut mesh = ctx.configure_mesh();
    mesh.x_desc(&x_label)
        .y_desc(&y_label)
        .label_style(("sans-serif", 14));
    if chart.log_x {
        // A log axis labels every minor tick otherwise, over each other.
        mesh.x_labels(4).x_label_formatter(&whole);
    }
    mesh.draw().map_err(|e| anyhow!("{e:?}"))?;
    for (i, s) in chart.series.iter().enumerate() {
        let (color, dash) = line_style(i);
        let style = color.stroke_width(2);
        for pts in pieces(&thin(&s.xs, &s.ys), chart.log_x, chart.log_y).0 {
            match dash {
                None => ctx
                    .draw_series(LineSeries::new(pts, style))
                    .map(|_| ())
                    .map_err(|e| anyhow!("{e:?}"))?,
                Some((on, off)) => ctx
                    .draw_series(DashedLineSeries::new(pts, on, off, style))
                    .map(|_| ())
                    .map_err(|e| anyhow!("{e:?}"))?,
            }
        }
    }
    Ok(())
}

/// The stretches of a line that can be drawn: samples that are not finite
/// (or, on a log axis, not positive there) are left out and the line is broken
/// there instead of joining its neighbours across the gap (which drew a
/// slip of about −1.5 as a line at the axis floor). Also returns how many
/// samples were left out.
pub fn pieces(pts: &[(f64, f64)], log_x: bool, log_y: bool) -> (Vec<Vec<(f64, f64)>>, usize) {
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut dropped = 0;
    let mut open = false;
    for &(x, y) in pts {
        if x.is_finite() && y.is_finite() && (!log_x || x > 0.0) && (!log_y || y > 0.0) {
            if !open {
                out.push(Vec::new());
                open = true;
            }
            out.last_mut().expect("pushed").push((x, y));
        } else {
            dropped += 1;
            open = false;
        }
    }
    (out, dropped)
}

/// How many samples of each series a chart leaves out (see [`pieces`]).
pub fn left_out(chart: &Chart) -> Vec<(String, usize)> {
    chart
        .series
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64)> = s.xs.iter().copied().zip(s.ys.iter().copied()).collect();
            (s.label.clone(), pieces(&pts, chart.log_x, chart.log_y).1)
        })
        .filter(|(_, n)| *n > 0)
        .collect()
}

/// Write `<stem>.png` and `<stem>.svg` into `dir`; returns the PNG path.
pub fn write(chart: &Chart, dir: &Path, stem: &str) -> Result<PathBuf> {
    register_font();
    std::fs::create_dir_all(dir)?;
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    draw(
        BitMapBackend::new(&png, (960, 640)).into_drawing_area(),
        chart,
    )?;
    draw(SVGBackend::new(&svg, (960, 640)).into_drawing_area(), chart)?;
    Ok(png)
}

fn series(r: &Results, suffix: &str, label: &str) -> Option<Series> {
    r.find(suffix).map(|(_, ys)| Series {
        label: label.into(),
        xs: r.time().to_vec(),
        ys: ys.to_vec(),
    })
}

/// The column `name` names: an exact `instance.variable`, else the one
/// column that ends with `.name`.
fn column<'a>(r: &'a Results, name: &str) -> Result<(String, &'a [f64])> {
    if let Some(c) = r.column(name) {
        return Ok((name.to_string(), c));
    }
    let hits: Vec<usize> = (0..r.names.len())
        .filter(|&k| r.names[k].ends_with(&format!(".{name}")))
        .collect();
    match hits.as_slice() {
        [k] => Ok((r.names[*k].clone(), &r.columns[*k])),
        [] => Err(anyhow!(
            "no recorded column {name:?}; the columns are {}",
            r.names[1..].join(", ")
        )),
        many => Err(anyhow!(
            "{name:?} is ambiguous: {}",
            many.iter()
                .map(|&k| r.names[k].as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// A chart of the chosen recorded variables against time or `vs`.
pub fn chosen(r: &Results, vars: &[String], vs: Option<&str>, log_y: bool) -> Result<Chart> {
    let (x_name, xs) = match vs {
        Some(v) => column(r, v)?,
        None => ("t".to_string(), r.time()),
    };
    let mut series = Vec::new();
    for v in vars {
        let (name, ys) = column(r, v)?;
        let k = r.names.iter().position(|n| *n == name).unwrap_or(0);
        if !r.is_numeric(k) {
            return Err(anyhow!("{name} holds text, not numbers"));
        }
        series.push(Series {
            label: name,
            xs: xs.to_vec(),
            ys: ys.to_vec(),
        });
    }
    let unit = |name: &str| {
        r.names
            .iter()
            .position(|n| n == name)
            .and_then(|k| r.units[k].clone())
            .map_or(String::new(), |u| format!(" [{u}]"))
    };
    Ok(Chart {
        title: format!(
            "{} against {}",
            vars.join(", "),
            if vs.is_some() {
                x_name.as_str()
            } else {
                "time"
            }
        ),
        x_label: if vs.is_some() {
            format!("{x_name}{}", unit(&x_name))
        } else {
            "t [s]".into()
        },
        y_label: if series.len() == 1 {
            format!("{}{}", series[0].label, unit(&series[0].label))
        } else {
            "value".into()
        },
        series,
        log_y,
        ..Default::default()
    })
}

/// The standard plots of one run (whatever columns it has): `trajectory`,
/// `errors`, `torques`, `weights`. Returns the PNG paths written.
pub fn run_plots(r: &Results, dir: &Path, title: &str) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut plane = Vec::new();
    if let (Some((_, xd)), Some((_, yd))) = (r.find("x_D"), r.find("y_D")) {
        plane.push(Series {
            label: "desired D".into(),
            xs: xd.to_vec(),
            ys: yd.to_vec(),
        });
    }
    if let (Some((_, xp)), Some((_, yp))) = (r.find("x_P"), r.find("y_P")) {
        plane.push(Series {
            label: "robot point P".into(),
            xs: xp.to_vec(),
            ys: yp.to_vec(),
        });
    }
    if !plane.is_empty() {
        let c = Chart {
            title: format!("{title}: path in the plane"),
            x_label: "x [m]".into(),
            y_label: "y [m]".into(),
            series: plane,
            equal: true,
            log_y: false,
            log_x: false,
        };
        out.push(write(&c, dir, "trajectory")?);
    }
    // |P − D| on a log scale (millimetres and decimetres on one chart), the
    // signed components on a linear one.
    if let Some(e) = series(r, "pos_error", "|P - D|") {
        let c = Chart {
            title: format!("{title}: tracking error"),
            x_label: "t [s]".into(),
            y_label: "|P - D| [m]".into(),
            series: vec![e],
            log_y: true,
            ..Default::default()
        };
        out.push(write(&c, dir, "errors")?);
    }
    let comps: Vec<Series> = [("e_1", "e_1"), ("e_2", "e_2")]
        .iter()
        .filter_map(|(s, l)| series(r, s, l))
        .collect();
    if !comps.is_empty() {
        let c = Chart {
            title: format!("{title}: error components e = zeta - [C, 0]"),
            x_label: "t [s]".into(),
            y_label: "error [m]".into(),
            series: comps,
            ..Default::default()
        };
        out.push(write(&c, dir, "error-components")?);
    }
    let torques: Vec<Series> = [("tau_R", "tau_R"), ("tau_L", "tau_L")]
        .iter()
        .filter_map(|(s, l)| {
            // The controller's torques (the plant's inputs are not recorded).
            series(r, s, l)
        })
        .collect();
    if !torques.is_empty() {
        let c = Chart {
            title: format!("{title}: wheel torques"),
            x_label: "t [s]".into(),
            y_label: "torque [N·m]".into(),
            series: torques,
            equal: false,
            log_y: false,
            log_x: false,
        };
        out.push(write(&c, dir, "torques")?);
    }
    let weights: Vec<Series> = [
        "W_norm", "V_norm", "W_1_1", "W_2_1", "W_1_2", "W_2_2", "V_1_1", "V_2_1", "V_4_1", "V_5_1",
    ]
    .iter()
    .filter_map(|s| series(r, s, s))
    // Weights that never change (the FL law learns none) are not plotted.
    .filter(|s| s.ys.iter().any(|y| y.to_bits() != s.ys[0].to_bits()))
    .collect();
    if !weights.is_empty() {
        let c = Chart {
            title: format!("{title}: NN weights"),
            x_label: "t [s]".into(),
            y_label: "weight".into(),
            series: weights,
            equal: false,
            log_y: false,
            log_x: false,
        };
        out.push(write(&c, dir, "weights")?);
    }
    if out.is_empty() && (1..r.names.len()).any(|k| r.is_numeric(k)) {
        // Anything else: every numeric column against time.
        let all: Vec<Series> = r.names[1..]
            .iter()
            .zip(&r.columns[1..])
            .enumerate()
            .filter(|(k, _)| r.is_numeric(k + 1))
            .map(|(_, (n, ys))| Series {
                label: n.clone(),
                xs: r.time().to_vec(),
                ys: ys.clone(),
            })
            .collect();
        let c = Chart {
            title: title.into(),
            x_label: "t [s]".into(),
            y_label: "value".into(),
            series: all,
            equal: false,
            log_y: false,
            log_x: false,
        };
        out.push(write(&c, dir, "all")?);
    }
    Ok(out)
}

/// A heat map of `values[iy][ix]` over two parameter axes, log-scaled
/// colours, each cell labelled; cells above `threshold` are outlined in red.
#[allow(clippy::too_many_arguments)]
pub fn heatmap(
    dir: &Path,
    stem: &str,
    title: &str,
    x: (&str, &[f64]),
    y: (&str, &[f64]),
    values: &[Vec<f64>],
    failed: &[Vec<u32>],
    threshold: f64,
    unit: &str,
) -> Result<PathBuf> {
    register_font();
    std::fs::create_dir_all(dir)?;
    let png = dir.join(format!("{stem}.png"));
    let svg = dir.join(format!("{stem}.svg"));
    draw_heatmap(
        BitMapBackend::new(&png, (1000, 760)).into_drawing_area(),
        title,
        x,
        y,
        values,
        failed,
        threshold,
        unit,
    )?;
    draw_heatmap(
        SVGBackend::new(&svg, (1000, 760)).into_drawing_area(),
        title,
        x,
        y,
        values,
        failed,
        threshold,
        unit,
    )?;
    Ok(png)
}

/// The colour bar beside a heat map: log-scaled from 10^lo to 10^hi, with
/// its unit.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e:?}");
    let (_, h) = area.dim_in_pixel();
    let (top, bottom) = (60i32, h as i32 - 80);
    let steps = 100;
    for k in 0..steps {
        let t = k as f64 / (steps - 1) as f64;
        let y1 = bottom - ((bottom - top) as f64 * t) as i32;
        let y0 = bottom - ((bottom - top) as f64 * (t + 1.0 / steps as f64)) as i32;
        area.draw(&Rectangle::new(
            [(10, y0), (40, y1)],
            ViridisRGB::get_color(t).filled(),
        ))
        .map_err(e)?;
    }
    area.draw(&Rectangle::new(
        [(10, top), (40, bottom)],
        BLACK.stroke_width(1),
    ))
    .map_err(e)?;
    for (t, label) in bar_ticks(lo, hi, unit) {
        let y = bottom - ((bottom - top) as f64 * t) as i32;
        area.draw(&PathElement::new(
            vec![(40, y), (46, y)],
            BLACK.stroke_width(1),
        ))
        .map_err(e)?;
        area.draw(&Text::new(label, (50, y - 7), ("sans-serif", 13)))
            .map_err(e)?;
    }
    area.draw(&Text::new("(log scale)", (6, top - 30), ("sans-serif", 14)))
        .map_err(e)?;
    Ok(())
}

/// The colour bar's ticks from 10^lo to 10^hi: positions in 0…1 and their
/// labels with the unit, with as many significant digits as it takes for
/// the labels to differ (a narrow range such as 0.0631…0.0634 m would
/// otherwise print one number five times); fewer ticks when even six
/// digits cannot tell them apart.
pub fn bar_ticks(lo: f64, hi: f64, unit: &str) -> Vec<(f64, String)> {
    let label = |v: f64, digits: usize| {
        let text = if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) {
            format!("{v:.*e}", digits.saturating_sub(1))
        } else {
            // Significant digits: decimals from the magnitude.
            let decimals = (digits as i32 - 1 - v.abs().log10().floor() as i32).max(0) as usize;
            format!("{v:.decimals$}")
        };
        format!("{text} {unit}")
    };
    for ticks in [5usize, 3, 2] {
        for digits in 2..=6 {
            let list: Vec<(f64, String)> = (0..ticks)
                .map(|k| {
                    let t = if ticks == 1 {
                        0.5
                    } else {
                        k as f64 / (ticks - 1) as f64
                    };
                    (t, label(10f64.powf(lo + (hi - lo) * t), digits))
                })
                .collect();
            if list.windows(2).all(|w| w[0].1 != w[1].1) {
                return list;
            }
        }
    }
    vec![(0.5, label(10f64.powf((lo + hi) / 2.0), 6))]
}

#[allow(clippy::too_many_arguments)]
fn draw_heatmap<DB: DrawingBackend>(
    whole: DrawingArea<DB, Shift>,
    title: &str,
    (x_name, xs): (&str, &[f64]),
    (y_name, ys): (&str, &[f64]),
    values: &[Vec<f64>],
    failed: &[Vec<u32>],
    threshold: f64,
    unit: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let e = |e: plotters::drawing::DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e:?}");
    whole.fill(&WHITE).map_err(e)?;
    let (w, _) = whole.dim_in_pixel();
    let (area, bar) = whole.split_horizontally(w.saturating_sub(120));
    let logs: Vec<f64> = values
        .iter()
        .flatten()
        .filter(|v| v.is_finite() && **v > 0.0)
        .map(|v| v.log10())
        .collect();
    let (lo, hi) = logs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    let (nx, ny) = (xs.len(), ys.len());
    let mut ctx = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 20))
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..nx as f64, 0.0..ny as f64)
        .map_err(e)?;
    let fmt = |v: &[f64], p: &f64| {
        let i = p.floor() as usize;
        if (*p - i as f64 - 0.5).abs() < 1e-6 && i < v.len() {
            format!("{}", v[i])
        } else {
            String::new()
        }
    };
    ctx.configure_mesh()
        .disable_mesh()
        .x_desc(x_name)
        .y_desc(y_name)
        .x_labels(nx * 2 + 1)
        .y_labels(ny * 2 + 1)
        .x_label_formatter(&|p| fmt(xs, p))
        .y_label_formatter(&|p| fmt(ys, p))
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e)?;
    for (iy, row) in values.iter().enumerate() {
        for (ix, v) in row.iter().enumerate() {
            let (x0, y0) = (ix as f64, iy as f64);
            let color = if v.is_finite() && *v > 0.0 {
                let t = if hi > lo {
                    (v.log10() - lo) / (hi - lo)
                } else {
                    0.5
                };
                ViridisRGB::get_color(t)
            } else {
                RGBColor(200, 200, 200)
            };
            ctx.draw_series(std::iter::once(Rectangle::new(
                [(x0, y0), (x0 + 1.0, y0 + 1.0)],
                color.filled(),
            )))
            .map_err(e)?;
            if *v > threshold {
                ctx.draw_series(std::iter::once(Rectangle::new(
                    [(x0 + 0.04, y0 + 0.04), (x0 + 0.96, y0 + 0.96)],
                    RED.stroke_width(3),
                )))
                .map_err(e)?;
            }
            let n_failed = failed.get(iy).and_then(|r| r.get(ix)).copied().unwrap_or(0);
            if n_failed > 0 {
                // Failed runs: a red cross over the cell (see the legend).
                ctx.draw_series(std::iter::once(PathElement::new(
                    vec![(x0 + 0.08, y0 + 0.08), (x0 + 0.92, y0 + 0.92)],
                    RED.stroke_width(2),
                )))
                .map_err(e)?;
                ctx.draw_series(std::iter::once(PathElement::new(
                    vec![(x0 + 0.08, y0 + 0.92), (x0 + 0.92, y0 + 0.08)],
                    RED.stroke_width(2),
                )))
                .map_err(e)?;
                ctx.draw_series(std::iter::once(Text::new(
                    format!("{n_failed} failed"),
                    (x0 + 0.12, y0 + 0.85),
                    ("sans-serif", 12).into_font().color(&RED),
                )))
                .map_err(e)?;
            }
            let text = if v.is_finite() {
                if *v >= 100.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v:.3}")
                }
            } else if n_failed > 0 {
                "failed".into()
            } else {
                "—".into()
            };
            let style = ("sans-serif", 13).into_font().color(
                if v.is_finite() && hi > lo && (v.log10() - lo) / (hi - lo) > 0.6 {
                    &BLACK
                } else {
                    &WHITE
                },
            );
            ctx.draw_series(std::iter::once(Text::new(
                text,
                (x0 + 0.25, y0 + 0.55),
                style,
            )))
            .map_err(e)?;
        }
    }
    if lo.is_finite() {
        colour_bar(&bar, lo, hi.max(lo + 1e-9), unit)?;
    }
    let any_failed: u32 = failed.iter().flatten().sum();
    let (_, bar_h) = bar.dim_in_pixel();
    let legend = [
        (
            "red outline:".to_string(),
            format!("above {threshold} {unit}"),
        ),
        (
            "red cross:".to_string(),
            if any_failed > 0 {
                format!("runs failed ({any_failed})")
            } else {
                "runs failed (none)".to_string()
            },
        ),
        ("grey, —:".to_string(), "no run".to_string()),
    ];
    for (k, (a, b)) in legend.iter().enumerate() {
        let y = bar_h as i32 - 70 + 20 * k as i32;
        bar.draw(&Text::new(format!("{a} {b}"), (2, y), ("sans-serif", 11)))
            .map_err(e)?;
    }
    whole.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: `plot --log` joined the samples on either side of the
    /// ones it dropped, drawing slip_R between 3 and 6 s (about −1.5) as a
    /// line along the axis floor.
    #[test]
    fn a_log_plot_breaks_the_line_where_samples_are_not_positive() {
        let pts: Vec<(f64, f64)> = [1.0, 2.0, -1.5, -1.5, 0.0, 3.0, f64::NAN, 4.0]
            .iter()
            .enumerate()
            .map(|(k, y)| (k as f64, *y))
            .collect();
        let (parts, dropped) = pieces(&pts, false, true);
        assert_eq!(dropped, 4);
        assert_eq!(
            parts,
            vec![
                vec![(0.0, 1.0), (1.0, 2.0)],
                vec![(5.0, 3.0)],
                vec![(7.0, 4.0)]
            ]
        );
        let (parts, dropped) = pieces(&pts, false, false);
        assert_eq!((parts.len(), dropped), (2, 1));
        let chart = Chart {
            log_y: true,
            series: vec![Series {
                label: "slip_R".into(),
                xs: pts.iter().map(|p| p.0).collect(),
                ys: pts.iter().map(|p| p.1).collect(),
            }],
            ..Default::default()
        };
        assert_eq!(left_out(&chart), vec![("slip_R".to_string(), 4)]);
        // A log x axis leaves out the abscissae ≤ 0 (here the first, at
        // x = 0), on its own as well as with a log y axis.
        assert_eq!(pieces(&pts, true, false).1, 2);
        assert_eq!(pieces(&pts, true, true).1, 5);
        let mut log_x = chart;
        (log_x.log_x, log_x.log_y) = (true, false);
        assert_eq!(left_out(&log_x), vec![("slip_R".to_string(), 2)]);
        let dir = tempfile::tempdir().unwrap();
        assert!(write(&log_x, dir.path(), "log-x").unwrap().is_file());
    }
}
