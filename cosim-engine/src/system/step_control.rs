//! Error-controlled communication steps (scenario `step_control`,
//! [`StepControl`]): before each step every Co-Simulation instance's state
//! is saved (fmi2GetFMUstate / fmi3GetFMUState); after it, and the
//! exchange at its end, every coupling output (a Real output that feeds an
//! input) is compared with what its input assumed over the step — its value
//! at the step's start, held, or its ramp with input extrapolation. Where
//! the scaled difference |y − ŷ| / (1 + |y|) exceeds the tolerance, every
//! instance goes back to its saved state and the step is retried smaller;
//! an fmi2Discard (not a termination) is retried at a quarter of the step.
//! The next step follows from the estimate, which is of first order in
//! the step for a held input and of second order for a ramped one. Steps
//! land on the recording points: the rows are where they are with fixed
//! steps, not interpolated.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::RunError;
use crate::fmu::slave::Discarded;
use crate::plan::ActionKind;
use crate::record::Recorder;
use crate::scenario::StepControl;
use model_description::BaseType;

use super::run::io_error;
use super::{Ending, Summary, System};

/// What the controlled steps did, for the run log.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepStats {
    pub accepted: u64,
    /// Rejected for their error.
    pub rejected: u64,
    /// Retried after an fmi2Discard.
    pub discarded: u64,
    /// Accepted at `min_step` with the error still above the tolerance.
    pub forced: u64,
    pub smallest: f64,
    pub largest: f64,
}

impl StepStats {
    /// One line for the run log.
    pub fn line(&self) -> String {
        format!(
            "step control: {} steps accepted ({:.4e} s to {:.4e} s), {} rejected, {} retried \
             after fmi2Discard, {} accepted at min_step above the tolerance",
            self.accepted, self.smallest, self.largest, self.rejected, self.discarded, self.forced
        )
    }
}

/// The factor of the next step from the error ratio r = max over the
/// coupling outputs of (e / tol)^(1/p) (p the estimate's order): 0.9 / r,
/// between a fifth and twice the step.
pub fn step_factor(ratio: f64) -> f64 {
    if ratio > 0.0 {
        (0.9 / ratio).clamp(0.2, 2.0)
    } else {
        2.0
    }
}

/// The step tried from `t` when `h` is asked for (see [`propose`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Proposed {
    pub h: f64,
    /// The step ends on the next row.
    pub lands: bool,
    /// No smaller step can be tried.
    pub at_min: bool,
}

/// The step to try from `t` when `h` is asked for, the next row is at
/// `next_row` and `rejected` is the step last rejected from `t` (infinite
/// at the first try). A step that would end within a smallest step of the
/// row ends on it (no sliver of a step is left before it), unless that is
/// no shorter than the rejected step: a retry shrunk by less than the
/// smallest step would be lengthened back to the step just rejected, and
/// be retried for ever. It then ends a smallest step short of the row; a
/// row less than two smallest steps away leaves no shorter step, and the
/// landing one is the smallest.
pub(super) fn propose(t: f64, h: f64, next_row: f64, min_step: f64, rejected: f64) -> Proposed {
    let left = next_row - t;
    let smallest = |h: f64| h <= min_step * (1.0 + 1e-9);
    let (h, lands, at_min) = if h <= left - min_step {
        (h, false, smallest(h))
    } else if left < rejected {
        (left, true, smallest(h))
    } else if left < 2.0 * min_step {
        (left, true, true)
    } else {
        (left - min_step, false, smallest(left - min_step))
    };
    Proposed { h, lands, at_min }
}

/// The coupling outputs: each slot that feeds a Real input, once.
pub(super) fn coupling_slots(plan: &crate::plan::Plan) -> Vec<usize> {
    let mut slots: Vec<usize> = plan
        .actions
        .iter()
        .filter(|a| a.kind == ActionKind::Set && a.ty == BaseType::Real)
        .flat_map(|a| a.slots.iter().copied())
        .collect();
    slots.sort_unstable();
    slots.dedup();
    slots
}

impl System {
    /// The error ratio of a step of `h` (see [`step_factor`]):
    /// `coupling_start` holds each coupling output's value and rate (if it
    /// ramps) at the step's start, the exchange the values at its end.
    fn coupling_error(&self, h: f64, tol: f64) -> f64 {
        self.coupling
            .iter()
            .zip(&self.coupling_start)
            .map(|(&s, &(y0, rate))| {
                let y = self.ex.values[s];
                let predicted = y0 + rate.unwrap_or(0.0) * h;
                let e = (y - predicted).abs() / (1.0 + y.abs()) / tol;
                if rate.is_some() {
                    e.sqrt()
                } else {
                    e
                }
            })
            .fold(0.0, f64::max)
    }

    /// The stepping loop with error-controlled steps (see the module).
    pub(super) fn run_controlled(
        &mut self,
        rec: &mut Recorder,
        progress: &AtomicU64,
        sc: StepControl,
    ) -> Result<Summary, RunError> {
        let (t0, stop) = (self.timeline.start, self.timeline.stop);
        let every = self.scenario.record_interval.unwrap_or(self.scenario.step);
        // The coupling buffers were sized when the system was built: the
        // loop allocates nothing.
        let mut stats = StepStats {
            smallest: f64::INFINITY,
            ..Default::default()
        };
        let (mut t, mut h) = (t0, self.scenario.step.min(sc.max_step));
        let (mut rows, mut row_k, mut last_row) = (0u64, 1u64, t0);
        self.exchange(t, false, false, true)?;
        self.record(rec, t)?;
        rows += 1;
        while t < stop {
            let next_row = (t0 + row_k as f64 * every).min(stop);
            for (v, &s) in self.coupling_start.iter_mut().zip(&self.coupling) {
                *v = (
                    self.ex.values[s],
                    self.extrapolator.as_ref().and_then(|x| x.rate(s)),
                );
            }
            for i in 0..self.slaves.len() {
                self.busy.store(i + 1, Ordering::Relaxed);
                self.slaves[i]
                    .save_state(t)
                    .map_err(|e| self.error(i, e, "could not save its state".into()))?;
            }
            let mut h_try = h;
            // No growth right after a rejection (the retried size was found
            // by shrinking; Hairer & Wanner's facmax = 1).
            let mut rejected = f64::INFINITY;
            let lands = loop {
                let Proposed {
                    h: h_step,
                    lands,
                    at_min,
                } = propose(t, h_try, next_row, sc.min_step, rejected);
                let mut discarded = None;
                for i in 0..self.slaves.len() {
                    self.busy.store(i + 1, Ordering::Relaxed);
                    let stepped = self.slaves[i].do_step(t, h_step);
                    let Some((_, how)) = self.discard_of(i, stepped)? else {
                        continue;
                    };
                    match how {
                        Discarded::Terminated {
                            last_successful_time: ts,
                        } => {
                            self.step_stats = Some(stats);
                            return self.ended_by(
                                rec,
                                progress,
                                i,
                                ts,
                                stats.accepted,
                                rows,
                                last_row,
                            );
                        }
                        Discarded::NotTerminated { .. } => {
                            discarded = Some(i);
                            break;
                        }
                    }
                }
                let t_new = if lands { next_row } else { t + h_step };
                let ratio = if let Some(i) = discarded {
                    if at_min {
                        let (status, flag) = self.slaves[i].discarded_how();
                        return Err(RunError {
                            instance: self.slaves[i].name.clone(),
                            call: "step control",
                            time: t,
                            problem: format!(
                                "a step of {h_step} s from t = {t} s returned {status} \
                                 without terminating ({flag} is false), and step_control's \
                                 min_step is {} s: the step cannot be retried smaller",
                                sc.min_step
                            ),
                            log: self.slaves[i].log_tail(),
                        });
                    }
                    f64::INFINITY
                } else {
                    self.exchange(t_new, false, false, lands)?;
                    self.coupling_error(h_step, sc.tol)
                };
                if discarded.is_none() && (ratio <= 1.0 || at_min) {
                    stats.accepted += 1;
                    stats.forced += u64::from(ratio > 1.0);
                    stats.smallest = stats.smallest.min(h_step);
                    stats.largest = stats.largest.max(h_step);
                    let grow = if rejected.is_finite() {
                        step_factor(ratio).min(1.0)
                    } else {
                        step_factor(ratio)
                    };
                    h = (h_step * grow).clamp(sc.min_step, sc.max_step);
                    t = t_new;
                    break lands;
                }
                if discarded.is_some() {
                    stats.discarded += 1;
                } else {
                    stats.rejected += 1;
                }
                for i in 0..self.slaves.len() {
                    self.busy.store(i + 1, Ordering::Relaxed);
                    self.slaves[i].restore_state(t).map_err(|e| {
                        self.error(i, e, "could not go back to its saved state".into())
                    })?;
                }
                rejected = h_step;
                let shrink = if discarded.is_some() {
                    0.25
                } else {
                    step_factor(ratio)
                };
                h_try = (h_step * shrink).max(sc.min_step);
            };
            if lands {
                self.record(rec, t)?;
                rows += 1;
                row_k += 1;
                last_row = t;
            }
            // In first steps' worth of time reached: the progress bar's
            // total, and the watchdog's time, are the fixed steps'.
            progress.store(((t - t0) / self.scenario.step) as u64, Ordering::Relaxed);
            let halt = self.interrupt.load(Ordering::Relaxed) || crate::console::output_closed();
            if halt && t < stop {
                if !lands {
                    self.record(rec, t)?;
                    rows += 1;
                }
                rec.flush().map_err(|e| io_error(t, e))?;
                self.step_stats = Some(stats);
                return Ok(Summary {
                    steps: stats.accepted,
                    rows,
                    end_time: t,
                    ending: Ending::Interrupted,
                });
            }
        }
        rec.flush().map_err(|e| io_error(t, e))?;
        self.step_stats = Some(stats);
        Ok(Summary {
            steps: stats.accepted,
            rows,
            end_time: t,
            ending: Ending::Completed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::{propose, step_factor, Proposed};

    #[test]
    fn a_rejected_step_is_retried_shorter_even_where_it_lands_on_a_row() {
        let inf = f64::INFINITY;
        let p = |h, rejected| propose(0.0, h, 1e-5, 1e-6, rejected);
        // Far from the row: the step asked for.
        assert_eq!(
            p(4e-6, inf),
            Proposed {
                h: 4e-6,
                lands: false,
                at_min: false
            }
        );
        // Within a smallest step of it: lengthened to land.
        let first = p(9.5e-6, inf);
        assert!(first.lands && !first.at_min && first.h == 1e-5, "{first:?}");
        // That rejected, a retry shrunk by less than min_step would land on
        // the row again, the step just rejected (it was retried for ever):
        // it ends a smallest step short of the row instead.
        let retry = p(9.3e-6, 1e-5);
        assert!(!retry.lands && !retry.at_min, "{retry:?}");
        assert!((retry.h - 9e-6).abs() < 1e-18, "{retry:?}");
        // A row between one and two smallest steps away: the landing step
        // is the smallest once rejected, and accepted as such.
        let q = |h, rejected| propose(0.0, h, 1.5e-6, 1e-6, rejected);
        let first = q(1.2e-6, inf);
        assert!(
            first.lands && !first.at_min && first.h == 1.5e-6,
            "{first:?}"
        );
        let retry = q(1e-6, 1.5e-6);
        assert!(
            retry.lands && retry.at_min && retry.h == 1.5e-6,
            "{retry:?}"
        );
        // The smallest step asked for is the smallest, landed or not.
        assert!(q(1e-6, inf).at_min && p(1e-6, inf).at_min);
    }

    #[test]
    fn the_next_step_grows_and_shrinks_within_bounds() {
        assert_eq!(step_factor(0.0), 2.0);
        assert_eq!(step_factor(0.9), 1.0);
        assert_eq!(step_factor(0.1), 2.0);
        assert_eq!(step_factor(100.0), 0.2);
        assert_eq!(step_factor(f64::INFINITY), 0.2);
        assert!((step_factor(1.8) - 0.5).abs() < 1e-15);
    }
}
