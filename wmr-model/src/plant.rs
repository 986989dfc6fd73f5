//! The slipping differential-drive robot: kinematics with slip (docs/model.md §2,
//! paper eqs. 1–5) and dynamics (docs/model.md §3, paper eq. 11), integrated with
//! fixed-step RK4 (docs/model.md §4 for the onset split).

use nalgebra::{SVector, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::integrate::{rk4, substeps};
use crate::params::{Dynamics, RobotParams};
use crate::profiles::{DisturbanceProfile, Slip, SlipProfile};

/// The plant state [x_M, y_M, θ, φ̇_R, φ̇_L] (m, m, rad, rad/s, rad/s).
pub type State = SVector<f64, 5>;

/// The plant's inputs, held constant over a communication step unless an
/// importer gave their time derivatives (docs/model.md §13): then each input
/// is the ramp `u + u̇ (t − t_k)` over the step, and the same struct holds
/// the rates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Input {
    /// Wheel torques [τ_R, τ_L] [N·m].
    pub tau: Vector2<f64>,
    /// Additive slip velocities [γ̇_R, γ̇_L, η̇] from an external slip model [m/s].
    pub ext_slip: Vector3<f64>,
    /// Additive disturbance torques [N·m].
    pub ext_tau_d: Vector2<f64>,
}

impl Input {
    /// The ramp `self + rate · dt` (docs/model.md §13).
    pub fn ramp(&self, rate: &Input, dt: f64) -> Input {
        Input {
            tau: self.tau + rate.tau * dt,
            ext_slip: self.ext_slip + rate.ext_slip * dt,
            ext_tau_d: self.ext_tau_d + rate.ext_tau_d * dt,
        }
    }

    /// Every field zero (inputs held: the step of docs/model.md §3).
    pub fn is_zero(&self) -> bool {
        *self == Input::default()
    }
}

/// Initial pose of the tracked point P and wheel speeds (docs/model.md §4 [choice]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct InitialCondition {
    pub x_p0: f64,
    pub y_p0: f64,
    pub theta0: f64,
    pub dphi_r0: f64,
    pub dphi_l0: f64,
}

impl Default for InitialCondition {
    /// The paper's: P at (0.5, 0), θ = 0.1 rad, wheels at rest.
    fn default() -> Self {
        InitialCondition {
            x_p0: 0.5,
            y_p0: 0.0,
            theta0: 0.1,
            dphi_r0: 0.0,
            dphi_l0: 0.0,
        }
    }
}

/// Everything the plant's right-hand side depends on besides state and input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plant {
    pub robot: RobotParams,
    pub slip: SlipProfile,
    pub disturbance: DisturbanceProfile,
    pub initial: InitialCondition,
    dynamics: Dynamics,
}

/// The slip and the disturbance torque at one time.
#[derive(Debug, Clone, Copy)]
struct TimeTerms {
    slip: Slip,
    tau_d: Vector2<f64>,
}

/// The measurable quantities at one instant (docs/model.md §10 outputs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Outputs {
    pub x_m: f64,
    pub y_m: f64,
    pub theta: f64,
    pub dx_m: f64,
    pub dy_m: f64,
    pub dtheta: f64,
    pub dphi_r: f64,
    pub dphi_l: f64,
    pub x_p: f64,
    pub y_p: f64,
    /// Total slip velocities (profile plus external input) [m/s].
    pub slip_r: f64,
    pub slip_l: f64,
    pub slip_lat: f64,
}

impl Plant {
    pub fn new(
        robot: RobotParams,
        slip: SlipProfile,
        disturbance: DisturbanceProfile,
        initial: InitialCondition,
    ) -> Plant {
        Plant {
            robot,
            slip,
            disturbance,
            initial,
            dynamics: robot.dynamics(),
        }
    }

    /// The dynamic matrices in use.
    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }

    /// M starts at P0 − C (cos θ0, sin θ0) (docs/model.md §4 [choice]).
    pub fn initial_state(&self) -> State {
        let ic = &self.initial;
        let c = self.robot.c;
        State::from([
            ic.x_p0 - c * ic.theta0.cos(),
            ic.y_p0 - c * ic.theta0.sin(),
            ic.theta0,
            ic.dphi_r0,
            ic.dphi_l0,
        ])
    }

    /// Profile slip (when `slip_on`) plus the external slip velocities; an
    /// external slip is held over the step, so it adds no acceleration.
    fn total_slip(&self, t: f64, slip_on: bool, u: &Input) -> Slip {
        let mut s = self.slip.slip(t, slip_on);
        s.velocity += u.ext_slip;
        s
    }

    /// What the right-hand side takes from the time alone (the profiles of
    /// docs/model.md §4 plus the held external inputs).
    fn at_time(&self, t: f64, slip_on: bool, u: &Input) -> TimeTerms {
        TimeTerms {
            slip: self.total_slip(t, slip_on, u),
            tau_d: self.disturbance.torque(t) + u.ext_tau_d,
        }
    }

    /// [`Plant::at_time`] with the inputs' rates: an external slip that
    /// ramps adds its rate to the slip accelerations (docs/model.md §13).
    fn at_time_ramped(&self, t: f64, slip_on: bool, u: &Input, du: &Input) -> TimeTerms {
        let mut tt = self.at_time(t, slip_on, u);
        tt.slip.acceleration += du.ext_slip;
        tt
    }

    /// ẋ = f(t, x, u) with the slip profile on or off (docs/model.md §2, §3).
    pub fn derivative(&self, t: f64, x: &State, u: &Input, slip_on: bool) -> State {
        self.derivative_at(x, u, &self.at_time(t, slip_on, u))
    }

    fn derivative_at(&self, x: &State, u: &Input, tt: &TimeTerms) -> State {
        let (pose_rate, v_dot) = self.rates(x, u, tt);
        State::from([pose_rate[0], pose_rate[1], pose_rate[2], v_dot[0], v_dot[1]])
    }

    /// [ẋ_M, ẏ_M, θ̇] (docs/model.md §2) and v̇ (docs/model.md §3).
    fn rates(&self, x: &State, u: &Input, tt: &TimeTerms) -> (Vector3<f64>, Vector2<f64>) {
        let s = &tt.slip;
        let RobotParams { r, b, .. } = self.robot;
        let (theta, v) = (x[2], Vector2::new(x[3], x[4]));
        let (gd_r, gd_l, eta_d) = (s.velocity[0], s.velocity[1], s.velocity[2]);
        let big_theta = r * (v[0] + v[1]) / 2.0;
        let mu = r * (v[0] - v[1]) / (2.0 * b);
        let chi_d = (gd_r + gd_l) / 2.0;
        let vartheta = (gd_r - gd_l) / (2.0 * b);
        let big_omega = big_theta + chi_d;
        let omega = mu + vartheta;
        let (sin, cos) = theta.sin_cos();
        let pose_rate = Vector3::new(
            big_omega * cos - eta_d * sin,
            big_omega * sin + eta_d * cos,
            omega,
        );
        let d = &self.dynamics;
        let b_v = Vector2::new(v[1], -v[0]) * (d.b_coeff * omega);
        let q_g = d.q * Vector2::new(s.acceleration[0], s.acceleration[1]);
        let c_eta = Vector2::new(1.0, 1.0) * (d.c_eta_coeff * omega * eta_d);
        let g_eta = d.g * s.acceleration[2];
        let v_dot = d.mass_inv * (u.tau - b_v - q_g - c_eta - g_eta - tt.tau_d);
        (pose_rate, v_dot)
    }

    /// The outputs at time `t` for state `x` and input `u`. At exactly
    /// t = slip_onset the profile is still off (docs/model.md §4).
    pub fn outputs(&self, t: f64, x: &State, u: &Input) -> Outputs {
        self.outputs_with(t, x, u, self.slip.is_on_at(t))
    }

    /// The outputs with the slip profile on or off as the caller says (Model
    /// Exchange keeps that switch as a discrete state changed at the onset's
    /// time event, docs/model.md §11).
    pub fn outputs_with(&self, t: f64, x: &State, u: &Input, slip_on: bool) -> Outputs {
        let tt = self.at_time(t, slip_on, u);
        let (rate, _) = self.rates(x, u, &tt);
        let s = tt.slip;
        let c = self.robot.c;
        Outputs {
            x_m: x[0],
            y_m: x[1],
            theta: x[2],
            dx_m: rate[0],
            dy_m: rate[1],
            dtheta: rate[2],
            dphi_r: x[3],
            dphi_l: x[4],
            x_p: x[0] + c * x[2].cos(),
            y_p: x[1] + c * x[2].sin(),
            slip_r: s.velocity[0],
            slip_l: s.velocity[1],
            slip_lat: s.velocity[2],
        }
    }

    /// The time derivatives of [`Plant::outputs_with`] (docs/model.md §13):
    /// d/dt of every output at `t` for state `x`, input `u` and input
    /// rates `du` (zero: inputs held), in an [`Outputs`] of rates. Sensor
    /// noise, one sample per communication step, has no rate.
    pub fn output_rates(&self, t: f64, x: &State, u: &Input, du: &Input, slip_on: bool) -> Outputs {
        let tt = self.at_time_ramped(t, slip_on, u, du);
        let (rate, v_dot) = self.rates(x, u, &tt);
        let RobotParams { r, b, c, .. } = self.robot;
        let (s, a) = (tt.slip.velocity, tt.slip.acceleration);
        let big_omega = r * (x[3] + x[4]) / 2.0 + (s[0] + s[1]) / 2.0;
        let omega = rate[2];
        // Ω̇ = r (v̇_R + v̇_L)/2 + χ̈ and ω̇ = μ̇ + ϑ̇ (§2 differentiated).
        let big_omega_dot = r * (v_dot[0] + v_dot[1]) / 2.0 + (a[0] + a[1]) / 2.0;
        let omega_dot = r * (v_dot[0] - v_dot[1]) / (2.0 * b) + (a[0] - a[1]) / (2.0 * b);
        let (sin, cos) = x[2].sin_cos();
        Outputs {
            x_m: rate[0],
            y_m: rate[1],
            theta: omega,
            dx_m: big_omega_dot * cos - big_omega * omega * sin - a[2] * sin - s[2] * omega * cos,
            dy_m: big_omega_dot * sin + big_omega * omega * cos + a[2] * cos - s[2] * omega * sin,
            dtheta: omega_dot,
            dphi_r: v_dot[0],
            dphi_l: v_dot[1],
            x_p: rate[0] - c * sin * omega,
            y_p: rate[1] + c * cos * omega,
            slip_r: a[0],
            slip_l: a[1],
            slip_lat: a[2],
        }
    }

    /// The directional derivative of ẋ = f(t, x, u) and of the outputs
    /// (docs/model.md §14): for a seed `dx` of the states and `du` of the
    /// inputs, ∂f/∂x·dx + ∂f/∂u·du and the same of every output, at `t`,
    /// `x`, `u` with the slip switch as given. Each line differentiates
    /// the line of [`Plant::rates`] and [`Plant::outputs_with`] it follows
    /// (forward mode by hand): the profiles depend on the time alone, an
    /// external slip adds to the slip velocities and an external torque to
    /// the disturbance, so only they carry the inputs' seeds.
    pub fn tangent(
        &self,
        t: f64,
        x: &State,
        u: &Input,
        slip_on: bool,
        dx: &State,
        du: &Input,
    ) -> (State, Outputs) {
        let tt = self.at_time(t, slip_on, u);
        let s = tt.slip.velocity;
        let ds = du.ext_slip;
        let RobotParams { r, b, c, .. } = self.robot;
        let (theta, v, dtheta, dv) = (x[2], [x[3], x[4]], dx[2], [dx[3], dx[4]]);
        // Ω = r (v_R + v_L)/2 + χ̇ and ω = μ + ϑ (§2), and their tangents.
        let big_omega = r * (v[0] + v[1]) / 2.0 + (s[0] + s[1]) / 2.0;
        let omega = r * (v[0] - v[1]) / (2.0 * b) + (s[0] - s[1]) / (2.0 * b);
        let d_big_omega = r * (dv[0] + dv[1]) / 2.0 + (ds[0] + ds[1]) / 2.0;
        let d_omega = r * (dv[0] - dv[1]) / (2.0 * b) + (ds[0] - ds[1]) / (2.0 * b);
        let (eta, d_eta) = (s[2], ds[2]);
        let (sin, cos) = theta.sin_cos();
        let d_pose = Vector3::new(
            d_big_omega * cos - big_omega * sin * dtheta - d_eta * sin - eta * cos * dtheta,
            d_big_omega * sin + big_omega * cos * dtheta + d_eta * cos - eta * sin * dtheta,
            d_omega,
        );
        // v̇ = M⁻¹ (τ − B v − Q γ̈ − Cη − G η̈ − τ_d) (§3): Q γ̈ and G η̈
        // depend on the time alone.
        let d = &self.dynamics;
        let d_b_v =
            (Vector2::new(v[1], -v[0]) * d_omega + Vector2::new(dv[1], -dv[0]) * omega) * d.b_coeff;
        let d_c_eta = Vector2::new(1.0, 1.0) * (d.c_eta_coeff * (d_omega * eta + omega * d_eta));
        let d_v_dot = d.mass_inv * (du.tau - d_b_v - d_c_eta - du.ext_tau_d);
        let der = State::from([d_pose[0], d_pose[1], d_pose[2], d_v_dot[0], d_v_dot[1]]);
        let out = Outputs {
            x_m: dx[0],
            y_m: dx[1],
            theta: dtheta,
            dx_m: d_pose[0],
            dy_m: d_pose[1],
            dtheta: d_pose[2],
            dphi_r: dv[0],
            dphi_l: dv[1],
            x_p: dx[0] - c * sin * dtheta,
            y_p: dx[1] + c * cos * dtheta,
            slip_r: ds[0],
            slip_l: ds[1],
            slip_lat: ds[2],
        };
        (der, out)
    }

    /// Integrate from `t` over `h` with inputs held: RK4 in equal substeps
    /// of at most `max_substep`, the interval split exactly at the slip
    /// onset so that no substep straddles it.
    pub fn advance(&self, t: f64, h: f64, x: &State, u: &Input, max_substep: f64) -> State {
        self.advance_ramped(t, h, x, u, &Input::default(), max_substep)
    }

    /// [`Plant::advance`] with the inputs ramping at the rates `du` from
    /// their values at `t` (docs/model.md §13): each RK4 stage sees the
    /// inputs at its own time. Rates of zero take the held-input path,
    /// bit for bit.
    pub fn advance_ramped(
        &self,
        t: f64,
        h: f64,
        x: &State,
        u: &Input,
        du: &Input,
        max_substep: f64,
    ) -> State {
        let held = du.is_zero();
        let t_end = t + h;
        let mut x = *x;
        let mut seg_start = t;
        let split = self.slip.onset_inside(t, t_end);
        for seg_end in split.into_iter().chain(std::iter::once(t_end)) {
            // On for the whole segment iff it starts at or after the onset.
            let on = self.slip.kind != 0 && seg_start >= self.slip.onset;
            let span = seg_end - seg_start;
            let n = substeps(span, max_substep);
            let dt = span / n as f64;
            // The profiles depend on the time alone: evaluated once per
            // distinct stage time (the two midpoint stages share theirs, and
            // a substep's end is the next one's start when the times have the
            // same bits), the same values as at every stage.
            let mut last: Option<(u64, TimeTerms)> = None;
            let mut terms = |tt: f64| match last {
                Some((bits, v)) if bits == tt.to_bits() => v,
                _ => {
                    let v = self.at_time(tt, on, u);
                    last = Some((tt.to_bits(), v));
                    v
                }
            };
            for k in 0..n {
                let tk = seg_start + span * (k as f64) / (n as f64);
                x = if held {
                    rk4(|tt, xx| self.derivative_at(xx, u, &terms(tt)), tk, &x, dt)
                } else {
                    rk4(
                        |tt, xx| {
                            let ut = u.ramp(du, tt - t);
                            self.derivative_at(xx, &ut, &self.at_time_ramped(tt, on, &ut, du))
                        },
                        tk,
                        &x,
                        dt,
                    )
                };
            }
            seg_start = seg_end;
        }
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn calm() -> Plant {
        Plant::new(
            RobotParams::default(),
            SlipProfile {
                kind: 0,
                ..Default::default()
            },
            DisturbanceProfile {
                kind: 0,
                ..Default::default()
            },
            InitialCondition::default(),
        )
    }

    fn paper() -> Plant {
        Plant::new(
            RobotParams::default(),
            SlipProfile::default(),
            DisturbanceProfile::default(),
            InitialCondition::default(),
        )
    }

    #[test]
    fn initial_point_p_is_where_the_paper_puts_it() {
        let p = calm();
        let o = p.outputs(0.0, &p.initial_state(), &Input::default());
        assert!((o.x_p - 0.5).abs() < 1e-15 && o.y_p.abs() < 1e-15);
        assert_eq!(o.theta, 0.1);
    }

    #[test]
    fn zero_torque_without_slip_or_disturbance_stays_at_rest() {
        let p = calm();
        let x0 = p.initial_state();
        let mut x = x0;
        for k in 0..1000 {
            x = p.advance(k as f64 * 1e-3, 1e-3, &x, &Input::default(), 1e-4);
        }
        assert_eq!(x, x0);
    }

    #[test]
    fn equal_torques_drive_straight_along_the_heading() {
        let p = calm();
        let u = Input {
            tau: Vector2::new(0.3, 0.3),
            ..Default::default()
        };
        let mut x = p.initial_state();
        for k in 0..2000 {
            x = p.advance(k as f64 * 1e-3, 1e-3, &x, &u, 1e-4);
        }
        let x0 = p.initial_state();
        assert!((x[2] - 0.1).abs() < 1e-12, "heading changed to {}", x[2]);
        assert!((x[3] - x[4]).abs() < 1e-12, "wheels differ");
        assert!(x[3] > 0.0, "wheels spin forward");
        let (dx, dy) = (x[0] - x0[0], x[1] - x0[1]);
        assert!(
            dx > 0.0 && (dy.atan2(dx) - 0.1).abs() < 1e-9,
            "moved off the heading"
        );
        // With v̇ = M⁻¹ τ and equal wheels: v̇ = τ/(m11 + m12), wheels from rest.
        let d = p.dynamics();
        let expected = 0.3 / (d.mass[(0, 0)] + d.mass[(0, 1)]) * 2.0;
        assert!((x[3] - expected).abs() < 1e-9, "{} vs {expected}", x[3]);
    }

    #[test]
    fn rk4_converges_at_fourth_order_when_the_substep_halves() {
        let p = paper();
        let u = Input {
            tau: Vector2::new(4.0, 2.0),
            ..Default::default()
        };
        // One 0.8 s step across the slip onset, three substep sizes.
        let run = |h: f64| p.advance(1.5, 0.8, &p.initial_state(), &u, h);
        let (a, b, c) = (run(0.02), run(0.01), run(0.005));
        let ratio = (a - b).norm() / (b - c).norm();
        assert!(
            (ratio - 16.0).abs() < 1.6,
            "convergence ratio {ratio}, expected 16"
        );
    }

    #[test]
    fn slip_is_off_at_the_onset_and_on_just_after() {
        let p = paper();
        let x = p.initial_state();
        let at = p.outputs(2.0, &x, &Input::default());
        assert_eq!((at.slip_r, at.slip_l, at.slip_lat), (0.0, 0.0, 0.0));
        let after = p.outputs(2.0 + 1e-9, &x, &Input::default());
        assert!((after.slip_lat - 0.5).abs() < 1e-15);
        assert!((after.slip_r - 2.0 * 2.0f64.sin()).abs() < 1e-8);
    }

    #[test]
    fn step_split_at_the_onset_equals_two_steps_meeting_there() {
        let p = paper();
        let u = Input {
            tau: Vector2::new(1.0, -1.0),
            ..Default::default()
        };
        let x0 = p.initial_state();
        let one = p.advance(1.95, 0.1, &x0, &u, 1e-3);
        let mid = p.advance(1.95, 0.05, &x0, &u, 1e-3);
        let two = p.advance(2.0, 0.05, &mid, &u, 1e-3);
        assert!((one - two).norm() < 1e-14, "{}", (one - two).norm());
    }

    /// Every output's rate equals a central difference along the motion
    /// (state moved by ẋ, inputs by their rates), at points with and
    /// without slip, with ramping inputs of every kind.
    #[test]
    fn output_rates_are_the_time_derivatives_of_the_outputs() {
        let p = paper();
        let u = Input {
            tau: Vector2::new(4.0, -2.5),
            ext_slip: Vector3::new(0.1, -0.2, 0.05),
            ext_tau_d: Vector2::new(0.3, 0.1),
        };
        let du = Input {
            tau: Vector2::new(-3.0, 7.0),
            ext_slip: Vector3::new(0.4, 0.3, -0.6),
            ext_tau_d: Vector2::new(1.0, -2.0),
        };
        let x = State::from([0.2, -0.4, 0.7, 3.0, -1.5]);
        for (t, on) in [(0.7, false), (3.3, true), (11.0, true)] {
            let rates = p.output_rates(t, &x, &u, &du, on);
            let at = |d: f64| {
                let ud = u.ramp(&du, d);
                let xd = x + p.derivative_at(&x, &u, &p.at_time_ramped(t, on, &u, &du)) * d;
                let o = p.outputs_with(t + d, &xd, &ud, on);
                [
                    o.x_m, o.y_m, o.theta, o.dx_m, o.dy_m, o.dtheta, o.dphi_r, o.dphi_l, o.x_p,
                    o.y_p,
                ]
            };
            let d = 1e-6;
            let (hi, lo) = (at(d), at(-d));
            let r = [
                rates.x_m,
                rates.y_m,
                rates.theta,
                rates.dx_m,
                rates.dy_m,
                rates.dtheta,
                rates.dphi_r,
                rates.dphi_l,
                rates.x_p,
                rates.y_p,
            ];
            for k in 0..r.len() {
                let fd = (hi[k] - lo[k]) / (2.0 * d);
                assert!(
                    (fd - r[k]).abs() <= 1e-7 * (1.0 + r[k].abs()),
                    "t = {t}, output {k}: rate {} vs central difference {fd}",
                    r[k]
                );
            }
            // The slip outputs' rates: the profile's accelerations plus the
            // external slip's rate.
            let s = p.slip.slip(t, on);
            assert_eq!(rates.slip_lat, s.acceleration[2] + du.ext_slip[2]);
        }
    }

    /// The outputs of [`Plant::outputs_with`] as an array (the tangent
    /// tests compare them all).
    fn all(o: &Outputs) -> [f64; 13] {
        [
            o.x_m, o.y_m, o.theta, o.dx_m, o.dy_m, o.dtheta, o.dphi_r, o.dphi_l, o.x_p, o.y_p,
            o.slip_r, o.slip_l, o.slip_lat,
        ]
    }

    /// The directional derivatives equal central differences of ẋ and of
    /// every output at 200 random points, states, inputs and seeds (slip
    /// on and off), to 1e-7 relative (docs/model.md §14).
    #[test]
    fn tangents_are_the_directional_derivatives() {
        use rand_chacha::ChaCha8Rng;
        use rand_core::{RngCore, SeedableRng};
        let p = paper();
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        let mut draw =
            |scale: f64| ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * scale;
        for k in 0..200 {
            let t = 0.5 + draw(1.0).abs() * 10.0;
            let on = k % 2 == 0;
            let x = State::from([draw(2.0), draw(2.0), draw(4.0), draw(20.0), draw(20.0)]);
            let u = Input {
                tau: Vector2::new(draw(5.0), draw(5.0)),
                ext_slip: Vector3::new(draw(0.5), draw(0.5), draw(0.5)),
                ext_tau_d: Vector2::new(draw(1.0), draw(1.0)),
            };
            let dx = State::from([draw(1.0), draw(1.0), draw(1.0), draw(1.0), draw(1.0)]);
            let du = Input {
                tau: Vector2::new(draw(1.0), draw(1.0)),
                ext_slip: Vector3::new(draw(1.0), draw(1.0), draw(1.0)),
                ext_tau_d: Vector2::new(draw(1.0), draw(1.0)),
            };
            let (der, out) = p.tangent(t, &x, &u, on, &dx, &du);
            let at = |e: f64| {
                let (xe, ue) = (x + dx * e, u.ramp(&du, e));
                (
                    p.derivative(t, &xe, &ue, on),
                    all(&p.outputs_with(t, &xe, &ue, on)),
                )
            };
            let e = 1e-6;
            let ((f_hi, o_hi), (f_lo, o_lo)) = (at(e), at(-e));
            let close = |exact: f64, fd: f64, what: &str| {
                assert!(
                    (exact - fd).abs() <= 1e-7 * (1.0 + exact.abs()),
                    "point {k}, {what}: tangent {exact} vs central difference {fd}"
                );
            };
            for i in 0..5 {
                close(der[i], (f_hi[i] - f_lo[i]) / (2.0 * e), &format!("der {i}"));
            }
            for (i, exact) in all(&out).into_iter().enumerate() {
                close(
                    exact,
                    (o_hi[i] - o_lo[i]) / (2.0 * e),
                    &format!("output {i}"),
                );
            }
        }
    }

    /// Rates of zero are the held step bit for bit; a ramp over one step is
    /// the ramp over two half steps, the second starting where the first
    /// ends (one input function of time, however the step is cut).
    #[test]
    fn a_ramped_step_is_one_input_function_of_time() {
        let p = paper();
        let u = Input {
            tau: Vector2::new(4.0, 2.0),
            ext_slip: Vector3::new(0.1, 0.0, -0.1),
            ..Default::default()
        };
        let x = p.initial_state();
        assert_eq!(
            p.advance_ramped(1.9, 0.2, &x, &u, &Input::default(), 1e-3),
            p.advance(1.9, 0.2, &x, &u, 1e-3)
        );
        let du = Input {
            tau: Vector2::new(-20.0, 15.0),
            ext_slip: Vector3::new(0.5, -0.5, 0.2),
            ext_tau_d: Vector2::new(3.0, 0.0),
        };
        let one = p.advance_ramped(1.9, 0.2, &x, &u, &du, 1e-3);
        let mid = p.advance_ramped(1.9, 0.1, &x, &u, &du, 1e-3);
        let two = p.advance_ramped(2.0, 0.1, &mid, &u.ramp(&du, 0.1), &du, 1e-3);
        assert!((one - two).norm() < 1e-12, "{}", (one - two).norm());
        assert!((one - p.advance(1.9, 0.2, &x, &u, 1e-3)).norm() > 1e-3);
    }

    #[test]
    fn external_slip_adds_to_pose_rates_directly() {
        let p = calm();
        let x = p.initial_state();
        let u = Input {
            ext_slip: Vector3::new(0.2, 0.2, 0.1),
            ..Default::default()
        };
        let o = p.outputs(0.0, &x, &u);
        let (s, c) = 0.1f64.sin_cos();
        assert!((o.dx_m - (0.2 * c - 0.1 * s)).abs() < 1e-15);
        assert!((o.dy_m - (0.2 * s + 0.1 * c)).abs() < 1e-15);
        assert_eq!(o.dtheta, 0.0);
        assert_eq!((o.slip_r, o.slip_lat), (0.2, 0.1));
    }
}
