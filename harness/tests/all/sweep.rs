//! Sweeps: run order, grid forms, Monte-Carlo reproducibility, parallel
//! runs equal to one-by-one runs, and clear errors.

use crate::support;

use std::sync::atomic::AtomicU64;

use cosim_engine::Value;
use harness::sweep::Sweep;
use support::{gain_fmu, scenario, Gain};

fn sweep(extra: &str) -> Result<Sweep, String> {
    let text = format!("name = \"t\"\nbase = \"builtin:example1-nn\"\nstop_time = 1.0\n{extra}");
    Sweep::parse(&text, "t.toml", None).map_err(|e| format!("{e:#}"))
}

#[test]
fn runs_are_the_grid_in_order_with_reproducible_samples() {
    let s = sweep(
        "[grid]\n\"controller.law\" = [0, 1]\n\"plant.slip_scale\" = { from = 0.0, to = 1.0, steps = 3 }\n\
         [random]\nsamples = 2\nseed = 7\n\"plant.noise_pos\" = { min = 0.0, max = 0.01 }\n",
    )
    .unwrap();
    let runs = s.runs();
    assert_eq!(runs.len(), 2 * 3 * 2);
    assert_eq!(runs[0].sets[0], ("controller.law".into(), Value::Int(0)));
    assert_eq!(
        runs[2].sets[1],
        ("plant.slip_scale".into(), Value::Float(0.5))
    );
    assert_eq!(runs[11].sets[0].1, Value::Int(1));
    assert_eq!(runs[11].sets[1].1, Value::Float(1.0));
    let noise: Vec<f64> = runs
        .iter()
        .map(|r| match r.sets[2].1 {
            Value::Float(x) => x,
            _ => panic!(),
        })
        .collect();
    assert!(noise.iter().all(|x| (0.0..0.01).contains(x)));
    assert_eq!(noise, sweep_noise_again(), "same seed, same samples");
    assert_eq!(s.header(), "run,controller.law,plant.slip_scale,plant.noise_pos,final_error,max_error_after_5s,rms_error_after_10s,max_abs_torque,final_controller.W_norm,final_controller.V_norm,status");
}

fn sweep_noise_again() -> Vec<f64> {
    sweep(
        "[grid]\n\"controller.law\" = [0, 1]\n\"plant.slip_scale\" = { from = 0.0, to = 1.0, steps = 3 }\n\
         [random]\nsamples = 2\nseed = 7\n\"plant.noise_pos\" = { min = 0.0, max = 0.01 }\n",
    )
    .unwrap()
    .runs()
    .iter()
    .map(|r| match r.sets[2].1 {
        Value::Float(x) => x,
        _ => panic!(),
    })
    .collect()
}

#[test]
fn parallel_rows_equal_one_by_one_rows_and_failures_are_rows_too() {
    let s = sweep("[grid]\n\"controller.law\" = [0, 1]\n\"plant.disturbance_scale\" = [0.0, 2.0]\n\"controller.K1\" = [6.0, 1e308]\n").unwrap();
    let rows = s.run_all(2, &AtomicU64::new(0)).unwrap();
    assert_eq!(rows.len(), 8);
    for r in &rows {
        assert_eq!(
            s.row_text(r),
            s.row_text(&s.execute(&r.run)),
            "run {}",
            r.run.index
        );
    }
    let table = s.table(&rows);
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 9);
    assert!(lines[1].ends_with(",ok"), "{}", lines[1]);
    // K1 = 1e308 makes the torques overflow: the run fails, the sweep goes on.
    assert!(
        lines[2].contains("failed:") && lines[2].contains("non-finite"),
        "{}",
        lines[2]
    );
}

#[test]
fn sweep_errors_are_clear() {
    for (extra, needle) in [
        ("[grid]\n\"nodot\" = [1]\n", "instance.variable"),
        ("[grid]\n\"plant.slip_scale\" = []\n", "non-empty list"),
        ("[grid]\n\"plant.slip_scale\" = [1.0]\n[heatmap]\nx = \"plant.slip_scale\"\ny = \"plant.zz\"\n", "heatmap axis \"plant.zz\""),
        ("bogus = 1\n", "bogus"),
        ("[random]\nsamples = 0\n", "samples"),
        (
            "[grid]\n\"controller.law\" = [0, 1]\n\"plant.slip_scale\" = [1.0]\n[heatmap]\nx = \"plant.slip_scale\"\ny = \"plant.slip_scale\"\nper = \"controller.law\"\nlabels = [\"NN\"]\n",
            "labels has 1 names for 2 values",
        ),
    ] {
        let e = sweep(extra).unwrap_err();
        assert!(e.contains(needle), "{e:?} should mention {needle:?}");
    }
    let e = Sweep::parse("name = \"x\"\nbase = \"builtin:nope\"\n", "t", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no built-in scenario \"nope\""), "{e}");
}

/// A sweep over the test gain FMU (y = k u) in `d`: `stop` seconds with
/// input `u`, g.mode × g.k = 1, 2, 3 with the heat map over them; the sweep
/// file's path.
fn gain_sweep(d: &std::path::Path, stop: f64, u: f64, modes: &str) -> std::path::PathBuf {
    let g = gain_fmu(d, "gain", &Gain::default());
    scenario(
        d,
        "gain.toml",
        &format!(
            "stop_time = {stop:?}\nstep = 0.1\n[[instance]]\nname = \"g\"\nfmu = \"{}\"\nparameters = {{ u = {u:?} }}\n\
             [metrics]\nerror = \"g.y\"\ntorques = [\"g.y\"]\n",
            g.display()
        ),
    );
    scenario(
        d,
        "sweep.toml",
        &format!(
            "name = \"gains\"\nbase = \"gain.toml\"\n[grid]\n\"g.mode\" = {modes}\n\"g.k\" = [1.0, 2.0, 3.0]\n\
             [heatmap]\nx = \"g.k\"\ny = \"g.mode\"\nthreshold = 0.1\n"
        ),
    )
}

/// The findings judge every grid point by final
/// error, max error after the transient and peak torque (a heat map each,
/// with a colour bar and unit), say when the onset is at the grid's edge,
/// and give failed runs' causes in plain words.
#[test]
fn findings_have_three_criteria_edges_and_plain_failure_causes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = gain_sweep(d, 8.0, 1.0, "[0, 1]");
    let sw = Sweep::load(&file).unwrap();
    let rows = sw
        .run_all(2, &std::sync::atomic::AtomicU64::new(0))
        .unwrap();
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let md = sw.findings(&rows, &out).unwrap();
    for stem in ["heatmap", "heatmap-max-error", "heatmap-peak-torque"] {
        assert!(out.join(format!("{stem}.png")).is_file(), "{stem}");
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("(log scale)"), "{stem}: no colour bar");
    }
    assert!(std::fs::read_to_string(out.join("heatmap-peak-torque.svg"))
        .unwrap()
        .contains(" N·m"));
    assert!(md.contains("≤ 1 (the grid's smallest value)"), "{md}");
    assert!(
        md.contains("3 × instance g failed in fmi2DoStep at t = 1")
            && md.contains("the FMU said: step at t = 1 failed on purpose"),
        "{md}"
    );
    assert!(
        !md.contains("RunError") && !md.contains("CallError"),
        "{md}"
    );
}

/// Regression: a misspelt grid key failed every run, the sweep exited 0
/// and the findings said "above 0.1 m at 0 of 4 grid points". Now the
/// grid is checked before the first run, as `run` checks a scenario.
#[test]
fn a_misspelt_grid_key_or_a_wrong_value_is_refused_before_any_run() {
    for (grid, needle) in [
        ("\"controller.K1x\" = [1.0, 2.0]", "has no variable \"K1x\""),
        (
            "\"controller.K1\" = [1.0, \"fast\"]",
            "grid controller.K1 = fast",
        ),
        ("\"robot.K1\" = [1.0]", "robot"),
    ] {
        let s = sweep(&format!("[grid]\n{grid}\n")).unwrap();
        let done = AtomicU64::new(0);
        let e = format!("{:#}", s.run_all(2, &done).unwrap_err());
        assert!(e.contains(needle), "{e} should mention {needle}");
        assert!(
            !e.contains("Some(") && !e.contains("Float("),
            "Debug text: {e}"
        );
        assert_eq!(
            done.load(std::sync::atomic::Ordering::Relaxed),
            0,
            "no run started"
        );
    }
}

/// Regression: runs that fail (here: an output that turns NaN) were left
/// out of the maps and the counts, so a sweep of failures read as good
/// tracking. They count as lost tracking in every finding, are marked on
/// the heat maps, and `harness sweep` exits 3.
#[test]
fn failed_and_diverging_runs_count_as_lost_and_the_sweep_exits_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = gain_sweep(d, 3.0, 0.01, "[0, 2]");
    let sw = Sweep::load(&file).unwrap();
    let rows = sw.run_all(2, &AtomicU64::new(0)).unwrap();
    assert_eq!(rows.iter().filter(|r| r.outcome.is_err()).count(), 3);
    let out = d.join("maps");
    std::fs::create_dir_all(&out).unwrap();
    let md = sw.findings(&rows, &out).unwrap();
    assert!(
        md.contains("above 0.1 m or failed at 3 of 6 grid points (3 of them with failed runs"),
        "{md}"
    );
    assert!(
        md.contains("| 2 | ≤ 1 (the grid's smallest value) | 1 of its runs failed |"),
        "{md}"
    );
    let svg = std::fs::read_to_string(out.join("heatmap.svg")).unwrap();
    assert!(
        svg.contains("1 failed") && svg.contains("runs failed (3)"),
        "no legend"
    );
    let o = support::harness(
        &[
            "sweep",
            file.to_str().unwrap(),
            "--out",
            d.join("cli").to_str().unwrap(),
        ],
        d,
    );
    assert_eq!(o.status.code(), Some(3), "{}", support::stderr(&o));
    assert!(
        support::stderr(&o).contains("3 of 6 runs failed"),
        "{}",
        support::stderr(&o)
    );
    let csv = std::fs::read_to_string(d.join("cli/sweep.csv")).unwrap();
    assert_eq!(
        csv.lines().filter(|l| l.contains("failed:")).count(),
        3,
        "{csv}"
    );
}

/// The FL law has no learning weights: its rows leave the weight norms
/// empty instead of printing the constant initial norms.
#[test]
fn fl_runs_report_no_weight_norms() {
    let s = sweep("[grid]\n\"controller.law\" = [0, 1]\n").unwrap();
    let rows = s.run_all(2, &AtomicU64::new(0)).unwrap();
    let nn = s.row_text(&rows[0]);
    let fl = s.row_text(&rows[1]);
    assert!(nn.ends_with(",ok") && fl.ends_with(",ok"), "{nn}\n{fl}");
    let fields = |r: &str| r.split(',').map(String::from).collect::<Vec<_>>();
    let (nn, fl) = (fields(&nn), fields(&fl));
    let n = nn.len();
    assert!(nn[n - 3].parse::<f64>().is_ok() && nn[n - 2].parse::<f64>().is_ok());
    assert_eq!((fl[n - 3].as_str(), fl[n - 2].as_str()), ("", ""));
}

#[test]
fn colour_bar_ticks_differ_and_carry_the_unit() {
    // A narrow range: 0.0631 … 0.0634 m.
    let ticks = harness::plot::bar_ticks(0.0631f64.log10(), 0.0634f64.log10(), "m");
    let labels: Vec<&str> = ticks.iter().map(|(_, l)| l.as_str()).collect();
    assert!(labels.len() >= 2, "{labels:?}");
    assert!(labels.windows(2).all(|w| w[0] != w[1]), "{labels:?}");
    assert!(labels.iter().all(|l| l.ends_with(" m")), "{labels:?}");
    let wide = harness::plot::bar_ticks(-3.0, 2.0, "N·m");
    assert_eq!(wide.len(), 5);
    assert!(wide.windows(2).all(|w| w[0].1 != w[1].1), "{wide:?}");
}
