//! Sweeps: run order, grid forms, Monte-Carlo reproducibility, parallel
//! runs equal to one-by-one runs, and clear errors.

mod support;

use std::sync::atomic::AtomicU64;

use cosim_engine::scenario::Value;
use harness::sweep::Sweep;
use support::{gain_fmu, scenario, Gain};

fn sweep(extra: &str) -> Result<Sweep, String> {
    std::env::set_var(
        "WMR_FMU_DIR",
        support::our_fmu("wmr_plant").parent().unwrap(),
    );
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
    ] {
        let e = sweep(extra).unwrap_err();
        assert!(e.contains(needle), "{e:?} should mention {needle:?}");
    }
    let e = Sweep::parse("name = \"x\"\nbase = \"builtin:nope\"\n", "t", None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no built-in scenario \"nope\""), "{e}");
}

/// Issue 15 items 4 and 5: the findings judge every grid point by final
/// error, max error after the transient and peak torque (a heat map each,
/// with a colour bar and unit), say when the onset is at the grid's edge,
/// and give failed runs' causes in plain words.
#[test]
fn findings_have_three_criteria_edges_and_plain_failure_causes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    scenario(
        d,
        "gain.toml",
        &format!(
            "stop_time = 8.0\nstep = 0.1\n[[instance]]\nname = \"g\"\nfmu = \"{}\"\nparameters = {{ u = 1.0 }}\n\
             [metrics]\nerror = \"g.y\"\ntorques = [\"g.y\"]\n",
            g.display()
        ),
    );
    let file = scenario(
        d,
        "sweep.toml",
        "name = \"gains\"\nbase = \"gain.toml\"\n[grid]\n\"g.mode\" = [0, 1]\n\"g.k\" = [1.0, 2.0, 3.0]\n\
         [heatmap]\nx = \"g.k\"\ny = \"g.mode\"\nthreshold = 0.1\n",
    );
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
        assert!(svg.contains("(log)"), "{stem}: no colour bar");
    }
    assert!(std::fs::read_to_string(out.join("heatmap-peak-torque.svg"))
        .unwrap()
        .contains("[N·m]"));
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
