//! The master against the model without FMI: Example 1 through both
//! packaged FMUs gives, step for step, the bits of `wmr_model::closed_loop`
//! (the same math stepped together in one process).

use crate::support;

use cosim_engine::scenario::Overrides;
use support::{example_with, run_in};

#[test]
fn master_matches_the_monolithic_closed_loop_bit_for_bit() {
    use wmr_model::closed_loop::ClosedLoop;
    use wmr_model::controller::{Controller, ControllerConfig, Weights};
    use wmr_model::plant::{InitialCondition, Plant};
    let dir = tempfile::tempdir().unwrap();
    let ov = Overrides {
        stop_time: Some(3.0),
        ..Default::default()
    };
    let r = run_in(dir.path(), example_with("example1-nn", &ov)).unwrap();
    let plant = Plant::new(
        Default::default(),
        Default::default(),
        Default::default(),
        InitialCondition::default(),
    );
    let mut cl = ClosedLoop::new(
        plant,
        Controller::new(ControllerConfig::default()),
        Weights::init(10, 0.0, 1.0, 1),
    );
    let (mut taus, mut xs) = (Vec::new(), Vec::new());
    cl.run(1e-3, 3000, |_, x| {
        taus.push(x.control.tau[0]);
        xs.push(x.plant.x_p);
    });
    let first_difference = |a: &[f64], b: &[f64]| a.iter().zip(b).position(|(x, y)| x != y);
    let tau = r.column("controller.tau_R").unwrap();
    let xp = r.column("plant.x_P").unwrap();
    assert_eq!(tau.len(), 3001);
    if let Some(k) = first_difference(tau, &taus) {
        panic!(
            "tau_R differs first at step {k}: master {} vs monolithic {}",
            tau[k], taus[k]
        );
    }
    if let Some(k) = first_difference(xp, &xs) {
        panic!(
            "x_P differs first at step {k}: master {} vs monolithic {}",
            xp[k], xs[k]
        );
    }
}
