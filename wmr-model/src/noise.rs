//! Optional sensor noise on the plant's measured outputs (beyond the
//! paper; for robustness studies): zero-mean Gaussian, one sample per
//! communication step, from a seeded ChaCha8 stream so that runs repeat
//! exactly on every platform.

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::plant::Outputs;

/// Standard deviations and the stream.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorNoise {
    /// On x_M, y_M [m] and theta [rad].
    pub pos_std: f64,
    /// On dx_M, dy_M [m/s], dtheta, dphi_R, dphi_L [rad/s].
    pub rate_std: f64,
    rng: ChaCha8Rng,
    /// The current sample (unit variance), held over a step.
    sample: [f64; 8],
}

/// A uniform draw in (0, 1) from the top 53 bits (never exactly 0).
fn open_unit(rng: &mut ChaCha8Rng) -> f64 {
    ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

impl SensorNoise {
    pub fn new(pos_std: f64, rate_std: f64, seed: u64) -> SensorNoise {
        let mut n = SensorNoise {
            pos_std,
            rate_std,
            rng: ChaCha8Rng::seed_from_u64(seed),
            sample: [0.0; 8],
        };
        n.advance();
        n
    }

    fn active(&self) -> bool {
        self.pos_std != 0.0 || self.rate_std != 0.0
    }

    /// Draw the sample for the next communication step (Box–Muller).
    pub fn advance(&mut self) {
        if !self.active() {
            return;
        }
        for pair in self.sample.chunks_mut(2) {
            let (u1, u2) = (open_unit(&mut self.rng), open_unit(&mut self.rng));
            let r = (-2.0 * u1.ln()).sqrt();
            let a = std::f64::consts::TAU * u2;
            pair[0] = r * a.cos();
            pair[1] = r * a.sin();
        }
    }

    /// Add the noise to the measured outputs (x_P, y_P and the slips stay true).
    pub fn apply(&self, o: &mut Outputs) {
        if !self.active() {
            return;
        }
        let (p, r, s) = (self.pos_std, self.rate_std, &self.sample);
        o.x_m += p * s[0];
        o.y_m += p * s[1];
        o.theta += p * s[2];
        o.dx_m += r * s[3];
        o.dy_m += r * s[4];
        o.dtheta += r * s[5];
        o.dphi_r += r * s[6];
        o.dphi_l += r * s[7];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_noise_changes_nothing_and_draws_nothing() {
        let n = SensorNoise::new(0.0, 0.0, 3);
        let mut o = Outputs {
            x_m: 1.0,
            dphi_l: 2.0,
            ..Default::default()
        };
        n.apply(&mut o);
        assert_eq!((o.x_m, o.dphi_l), (1.0, 2.0));
    }

    #[test]
    fn samples_are_seeded_and_roughly_standard_normal() {
        let mut a = SensorNoise::new(1.0, 1.0, 9);
        let b = SensorNoise::new(1.0, 1.0, 9);
        assert_eq!(a, b);
        let (mut sum, mut sq, n) = (0.0, 0.0, 20000);
        for _ in 0..n {
            a.advance();
            for x in a.sample {
                sum += x;
                sq += x * x;
            }
        }
        let m = sum / (8 * n) as f64;
        let v = sq / (8 * n) as f64 - m * m;
        assert!(
            m.abs() < 0.02 && (v - 1.0).abs() < 0.03,
            "mean {m}, variance {v}"
        );
    }
}
