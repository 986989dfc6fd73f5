//! `harness`: the command-line co-simulation master.
//!
//! Exit codes: 0 success (also when an FMU ends the simulation early by
//! terminating); 1 bad input (scenario, FMU, option); 2 command-line usage;
//! 3 the simulation failed mid-run (results so far are kept); 130
//! interrupted by SIGINT/SIGTERM (results, report and plots so far written).

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Context, Result};
use clap::{Args, Parser, Subcommand};

use cosim_engine::archive::FmuArchive;
use cosim_engine::error::RunError;
use cosim_engine::record::{Recorder, Results};
use cosim_engine::scenario::{Overrides, Scenario};
use cosim_engine::slave::Verbosity;
use cosim_engine::system::{Ending, System};
use harness::metrics::Metrics;
use harness::report::{self, RunRecord};
use harness::{builtin, plot};

#[derive(Parser)]
#[command(
    name = "harness",
    version,
    about = "Co-simulation master for FMI 2.0 and FMI 3.0 FMUs, Co-Simulation and Model Exchange"
)]
struct Cli {
    /// Print nothing but errors.
    #[arg(short, long, global = true)]
    quiet: bool,
    /// Show every FMU log message and switch the FMUs' debug logging on.
    #[arg(short, long, global = true)]
    verbose: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Args)]
#[command(
    after_help = "Either a SCENARIO file or --builtin NAME: `harness list-builtins` \
                        lists the built-in ones (example1-nn, example1-fl, example2-nn, example2-fl)."
)]
struct RunArgs {
    /// A scenario: TOML, or SSP (.ssp archive or .ssd file). Or use --builtin.
    #[arg(conflicts_with = "builtin")]
    scenario: Option<PathBuf>,
    /// Run a built-in scenario instead of a file (see `harness list-builtins`).
    #[arg(long, value_name = "NAME")]
    builtin: Option<String>,
    /// Output folder (default: results/<scenario name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the stop time [s].
    #[arg(long)]
    stop: Option<f64>,
    /// Override the communication step [s].
    #[arg(long)]
    step: Option<f64>,
    /// Override the interval between recorded rows [s] (a whole number of steps).
    #[arg(long, value_name = "SECONDS")]
    record_interval: Option<f64>,
    /// Override the Model Exchange integrator: bdf, esdirk34, tr_bdf2 or tsit45.
    #[arg(long)]
    solver: Option<String>,
    /// Override the integrator's relative tolerance.
    #[arg(long)]
    rtol: Option<f64>,
    /// Override the integrator's absolute tolerance (times each state's nominal).
    #[arg(long)]
    atol: Option<f64>,
    /// Override the integrator's largest step [s].
    #[arg(long, value_name = "SECONDS")]
    max_step: Option<f64>,
    /// Override a parameter or start value: instance.variable=value (repeatable).
    #[arg(long = "set", value_name = "INST.VAR=VALUE")]
    set: Vec<String>,
    /// Skip the plots.
    #[arg(long)]
    no_plots: bool,
    /// Stop (exit 3, results kept) if no communication step completes for
    /// this many seconds: an FMU call that never returns.
    #[arg(long, value_name = "SECONDS")]
    timeout: Option<f64>,
    /// Also write `<out>/<name>_out.csv` with plain variable names (time
    /// first, no units), the layout of FMI cross-check results that
    /// `fmpy.validate_result` and other tools read as they are.
    #[arg(long)]
    cross_check_csv: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario: results.csv, plots and report.md in the output folder.
    Run(RunArgs),
    /// List the built-in scenarios.
    ListBuiltins,
    /// Show the variables, capabilities and model structure of an FMU.
    Inspect {
        /// A .fmu file or an unzipped FMU folder.
        fmu: PathBuf,
    },
    /// Plot a results CSV written by `run`.
    Plot {
        /// A results.csv written by `harness run`.
        results: PathBuf,
        /// Plot this recorded variable (`instance.variable`, or a variable
        /// name that one column ends with); repeatable. Without --var, the
        /// standard plots of a run are written.
        #[arg(long = "var", value_name = "NAME")]
        vars: Vec<String>,
        /// Against this variable instead of time (e.g. `--vs plant.x_P`).
        #[arg(long, value_name = "NAME")]
        vs: Option<String>,
        /// Put the values on a logarithmic axis.
        #[arg(long)]
        log: bool,
        /// Output folder (default: next to the CSV).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write `index.html`, a self-contained interactive view of a results
    /// file: zoomable time plots of any recorded variable, the x–y path,
    /// the report beside it (works offline; `harness run` writes one too).
    View {
        /// A results.csv written by `harness run`.
        results: PathBuf,
        /// Output folder (default: next to the CSV).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write a scenario (TOML or built-in) as an SSP 1.0 archive with its FMUs.
    ExportSsp {
        /// The scenario (TOML) to export. Or use --builtin.
        #[arg(required_unless_present = "builtin", conflicts_with = "builtin")]
        scenario: Option<PathBuf>,
        /// Export a built-in scenario instead (see `harness list-builtins`).
        #[arg(long, value_name = "NAME")]
        builtin: Option<String>,
        /// The .ssp file to write.
        #[arg(long)]
        out: PathBuf,
        /// Override a parameter: instance.variable=value (repeatable).
        #[arg(long = "set", value_name = "INST.VAR=VALUE")]
        set: Vec<String>,
    },
    /// Run a grid / Monte-Carlo set of variations in parallel: sweep.csv,
    /// heat maps and findings.md in the output folder.
    Sweep {
        /// A sweep file (TOML).
        #[arg(required_unless_present = "builtin", conflicts_with = "builtin")]
        sweep: Option<PathBuf>,
        /// Run the built-in sweep (slip × disturbance on Example 2, both laws, 10 seeds).
        #[arg(long)]
        builtin: bool,
        /// Output folder (default: results/sweep-<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// Print the number of runs and exit.
        #[arg(long)]
        count: bool,
        /// Print the CSV header and exit.
        #[arg(long)]
        header: bool,
        /// Run only this run (0-based) and print its CSV row (for distributed sweeps).
        #[arg(long)]
        run: Option<usize>,
    },
    /// The main job: the paper's two examples with the NN law (seed 1 and
    /// constant initial weights 0.5) and the FL baseline (six runs), their
    /// plots and comparison figures, the built-in slip × disturbance sweep
    /// (980 runs), the NN-limit sweep (60 runs) and the same sweep with the
    /// torques limited to 100 N·m (294 runs), and `<out>/report.md`.
    Demo {
        /// Output folder (one sub-folder per run, the sweeps, report.md).
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Skip the built-in sweep (about 980 runs; minutes on two cores).
        #[arg(long)]
        no_sweep: bool,
    },
}

/// Why the program stops.
enum Failure {
    Input(anyhow::Error),
    Run(RunError),
    /// SIGINT/SIGTERM: what was computed is written.
    Interrupted,
    /// A sweep finished, and some of its runs failed (exit 3).
    SweepFailed(String),
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure::Input(e)
    }
}

impl From<cosim_engine::error::Error> for Failure {
    fn from(e: cosim_engine::error::Error) -> Self {
        Failure::Input(e.into())
    }
}

fn main() {
    let cli = Cli::parse();
    let verbosity = if cli.quiet {
        Verbosity::Quiet
    } else if cli.verbose {
        Verbosity::Debug
    } else {
        Verbosity::Normal
    };
    let code = match dispatch(cli, verbosity) {
        Ok(()) => 0,
        Err(Failure::Input(e)) => {
            cosim_engine::say!("harness: error: {e:#}");
            1
        }
        Err(Failure::Run(e)) => {
            cosim_engine::say!("harness: simulation failed: {e}");
            3
        }
        Err(Failure::Interrupted) => 130,
        Err(Failure::SweepFailed(e)) => {
            cosim_engine::say!("harness: {e}");
            3
        }
    };
    std::process::exit(code);
}

fn dispatch(cli: Cli, verbosity: Verbosity) -> Result<(), Failure> {
    let quiet = cli.quiet;
    match cli.command {
        Command::Run(args) => {
            let ov = Overrides {
                stop_time: args.stop,
                step: args.step,
                record_interval: args.record_interval,
                set: args.set.clone(),
                solver: args.solver.clone(),
                rtol: args.rtol,
                atol: args.atol,
                max_step: args.max_step,
            };
            let scenario = match (&args.scenario, &args.builtin) {
                (Some(p), _) => Scenario::load(p, &ov)?,
                (None, Some(name)) => builtin_scenario(name, &ov)?,
                (None, None) => {
                    cosim_engine::say!(
                        "harness run: give a scenario file (TOML, .ssp or .ssd) or --builtin NAME; \
                         `harness list-builtins` lists the built-in scenarios\n\n\
                         Usage: harness run <SCENARIO> [OPTIONS]\n       harness run --builtin <NAME> [OPTIONS]"
                    );
                    std::process::exit(2);
                }
            };
            let out = args
                .out
                .clone()
                .unwrap_or_else(|| Path::new("results").join(&scenario.name));
            let record = run_with(
                scenario,
                &out,
                verbosity,
                quiet,
                RunOptions {
                    plots: !args.no_plots,
                    timeout: args.timeout,
                    cross_check_csv: args.cross_check_csv,
                },
            )?;
            if !quiet {
                if record.metrics.is_some() {
                    cosim_engine::say_out!("{}", report::table(std::slice::from_ref(&record)));
                } else {
                    cosim_engine::say_out!("{}", report::summary_table(&record.results));
                }
                cosim_engine::say_out!("results in {}", out.display());
            }
        }
        Command::ExportSsp {
            scenario,
            builtin,
            out,
            set,
        } => {
            let ov = Overrides {
                set,
                ..Default::default()
            };
            let s = match (&scenario, &builtin) {
                (Some(p), _) => Scenario::load(p, &ov)?,
                (None, Some(name)) => builtin_scenario(name, &ov)?,
                (None, None) => unreachable!("clap requires one"),
            };
            let (archives, connections) = cosim_engine::system::resolved_connections(&s)?;
            let mds: Vec<_> = archives.iter().map(|a| &a.description).collect();
            cosim_engine::scenario::ssp::write_archive(&out, &s, &mds, &connections)?;
            if !quiet {
                cosim_engine::say_out!(
                    "wrote {} ({} components, {} connections)",
                    out.display(),
                    mds.len(),
                    connections.len()
                );
            }
        }
        Command::Sweep {
            sweep,
            builtin,
            out,
            jobs,
            count,
            header,
            run,
        } => {
            let sw = match (&sweep, builtin) {
                (Some(p), _) => harness::sweep::Sweep::load(p)?,
                (None, _) => {
                    harness::sweep::Sweep::parse(harness::sweep::BUILTIN, "built-in sweep", None)?
                }
            };
            let runs = sw.runs();
            if count {
                cosim_engine::say_out!("{}", runs.len());
            } else if header {
                cosim_engine::say_out!("{}", sw.header());
            } else if let Some(k) = run {
                let r = runs
                    .get(k)
                    .ok_or_else(|| anyhow!("--run {k}: the sweep has {} runs", runs.len()))?;
                cosim_engine::say_out!("{}", sw.row_text(&sw.execute(r)));
            } else {
                let out =
                    out.unwrap_or_else(|| Path::new("results").join(format!("sweep-{}", sw.name)));
                let (_, _, failed) = sweep_all(&sw, &out, jobs, quiet)?;
                if failed > 0 {
                    return Err(Failure::SweepFailed(format!(
                        "sweep {}: {failed} of {} runs failed (their rows in {} say why; the \
                         findings count them as lost tracking)",
                        sw.name,
                        sw.runs().len(),
                        out.join("sweep.csv").display()
                    )));
                }
            }
        }
        Command::ListBuiltins => {
            for (name, text) in builtin::BUILTINS {
                cosim_engine::say_out!("{name:<14} {}", builtin::summary(text));
            }
        }
        Command::Inspect { fmu } => {
            let archive = FmuArchive::open(&fmu)?;
            cosim_engine::say_out!(
                "{}",
                harness::inspect::report(&archive.description).trim_end_matches('\n')
            );
        }
        Command::Plot {
            results,
            out,
            vars,
            vs,
            log,
        } => {
            let r = Results::read(&results)?;
            let dir =
                out.unwrap_or_else(|| results.parent().unwrap_or(Path::new(".")).to_path_buf());
            let title = results
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            let written = if vars.is_empty() {
                if vs.is_some() || log {
                    return Err(anyhow!("--vs and --log go with --var NAME").into());
                }
                plot::run_plots(&r, &dir, &title)?
            } else {
                let chart = plot::chosen(&r, &vars, vs.as_deref(), log)
                    .with_context(|| format!("{}", results.display()))?;
                for (label, n) in plot::left_out(&chart) {
                    let why = if log {
                        "are not positive (a log axis cannot show them)"
                    } else {
                        "are not finite"
                    };
                    cosim_engine::say!(
                        "harness: plot: {n} samples of {label} {why}; the line is broken there"
                    );
                }
                let stem = format!(
                    "plot-{}",
                    vars.iter()
                        .map(|v| v.replace(['.', '/', '(', ')'], "_"))
                        .collect::<Vec<_>>()
                        .join("-")
                );
                vec![plot::write(&chart, &dir, &stem)?]
            };
            for p in written {
                if !quiet {
                    cosim_engine::say_out!("wrote {} (and .svg)", p.display());
                }
            }
        }
        Command::View { results, out } => {
            let r = Results::read(&results)?;
            let here = results.parent().unwrap_or(Path::new("."));
            let dir = out.unwrap_or_else(|| here.to_path_buf());
            let report = std::fs::read_to_string(here.join("report.md")).ok();
            let title = here
                .file_name()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "results".into());
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            let page = dir.join("index.html");
            harness::view::write(&r, &title, report.as_deref(), &page)?;
            if !quiet {
                cosim_engine::say_out!("wrote {}", page.display());
            }
        }
        Command::Demo { out, no_sweep } => {
            let started = Instant::now();
            let _out = harness::outdir::prepare(&out)?;
            let mut runs = Vec::new();
            for d in report::DEMO_RUNS {
                let ov = Overrides {
                    set: d.set.iter().map(|x| x.to_string()).collect(),
                    ..Default::default()
                };
                let mut scenario = builtin_scenario(d.builtin, &ov)?;
                scenario.name = d.name.to_string();
                let mut r = run(scenario, &out.join(d.name), verbosity, quiet, true)?;
                r.example = d.example.to_string();
                r.label = d.label.to_string();
                runs.push(r);
            }
            // The loop in continuous time beside the 1 ms co-simulation.
            let mut continuous = Vec::new();
            for (example, trajectory) in [("example1", 0), ("example2", 1)] {
                let ov = Overrides {
                    set: vec![format!("controller.trajectory={trajectory}")],
                    ..Default::default()
                };
                let mut scenario =
                    Scenario::parse(builtin::CONTINUOUS, "the continuous loop", None, &ov)?;
                scenario.name = format!("{example}-nn-continuous");
                let dir = out.join(&scenario.name);
                let mut r = run(scenario, &dir, verbosity, quiet, true)?;
                r.example = example.to_string();
                r.label = "NN, continuous time".to_string();
                continuous.push(r);
            }
            let sweeps = if no_sweep {
                None
            } else {
                let sw =
                    harness::sweep::Sweep::parse(harness::sweep::BUILTIN, "built-in sweep", None)?;
                // The demo's sweeps explore where tracking is lost: failed
                // runs are findings there (counted in findings.md), not a
                // failure of the main job.
                let (f, s, _) = sweep_all(&sw, &out.join("sweep"), 0, true)?;
                let mut sweeps = report::Sweeps {
                    findings: f,
                    summaries: vec![s],
                    definitions: vec![harness::sweep::BUILTIN],
                    elapsed: 0.0,
                    cores: rayon::current_num_threads(),
                };
                for (text, name, dir) in [
                    (harness::sweep::NN_LIMIT, "nn-limit sweep", "sweep-nn-limit"),
                    (
                        harness::sweep::TAU_LIMIT,
                        "tau-limit sweep",
                        "sweep-tau-limit",
                    ),
                ] {
                    let more = harness::sweep::Sweep::parse(text, name, None)?;
                    let (f, s, _) = sweep_all(&more, &out.join(dir), 0, true)?;
                    sweeps
                        .findings
                        .push_str(&f.replace("](heatmap", &format!("]({dir}/heatmap")));
                    sweeps.summaries.push(s);
                    sweeps.definitions.push(text);
                }
                sweeps.elapsed = started.elapsed().as_secs_f64();
                Some(sweeps)
            };
            let text = report::write(&out, &runs, &continuous, sweeps.as_ref())
                .context("writing the report")?;
            if !quiet {
                cosim_engine::say_out!("{}", report::table(&runs));
                cosim_engine::say_out!(
                    "{}",
                    text.lines()
                        .filter(|l| l.starts_with("- "))
                        .collect::<Vec<_>>()
                        .join("\n")
                );
                cosim_engine::say_out!("\nreport: {}", out.join("report.md").display());
            }
        }
    }
    Ok(())
}

/// Run a whole sweep with a progress bar; write the table, heat maps and findings.
/// The findings, the summary lines and the number of failed runs.
fn sweep_all(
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

fn builtin_scenario(name: &str, ov: &Overrides) -> Result<Scenario> {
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
fn run(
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
struct RunOptions {
    plots: bool,
    timeout: Option<f64>,
    cross_check_csv: bool,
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

fn group_names(system: &System, g: &cosim_engine::group::Group) -> String {
    g.members()
        .iter()
        .map(|m| system.slaves[m.inst].name.as_str())
        .collect::<Vec<_>>()
        .join("+")
}

/// What a Model Exchange group's integrator did, in one line.
fn group_line(system: &System, g: &cosim_engine::group::Group) -> String {
    let st = g.stats();
    let s = g.settings;
    format!(
        "Model Exchange {}: {} (rtol {:e}, atol {:e}{}), {} steps, {} right-hand sides, {} restarts; \
         events: {} time, {} state, {} step",
        group_names(system, g),
        s.method.name(),
        s.rtol,
        s.atol,
        s.max_step.map_or(String::new(), |h| format!(", max_step {h}")),
        st.steps,
        st.rhs,
        st.restarts,
        st.time_events,
        st.state_events,
        st.step_events
    )
}

/// Build, run, record, plot, with an optional watchdog.
fn run_with(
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
    let mut rec = Recorder::create(&csv, &system.columns())?;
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
            cosim_engine::say!(
                "harness: results up to t = {} kept in {}",
                e.time,
                csv.display()
            );
            return Err(Failure::Run(e));
        }
    };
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
    }
    let results = Results::read(&csv)?;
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
        None => default_metrics(&results)?,
    };
    let record = RunRecord {
        example: name.clone(),
        label: name.clone(),
        name,
        description,
        results,
        metrics,
        provenance,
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

/// Without a `[metrics]` table: use the first `*.pos_error` column and the
/// `*.tau_R`/`*.tau_L` columns if there are any; no metrics otherwise.
fn default_metrics(r: &Results) -> Result<Option<Metrics>> {
    let Some((error, _)) = r.find("pos_error") else {
        return Ok(None);
    };
    let torques = ["tau_R", "tau_L"]
        .iter()
        .filter_map(|s| r.find(s).map(|(n, _)| n.to_string()))
        .collect();
    let spec = cosim_engine::scenario::MetricsSpec {
        error: error.to_string(),
        torques,
        finals: vec![],
    };
    Metrics::compute(r, &spec).map(Some)
}
