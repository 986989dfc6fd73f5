//! The master's step loop allocates nothing: a counting global allocator
//! around `System::run` on the paper's loop (the FMUs' own allocations happen
//! in their libraries' allocators and are theirs to account for).

mod support;

use std::alloc::{GlobalAlloc, Layout, System as Sys};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use cosim_engine::scenario::{Overrides, Scenario};
use cosim_engine::slave::Verbosity;
use cosim_engine::system::System;

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        Sys.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        Sys.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        Sys.realloc(ptr, layout, new)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations while `System::run` runs `text` (3 s of it), and the
/// system after the run (with fixed steps: 3000 of them).
fn counted(text: &str) -> (u64, System) {
    let ov = Overrides {
        stop_time: Some(3.0),
        ..Default::default()
    };
    let s = Scenario::parse(text, "example1-nn", None, &ov).unwrap();
    let mut sys = System::build(s, Verbosity::Quiet).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let mut rec = sys.recorder(&dir.path().join("r.csv")).unwrap();
    let progress = AtomicU64::new(0);
    COUNTING.store(true, Ordering::SeqCst);
    let summary = sys.run(&mut rec, &progress).unwrap();
    COUNTING.store(false, Ordering::SeqCst);
    if sys.scenario.step_control.is_none() {
        assert_eq!(summary.steps, 3000);
    }
    (ALLOCATIONS.swap(0, Ordering::SeqCst), sys)
}

/// One test (the counter is global): the paper's loop, then the same with
/// the plant declared as feeding through, an algebraic loop solved at
/// every exchange (its solver's buffers are allocated when it is built),
/// then under Jacobi, with input extrapolation, and with step control.
#[test]
fn the_step_loop_allocates_nothing() {
    // The counter sees allocations (so a zero below means something).
    COUNTING.store(true, Ordering::SeqCst);
    drop(std::hint::black_box(vec![1u8; 16]));
    COUNTING.store(false, Ordering::SeqCst);
    assert_eq!(ALLOCATIONS.swap(0, Ordering::SeqCst), 1);
    let text = support::example_text("example1-nn");
    let (allocations, sys) = counted(&text);
    assert_eq!(allocations, 0, "allocations during 3000 steps");
    sys.finish().unwrap();
    let looped = text.replace(
        "parameters = { slip_profile = 1, disturbance_profile = 1 }",
        "parameters = { slip_profile = 1, disturbance_profile = 1 }\ndirect_feedthrough = true",
    );
    assert_ne!(looped, text);
    let (allocations, sys) = counted(&looped);
    assert_eq!(sys.loop_report().len(), 1, "{:?}", sys.loop_report());
    assert_eq!(allocations, 0, "allocations during 3000 steps with a loop");
    sys.finish().unwrap();
    let jacobi = text.replace(
        "auto_connect = true",
        "auto_connect = true\nalgorithm = \"jacobi\"",
    );
    assert_ne!(jacobi, text);
    // Jacobi hands the steps to rayon's pool, which allocates when it first
    // runs on its threads (47 here), not at every step.
    let (allocations, sys) = counted(&jacobi);
    assert!(
        allocations < 300,
        "{allocations} allocations during 3000 Jacobi steps: one per step or more"
    );
    sys.finish().unwrap();
    let linear = text.replace(
        "auto_connect = true",
        "auto_connect = true\ninput_extrapolation = \"linear\"",
    );
    assert_ne!(linear, text);
    let (allocations, sys) = counted(&linear);
    assert_eq!(
        allocations, 0,
        "allocations during 3000 steps with ramped inputs"
    );
    sys.finish().unwrap();
    // Step control: its buffers are sized when the system is built.
    let controlled = linear.replace(
        "auto_connect = true",
        "auto_connect = true\nstep_control = { tol = 1e-4, min_step = 1e-6 }",
    );
    let (allocations, sys) = counted(&controlled);
    let steps = sys.step_stats.expect("step control ran").accepted;
    assert!(steps > 100, "{steps}");
    assert_eq!(
        allocations, 0,
        "allocations during {steps} controlled steps"
    );
    sys.finish().unwrap();
}
