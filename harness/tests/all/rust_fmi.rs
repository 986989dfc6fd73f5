//! rust-fmi (the `fmi` crate) as an independent importer of our packaged
//! FMUs: Example 1 for 3 s in the master's documented order, compared with
//! the Rust master value by value. Enabled by the `rust-fmi` feature (the
//! crate needs libclang to build); `cargo xtask test` turns it on.
#![cfg(feature = "rust-fmi")]

use crate::support;

use cosim_engine::FmuArchive;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use support::our_fmu;

const MEASURED: [&str; 8] = [
    "x_M", "y_M", "theta", "dx_M", "dy_M", "dtheta", "dphi_R", "dphi_L",
];

fn vrs(fmu: &std::path::Path, names: &[&str]) -> Vec<u32> {
    let md = FmuArchive::open(fmu).unwrap().description;
    names
        .iter()
        .map(|n| md.variable(n).unwrap().value_reference)
        .collect()
}

#[test]
fn rust_fmi_runs_example_1_like_the_master() {
    let (plant_path, ctrl_path) = (our_fmu("wmr_plant"), our_fmu("wmr_controller"));
    let plant_import: Fmi2Import =
        fmi::import::from_path(&plant_path).expect("rust-fmi imports wmr_plant");
    let ctrl_import: Fmi2Import =
        fmi::import::from_path(&ctrl_path).expect("rust-fmi imports wmr_controller");
    let mut plant = plant_import.instantiate_cs("plant", false, false).unwrap();
    let mut ctrl = ctrl_import
        .instantiate_cs("controller", false, false)
        .unwrap();
    for inst in [&mut plant, &mut ctrl] {
        inst.setup_experiment(None, 0.0, Some(3.0)).unwrap();
        inst.enter_initialization_mode().unwrap();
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
        plant.get_real(&p_meas, &mut meas).unwrap();
        plant.get_real(&p_xp, &mut xp).unwrap();
        ctrl.set_real(&c_meas, &meas).unwrap();
        ctrl.get_real(&c_out, &mut out).unwrap();
        plant.set_real(&p_tau, &out[..2]).unwrap();
        rows.push((out[0], out[2], xp[0]));
        if k < 3000 {
            plant.do_step(t, h, true).unwrap();
            ctrl.do_step(t, h, true).unwrap();
        }
    }

    support::assert_rows_match_master_example1(&rows, 3.0);
}
