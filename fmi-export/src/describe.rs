//! What each FMU crate's describe program writes: `modelDescription.xml`
//! in either version ([`crate::fmi2::xml`], [`crate::fmi3::xml`]) and
//! `documentation/index.html`, all from the model's [`ModelTable`].

use crate::description_common::{build_info, loads_on};
use crate::model::FmuModel;
use crate::table::ModelTable;
use crate::{fmi2, fmi3};
use model_description::Causality;

/// Write `modelDescription.xml` and `documentation/index.html` of the model
/// into `dir` (the entry point of each FMU crate's `describe` binary).
pub fn write_description<M: FmuModel>(dir: &std::path::Path) -> std::io::Result<()> {
    write_description_with::<M>(dir, "")
}

/// Write the FMI 3.0 `modelDescription.xml` of the model into `dir`, from
/// the same table (and the same documentation page beside it).
pub fn write_description3_with<M: FmuModel>(
    dir: &std::path::Path,
    model_html: &str,
) -> std::io::Result<()> {
    let table = M::table();
    std::fs::create_dir_all(dir.join("documentation"))?;
    std::fs::write(
        dir.join("modelDescription.xml"),
        fmi3::xml::model_description3_xml(table),
    )?;
    std::fs::write(
        dir.join("documentation/index.html"),
        documentation_html_with(table, model_html),
    )?;
    Ok(())
}

/// [`write_description`] with the model's own documentation (HTML) on the
/// documentation page.
pub fn write_description_with<M: FmuModel>(
    dir: &std::path::Path,
    model_html: &str,
) -> std::io::Result<()> {
    let table = M::table();
    std::fs::create_dir_all(dir.join("documentation"))?;
    std::fs::write(
        dir.join("modelDescription.xml"),
        fmi2::xml::model_description_xml(table),
    )?;
    std::fs::write(
        dir.join("documentation/index.html"),
        documentation_html_with(table, model_html),
    )?;
    Ok(())
}

/// The state names for the documentation, shortened when there are many.
fn state_summary<M>(table: &ModelTable<M>) -> String {
    let names: Vec<&str> = table.state_pairs().map(|(s, _)| s.name).collect();
    match names.len() {
        0 => "none".into(),
        n if n <= 8 => names.join(", "),
        n => format!("{}, …, {}", names[..3].join(", "), names[n - 1]),
    }
}

/// What FMI 3.0 declares instead of the arrays' scalar elements.
fn array_summary<M>(table: &ModelTable<M>) -> String {
    use crate::table::Dim;
    if table.arrays.is_empty() {
        return String::new();
    }
    let dim = |d: Dim| match d {
        Dim::Fixed(n) => n.to_string(),
        Dim::Of(p) => format!("<code>{}</code>", html_escape(p)),
    };
    let arrays: Vec<String> = table
        .arrays
        .iter()
        .map(|a| {
            format!(
                "<code>{}</code> ({} × {}, value reference {}, derivative {})",
                html_escape(a.name),
                dim(a.dims[0]),
                dim(a.dims[1]),
                a.value_reference,
                a.value_reference + 1
            )
        })
        .collect();
    format!(
        " FMI 2.0 declares these states as the scalar elements listed below for the start values \
         of the structural parameters (fixed in Model Exchange); FMI 3.0 declares them as the \
         arrays {}, row by row, sized by the structural parameters, which are set in \
         Configuration Mode — so the number of states follows them in FMI 3.0 Model Exchange too.",
        arrays.join(", ")
    )
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `documentation/index.html`: the model, its capabilities and one table row
/// per variable, from the same declaration as the model description.
pub fn documentation_html<M>(table: &ModelTable<M>) -> String {
    documentation_html_with(table, "")
}

/// The documentation page with `model_html` (the model's equations,
/// profiles and citation, as HTML) after the summary and before the
/// variable table.
pub fn documentation_html_with<M>(table: &ModelTable<M>, model_html: &str) -> String {
    let info = &table.info;
    let mut rows = String::new();
    for v in &table.vars {
        let deps = match v.depends_on.as_deref() {
            None if v.causality == Causality::Output || v.is_derivative() => {
                "all inputs and states".to_string()
            }
            None => String::new(),
            Some([]) => "none".to_string(),
            Some(d) => d.join(", "),
        };
        let range = match (v.min, v.max) {
            (None, None) => String::new(),
            (lo, hi) => format!(
                "[{}, {}]",
                lo.map_or("-∞".into(), |x| x.to_string()),
                hi.map_or("∞".into(), |x| x.to_string())
            ),
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{:?}</td><td>{:?}</td>\
             <td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            html_escape(v.name),
            v.value_reference,
            match v.enumeration {
                Some(e) => format!(
                    "Integer ({}: {})",
                    e.name,
                    e.items
                        .iter()
                        .map(|(n, val, _)| format!("{val} = {n}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                None if v.structural => format!(
                    "{} (FMI 3.0: UInt64 structural parameter{})",
                    v.base_type(),
                    if v.fmi3_only { "; FMI 3.0 only" } else { "" }
                ),
                None => v.base_type().to_string(),
            },
            v.causality,
            v.variability,
            v.start_text().map(|s| html_escape(&s)).unwrap_or_default(),
            html_escape(v.unit.unwrap_or("")),
            html_escape(&range),
            html_escape(&deps),
            html_escape(v.description),
        ));
    }
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\">\
         <title>{name}</title>\n<style>body{{font-family:sans-serif;max-width:80em;margin:2em auto}}\
         table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:.2em .5em;text-align:left}}</style>\
         </head>\n<body>\n<h1>{name}</h1>\n<p>{desc}</p>\n\
         <p>Co-Simulation and Model Exchange, as an FMI 2.0 FMU (GUID <code>{guid}</code>) and an \
         FMI 3.0 FMU (instantiation token <code>{token}</code>) with the same binary; model \
         identifier <code>{id}</code>, version {version}.</p>\n\
         <p>Default experiment: {t0} s to {t1} s, communication step {h} s. Any step size is accepted; \
         the FMU state can be saved, restored and serialized.</p>\n\
         <p>Model Exchange: {nx} continuous states ({states}), {ni} event indicators.{arrays}</p>\n\
         <p>Binary: <code>binaries/linux64/{id}.so</code> (FMI 2.0), \
         <code>binaries/x86_64-linux/{id}.so</code> (FMI 3.0), {build}. It loads on {loads}.</p>\n\
         {model}\n\
         <h2>Variables</h2>\n<table>\n<tr><th>name</th><th>value reference</th><th>type</th>\
         <th>causality</th><th>variability</th><th>start</th><th>unit</th><th>range</th>\
         <th>direct dependencies</th><th>description</th></tr>\n{rows}</table>\n</body>\n</html>\n",
        name = html_escape(info.model_name),
        desc = html_escape(info.description),
        id = html_escape(info.model_identifier),
        guid = html_escape(table.guid()),
        token = html_escape(table.instantiation_token()),
        version = html_escape(info.version),
        t0 = info.start_time,
        t1 = info.stop_time,
        h = info.step_size,
        model = model_html,
        arrays = array_summary(table),
        nx = table.state_count(),
        states = html_escape(&state_summary(table)),
        ni = table.event_indicators,
        build = html_escape(&build_info()),
        loads = html_escape(&loads_on()),
    )
}
