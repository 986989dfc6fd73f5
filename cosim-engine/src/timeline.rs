//! The communication points of a run, counted with checked arithmetic:
//! t_k = start + k·h for k = 0 … full, and one last, shorter step that ends
//! exactly at the stop time when h does not divide the span. A combination
//! whose steps cannot be counted exactly (more than 2^53) or whose times
//! cannot be told apart in f64 is refused before anything runs.

use thiserror::Error;

/// Step counts are indices multiplied by h in f64: beyond 2^53 the index
/// itself is no longer exact.
pub const MAX_STEPS: u64 = 1 << 53;

#[derive(Debug, Error, PartialEq)]
pub enum TimelineError {
    #[error("start time {0} and stop time {1} must be finite, with stop after start")]
    Span(f64, f64),
    #[error("the step {0} s must be a positive finite number")]
    Step(f64),
    #[error(
        "a step of {h} s from {t0} s to {t1} s needs {steps:.3e} steps, more than the {max} \
         (2^53) that can be counted exactly; use a larger step or a shorter run"
    )]
    TooManySteps {
        t0: f64,
        t1: f64,
        h: f64,
        steps: f64,
        max: u64,
    },
    #[error(
        "a step of {h} s cannot be represented at t = {at} s: consecutive times would be \
         equal in double precision (their spacing there is {spacing:e} s); use a larger step"
    )]
    BelowResolution { h: f64, at: f64, spacing: f64 },
}

/// The run's steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeline {
    pub start: f64,
    pub stop: f64,
    pub step: f64,
    /// Number of full steps of size `step`.
    pub full: u64,
    /// Number of steps in all (`full`, or `full + 1` with a short last one).
    pub steps: u64,
    /// Steps as differences of the grid's times ([`Timeline::step_size`]).
    pub grid_steps: bool,
}

/// Relative slack for "h divides the span" (a span of 40 s at 1 ms is
/// 39999.999999999993 steps in f64).
const DIVIDES: f64 = 1e-9;

impl Timeline {
    pub fn new(start: f64, stop: f64, step: f64) -> Result<Timeline, TimelineError> {
        if !(start.is_finite() && stop.is_finite() && stop > start) {
            return Err(TimelineError::Span(start, stop));
        }
        if !(step.is_finite() && step > 0.0) {
            return Err(TimelineError::Step(step));
        }
        let span = (stop - start) / step;
        if !span.is_finite() || span >= MAX_STEPS as f64 {
            return Err(TimelineError::TooManySteps {
                t0: start,
                t1: stop,
                h: step,
                steps: span,
                max: MAX_STEPS,
            });
        }
        // Successive times must differ where they are largest.
        let widest = start.abs().max(stop.abs());
        let spacing = widest.next_up() - widest;
        if step <= 2.0 * spacing {
            return Err(TimelineError::BelowResolution {
                h: step,
                at: widest,
                spacing,
            });
        }
        // span < 2^53, so the conversion is exact and cannot overflow.
        let full = (span + DIVIDES * span.max(1.0)).floor() as u64;
        let last = stop - (start + full as f64 * step);
        let steps = if last > DIVIDES * step {
            full + 1
        } else {
            full
        };
        Ok(Timeline {
            start,
            stop,
            step,
            full,
            steps,
            grid_steps: false,
        })
    }

    /// The time of communication point `k` (no summed drift).
    pub fn time(&self, k: u64) -> f64 {
        self.start + k as f64 * self.step
    }

    /// The size of step `k`: `step` (with `grid_steps`, the difference of
    /// the grid's times t_{k+1} − t_k, as FMPy computes it), or the
    /// remainder up to the stop time for the last, shorter one.
    pub fn step_size(&self, k: u64) -> f64 {
        if k >= self.full {
            self.stop - self.time(k)
        } else if self.grid_steps {
            self.end_of(k) - self.time(k)
        } else {
            self.step
        }
    }

    /// The time at which step `k` ends: the grid time of point `k + 1`
    /// (or the stop time after the last step), never `time(k) + step`,
    /// whose rounding can land past a grid point (2.8000000000000003 + 0.2
    /// is past 3.0) and so past a time event that belongs to the next step.
    pub fn end_of(&self, k: u64) -> f64 {
        if k + 1 >= self.steps {
            self.stop
        } else {
            self.time(k + 1)
        }
    }

    /// Whether the run ends with a shorter step.
    pub fn has_short_last_step(&self) -> bool {
        self.steps > self.full
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// FMPy's step sizes: t_{k+1} − t_k, which differs from the step in the
    /// last bits (0.3 − 0.2 is 0.09999999999999998); the last, shorter step
    /// is the same either way.
    #[test]
    fn grid_steps_are_the_differences_of_the_grid_times() {
        let t = Timeline {
            grid_steps: true,
            ..Timeline::new(0.0, 1.05, 0.1).unwrap()
        };
        assert_eq!(t.step_size(2), 0.30000000000000004 - 0.2);
        assert_ne!(t.step_size(2), 0.1);
        for k in 0..t.steps {
            assert_eq!(t.step_size(k), t.end_of(k) - t.time(k));
        }
        let plain = Timeline::new(0.0, 1.05, 0.1).unwrap();
        assert_eq!(plain.step_size(2), 0.1);
        assert_eq!(t.step_size(t.steps - 1), plain.step_size(t.steps - 1));
    }

    #[test]
    fn exact_and_short_last_steps() {
        let t = Timeline::new(0.0, 40.0, 1e-3).unwrap();
        assert_eq!((t.full, t.steps), (40_000, 40_000));
        assert_eq!(t.time(40_000), 40.0);
        let t = Timeline::new(0.0, 1.05, 0.1).unwrap();
        assert_eq!((t.full, t.steps), (10, 11));
        assert!((t.step_size(10) - 0.05).abs() < 1e-12);
        assert!(t.has_short_last_step());
    }

    /// The tolerance that decides whether the stop time is a grid point, at
    /// its boundary: a stop half of `DIVIDES` steps past the last point is
    /// that point (no sliver of a step), one twice `DIVIDES` past it gets a
    /// short last step of exactly the remainder.
    #[test]
    fn the_stop_is_a_grid_point_up_to_the_tolerance_and_no_further() {
        for h in [1e-3, 0.1, 0.25] {
            let n = 400u64;
            let on_grid = n as f64 * h;
            let inside = on_grid + 0.5 * DIVIDES * h;
            let t = Timeline::new(0.0, inside, h).unwrap();
            assert_eq!((t.full, t.steps), (n, n), "h = {h}");
            assert_eq!(t.end_of(n - 1), inside, "the last step ends at the stop");
            let outside = on_grid + 2.0 * DIVIDES * h;
            let t = Timeline::new(0.0, outside, h).unwrap();
            assert_eq!((t.full, t.steps), (n, n + 1), "h = {h}");
            let last = t.step_size(n);
            assert!(
                (last - 2.0 * DIVIDES * h).abs()
                    < 1e-3 * DIVIDES * h + 4.0 * f64::EPSILON * on_grid,
                "h = {h}: last step {last}"
            );
        }
    }

    /// Time events on communication points landed one row early: a step
    /// ended at `t + h` with `t` from the grid, which rounds past the next
    /// grid point for h = 0.2, 0.1, 0.05.
    #[test]
    fn steps_end_on_the_grid_times_of_the_next_point() {
        // 2.8000000000000003 + 0.2 = 3.0000000000000004, but 15 * 0.2 = 3.0.
        assert!(Timeline::new(0.0, 10.0, 0.2).unwrap().time(14) + 0.2 > 3.0);
        for h in [0.2, 0.1, 0.25, 0.05, 0.03] {
            let t = Timeline::new(0.0, 10.0, h).unwrap();
            for k in 0..t.steps {
                let end = t.end_of(k);
                assert_eq!(
                    end,
                    if k + 1 == t.steps {
                        10.0
                    } else {
                        t.time(k + 1)
                    }
                );
                // Every integer grid time is reached exactly, never passed.
                let n = (end + 1e-9).floor();
                if (end - n).abs() < 1e-9 {
                    assert_eq!(end, n, "h = {h}, k = {k}");
                }
            }
        }
    }

    /// Regression: `--stop 1e20` and `--step
    /// 1e-300 --stop 0.1` overflowed the step count to 0 steps, and the run
    /// "succeeded" with one row of the initial state labelled with the stop
    /// time.
    #[test]
    fn step_counts_that_cannot_be_represented_are_refused() {
        for (t0, t1, h) in [(0.0, 1e20, 1e-3), (0.0, 0.1, 1e-300), (0.0, 1e300, 1e-300)] {
            let e = Timeline::new(t0, t1, h).unwrap_err();
            assert!(
                matches!(e, TimelineError::TooManySteps { .. }),
                "{t0} {t1} {h}: {e}"
            );
            assert!(e.to_string().contains("2^53"), "{e}");
        }
        let e = Timeline::new(1e9, 1e9 + 1.0, 1e-7).unwrap_err();
        assert!(matches!(e, TimelineError::BelowResolution { .. }), "{e}");
        assert!(Timeline::new(0.0, f64::INFINITY, 1.0).is_err());
        assert!(Timeline::new(0.0, 1.0, f64::NAN).is_err());
        assert!(Timeline::new(1.0, 1.0, 0.1).is_err());
    }
}
