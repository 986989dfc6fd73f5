//! Robot parameters (docs/model.md §1) and the dynamic matrices of the plant
//! (docs/model.md §3, paper eq. 11).

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// The robot of the paper's Table. Units SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotParams {
    /// Platform mass m_G [kg].
    pub m_g: f64,
    /// Platform inertia about the vertical axis through G, I_G [kg·m²].
    pub i_g: f64,
    /// Distance M→G, a [m].
    pub a: f64,
    /// Distance M→P (tracked point ahead of M), C [m].
    pub c: f64,
    /// Mass of each driving wheel m_W [kg].
    pub m_w: f64,
    /// Wheel inertia about its axle I_W [kg·m²].
    pub i_w: f64,
    /// Wheel inertia about a diameter I_D [kg·m²].
    pub i_d: f64,
    /// Half the distance between the driving wheels, b [m].
    pub b: f64,
    /// Wheel radius r [m].
    pub r: f64,
}

impl Default for RobotParams {
    /// docs/model.md §1 (the paper's Table).
    fn default() -> Self {
        RobotParams {
            m_g: 10.0,
            i_g: 4.0,
            a: 0.2,
            c: 0.5,
            m_w: 2.0,
            i_w: 0.1,
            i_d: 0.05,
            b: 0.3,
            r: 0.15,
        }
    }
}

/// The matrices of `M v̇ = τ − B v − Q γ̈ − Cη η̇ − G η̈ − τ_d` (docs/model.md §3).
/// B and Cη are linear in ω, so only their coefficients are stored.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dynamics {
    /// Inertia matrix M = [[m11, m12], [m12, m11]].
    pub mass: Matrix2<f64>,
    /// M⁻¹, computed once.
    pub mass_inv: Matrix2<f64>,
    /// Slip-acceleration matrix Q = [[Q1, Q2], [Q2, Q1]] (with r/(4b²), docs/model.md §3 [choice]).
    pub q: Matrix2<f64>,
    /// B = `b_coeff` · ω · [[0, 1], [−1, 0]], b_coeff = m_G a r² / (2b).
    pub b_coeff: f64,
    /// Cη = `c_eta_coeff` · ω · [1, 1]ᵀ, c_eta_coeff = m_G r / 2.
    pub c_eta_coeff: f64,
    /// G = m_G a r / (2b) · [1, −1]ᵀ.
    pub g: Vector2<f64>,
}

impl RobotParams {
    /// The dynamic matrices of docs/model.md §3.
    pub fn dynamics(&self) -> Dynamics {
        let RobotParams {
            m_g,
            i_g,
            a,
            m_w,
            i_w,
            i_d,
            b,
            r,
            ..
        } = *self;
        let rot = r * r / (4.0 * b * b) * (i_g + 2.0 * i_d);
        let m11 =
            m_g * (r * r / 4.0 + a * a * r * r / (4.0 * b * b)) + rot + 2.0 * m_w * r * r + i_w;
        let m12 = m_g * (r * r / 4.0 - a * a * r * r / (4.0 * b * b)) - rot;
        let qrot = r / (4.0 * b * b) * (i_g + 2.0 * i_d);
        let q1 = m_g * r / 4.0 * (1.0 + a * a / (b * b)) + qrot;
        let q2 = m_g * r / 4.0 * (1.0 - a * a / (b * b)) - qrot;
        let mass = Matrix2::new(m11, m12, m12, m11);
        Dynamics {
            mass,
            mass_inv: mass.try_inverse().unwrap_or_else(Matrix2::zeros),
            q: Matrix2::new(q1, q2, q2, q1),
            b_coeff: m_g * a * r * r / (2.0 * b),
            c_eta_coeff: m_g * r / 2.0,
            g: Vector2::new(1.0, -1.0) * (m_g * a * r / (2.0 * b)),
        }
    }

    /// Whether the parameters describe a physical robot (positive sizes and
    /// masses, an invertible M). The FMUs refuse to initialize otherwise.
    pub fn check(&self) -> Result<(), String> {
        let positive = [
            ("m_G", self.m_g),
            ("I_G", self.i_g),
            ("b", self.b),
            ("r", self.r),
            ("I_W", self.i_w),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v} must be positive"));
            }
        }
        let d = self.dynamics();
        let det = d.mass.determinant();
        if !det.is_finite() || det.abs() <= 1e-12 {
            return Err("the inertia matrix M is singular for these parameters".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// docs/model.md §3 prints the values for the Table parameters.
    #[test]
    fn matrices_match_model_md_values() {
        let d = RobotParams::default().dynamics();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(d.mass[(0, 0)], 0.5275), "m11 = {}", d.mass[(0, 0)]);
        assert!(close(d.mass[(0, 1)], -0.225), "m12 = {}", d.mass[(0, 1)]);
        assert!(close(d.mass[(1, 0)], -0.225));
        assert!(close(d.mass[(1, 1)], 0.5275));
        assert!(close(d.q[(0, 0)], 2.25), "Q1 = {}", d.q[(0, 0)]);
        assert!(close(d.q[(0, 1)], -1.5), "Q2 = {}", d.q[(0, 1)]);
        assert!(close(d.b_coeff, 0.075));
        assert!(close(d.c_eta_coeff, 0.75));
        assert!(close(d.g[0], 0.5) && close(d.g[1], -0.5));
        assert!((d.mass * d.mass_inv - Matrix2::identity()).norm() < 1e-12);
    }

    #[test]
    fn unphysical_parameters_are_refused() {
        let p = RobotParams {
            b: 0.0,
            ..Default::default()
        };
        assert!(p.check().unwrap_err().contains("b = 0"));
        assert!(RobotParams::default().check().is_ok());
    }
}
