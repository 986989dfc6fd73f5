//! The scenario profiles of docs/model.md §4: wheel slip and torque disturbance.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

/// Slip velocities s = [γ̇_R, γ̇_L, η̇] and their rates [γ̈_R, γ̈_L, η̈].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Slip {
    pub velocity: Vector3<f64>,
    pub acceleration: Vector3<f64>,
}

/// `slip_profile`, `slip_onset`, `slip_scale` (docs/model.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SlipProfile {
    /// 0 = none, 1 = the paper's.
    pub kind: i32,
    /// Slip is on for t > onset [s].
    pub onset: f64,
    /// Multiplies velocities and accelerations (robustness studies).
    pub scale: f64,
}

impl Default for SlipProfile {
    fn default() -> Self {
        SlipProfile {
            kind: 1,
            onset: 2.0,
            scale: 1.0,
        }
    }
}

impl SlipProfile {
    /// Whether the profile is switched on at time `t` (strictly after the onset).
    pub fn is_on_at(&self, t: f64) -> bool {
        self.kind != 0 && t > self.onset
    }

    /// The onset, if it lies strictly inside (t0, t1): the integrator splits
    /// its substeps there so the jump is not smeared across a stage.
    pub fn onset_inside(&self, t0: f64, t1: f64) -> Option<f64> {
        (self.kind != 0 && t0 < self.onset && self.onset < t1).then_some(self.onset)
    }

    /// The profile's slip at `t`, given whether it is on. The caller decides
    /// `on` per integration interval (see `plant`), so that a stage evaluated
    /// exactly at the onset of an interval after it still sees the slip.
    pub fn slip(&self, t: f64, on: bool) -> Slip {
        if !on || self.kind == 0 {
            return Slip::default();
        }
        let k = self.scale;
        Slip {
            // γ̇_R = 2 sin t, γ̇_L = 1.5 cos 0.5t, η̇ = 0.5
            velocity: Vector3::new(2.0 * t.sin(), 1.5 * (0.5 * t).cos(), 0.5) * k,
            // γ̈_R = 2 cos t, γ̈_L = −0.75 sin 0.5t, η̈ = 0
            acceleration: Vector3::new(2.0 * t.cos(), -0.75 * (0.5 * t).sin(), 0.0) * k,
        }
    }
}

/// `disturbance_profile`, `disturbance_scale` (docs/model.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DisturbanceProfile {
    /// 0 = none, 1 = the paper's.
    pub kind: i32,
    /// Multiplies τ_d.
    pub scale: f64,
}

impl Default for DisturbanceProfile {
    fn default() -> Self {
        DisturbanceProfile {
            kind: 1,
            scale: 1.0,
        }
    }
}

impl DisturbanceProfile {
    /// τ_d(t) = [3 + sin 0.5t, 2.5 + cos 0.4t] N·m for all t ≥ 0.
    pub fn torque(&self, t: f64) -> Vector2<f64> {
        if self.kind == 0 {
            return Vector2::zeros();
        }
        Vector2::new(3.0 + (0.5 * t).sin(), 2.5 + (0.4 * t).cos()) * self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_multiply_the_profiles() {
        let base = SlipProfile::default();
        let twice = SlipProfile { scale: 2.0, ..base };
        let (a, b) = (base.slip(3.0, true), twice.slip(3.0, true));
        assert_eq!(b.velocity, a.velocity * 2.0);
        assert_eq!(b.acceleration, a.acceleration * 2.0);
        let off = SlipProfile { scale: 0.0, ..base };
        assert_eq!(off.slip(3.0, true), Slip::default());
        let d = DisturbanceProfile::default();
        let d3 = DisturbanceProfile { scale: 3.0, ..d };
        assert_eq!(d3.torque(1.0), d.torque(1.0) * 3.0);
        assert_eq!(
            DisturbanceProfile { kind: 0, ..d }.torque(1.0),
            Vector2::zeros()
        );
    }
}
