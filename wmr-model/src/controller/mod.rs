//! The tracking controller of docs/model.md §5–9: error coordinates, the NN
//! adaptive law with its weight tuning, the feedback-linearization
//! baseline, and the RK4 integration of the weights inside a step.

pub mod errors;
pub mod law;
pub mod nn;
pub mod rates;
pub mod trajectory;

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use crate::integrate::substeps;
use crate::params::RobotParams;
pub use errors::{ErrorCoordinates, Measurement};
pub use nn::Weights;
pub use trajectory::{Circle, Line, Target, Trajectory};

/// `law` (docs/model.md §7, §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Law {
    /// 0: the three-layer NN adaptive law.
    NeuralNetwork,
    /// 1: feedback linearization on the nominal model.
    FeedbackLinearization,
}

/// Gains (docs/model.md §7 defaults in brackets).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// K = diag(K1, K2) [6, 6] 1/s: decay rate of φ.
    pub k: Vector2<f64>,
    /// Λ = diag(Λ1, Λ2) [2, 2] 1/s: φ = ė + Λ e.
    pub lambda: Vector2<f64>,
    /// H1 [10]: learning rate of Ŵ.
    pub h1: f64,
    /// H2 [10]: learning rate of V̂.
    pub h2: f64,
    /// α [0.5]: e-modification damping.
    pub alpha: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            k: Vector2::new(6.0, 6.0),
            lambda: Vector2::new(2.0, 2.0),
            h1: 10.0,
            h2: 10.0,
            alpha: 0.5,
        }
    }
}

/// Everything fixed about a controller run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ControllerConfig {
    pub law: Law,
    pub trajectory: Trajectory,
    pub gains: Gains,
    /// The controller's own copy of the robot parameters.
    pub robot: RobotParams,
    /// M̂ = scale · M and B̂ = scale · B [0.7].
    pub m_hat_scale: f64,
    /// Floor of |ζ1| inside h [0.05 m] (docs/model.md §6).
    pub zeta1_min: f64,
    /// The sign the ζ1 guard holds between events (Model Exchange, §12);
    /// `None`: the sign of the moment.
    #[serde(default)]
    pub zeta1_side: Option<f64>,
    /// Torque limit [0 = none] (docs/model.md §9).
    pub tau_max: f64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            law: Law::NeuralNetwork,
            trajectory: Trajectory::Line(Line::default()),
            gains: Gains::default(),
            robot: RobotParams::default(),
            m_hat_scale: 0.7,
            zeta1_min: 0.05,
            zeta1_side: None,
            tau_max: 0.0,
        }
    }
}

impl ControllerConfig {
    /// The ζ1 guard of §6 as configured.
    pub fn guard(&self) -> errors::Guard {
        errors::Guard {
            min: self.zeta1_min,
            side: self.zeta1_side,
        }
    }

    /// ζ1 and ζ̇1 at `t` for the measurement `m`: what the guard's event
    /// indicators watch, and which way ζ1 is going (docs/model.md §12).
    pub fn zeta1(&self, t: f64, m: &Measurement, ext: &Target) -> (f64, f64) {
        let target = self.trajectory.at(t, ext);
        let ec = ErrorCoordinates::new(&self.robot, &self.gains.lambda, self.guard(), m, &target);
        (ec.zeta[0], ec.zeta_dot[0])
    }

    /// x̄ and φ at `t` for the measurement `m` (`trig` its heading's sine and
    /// cosine): what the tuning law needs besides the weights.
    pub fn stage_terms(
        &self,
        t: f64,
        m: &Measurement,
        trig: (f64, f64),
        ext: &Target,
    ) -> (nn::Xbar, Vector2<f64>) {
        let c = self;
        let target = c.trajectory.at(t, ext);
        let ec =
            ErrorCoordinates::with_sin_cos(&c.robot, &c.gains.lambda, c.guard(), m, &target, trig);
        (nn::xbar(&m.wheels(), &ec.kappa), ec.phi)
    }
}

/// The controller's outputs at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    pub target: Target,
    pub ec: ErrorCoordinates,
    /// Torques after the optional clip.
    pub tau: Vector2<f64>,
    /// ‖P − D‖ with P from the measured pose.
    pub pos_error: f64,
}

/// A configured controller with its model matrices computed once, and the
/// buffers of its weight integration (not part of its state).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Controller {
    pub config: ControllerConfig,
    m_hat: Matrix2<f64>,
    b_hat_coeff: f64,
    #[serde(skip)]
    scratch: nn::Scratch,
}

impl PartialEq for Controller {
    fn eq(&self, o: &Self) -> bool {
        self.config == o.config && self.m_hat == o.m_hat && self.b_hat_coeff == o.b_hat_coeff
    }
}

impl Controller {
    pub fn new(config: ControllerConfig) -> Controller {
        let d = config.robot.dynamics();
        Controller {
            m_hat: d.mass * config.m_hat_scale,
            b_hat_coeff: d.b_coeff * config.m_hat_scale,
            config,
            scratch: nn::Scratch::default(),
        }
    }

    /// M̂.
    pub fn m_hat(&self) -> &Matrix2<f64> {
        &self.m_hat
    }

    fn coordinates(&self, t: f64, m: &Measurement, ext: &Target) -> (Target, ErrorCoordinates) {
        let c = &self.config;
        let target = c.trajectory.at(t, ext);
        let ec = ErrorCoordinates::new(&c.robot, &c.gains.lambda, c.guard(), m, &target);
        (target, ec)
    }

    /// Torques and diagnostics at `t` for the measurement `m` (docs/model.md §6–9).
    pub fn evaluate(
        &mut self,
        t: f64,
        m: &Measurement,
        ext: &Target,
        weights: &Weights,
    ) -> Evaluation {
        let (target, ec) = self.coordinates(t, m, ext);
        let c = &self.config;
        let tau = match c.law {
            Law::NeuralNetwork => {
                let x = nn::xbar(&m.wheels(), &ec.kappa);
                weights.forward_into(&x, &mut self.scratch.fwd);
                law::nn_torque(&self.m_hat, &ec, &c.gains.k, &self.scratch.fwd.f_hat)
            }
            Law::FeedbackLinearization => {
                law::fl_torque(&self.m_hat, self.b_hat_coeff, &ec, &c.gains.k, &m.wheels())
            }
        };
        let pos_error = (m.point_p(&c.robot) - target.p).norm();
        Evaluation {
            target,
            ec,
            tau: law::clip(tau, c.tau_max),
            pos_error,
        }
    }

    /// d(Ŵ, V̂)/dt at `t` with the measurement held (docs/model.md §7).
    pub fn weight_rate(&self, t: f64, m: &Measurement, ext: &Target, weights: &Weights) -> Weights {
        let mut out = weights.clone();
        self.weight_rate_with(t, m, ext, weights, &mut nn::Forward::default(), &mut out);
        out
    }

    /// [`Controller::weight_rate`] into `out` (shaped like `weights`) with
    /// the caller's forward-pass buffers: no allocation once they are sized
    /// (the Model Exchange derivative evaluates this at every solver stage).
    pub fn weight_rate_with(
        &self,
        t: f64,
        m: &Measurement,
        ext: &Target,
        weights: &Weights,
        fwd: &mut nn::Forward,
        out: &mut Weights,
    ) {
        let trig = m.theta.sin_cos();
        self.weight_rate_into(t, m, trig, ext, weights, fwd, out);
    }

    /// `trig` = `m.theta.sin_cos()`, computed once per step by the caller.
    #[allow(clippy::too_many_arguments)]
    fn weight_rate_into(
        &self,
        t: f64,
        m: &Measurement,
        trig: (f64, f64),
        ext: &Target,
        weights: &Weights,
        fwd: &mut nn::Forward,
        out: &mut Weights,
    ) {
        let g = &self.config.gains;
        let (x, phi) = self.config.stage_terms(t, m, trig, ext);
        weights.derivative_into(fwd, &x, &phi, g.h1, g.h2, g.alpha, out);
    }

    /// The weights after a step from `t` over `h`: classical RK4 in equal
    /// substeps of at most `max_substep`, measurement and external target
    /// held, the internal trajectory evaluated at the stage times (docs/model.md
    /// §7). The FL law learns nothing: its weights stay as they are.
    /// `weights` is updated only when the result is finite; the return value
    /// says whether it was. No allocation after the first call.
    ///
    /// x̄ and φ depend on the time and the held measurement only, not on the
    /// weights: they are computed once per distinct stage time (the two
    /// middle stages share theirs, and a substep's end is the next one's
    /// start when the two times have the same bits), then the network
    /// kernels run over all substeps (`nn::Scratch::integrate`).
    pub fn advance(
        &mut self,
        t: f64,
        h: f64,
        m: &Measurement,
        ext: &Target,
        weights: &mut Weights,
        max_substep: f64,
    ) -> bool {
        let held = (&Measurement::default(), &Target::default());
        self.advance_ramped(t, h, (m, held.0), (ext, held.1), weights, max_substep)
    }

    /// [`Controller::advance`] with the measurement and the external target
    /// ramping at the rates an importer gave (docs/model.md §13): each RK4
    /// stage sees them at its own time. Rates of zero take the held path,
    /// bit for bit.
    pub fn advance_ramped(
        &mut self,
        t: f64,
        h: f64,
        (m, dm): (&Measurement, &Measurement),
        (ext, dext): (&Target, &Target),
        weights: &mut Weights,
        max_substep: f64,
    ) -> bool {
        if self.config.law != Law::NeuralNetwork {
            return true;
        }
        let n = substeps(h, max_substep);
        let dt = h / n as f64;
        let (config, scratch) = (&self.config, &mut self.scratch);
        let trig = m.theta.sin_cos();
        let alpha = config.gains.alpha;
        let held = dm.is_zero() && dext.is_zero();
        let stage = |tt: f64| {
            let (x, phi) = if held {
                config.stage_terms(tt, m, trig, ext)
            } else {
                let mt = m.ramp(dm, tt - t);
                let trig = mt.theta.sin_cos();
                config.stage_terms(tt, &mt, trig, &ext.ramp(dext, tt - t))
            };
            nn::StageInput::new(&x, &phi, alpha)
        };
        let mut end: Option<(u64, nn::StageInput)> = None;
        for (j, st) in scratch.stage_inputs(n).chunks_exact_mut(3).enumerate() {
            let tk = t + h * (j as f64) / (n as f64);
            st[0] = match end {
                Some((bits, s)) if bits == tk.to_bits() => s,
                _ => stage(tk),
            };
            st[1] = stage(tk + 0.5 * dt);
            st[2] = stage(tk + dt);
            end = Some(((tk + dt).to_bits(), st[2]));
        }
        let g = &config.gains;
        scratch.integrate(weights, dt, g.h1, g.h2)
    }
}

#[cfg(test)]
mod tests;
