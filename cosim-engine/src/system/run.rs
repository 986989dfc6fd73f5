//! Running a built [`System`]: the stepping loop and the end of a run.

use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{fail, Result, RunError};
use model_description::BaseType;

use crate::exchange::{call_error, Pass};
use crate::extrapolation::RatePass;
use crate::fmu::slave::{CallError, Discarded, Interface, DISCARD};
use crate::me::group::Advance;
use crate::record::{Field, Recorder};

use super::schedule::own_step;
use super::{record_every, Ending, Summary, System};
use crate::scenario::Algorithm;

/// The error of writing the results at `t`.
pub(super) fn io_error(t: f64, e: std::io::Error) -> RunError {
    RunError {
        instance: "(master)".into(),
        call: "write results",
        time: t,
        problem: e.to_string(),
        log: vec![],
    }
}

impl System {
    pub(super) fn error(&self, inst: usize, e: CallError, problem: String) -> RunError {
        call_error(&self.slaves[inst], e, problem)
    }

    /// One exchange at time `t` following the plan (with `outputs_only`,
    /// only the reads: after an FMU has terminated, nothing is set). With
    /// `jacobi`: every output read, then the signal tables and every input
    /// set (Jacobi after the start).
    ///
    /// With input extrapolation, the derivatives follow the values: after
    /// all of them (Gauss–Seidel), or with each half (Jacobi). `row`: a row
    /// is recorded at `t`, so the outputs only recorded are read too (in
    /// their place in the plan); between rows they are not.
    pub(super) fn exchange(
        &mut self,
        t: f64,
        outputs_only: bool,
        jacobi: bool,
        row: bool,
    ) -> Result<(), RunError> {
        self.ex.rows = row;
        if jacobi && !outputs_only {
            self.ex
                .run(&self.plan, &mut self.slaves, t, Pass::Reads, &self.busy)?;
            self.rates(t, RatePass::Reads)?;
            self.set_signals(t)?;
            self.ex
                .run(&self.plan, &mut self.slaves, t, Pass::Writes, &self.busy)?;
            return self.rates(t, RatePass::Writes);
        }
        if outputs_only {
            return self.ex.run(
                &self.plan,
                &mut self.slaves,
                t,
                Pass::OutputsOnly,
                &self.busy,
            );
        }
        self.set_signals(t)?;
        self.ex
            .run(&self.plan, &mut self.slaves, t, Pass::All, &self.busy)?;
        self.rates(t, RatePass::All)
    }

    /// Input extrapolation's derivative exchange at `t`, if it has one.
    fn rates(&mut self, t: f64, pass: RatePass) -> Result<(), RunError> {
        match &mut self.extrapolator {
            Some(x) => x.run(&mut self.slaves, t, pass, &self.ex.held, &self.busy),
            None => Ok(()),
        }
    }

    /// The inputs fed from signal tables, at `t` (after a jump there).
    fn set_signals(&mut self, t: f64) -> Result<(), RunError> {
        // Before the plan's Sets (they feed unconnected inputs): the step
        // from t sees the values after a jump at t, and outputs read after
        // them reflect them.
        for s in &self.signals {
            let slave = &mut self.slaves[s.inst];
            s.set(slave, t, true).map_err(|e| {
                call_error(
                    slave,
                    e,
                    format!("refused input signal {} = its table's value", s.name),
                )
            })?;
        }
        Ok(())
    }

    /// Jacobi: every Co-Simulation instance due at base step `k` steps
    /// from `t`, on rayon's worker threads (those whose FMU says it can be
    /// instantiated only once per process on this thread, one after
    /// another); the results wait in `stepped` for the step loop, which
    /// handles them in instance order.
    fn step_in_parallel(&mut self, k: u64, t: f64, hk: f64) {
        use rayon::prelude::*;
        let tl = self.timeline;
        let (multiples, serial) = (&self.multiples, &self.serial);
        self.slaves
            .par_iter_mut()
            .zip(self.stepped.par_iter_mut())
            .enumerate()
            .filter(|(i, (s, _))| !serial[*i] && s.interface == Interface::CoSimulation)
            .for_each(|(i, (s, r))| {
                if let Some(h) = own_step(&tl, multiples[i], k, t, hk) {
                    *r = s.do_step(t, h);
                }
            });
        for i in 0..self.slaves.len() {
            if self.serial[i] && self.slaves[i].interface == Interface::CoSimulation {
                if let Some(h) = own_step(&tl, self.multiples[i], k, t, hk) {
                    self.stepped[i] = self.slaves[i].do_step(t, h);
                }
            }
        }
    }

    /// Instance `i`'s step result: `None` when it was taken; for an
    /// fmi2Discard, the error and what the FMU says it means; any other
    /// failure is the run's error.
    pub(super) fn discard_of(
        &mut self,
        i: usize,
        stepped: Result<(), CallError>,
    ) -> Result<Option<(CallError, Discarded)>, RunError> {
        let Err(e) = stepped else {
            return Ok(None);
        };
        if e.status != DISCARD {
            return Err(self.error(i, e, format!("returned {}", e.status_name())));
        }
        Ok(Some((e, self.slaves[i].discarded())))
    }

    /// Instance `i` returned fmi2Discard and says it has terminated at
    /// `ts`: a last row of the outputs there (unless the last row, at
    /// `last_row`, is at that time), and the run ends cleanly.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn ended_by(
        &mut self,
        rec: &mut Recorder,
        progress: &AtomicU64,
        i: usize,
        ts: f64,
        steps: u64,
        mut rows: u64,
        last_row: f64,
    ) -> Result<Summary, RunError> {
        if ts != last_row {
            self.exchange(ts, true, false, true)?;
            self.record(rec, ts)?;
            rows += 1;
        }
        rec.flush().map_err(|e| io_error(ts, e))?;
        progress.store(steps, Ordering::Relaxed);
        Ok(Summary {
            steps,
            rows,
            end_time: ts,
            ending: Ending::Terminated {
                instance: self.slaves[i].name.clone(),
                how: self.slaves[i].terminated_how(),
            },
        })
    }

    /// A row at `t`; the record-only outputs read first where the exchange
    /// at `t` skipped them. An FMU's error reading them is a run error.
    pub(super) fn record(&mut self, rec: &mut Recorder, t: f64) -> Result<(), RunError> {
        self.ex
            .record_reads_at(&self.plan, &mut self.slaves, t, &self.busy)?;
        self.write_row(rec, t).map_err(|e| io_error(t, e))
    }

    fn write_row(&self, rec: &mut Recorder, t: f64) -> std::io::Result<()> {
        rec.row(
            t,
            self.recorded.iter().map(|&s| {
                if self.plan.slots[s].ty == BaseType::String {
                    let b = &self.ex.texts[s];
                    Field::Text(b.strip_suffix(&[0]).unwrap_or(b))
                } else {
                    Field::Num(self.ex.values[s])
                }
            }),
        )
    }

    /// The stepping loop: exchange, record, step every instance, from
    /// start to stop (see [`Timeline`]). `progress` counts steps. No heap
    /// allocation happens here on the success path.
    ///
    /// A step that returns fmi2Discard from an FMU that reports
    /// fmi2Terminated ends the run cleanly at that FMU's last successful
    /// time, with a last row of the outputs there; any other Discard is an
    /// error. [`System::interrupt`] ends the run after the running step,
    /// with a last row at the time reached; so does a closed stdout or
    /// stderr ([`crate::console::output_closed`]).
    pub fn run(&mut self, rec: &mut Recorder, progress: &AtomicU64) -> Result<Summary, RunError> {
        if let Some(sc) = self.scenario.step_control {
            return self.run_controlled(rec, progress, sc);
        }
        let tl = self.timeline;
        let every = record_every(self.scenario.record_interval, tl.step);
        let mut rows = 0;
        if !self.groups.is_empty() {
            // The ME instances are in Event Mode after initialization: their
            // inputs from outside first, then the initial event iteration.
            let t0 = tl.time(0);
            self.exchange(t0, false, false, false)?;
            for g in 0..self.groups.len() {
                if let Advance::Terminated { member, time } =
                    self.groups[g].initialize(&mut self.slaves, &self.busy)?
                {
                    return self.terminated(rec, progress, g, member, time, 0, rows, f64::NAN);
                }
            }
        }
        let multirate = self.multiples.iter().any(|&m| m > 1);
        let jacobi = self.scenario.algorithm == Algorithm::Jacobi;
        for k in 0..tl.steps {
            let t = tl.time(k);
            let hk = tl.step_size(k);
            if multirate {
                // Between steps of its own an instance's inputs hold.
                self.ex.held.clear();
                self.ex
                    .held
                    .extend(self.multiples.iter().map(|&m| k % m != 0));
            }
            self.exchange(t, false, jacobi && k > 0, k % every == 0)?;
            for g in self.groups.iter_mut().filter(|g| g.fed_from_outside()) {
                g.inputs_changed();
            }
            let mut last_row = f64::NAN;
            if k % every == 0 {
                self.record(rec, t)?;
                rows += 1;
                last_row = t;
            }
            for g in 0..self.groups.len() {
                if let Advance::Terminated { member, time } =
                    self.groups[g].advance(&mut self.slaves, tl.end_of(k), &self.busy)?
                {
                    return self.terminated(rec, progress, g, member, time, k + 1, rows, last_row);
                }
            }
            if jacobi {
                self.step_in_parallel(k, t, hk);
            }
            for i in 0..self.slaves.len() {
                if self.slaves[i].interface == Interface::ModelExchange {
                    continue;
                }
                let Some(hk) = own_step(&tl, self.multiples[i], k, t, hk) else {
                    continue;
                };
                self.busy.store(i + 1, Ordering::Relaxed);
                let stepped = if jacobi {
                    std::mem::replace(&mut self.stepped[i], Ok(()))
                } else {
                    self.slaves[i].do_step(t, hk)
                };
                let Some((e, discarded)) = self.discard_of(i, stepped)? else {
                    continue;
                };
                match discarded {
                    Discarded::Terminated {
                        last_successful_time: ts,
                    } => {
                        return self.ended_by(rec, progress, i, ts, k + 1, rows, last_row);
                    }
                    Discarded::NotTerminated {
                        last_successful_time,
                    } => {
                        let reached = last_successful_time.map_or(String::new(), |ts| {
                            format!("; its last successful time is {ts} s")
                        });
                        let (status, flag) = self.slaves[i].discarded_how();
                        return Err(self.error(
                            i,
                            e,
                            format!(
                                "returned {status} for the step from t = {t} s to {} s without \
                                 terminating ({flag} is false){reached}; with fixed steps the \
                                 master does not repeat a step smaller (step_control does, \
                                 for FMUs that can roll back)",
                                t + hk
                            ),
                        ));
                    }
                }
            }
            progress.store(k + 1, Ordering::Relaxed);
            let stop = self.interrupt.load(Ordering::Relaxed) || crate::console::output_closed();
            if stop && k + 1 < tl.steps {
                let t = tl.time(k + 1);
                self.exchange(t, false, jacobi, true)?;
                self.record(rec, t)?;
                rec.flush().map_err(|e| io_error(t, e))?;
                return Ok(Summary {
                    steps: k + 1,
                    rows: rows + 1,
                    end_time: t,
                    ending: Ending::Interrupted,
                });
            }
        }
        let t1 = tl.stop;
        // Every instance has reached the stop time.
        self.ex.held.clear();
        self.exchange(t1, false, jacobi && tl.steps > 0, true)?;
        self.record(rec, t1)?;
        rec.flush().map_err(|e| io_error(t1, e))?;
        Ok(Summary {
            steps: tl.steps,
            rows: rows + 1,
            end_time: t1,
            ending: Ending::Completed,
        })
    }

    /// A Model Exchange member asked to terminate at `time`: a last row
    /// there, and the run ends cleanly.
    #[allow(clippy::too_many_arguments)]
    fn terminated(
        &mut self,
        rec: &mut Recorder,
        progress: &AtomicU64,
        group: usize,
        member: usize,
        time: f64,
        steps: u64,
        mut rows: u64,
        last_row: f64,
    ) -> Result<Summary, RunError> {
        if time != last_row {
            self.exchange(time, true, false, true)?;
            self.record(rec, time)?;
            rows += 1;
        }
        rec.flush().map_err(|e| io_error(time, e))?;
        progress.store(steps, Ordering::Relaxed);
        let inst = self.groups[group].members()[member].inst;
        Ok(Summary {
            steps,
            rows,
            end_time: time,
            ending: Ending::Terminated {
                instance: self.slaves[inst].name.clone(),
                how: "it set terminateSimulation",
            },
        })
    }

    /// Terminate and free every instance, in reverse order of creation.
    pub fn finish(mut self) -> Result<()> {
        let mut problems = Vec::new();
        while let Some(s) = self.slaves.pop() {
            let name = s.name.clone();
            if let Err(e) = s.finish() {
                problems.push(format!("{name}: {} returned {}", e.call, e.status_name()));
            }
        }
        if problems.is_empty() {
            Ok(())
        } else {
            fail!(Call, "terminating: {}", problems.join("; "))
        }
    }
}
