//! `harness`: the command-line co-simulation master.
//!
//! Exit codes: 0 success (also when an FMU ends the simulation early by
//! terminating); 1 bad input (scenario, FMU, option); 2 command-line usage;
//! 3 the simulation failed mid-run (results so far are kept); 130
//! interrupted by SIGINT/SIGTERM (results, report and plots so far written).

#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{anyhow, Context, Result};
use clap::{Args, Parser, Subcommand};

use cosim_engine::FmuArchive;
use cosim_engine::Results;
use cosim_engine::RunError;
use cosim_engine::Verbosity;
use cosim_engine::{Overrides, Scenario};
use harness::report;
use harness::{builtin, coupling, plot};

mod run;
use run::{builtin_scenario, run, run_with, sweep_all, RunOptions};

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
    after_help = "Either a SCENARIO file, an FMU to run alone or --builtin NAME: \
                  `harness list-builtins` lists the built-in ones (example1-nn, example1-fl, \
                  example2-nn, example2-fl)."
)]
struct RunArgs {
    /// A scenario: TOML, or SSP (.ssp archive or .ssd file); or one FMU (a
    /// .fmu file or an unzipped FMU folder) run alone with every output
    /// recorded, as `fmpy simulate` runs it. Or use --builtin.
    #[arg(conflicts_with = "builtin")]
    scenario: Option<PathBuf>,
    /// Run a built-in scenario instead of a file (see `harness list-builtins`).
    #[arg(long, value_name = "NAME")]
    builtin: Option<String>,
    /// Output folder (default: results/<scenario name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Override the start time [s].
    #[arg(long)]
    start: Option<f64>,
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
    /// Override a parameter or start value: instance.variable=value
    /// (repeatable; a single FMU's variables need no instance).
    #[arg(long = "set", value_name = "INST.VAR=VALUE")]
    set: Vec<String>,
    /// Override the inputs between steps: hold, or linear (ramp them
    /// with their sources' output derivatives).
    #[arg(long, value_name = "HOW")]
    input_extrapolation: Option<String>,
    /// A single FMU's interface: cs or me (default: Co-Simulation where
    /// the FMU has it, else Model Exchange).
    #[arg(long, value_name = "cs|me")]
    interface: Option<String>,
    /// A single FMU's input signals: a CSV file with `time` and one column
    /// per input (units in brackets optional), as FMPy's `--input-file`;
    /// Real inputs interpolated, the others held. (A scenario gives each
    /// instance its table with `inputs = "file.csv"`.)
    #[arg(long, value_name = "CSV")]
    input: Option<PathBuf>,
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
    Run(Box<RunArgs>),
    /// Simulate a scenario to a time and linearize a Model Exchange group
    /// there: A, B, C, D (rows and columns named) as CSV and JSON, with the
    /// eigenvalues of A, in the output folder.
    Linearize {
        /// The scenario (TOML or SSP), with at least one `interface = "me"` instance.
        scenario: PathBuf,
        /// The time to linearize at (the run stops there).
        #[arg(long, value_name = "SECONDS")]
        at: f64,
        /// Output folder (default: results/linearize-<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Which Model Exchange group (0-based, in the order of the run log).
        #[arg(long, default_value_t = 0)]
        group: usize,
        /// Central differences even where the FMUs give directional derivatives.
        #[arg(long)]
        differences: bool,
        /// Override a parameter: instance.variable=value (repeatable).
        #[arg(long = "set", value_name = "INST.VAR=VALUE")]
        set: Vec<String>,
    },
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

impl From<cosim_engine::Error> for Failure {
    fn from(e: cosim_engine::Error) -> Self {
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
                start_time: args.start,
                stop_time: args.stop,
                step: args.step,
                record_interval: args.record_interval,
                set: args.set.clone(),
                solver: args.solver.clone(),
                rtol: args.rtol,
                atol: args.atol,
                max_step: args.max_step,
                input_extrapolation: args.input_extrapolation.clone(),
            };
            let one_fmu = |p: &Path| {
                p.extension().is_some_and(|e| e.eq_ignore_ascii_case("fmu"))
                    || p.join("modelDescription.xml").is_file()
            };
            if args.interface.is_some() && !args.scenario.as_deref().is_some_and(one_fmu) {
                return Err(Failure::Input(anyhow!(
                    "--interface chooses a single FMU's interface; in a scenario each \
                     [[instance]] chooses with `interface = \"cs\"` or `\"me\"`"
                )));
            }
            if args.input.is_some() && !args.scenario.as_deref().is_some_and(one_fmu) {
                return Err(Failure::Input(anyhow!(
                    "--input feeds a single FMU's inputs; in a scenario each [[instance]] \
                     names its table with `inputs = \"file.csv\"`"
                )));
            }
            let scenario = match (&args.scenario, &args.builtin) {
                (Some(p), _) if one_fmu(p) => {
                    Scenario::of_fmu(p, args.interface.as_deref(), args.input.as_deref(), &ov)?
                }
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
        Command::Linearize {
            scenario,
            at,
            out,
            group,
            differences,
            set,
        } => {
            if !(at.is_finite() && at > 0.0) {
                return Err(Failure::Input(anyhow!(
                    "--at {at}: the time to linearize at must be finite and after the start"
                )));
            }
            let ov = Overrides {
                stop_time: Some(at),
                set,
                ..Default::default()
            };
            let s = Scenario::load(&scenario, &ov)?;
            let out = out.unwrap_or_else(|| PathBuf::from(format!("results/linearize-{}", s.name)));
            let done = harness::linearize::linearize(s, &out, group, !differences)?;
            let [states, inputs, outputs] = &done.names;
            if !quiet {
                cosim_engine::say_out!(
                    "linearized at t = {} s by {}: {} states, {} inputs, {} outputs; wrote A.csv, \
                     B.csv, C.csv, D.csv and linearization.json to {}",
                    done.lin.time,
                    if done.lin.exact {
                        "directional derivatives"
                    } else {
                        "central differences"
                    },
                    states.len(),
                    inputs.len(),
                    outputs.len(),
                    out.display()
                );
                match &done.eigenvalues {
                    Some(ev) => {
                        let ev: Vec<String> = ev
                            .iter()
                            .map(|(re, im)| {
                                if *im == 0.0 {
                                    format!("{re:.6e}")
                                } else {
                                    format!("{re:.6e}{im:+.6e}i")
                                }
                            })
                            .collect();
                        cosim_engine::say_out!("eigenvalues of A: {}", ev.join(", "));
                    }
                    None => cosim_engine::say_out!(
                        "eigenvalues of A: not found (the eigenvalue decomposition did not \
                         converge; the matrices are written)"
                    ),
                }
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
                harness::inspect::report(
                    &archive.description,
                    archive.fmi3.as_ref(),
                    &archive.excluded
                )
                .trim_end_matches('\n')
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
            // The coupling study, against Example 1's continuous loop.
            let reference = continuous
                .iter()
                .find(|c| c.example == "example1")
                .map(|c| &c.results)
                .ok_or_else(|| anyhow!("the continuous loop of example 1 did not run"))?;
            let mut points = Vec::new();
            for (k, stepping) in coupling::RUNS.into_iter().enumerate() {
                let (step, ramp) = match stepping {
                    coupling::Stepping::Fixed(h, ramp) => (h, ramp),
                    coupling::Stepping::Controlled(_) => (0.001, true),
                };
                let ov = Overrides {
                    stop_time: Some(coupling::STOP),
                    step: Some(step),
                    record_interval: Some(0.01),
                    input_extrapolation: Some(if ramp { "linear" } else { "hold" }.into()),
                    ..Default::default()
                };
                let mut scenario = builtin_scenario("example1-nn", &ov)?;
                if let coupling::Stepping::Controlled(tol) = stepping {
                    scenario.step_control = Some(cosim_engine::StepControl {
                        tol,
                        min_step: 1e-6,
                        max_step: 0.01,
                    });
                }
                scenario.name = format!("coupling-{k}");
                let dir = out.join("coupling").join(&scenario.name);
                let r = run(scenario, &dir, verbosity, true, false)?;
                let error = coupling::max_gap(&r.results, reference);
                if error.is_nan() {
                    return Err(anyhow!(
                        "the coupling study's run {} ({}) has rows the continuous loop has                          not, or lacks plant.x_P/y_P: no distance to report",
                        k,
                        stepping.label()
                    )
                    .into());
                }
                points.push(coupling::Point {
                    stepping,
                    steps: r.steps,
                    error,
                });
            }
            let coupling_text = coupling::section(&points, &out)?;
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
            let text = report::write(&out, &runs, &continuous, &coupling_text, sweeps.as_ref())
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
