//! `wmr_plant`: the slipping robot of docs/model.md §1–4 behind the shared FMI
//! 2.0 Co-Simulation boundary. The math lives in `wmr-model`; this crate
//! only declares the variables (docs/model.md §10) and adapts the life cycle.

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

mod variables;

use fmi2_export::{Context, FmuModel, ModelError, ModelTable};
use serde::{Deserialize, Serialize};
use wmr_model::noise::SensorNoise;
use wmr_model::params::RobotParams;
use wmr_model::plant::{InitialCondition, Input, Outputs, Plant, State};
use wmr_model::profiles::{DisturbanceProfile, SlipProfile};

/// The plant FMU's complete state: parameters, inputs, the integrated state
/// and the last computed outputs.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PlantFmu {
    robot: RobotParams,
    slip: SlipProfile,
    disturbance: DisturbanceProfile,
    initial: InitialCondition,
    /// Largest RK4 substep [s] (default 1e-4, issue: plant FMU).
    solver_step: f64,
    /// Sensor-noise parameters: std devs on pose and rates, seed.
    noise_pos: f64,
    noise_rate: f64,
    noise_seed: i32,
    /// The noise stream, created when initialization ends.
    noise: Option<SensorNoise>,
    input: Input,
    /// Built when initialization ends; parameters are frozen from then on.
    plant: Option<Plant>,
    state: State,
    out: Outputs,
}

impl fmu_common::HasRobot for PlantFmu {
    fn robot(&self) -> &RobotParams {
        &self.robot
    }
    fn robot_mut(&mut self) -> &mut RobotParams {
        &mut self.robot
    }
}

impl PlantFmu {
    fn plant_from_parameters(&self) -> Plant {
        Plant::new(self.robot, self.slip, self.disturbance, self.initial)
    }
}

impl FmuModel for PlantFmu {
    fn table() -> &'static ModelTable<Self> {
        &variables::TABLE
    }

    fn blank() -> Self {
        PlantFmu {
            robot: RobotParams::default(),
            slip: SlipProfile::default(),
            disturbance: DisturbanceProfile::default(),
            initial: InitialCondition::default(),
            solver_step: 1e-4,
            noise_pos: 0.0,
            noise_rate: 0.0,
            noise_seed: 1,
            noise: None,
            input: Input::default(),
            plant: None,
            state: State::zeros(),
            out: Outputs::default(),
        }
    }

    fn exit_initialization(&mut self, ctx: &Context, _start: f64) -> Result<(), ModelError> {
        self.robot.check()?;
        let plant = self.plant_from_parameters();
        self.state = plant.initial_state();
        ctx.debug(&format!("initial state {:?}", self.state.as_slice()));
        self.plant = Some(plant);
        self.noise = Some(SensorNoise::new(
            self.noise_pos,
            self.noise_rate,
            self.noise_seed as u64,
        ));
        Ok(())
    }

    fn update_outputs(&mut self, _ctx: &Context, time: f64) {
        match &self.plant {
            Some(p) => {
                self.out = p.outputs(time, &self.state, &self.input);
                if let Some(n) = &self.noise {
                    n.apply(&mut self.out);
                }
            }
            None => {
                // Initialization mode: outputs follow the parameters as set so far.
                let p = self.plant_from_parameters();
                self.state = p.initial_state();
                self.out = p.outputs(time, &self.state, &self.input);
            }
        }
    }

    fn do_step(&mut self, _ctx: &Context, t: f64, h: f64) -> Result<(), ModelError> {
        let plant = self
            .plant
            .as_ref()
            .ok_or("plant used before initialization")?;
        wmr_model::integrate::check_substeps(h, self.solver_step)?;
        let next = plant.advance(t, h, &self.state, &self.input, self.solver_step);
        if next.iter().any(|v| !v.is_finite()) {
            return Err(ModelError(format!(
                "the state became non-finite ({:?}); inputs {:?}",
                next.as_slice(),
                self.input
            )));
        }
        self.state = next;
        if let Some(n) = &mut self.noise {
            n.advance();
        }
        Ok(())
    }

    fn check_restored(&self) -> Result<(), ModelError> {
        if self.state.iter().all(|v| v.is_finite()) && self.solver_step > 0.0 {
            Ok(())
        } else {
            Err("restored plant state is not finite".into())
        }
    }
}

fmi2_export::export_fmu!(PlantFmu);
