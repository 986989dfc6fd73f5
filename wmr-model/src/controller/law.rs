//! The torque laws: law 0, the NN adaptive law (docs/model.md §7, paper eq. 23);
//! law 1, the feedback-linearization baseline (docs/model.md §8, ref. [8]); the
//! optional clip (docs/model.md §9).

use nalgebra::{Matrix2, Vector2};

use super::errors::ErrorCoordinates;

/// τ = M̂ h⁻¹ (−K φ − f̂).
pub fn nn_torque(
    m_hat: &Matrix2<f64>,
    ec: &ErrorCoordinates,
    k: &Vector2<f64>,
    f_hat: &Vector2<f64>,
) -> Vector2<f64> {
    m_hat * (ec.h_inv * (-k.component_mul(&ec.phi) - f_hat))
}

/// τ = M̂ (h⁻¹ (−K φ) − κ) + B̂ v, B̂ = `b_hat_coeff` · μ · [[0, 1], [−1, 0]]
/// (the nominal model: no slip, no disturbance, μ in place of ω).
pub fn fl_torque(
    m_hat: &Matrix2<f64>,
    b_hat_coeff: f64,
    ec: &ErrorCoordinates,
    k: &Vector2<f64>,
    wheels: &Vector2<f64>,
) -> Vector2<f64> {
    let b_v = Vector2::new(wheels[1], -wheels[0]) * (b_hat_coeff * ec.mu);
    m_hat * (ec.h_inv * (-k.component_mul(&ec.phi)) - ec.kappa) + b_v
}

/// Clip each torque to [−tau_max, tau_max]; `tau_max` = 0 means no limit.
pub fn clip(tau: Vector2<f64>, tau_max: f64) -> Vector2<f64> {
    if tau_max > 0.0 {
        tau.map(|t| t.clamp(-tau_max, tau_max))
    } else {
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_limits_each_torque_and_zero_means_off() {
        let t = Vector2::new(5.0, -7.0);
        assert_eq!(clip(t, 0.0), t);
        assert_eq!(clip(t, 6.0), Vector2::new(5.0, -6.0));
    }
}
