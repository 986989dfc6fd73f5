//! The `run` machinery of the CLI: a scenario run into its output folder
//! (results, events, plots, report, view) with a progress bar, Ctrl-C and
//! SIGTERM handling and a watchdog; whole sweeps; the metrics of any run.
//! `main.rs` parses the command line and dispatches here.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};

use cosim_engine::system::{Ending, System};
use cosim_engine::Verbosity;
use cosim_engine::{Overrides, Scenario};
use cosim_engine::{Recorder, Results};
use harness::metrics::Metrics;
use harness::report::{self, RunRecord};
use harness::{builtin, plot};

use crate::Failure;

/// Run a whole sweep with a progress bar; write the table, heat maps and findings.
/// The findings, the summary lines and the number of failed runs.
pub(crate) fn sweep_all(
    sw: &harness::sweep::Sweep,
    out: &Path,
    jobs: usize,
    quiet: bool,
) -> Result<(String, String, usize)> {
    let n = sw.runs().len() as u64;
    let done = Arc::new(AtomicU64::new(0));
    let progress = Progress::start(done.clone(), n, format!("sweep {}", sw.name), quiet);
    let started = Instant::now();
    let rows = sw.run_all(jobs, &done);
    progress.stop();
    let rows = rows?;
    let _out = harness::outdir::prepare(out)?;
    std::fs::write(out.join("sweep.csv"), sw.table(&rows)).context("writing sweep.csv")?;
    let findings = sw.findings(&rows, out)?;
    std::fs::write(
        out.join("findings.md"),
        format!("{findings}{}", sw.provenance()?),
    )
    .context("writing findings.md")?;
    let failed = rows.iter().filter(|r| r.outcome.is_err()).count();
    if !quiet {
        cosim_engine::say!(
            "sweep {}: {} runs ({failed} failed) in {:.1} s; {}",
            sw.name,
            rows.len(),
            started.elapsed().as_secs_f64(),
            out.join("sweep.csv").display()
        );
        cosim_engine::say_out!("{findings}");
    }
    Ok((findings, sw.summary(&rows), failed))
}

pub(crate) fn builtin_scenario(name: &str, ov: &Overrides) -> Result<Scenario> {
    let text = builtin::get(name).ok_or_else(|| {
        let names: Vec<&str> = builtin::BUILTINS.iter().map(|(n, _)| *n).collect();
        anyhow!(
            "no built-in scenario {name:?}; there are {}",
            names.join(", ")
        )
    })?;
    Ok(Scenario::parse(
        text,
        &format!("built-in {name}"),
        None,
        ov,
    )?)
}

/// Shows a progress bar once a run has taken more than a second. The step
/// loop only stores a counter; drawing happens on this thread.
struct Progress {
    done: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Progress {
    fn start(counter: Arc<AtomicU64>, total: u64, label: String, quiet: bool) -> Progress {
        let done = Arc::new(AtomicBool::new(false));
        let flag = done.clone();
        let thread = (!quiet).then(|| {
            std::thread::spawn(move || {
                let start = Instant::now();
                while start.elapsed() < Duration::from_secs(1) {
                    if flag.load(Ordering::Relaxed) {
                        return;
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
                let bar = indicatif::ProgressBar::new(total);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{msg} [{elapsed_precise}] [{bar:40}] {pos}/{len} ({percent} %, ETA {eta})",
                    )
                    .expect("valid template")
                    .progress_chars("=> "),
                );
                bar.set_message(label);
                while !flag.load(Ordering::Relaxed) {
                    bar.set_position(counter.load(Ordering::Relaxed));
                    std::thread::sleep(Duration::from_millis(100));
                }
                bar.finish_and_clear();
            })
        });
        Progress { done, thread }
    }

    fn stop(mut self) {
        self.done.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Build, run, record, plot; returns the run's record for reports.
pub(crate) fn run(
    scenario: Scenario,
    out: &Path,
    verbosity: Verbosity,
    quiet: bool,
    plots: bool,
) -> Result<RunRecord, Failure> {
    let opts = RunOptions {
        plots,
        ..Default::default()
    };
    run_with(scenario, out, verbosity, quiet, opts)
}

/// What a run writes besides the CSV.
#[derive(Default)]
pub(crate) struct RunOptions {
    pub(crate) plots: bool,
    pub(crate) timeout: Option<f64>,
    pub(crate) cross_check_csv: bool,
}

/// Set by SIGINT/SIGTERM; a second signal exits at once.
static INTERRUPTED: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();

/// The flag a run polls after every step. The handler is installed once:
/// the first signal asks the run to stop after the running step (the
/// results, report and plots so far are written, exit 130); a second one
/// ends the process at once.
fn interrupt_flag() -> Arc<AtomicBool> {
    INTERRUPTED
        .get_or_init(|| {
            let flag = Arc::new(AtomicBool::new(false));
            let f = flag.clone();
            let installed = ctrlc::set_handler(move || {
                if f.swap(true, Ordering::SeqCst) {
                    cosim_engine::say!("harness: interrupted again; stopping now");
                    cosim_engine::archive::remove_extractions();
                    std::process::exit(130);
                }
                cosim_engine::say!("harness: interrupted; stopping after the current step");
            });
            if let Err(e) = installed {
                cosim_engine::say!("harness: warning: cannot handle SIGINT/SIGTERM ({e}); Ctrl-C ends the run without a report");
            }
            flag
        })
        .clone()
}

/// Exits the process (code 3) after flushing the results when no step
/// completes within `timeout`: an FMU call cannot be cancelled from outside,
/// so the process is the unit that can be stopped.
#[allow(clippy::too_many_arguments)]
fn watchdog(
    timeout: f64,
    counter: Arc<AtomicU64>,
    busy: Arc<std::sync::atomic::AtomicUsize>,
    names: Vec<String>,
    flusher: cosim_engine::record::Flusher,
    csv: PathBuf,
    step: f64,
    done: Arc<AtomicBool>,
) {
    std::thread::spawn(move || {
        let mut last = (counter.load(Ordering::Relaxed), Instant::now());
        while !done.load(Ordering::Relaxed) {
            std::thread::sleep(Duration::from_millis(20));
            let now = counter.load(Ordering::Relaxed);
            if now != last.0 {
                last = (now, Instant::now());
            } else if last.1.elapsed().as_secs_f64() > timeout {
                let who = busy.load(Ordering::Relaxed);
                let inst = who
                    .checked_sub(1)
                    .and_then(|i| names.get(i))
                    .map_or("(master)", |s| s.as_str());
                flusher.flush();
                cosim_engine::say!(
                    "harness: simulation failed: instance {inst} did not return from an FMI call within {timeout} s \
                     (step {now}, t = {}); the process stops, results so far are kept in {}",
                    now as f64 * step,
                    csv.display()
                );
                cosim_engine::archive::remove_extractions();
                std::process::exit(3);
            }
        }
    });
}

/// The Model Exchange groups' events, one row each, in `events.csv`
/// (written only when the system has such a group).
fn write_events(system: &System, out: &Path) -> Result<(), Failure> {
    if system.groups.is_empty() {
        return Ok(());
    }
    let mut text = String::from("time [s],kind,group\n");
    for g in &system.groups {
        let names = group_names(system, g);
        for e in g.events() {
            text.push_str(&format!(
                "{},{},{names}\n",
                ryu::Buffer::new().format(e.time),
                e.kind
            ));
        }
    }
    std::fs::write(out.join("events.csv"), text)
        .with_context(|| format!("writing {}", out.join("events.csv").display()))?;
    Ok(())
}

fn group_names(system: &System, g: &cosim_engine::Group) -> String {
    g.members()
        .iter()
        .map(|m| system.slaves[m.inst].name.as_str())
        .collect::<Vec<_>>()
        .join("+")
}

/// What a Model Exchange group's integrator did, in one line.
fn group_line(system: &System, g: &cosim_engine::Group) -> String {
    let st = g.stats();
    let s = g.settings;
    format!(
        "Model Exchange {}: {} (rtol {:e}, atol {:e}{}, {}), {} steps, {} right-hand sides{}, {} \
         restarts; events: {} time, {} state, {} step",
        group_names(system, g),
        s.method.name(),
        s.rtol,
        s.atol,
        s.max_step
            .map_or(String::new(), |h| format!(", max_step {h}")),
        match s.free_until {
            Some(_) => "free-running",
            None => "a stop at every communication point: fed from outside the group",
        },
        st.steps,
        st.rhs,
        match (s.method.is_explicit(), g.exact_jacobian()) {
            (true, _) => String::new(),
            (false, true) => format!(
                ", {} Jacobian columns from directional derivatives ({} calls)",
                st.products, st.directional
            ),
            (false, false) => format!(", {} Jacobian columns by differences", st.products),
        },
        st.restarts,
        st.time_events,
        st.state_events,
        st.step_events
    )
}

/// Build, run, record, plot, with an optional watchdog.
pub(crate) fn run_with(
    scenario: Scenario,
    out: &Path,
    verbosity: Verbosity,
    quiet: bool,
    opts: RunOptions,
) -> Result<RunRecord, Failure> {
    let name = scenario.name.clone();
    let description = scenario.description.clone().unwrap_or_default();
    let metrics_spec = scenario.metrics.clone();
    if !quiet {
        for note in &scenario.notes {
            cosim_engine::say!("{name}: {note}");
        }
    }
    let scenario_digest = scenario.digest.clone();
    let overrides = scenario.overrides.clone();
    let mut system = System::build(scenario, verbosity)?;
    if !quiet {
        for note in &system.notes {
            cosim_engine::say!("{name}: {note}");
        }
    }
    let provenance = harness::report::Provenance::now(
        name.clone(),
        scenario_digest,
        overrides,
        system
            .slaves
            .iter()
            .map(|s| harness::report::fmu_row(&s.name, &s.description))
            .collect(),
    );
    // Everything the run will need is checked before step one.
    let names: Vec<String> = system.columns().into_iter().map(|(n, _)| n).collect();
    if let Some(spec) = &metrics_spec {
        Metrics::check(spec, &names).map_err(Failure::Input)?;
    }
    let _out = harness::outdir::prepare(out)?;
    let total = system.timeline.steps;
    let csv = out.join("results.csv");
    let mut rec = system.recorder(&csv)?;
    rec.flush_every(Duration::from_secs(1));
    let counter = Arc::new(AtomicU64::new(0));
    let progress = Progress::start(counter.clone(), total, name.clone(), quiet);
    let watching = Arc::new(AtomicBool::new(false));
    if let Some(t) = opts.timeout {
        let names = system.slaves.iter().map(|s| s.name.clone()).collect();
        let step = system.scenario.step;
        watchdog(
            t,
            counter.clone(),
            system.busy.clone(),
            names,
            rec.flusher(),
            csv.clone(),
            step,
            watching.clone(),
        );
    }
    system.interrupt = interrupt_flag();
    let started = Instant::now();
    let result = system.run(&mut rec, &counter);
    watching.store(true, Ordering::Relaxed);
    progress.stop();
    let last_row = rec.last_time();
    let kept = rec.take_results();
    drop(rec);
    write_events(&system, out)?;
    if !quiet {
        for g in &system.groups {
            cosim_engine::say!("{name}: {}", group_line(&system, g));
        }
    }
    let summary = match result {
        Ok(s) => s,
        Err(e) => {
            drop(system);
            // The last row, not the failure's time: free-running Model
            // Exchange fails inside a step past the last row it showed.
            match last_row {
                Some(t) => {
                    cosim_engine::say!("harness: results up to t = {t} kept in {}", csv.display())
                }
                None => cosim_engine::say!("harness: no results rows before the failure"),
            }
            return Err(Failure::Run(e));
        }
    };
    let loops = system.loop_report();
    let steps = system.step_stats;
    system.finish()?;
    let elapsed = started.elapsed().as_secs_f64();
    match &summary.ending {
        Ending::Completed => {}
        Ending::Terminated { instance, how } => cosim_engine::say!(
            "{name}: instance {instance} ended the simulation at t = {} ({how}); the results up \
             to there are complete",
            summary.end_time
        ),
        Ending::Interrupted => cosim_engine::say!(
            "{name}: interrupted at t = {}; writing the results, report and plots computed so far",
            summary.end_time
        ),
    }
    if !quiet {
        cosim_engine::say!(
            "{name}: {} steps to t = {} in {elapsed:.2} s ({:.0} steps/s), {} rows",
            summary.steps,
            summary.end_time,
            summary.steps as f64 / elapsed,
            summary.rows
        );
        if let Some(st) = &steps {
            cosim_engine::say!("{name}: {}", st.line());
        }
        for line in &loops {
            cosim_engine::say!("{name}: {line}");
        }
    }
    // The rows as the file reads back, kept as they were written.
    let results = match kept {
        Some(r) => r,
        None => Results::read(&csv)?,
    };
    if opts.cross_check_csv {
        let path = out.join(format!("{name}_out.csv"));
        write_cross_check_csv(&results, &path)?;
        if !quiet {
            cosim_engine::say!("{name}: cross-check results in {}", path.display());
        }
    }
    if opts.plots {
        plot::run_plots(&results, out, &name)?;
    }
    let metrics = match &metrics_spec {
        Some(spec) => Some(Metrics::compute(&results, spec)?),
        None => Metrics::by_default(&results)?,
    };
    let record = RunRecord {
        example: name.clone(),
        label: name.clone(),
        name,
        description,
        results,
        metrics,
        provenance,
        steps: summary.steps,
    };
    let report_text = report::run_report(&record);
    std::fs::write(out.join("report.md"), &report_text).context("writing report.md")?;
    harness::view::write(
        &record.results,
        &record.name,
        Some(&report_text),
        &out.join("index.html"),
    )?;
    if summary.ending == Ending::Interrupted {
        cosim_engine::say!(
            "harness: interrupted; what was computed is in {}",
            out.display()
        );
        return Err(Failure::Interrupted);
    }
    Ok(record)
}

/// The results with plain variable names (the instance prefix only where
/// two instances record a variable of the same name), `time` first. The
/// cross-check format holds numbers only: String columns are left out.
fn write_cross_check_csv(r: &Results, path: &Path) -> Result<()> {
    let plain = |n: &str| n.split_once('.').map_or(n, |(_, v)| v).to_string();
    let keep: Vec<usize> = (1..r.names.len()).filter(|&k| r.is_numeric(k)).collect();
    let names: Vec<String> = keep
        .iter()
        .map(|&k| &r.names[k])
        .map(|n| {
            let p = plain(n);
            let clash = keep.iter().filter(|&&k| plain(&r.names[k]) == p).count() > 1;
            if clash {
                n.clone()
            } else {
                p
            }
        })
        .collect();
    let mut rec = Recorder::create_plain(path, &names)?;
    for row in 0..r.time().len() {
        rec.row(
            r.time()[row],
            keep.iter()
                .map(|&k| cosim_engine::record::Field::Num(r.columns[k][row])),
        )?;
    }
    rec.flush()?;
    Ok(())
}
