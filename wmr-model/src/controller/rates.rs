//! Time derivatives of the controller's outputs (docs/model.md §13): what
//! the FMU returns from `fmi2GetRealOutputDerivatives`, so that an importer
//! can extrapolate the torques over a communication step.
//!
//! Forward-mode differentiation of §6–9 written out by hand: each rate is
//! computed beside the quantity of `errors.rs`, `law.rs` or `nn.rs` it
//! differentiates, in the same order, from the measurement's and the
//! target's rates and the weights' rates (the tuning law). The tests check
//! every rate against central differences along a motion.

use nalgebra::{Matrix2, Vector2};

use super::errors::{ErrorCoordinates, Guard, Measurement};
use super::nn::{Forward, Weights};
use super::trajectory::Target;
use super::{Controller, Law};
use crate::params::RobotParams;

impl Measurement {
    /// The ramp `self + rate · dt` (docs/model.md §13); `rate` holds the
    /// time derivative of each field.
    pub fn ramp(&self, rate: &Measurement, dt: f64) -> Measurement {
        Measurement {
            x_m: self.x_m + rate.x_m * dt,
            y_m: self.y_m + rate.y_m * dt,
            theta: self.theta + rate.theta * dt,
            dx_m: self.dx_m + rate.dx_m * dt,
            dy_m: self.dy_m + rate.dy_m * dt,
            dtheta: self.dtheta + rate.dtheta * dt,
            dphi_r: self.dphi_r + rate.dphi_r * dt,
            dphi_l: self.dphi_l + rate.dphi_l * dt,
        }
    }

    /// Every field zero.
    pub fn is_zero(&self) -> bool {
        *self == Measurement::default()
    }
}

/// d/dt of the error coordinates of §6.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoordinateRates {
    /// dζ/dt (= ė).
    pub zeta: Vector2<f64>,
    /// d/dt of the ζ̇ the controller computes from the measured rates.
    pub zeta_dot: Vector2<f64>,
    pub phi: Vector2<f64>,
    pub h_inv: Matrix2<f64>,
    pub kappa: Vector2<f64>,
    pub mu: f64,
}

/// The rates of `ec` (computed for `m`, `d` with `guard`) given the
/// measurement's rates `dm` and the target's `dd` (docs/model.md §13).
#[allow(clippy::too_many_arguments)]
pub fn coordinate_rates(
    robot: &RobotParams,
    lambda: &Vector2<f64>,
    guard: Guard,
    ec: &ErrorCoordinates,
    m: &Measurement,
    dm: &Measurement,
    d: &Target,
    dd: &Target,
) -> CoordinateRates {
    let (r, b) = (robot.r, robot.b);
    let (s, c) = m.theta.sin_cos();
    let (ds, dc) = (c * dm.theta, -s * dm.theta);
    let dp = d.p - Vector2::new(m.x_m, m.y_m);
    let dv = d.dp - Vector2::new(m.dx_m, m.dy_m);
    let ddp = dd.p - Vector2::new(dm.x_m, dm.y_m);
    let ddv = dd.dp - Vector2::new(dm.dx_m, dm.dy_m);
    let zeta = ec.zeta;
    // ζ = Rᵀ(θ) (p_D − p_M).
    let dzeta = Vector2::new(
        dc * dp[0] + c * ddp[0] + ds * dp[1] + s * ddp[1],
        -ds * dp[0] - s * ddp[0] + dc * dp[1] + c * ddp[1],
    );
    // ζ̇ = Rᵀ (ṗ_D − ṗ_M) + θ̇ [ζ2, −ζ1], with the measured θ̇.
    let dzeta_dot = Vector2::new(
        dc * dv[0]
            + c * ddv[0]
            + ds * dv[1]
            + s * ddv[1]
            + dm.dtheta * zeta[1]
            + m.dtheta * dzeta[1],
        -ds * dv[0] - s * ddv[0] + dc * dv[1] + c * ddv[1]
            - dm.dtheta * zeta[0]
            - m.dtheta * dzeta[0],
    );
    let dphi = dzeta_dot + lambda.component_mul(&dzeta);
    // The guarded ζ1 (errors::guard_zeta1): constant while the guard holds
    // it at its floor, else ζ1 itself or, with a held side, side · |ζ1|.
    let dz1 = match guard.side {
        _ if ec.clamped => 0.0,
        None => dzeta[0],
        Some(side) => side * zeta[0].signum() * dzeta[0],
    };
    let q = r / (2.0 * b);
    let dh = Matrix2::new(dzeta[1] * q, -dzeta[1] * q, -dz1 * q, dz1 * q);
    let dh_inv = -ec.h_inv * dh * ec.h_inv;
    let mu = ec.mu;
    let dmu = r * (dm.dphi_r - dm.dphi_l) / (2.0 * b);
    let (xd, yd, xdd, ydd) = (d.dp[0], d.dp[1], d.ddp[0], d.ddp[1]);
    let (dxd, dyd, dxdd, dydd) = (dd.dp[0], dd.dp[1], dd.ddp[0], dd.ddp[1]);
    let zd = ec.zeta_dot;
    let dpsi1 = Vector2::new(
        dzeta_dot[1] * mu + zd[1] * dmu + dxdd * c + xdd * dc + dydd * s + ydd * ds
            - (dxd * mu * s + xd * dmu * s + xd * mu * ds)
            + (dyd * mu * c + yd * dmu * c + yd * mu * dc),
        -dzeta_dot[0] * mu - zd[0] * dmu - dxdd * s - xdd * ds + dydd * c + ydd * dc
            - (dxd * mu * c + xd * dmu * c + xd * mu * dc)
            - (dyd * mu * s + yd * dmu * s + yd * mu * ds),
    );
    let q_kappa = lambda.component_mul(&zd) + ec.psi1;
    let dkappa = dh_inv * q_kappa + ec.h_inv * (lambda.component_mul(&dzeta_dot) + dpsi1);
    CoordinateRates {
        zeta: dzeta,
        zeta_dot: dzeta_dot,
        phi: dphi,
        h_inv: dh_inv,
        kappa: dkappa,
        mu: dmu,
    }
}

/// d/dt of the controller's real outputs (docs/model.md §10, §13).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OutputRates {
    pub tau: Vector2<f64>,
    /// Of x_D, y_D.
    pub target: Vector2<f64>,
    pub e: Vector2<f64>,
    pub phi: Vector2<f64>,
    pub pos_error: f64,
}

impl Controller {
    /// The rates of [`Controller::evaluate`]'s outputs at `t` for the
    /// measurement `m` with rates `dm`, the external target `ext` with
    /// rates `dext`, and `weights` with their rates `w_rate` (the tuning
    /// law at `t`; zero for law 1). `fwd` holds the forward pass after.
    #[allow(clippy::too_many_arguments)]
    pub fn output_rates(
        &self,
        t: f64,
        m: &Measurement,
        dm: &Measurement,
        (ext, dext): (&Target, &Target),
        weights: &Weights,
        w_rate: &Weights,
        fwd: &mut Forward,
    ) -> OutputRates {
        let dtarget = self.config.trajectory.rate_at(t, dext);
        self.output_tangent(t, m, dm, (ext, &dtarget), weights, w_rate, fwd)
    }

    /// The outputs' derivative along any direction: the measurement moving
    /// by `dm`, the target by `dtarget` and the weights by `dw` (the time
    /// derivative is the direction of the inputs' and the target's rates
    /// and the tuning law; a directional derivative any seed, docs/model.md
    /// §14). `fwd` holds the forward pass after.
    #[allow(clippy::too_many_arguments)]
    pub fn output_tangent(
        &self,
        t: f64,
        m: &Measurement,
        dm: &Measurement,
        (ext, dtarget): (&Target, &Target),
        weights: &Weights,
        w_rate: &Weights,
        fwd: &mut Forward,
    ) -> OutputRates {
        let c = &self.config;
        let target = c.trajectory.at(t, ext);
        let dtarget = *dtarget;
        let ec = ErrorCoordinates::new(&c.robot, &c.gains.lambda, c.guard(), m, &target);
        let cr = coordinate_rates(
            &c.robot,
            &c.gains.lambda,
            c.guard(),
            &ec,
            m,
            dm,
            &target,
            &dtarget,
        );
        let k = &c.gains.k;
        let (tau, dtau) = match c.law {
            Law::NeuralNetwork => {
                let x = super::nn::xbar(&m.wheels(), &ec.kappa);
                weights.forward_into(&x, fwd);
                let dx = [0.0, dm.dphi_r, dm.dphi_l, cr.kappa[0], cr.kappa[1]];
                // ż = V̇ᵀ x̄ + V̂ᵀ ẋ̄, σ̂̇ = σ̂′ ż, ḟ = Ẇᵀ σ̂ + Ŵᵀ σ̂̇.
                let mut df = Vector2::zeros();
                for col in 0..2 {
                    df[col] = w_rate.w[(0, col)] * fwd.sigma[0];
                }
                for j in 0..weights.n_hidden() {
                    let dz: f64 = (0..5)
                        .map(|i| w_rate.v[(i, j)] * x[i] + weights.v[(i, j)] * dx[i])
                        .sum();
                    let dsigma = fwd.dsigma[j] * dz;
                    for col in 0..2 {
                        df[col] += w_rate.w[(j + 1, col)] * fwd.sigma[j + 1]
                            + weights.w[(j + 1, col)] * dsigma;
                    }
                }
                // τ = M̂ h⁻¹ g, g = −K φ − f̂.
                let g = -k.component_mul(&ec.phi) - fwd.f_hat;
                let dg = -k.component_mul(&cr.phi) - df;
                let tau = self.m_hat * (ec.h_inv * g);
                (tau, self.m_hat * (cr.h_inv * g + ec.h_inv * dg))
            }
            Law::FeedbackLinearization => {
                // τ = M̂ (h⁻¹ (−K φ) − κ) + B̂ v.
                let v = m.wheels();
                let kphi = -k.component_mul(&ec.phi);
                let dkphi = -k.component_mul(&cr.phi);
                let bv = Vector2::new(v[1], -v[0]) * (self.b_hat_coeff * ec.mu);
                let dbv = Vector2::new(dm.dphi_l, -dm.dphi_r) * (self.b_hat_coeff * ec.mu)
                    + Vector2::new(v[1], -v[0]) * (self.b_hat_coeff * cr.mu);
                let tau = self.m_hat * (ec.h_inv * kphi - ec.kappa) + bv;
                let dtau = self.m_hat * (cr.h_inv * kphi + ec.h_inv * dkphi - cr.kappa) + dbv;
                (tau, dtau)
            }
        };
        // A clipped torque stands still (docs/model.md §9).
        let dtau = if c.tau_max > 0.0 {
            dtau.zip_map(&tau, |d, t| if t.abs() > c.tau_max { 0.0 } else { d })
        } else {
            dtau
        };
        let (s, co) = m.theta.sin_cos();
        let gap = m.point_p(&c.robot) - target.p;
        let dgap = Vector2::new(
            dm.x_m - c.robot.c * s * dm.theta,
            dm.y_m + c.robot.c * co * dm.theta,
        ) - dtarget.p;
        let norm = gap.norm();
        OutputRates {
            tau: dtau,
            target: dtarget.p,
            e: cr.zeta,
            phi: cr.phi,
            pos_error: if norm > 0.0 {
                gap.dot(&dgap) / norm
            } else {
                0.0
            },
        }
    }
}

impl Controller {
    /// The directional derivative of the outputs and of the tuning law at
    /// `t` (docs/model.md §14): the measurement moving by `dm`, the
    /// external target by `dext` (seeds of the inputs; a built-in
    /// trajectory does not move with them) and the weights by `dw`; the
    /// tuning law's into `out`. `fwd` holds the forward pass after.
    #[allow(clippy::too_many_arguments)]
    pub fn tangent(
        &self,
        t: f64,
        moving: (&Measurement, &Measurement),
        target: (&Target, &Target),
        weights: &Weights,
        dw: &Weights,
        fwd: &mut Forward,
        out: &mut Weights,
    ) -> OutputRates {
        self.rates_tangent(t, moving, target, weights, dw, out);
        self.outputs_tangent(t, moving, target, weights, dw, fwd)
    }

    /// The outputs' part of [`Controller::tangent`].
    pub fn outputs_tangent(
        &self,
        t: f64,
        (m, dm): (&Measurement, &Measurement),
        (ext, dext): (&Target, &Target),
        weights: &Weights,
        dw: &Weights,
        fwd: &mut Forward,
    ) -> OutputRates {
        let dtarget = self.config.trajectory.tangent(dext);
        self.output_tangent(t, m, dm, (ext, &dtarget), weights, dw, fwd)
    }

    /// The tuning law's part of [`Controller::tangent`], into `out`. Law 1
    /// learns nothing: its weight rates stay zero, and so do their
    /// derivatives.
    pub fn rates_tangent(
        &self,
        t: f64,
        (m, dm): (&Measurement, &Measurement),
        (ext, dext): (&Target, &Target),
        weights: &Weights,
        dw: &Weights,
        out: &mut Weights,
    ) {
        let c = &self.config;
        if c.law == Law::FeedbackLinearization {
            out.w.fill(0.0);
            out.v.fill(0.0);
            return;
        }
        let dtarget = c.trajectory.tangent(dext);
        let target = c.trajectory.at(t, ext);
        let ec = ErrorCoordinates::new(&c.robot, &c.gains.lambda, c.guard(), m, &target);
        let cr = coordinate_rates(
            &c.robot,
            &c.gains.lambda,
            c.guard(),
            &ec,
            m,
            dm,
            &target,
            &dtarget,
        );
        let x = super::nn::xbar(&m.wheels(), &ec.kappa);
        let dx = [0.0, dm.dphi_r, dm.dphi_l, cr.kappa[0], cr.kappa[1]];
        let g = &c.gains;
        weights.derivative_tangent(dw, &x, &dx, &ec.phi, &cr.phi, (g.h1, g.h2, g.alpha), out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controller::{Circle, ControllerConfig, Evaluation, Line, Trajectory};
    use rand_chacha::ChaCha8Rng;
    use rand_core::{RngCore, SeedableRng};

    fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }

    fn measurement(rng: &mut ChaCha8Rng, scale: f64) -> Measurement {
        let mut u = || uniform(rng, -scale, scale);
        Measurement {
            x_m: u(),
            y_m: u(),
            theta: u(),
            dx_m: u(),
            dy_m: u(),
            dtheta: u(),
            dphi_r: u(),
            dphi_l: u(),
        }
    }

    fn target(rng: &mut ChaCha8Rng, scale: f64) -> Target {
        let mut u = || uniform(rng, -scale, scale);
        Target {
            p: Vector2::new(u(), u()),
            dp: Vector2::new(u(), u()),
            ddp: Vector2::new(u(), u()),
        }
    }
    /// The weights' rate as the integration uses it: the tuning law, or
    /// zero for law 1, which learns nothing.
    fn tuning_rate(
        ctl: &Controller,
        t: f64,
        (m, ext): (&Measurement, &Target),
        w: &Weights,
    ) -> Weights {
        match ctl.config.law {
            Law::NeuralNetwork => ctl.weight_rate(t, m, ext, w),
            Law::FeedbackLinearization => Weights {
                w: w.w.map(|_| 0.0),
                v: w.v.map(|_| 0.0),
            },
        }
    }

    /// Every case of the checks below: both laws, the three trajectories,
    /// with and without the torque clip.
    fn each_case(mut f: impl FnMut(Law, Trajectory, f64)) {
        for law in [Law::NeuralNetwork, Law::FeedbackLinearization] {
            for traj in [
                Trajectory::Line(Line::default()),
                Trajectory::Circle(Circle::default()),
                Trajectory::External,
            ] {
                for tau_max in [0.0, 40.0] {
                    f(law, traj, tau_max);
                }
            }
        }
    }

    /// A random point of a run and a random direction: the robot within a
    /// few metres of the target, moving at robot speeds, the guard's floor
    /// small or large, its side free (Co-Simulation) or held (Model
    /// Exchange) when `held_side` may be.
    struct Point {
        cfg: ControllerConfig,
        t: f64,
        ext: Target,
        dext: Target,
        m: Measurement,
        dm: Measurement,
        weights: Weights,
    }

    fn random_point(
        rng: &mut ChaCha8Rng,
        (law, traj, tau_max): (Law, Trajectory, f64),
        held_side: bool,
    ) -> Point {
        let coin = |rng: &mut ChaCha8Rng| uniform(rng, 0.0, 1.0) < 0.5;
        let cfg = ControllerConfig {
            law,
            trajectory: traj,
            zeta1_min: if coin(rng) { 0.05 } else { 4.0 },
            zeta1_side: (held_side && coin(rng)).then_some(-1.0),
            tau_max,
            ..Default::default()
        };
        let t = uniform(rng, 0.0, 30.0);
        let (ext, dext) = (target(rng, 3.0), target(rng, 1.0));
        let d = cfg.trajectory.at(t, &ext);
        let mut m = measurement(rng, 1.5);
        m.x_m += d.p[0];
        m.y_m += d.p[1];
        let dm = measurement(rng, 1.0);
        let mut weights = Weights::init(6, -1.0, 1.0, rng.next_u64());
        weights.w *= 3.0;
        Point {
            cfg,
            t,
            ext,
            dext,
            m,
            dm,
            weights,
        }
    }

    /// The guard (its floor or its sign) or the clip switching within the
    /// widest difference, or a point near h's singularity (|ζ1| < 0.3 m
    /// unguarded, where the higher derivatives swamp every difference
    /// quotient): such points are skipped.
    fn near_a_switch(cfg: &ControllerConfig, at: &mut dyn FnMut(f64) -> Evaluation) -> bool {
        let (mid, hi, lo) = (at(0.0), at(2e-4), at(-2e-4));
        let switches = |a: f64, b: f64| a.signum() != b.signum();
        let guard = |e: &Evaluation| e.ec.zeta[0].abs() - cfg.zeta1_min;
        let clip = |e: &Evaluation, k: usize| e.tau[k].abs() - cfg.tau_max;
        switches(guard(&hi), guard(&lo))
            || switches(hi.ec.zeta[0], lo.ec.zeta[0])
            || (cfg.tau_max > 0.0 && (0..2).any(|k| switches(clip(&hi, k), clip(&lo, k))))
            || (!mid.ec.clamped && mid.ec.zeta[0].abs() < 0.3)
    }

    /// Fourth-order central differences (Richardson on steps d and 2d)
    /// for d from 1e-4 down to 1e-7: the distance of the closest to
    /// `exact` (a wrong derivative agrees with none; a right one with the
    /// difference whose truncation and round-off are both small).
    fn closest_difference(f: &mut dyn FnMut(f64) -> f64, exact: f64) -> f64 {
        [1e-4, 1e-5, 1e-6, 1e-7]
            .iter()
            .map(|&d| (8.0 * (f(d) - f(-d)) - (f(2.0 * d) - f(-2.0 * d))) / (12.0 * d))
            .map(|fd| (fd - exact).abs())
            .fold(f64::INFINITY, f64::min)
    }

    /// The outputs of [`OutputRates`], each with how an evaluation gives it.
    type Output = (
        &'static str,
        fn(&OutputRates) -> f64,
        fn(&Evaluation) -> f64,
    );
    const OUTPUTS: [Output; 9] = [
        ("tau_R", |r| r.tau[0], |e| e.tau[0]),
        ("tau_L", |r| r.tau[1], |e| e.tau[1]),
        ("x_D", |r| r.target[0], |e| e.target.p[0]),
        ("y_D", |r| r.target[1], |e| e.target.p[1]),
        ("e_1", |r| r.e[0], |e| e.ec.e[0]),
        ("e_2", |r| r.e[1], |e| e.ec.e[1]),
        ("phi_1", |r| r.phi[0], |e| e.ec.phi[0]),
        ("phi_2", |r| r.phi[1], |e| e.ec.phi[1]),
        ("pos_error", |r| r.pos_error, |e| e.pos_error),
    ];

    /// Every output of `derivative` against the differences of `at`, to
    /// 1e-7 of the torques' scale (they reach hundreds of N·m).
    fn check_outputs(
        derivative: &OutputRates,
        at: &mut dyn FnMut(f64) -> Evaluation,
        what: &dyn Fn() -> String,
    ) {
        let size = at(0.0).tau.abs().max() + 1.0;
        for (name, of, f) in OUTPUTS {
            let exact = of(derivative);
            let err = closest_difference(&mut |d| f(&at(d)), exact);
            assert!(
                err <= 1e-7 * (exact.abs() + size),
                "{}: d{name} = {exact}, off by {err} from every difference",
                what()
            );
        }
    }

    /// Each output's rate against a central difference along a motion in
    /// which every input ramps at its rate and the weights move at their
    /// tuning-law rate: both laws, the three trajectories, the ζ1 guard on
    /// and off, the torque clip, at 200 random points each.
    #[test]
    fn output_rates_are_the_time_derivatives_of_the_outputs() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut checked = 0;
        each_case(|law, traj, tau_max| {
            for _ in 0..200 {
                checked += check_rates(&mut rng, (law, traj, tau_max));
            }
        });
        // Points near a switch or h's singularity are skipped.
        assert!(checked > 1500, "{checked} points checked");
    }

    fn check_rates(rng: &mut ChaCha8Rng, case: (Law, Trajectory, f64)) -> usize {
        let p = random_point(rng, case, false);
        let mut ctl = Controller::new(p.cfg);
        let w_rate = tuning_rate(&ctl, p.t, (&p.m, &p.ext), &p.weights);
        let rates = ctl.output_rates(
            p.t,
            &p.m,
            &p.dm,
            (&p.ext, &p.dext),
            &p.weights,
            &w_rate,
            &mut Forward::default(),
        );
        let mut at = |dt: f64| {
            let w = Weights {
                w: &p.weights.w + &w_rate.w * dt,
                v: &p.weights.v + &w_rate.v * dt,
            };
            ctl.evaluate(p.t + dt, &p.m.ramp(&p.dm, dt), &p.ext.ramp(&p.dext, dt), &w)
        };
        if near_a_switch(&p.cfg, &mut at) {
            return 0;
        }
        check_outputs(&rates, &mut at, &|| format!("{case:?} at t = {}", p.t));
        1
    }

    /// The directional derivatives (docs/model.md §14) against differences
    /// along a direction in the measurement, the external target and the
    /// weights at a fixed time: every output and every element of the
    /// tuning law's rate, both laws, three trajectories, guard on and off
    /// (held side too, as in Model Exchange), the clip.
    #[test]
    fn tangents_are_the_directional_derivatives() {
        let mut rng = ChaCha8Rng::seed_from_u64(14);
        let mut checked = 0;
        each_case(|law, traj, tau_max| {
            for _ in 0..60 {
                checked += check_tangent(&mut rng, (law, traj, tau_max));
            }
        });
        assert!(checked > 450, "{checked} points checked");
    }

    fn check_tangent(rng: &mut ChaCha8Rng, case: (Law, Trajectory, f64)) -> usize {
        let p = random_point(rng, case, true);
        let mut ctl = Controller::new(p.cfg);
        let dw = Weights::init(6, -1.0, 1.0, rng.next_u64());
        let mut d_rate = p.weights.clone();
        let tangent = ctl.tangent(
            p.t,
            (&p.m, &p.dm),
            (&p.ext, &p.dext),
            &p.weights,
            &dw,
            &mut Forward::default(),
            &mut d_rate,
        );
        let moved = |e: f64| {
            (
                p.m.ramp(&p.dm, e),
                p.ext.ramp(&p.dext, e),
                Weights {
                    w: &p.weights.w + &dw.w * e,
                    v: &p.weights.v + &dw.v * e,
                },
            )
        };
        let mut at = |e: f64| {
            let (me, xe, we) = moved(e);
            ctl.evaluate(p.t, &me, &xe, &we)
        };
        if near_a_switch(&p.cfg, &mut at) {
            return 0;
        }
        check_outputs(&tangent, &mut at, &|| format!("{case:?}"));
        // The tuning law's rate, element by element.
        let rate = |e: f64| {
            let (me, xe, we) = moved(e);
            tuning_rate(&ctl, p.t, (&me, &xe), &we)
        };
        let base = rate(0.0);
        let scale = 1.0 + base.w.abs().max().max(base.v.abs().max());
        let mut cache: Vec<(u64, Weights)> = Vec::new();
        for (of_v, exact) in [(false, &d_rate.w), (true, &d_rate.v)] {
            for (k, &ex) in exact.iter().enumerate() {
                let mut f = |e: f64| {
                    let r = match cache.iter().position(|(b, _)| *b == e.to_bits()) {
                        Some(i) => &cache[i].1,
                        None => {
                            cache.push((e.to_bits(), rate(e)));
                            &cache[cache.len() - 1].1
                        }
                    };
                    if of_v {
                        r.v[k]
                    } else {
                        r.w[k]
                    }
                };
                let err = closest_difference(&mut f, ex);
                assert!(
                    err <= 1e-7 * (ex.abs() + scale),
                    "{case:?}: d(rate of {} [{k}]) = {ex}, off by {err}",
                    if of_v { "V" } else { "W" }
                );
            }
        }
        1
    }

    /// Rates of zero give rates of the outputs that are those of time and
    /// the weights alone: a held measurement on the line sees the target
    /// move at its velocity.
    #[test]
    fn a_held_measurement_sees_only_the_target_move() {
        let ctl = Controller::new(ControllerConfig::default());
        let m = Measurement::default();
        let w = Weights::init(10, 0.0, 1.0, 1);
        let zero = Weights {
            w: w.w.map(|_| 0.0),
            v: w.v.map(|_| 0.0),
        };
        let r = ctl.output_rates(
            1.0,
            &m,
            &Measurement::default(),
            (&Target::default(), &Target::default()),
            &w,
            &zero,
            &mut Forward::default(),
        );
        assert_eq!(r.target, Vector2::new(0.75, 0.5));
        // ζ = p_D − p_M at θ = 0: ė = ṗ_D.
        assert!((r.e - Vector2::new(0.75, 0.5)).norm() < 1e-15);
    }
}
