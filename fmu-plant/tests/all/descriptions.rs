//! The FMI 2.0 and FMI 3.0 descriptions of `wmr_plant` come from the one
//! variable table and declare the same variables, states and dependencies.

#[test]
fn fmi3_description_declares_what_the_fmi2_one_does() {
    fmu_testkit::check_fmi3_matches_fmi2::<wmr_plant::PlantFmu>();
}

/// Regression: the FMI 3.0 dependencies omitted the independent variable,
/// although the slip outputs and the wheel accelerations change with time
/// alone (the profiles, docs/model.md §4). The description and
/// fmi3GetVariableDependencies list it.
#[test]
fn outputs_and_derivatives_that_change_with_time_list_it() {
    use fmi_export::fmi3::xml::model_description3;
    use fmi_export::FmuModel;
    use fmi_export::TIME_VR;
    let md = model_description3(wmr_plant::PlantFmu::table());
    let vr = |name: &str| md.variable(name).unwrap().attributes().value_reference;
    let deps = |list: &[fmi_export::model_description::fmi3::Unknown3], name: &str| {
        list.iter()
            .find(|u| u.value_reference == vr(name))
            .and_then(|u| u.dependencies.clone())
            .unwrap()
            .0
    };
    let s = &md.model_structure;
    for name in ["slip_R", "slip_L", "slip_lat", "dx_M", "dtheta"] {
        assert!(deps(&s.outputs, name).contains(&TIME_VR), "{name}");
    }
    for name in ["der(dphi_R)", "der(dphi_L)", "der(x_M)", "der(theta)"] {
        assert!(
            deps(&s.continuous_state_derivatives, name).contains(&TIME_VR),
            "{name}"
        );
    }
    // The point P is the pose's alone.
    assert!(!deps(&s.outputs, "x_P").contains(&TIME_VR));
}
