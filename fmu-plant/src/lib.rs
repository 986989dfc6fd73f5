//! `wmr_plant`: the slipping robot of docs/model.md §1–4 behind the shared FMI
//! 2.0 boundary: Co-Simulation (fixed-step RK4 inside `fmi2DoStep`) and Model
//! Exchange (the importer integrates the five states; the slip onset is a
//! time event, docs/model.md §12). The math lives in `wmr-model`; this crate
//! only declares the variables (docs/model.md §10) and adapts the life cycle.

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

mod variables;

use fmi_export::{Context, EventUpdate, FmuModel, Interface, ModelError, ModelTable, Wanted};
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
    /// Largest RK4 substep [s] (default 1e-4).
    solver_step: f64,
    /// Sensor-noise parameters: std devs on pose and rates, seed.
    noise_pos: f64,
    noise_rate: f64,
    noise_seed: i32,
    /// The noise stream, created when initialization ends.
    noise: Option<SensorNoise>,
    input: Input,
    /// The inputs' time derivatives for the next step (docs/model.md §13;
    /// set by fmi2SetRealInputDerivatives, zero after every step).
    #[serde(default)]
    input_rate: Input,
    /// The outputs' time derivatives, as of the last read of them.
    #[serde(default)]
    rates: Outputs,
    /// Built when initialization ends; parameters are frozen from then on.
    plant: Option<Plant>,
    state: State,
    out: Outputs,
    /// Model Exchange: the slip profile's switch, a discrete state changed
    /// only at the onset's time event (Co-Simulation decides it per substep).
    slip_on: bool,
    /// Model Exchange: ẋ at the current time, states and inputs.
    der: State,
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
            input_rate: Input::default(),
            rates: Outputs::default(),
            plant: None,
            state: State::zeros(),
            out: Outputs::default(),
            slip_on: false,
            der: State::zeros(),
        }
    }

    fn exit_initialization(&mut self, ctx: &Context, start: f64) -> Result<(), ModelError> {
        self.robot.check()?;
        if ctx.interface() == Interface::ModelExchange {
            if self.noise_pos != 0.0 || self.noise_rate != 0.0 {
                return Err("sensor noise (noise_pos, noise_rate) is sampled once per communication \
                            step and exists only in Co-Simulation; set both to 0 for Model Exchange"
                    .into());
            }
            // The value at the start (on strictly after the onset); the
            // first event update switches it on if the start is the onset.
            self.slip_on = self.slip.is_on_at(start);
        }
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

    fn update_outputs(&mut self, ctx: &Context, time: f64) {
        match &self.plant {
            Some(p) if ctx.interface() == Interface::ModelExchange => {
                self.out = p.outputs_with(time, &self.state, &self.input, self.slip_on);
            }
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

    /// d/dt of every output (docs/model.md §13): Co-Simulation decides the
    /// slip profile's switch by the time, as its outputs do.
    fn update_output_rates(&mut self, _ctx: &Context, time: f64) -> Result<(), ModelError> {
        let plant = self
            .plant
            .as_ref()
            .ok_or("output derivatives before initialization ended")?;
        self.rates = plant.output_rates(
            time,
            &self.state,
            &self.input,
            &self.input_rate,
            plant.slip.is_on_at(time),
        );
        Ok(())
    }

    /// ẋ = f(t, x, u) with the slip switch as it stands (docs/model.md §2–3).
    fn update_derivatives(&mut self, _ctx: &Context, time: f64) {
        self.der = match &self.plant {
            Some(p) => p.derivative(time, &self.state, &self.input, self.slip_on),
            None => {
                let p = self.plant_from_parameters();
                p.derivative(time, &p.initial_state(), &self.input, p.slip.is_on_at(time))
            }
        };
    }

    /// The directional derivatives of docs/model.md §14 ([`Plant::tangent`]):
    /// the seed's states and inputs in, its derivatives and outputs out,
    /// with the slip switch as the outputs use it (Model Exchange's
    /// discrete state, Co-Simulation's time). Sensor noise is additive and
    /// has no derivative.
    fn tangent(
        &self,
        ctx: &Context,
        time: f64,
        seed: &mut Self,
        _wanted: Wanted,
    ) -> Result<(), ModelError> {
        let plant = self
            .plant
            .as_ref()
            .ok_or("directional derivatives before initialization ended")?;
        let slip_on = match ctx.interface() {
            Interface::ModelExchange => self.slip_on,
            Interface::CoSimulation => plant.slip.is_on_at(time),
        };
        let (der, out) = plant.tangent(
            time,
            &self.state,
            &self.input,
            slip_on,
            &seed.state,
            &seed.input,
        );
        seed.der = der;
        seed.out = out;
        Ok(())
    }

    /// The slip onset, while it lies ahead.
    fn next_time_event(&self, time: f64) -> Option<f64> {
        (self.slip.kind != 0 && time < self.slip.onset).then_some(self.slip.onset)
    }

    /// At the onset the profile switches on; the states do not jump
    /// (docs/model.md §4, §12).
    fn event_update(&mut self, ctx: &Context, time: f64) -> Result<EventUpdate, ModelError> {
        let on = self.slip.kind != 0 && time >= self.slip.onset;
        if on != self.slip_on {
            ctx.event(&format!(
                "t = {time}: slip profile switched {}",
                if on { "on" } else { "off" }
            ));
            self.slip_on = on;
        }
        Ok(EventUpdate::default())
    }

    fn do_step(&mut self, _ctx: &Context, t: f64, h: f64) -> Result<(), ModelError> {
        let plant = self
            .plant
            .as_ref()
            .ok_or("plant used before initialization")?;
        wmr_model::integrate::check_substeps(h, self.solver_step)?;
        let next = plant.advance_ramped(
            t,
            h,
            &self.state,
            &self.input,
            &self.input_rate,
            self.solver_step,
        );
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

fmi_export::export_fmu!(PlantFmu);
fmi_export::export_fmu3!(PlantFmu);
