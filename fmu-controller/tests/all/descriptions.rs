//! The FMI 2.0 and FMI 3.0 descriptions of `wmr_controller` come from the one
//! variable table and declare the same variables, states and dependencies.

#[test]
fn fmi3_description_declares_what_the_fmi2_one_does() {
    fmu_testkit::check_fmi3_matches_fmi2::<wmr_controller::ControllerFmu>();
}

/// Regression: the FMI 3.0 dependencies omitted the independent variable:
/// `x_D` listed only `x_D_in`, but the built-in trajectories move with time
/// alone, and so do the errors computed from them.
#[test]
fn outputs_that_change_with_time_list_it() {
    use fmi_export::fmi3::xml::model_description3;
    use fmi_export::FmuModel;
    use fmi_export::TIME_VR;
    let md = model_description3(wmr_controller::ControllerFmu::table());
    let vr = |name: &str| md.variable(name).unwrap().attributes().value_reference;
    let deps = |name: &str| {
        md.model_structure
            .outputs
            .iter()
            .find(|u| u.value_reference == vr(name))
            .unwrap()
            .dependencies
            .clone()
    };
    for name in ["x_D", "y_D", "e_1", "phi_2", "pos_error", "h_clamped"] {
        assert!(deps(name).unwrap().0.contains(&TIME_VR), "{name}");
    }
    // The torques depend on every known (no list), the weight norms on the
    // weights alone.
    assert!(deps("tau_R").is_none());
    assert!(!deps("W_norm").unwrap().0.contains(&TIME_VR));
}
