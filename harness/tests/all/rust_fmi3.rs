//! rust-fmi (the `fmi` crate) imports the FMI 3.0 FMUs: Example 1 for 3 s
//! through its FMI 3.0 Co-Simulation importer in the master's order equals
//! the Rust master's FMI 2.0 run value for value, and the plant's Model
//! Exchange interface announces the slip onset as a time event and
//! switches the slip on there. Enabled by the `rust-fmi` feature.
#![cfg(feature = "rust-fmi")]

use crate::support;

use fmi::fmi3::import::Fmi3Import;
use fmi::fmi3::{CoSimulation, Common, Fmi3Model, GetSet, ModelExchange};
use fmi::EventFlags;

const MEASURED: [&str; 8] = [
    "x_M", "y_M", "theta", "dx_M", "dy_M", "dtheta", "dphi_R", "dphi_L",
];

fn fmi3_fmu(id: &str) -> std::path::PathBuf {
    let p = support::our_fmu(id);
    p.parent().unwrap().join("fmi3").join(format!("{id}.fmu"))
}

fn vrs(fmu: &std::path::Path, names: &[&str]) -> Vec<u32> {
    let xml = cosim_engine::archive::read_description_text(fmu).unwrap();
    let md = model_description::from_xml3(&xml).unwrap();
    names
        .iter()
        .map(|n| md.variable(n).unwrap().attributes().value_reference)
        .collect()
}

#[test]
fn rust_fmi_runs_the_fmi3_fmus_like_the_master_runs_the_fmi2_ones() {
    let (plant_path, ctrl_path) = (fmi3_fmu("wmr_plant"), fmi3_fmu("wmr_controller"));
    let plant_import: Fmi3Import = fmi::import::from_path(&plant_path).expect("imports");
    let ctrl_import: Fmi3Import = fmi::import::from_path(&ctrl_path).expect("imports");
    let mut plant = plant_import
        .instantiate_cs("plant", false, false, false, false, &[])
        .unwrap();
    let mut ctrl = ctrl_import
        .instantiate_cs("controller", false, false, false, false, &[])
        .unwrap();
    for inst in [&mut plant, &mut ctrl] {
        inst.enter_initialization_mode(None, 0.0, Some(3.0))
            .unwrap();
        inst.exit_initialization_mode().unwrap();
    }
    let p_meas = vrs(&plant_path, &MEASURED);
    let c_meas = vrs(&ctrl_path, &MEASURED);
    let p_tau = vrs(&plant_path, &["tau_R", "tau_L"]);
    let c_out = vrs(&ctrl_path, &["tau_R", "tau_L", "pos_error"]);
    let p_xp = vrs(&plant_path, &["x_P"]);
    let (mut meas, mut out, mut xp) = ([0.0; 8], [0.0; 3], [0.0; 1]);
    let mut rows = Vec::new();
    let h = 1e-3;
    for k in 0..=3000 {
        let t = k as f64 * h;
        plant.get_float64(&p_meas, &mut meas).unwrap();
        plant.get_float64(&p_xp, &mut xp).unwrap();
        ctrl.set_float64(&c_meas, &meas).unwrap();
        ctrl.get_float64(&c_out, &mut out).unwrap();
        plant.set_float64(&p_tau, &out[..2]).unwrap();
        rows.push((out[0], out[2], xp[0]));
        if k < 3000 {
            let (mut ev, mut term, mut early, mut last) = (true, true, true, -1.0);
            for inst in [&mut plant, &mut ctrl] {
                inst.do_step(t, h, true, &mut ev, &mut term, &mut early, &mut last)
                    .unwrap();
                assert!(!ev && !term && !early);
                assert_eq!(last, t + h);
            }
        }
    }
    support::assert_rows_match_master_example1(&rows, 3.0);
}

#[test]
fn rust_fmi_sees_the_plants_onset_as_a_time_event_in_model_exchange() {
    let path = fmi3_fmu("wmr_plant");
    let import: Fmi3Import = fmi::import::from_path(&path).unwrap();
    let mut me = import.instantiate_me("plant-me", false, false).unwrap();
    me.enter_initialization_mode(None, 0.0, None).unwrap();
    me.exit_initialization_mode().unwrap();
    let mut flags = EventFlags::default();
    me.update_discrete_states(&mut flags).unwrap();
    assert_eq!(flags.next_event_time, Some(2.0));
    assert_eq!(me.get_number_of_continuous_states().unwrap(), 5);
    me.enter_continuous_time_mode().unwrap();
    let (mut x, mut dx) = ([0.0; 5], [0.0; 5]);
    me.get_continuous_states(&mut x).unwrap();
    me.set_time(2.0).unwrap();
    me.set_continuous_states(&x).unwrap();
    me.get_continuous_state_derivatives(&mut dx).unwrap();
    let lat = vrs(&path, &["slip_lat"]);
    let mut v = [1.0];
    me.get_float64(&lat, &mut v).unwrap();
    assert_eq!(v[0], 0.0, "no slip before the event");
    me.enter_event_mode().unwrap();
    me.update_discrete_states(&mut flags).unwrap();
    assert_eq!(flags.next_event_time, None);
    me.get_float64(&lat, &mut v).unwrap();
    assert_eq!(v[0], 0.5, "slip on after the event");
}
