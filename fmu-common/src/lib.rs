//! What the plant and the controller FMU declare alike: the robot
//! parameters of docs/model.md §1 (the plant simulates them, the controller builds
//! its model M̂ from its own copy), the model info, and the entry point of
//! the `describe` binaries.

use fmi_export::{FmuModel, ModelInfo, Settable, Var};
use wmr_model::params::RobotParams;

/// A model that carries a copy of the robot parameters.
pub trait HasRobot {
    fn robot(&self) -> &RobotParams;
    fn robot_mut(&mut self) -> &mut RobotParams;
}

/// The nine robot parameters (docs/model.md §1) with value references
/// `first_vr ..= first_vr + 8`; `whose` ends each description ("of the
/// robot", "in the controller's model").
pub fn robot_parameters<M: HasRobot>(first_vr: u32, whose: &'static str) -> Vec<Var<M>> {
    let d = RobotParams::default();
    let describe = |text: &'static str| -> &'static str {
        Box::leak(format!("{text}{whose}").into_boxed_str())
    };
    vec![
        Var::real("m_G", first_vr, |m: &M| m.robot().m_g)
            .parameter(|m, v| m.robot_mut().m_g = v, d.m_g)
            .unit("kg")
            .min(0.0)
            .describe(describe("Platform mass")),
        Var::real("I_G", first_vr + 1, |m: &M| m.robot().i_g)
            .parameter(|m, v| m.robot_mut().i_g = v, d.i_g)
            .unit("kg.m2")
            .min(0.0)
            .describe(describe(
                "Platform inertia about the vertical axis through G",
            )),
        Var::real("a", first_vr + 2, |m: &M| m.robot().a)
            .parameter(|m, v| m.robot_mut().a = v, d.a)
            .unit("m")
            .describe(describe("Distance from M to the centre of mass G")),
        Var::real("C", first_vr + 3, |m: &M| m.robot().c)
            .parameter(|m, v| m.robot_mut().c = v, d.c)
            .unit("m")
            .describe(describe("Distance from M to the tracked point P")),
        Var::real("m_W", first_vr + 4, |m: &M| m.robot().m_w)
            .parameter(|m, v| m.robot_mut().m_w = v, d.m_w)
            .unit("kg")
            .min(0.0)
            .describe(describe("Mass of each driving wheel")),
        Var::real("I_W", first_vr + 5, |m: &M| m.robot().i_w)
            .parameter(|m, v| m.robot_mut().i_w = v, d.i_w)
            .unit("kg.m2")
            .min(0.0)
            .describe(describe("Wheel inertia about its axle")),
        Var::real("I_D", first_vr + 6, |m: &M| m.robot().i_d)
            .parameter(|m, v| m.robot_mut().i_d = v, d.i_d)
            .unit("kg.m2")
            .min(0.0)
            .describe(describe("Wheel inertia about a diameter")),
        Var::real("b", first_vr + 7, |m: &M| m.robot().b)
            .parameter(|m, v| m.robot_mut().b = v, d.b)
            .unit("m")
            .min(0.0)
            .describe(describe("Half the distance between the driving wheels")),
        Var::real("r", first_vr + 8, |m: &M| m.robot().r)
            .parameter(|m, v| m.robot_mut().r = v, d.r)
            .unit("m")
            .min(0.0)
            .describe(describe("Wheel radius")),
    ]
}

/// Model info with the project's shared facts (docs/model.md §11 default
/// experiment: 40 s at 1 ms).
pub fn model_info(identifier: &'static str, description: &'static str) -> ModelInfo {
    ModelInfo {
        model_name: identifier,
        model_identifier: identifier,
        description,
        author: "wmr-fmu developers",
        version: env!("CARGO_PKG_VERSION"),
        start_time: 0.0,
        stop_time: 40.0,
        step_size: 0.001,
    }
}

/// `main` of an FMU's `describe` binary: writes `modelDescription.xml` and
/// `documentation/index.html` into the folder given as the only argument.
pub fn describe_main<M: FmuModel>() {
    let id = M::table().info.model_identifier;
    let args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    let (fmi3, dir) = match args.as_slice() {
        [dir] => (false, dir),
        [flag, dir] if flag == "--fmi3" => (true, dir),
        _ => {
            eprintln!("usage: {id}-describe [--fmi3] OUTPUT_DIR");
            std::process::exit(2);
        }
    };
    let written = if fmi3 {
        fmi_export::write_description3_with::<M>(dir.as_ref(), &model_html())
    } else {
        fmi_export::write_description_with::<M>(dir.as_ref(), &model_html())
    };
    if let Err(e) = written {
        eprintln!(
            "{id}-describe: cannot write to {}: {e}",
            dir.to_string_lossy()
        );
        std::process::exit(1);
    }
}

/// `docs/model.md` (the equations, profiles, choices and the paper's
/// citation) as HTML for the FMUs' documentation page: plain HTML, the
/// equations as preformatted text, readable without a network.
pub fn model_html() -> String {
    const MODEL: &str = include_str!("../../docs/model.md");
    let mut html = String::from("<section id=\"model\">\n");
    let parser = pulldown_cmark::Parser::new_ext(MODEL, pulldown_cmark::Options::ENABLE_TABLES);
    pulldown_cmark::html::push_html(&mut html, parser);
    html.push_str("</section>\n");
    // The page has its own <h1>: the model's headings go one level down.
    html.replace("<h1>", "<h2>")
        .replace("</h1>", "</h2>")
        .replace("<h2>", "<h3>")
        .replace("</h2>", "</h3>")
        .replacen("<h3>", "<h2>", 1)
        .replacen("</h3>", "</h2>", 1)
}

#[cfg(test)]
mod tests {
    /// The documentation page carries the model (its
    /// equations, profiles and citation), not only the variable table.
    #[test]
    fn the_documentation_page_carries_the_model_and_its_citation() {
        let html = super::model_html();
        for needle in [
            "Neural network-based adaptive tracking control",
            "M v̇ = τ − B v − Q γ̈",
            "dŴ/dt = H1",
            "τ_d = [3 + sin 0.5t, 2.5 + cos 0.4t]",
            "<table>",
        ] {
            assert!(html.contains(needle), "{needle} missing");
        }
        assert!(!html.contains("<h1>"));
    }
}
