//! Runs through the CLI off the main path: absurd step counts, terminating
//! and NULL-returning FMUs, signals, foreign output folders, mismatched
//! value slices, strings, reports and plots of any FMU. Each test is named
//! for what it checks (ROBUSTNESS.md lists them beside what they guard).
//! Just over 700 lines: one test file for the CLI's runs off the main path.

use crate::support;

use std::path::Path;
use std::time::{Duration, Instant};

use cosim_engine::FmuArchive;
use cosim_engine::Results;
use cosim_engine::{Slave, Verbosity};
use support::*;

fn run_gain(
    dir: &Path,
    extra: &str,
    params: &str,
    args: &[&str],
) -> (std::process::Output, std::path::PathBuf) {
    let g = gain_fmu(dir, "gain", &Gain::default());
    run_text(
        dir,
        "out",
        &format!(
            "{extra}\n[[instance]]\nname = \"g\"\nfmu = \"{}\"\nparameters = {{ {params} }}\n",
            g.display()
        ),
        args,
    )
}

/// `harness run` of the scenario `text` (written to `dir/<name>.toml`)
/// into `dir/<name>`, with `args`.
fn run_text(
    dir: &Path,
    name: &str,
    text: &str,
    args: &[&str],
) -> (std::process::Output, std::path::PathBuf) {
    let s = scenario(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    let mut a = vec!["run", s.to_str().unwrap(), "--out", out.to_str().unwrap()];
    a.extend_from_slice(args);
    (harness(&a, dir), out)
}

/// Item 1.
#[test]
fn step_counts_that_overflow_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for args in [
        &["--stop", "1e20"][..],
        &["--step", "1e-300", "--stop", "0.1"][..],
    ] {
        let out = d.join("o");
        let mut a = vec![
            "run",
            "--builtin",
            "example1-nn",
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(args);
        let o = harness(&a, d);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("more than the") && err.contains("2^53"),
            "{err}"
        );
        assert!(!out.join("results.csv").exists(), "nothing ran");
    }
}

/// Item 2: the Reference-FMUs' Stair returns fmi2Discard near the end and
/// reports fmi2Terminated; the run must end cleanly there.
#[test]
fn a_terminating_discard_ends_the_run_cleanly_at_the_last_successful_time() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (o, out) = run_gain(
        d,
        "stop_time = 2.0\nstep = 0.1",
        "mode = 5, u = 1.0",
        &["--no-plots"],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("instance g ended the simulation at t = 1.05"),
        "{err}"
    );
    let r = Results::read(&out.join("results.csv")).unwrap();
    let t = r.time();
    assert_eq!(t[t.len() - 2], 1.0);
    assert_eq!(*t.last().unwrap(), 1.05, "the row the FMU computed is kept");
    assert!(out.join("report.md").is_file());
    // A discard that is not a termination is an error naming the time.
    let (o, _) = run_gain(
        d,
        "stop_time = 2.0\nstep = 0.1",
        "mode = 6, u = 1.0",
        &["--no-plots"],
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("fmi2Discard for the step from t = 1 s")
            && err.contains("without terminating"),
        "{err}"
    );
}

/// Step control retries an fmi2Discard that is not a termination at a
/// quarter of the step (the gain's mode 7 refuses steps over 3 ms), rolling
/// back through the FMU state, and lands on every row; an FMU that
/// discards every step is an error once min_step is reached.
#[test]
fn step_control_retries_a_discarded_step_smaller() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rollback = [(
        r#"canHandleVariableCommunicationStepSize="true""#,
        r#"canHandleVariableCommunicationStepSize="true" canGetAndSetFMUstate="true""#,
    )];
    let g = gain_fmu(
        d,
        "gain",
        &Gain {
            xml_replace: &rollback,
            ..Gain::default()
        },
    );
    let run = |params: &str, name: &str| {
        let text = format!(
            "stop_time = 0.2\nstep = 0.01\nstep_control = {{ tol = 1e-3, min_step = 1e-4 }}\n\
             [[instance]]\nname = \"g\"\nfmu = \"{}\"\nparameters = {{ {params} }}\n",
            g.display()
        );
        run_text(d, name, &text, &["--no-plots"])
    };
    let (o, out) = run("mode = 7, fail_time = 0.003, u = 1.0", "retry");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let r = Results::read(&out.join("results.csv")).unwrap();
    assert_eq!(r.time().len(), 21, "a row every 10 ms");
    let line = err
        .lines()
        .find(|l| l.contains("steps accepted"))
        .unwrap_or_else(|| panic!("{err}"));
    // The first step, 10 ms, is refused, the 2.5 ms retry taken; no step
    // over the 3 ms it takes is accepted.
    assert!(line.contains("to 2.5000e-3 s)"), "{line}");
    assert!(!line.contains(" 0 retried"), "{line}");
    // Every step discarded: an error at min_step.
    let (o, _) = run("mode = 6, fail_time = 0.05, u = 1.0", "always");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("step_control's min_step is 0.0001 s: the step cannot be retried smaller"),
        "{err}"
    );
}

/// An FMU that declares output derivatives and interpolated inputs but
/// exports neither function: input extrapolation stops the run at the
/// first exchange, naming the call and the variables, instead of holding
/// the inputs without a word.
#[test]
fn declared_but_missing_derivative_functions_are_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let claims = [(
        r#"canHandleVariableCommunicationStepSize="true""#,
        r#"canHandleVariableCommunicationStepSize="true" canInterpolateInputs="true" maxOutputDerivativeOrder="1""#,
    )];
    let g = gain_fmu(
        d,
        "gain",
        &Gain {
            xml_replace: &claims,
            ..Gain::default()
        },
    );
    let text = format!(
        "stop_time = 0.1\nstep = 0.01\ninput_extrapolation = \"linear\"\n\
         connections = [\"g1.y -> g2.u\"]\n\
         [[instance]]\nname = \"g1\"\nfmu = \"{0}\"\nparameters = {{ u = 1.0 }}\n\
         [[instance]]\nname = \"g2\"\nfmu = \"{0}\"\n",
        g.display()
    );
    let (o, _) = run_text(d, "chain", &text, &["--no-plots"]);
    let err = stderr(&o);
    assert_ne!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("fmi2GetRealOutputDerivatives")
            && err.contains("does not export it")
            && err.contains("the derivatives of g1.y"),
        "{err}"
    );
}

/// A run of Example 1 long enough to be stopped by a signal (4000 s,
/// a row every 0.5 s), started in `d` with its output in `out` and the
/// temporary folder `tmp`; returns once three rows are in the CSV (the
/// flusher writes them within about a second, long before the 64 KiB
/// buffer would fill).
fn start_long_run(
    d: &std::path::Path,
    out: &std::path::Path,
    tmp: &std::path::Path,
) -> std::process::Child {
    let text = harness::builtin::get("example1-nn")
        .unwrap()
        .replace("record_interval = 0.01", "record_interval = 0.5")
        .replace("stop_time = 40.0", "stop_time = 4000.0");
    let s = scenario(d, "long.toml", &text);
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_harness"))
        .args([
            "-q",
            "run",
            s.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .env("WMR_FMU_DIR", our_fmu("wmr_plant").parent().unwrap())
        .env("TMPDIR", tmp)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let csv = out.join("results.csv");
    let started = Instant::now();
    let rows = || std::fs::read_to_string(&csv).map_or(0, |t| t.lines().count());
    while rows() < 3 {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no rows flushed"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    child
}

/// The child's output once it has exited; killed and failed when it is
/// still running after `limit` (a signal that did not end it).
fn wait_within(
    mut child: std::process::Child,
    limit: Duration,
    what: &[&str],
) -> std::process::Output {
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > limit {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!(
                "{what:?}: still running {limit:?} after the signals:\n{}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// `kill -SIGNAL pid`.
fn signal(child: &std::process::Child, sig: &str) {
    let kill = std::process::Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
}

/// Item 4: Ctrl-C killed the master with the last CSV row cut, no report,
/// no plots; the CSV sat in a buffer for many seconds.
#[test]
fn sigint_stops_after_the_step_and_writes_results_report_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("out");
    let csv = out.join("results.csv");
    let child = start_long_run(d, &out, &std::env::temp_dir());
    signal(&child, "-INT");
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    let r = Results::read(&csv).expect("every row complete");
    assert!(r.time().len() >= 3);
    for f in ["report.md", "errors.png", "trajectory.svg"] {
        assert!(out.join(f).is_file(), "{f} missing after the interrupt");
    }
}

/// SIGTERM stops a run as SIGINT does; a second signal ends the process at
/// once (exit 130), and its FMU extraction folders go with it.
#[test]
fn sigterm_stops_like_sigint_and_a_second_signal_ends_at_once_leaving_no_folders() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let tmp = d.join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    for signals in [&["-TERM"][..], &["-INT", "-INT"][..]] {
        let out = d.join(format!("out{}", signals.len()));
        let child = start_long_run(d, &out, &tmp);
        if signals.len() == 2 {
            // The wind-down after the first signal must still be running
            // when the second arrives, however fast the build: a FIFO in
            // place of report.md holds it (opening a FIFO for writing
            // waits for a reader, and none comes).
            let fifo = std::process::Command::new("mkfifo")
                .arg(out.join("report.md"))
                .status()
                .unwrap();
            assert!(fifo.success());
        }
        for sig in signals {
            signal(&child, sig);
            // Two signals sent at once would reach the handler as one.
            std::thread::sleep(Duration::from_millis(200));
        }
        let o = wait_within(child, Duration::from_secs(60), signals);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "{signals:?}: {err}");
        if signals.len() == 1 {
            assert!(
                err.contains("interrupted; stopping after the current step"),
                "{err}"
            );
            assert!(out.join("report.md").is_file());
        } else {
            assert!(err.contains("interrupted again; stopping now"), "{err}");
        }
        let left: Vec<_> = std::fs::read_dir(&tmp)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert!(left.is_empty(), "{signals:?}: left behind {left:?}");
    }
}

/// Item 5.
#[test]
fn metrics_naming_an_unrecorded_column_fail_before_step_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let text = harness::builtin::get("example1-nn").unwrap().replace(
        "auto_connect = true",
        "auto_connect = true\nrecord = [\"controller.pos_error\"]",
    );
    let s = scenario(d, "m.toml", &text);
    let out = d.join("out");
    let o = harness(
        &["run", s.to_str().unwrap(), "--out", out.to_str().unwrap()],
        d,
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("[metrics] names controller.tau_R, controller.tau_L, controller.W_norm"),
        "{err}"
    );
    assert!(!out.join("results.csv").exists(), "nothing ran");
}

/// Item 6 (the folder logic itself is unit-tested in `outdir`).
#[test]
fn a_run_into_a_folder_of_someone_elses_files_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("out")).unwrap();
    std::fs::write(d.join("out/old.png"), "not ours").unwrap();
    let (o, out) = run_gain(d, "stop_time = 1.0\nstep = 0.1", "", &[]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("not written by harness"), "{err}");
    assert!(out.join("old.png").is_file());
    std::fs::remove_file(out.join("old.png")).unwrap();
    // Our own folder is reused, its old figures replaced.
    let (o, out) = run_gain(d, "stop_time = 1.0\nstep = 0.1", "", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("all.png").exists());
    // A file the user puts there is theirs: a rerun keeps it.
    std::fs::write(out.join("my-figure.png"), "the user's").unwrap();
    let (o, out) = run_gain(d, "stop_time = 1.0\nstep = 0.1", "", &["--no-plots"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("my-figure.png")).unwrap(),
        "the user's"
    );
    assert!(
        !out.join("all.png").exists(),
        "no figures of the earlier run"
    );
}

/// Item 7: `set_real(&[0..7], &[0.5])` read past the slice (valgrind:
/// invalid read in the FMU).
#[test]
fn slave_calls_whose_value_slice_does_not_match_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let g = gain_fmu(dir.path(), "gain", &Gain::default());
    let mut s = Slave::instantiate(FmuArchive::open(&g).unwrap(), "g", Verbosity::Quiet).unwrap();
    let e = s.set_real(&[0, 2, 3], &[0.5], 0.0).unwrap_err();
    assert!(e.status_name().contains("length"), "{}", e.status_name());
    let mut out = [0.0; 1];
    assert!(s.get_real(&[0, 1], &mut out, 0.0).is_err());
    assert!(s.set_integer(&[4, 4], &[1], 0.0).is_err());
    assert!(s.get_integer(&[4], &mut [], 0.0).is_err());
    assert!(s.set_boolean(&[], &[1], 0.0).is_err());
    assert!(s.get_boolean(&[], &mut [0], 0.0).is_err());
    // Matching lengths work.
    s.set_real(&[0], &[0.5], 0.0).unwrap();
}

/// Item 11: `CStr::from_ptr` on a NULL fmi2GetVersion/TypesPlatform (exit 139).
#[test]
fn an_fmu_returning_null_version_or_platform_is_an_error_not_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (define, func) in [
        ("NULL_VERSION", "fmi2GetVersion"),
        ("NULL_PLATFORM", "fmi2GetTypesPlatform"),
    ] {
        let g = gain_fmu(
            d,
            define,
            &Gain {
                defines: &[define],
                ..Default::default()
            },
        );
        let s = one(d, &g, "stop_time = 1.0\nstep = 0.1");
        let o = harness(
            &[
                "run",
                s.to_str().unwrap(),
                "--out",
                d.join(define).to_str().unwrap(),
            ],
            d,
        );
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains(&format!("{func} returned NULL")), "{err}");
    }
}

fn one(dir: &Path, fmu: &Path, head: &str) -> std::path::PathBuf {
    scenario(
        dir,
        "one.toml",
        &format!(
            "{head}\n[[instance]]\nname = \"g\"\nfmu = \"{}\"\n",
            fmu.display()
        ),
    )
}

/// Items 13 and 14: String outputs were "not an output" and dropped from
/// the default record; only outputs could be recorded.
#[test]
fn strings_are_recorded_connected_and_set_and_any_variable_can_be_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    let s = scenario(
        d,
        "s.toml",
        &format!(
            r#"stop_time = 0.3
step = 0.1
connections = ["a.label_out -> b.text_in"]
record = ["a.label_out", "b.echo", "b.steps", "a.k", "b.u"]
[[instance]]
name = "a"
fmu = "{0}"
parameters = {{ label = 'say "hi", twice', k = 3.0 }}
[[instance]]
name = "b"
fmu = "{0}"
parameters = {{ u = 0.25 }}
"#,
            g.display()
        ),
    );
    // Runs the scenario into `out`; the CSV's text.
    let csv_of = |s: &Path, out: &Path| {
        let o = harness(
            &[
                "run",
                s.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--no-plots",
            ],
            d,
        );
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out.join("results.csv")).unwrap()
    };
    let out = d.join("out");
    let text = csv_of(&s, &out);
    assert!(
        text.starts_with("time [s],a.label_out,b.echo,b.steps,a.k,b.u [N·m]\n"),
        "{text}"
    );
    assert!(
        text.contains(r#","say ""hi"", twice","say ""hi"", twice",0.0,3.0,0.25"#),
        "{text}"
    );
    let r = Results::read(&out.join("results.csv")).unwrap();
    assert_eq!(r.texts[2].as_ref().unwrap()[3], "say \"hi\", twice");
    assert_eq!(r.column("b.steps").unwrap(), &[0.0, 1.0, 2.0, 3.0]);
    // The default record has String outputs too.
    let s = one(d, &g, "stop_time = 0.2\nstep = 0.1");
    let text = csv_of(&s, &d.join("out2"));
    assert!(
        text.starts_with("time [s],g.y [N·m],g.label_out,g.echo\n"),
        "{text}"
    );
    // Unknown variables in `record` are named.
    let s = scenario(
        d,
        "bad.toml",
        &format!(
            "stop_time = 0.2\nstep = 0.1\nrecord = [\"g.nope\"]\n[[instance]]\nname = \"g\"\nfmu = \"{}\"\n",
            g.display()
        ),
    );
    let o = harness(
        &[
            "run",
            s.to_str().unwrap(),
            "--out",
            d.join("o3").to_str().unwrap(),
        ],
        d,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("has no variable \"nope\""),
        "{}",
        stderr(&o)
    );
}

/// Items 15 and 16: the DefaultExperiment gives stop time and step; a
/// scenario without the robot's metrics gets a summary of what it recorded
/// and a plot of it.
#[test]
fn default_experiment_and_reports_for_any_fmu() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    let s = one(d, &g, "");
    let out = d.join("out");
    let o = harness(
        &[
            "run",
            s.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--set",
            "g.u=1.5",
        ],
        d,
    );
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("stop_time = 2 from the DefaultExperiment of instance g"),
        "{err}"
    );
    let r = Results::read(&out.join("results.csv")).unwrap();
    assert_eq!(*r.time().last().unwrap(), 2.0);
    assert_eq!(
        r.time().len(),
        201,
        "stepSize 0.01 from the DefaultExperiment"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| g.y | N·m | 3 | 3 | 3 |"), "{report}");
    assert!(!report.contains("no metrics"), "{report}");
    assert!(out.join("all.png").is_file());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("| g.y |"), "{stdout}");
}

/// Item 17.
#[test]
fn inspect_speaks_fmi_and_names_a_broken_line_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    let o = harness(&["inspect", g.to_str().unwrap()], d);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success());
    for debug_text in [
        "Some(",
        " Input ",
        " Parameter ",
        " Continuous ",
        " Output ",
    ] {
        assert!(!text.contains(debug_text), "{debug_text} in\n{text}");
    }
    assert!(
        text.contains(r#"startTime="0.0" stopTime="2.0" stepSize="0.01""#),
        "{text}"
    );
    assert!(
        text.contains(" input ") && text.contains(" continuous "),
        "{text}"
    );
    let broken = d.join("broken");
    std::fs::create_dir(&broken).unwrap();
    std::fs::write(
        broken.join("modelDescription.xml"),
        "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"a\" guid=\"g\">\n<ModelVariables>\n<ScalarVariable name=\"x\" valueReference=\"0\"><Real></ScalarVariable>\n</ModelVariables></fmiModelDescription>",
    )
    .unwrap();
    let o = harness(&["inspect", broken.to_str().unwrap()], d);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("line 3, column"), "{err}");
    assert_eq!(err.matches("expected `</Real>`").count(), 1, "{err}");
}

/// Item 18.
#[test]
fn results_as_a_cross_check_csv_with_plain_names() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (o, out) = run_gain(
        d,
        "name = \"Gain\"\nstop_time = 0.2\nstep = 0.1",
        "u = 2.0",
        &["--cross-check-csv", "--no-plots"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(out.join("Gain_out.csv")).unwrap();
    assert!(text.starts_with("time,y\n0.0,4.0\n0.1,4.0\n"), "{text}");
}

/// A bare `harness run` names --builtin; help texts.
#[test]
fn a_bare_run_names_the_builtin_option_and_every_argument_has_help() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = harness(&["run"], d);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(
        err.contains("--builtin") && err.contains("list-builtins"),
        "{err}"
    );
    for cmd in [
        &["run", "--help"][..],
        &["plot", "--help"],
        &["export-ssp", "--help"],
        &["demo", "--help"],
    ] {
        let o = harness(cmd, d);
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{cmd:?}");
        // clap prints an argument without help text as a bare name line.
        for line in text
            .lines()
            .filter(|l| l.starts_with("  ") && !l.trim().is_empty())
        {
            let l = line.trim();
            if l.starts_with('-') || l.starts_with('<') || l.starts_with('[') {
                assert!(
                    l.split_whitespace().count() > 1,
                    "{cmd:?}: no help for {l:?}\n{text}"
                );
            }
        }
    }
    let o = harness(&["demo", "--help"], d);
    assert!(String::from_utf8_lossy(&o.stdout).contains("980 runs"));
}

/// Every report carries its provenance; FL runs show no
/// weight norms and no weights plot; the peak torque says where it is from.
#[test]
fn reports_carry_provenance_and_fl_runs_show_no_weights() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("fl");
    let o = harness(
        &[
            "-q",
            "run",
            "--builtin",
            "example1-fl",
            "--stop",
            "6",
            "--set",
            "controller.K1=5",
            "--out",
            out.to_str().unwrap(),
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let text = harness::builtin::get("example1-fl").unwrap();
    for needle in [
        "## Provenance".to_string(),
        format!(
            "SHA-256 {}",
            cosim_engine::scenario::sha256_hex(text.as_bytes())
        ),
        "--stop 6 --set controller.K1=5".to_string(),
        "| plant | wmr_plant | `{".to_string(),
        "glibc 2.17".to_string(),
        harness::report::COMMIT.to_string(),
        "no learned weights".to_string(),
        "max abs torque (recorded rows) [N·m]".to_string(),
    ] {
        assert!(report.contains(&needle), "{needle} missing:\n{report}");
    }
    assert!(!report.contains("W_norm ="), "{report}");
    assert!(
        !out.join("weights.png").exists(),
        "FL has no weights to plot"
    );
    assert!(out.join("torques.png").exists());
}

/// `harness plot --var … --vs …` plots chosen
/// variables of any results file; errors name the file and the columns.
#[test]
fn plot_draws_chosen_variables_and_names_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("run");
    let o = harness(
        &[
            "-q",
            "run",
            "--builtin",
            "example1-nn",
            "--stop",
            "3",
            "--out",
            out.to_str().unwrap(),
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["errors.png", "error-components.png", "weights.svg"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let csv = out.join("results.csv");
    let p = d.join("plots");
    let o = harness(
        &[
            "plot",
            csv.to_str().unwrap(),
            "--var",
            "y_P",
            "--vs",
            "plant.x_P",
            "--out",
            p.to_str().unwrap(),
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(p.join("plot-y_P.png").is_file());
    let svg = std::fs::read_to_string(p.join("plot-y_P.svg")).unwrap();
    assert!(
        svg.contains("plant.y_P") && svg.contains("plant.x_P [m]"),
        "labels"
    );
    let o = harness(
        &[
            "plot",
            csv.to_str().unwrap(),
            "--var",
            "pos_error",
            "--log",
            "--out",
            p.to_str().unwrap(),
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(p.join("plot-pos_error.svg"))
        .unwrap()
        .contains("log scale"));
    let o = harness(&["plot", csv.to_str().unwrap(), "--var", "nope"], d);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    assert!(
        err.contains("results.csv")
            && err.contains("no recorded column \"nope\"")
            && err.contains("plant.x_P"),
        "{err}"
    );
}
