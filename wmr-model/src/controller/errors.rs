//! The error coordinates of docs/model.md §6 (paper eqs. 12–14): ζ, ζ̇, e, φ, the
//! input matrix h with its ζ1 guard (Remark 2), Ψ1 and κ.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use super::trajectory::Target;
use crate::params::RobotParams;

/// What the controller measures (docs/model.md §6): pose, pose rates (an ideal
/// position/velocity sensor) and wheel speeds (encoders). Never the slip.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Measurement {
    pub x_m: f64,
    pub y_m: f64,
    pub theta: f64,
    pub dx_m: f64,
    pub dy_m: f64,
    pub dtheta: f64,
    pub dphi_r: f64,
    pub dphi_l: f64,
}

impl Measurement {
    /// The wheel speeds v = [φ̇_R, φ̇_L].
    pub fn wheels(&self) -> Vector2<f64> {
        Vector2::new(self.dphi_r, self.dphi_l)
    }

    /// μ = r (φ̇_R − φ̇_L) / (2b), the yaw rate the encoders see.
    pub fn mu(&self, robot: &RobotParams) -> f64 {
        robot.r * (self.dphi_r - self.dphi_l) / (2.0 * robot.b)
    }

    /// The tracked point P computed from the measured pose.
    pub fn point_p(&self, robot: &RobotParams) -> Vector2<f64> {
        Vector2::new(
            self.x_m + robot.c * self.theta.cos(),
            self.y_m + robot.c * self.theta.sin(),
        )
    }
}

/// Everything of §6 at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorCoordinates {
    pub zeta: Vector2<f64>,
    pub zeta_dot: Vector2<f64>,
    /// e = ζ − ζ_d, ζ_d = [C, 0].
    pub e: Vector2<f64>,
    /// φ = ė + Λ e.
    pub phi: Vector2<f64>,
    /// h with the guarded ζ1.
    pub h: Matrix2<f64>,
    pub h_inv: Matrix2<f64>,
    /// Whether the ζ1 guard was active.
    pub clamped: bool,
    pub psi1: Vector2<f64>,
    /// κ = h⁻¹ (Λ ė + Ψ1) (ζ̈_d = 0).
    pub kappa: Vector2<f64>,
    pub mu: f64,
}

/// The ζ1 guard inside h (docs/model.md §6): the floor of |ζ1|, and
/// where the sign comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guard {
    /// `zeta1_min`.
    pub min: f64,
    /// `None`: sign(ζ1) of the moment (Co-Simulation and the monolithic
    /// model). `Some(±1)`: a sign held between events (Model Exchange,
    /// §12): the guarded ζ1 is then continuous in time, and its jump from
    /// +ζ1_min to −ζ1_min happens at the event where ζ1 crosses zero.
    pub side: Option<f64>,
}

impl From<f64> for Guard {
    fn from(min: f64) -> Guard {
        Guard { min, side: None }
    }
}

/// ζ1 ← sign(ζ1) · max(|ζ1|, ζ1_min), sign(0) = +1 (docs/model.md §6
/// [choice]); with a held side, side · max(|ζ1|, ζ1_min). The flag: |ζ1| is
/// below the floor.
pub fn guard_zeta1(zeta1: f64, guard: impl Into<Guard>) -> (f64, bool) {
    let g = guard.into();
    match g.side {
        None if zeta1.abs() >= g.min => (zeta1, false),
        None => {
            let sign = if zeta1 < 0.0 { -1.0 } else { 1.0 };
            (sign * g.min, true)
        }
        Some(side) => (side * zeta1.abs().max(g.min), zeta1.abs() < g.min),
    }
}

/// The sign the guard holds after an event at which ζ1 has this value and
/// rate: its sign, or, where an importer located the crossing exactly at
/// ζ1 = 0, the sign it is heading to (else the sign held so far).
pub fn guard_side(zeta1: f64, zeta1_rate: f64, held: f64) -> f64 {
    if zeta1 != 0.0 {
        zeta1.signum()
    } else if zeta1_rate != 0.0 {
        zeta1_rate.signum()
    } else {
        held
    }
}

/// h(ζ) of docs/model.md §6 for a (guarded) ζ1 and ζ2.
pub fn h_matrix(zeta1: f64, zeta2: f64, robot: &RobotParams) -> Matrix2<f64> {
    let (r, b) = (robot.r, robot.b);
    Matrix2::new(
        (zeta2 / b - 1.0) * r / 2.0,
        -(zeta2 / b + 1.0) * r / 2.0,
        -zeta1 * r / (2.0 * b),
        zeta1 * r / (2.0 * b),
    )
}

/// The closed-form inverse of h, using det h = −ζ1 r² / (2b).
pub fn h_inverse(h: &Matrix2<f64>) -> Matrix2<f64> {
    let det = h[(0, 0)] * h[(1, 1)] - h[(0, 1)] * h[(1, 0)];
    Matrix2::new(h[(1, 1)], -h[(0, 1)], -h[(1, 0)], h[(0, 0)]) / det
}

impl ErrorCoordinates {
    /// §6 for the measurement `m`, the target `d`, gains Λ = diag(`lambda`)
    /// and the ζ1 guard (`zeta1_min`, or a [`Guard`]).
    pub fn new(
        robot: &RobotParams,
        lambda: &Vector2<f64>,
        guard: impl Into<Guard>,
        m: &Measurement,
        d: &Target,
    ) -> ErrorCoordinates {
        Self::with_sin_cos(robot, lambda, guard, m, d, m.theta.sin_cos())
    }

    /// [`ErrorCoordinates::new`] with `(sin θ, cos θ)` of the measurement
    /// given: the weight integration holds the measurement over a step and
    /// evaluates the coordinates at every RK4 stage, so it computes them once
    /// (the same values, hence the same bits).
    #[inline]
    pub fn with_sin_cos(
        robot: &RobotParams,
        lambda: &Vector2<f64>,
        guard: impl Into<Guard>,
        m: &Measurement,
        d: &Target,
        (s, c): (f64, f64),
    ) -> ErrorCoordinates {
        let dp = d.p - Vector2::new(m.x_m, m.y_m);
        let dv = d.dp - Vector2::new(m.dx_m, m.dy_m);
        let zeta = Vector2::new(c * dp[0] + s * dp[1], -s * dp[0] + c * dp[1]);
        let zeta_dot = Vector2::new(
            c * dv[0] + s * dv[1] + m.dtheta * zeta[1],
            -s * dv[0] + c * dv[1] - m.dtheta * zeta[0],
        );
        let e = zeta - Vector2::new(robot.c, 0.0);
        let phi = zeta_dot + lambda.component_mul(&e);
        let (z1, clamped) = guard_zeta1(zeta[0], guard);
        let h = h_matrix(z1, zeta[1], robot);
        let h_inv = h_inverse(&h);
        let mu = m.mu(robot);
        let (xd, yd) = (d.dp[0], d.dp[1]);
        let (xdd, ydd) = (d.ddp[0], d.ddp[1]);
        let psi1 = Vector2::new(
            zeta_dot[1] * mu + xdd * c + ydd * s - xd * mu * s + yd * mu * c,
            -zeta_dot[0] * mu - xdd * s + ydd * c - xd * mu * c - yd * mu * s,
        );
        let kappa = h_inv * (lambda.component_mul(&zeta_dot) + psi1);
        ErrorCoordinates {
            zeta,
            zeta_dot,
            e,
            phi,
            h,
            h_inv,
            clamped,
            psi1,
            kappa,
            mu,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn h_and_its_determinant_match_the_closed_form() {
        let robot = RobotParams::default();
        let (z1, z2) = (0.7, -0.2);
        let h = h_matrix(z1, z2, &robot);
        let det = -z1 * robot.r * robot.r / (2.0 * robot.b);
        assert!((h.determinant() - det).abs() < 1e-15);
        assert!((h * h_inverse(&h) - Matrix2::identity()).norm() < 1e-13);
        // Hand values: r = 0.15, b = 0.3.
        assert!((h[(0, 0)] - (-0.2 / 0.3 - 1.0) * 0.075).abs() < 1e-15);
        assert!((h[(1, 1)] - 0.7 * 0.25).abs() < 1e-15);
    }

    #[test]
    fn guard_keeps_sign_and_floor() {
        assert_eq!(guard_zeta1(0.2, 0.05), (0.2, false));
        assert_eq!(guard_zeta1(0.01, 0.05), (0.05, true));
        assert_eq!(guard_zeta1(-0.01, 0.05), (-0.05, true));
        assert_eq!(guard_zeta1(0.0, 0.05), (0.05, true));
        assert_eq!(guard_zeta1(-0.05, 0.05), (-0.05, false));
    }

    #[test]
    fn zeta_is_the_target_in_the_body_frame() {
        let robot = RobotParams::default();
        let m = Measurement {
            theta: std::f64::consts::FRAC_PI_2,
            ..Default::default()
        };
        let d = Target {
            p: Vector2::new(0.0, 2.0),
            ..Default::default()
        };
        let ec = ErrorCoordinates::new(&robot, &Vector2::new(2.0, 2.0), 0.05, &m, &d);
        assert!(
            (ec.zeta - Vector2::new(2.0, 0.0)).norm() < 1e-15,
            "{}",
            ec.zeta
        );
        assert!((ec.e - Vector2::new(1.5, 0.0)).norm() < 1e-15);
        assert!((ec.phi - Vector2::new(3.0, 0.0)).norm() < 1e-15);
    }

    /// κ from an independent evaluation of h⁻¹(Λ ė + Ψ1) with nalgebra's
    /// general inverse and the Ψ1 formula written out again.
    #[test]
    fn kappa_matches_an_independent_evaluation() {
        let robot = RobotParams::default();
        let m = Measurement {
            x_m: 0.1,
            y_m: -0.3,
            theta: 0.4,
            dx_m: 0.2,
            dy_m: 0.1,
            dtheta: -0.3,
            dphi_r: 2.0,
            dphi_l: 1.0,
        };
        let d = Target {
            p: Vector2::new(3.0, -1.0),
            dp: Vector2::new(0.75, 0.5),
            ddp: Vector2::new(0.1, -0.2),
        };
        let lam = Vector2::new(2.0, 2.0);
        let ec = ErrorCoordinates::new(&robot, &lam, 0.05, &m, &d);
        let (th, mu) = (m.theta, 0.15 * 1.0 / 0.6);
        let zd = ec.zeta_dot;
        let psi = Vector2::new(
            zd[1] * mu + 0.1 * th.cos() - 0.2 * th.sin() - 0.75 * mu * th.sin()
                + 0.5 * mu * th.cos(),
            -zd[0] * mu
                - 0.1 * th.sin()
                - 0.2 * th.cos()
                - 0.75 * mu * th.cos()
                - 0.5 * mu * th.sin(),
        );
        let kappa = ec.h.try_inverse().unwrap() * (lam.component_mul(&zd) + psi);
        assert!((kappa - ec.kappa).norm() < 1e-12, "{kappa} vs {}", ec.kappa);
        assert!((ec.mu - mu).abs() < 1e-15);
    }
}
