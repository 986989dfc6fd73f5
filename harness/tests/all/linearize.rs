//! `harness linearize`: the plant at rest against docs/model.md §2–3
//! linearized by hand, the closed loop's directional-derivative matrices
//! against central differences, and the refusals.

use std::path::Path;

/// A matrix file of `linearize`: column names, row names, values.
fn matrix(path: &Path) -> (Vec<String>, Vec<String>, Vec<Vec<f64>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let cols: Vec<String> = r
        .headers()
        .unwrap()
        .iter()
        .skip(1)
        .map(String::from)
        .collect();
    let (mut names, mut rows) = (Vec::new(), Vec::new());
    for rec in r.records() {
        let rec = rec.unwrap();
        names.push(rec[0].to_string());
        rows.push(rec.iter().skip(1).map(|v| v.parse().unwrap()).collect());
    }
    (cols, names, rows)
}

fn linearize(scenario: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    let (s, o) = (scenario.to_str().unwrap(), out.to_str().unwrap());
    let args = [&["linearize", s, "--out", o][..], extra].concat();
    crate::support::harness(&args, out.parent().unwrap())
}

fn scenarios() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/model-exchange")
}

/// At rest (θ = θ0 = 0.1 rad, wheels still, no slip): ẋ_M = r/2 cos θ
/// (v_R + v_L) + cos θ (γ̇_R + γ̇_L)/2 − sin θ η̇, the same with sin/cos
/// for ẏ_M, θ̇ = r/(2b) (v_R − v_L) + (γ̇_R − γ̇_L)/(2b), and M v̇ = τ −
/// τ_d: B v and Cη vanish with ω and η̇ (§3). Exact to rounding, and the
/// differences agree to their own error.
#[test]
fn the_plant_at_rest_is_docs_model_md_linearized_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = scenarios().join("plant-at-rest.toml");
    for (extra, tol) in [(&[][..], 1e-12), (&["--differences"][..], 1e-8)] {
        let out = dir.path().join(format!("lin{}", extra.len()));
        let o = linearize(&scenario, &out, &[&["--at", "0.5"][..], extra].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            stdout.contains(if extra.is_empty() {
                "by directional derivatives"
            } else {
                "by central differences"
            }),
            "{stdout}"
        );
        let (states, rows, a) = matrix(&out.join("A.csv"));
        assert_eq!(
            states,
            [
                "plant.x_M",
                "plant.y_M",
                "plant.theta",
                "plant.dphi_R",
                "plant.dphi_L"
            ]
        );
        assert_eq!(rows, states);
        let (inputs, _, b) = matrix(&out.join("B.csv"));
        assert_eq!(
            inputs,
            [
                "plant.tau_R",
                "plant.tau_L",
                "plant.ext_slip_R",
                "plant.ext_slip_L",
                "plant.ext_slip_lat",
                "plant.ext_tau_d_R",
                "plant.ext_tau_d_L"
            ]
        );
        let (r, half_b, th) = (0.15_f64, 0.3_f64, 0.1_f64);
        let (s, c) = th.sin_cos();
        let (m11, m12) = (0.5275_f64, -0.225_f64);
        let det = m11 * m11 - m12 * m12;
        let (i11, i12) = (m11 / det, -m12 / det);
        let q = r / (2.0 * half_b);
        let a_hand = [
            [0.0, 0.0, 0.0, r / 2.0 * c, r / 2.0 * c],
            [0.0, 0.0, 0.0, r / 2.0 * s, r / 2.0 * s],
            [0.0, 0.0, 0.0, q, -q],
            [0.0; 5],
            [0.0; 5],
        ];
        let g = 1.0 / (2.0 * half_b);
        let b_hand = [
            [0.0, 0.0, c / 2.0, c / 2.0, -s, 0.0, 0.0],
            [0.0, 0.0, s / 2.0, s / 2.0, c, 0.0, 0.0],
            [0.0, 0.0, g, -g, 0.0, 0.0, 0.0],
            [i11, i12, 0.0, 0.0, 0.0, -i11, -i12],
            [i12, i11, 0.0, 0.0, 0.0, -i12, -i11],
        ];
        for i in 0..5 {
            for j in 0..5 {
                assert!(
                    (a[i][j] - a_hand[i][j]).abs() <= tol,
                    "A[{i}][{j}] = {} by hand {}",
                    a[i][j],
                    a_hand[i][j]
                );
            }
            for j in 0..7 {
                assert!(
                    (b[i][j] - b_hand[i][j]).abs() <= tol * 10.0,
                    "B[{i}][{j}] = {} by hand {}",
                    b[i][j],
                    b_hand[i][j]
                );
            }
        }
        // The outputs: x_M is its state, dx_M its rate (the first row of A
        // and B), x_P = x_M + C cos θ.
        let (_, outputs, cm) = matrix(&out.join("C.csv"));
        let (_, _, dm) = matrix(&out.join("D.csv"));
        let at = |n: &str| outputs.iter().position(|o| o == n).unwrap();
        for (j, want) in [1.0, 0.0, 0.0, 0.0, 0.0].into_iter().enumerate() {
            assert!((cm[at("plant.x_M")][j] - want).abs() <= tol);
        }
        for j in 0..5 {
            assert!((cm[at("plant.dx_M")][j] - a_hand[0][j]).abs() <= tol);
        }
        assert!((cm[at("plant.x_P")][2] + 0.5 * s).abs() <= tol);
        assert!((dm[at("plant.slip_lat")][4] - 1.0).abs() <= tol);
        // At rest every eigenvalue of A is zero.
        let json = std::fs::read_to_string(out.join("linearization.json")).unwrap();
        assert!(json.contains("\"eigenvalues\""), "{json}");
    }
}

/// The closed loop in one group (77 states; the controller's torques into
/// the plant and the measurements back, eliminated): A, B, C, D from the
/// directional derivatives equal central differences; the free inputs are
/// the plant's external slip and disturbance and the controller's external
/// target; A is stable there.
#[test]
fn the_closed_loop_linearization_equals_central_differences() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = scenarios().join("example1-me.toml");
    let (exact, fd) = (dir.path().join("exact"), dir.path().join("fd"));
    for (out, extra) in [(&exact, &[][..]), (&fd, &["--differences"][..])] {
        let o = linearize(&scenario, out, &[&["--at", "1.5"][..], extra].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut worst = 0.0_f64;
    for file in ["A.csv", "B.csv", "C.csv", "D.csv"] {
        let (cols, rows, e) = matrix(&exact.join(file));
        let (cols2, rows2, f) = matrix(&fd.join(file));
        assert_eq!((&cols, &rows), (&cols2, &rows2), "{file}");
        let scale = e.iter().flatten().fold(1.0_f64, |m, v| m.max(v.abs()));
        for (i, (er, fr)) in e.iter().zip(&f).enumerate() {
            for (j, (x, y)) in er.iter().zip(fr).enumerate() {
                worst = worst.max((x - y).abs() / scale);
                assert!(
                    (x - y).abs() <= 1e-6 * scale,
                    "{file}[{} , {}]: {x} exact, {y} by differences",
                    rows[i],
                    cols[j]
                );
            }
        }
    }
    let (states, _, _) = matrix(&exact.join("A.csv"));
    assert_eq!(states.len(), 77);
    let (inputs, _, _) = matrix(&exact.join("B.csv"));
    // The torques are set inside the group: the plant's external slip and
    // disturbance and the controller's external target remain.
    assert_eq!(
        inputs,
        [
            "plant.ext_slip_R",
            "plant.ext_slip_L",
            "plant.ext_slip_lat",
            "plant.ext_tau_d_R",
            "plant.ext_tau_d_L",
            "controller.x_D_in",
            "controller.y_D_in",
            "controller.dx_D_in",
            "controller.dy_D_in",
            "controller.ddx_D_in",
            "controller.ddy_D_in"
        ]
    );
    // Stable there: every eigenvalue of A in the left half-plane.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(exact.join("linearization.json")).unwrap())
            .unwrap();
    assert_eq!(json["method"], "directional derivatives");
    let ev = json["eigenvalues"].as_array().expect("eigenvalues found");
    assert_eq!(ev.len(), 77);
    assert!(ev.iter().all(|z| z[0].as_f64().unwrap() < 0.0), "{ev:?}");
    // The README's figures: the slowest at −0.050, and 50 (V̂'s weights)
    // equal at −1.589.
    let re: Vec<f64> = ev.iter().map(|z| z[0].as_f64().unwrap()).collect();
    let slowest = re.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    assert!((slowest + 0.050).abs() < 5e-4, "slowest {slowest}");
    let equal = re.iter().filter(|r| (**r + 1.589).abs() < 5e-4).count();
    assert_eq!(equal, 50, "{re:?}");
    println!("closed loop at 1.5 s: worst difference {worst:.1e} of the largest entry");
}

#[test]
fn linearize_refuses_what_it_cannot_linearize() {
    let dir = tempfile::tempdir().unwrap();
    let cs = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/example1-nn.toml");
    let o = linearize(&cs, &dir.path().join("a"), &["--at", "0.1"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no Model Exchange instance"));
    let rest = scenarios().join("plant-at-rest.toml");
    let o = linearize(
        &rest,
        &dir.path().join("b"),
        &["--at", "0.1", "--group", "3"],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--group 3"));
    let o = linearize(&rest, &dir.path().join("c"), &["--at", "nan"]);
    assert_eq!(o.status.code(), Some(1));
}
