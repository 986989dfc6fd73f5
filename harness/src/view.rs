//! `index.html`: a self-contained interactive view of one run's results —
//! zoomable time plots of any recorded variable (uPlot, vendored from the
//! npm registry and embedded, so the page loads nothing from anywhere and
//! works offline), the x–y path of P and D when they are recorded, and the
//! run's report (metrics table, provenance) rendered from `report.md`.
//!
//! The page sets `window.viewReady = true` once everything is drawn, and
//! `window.viewStats` (series plotted, points per series), for tests that
//! drive it in a browser.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};

use cosim_engine::record::{write_number, Results};

const UPLOT_JS: &str = include_str!("../assets/uplot/uPlot.iife.min.js");
const UPLOT_CSS: &str = include_str!("../assets/uplot/uPlot.min.css");

/// At most this many points per series go into the page (evenly thinned,
/// the last one kept): a 40 s run at 1 ms stays a page of a few MB.
const MAX_POINTS: usize = 3000;

fn thin_indices(n: usize) -> Vec<usize> {
    let stride = n.div_ceil(MAX_POINTS).max(1);
    let mut idx: Vec<usize> = (0..n).step_by(stride).collect();
    if n > 0 && idx.last() != Some(&(n - 1)) {
        idx.push(n - 1);
    }
    idx
}

/// A JSON string literal (also safe inside a `<script>` element).
fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '<' => out.push_str("\\u003c"),
            '>' => out.push_str("\\u003e"),
            '&' => out.push_str("\\u0026"),
            c if (c as u32) < 0x20 || c == '\u{2028}' || c == '\u{2029}' => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn json_numbers(v: &[f64], idx: &[usize]) -> String {
    let mut out = Vec::with_capacity(idx.len() * 12);
    out.push(b'[');
    for (k, &i) in idx.iter().enumerate() {
        if k > 0 {
            out.push(b',');
        }
        let x = v[i];
        if x.is_finite() {
            let _ = write_number(&mut out, x);
        } else {
            out.extend_from_slice(b"null");
        }
    }
    out.push(b']');
    String::from_utf8(out).expect("numbers are ASCII")
}

/// The report's Markdown as HTML (tables on). Images stay relative links,
/// so the run's PNGs beside the page show in it.
fn report_html(markdown: &str) -> String {
    let parser = pulldown_cmark::Parser::new_ext(markdown, pulldown_cmark::Options::ENABLE_TABLES);
    let mut html = String::new();
    pulldown_cmark::html::push_html(&mut html, parser);
    html
}

/// Write the view of `results` (with the run's report, if any) to `path`.
pub fn write(results: &Results, title: &str, report_md: Option<&str>, path: &Path) -> Result<()> {
    let idx = thin_indices(results.time().len());
    let mut data = String::from("{\"title\":");
    data += &json_string(title);
    data += ",\"t\":";
    data += &json_numbers(results.time(), &idx);
    data += ",\"series\":[";
    let mut first = true;
    for k in 1..results.names.len() {
        if !results.is_numeric(k) {
            continue;
        }
        if !first {
            data.push(',');
        }
        first = false;
        let _ = write!(
            data,
            "{{\"name\":{},\"unit\":{},\"values\":{}}}",
            json_string(&results.names[k]),
            json_string(results.units[k].as_deref().unwrap_or("")),
            json_numbers(&results.columns[k], &idx)
        );
    }
    data += "]}";
    let report = report_md.map(report_html).unwrap_or_default();
    let html = format!(
        r##"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title_html}: results</title>
<style>{UPLOT_CSS}</style>
<style>
body {{ font-family: sans-serif; margin: 1.5em auto; max-width: 76em; color: #222; }}
#layout {{ display: flex; gap: 1.5em; align-items: flex-start; }}
#vars {{ max-height: 34em; overflow-y: auto; min-width: 15em; font-size: 0.9em; }}
#vars label {{ display: block; white-space: nowrap; }}
table {{ border-collapse: collapse; }}
td, th {{ border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: left; }}
#path {{ border: 1px solid #ccc; }}
.hint {{ color: #666; font-size: 0.9em; }}
</style>
<script>{UPLOT_JS}</script>
</head>
<body>
<h1>{title_html}</h1>
<p class="hint">Drag across the time plot to zoom in, double-click to zoom out; tick variables
to plot them. Everything on this page is in this one file.</p>
<div id="layout">
  <div id="vars"></div>
  <div><div id="timeplot"></div></div>
</div>
<h2 id="path-title">Path in the plane</h2>
<canvas id="path" width="640" height="480"></canvas>
<div id="report">{report}</div>
<script>
const DATA = {data};
// Okabe–Ito colours (colour-blind safe), as in the PNG plots.
const COLOURS = ["#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9", "#000000"];
const DASHES = [[], [10, 6], [3, 4]];
function find(suffix) {{
  return DATA.series.find(s => s.name === suffix || s.name.endsWith("." + suffix));
}}
let plot = null;
function selected() {{
  return Array.from(document.querySelectorAll("#vars input:checked")).map(i => DATA.series[+i.value]);
}}
function draw() {{
  const chosen = selected();
  const el = document.getElementById("timeplot");
  if (plot) {{ plot.destroy(); plot = null; }}
  el.innerHTML = "";
  const opts = {{
    title: DATA.title,
    width: 860,
    height: 480,
    scales: {{ x: {{ time: false }} }},
    axes: [{{ label: "t [s]" }}, {{ label: chosen.length === 1 && chosen[0].unit ? chosen[0].name + " [" + chosen[0].unit + "]" : "value" }}],
    series: [{{ label: "t [s]" }}].concat(chosen.map((s, i) => ({{
      label: s.name + (s.unit ? " [" + s.unit + "]" : ""),
      stroke: COLOURS[i % COLOURS.length],
      dash: DASHES[i % DASHES.length],
      width: 2,
    }}))),
    cursor: {{ drag: {{ x: true, y: false }} }},
  }};
  plot = new uPlot(opts, [DATA.t].concat(chosen.map(s => s.values)), el);
  window.viewStats = {{ series: chosen.length, points: DATA.t.length }};
}}
function drawPath() {{
  const c = document.getElementById("path");
  const pairs = [["x_D", "y_D", "desired D"], ["x_P", "y_P", "robot point P"]]
    .map(([x, y, label]) => [find(x), find(y), label]).filter(([x, y]) => x && y);
  if (pairs.length === 0) {{
    c.style.display = "none";
    document.getElementById("path-title").style.display = "none";
    return 0;
  }}
  const g = c.getContext("2d");
  g.fillStyle = "#fff"; g.fillRect(0, 0, c.width, c.height);
  let xs = [], ys = [];
  for (const [x, y] of pairs) {{ xs = xs.concat(x.values.filter(v => v !== null)); ys = ys.concat(y.values.filter(v => v !== null)); }}
  const x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
  const m = 30, s = Math.min((c.width - 2 * m) / Math.max(x1 - x0, 1e-9), (c.height - 2 * m) / Math.max(y1 - y0, 1e-9));
  const px = v => m + (v - x0) * s, py = v => c.height - m - (v - y0) * s;
  pairs.forEach(([x, y, label], i) => {{
    g.strokeStyle = COLOURS[i % COLOURS.length]; g.lineWidth = 2; g.setLineDash(DASHES[(i + 1) % DASHES.length]);
    g.beginPath();
    x.values.forEach((v, k) => {{ if (v === null || y.values[k] === null) return; k === 0 ? g.moveTo(px(v), py(y.values[k])) : g.lineTo(px(v), py(y.values[k])); }});
    g.stroke();
    g.setLineDash([]); g.fillStyle = COLOURS[i % COLOURS.length];
    g.fillRect(c.width - 190, 16 + 20 * i, 24, 4);
    g.fillStyle = "#222"; g.font = "13px sans-serif"; g.fillText(label, c.width - 160, 22 + 20 * i);
  }});
  return pairs.length;
}}
const vars = document.getElementById("vars");
const defaults = ["pos_error"].map(find).filter(Boolean);
const initial = defaults.length ? defaults : DATA.series.slice(0, 3);
DATA.series.forEach((s, i) => {{
  const l = document.createElement("label");
  const box = document.createElement("input");
  box.type = "checkbox"; box.value = i; box.checked = initial.includes(s);
  box.addEventListener("change", draw);
  l.appendChild(box); l.appendChild(document.createTextNode(" " + s.name + (s.unit ? " [" + s.unit + "]" : "")));
  vars.appendChild(l);
}});
draw();
window.viewPaths = drawPath();
window.viewReady = true;
</script>
</body>
</html>
"##,
        title_html = title
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;"),
    );
    std::fs::write(path, html).with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_is_self_contained_and_escapes_what_it_embeds() {
        let r = Results {
            names: vec!["time".into(), "a.x</script>".into(), "a.s".into()],
            units: vec![None, Some("m".into()), None],
            columns: vec![vec![0.0, 1.0], vec![f64::NAN, 2.5], vec![f64::NAN; 2]],
            texts: vec![None, None, Some(vec!["p".into(), "q".into()])],
        };
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("index.html");
        write(&r, "t & <b>", Some("| a | b |\n|---|---|\n| 1 | 2 |\n"), &p).unwrap();
        let html = std::fs::read_to_string(&p).unwrap();
        assert!(
            !html.contains("a.x</script>"),
            "names are escaped inside the script"
        );
        assert!(html.contains("\"values\":[null,2.5]"));
        assert!(!html.contains("\"a.s\""), "text columns are not plotted");
        assert!(html.contains("<table>"), "the report's table is rendered");
        assert!(html.contains("t &amp; &lt;b&gt;"));
        // Nothing is loaded from elsewhere.
        assert!(!html.contains("<script src") && !html.contains("<link "));
        let idx = thin_indices(10_001);
        assert!(idx.len() <= MAX_POINTS + 1 && idx.last() == Some(&10_000));
    }
}
