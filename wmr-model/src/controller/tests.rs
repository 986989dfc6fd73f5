//! Controller checks against independent evaluations and closed-loop
//! behaviour with the plant math.

use super::*;
use crate::closed_loop::ClosedLoop;
use crate::plant::{InitialCondition, Plant};
use crate::profiles::{DisturbanceProfile, SlipProfile};

fn sample() -> (Measurement, Target) {
    let m = Measurement {
        x_m: 0.2,
        y_m: 0.1,
        theta: 0.3,
        dx_m: 0.4,
        dy_m: -0.1,
        dtheta: 0.2,
        dphi_r: 3.0,
        dphi_l: 2.0,
    };
    (m, Line::default().at(1.0))
}

/// Both laws at a fixed input vector, recomputed here from docs/model.md with
/// general matrix inverses.
#[test]
fn torques_of_both_laws_at_a_fixed_input() {
    let (m, d) = sample();
    let robot = RobotParams::default();
    let lam = Vector2::new(2.0, 2.0);
    let k = Vector2::new(6.0, 6.0);
    let ec = ErrorCoordinates::new(&robot, &lam, 0.05, &m, &d);
    let hinv = ec.h.try_inverse().unwrap();
    let m_hat = robot.dynamics().mass * 0.7;
    let mu = 0.15 * (3.0 - 2.0) / 0.6;

    let c = 0.5;
    let weights = Weights::init(10, c, c, 0);
    let mut nn = Controller::new(ControllerConfig::default());
    let xsum = 1.0 + 3.0 + 2.0 + ec.kappa[0] + ec.kappa[1];
    let f = c * (1.0 + 10.0 * nn::sig(c * xsum));
    let tau_nn = m_hat * hinv * (-k.component_mul(&ec.phi) - Vector2::new(f, f));
    let got = nn.evaluate(1.0, &m, &Target::default(), &weights).tau;
    assert!((got - tau_nn).norm() < 1e-10, "{got} vs {tau_nn}");

    let mut fl = Controller::new(ControllerConfig {
        law: Law::FeedbackLinearization,
        ..Default::default()
    });
    let b_hat = 0.7 * 10.0 * 0.2 * 0.0225 / 0.6 * mu;
    let tau_fl = m_hat * (hinv * (-k.component_mul(&ec.phi)) - ec.kappa)
        + Vector2::new(b_hat * 2.0, -b_hat * 3.0);
    let got = fl.evaluate(1.0, &m, &Target::default(), &weights).tau;
    assert!((got - tau_fl).norm() < 1e-10, "{got} vs {tau_fl}");
}

#[test]
fn tau_max_clips_the_law() {
    let (m, _) = sample();
    let w = Weights::init(10, 0.5, 0.5, 0);
    let free =
        Controller::new(ControllerConfig::default()).evaluate(1.0, &m, &Target::default(), &w);
    let lim = free.tau.amax() / 2.0;
    let mut c = Controller::new(ControllerConfig {
        tau_max: lim,
        ..Default::default()
    });
    let clipped = c.evaluate(1.0, &m, &Target::default(), &w).tau;
    assert!(clipped.amax() <= lim && clipped.amax() == lim);
}

fn plant(slip: bool, dist: bool) -> Plant {
    Plant::new(
        RobotParams::default(),
        SlipProfile {
            kind: i32::from(slip),
            ..Default::default()
        },
        DisturbanceProfile {
            kind: i32::from(dist),
            ..Default::default()
        },
        InitialCondition::default(),
    )
}

/// With slip and disturbance off and M̂ = M, law 1 cancels the dynamics
/// exactly: φ(t) = φ(0) e^(−K t) up to the zero-order hold of the torques.
#[test]
fn feedback_linearization_on_the_true_model_decays_like_exp_minus_kt() {
    let cfg = ControllerConfig {
        law: Law::FeedbackLinearization,
        m_hat_scale: 1.0,
        ..Default::default()
    };
    let mut cl = ClosedLoop::new(
        plant(false, false),
        Controller::new(cfg),
        Weights::init(10, 0.0, 1.0, 1),
    );
    let mut phis = Vec::new();
    cl.run(1e-3, 801, |t, x| phis.push((t, x.control.ec.phi)));
    let phi0 = phis[0].1;
    for &(t, phi) in phis.iter().step_by(100).skip(1) {
        let expected = phi0 * (-6.0 * t).exp();
        let err = (phi - expected).norm() / phi0.norm();
        assert!(
            err < 0.01,
            "t = {t}: φ = {phi}, e^(−Kt) φ0 = {expected}, relative error {err}"
        );
    }
}

fn final_error(law: Law, trajectory: Trajectory, seconds: f64) -> (f64, f64) {
    let cfg = ControllerConfig {
        law,
        trajectory,
        ..Default::default()
    };
    let mut cl = ClosedLoop::new(
        plant(true, true),
        Controller::new(cfg),
        Weights::init(10, 0.0, 1.0, 1),
    );
    let (mut sum, mut n, mut max_after_10) = (0.0, 0, 0.0f64);
    let steps = (seconds * 1000.0) as usize;
    cl.run(1e-3, steps, |t, x| {
        if t >= seconds - 5.0 {
            sum += x.control.pos_error;
            n += 1;
        }
        if t >= 10.0 {
            max_after_10 = max_after_10.max(x.control.pos_error);
        }
    });
    (sum / n as f64, max_after_10)
}

/// The paper's claim on Example 1 in plain math: the NN law tracks, the FL
/// baseline does not (docs/model.md §11).
#[test]
fn nn_tracks_example_1_and_fl_is_visibly_worse() {
    let (nn_mean, nn_max) =
        final_error(Law::NeuralNetwork, Trajectory::Line(Line::default()), 20.0);
    let (fl_mean, _) = final_error(
        Law::FeedbackLinearization,
        Trajectory::Line(Line::default()),
        20.0,
    );
    eprintln!(
        "Example 1, 20 s: NN mean {nn_mean:.4} max after 10 s {nn_max:.4}; FL mean {fl_mean:.4}"
    );
    assert!(nn_max < 0.05, "NN error after 10 s reaches {nn_max}");
    assert!(fl_mean > 5.0 * nn_mean, "FL {fl_mean} vs NN {nn_mean}");
}
