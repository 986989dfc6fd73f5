//! A system of FMU instances ready to run: FMUs opened, parameters and
//! connections checked against their model descriptions, the exchange plan
//! derived, the instances created ([`build`]: [`System::build`], with what
//! each instance is given besides its connections in [`values`], when each
//! steps in [`schedule`]); then stepped from start to stop ([`run`]:
//! [`System::run`]).

mod build;
mod run;
mod schedule;
mod step_control;
mod values;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use model_description::BaseType;

use crate::exchange::Exchanger;
use crate::extrapolation::Extrapolator;
use crate::fmu::slave::Slave;
use crate::me::group::Group;
use crate::plan::Plan;
use crate::record::Recorder;
use crate::scenario::Scenario;
use crate::signals::SignalInput;
use crate::timeline::Timeline;

pub use build::{resolved_connections, NamedConnection};
pub use step_control::StepStats;

/// How a run that did not fail ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    /// At the stop time.
    Completed,
    /// An FMU reported that it has finished at this time: a Co-Simulation
    /// one by fmi2Discard from fmi2DoStep with fmi2Terminated = true (at its
    /// last successful time), a Model Exchange one by terminateSimulation.
    Terminated {
        instance: String,
        /// How it said so.
        how: &'static str,
    },
    /// SIGINT/SIGTERM: stopped after the step that was running.
    Interrupted,
}

/// What a finished run did.
#[derive(Debug, Clone)]
pub struct Summary {
    pub steps: u64,
    pub rows: u64,
    pub end_time: f64,
    pub ending: Ending,
}

pub struct System {
    /// Multi-rate: per instance, base steps per step of its own.
    pub multiples: Vec<u64>,
    /// Jacobi: per instance, whether its FMU may be instantiated only once
    /// per process (it steps on the master's thread, not a worker's).
    serial: Vec<bool>,
    /// Jacobi: the parallel steps' results, per instance.
    stepped: Vec<Result<(), crate::fmu::slave::CallError>>,
    pub scenario: Scenario,
    pub slaves: Vec<Slave>,
    pub plan: Plan,
    /// Slot indices recorded, in column order.
    pub recorded: Vec<usize>,
    pub timeline: Timeline,
    ex: Exchanger,
    /// Input extrapolation's derivative exchange, when any connection ramps.
    extrapolator: Option<Extrapolator>,
    /// The Model Exchange instances, integrated in groups.
    pub groups: Vec<Group>,
    /// Inputs of Co-Simulation instances fed from signal tables, set at
    /// every communication point (those of Model Exchange instances are
    /// their group's).
    pub signals: Vec<SignalInput>,
    /// The instance being called (index + 1; 0 = none), for a watchdog.
    pub busy: Arc<std::sync::atomic::AtomicUsize>,
    /// Set (by a signal handler) to stop after the step that is running.
    pub interrupt: Arc<AtomicBool>,
    /// What the controlled steps did, after a run with `step_control`.
    pub step_stats: Option<StepStats>,
    /// Step control: the coupling outputs' slots, and their values and
    /// rates at a step's start (buffers sized when built).
    coupling: Vec<usize>,
    coupling_start: Vec<(f64, Option<f64>)>,
    /// What the run will do differently from what its settings may make
    /// one expect (settings that change nothing, a shorter last step), one
    /// line each, for the log.
    pub notes: Vec<String>,
}

impl System {
    /// The algebraic loops of the run and what solving them took, one line
    /// each (the exchange's, then each Model Exchange group's).
    pub fn loop_report(&self) -> Vec<String> {
        let mut out: Vec<String> = self
            .plan
            .loops
            .iter()
            .zip(self.ex.loop_stats())
            .map(|(b, st)| crate::loops::report(&self.plan.describe_loop(b), &st, "exchange"))
            .collect();
        for g in &self.groups {
            out.extend(g.loop_report());
        }
        out
    }
}

/// Every how many steps a row is recorded.
fn record_every(record_interval: Option<f64>, step: f64) -> u64 {
    record_interval.map_or(1, |r| ((r / step).round() as u64).max(1))
}

/// The most CSV a run may write without `record_interval` thinning it.
pub const MAX_RESULTS_BYTES: f64 = 16e9;

/// Bytes per recorded value in results.csv, at most (a shortest-round-trip
/// f64 and its comma).
const BYTES_PER_VALUE: f64 = 25.0;

impl System {
    /// A recorder for this system's results at `path`: its columns, and
    /// room kept for every row it will record (so that recording allocates
    /// nothing while the run steps).
    pub fn recorder(&self, path: &std::path::Path) -> crate::error::Result<Recorder> {
        let mut rec = Recorder::create(path, &self.columns())?;
        rec.reserve(self.rows_expected());
        Ok(rec)
    }

    /// A recorder that keeps this system's rows in memory only (no file),
    /// with room for every row.
    pub fn memory_recorder(&self) -> Recorder {
        let mut rec = Recorder::in_memory(&self.columns());
        rec.reserve(self.rows_expected());
        rec
    }

    /// The rows a run records at most (the start, every recorded step, the
    /// stop).
    fn rows_expected(&self) -> usize {
        let every = record_every(self.scenario.record_interval, self.timeline.step);
        usize::try_from(self.timeline.steps / every + 2).unwrap_or(usize::MAX)
    }

    /// Whether recorded column `k` holds text (a String variable).
    pub fn is_text_column(&self, k: usize) -> bool {
        self.plan.slots[self.recorded[k]].ty == BaseType::String
    }

    /// Column names (`instance.variable`) and units of the recorded values.
    pub fn columns(&self) -> Vec<(String, Option<String>)> {
        self.recorded
            .iter()
            .map(|&s| {
                (
                    self.plan.slots[s].name.clone(),
                    self.plan.slots[s].unit.clone(),
                )
            })
            .collect()
    }
}
