//! Random sequences of fmi2* calls with random arguments against the
//! exported symbols (fmi2_export::fuzz has the invariants). The short run
//! is part of the test suite; a long one:
//! `WMR_FUZZ_SEQUENCES=10000000 cargo test --release -p fmu-controller --test fuzz -- --nocapture`.

use wmr_controller::*;

#[test]
fn random_call_sequences_never_crash_and_errors_change_nothing() {
    let n = std::env::var("WMR_FUZZ_SEQUENCES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100_000);
    let seed = std::env::var("WMR_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let t0 = std::time::Instant::now();
    let report = fmi2_export::fuzz::run::<ControllerFmu>(&fmi2_export::fmi2_api!(), n, seed);
    eprintln!(
        "fuzz wmr_controller: {report:?} in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(report.sequences, n);
    assert!(
        report.statuses[0] > 0 && report.statuses[3] > 0,
        "both successes and errors were exercised"
    );
}
