//! Memory over many instance life cycles, and instances stepped
//! concurrently from several threads.

use fmi2_export::testing::Slave;
use wmr_controller::*;

type Fmu = Slave<ControllerFmu>;

#[test]
fn ten_thousand_instance_cycles_keep_resident_memory_flat() {
    let growth = fmi2_export::testing::instance_cycles::<ControllerFmu>(
        fmi2_export::fmi2_api!(),
        10_000,
        100,
    );
    eprintln!("wmr_controller: RSS growth over 9,000 cycles after warm-up: {growth:?} KiB");
    if let Some(kib) = growth {
        assert!(kib < 2048, "resident memory grew by {kib} KiB");
    }
}

#[test]
fn eight_instances_on_threads_match_one_by_one_bit_for_bit() {
    let run = |k: usize| -> Vec<f64> {
        let f = Fmu::new(fmi2_export::fmi2_api!(), "thread");
        f.initialize();
        let input = if Fmu::vr("tau_R") < 100 {
            "tau_R"
        } else {
            "x_M"
        };
        f.set(input, 0.3 * k as f64);
        (0..1500)
            .map(|j| {
                assert_eq!(
                    f.step(j as f64 * 1e-3, 1e-3),
                    fmi2_export::ffi::fmi2Status::OK
                );
                f.get(if input == "tau_R" { "x_P" } else { "tau_R" })
            })
            .collect()
    };
    let serial: Vec<Vec<f64>> = (0..8).map(run).collect();
    let handles: Vec<_> = (0..8).map(|k| std::thread::spawn(move || run(k))).collect();
    let parallel: Vec<Vec<f64>> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    assert_eq!(serial, parallel);
    assert_ne!(serial[0], serial[1]);
}
