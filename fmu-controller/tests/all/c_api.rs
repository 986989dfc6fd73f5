//! The controller's exported C functions called in-process: feedthrough,
//! n_hidden before initialization, the weights in the FMU state, the h
//! guard, non-finite inputs and weights.

use fmi_export::ffi::*;
use fmu_testkit::TestInstance;
use wmr_controller::*;
use wmr_model::controller::{Controller, ControllerConfig, Law, Measurement, Target, Weights};

type Fmu = TestInstance<ControllerFmu>;

fn new() -> Fmu {
    TestInstance::new(fmu_testkit::fmi2_api!(), "controller")
}

/// A fixed measurement, the one the unit tests and the Python test use.
const MEAS: [(&str, f64); 8] = [
    ("x_M", 0.2),
    ("y_M", 0.1),
    ("theta", 0.3),
    ("dx_M", 0.4),
    ("dy_M", -0.1),
    ("dtheta", 0.2),
    ("dphi_R", 3.0),
    ("dphi_L", 2.0),
];

fn measurement() -> Measurement {
    let v = |i: usize| MEAS[i].1;
    Measurement {
        x_m: v(0),
        y_m: v(1),
        theta: v(2),
        dx_m: v(3),
        dy_m: v(4),
        dtheta: v(5),
        dphi_r: v(6),
        dphi_l: v(7),
    }
}

fn set_measurement(f: &Fmu) {
    for (n, v) in MEAS {
        f.set(n, v);
    }
}

#[test]
fn torques_are_direct_feedthrough_of_the_inputs_just_set() {
    for law in [0, 1] {
        let f = new();
        f.set_int("law", law);
        f.set("w_init_min", 0.5);
        f.set("w_init_max", 0.5);
        f.initialize();
        set_measurement(&f);
        let cfg = ControllerConfig {
            law: if law == 0 {
                Law::NeuralNetwork
            } else {
                Law::FeedbackLinearization
            },
            ..Default::default()
        };
        let w = Weights::init(10, 0.5, 0.5, 0);
        let expected = Controller::new(cfg).evaluate(0.0, &measurement(), &Target::default(), &w);
        assert_eq!(f.get("tau_R"), expected.tau[0]);
        assert_eq!(f.get("tau_L"), expected.tau[1]);
        assert_eq!(f.get("pos_error"), expected.pos_error);
        // Change one input: the torques follow at once, without a step.
        f.set("theta", 0.5);
        assert_ne!(f.get("tau_R"), expected.tau[0]);
    }
}

#[test]
fn n_hidden_is_set_before_initialization_and_fixed_after() {
    let f = new();
    f.set_int("n_hidden", 3);
    f.set_int("seed", 42);
    f.initialize();
    assert_eq!(f.try_set_int("n_hidden", 5), fmi2Status::Error);
    assert!(f
        .log
        .contains("n_hidden (vr 216, Fixed Parameter) cannot be set in state stepComplete"));
    let w = Weights::init(3, 0.0, 1.0, 42);
    assert_eq!(f.get("W_norm"), w.w.norm());
    assert_eq!(f.get("V_norm"), w.v.norm());
    assert_eq!(f.get("V_5_1"), w.v[(4, 0)]);
    assert_eq!(f.try_set_int("n_hidden", 0), fmi2Status::Error, "min is 1");
}

#[test]
fn weights_learn_and_the_fmu_state_restores_them_exactly() {
    let f = new();
    f.initialize();
    set_measurement(&f);
    let w0 = f.get("W_norm");
    for k in 0..200 {
        assert_eq!(
            f.step(k as f64 * 1e-3, 1e-3),
            fmi2Status::OK,
            "{}",
            f.log.dump()
        );
    }
    assert_ne!(f.get("W_norm"), w0, "the NN law tunes its weights");
    let (state, bytes) = f.save();
    let record = |f: &Fmu| -> Vec<f64> {
        (200..400)
            .flat_map(|k| {
                assert_eq!(f.step(k as f64 * 1e-3, 1e-3), fmi2Status::OK);
                ["tau_R", "tau_L", "W_norm", "V_norm", "W_2_1", "V_4_1"].map(|n| f.get(n))
            })
            .collect()
    };
    let first = record(&f);
    f.restore(state);
    assert_eq!(
        record(&f),
        first,
        "FMU state replays the learning bit-exactly"
    );
    let g = new();
    let (st, restored) = g.deserialize(&bytes);
    assert_eq!(st, fmi2Status::OK, "{}", g.log.dump());
    g.restore(restored);
    assert_eq!(
        record(&g),
        first,
        "serialized state too, in another instance"
    );
    f.free_state(state);
    g.free_state(restored);
    // A damaged (truncated) state is refused.
    let (st, _) = g.deserialize(&bytes[..bytes.len() - 1]);
    assert_eq!(st, fmi2Status::Error);
}

#[test]
fn the_h_singularity_is_guarded_warned_once_and_reported() {
    let f = new();
    f.set_int("trajectory", 2);
    f.initialize();
    // P's target straight ahead at exactly C: ζ = (C, 0)... then at ζ1 = 0.
    f.set("x_D_in", 0.0);
    f.set("y_D_in", 1.0);
    let tau = f.get("tau_R");
    assert!(tau.is_finite());
    assert!(f.get_bool("h_clamped"));
    for k in 0..5 {
        assert_eq!(f.step(k as f64 * 1e-3, 1e-3), fmi2Status::OK);
        assert!(f.get("tau_L").is_finite());
    }
    let warnings: Vec<_> = f
        .log
        .messages()
        .into_iter()
        .filter(|m| m.message.contains("zeta1"))
        .collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert_eq!(warnings[0].status, fmi2Status::Warning);
    f.set("x_D_in", 3.0);
    assert!(!f.get_bool("h_clamped"));
}

#[test]
fn non_finite_inputs_are_refused() {
    let f = new();
    f.initialize();
    f.set("x_M", 1.0);
    assert_eq!(f.try_set("x_M", f64::NAN), fmi2Status::Error);
    assert!(f
        .log
        .contains("refused non-finite value NaN for variable x_M"));
    assert_eq!(f.get("x_M"), 1.0);
}

#[test]
fn non_finite_weights_fail_the_step_and_keep_the_last_good_ones() {
    let f = new();
    f.set("H1", 1e308);
    f.set("H2", 1e308);
    f.initialize();
    set_measurement(&f);
    let before = (f.get("W_norm"), f.get("V_norm"), f.get("tau_R"));
    assert_eq!(f.step(0.0, 1e-3), fmi2Status::Error);
    assert!(
        f.log.contains("weights became non-finite"),
        "{}",
        f.log.dump()
    );
    assert_eq!((f.get("W_norm"), f.get("V_norm"), f.get("tau_R")), before);
    assert_eq!(
        f.step(0.0, 1e-3),
        fmi2Status::Error,
        "error state until reset"
    );
}

#[test]
fn inconsistent_weight_bounds_fail_initialization() {
    let f = new();
    f.set("w_init_min", 2.0);
    f.set("w_init_max", 1.0);
    unsafe {
        (f.api.enter_initialization_mode)(f.c);
        assert_eq!((f.api.exit_initialization_mode)(f.c), fmi2Status::Error);
    }
    assert!(
        f.log.contains("w_init_min = 2 exceeds w_init_max = 1"),
        "{}",
        f.log.dump()
    );
}

/// Regression (found by the fuzzer): fmi2DoStep with h = 1e300 and no
/// stopTime asked for 1e304 weight substeps and never returned.
#[test]
fn huge_steps_are_refused_instead_of_running_forever() {
    let f = new();
    f.initialize();
    assert_eq!(f.step(0.0, 1e300), fmi2Status::Error);
    assert!(f.log.contains("RK4 substeps"), "{}", f.log.dump());
}

// ---- Model Exchange (docs/model.md §12) ----

const NX: usize = 22 + 50;

fn row_major(w: &Weights) -> Vec<f64> {
    let mut out = Vec::new();
    for a in [&w.w, &w.v] {
        for i in 0..a.nrows() {
            for j in 0..a.ncols() {
                out.push(a[(i, j)]);
            }
        }
    }
    out
}

#[test]
fn model_exchange_states_are_the_weights_and_their_derivatives_the_tuning_law() {
    let f = TestInstance::<ControllerFmu>::new_model_exchange(
        fmu_testkit::fmi2_api!(),
        "controller-me",
    );
    set_measurement(&f);
    f.initialize();
    let init = Weights::init(10, 0.0, 1.0, 1);
    let mut x = vec![0.0; NX];
    let mut dx = vec![0.0; NX];
    unsafe {
        let mut info = fmi2EventInfo::default();
        assert_eq!(fmi2NewDiscreteStates(f.c, &mut info), fmi2Status::OK);
        assert_eq!(info.next_event_time_defined, FMI2_FALSE);
        assert_eq!(fmi2EnterContinuousTimeMode(f.c), fmi2Status::OK);
        assert_eq!(
            fmi2GetContinuousStates(f.c, x.as_mut_ptr(), NX),
            fmi2Status::OK
        );
        assert_eq!(x, row_major(&init));
        // Move the weights and the time; the derivatives follow docs/model.md §7.
        let moved: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(k, v)| v + 0.001 * k as f64)
            .collect();
        assert_eq!(
            fmi2SetContinuousStates(f.c, moved.as_ptr(), NX),
            fmi2Status::OK
        );
        assert_eq!(fmi2SetTime(f.c, 0.25), fmi2Status::OK);
        assert_eq!(fmi2GetDerivatives(f.c, dx.as_mut_ptr(), NX), fmi2Status::OK);
    }
    let c = Controller::new(ControllerConfig::default());
    let n = 10;
    let w = Weights {
        w: wmr_model::nalgebra::DMatrix::from_row_slice(n + 1, 2, &x_moved(&x)[..22]),
        v: wmr_model::nalgebra::DMatrix::from_row_slice(5, n, &x_moved(&x)[22..]),
    };
    let rate = c.weight_rate(0.25, &measurement(), &Target::default(), &w);
    assert_eq!(dx, row_major(&rate));
    assert_eq!(f.get("der(W_hat[2,1])"), rate.w[(1, 0)]);
    assert_eq!(f.get("V_hat[3,4]"), w.v[(2, 3)]);
    // The torque uses the weights the importer set.
    let mut c2 = Controller::new(ControllerConfig::default());
    let ev = c2.evaluate(0.25, &measurement(), &Target::default(), &w);
    assert_eq!(f.get("tau_R"), ev.tau[0]);
}

fn x_moved(x: &[f64]) -> Vec<f64> {
    x.iter()
        .enumerate()
        .map(|(k, v)| v + 0.001 * k as f64)
        .collect()
}

#[test]
fn n_hidden_is_fixed_in_model_exchange_with_a_reason() {
    let f = TestInstance::<ControllerFmu>::new_model_exchange(
        fmu_testkit::fmi2_api!(),
        "controller-me",
    );
    let vr = Fmu::vr("n_hidden");
    unsafe {
        assert_eq!(fmi2SetInteger(f.c, &vr, 1, &20), fmi2Status::Error);
        assert!(
            f.log
                .contains("n_hidden = 20 refused: in Model Exchange it is fixed at 10"),
            "{}",
            f.log.dump()
        );
        assert_eq!(fmi2SetInteger(f.c, &vr, 1, &10), fmi2Status::OK);
    }
    // Law 1 learns nothing: zero derivatives.
    let g = TestInstance::<ControllerFmu>::new_model_exchange(fmu_testkit::fmi2_api!(), "fl-me");
    let law = Fmu::vr("law");
    unsafe {
        assert_eq!(fmi2SetInteger(g.c, &law, 1, &1), fmi2Status::OK);
    }
    set_measurement(&g);
    g.initialize();
    let mut dx = vec![1.0; NX];
    unsafe {
        assert_eq!(fmi2GetDerivatives(g.c, dx.as_mut_ptr(), NX), fmi2Status::OK);
    }
    assert!(dx.iter().all(|&d| d == 0.0));
}

/// FNV-1a 64, the serialized state's checksum (fmi-export's snapshot.rs).
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The serialized state with the byte at `at` (inside the payload that
/// starts at `payload_at`) replaced by `to`, the length field and the
/// checksum recomputed, as an attacker would.
fn edited(bytes: &[u8], payload_at: usize, at: usize, to: &[u8]) -> Vec<u8> {
    let len_at = payload_at - 8;
    let n = u64::from_le_bytes(bytes[len_at..payload_at].try_into().unwrap()) as usize;
    let mut p = bytes[payload_at..at].to_vec();
    p.extend_from_slice(to);
    p.extend_from_slice(&bytes[at + 1..payload_at + n]);
    let mut out = bytes[..len_at].to_vec();
    out.extend_from_slice(&(p.len() as u64).to_le_bytes());
    out.extend_from_slice(&p);
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Where the payload starts: magic, version, identifier and GUID, length.
fn payload_start(bytes: &[u8]) -> usize {
    let mut at = 10;
    for _ in 0..2 {
        let n = u16::from_le_bytes(bytes[at..at + 2].try_into().unwrap()) as usize;
        at += 2 + n;
    }
    at + 8
}

/// Regression: a serialized state whose `n_hidden` was edited to 2^31 − 1
/// (checksum recomputed) was accepted, and the next output read tried to
/// allocate 32 GiB, which aborts the host process. Deserialization now runs
/// the setters' checks before anything is sized by the state.
#[test]
fn a_crafted_state_with_a_huge_n_hidden_is_refused() {
    let fmu = new();
    // Before initialization the state holds no weights: the two states of
    // n_hidden 10 and 11 differ only in n_hidden's varint (zigzag 20, 22).
    let (s10, b10) = fmu.save();
    fmu.set_int("n_hidden", 11);
    let (s11, b11) = fmu.save();
    fmu.free_state(s10);
    fmu.free_state(s11);
    assert_eq!(b10.len(), b11.len());
    let at = payload_start(&b10);
    let diff: Vec<usize> = (at..b10.len() - 8).filter(|&i| b10[i] != b11[i]).collect();
    assert_eq!(diff.len(), 1, "{diff:?}");
    assert_eq!((b10[diff[0]], b11[diff[0]]), (20, 22));
    let huge = edited(&b10, at, diff[0], &[0xfe, 0xff, 0xff, 0xff, 0x0f]);
    let (st, s) = fmu.deserialize(&huge);
    assert_eq!(st, fmi2Status::Error, "{}", fmu.log.dump());
    assert!(s.is_null());
    assert!(
        fmu.log.contains("n_hidden") && fmu.log.contains("outside [1, 1000]"),
        "{}",
        fmu.log.dump()
    );
    // The unedited bytes still load.
    let (st, s) = fmu.deserialize(&b10);
    assert_eq!(st, fmi2Status::OK, "{}", fmu.log.dump());
    fmu.free_state(s);
}

/// Regression: reading an output in Initialization Mode made weights for
/// the n_hidden of that moment; setting n_hidden afterwards left them, the
/// FMU state saved them, and deserializing the bytes just serialized
/// failed ("weight matrices do not match n_hidden").
#[test]
fn the_state_round_trips_after_n_hidden_changes_in_initialization_mode() {
    let fmu = new();
    for (k, v) in MEAS {
        fmu.set(k, v);
    }
    // SAFETY: the test's own live instance.
    unsafe {
        assert_eq!(
            (fmu.api.setup_experiment)(fmu.c, 0, 0.0, 0.0, 0, 0.0),
            fmi2Status::OK
        );
        assert_eq!((fmu.api.enter_initialization_mode)(fmu.c), fmi2Status::OK);
    }
    let _ = fmu.get("tau_R");
    let _ = fmu.get("W_norm");
    fmu.set_int("n_hidden", 20);
    let (s, bytes) = fmu.save();
    fmu.free_state(s);
    let (st, s) = fmu.deserialize(&bytes);
    assert_eq!(st, fmi2Status::OK, "{}", fmu.log.dump());
    fmu.restore(s);
    fmu.free_state(s);
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            (fmu.api.exit_initialization_mode)(fmu.c),
            fmi2Status::OK,
            "{}",
            fmu.log.dump()
        );
    }
    let w = fmu.get("W_norm");
    assert!(w.is_finite() && w > 0.0);
}

/// Both laws, both interfaces, both versions: every column of the
/// directional derivatives against central differences at random
/// points, undeclared dependencies exactly zero, bad calls refused
/// (docs/model.md §14; fmu_testkit::directional). The robot stays a few
/// metres from the line's start, away from h's singularity.
#[test]
fn directional_derivatives_are_exact_in_both_versions_and_interfaces() {
    use fmu_testkit::directional::{check_directional, Instance3};
    for law in [0, 1] {
        let mut me = TestInstance::<ControllerFmu>::new_model_exchange(
            fmu_testkit::fmi2_api!(),
            "controller-dd",
        );
        me.set_int("law", law);
        me.initialize();
        me.enter_continuous_time();
        check_directional::<ControllerFmu>(&mut me, true, false, 4, 1.0);
        let mut cs = new();
        cs.set_int("law", law);
        cs.initialize();
        check_directional::<ControllerFmu>(&mut cs, false, false, 4, 1.0);
    }
    for me in [true, false] {
        let mut f3 = Instance3::initialized::<ControllerFmu>(fmu_testkit::fmi3_api!(), me);
        check_directional::<ControllerFmu>(&mut f3, me, true, 4, 1.0);
    }
}
