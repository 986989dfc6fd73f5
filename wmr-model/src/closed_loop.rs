//! The plant and the controller stepped together in one process, without
//! FMI, with the same zero-order-hold exchange the master uses: at each
//! communication point the plant's outputs (no feedthrough) go to the
//! controller, its torques (direct feedthrough) go back, then both advance
//! over the step with their inputs held. This is the floor the FMU-based
//! runs are measured against, and a check of the model math in closed loop.

use nalgebra::Vector2;

use crate::controller::{Controller, Evaluation, Measurement, Target, Weights};
use crate::plant::{Input, Outputs, Plant, State};

/// One closed loop at a communication point.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    pub plant: Plant,
    pub controller: Controller,
    pub state: State,
    pub weights: Weights,
    pub time: f64,
    /// Largest plant RK4 substep [s].
    pub plant_substep: f64,
    /// Largest controller RK4 substep [s].
    pub ctrl_substep: f64,
}

/// What one exchange at a communication point produced.
#[derive(Debug, Clone, Copy)]
pub struct Exchange {
    pub plant: Outputs,
    pub control: Evaluation,
}

/// The controller's view of the plant's outputs.
pub fn measurement(o: &Outputs) -> Measurement {
    Measurement {
        x_m: o.x_m,
        y_m: o.y_m,
        theta: o.theta,
        dx_m: o.dx_m,
        dy_m: o.dy_m,
        dtheta: o.dtheta,
        dphi_r: o.dphi_r,
        dphi_l: o.dphi_l,
    }
}

impl ClosedLoop {
    pub fn new(plant: Plant, controller: Controller, weights: Weights) -> ClosedLoop {
        ClosedLoop {
            state: plant.initial_state(),
            plant,
            controller,
            weights,
            time: 0.0,
            plant_substep: 1e-4,
            ctrl_substep: 1e-4,
        }
    }

    /// Exchange values at the current time (plant first: it has no feedthrough).
    pub fn exchange(&mut self) -> Exchange {
        let input = Input::default();
        let plant = self.plant.outputs(self.time, &self.state, &input);
        let m = measurement(&plant);
        let control = self
            .controller
            .evaluate(self.time, &m, &Target::default(), &self.weights);
        Exchange { plant, control }
    }

    /// Exchange, then advance both from the communication point `ccp` over
    /// `h`; returns the exchange at the start of the step (what a master
    /// records there). As in the FMUs, the time after the step is `ccp + h`
    /// and the next exchange is evaluated at that time, which can differ in
    /// the last bit from the master's next communication point.
    pub fn step(&mut self, ccp: f64, h: f64) -> Exchange {
        let x = self.exchange();
        let input = Input {
            tau: x.control.tau,
            ..Default::default()
        };
        let m = measurement(&x.plant);
        self.controller.advance(
            ccp,
            h,
            &m,
            &Target::default(),
            &mut self.weights,
            self.ctrl_substep,
        );
        self.state = self
            .plant
            .advance(ccp, h, &self.state, &input, self.plant_substep);
        self.time = ccp + h;
        x
    }

    /// Run `n` steps of `h` from t = 0 with communication points k·h (not a
    /// sum); `record` gets each communication point and its exchange.
    pub fn run(&mut self, h: f64, n: usize, mut record: impl FnMut(f64, &Exchange)) {
        for k in 0..n {
            let ccp = k as f64 * h;
            let x = self.step(ccp, h);
            record(ccp, &x);
        }
    }
}

/// Torques as a plant input, for callers that wire by hand.
pub fn torque_input(tau: Vector2<f64>) -> Input {
    Input {
        tau,
        ..Default::default()
    }
}
