//! The Model Exchange group's Jacobian from the members' directional
//! derivatives (the implicit solvers' products, `me::tangent`) against
//! forward differences of the group's right-hand side, for the closed
//! loop in one group (the chain rule through the exchange: the
//! controller's torques into the plant, the plant's measurements into the
//! controller) and for the plant alone.

use std::path::Path;
use std::sync::atomic::AtomicU64;

use cosim_engine::record::Recorder;
use cosim_engine::scenario::{Overrides, Scenario};
use cosim_engine::slave::Verbosity;
use cosim_engine::system::System;

use crate::support::example_text;

/// Run `text` to its stop time with `solver`, then both Jacobians of
/// group 0 (exact, differences) and the group's size.
fn jacobians(dir: &Path, text: &str, solver: &str) -> (Vec<f64>, Vec<f64>, usize, String) {
    let ov = Overrides {
        stop_time: Some(0.7),
        solver: Some(solver.into()),
        ..Default::default()
    };
    let s = Scenario::parse(text, "jacobian", None, &ov).unwrap();
    let mut sys = System::build(s, Verbosity::Quiet).unwrap();
    let mut rec = Recorder::create(&dir.join("run.csv"), &sys.columns()).unwrap();
    sys.run(&mut rec, &AtomicU64::new(0)).unwrap();
    let busy = sys.busy.clone();
    let g = &mut sys.groups[0];
    assert!(
        g.exact_jacobian(),
        "the group does not use directional derivatives"
    );
    let before = g.stats();
    let exact = g.jacobian(&mut sys.slaves, &busy, true).unwrap();
    let fd = g.jacobian(&mut sys.slaves, &busy, false).unwrap();
    let after = g.stats();
    let n = g.states().len();
    // The exact columns cost directional-derivative calls and no
    // right-hand side; the differences n + 1 right-hand sides.
    assert!(after.directional > before.directional);
    assert_eq!(after.rhs - before.rhs, n as u64 + 1);
    if solver == "bdf" {
        assert!(
            before.directional > 0,
            "bdf took no exact Jacobian: {before:?}"
        );
    }
    let report = format!("{before:?}");
    sys.finish().unwrap();
    (exact, fd, n, report)
}

fn compare(exact: &[f64], fd: &[f64], n: usize, what: &str) {
    let scale = exact.iter().fold(1.0_f64, |a, b| a.max(b.abs()));
    let mut worst = 0.0_f64;
    for i in 0..n {
        for j in 0..n {
            let (e, f) = (exact[i * n + j], fd[i * n + j]);
            let d = (e - f).abs() / (1.0 + e.abs());
            worst = worst.max(d);
            assert!(
                (e - f).abs() <= 1e-5 * (scale + e.abs()),
                "{what}: J[{i},{j}] = {e} exact, {f} by differences"
            );
        }
    }
    // The exact Jacobian is not the differences' by accident: they differ
    // by the differences' truncation error, somewhere.
    assert!(exact != fd, "{what}: identical to the differences");
    println!("{what}: {n} x {n}, largest |J| {scale:.3e}, worst relative difference {worst:.1e}");
}

#[test]
fn the_closed_loop_group_jacobian_is_the_chain_rule_through_the_exchange() {
    let dir = tempfile::tempdir().unwrap();
    let text = example_text("model-exchange/example1-me");
    let (exact, fd, n, stats) = jacobians(dir.path(), &text, "bdf");
    assert_eq!(n, 77);
    compare(&exact, &fd, n, "closed loop (plant + controller)");
    println!("bdf to 0.7 s: {stats}");
    // The plant's accelerations depend on the controller's weights only
    // through the torques: a nonzero block that only the chain rule finds.
    let plant_rows = 3..5;
    let weight_cols = 5..n;
    assert!(plant_rows
        .clone()
        .any(|i| weight_cols.clone().any(|j| exact[i * n + j] != 0.0)));
}

#[test]
fn the_plant_alone_group_jacobian_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let text = example_text("model-exchange/example1-me-plant");
    let (exact, fd, n, _) = jacobians(dir.path(), &text, "esdirk34");
    assert_eq!(n, 5);
    compare(&exact, &fd, n, "plant");
}

/// The FMI 3.0 plant (scalar states): its directional derivatives reach
/// the solver through fmi3GetDirectionalDerivative, the states' value
/// references through the FMI 3.0 description's derivative indices.
#[test]
fn the_fmi3_plant_group_jacobian_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = crate::support::our_fmu("fmi3/wmr_plant");
    let text = format!(
        "name = \"plant3\"\nstop_time = 1.0\nstep = 0.01\n[[instance]]\nname = \"plant\"\n\
         fmu = \"{}\"\ninterface = \"me\"\n\
         parameters = {{ slip_profile = 1, disturbance_profile = 1, tau_R = 6.0, tau_L = 5.0 }}\n",
        fmu.display()
    );
    let (exact, fd, n, _) = jacobians(dir.path(), &text, "bdf");
    assert_eq!(n, 5);
    compare(&exact, &fd, n, "FMI 3.0 plant");
}
