//! Desired trajectories of the tracked point (docs/model.md §5, paper eqs. 39, 40).

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// Desired position, velocity and acceleration of P at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Target {
    pub p: Vector2<f64>,
    pub dp: Vector2<f64>,
    pub ddp: Vector2<f64>,
}

impl Target {
    /// The ramp `self + rate · dt` of an external target whose inputs an
    /// importer gave rates for (docs/model.md §13).
    pub fn ramp(&self, rate: &Target, dt: f64) -> Target {
        Target {
            p: self.p + rate.p * dt,
            dp: self.dp + rate.dp * dt,
            ddp: self.ddp + rate.ddp * dt,
        }
    }

    /// Every field zero.
    pub fn is_zero(&self) -> bool {
        *self == Target::default()
    }
}

/// `trajectory` = 0: the line of Example 1, `x_D = x0 + vx t`, `y_D = y0 + vy t`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Line {
    pub x0: f64,
    pub y0: f64,
    pub vx: f64,
    pub vy: f64,
}

impl Default for Line {
    fn default() -> Self {
        Line {
            x0: 3.0,
            y0: -2.0,
            vx: 0.75,
            vy: 0.5,
        }
    }
}

/// `trajectory` = 1: the circle of Example 2,
/// `x_D = cx − R cos wt`, `y_D = cy + R sin wt`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    pub cx: f64,
    pub cy: f64,
    pub radius: f64,
    pub w: f64,
}

impl Default for Circle {
    fn default() -> Self {
        Circle {
            cx: 5.0,
            cy: 2.0,
            radius: 3.0,
            w: 0.25,
        }
    }
}

/// Which trajectory the controller follows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Trajectory {
    Line(Line),
    Circle(Circle),
    /// `trajectory` = 2: read from the `*_D_in` inputs.
    External,
}

impl Line {
    pub fn at(&self, t: f64) -> Target {
        Target {
            p: Vector2::new(self.x0 + self.vx * t, self.y0 + self.vy * t),
            dp: Vector2::new(self.vx, self.vy),
            ddp: Vector2::zeros(),
        }
    }
}

impl Circle {
    pub fn at(&self, t: f64) -> Target {
        let (s, c) = (self.w * t).sin_cos();
        let (r, w) = (self.radius, self.w);
        Target {
            p: Vector2::new(self.cx - r * c, self.cy + r * s),
            dp: Vector2::new(r * w * s, r * w * c),
            ddp: Vector2::new(r * w * w * c, -r * w * w * s),
        }
    }
}

impl Trajectory {
    /// The target at `t`; `external` is what the inputs say (used only in
    /// external mode, where it is held over a communication step).
    pub fn at(&self, t: f64, external: &Target) -> Target {
        match self {
            Trajectory::Line(l) => l.at(t),
            Trajectory::Circle(c) => c.at(t),
            Trajectory::External => *external,
        }
    }

    /// How the target moves with the inputs alone (a directional
    /// derivative, no time seed): the external target's seed, or nothing
    /// for a built-in trajectory, which depends on the time only.
    pub fn tangent(&self, external_seed: &Target) -> Target {
        match self {
            Trajectory::External => *external_seed,
            _ => Target::default(),
        }
    }

    /// d/dt of [`Trajectory::at`] (docs/model.md §13): the velocity, the
    /// acceleration and the jerk of the target; in external mode the rates
    /// an importer gave for the `*_D_in` inputs (zero where none).
    pub fn rate_at(&self, t: f64, external_rate: &Target) -> Target {
        match self {
            Trajectory::Line(l) => Target {
                p: Vector2::new(l.vx, l.vy),
                ..Default::default()
            },
            Trajectory::Circle(c) => {
                let d = c.at(t);
                let (s, co) = (c.w * t).sin_cos();
                let rw3 = c.radius * c.w * c.w * c.w;
                Target {
                    p: d.dp,
                    dp: d.ddp,
                    ddp: Vector2::new(-rw3 * s, -rw3 * co),
                }
            }
            Trajectory::External => *external_rate,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of p and dp agree with dp and ddp.
    #[test]
    fn derivatives_are_consistent() {
        let d = 1e-5;
        let check = |f: &dyn Fn(f64) -> Target, t: f64| {
            let (a, b, m) = (f(t - d), f(t + d), f(t));
            assert!(((b.p - a.p) / (2.0 * d) - m.dp).norm() < 1e-8);
            assert!(((b.dp - a.dp) / (2.0 * d) - m.ddp).norm() < 1e-8);
        };
        for t in [0.0, 1.3, 17.0] {
            check(&|t| Line::default().at(t), t);
            check(&|t| Circle::default().at(t), t);
        }
        // The rates: the same central differences of every field.
        for tr in [
            Trajectory::Line(Line::default()),
            Trajectory::Circle(Circle::default()),
        ] {
            for t in [0.0, 1.3, 17.0] {
                let (a, b, r) = (
                    tr.at(t - d, &Target::default()),
                    tr.at(t + d, &Target::default()),
                    tr.rate_at(t, &Target::default()),
                );
                assert!(((b.p - a.p) / (2.0 * d) - r.p).norm() < 1e-8);
                assert!(((b.dp - a.dp) / (2.0 * d) - r.dp).norm() < 1e-8);
                assert!(((b.ddp - a.ddp) / (2.0 * d) - r.ddp).norm() < 1e-8);
            }
        }
        let c = Circle::default().at(0.0);
        assert_eq!(
            c.p,
            Vector2::new(2.0, 2.0),
            "the paper's circle starts at (2, 2)"
        );
    }
}
