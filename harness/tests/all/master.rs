//! The master on our packaged FMUs and on third-party FMUs built here:
//! the paper's examples, wiring with name mapping, and every error path the
//! master issue lists.

use crate::support;

use cosim_engine::Results;
use cosim_engine::{MetricsSpec, Overrides, Scenario};
use harness::metrics::Metrics;
use support::*;

fn builtin(name: &str) -> Scenario {
    builtin_with(name, &Overrides::default())
}

fn final_error(r: &Results) -> Metrics {
    let spec = MetricsSpec {
        error: "controller.pos_error".into(),
        torques: vec!["controller.tau_R".into(), "controller.tau_L".into()],
        finals: vec![],
    };
    Metrics::compute(r, &spec).unwrap()
}

#[test]
fn builtin_examples_nn_tracks_and_fl_is_five_times_worse() {
    for ex in ["example1", "example2"] {
        let dir = tempfile::tempdir().unwrap();
        let nn = final_error(&run_in(dir.path(), builtin(&format!("{ex}-nn"))).unwrap());
        let fl = final_error(&run_in(dir.path(), builtin(&format!("{ex}-fl"))).unwrap());
        eprintln!("{ex}: NN {nn:?}\n{ex}: FL {fl:?}");
        assert!(
            nn.final_error < 0.05,
            "{ex} NN final error {}",
            nn.final_error
        );
        assert!(
            fl.final_error >= 5.0 * nn.final_error,
            "{ex}: FL {} vs NN {}",
            fl.final_error,
            nn.final_error
        );
    }
}

#[test]
fn a_third_party_fmu_in_the_loop_with_name_mapping() {
    // A torque amplifier with k = 1 between controller and plant: the same
    // run, bit for bit, through explicit, renamed connections.
    let dir = tempfile::tempdir().unwrap();
    let gain = gain_fmu(dir.path(), "gain", &Gain::default());
    let plant = our_fmu("wmr_plant");
    let ctrl = our_fmu("wmr_controller");
    let text = format!(
        r#"
        stop_time = 2.0
        step = 0.001
        auto_connect = true
        connections = ["controller.tau_R -> amp.u", "amp.y -> plant.tau_R"]
        [[instance]]
        name = "plant"
        fmu = "{}"
        [[instance]]
        name = "controller"
        fmu = "{}"
        [[instance]]
        name = "amp"
        fmu = "{}"
        parameters = {{ k = 1 }}
        "#,
        plant.display(),
        ctrl.display(),
        gain.display()
    );
    let s = Scenario::parse(&text, "swap", Some(dir.path()), &Overrides::default()).unwrap();
    let with_amp = run_in(dir.path(), s).unwrap();
    let ov = Overrides {
        stop_time: Some(2.0),
        ..Default::default()
    };
    let direct = run_in(dir.path(), builtin_with("example1-nn", &ov)).unwrap();
    assert_eq!(with_amp.column("plant.x_P"), direct.column("plant.x_P"));
    assert_eq!(with_amp.column("amp.y"), direct.column("controller.tau_R"));
}

#[test]
fn inspect_works_on_a_third_party_fmu() {
    let dir = tempfile::tempdir().unwrap();
    let gain = gain_fmu(dir.path(), "gain", &Gain::default());
    let out = harness(&["inspect", gain.to_str().unwrap()], dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("model      Gain") && text.contains("fail_time"),
        "{text}"
    );
    assert!(text.contains("y                      <- u"), "{text}");
    // y's unit comes from its declared type.
    let y = text.lines().find(|l| l.starts_with("y ")).unwrap();
    assert!(y.contains("N.m"), "{y}");
}

/// `inspect` lists the enumeration items users can name: FMI 3.0 (our
/// controller) and FMI 2.0 (the gain's TypeDefinitions).
#[test]
fn inspect_lists_the_enumeration_items() {
    let dir = tempfile::tempdir().unwrap();
    let inspect = |fmu: &std::path::Path| {
        let out = harness(&["inspect", fmu.to_str().unwrap()], dir.path());
        assert!(out.status.success(), "{}", stderr(&out));
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let text = inspect(&our_fmu("fmi3/wmr_controller"));
    assert!(text.contains("enumeration items"), "{text}");
    // The states as fmi3GetNumberOfContinuousStates counts them: the
    // arrays' elements, (n_hidden + 1)·2 + 5·n_hidden at n_hidden = 10.
    assert!(text.contains(": 72 states,"), "{text}");
    // Arrays are one row each, with their shape and FMI 3.0 type.
    assert!(
        text.lines()
            .any(|l| l.starts_with("W_hat[") && l.contains(" Float64 ")),
        "{text}"
    );
    assert!(!text.contains("W_hat[1,1]"), "{text}");
    assert!(
        text.contains("law                    neuralNetwork = 0, feedbackLinearization = 1"),
        "{text}"
    );
    assert!(
        text.contains("trajectory             line = 0, circle = 1, external = 2"),
        "{text}"
    );
    let text = inspect(&gain_fmu(dir.path(), "gain", &Gain::default()));
    assert!(
        text.contains("scale                  single = 1, double = 2"),
        "{text}"
    );
}

fn one_gain(
    dir: &std::path::Path,
    fmu: &std::path::Path,
    extra: &str,
    params: &str,
) -> std::path::PathBuf {
    scenario(
        dir,
        "s.toml",
        &format!(
            "stop_time = 2.0\nstep = 0.01\n{extra}\n[[instance]]\nname = \"g\"\nfmu = \"{}\"\nparameters = {{ {params} }}\n",
            fmu.display()
        ),
    )
}

fn expect_failure(args: &[&str], dir: &std::path::Path, code: i32, needles: &[&str]) {
    let out = harness(args, dir);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(code), "{err}");
    for n in needles {
        assert!(err.contains(n), "stderr should mention {n:?}:\n{err}");
    }
}

#[test]
fn missing_files_and_broken_archives_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    expect_failure(
        &["run", "nope.toml"],
        d,
        1,
        &["cannot read scenario nope.toml"],
    );
    let s = one_gain(d, &d.join("absent.fmu"), "", "");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["absent.fmu", "does not exist"],
    );
    let no_md = gain_fmu(
        d,
        "nomd",
        &Gain {
            no_description: true,
            ..Default::default()
        },
    );
    let s = one_gain(d, &no_md, "", "");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["no modelDescription.xml"],
    );
    let no_bin = gain_fmu(
        d,
        "nobin",
        &Gain {
            no_binary: true,
            ..Default::default()
        },
    );
    let s = one_gain(d, &no_bin, "", "");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["no binary for this platform", "binaries/linux64/gain.so"],
    );
    std::fs::write(d.join("trunc.fmu"), b"PK\x03\x04 truncated").unwrap();
    let s = one_gain(d, &d.join("trunc.fmu"), "", "");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["not a valid zip archive"],
    );
}

#[test]
fn wrong_guid_and_missing_symbol_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bad = gain_fmu(
        d,
        "badguid",
        &Gain {
            binary_guid: Some("{another-build}"),
            ..Default::default()
        },
    );
    let s = one_gain(d, &bad, "", "");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &[
            "fmi2Instantiate failed",
            "wrong GUID {3rd-party-gain-0001}, expected {another-build}",
        ],
    );
    let nostep = gain_fmu(
        d,
        "nostep",
        &Gain {
            omit_do_step: true,
            ..Default::default()
        },
    );
    let s = one_gain(d, &nostep, "", "");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["does not export fmi2DoStep"],
    );
}

#[test]
fn wiring_errors_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    let two = |conn: &str| {
        scenario(
            d,
            "two.toml",
            &format!(
                "stop_time = 1.0\nstep = 0.01\nconnections = [{conn}]\n[[instance]]\nname = \"a\"\nfmu = \"{0}\"\n[[instance]]\nname = \"b\"\nfmu = \"{0}\"\n",
                g.display()
            ),
        )
    };
    let s = two("\"a.yy -> b.u\"");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["a.yy", "has no variable \"yy\""],
    );
    let s = two("\"a.u -> b.u\"");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["connection a.u -> b.u: u has causality=\"input\", not an output"],
    );
    // Two gains feeding each other: an algebraic loop, solved (y = 0 is
    // its fixed point), named in the log.
    let s = two("\"a.y -> b.u\", \"b.y -> a.u\"");
    let out = harness(&["run", s.to_str().unwrap(), "--no-plots"], d);
    let log = format!("{}{}", String::from_utf8_lossy(&out.stdout), stderr(&out));
    assert!(out.status.success(), "{log}");
    assert!(
        log.contains("algebraic loop a.y, b.y (torn at a.y)"),
        "{log}"
    );
    let s = two("\"a.y -> b.k\"");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["k has causality=\"parameter\", not an input"],
    );
    // Units: the plant's wheel speed (rad/s) cannot drive a torque input (N.m).
    let s = scenario(
        d,
        "units.toml",
        &format!(
            "stop_time = 1.0\nstep = 0.01\nconnections = [\"p.dphi_R -> a.u\"]\n[[instance]]\nname = \"p\"\nfmu = \"{}\"\n[[instance]]\nname = \"a\"\nfmu = \"{}\"\n",
            our_fmu("wmr_plant").display(),
            g.display()
        ),
    );
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["unit \"rad/s\" does not match \"N.m\""],
    );
    let s = one_gain(d, &g, "", "kk = 1");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["parameter g.kk", "no variable \"kk\""],
    );
    let s = one_gain(d, &g, "", "mode = 0.5");
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["parameter g.mode", "does not fit its type Integer"],
    );
    // A unit that comes from a declared type is checked too: the gain's y
    // is N.m through its TypeDefinitions only.
    let s = scenario(
        d,
        "declared.toml",
        &format!(
            "stop_time = 1.0\nstep = 0.01\nconnections = [\"a.y -> c.x_D_in\"]\n[[instance]]\nname = \"a\"\nfmu = \"{}\"\n[[instance]]\nname = \"c\"\nfmu = \"{}\"\n",
            g.display(),
            our_fmu("wmr_controller").display()
        ),
    );
    expect_failure(
        &["run", s.to_str().unwrap()],
        d,
        1,
        &["unit \"N.m\" does not match \"m\""],
    );
}

/// A third-party FMI 2.0 Enumeration (the gain's `scale`, items from its
/// TypeDefinitions) is set by item name or number; other values are refused
/// with the items listed.
#[test]
fn an_fmi2_enumeration_is_set_by_item_name() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    let y_with = |scale: &str| {
        let s = one_gain(d, &g, "", &format!("u = 1.5, scale = {scale}"));
        let out = d.join(format!("out-{}", scale.replace('"', "")));
        let o = harness(
            &[
                "run",
                s.to_str().unwrap(),
                "--no-plots",
                "-q",
                "--out",
                out.to_str().unwrap(),
            ],
            d,
        );
        assert!(o.status.success(), "{scale}: {}", stderr(&o));
        let r = Results::read(&out.join("results.csv")).unwrap();
        *r.column("g.y").unwrap().last().unwrap()
    };
    assert_eq!(y_with("\"single\""), 3.0);
    assert_eq!(y_with("\"double\""), 6.0);
    assert_eq!(y_with("2"), 6.0);
    for (bad, why) in [("\"triple\"", "names no item"), ("3", "is no item")] {
        let s = one_gain(d, &g, "", &format!("scale = {bad}"));
        expect_failure(
            &["run", s.to_str().unwrap()],
            d,
            1,
            &[
                "parameter g.scale",
                why,
                "its items are single = 1, double = 2",
            ],
        );
    }
}

/// Integers as users write them: an integral float is an Integer.
#[test]
fn an_integral_float_sets_an_integer() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    let s = one_gain(d, &g, "", "mode = 0.0");
    let o = harness(&["run", s.to_str().unwrap(), "--no-plots"], d);
    assert!(o.status.success(), "{}", stderr(&o));
    for bad in ["mode=1e10", "mode=-0.25", "mode=nan"] {
        let s = one_gain(d, &g, "", "");
        let o = harness(
            &[
                "run",
                s.to_str().unwrap(),
                "--no-plots",
                "--set",
                &format!("g.{bad}"),
            ],
            d,
        );
        assert!(!o.status.success(), "{bad}");
        assert!(
            stderr(&o).contains("does not fit its type Integer"),
            "{bad}: {}",
            stderr(&o)
        );
    }
}

/// After fmi2Fatal the standard allows no call on the instance at all, not
/// even fmi2Terminate or fmi2FreeInstance. The gain FMU (mode 3) writes
/// every call that reaches it after its fatal step to `$GAIN_AFTER_FATAL`.
#[test]
fn no_call_reaches_an_instance_after_it_returned_fatal() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    let s = one_gain(d, &g, "", "mode = 3, u = 1.5");
    let log = d.join("after-fatal.txt");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(["run", s.to_str().unwrap(), "--out"])
        .arg(d.join("out"))
        .arg("--no-plots")
        .env("GAIN_AFTER_FATAL", &log)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", support::stderr(&o));
    assert!(
        support::stderr(&o).contains("returned fatal"),
        "{}",
        support::stderr(&o)
    );
    assert!(
        !log.exists(),
        "calls after fmi2Fatal: {}",
        std::fs::read_to_string(&log).unwrap_or_default()
    );
}

#[test]
fn an_fmu_failing_at_one_second_stops_the_run_cleanly_keeping_rows_to_one_second() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    // The message names the last row kept (mode 2's NaN output at t = 1 is
    // not recorded: the rows end at 0.99).
    for (mode, needle, kept) in [
        (1, "returned error", "results up to t = 1 kept"),
        (
            2,
            "non-finite output g.y = NaN",
            "results up to t = 0.99 kept",
        ),
        (3, "returned fatal", "results up to t = 1 kept"),
    ] {
        let s = one_gain(d, &g, "", &format!("mode = {mode}, u = 1.5"));
        let out_dir = d.join(format!("out{mode}"));
        expect_failure(
            &[
                "run",
                s.to_str().unwrap(),
                "--out",
                out_dir.to_str().unwrap(),
                "--no-plots",
            ],
            d,
            3,
            &["instance g failed", "at t = 1", needle, kept],
        );
        let r = Results::read(&out_dir.join("results.csv")).unwrap();
        let last = *r.time().last().unwrap();
        let expected_last = if mode == 2 { 0.99 } else { 1.0 };
        assert!(
            (last - expected_last).abs() < 1e-9,
            "mode {mode}: last row at {last}"
        );
        assert!(r.column("g.y").unwrap().iter().all(|y| *y == 3.0));
        if mode == 1 {
            let err = stderr(&harness(
                &[
                    "run",
                    s.to_str().unwrap(),
                    "--no-plots",
                    "--out",
                    out_dir.to_str().unwrap(),
                ],
                d,
            ));
            assert!(
                err.contains("step at t = 1 failed on purpose (mode 1, fail_time 1)"),
                "FMU log with its format arguments: {err}"
            );
        }
    }
}

#[test]
fn cli_run_list_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = harness(&["list-builtins"], d);
    let text = String::from_utf8_lossy(&out.stdout);
    for n in ["example1-nn", "example1-fl", "example2-nn", "example2-fl"] {
        assert!(text.contains(n), "{text}");
    }
    let o = d.join("run");
    let out = harness(
        &[
            "run",
            "--builtin",
            "example2-fl",
            "--stop",
            "6",
            "--set",
            "controller.K1=5",
            "--out",
            o.to_str().unwrap(),
            "-q",
        ],
        d,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    for f in [
        "results.csv",
        "report.md",
        "trajectory.png",
        "trajectory.svg",
        "errors.png",
        "torques.png",
        "index.html",
    ] {
        assert!(o.join(f).is_file(), "{f} missing");
    }
    // The FL law learns no weights: no weights plot.
    assert!(!o.join("weights.svg").exists());
    let r = Results::read(&o.join("results.csv")).unwrap();
    assert!((r.time().last().unwrap() - 6.0).abs() < 1e-12);
    let out = harness(
        &[
            "plot",
            o.join("results.csv").to_str().unwrap(),
            "--out",
            d.join("p").to_str().unwrap(),
        ],
        d,
    );
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(d.join("p/errors.png").is_file());
    let out = harness(&["run", "--builtin", "example9"], d);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("no built-in scenario \"example9\""));
}

/// Regression: `--set` on a connected input was applied, then overwritten
/// by the first exchange, while the report's provenance listed it. Now it
/// is refused, naming the connection (the same for a scenario's own
/// `parameters`).
#[test]
fn a_value_for_a_connected_input_is_refused_naming_the_connection() {
    let dir = tempfile::tempdir().unwrap();
    expect_failure(
        &[
            "run",
            "--builtin",
            "example1-nn",
            "--stop",
            "0.1",
            "--set",
            "plant.tau_R=1.0",
        ],
        dir.path(),
        1,
        &[
            "parameter plant.tau_R",
            "controller.tau_R -> plant.tau_R",
            "overwritten at the first exchange",
        ],
    );
    assert!(!dir.path().join("results").exists(), "nothing was run");
}

/// Regression: options that change nothing said nothing. `--solver` on a
/// scenario with nothing to integrate, and a stop time that is not a
/// multiple of the step, get a line in the log; a step that would write a
/// results file of terabytes is refused unless `--record-interval` thins it.
#[test]
fn options_that_change_nothing_are_said_and_absurd_outputs_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = harness(
        &[
            "run",
            "--builtin",
            "example1-fl",
            "--stop",
            "0.1",
            "--solver",
            "tsit45",
            "--rtol",
            "1e-9",
            "--no-plots",
            "--out",
            d.join("a").to_str().unwrap(),
        ],
        d,
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(
        err.contains("solver tsit45, rtol 1e-9 change nothing"),
        "{err}"
    );
    let out = harness(
        &[
            "run",
            "--builtin",
            "example1-fl",
            "--stop",
            "0.1005",
            "--no-plots",
            "--out",
            d.join("b").to_str().unwrap(),
        ],
        d,
    );
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("the last step is shorter"), "{err}");
    expect_failure(
        &[
            "run",
            "--builtin",
            "example1-fl",
            "--step",
            "1e-9",
            "--record-interval",
            "1e-9",
            "--out",
            d.join("c").to_str().unwrap(),
        ],
        d,
        1,
        &["GB of results", "--record-interval"],
    );
    assert!(!d.join("c").join("results.csv").exists());
}
