//! The model step's results pinned to the bit (every optimisation
//! of the arithmetic must leave every f64 unchanged). Each case runs the
//! monolithic closed loop and folds the bits of every exchanged value and
//! of the weights after each step into one FNV-1a hash; the pinned hashes
//! come from the code that the main job's digests (tests/test_bit_identity.py,
//! commit 3f2bbab) were checked against. A changed hash means some value
//! changed in some bit: find the change, do not re-pin.

use wmr_model::closed_loop::{ClosedLoop, Exchange};
use wmr_model::controller::{Circle, Controller, ControllerConfig, Law, Trajectory, Weights};
use wmr_model::plant::{InitialCondition, Plant};

struct Fnv(u64);

impl Fnv {
    fn add(&mut self, x: f64) {
        for b in x.to_bits().to_le_bytes() {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
    fn exchange(&mut self, x: &Exchange) {
        let p = &x.plant;
        for v in [
            p.x_m, p.y_m, p.theta, p.dx_m, p.dy_m, p.dtheta, p.dphi_r, p.dphi_l, p.x_p, p.y_p,
            p.slip_r, p.slip_l, p.slip_lat,
        ] {
            self.add(v);
        }
        let c = &x.control;
        for v in [
            c.tau[0],
            c.tau[1],
            c.pos_error,
            c.ec.kappa[0],
            c.ec.kappa[1],
            c.ec.phi[0],
        ] {
            self.add(v);
        }
    }
}

/// The paper's plant (slip and disturbance on) and a controller with the
/// law given, on Example 2's circle or Example 1's line.
fn setup(law: Law, circle: bool) -> (Plant, ControllerConfig) {
    let config = ControllerConfig {
        law,
        trajectory: if circle {
            Trajectory::Circle(Circle::default())
        } else {
            ControllerConfig::default().trajectory
        },
        ..Default::default()
    };
    let plant = Plant::new(
        Default::default(),
        Default::default(),
        Default::default(),
        InitialCondition::default(),
    );
    (plant, config)
}

/// `steps` steps of 1 ms with the law, trajectory and network size given.
fn hash(law: Law, circle: bool, n_hidden: usize, steps: usize) -> u64 {
    let (plant, config) = setup(law, circle);
    let mut cl = ClosedLoop::new(
        plant,
        Controller::new(config),
        Weights::init(n_hidden, 0.0, 1.0, 1),
    );
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    for k in 0..steps {
        let x = cl.step(k as f64 * 1e-3, 1e-3);
        h.exchange(&x);
        for &w in cl
            .weights
            .w
            .as_slice()
            .iter()
            .chain(cl.weights.v.as_slice())
        {
            h.add(w);
        }
    }
    h.0
}

#[test]
fn example1_nn_bits() {
    // 3 s: through the slip onset at t = 2 s.
    assert_eq!(
        hash(Law::NeuralNetwork, false, 10, 3000),
        15319477123573151836
    );
}

#[test]
fn example2_nn_bits() {
    assert_eq!(
        hash(Law::NeuralNetwork, true, 10, 3000),
        12255732673630997506
    );
}

#[test]
fn other_network_sizes_bits() {
    assert_eq!(
        hash(Law::NeuralNetwork, true, 7, 2500),
        10529715691594859169
    );
    assert_eq!(
        hash(Law::NeuralNetwork, false, 13, 2500),
        10639163721617906078
    );
}

#[test]
fn example2_fl_bits() {
    assert_eq!(
        hash(Law::FeedbackLinearization, true, 10, 3000),
        13380056519261071706
    );
}

/// The continuous-time right-hand side (what the Model Exchange FMUs and
/// the monolithic reference evaluate) at the states a closed-loop run
/// passes through.
fn rhs_hash(circle: bool, n_hidden: usize) -> u64 {
    use wmr_model::closed_loop::ContinuousLoop;
    let (plant, config) = setup(Law::NeuralNetwork, circle);
    let controller = Controller::new(config);
    let mut cl = ClosedLoop::new(
        plant,
        controller.clone(),
        Weights::init(n_hidden, 0.0, 1.0, 1),
    );
    let mut ct = ContinuousLoop::new(plant, controller, n_hidden);
    let mut h = Fnv(0xcbf2_9ce4_8422_2325);
    let mut dy = vec![0.0; ct.len()];
    for k in 0..2500 {
        let t = k as f64 * 1e-3;
        if k % 50 == 0 {
            let mut y = ct.initial(&cl.weights);
            y[..5].copy_from_slice(cl.state.as_slice());
            ct.rhs(t, &y, t > 2.0, &mut dy);
            dy.iter().for_each(|&v| h.add(v));
        }
        cl.step(t, 1e-3);
    }
    h.0
}

#[test]
fn continuous_rhs_bits() {
    assert_eq!(rhs_hash(false, 10), 6911440935197086645);
    assert_eq!(rhs_hash(true, 7), 8495144062916554051);
}
