//! A system of FMU instances ready to run: FMUs opened, parameters and
//! connections checked against their model descriptions, the exchange plan
//! derived, the instances created. [`System::run`] is the stepping loop.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use crate::error::{error, fail, Context, Result, RunError};
use model_description::{BaseType, Causality, Excluded, ModelDescription};

use crate::exchange::{call_error, Exchanger};
use crate::fmu::archive::FmuArchive;
use crate::fmu::slave::{CallError, Discarded, Interface, Slave, Verbosity, DISCARD};
use crate::group::{Advance, Group, Member, Settings};
use crate::plan::{self, Connection, Plan, PlanInstance, VarRef};
use crate::record::{Field, Recorder};
use crate::scenario::{Endpoint, Scenario, Value};
use crate::timeline::Timeline;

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
    pub scenario: Scenario,
    pub slaves: Vec<Slave>,
    pub plan: Plan,
    /// Slot indices recorded, in column order.
    pub recorded: Vec<usize>,
    pub timeline: Timeline,
    ex: Exchanger,
    /// The Model Exchange instances, integrated in groups.
    pub groups: Vec<Group>,
    /// The instance being called (index + 1; 0 = none), for a watchdog.
    pub busy: Arc<std::sync::atomic::AtomicUsize>,
    /// Set (by a signal handler) to stop after the step that is running.
    pub interrupt: Arc<AtomicBool>,
    /// What the run will do differently from what its settings may make
    /// one expect (settings that change nothing, a shorter last step), one
    /// line each, for the log.
    pub notes: Vec<String>,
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

fn find_var(md: &ModelDescription, excluded: &[Excluded], inst: &str, var: &str) -> Result<usize> {
    md.variables()
        .iter()
        .position(|v| v.name == var)
        .ok_or_else(|| match excluded.iter().find(|x| x.name == var) {
            Some(x) => error!(
                Scenario,
                "{inst}.{var}: the master cannot exchange this FMI 3.0 variable: {}", x.why
            ),
            None => error!(
                Scenario,
                "{inst}.{var}: {} ({}) has no variable {var:?}", inst, md.model_name
            ),
        })
}

fn compatible(a: BaseType, b: BaseType) -> bool {
    use BaseType::*;
    a == b || matches!((a, b), (Integer, Enumeration) | (Enumeration, Integer))
}

/// Check and resolve the connections (explicit ones, then the same-name rule).
fn connections(
    s: &Scenario,
    mds: &[&ModelDescription],
    excluded: &[&[Excluded]],
) -> Result<Vec<Connection>> {
    let idx = |name: &str| {
        s.instances
            .iter()
            .position(|i| i.name == name)
            .expect("checked")
    };
    let mut out: Vec<Connection> = Vec::new();
    let check = |out: &mut Vec<Connection>, from: VarRef, to: VarRef, text: &str| -> Result<()> {
        let (a, b) = (
            &mds[from.inst].variables()[from.var],
            &mds[to.inst].variables()[to.var],
        );
        if a.causality() != Causality::Output {
            fail!(
                Scenario,
                "connection {text}: {} has causality=\"{}\", not an output",
                a.name,
                a.causality()
            );
        }
        if b.causality() != Causality::Input {
            fail!(
                Scenario,
                "connection {text}: {} has causality=\"{}\", not an input",
                b.name,
                b.causality()
            );
        }
        let (ta, tb) = (
            a.base_type().expect("checked"),
            b.base_type().expect("checked"),
        );
        if !compatible(ta, tb) {
            fail!(
                Scenario,
                "connection {text}: type {ta} cannot feed type {tb}"
            );
        }
        if let (Some(ua), Some(ub)) = (a.unit(), b.unit()) {
            if ua != ub {
                fail!(
                    Scenario,
                    "connection {text}: unit {ua:?} does not match {ub:?}"
                );
            }
        }
        if let Some(prev) = out.iter().find(|c| c.to == to) {
            let p = &mds[prev.from.inst].variables()[prev.from.var].name;
            fail!(
                Scenario,
                "connection {text}: the input is already fed by {}.{p}",
                s.instances[prev.from.inst].name
            );
        }
        out.push(Connection { from, to });
        Ok(())
    };
    for (a, b) in &s.connections {
        let text = format!("{a} -> {b}");
        let from = VarRef {
            inst: idx(&a.instance),
            var: find_var(
                mds[idx(&a.instance)],
                excluded[idx(&a.instance)],
                &a.instance,
                &a.variable,
            )?,
        };
        let to = VarRef {
            inst: idx(&b.instance),
            var: find_var(
                mds[idx(&b.instance)],
                excluded[idx(&b.instance)],
                &b.instance,
                &b.variable,
            )?,
        };
        check(&mut out, from, to, &text)?;
    }
    if s.auto_connect {
        for (bi, b) in mds.iter().enumerate() {
            for (vi, v) in b.variables().iter().enumerate() {
                let to = VarRef { inst: bi, var: vi };
                if v.causality() != Causality::Input || out.iter().any(|c| c.to == to) {
                    continue;
                }
                let sources: Vec<VarRef> = mds
                    .iter()
                    .enumerate()
                    .filter(|(ai, _)| *ai != bi)
                    .filter_map(|(ai, a)| {
                        a.variables()
                            .iter()
                            .position(|x| x.name == v.name && x.causality() == Causality::Output)
                            .map(|var| VarRef { inst: ai, var })
                    })
                    .collect();
                match sources.as_slice() {
                    [] => {}
                    [from] => {
                        let text = format!(
                            "{}.{} -> {}.{} (auto_connect)",
                            s.instances[from.inst].name, v.name, s.instances[bi].name, v.name
                        );
                        check(&mut out, *from, to, &text)?;
                    }
                    many => {
                        let names: Vec<String> = many
                            .iter()
                            .map(|r| format!("{}.{}", s.instances[r.inst].name, v.name))
                            .collect();
                        fail!(
                            Scenario,
                            "auto_connect: input {}.{} could come from {}; connect it explicitly",
                            s.instances[bi].name,
                            v.name,
                            names.join(" or ")
                        );
                    }
                }
            }
        }
    }
    Ok(out)
}

/// A connection as `(from, to)` endpoints.
pub type NamedConnection = (Endpoint, Endpoint);

/// Open the scenario's FMUs and resolve its connections (explicit and
/// auto) to names, checked as for a run (for `export-ssp`).
pub fn resolved_connections(s: &Scenario) -> Result<(Vec<FmuArchive>, Vec<NamedConnection>)> {
    let archives = s
        .instances
        .iter()
        .zip(&s.fmu_paths)
        .map(|(i, p)| FmuArchive::open(p).with_context(|| format!("instance {}", i.name)))
        .collect::<Result<Vec<_>>>()?;
    let mds: Vec<&ModelDescription> = archives.iter().map(|a| &a.description).collect();
    let endpoint = |r: VarRef| Endpoint {
        instance: s.instances[r.inst].name.clone(),
        variable: mds[r.inst].variables()[r.var].name.clone(),
    };
    let excluded: Vec<&[Excluded]> = archives.iter().map(|a| &a.excluded[..]).collect();
    let named = connections(s, &mds, &excluded)?
        .into_iter()
        .map(|c| (endpoint(c.from), endpoint(c.to)))
        .collect();
    Ok((archives, named))
}

/// A value given for an input that a connection feeds would be
/// overwritten at the first exchange: refused, naming the connection,
/// rather than listed as applied and silently lost.
fn refuse_connected_parameters(
    s: &Scenario,
    mds: &[&ModelDescription],
    conns: &[Connection],
) -> Result<()> {
    for (i, spec) in s.instances.iter().enumerate() {
        for name in spec.parameters.keys() {
            let fed = conns
                .iter()
                .find(|c| c.to.inst == i && mds[i].variables()[c.to.var].name == *name);
            if let Some(c) = fed {
                let from = &s.instances[c.from.inst].name;
                let var = &mds[c.from.inst].variables()[c.from.var].name;
                fail!(
                    Scenario,
                    "parameter {}.{name}: this input is connected ({from}.{var} -> {}.{name}), \
                     so the value given for it would be overwritten at the first exchange; \
                     remove the value or the connection",
                    spec.name,
                    spec.name
                );
            }
        }
    }
    Ok(())
}

fn apply_parameter(
    slave: &mut Slave,
    excluded: &[Excluded],
    name: &str,
    value: &Value,
) -> Result<()> {
    let inst = slave.name.clone();
    let md = &slave.description;
    let v = md
        .variable(name)
        .ok_or_else(|| match excluded.iter().find(|x| x.name == name) {
            Some(x) => error!(
                Scenario,
                "parameter {inst}.{name}: the master cannot set this FMI 3.0 variable: {}", x.why
            ),
            None => error!(
                Scenario,
                "parameter {inst}.{name}: {} has no variable {name:?}", md.model_name
            ),
        })?
        .clone();
    if !matches!(v.causality(), Causality::Parameter | Causality::Input) {
        fail!(Scenario,
            "parameter {inst}.{name}: it has causality=\"{}\"; only parameters and inputs can be set",
            v.causality()
        );
    }
    let bad = || {
        error!(
            Scenario,
            "parameter {inst}.{name}: value {value} does not fit its type {}",
            v.base_type().unwrap()
        )
    };
    let vr = v.value_reference;
    let r = match (v.base_type().expect("checked"), value) {
        (BaseType::Real, Value::Float(x)) => slave.set_real(&[vr], &[*x], 0.0),
        (BaseType::Real, Value::Int(i)) => slave.set_real(&[vr], &[*i as f64], 0.0),
        (BaseType::Integer, Value::Int(i)) => {
            let i = i32::try_from(*i).map_err(|_| bad())?;
            slave.set_integer(&[vr], &[i], 0.0)
        }
        (BaseType::Enumeration, Value::Int(i)) => {
            let i = i32::try_from(*i).map_err(|_| bad())?;
            slave.set_enumeration(&[vr], &[i], 0.0)
        }
        (BaseType::Boolean, Value::Bool(b)) => slave.set_boolean(&[vr], &[i32::from(*b)], 0.0),
        (BaseType::String, Value::Text(t)) => slave.set_string(vr, t, 0.0),
        _ => return Err(bad()),
    };
    r.map_err(|e| {
        error!(
            Call,
            "parameter {inst}.{name} = {value}: {} returned {}; FMU log:\n  {}",
            e.call,
            e.status_name(),
            slave.log_tail().join("\n  ")
        )
    })
}

/// The Model Exchange instances in groups: those connected to each other
/// (either way) are integrated together. Each group gets the plan of its
/// internal connections (an algebraic loop through them is refused here)
/// and the integrator settings: the scenario's, else rtol from the members'
/// DefaultExperiment tolerance (the tightest), else 1e-6; atol = rtol.
fn groups(
    s: &Scenario,
    instances: &[PlanInstance],
    conns: &[Connection],
    interfaces: &[Interface],
    slaves: &mut [Slave],
) -> Result<Vec<Group>> {
    let me = |i: usize| interfaces[i] == Interface::ModelExchange;
    // Union-find over ME–ME connections.
    let mut root: Vec<usize> = (0..interfaces.len()).collect();
    fn find(root: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while root[r] != r {
            r = root[r];
        }
        root[i] = r;
        r
    }
    for c in conns.iter().filter(|c| me(c.from.inst) && me(c.to.inst)) {
        let (a, b) = (find(&mut root, c.from.inst), find(&mut root, c.to.inst));
        root[a.max(b)] = a.min(b);
    }
    let group_of: Vec<usize> = (0..interfaces.len()).map(|i| find(&mut root, i)).collect();
    let mut out = Vec::new();
    for r in (0..interfaces.len()).filter(|&i| me(i) && group_of[i] == i) {
        let inside: Vec<usize> = (0..interfaces.len())
            .filter(|&i| me(i) && group_of[i] == r)
            .collect();
        let names: Vec<&str> = inside.iter().map(|&i| instances[i].name).collect();
        let internal: Vec<Connection> = conns
            .iter()
            .filter(|c| inside.contains(&c.from.inst) && inside.contains(&c.to.inst))
            .copied()
            .collect();
        let mut gplan = plan::plan(instances, &internal).with_context(|| {
            format!(
                "the Model Exchange group {} (integrated together)",
                names.join(", ")
            )
        })?;
        gplan.drop_unused_reads(&[]);
        let members = inside
            .iter()
            .map(|&i| {
                let (nx, nz) = slaves[i].state_sizes(s.start_time)?;
                Ok(Member { inst: i, nx, nz })
            })
            .collect::<Result<Vec<_>>>()?;
        let tolerance = inside
            .iter()
            .filter_map(|&i| instances[i].md.default_experiment.as_ref()?.tolerance)
            .filter(|t| t.is_finite() && *t > 0.0)
            .reduce(f64::min);
        let rtol = s.solver.rtol.or(tolerance).unwrap_or(1e-6);
        let settings = Settings {
            method: s.solver.method,
            rtol,
            atol: s.solver.atol.unwrap_or(rtol),
            max_step: s.solver.max_step,
        };
        let mut g = Group::new(members, gplan, settings, s.start_time);
        g.fed_from_outside = conns
            .iter()
            .any(|c| inside.contains(&c.to.inst) && !inside.contains(&c.from.inst));
        out.push(g);
    }
    Ok(out)
}

impl System {
    /// Open, check, plan and instantiate (instances are set up and
    /// initialized; the first exchange happens in [`System::run`]).
    pub fn build(scenario: Scenario, verbosity: Verbosity) -> Result<System> {
        Self::build_with(
            scenario,
            verbosity,
            &crate::fmu::archive::ArchiveCache::default(),
        )
    }

    /// [`System::build`] with FMUs from a cache shared by several runs.
    pub fn build_with(
        scenario: Scenario,
        verbosity: Verbosity,
        cache: &crate::fmu::archive::ArchiveCache,
    ) -> Result<System> {
        let archives = scenario
            .instances
            .iter()
            .zip(&scenario.fmu_paths)
            .map(|(i, p)| {
                cache
                    .open(p)
                    .with_context(|| format!("instance {}", i.name))
            })
            .collect::<Result<Vec<_>>>()?;
        let interfaces = scenario
            .instances
            .iter()
            .zip(&archives)
            .map(|(i, a)| Interface::choose(&a.description, i.interface.as_deref(), &i.name))
            .collect::<Result<Vec<_>>>()?;
        let mds: Vec<&ModelDescription> = archives.iter().map(|a| &a.description).collect();
        let excluded: Vec<&[Excluded]> = archives.iter().map(|a| &a.excluded[..]).collect();
        let conns = connections(&scenario, &mds, &excluded)?;
        refuse_connected_parameters(&scenario, &mds, &conns)?;
        let plan_instances: Vec<PlanInstance> = scenario
            .instances
            .iter()
            .zip(&mds)
            .map(|(i, md)| PlanInstance {
                name: &i.name,
                md,
                no_feedthrough: i.direct_feedthrough == Some(false),
            })
            .collect();
        let mut plan = plan::plan(&plan_instances, &conns)?;
        let recorded = match &scenario.record {
            None => (0..plan.slots.len()).collect(),
            Some(list) => {
                let mut cols = Vec::new();
                for e in list {
                    let name = e.to_string();
                    let slot = match plan.slot(&name) {
                        Some(s) => s,
                        None => {
                            let inst = scenario
                                .instances
                                .iter()
                                .position(|i| i.name == e.instance)
                                .expect("checked when parsing");
                            let var = find_var(mds[inst], excluded[inst], &e.instance, &e.variable)
                                .context("record")?;
                            plan.add_probe(&plan_instances, VarRef { inst, var })
                        }
                    };
                    cols.push(slot);
                }
                cols
            }
        };
        plan.drop_unused_reads(&recorded);
        let timeline = Timeline::new(scenario.start_time, scenario.stop_time, scenario.step)
            .map_err(|e| error!(Scenario, "{}: {e}", scenario.name))?;
        let every = record_every(scenario.record_interval, timeline.step);
        let rows = (timeline.steps / every + 2) as f64;
        let bytes = rows * (recorded.len() + 1) as f64 * BYTES_PER_VALUE;
        if bytes > MAX_RESULTS_BYTES {
            fail!(
                Scenario,
                "{}: {} steps of {} s with {} recorded columns would write up to {:.0} GB of \
                 results (more than the {:.0} GB the master writes); record fewer rows with \
                 record_interval (--record-interval) or fewer columns with record, or use a \
                 larger step",
                scenario.name,
                timeline.steps,
                timeline.step,
                recorded.len(),
                bytes / 1e9,
                MAX_RESULTS_BYTES / 1e9
            );
        }
        if timeline.has_short_last_step() {
            for ((i, md), _) in scenario
                .instances
                .iter()
                .zip(&mds)
                .zip(&interfaces)
                .filter(|(_, f)| **f == Interface::CoSimulation)
            {
                let cs = md.co_simulation.as_ref().expect("checked");
                if !cs.can_handle_variable_communication_step_size {
                    fail!(
                        Scenario,
                        "the run ends with a shorter step ({} s is not a multiple of {} s), but \
                         instance {} cannot handle variable communication steps",
                        scenario.stop_time - scenario.start_time,
                        scenario.step,
                        i.name
                    );
                }
            }
        }
        let mut slaves = Vec::new();
        for ((spec, archive), &interface) in scenario
            .instances
            .iter()
            .zip(archives.iter().cloned())
            .zip(&interfaces)
        {
            let excluded = archive.excluded.clone();
            let mut slave = Slave::instantiate_as(archive, &spec.name, verbosity, interface)?;
            for (name, value) in &spec.parameters {
                apply_parameter(&mut slave, &excluded, name, value)?;
            }
            let fail = |s: &Slave, e: CallError| {
                error!(
                    Call,
                    "instance {}: {} returned {}; FMU log:\n  {}",
                    s.name,
                    e.call,
                    e.status_name(),
                    s.log_tail().join("\n  ")
                )
            };
            let t0 = scenario.start_time;
            slave
                .setup_experiment(t0, Some(scenario.stop_time))
                .map_err(|e| fail(&slave, e))?;
            slave
                .enter_initialization_mode(t0)
                .map_err(|e| fail(&slave, e))?;
            slave
                .exit_initialization_mode(t0)
                .map_err(|e| fail(&slave, e))?;
            slaves.push(slave);
        }
        let groups = groups(&scenario, &plan_instances, &conns, &interfaces, &mut slaves)?;
        let mut notes = Vec::new();
        let given = scenario.solver.given();
        if groups.is_empty() && !given.is_empty() {
            notes.push(format!(
                "{} change nothing: every instance runs as Co-Simulation, so the master \
                 integrates nothing (interface = \"me\" selects Model Exchange)",
                given.join(", ")
            ));
        }
        if timeline.has_short_last_step() {
            notes.push(format!(
                "the span {} s is not a multiple of the step {} s: the last step is shorter, \
                 {} s, ending at the stop time",
                scenario.stop_time - scenario.start_time,
                scenario.step,
                timeline.step_size(timeline.steps - 1)
            ));
        }
        let ex = Exchanger::new(&plan);
        Ok(System {
            scenario,
            slaves,
            plan,
            recorded,
            timeline,
            ex,
            groups,
            busy: Default::default(),
            interrupt: Default::default(),
            notes,
        })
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

    fn error(&self, inst: usize, e: CallError, problem: String) -> RunError {
        call_error(&self.slaves[inst], e, problem)
    }

    /// One exchange at time `t` following the plan (with `outputs_only`,
    /// only the reads: after an FMU has terminated, nothing is set).
    fn exchange(&mut self, t: f64, outputs_only: bool) -> Result<(), RunError> {
        self.ex
            .run(&self.plan, &mut self.slaves, t, outputs_only, &self.busy)
    }

    fn record(&self, rec: &mut Recorder, t: f64) -> std::io::Result<()> {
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
        let tl = self.timeline;
        let every = record_every(self.scenario.record_interval, tl.step);
        let io_error = |t: f64, e: std::io::Error| RunError {
            instance: "(master)".into(),
            call: "write results",
            time: t,
            problem: e.to_string(),
            log: vec![],
        };
        let mut rows = 0;
        if !self.groups.is_empty() {
            // The ME instances are in Event Mode after initialization: their
            // inputs from outside first, then the initial event iteration.
            let t0 = tl.time(0);
            self.exchange(t0, false)?;
            for g in 0..self.groups.len() {
                if let Advance::Terminated { member, time } =
                    self.groups[g].initialize(&mut self.slaves, &self.busy)?
                {
                    return self.terminated(rec, progress, g, member, time, 0, rows, f64::NAN);
                }
            }
        }
        for k in 0..tl.steps {
            let t = tl.time(k);
            let hk = tl.step_size(k);
            self.exchange(t, false)?;
            for g in self.groups.iter_mut().filter(|g| g.fed_from_outside) {
                g.inputs_changed();
            }
            let mut last_row = f64::NAN;
            if k % every == 0 {
                self.record(rec, t).map_err(|e| io_error(t, e))?;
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
            for i in 0..self.slaves.len() {
                if self.slaves[i].interface == Interface::ModelExchange {
                    continue;
                }
                self.busy.store(i + 1, Ordering::Relaxed);
                let Err(e) = self.slaves[i].do_step(t, hk) else {
                    continue;
                };
                if e.status != DISCARD {
                    return Err(self.error(i, e, format!("returned {}", e.status_name())));
                }
                match self.slaves[i].discarded() {
                    Discarded::Terminated {
                        last_successful_time: ts,
                    } => {
                        if ts != last_row {
                            self.exchange(ts, true)?;
                            self.record(rec, ts).map_err(|e| io_error(ts, e))?;
                            rows += 1;
                        }
                        rec.flush().map_err(|e| io_error(ts, e))?;
                        progress.store(k + 1, Ordering::Relaxed);
                        return Ok(Summary {
                            steps: k + 1,
                            rows,
                            end_time: ts,
                            ending: Ending::Terminated {
                                instance: self.slaves[i].name.clone(),
                                how: self.slaves[i].terminated_how(),
                            },
                        });
                    }
                    Discarded::NotTerminated {
                        last_successful_time,
                    } => {
                        let reached = last_successful_time.map_or(String::new(), |ts| {
                            format!("; its last successful time is {ts} s")
                        });
                        return Err(self.error(
                            i,
                            e,
                            format!(
                                "returned fmi2Discard for the step from t = {t} s to {} s without \
                                 terminating (fmi2Terminated is false){reached}; the master does \
                                 not repeat steps with a smaller size",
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
                self.exchange(t, false)?;
                self.record(rec, t).map_err(|e| io_error(t, e))?;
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
        self.exchange(t1, false)?;
        self.record(rec, t1).map_err(|e| io_error(t1, e))?;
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
        let io_error = |e: std::io::Error| RunError {
            instance: "(master)".into(),
            call: "write results",
            time,
            problem: e.to_string(),
            log: vec![],
        };
        if time != last_row {
            self.exchange(time, true)?;
            self.record(rec, time).map_err(io_error)?;
            rows += 1;
        }
        rec.flush().map_err(io_error)?;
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
