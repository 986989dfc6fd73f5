//! The suites every FMU crate runs on itself through its real C symbols:
//! the fuzzers of both versions, memory and thread checks, the FMI 3.0
//! against FMI 2.0 comparison, and the macros that declare them as tests.

use crate::importer::{Exports2, TestInstance};
use fmi_export::ffi::*;
use fmi_export::model_description;
use std::ffi::CString;

/// One fuzz run sized by `WMR_FUZZ_SEQUENCES` (default 1e5) and seeded by
/// `WMR_FUZZ_SEED` (default 1): `run(n, seed)` does the work; the report is
/// printed and must show successes and errors.
fn fuzz_sized<M: fmi_export::FmuModel>(
    what: &str,
    run: impl FnOnce(u64, u64) -> crate::fuzz::Report,
) {
    let var = |k: &str, d: u64| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let (n, seed) = (var("WMR_FUZZ_SEQUENCES", 100_000), var("WMR_FUZZ_SEED", 1));
    let t0 = std::time::Instant::now();
    let report = run(n, seed);
    let id = M::table().info.model_identifier;
    eprintln!(
        "fuzz {id} ({what}): {report:?} in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(report.sequences, n);
    assert!(
        report.statuses[0] > 0 && report.statuses[3] > 0,
        "successes and errors exercised"
    );
}

/// The FMI 2.0 fuzzer on instances of `interface` (see [`fuzz_sized`]).
pub fn fuzz_with_env<M: fmi_export::FmuModel>(api: Exports2, interface: fmi_export::Interface) {
    fuzz_sized::<M>(&format!("FMI 2.0 {}", interface.name()), |n, seed| {
        crate::fuzz::fmi2::run::<M>(&api, n, seed, interface)
    });
}

/// The FMI 3.0 fuzzer on instances of `interface` (see [`fuzz_sized`]).
pub fn fuzz3_with_env<M: fmi_export::FmuModel>(
    api: crate::fuzz::fmi3::Exports3,
    interface: fmi_export::Interface,
) {
    fuzz_sized::<M>(&format!("FMI 3.0 {}", interface.name()), |n, seed| {
        crate::fuzz::fmi3::run::<M>(&api, n, seed, interface)
    });
}

/// Resident set size of this process in KiB, from `VmRSS` in
/// `/proc/self/status` (which the kernel gives in kB, whatever the page
/// size); `None` where there is no such file (not Linux).
pub fn rss_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let mut words = line.split_whitespace().skip(1);
    let kib: u64 = words.next()?.parse().ok()?;
    (words.next() == Some("kB")).then_some(kib)
}

/// The name the test harness gives test `f` of the module at
/// `module_path` (`module_path!()` at the test: the crate's name, then the
/// modules, of which the harness drops the first).
pub fn test_path(module_path: &str, f: &str) -> String {
    match module_path.split_once("::") {
        Some((_, modules)) => format!("{modules}::{f}"),
        None => f.to_string(),
    }
}

/// Run `body` as the only test of a process of its own: the resident
/// memory a test measures is the whole process's, and fuzzers or thread
/// tests running beside it in the same test binary would make the figure
/// theirs. The test re-runs its own binary with only itself selected
/// (`--exact name`, one thread); the child runs `body` and the parent
/// passes when the child does.
pub fn in_own_process(name: &str, body: impl FnOnce()) {
    const CHILD: &str = "WMR_ISOLATED_TEST";
    if std::env::var(CHILD).as_deref() == Ok(name) {
        body();
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().expect("the test binary"))
        .args([name, "--exact", "--nocapture", "--test-threads=1"])
        .env(CHILD, name)
        .output()
        .expect("the test binary runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{text}");
    assert!(
        out.status.success(),
        "{name} in its own process failed:\n{text}"
    );
    assert!(
        text.contains("1 passed"),
        "{name} did not run in its own process:\n{text}"
    );
}

/// Run `cycle` `cycles` times; the RSS growth in KiB between the first
/// 10 % and the end (None without /proc/self/status).
pub fn rss_growth(cycles: usize, mut cycle: impl FnMut()) -> Option<i64> {
    let mut base = None;
    for k in 0..cycles {
        cycle();
        if k == cycles / 10 {
            base = rss_kib();
        }
    }
    Some(rss_kib()? as i64 - base? as i64)
}

/// Resident memory stayed flat (under 2 MiB of growth) over `what`; on
/// Linux a missing VmRSS is a failure, not a reason to pass.
pub fn assert_flat_memory(growth: Option<i64>, what: &str) {
    match growth {
        Some(kib) => {
            eprintln!("{what}: RSS growth after warm-up: {kib} KiB");
            assert!(kib < 2048, "{what}: resident memory grew by {kib} KiB");
        }
        None if cfg!(target_os = "linux") => panic!("VmRSS is missing from /proc/self/status"),
        None => eprintln!("{what}: SKIPPED the resident-memory check: no /proc/self/status"),
    }
}

/// Eight runs on eight threads give bit for bit what they give one by one
/// (and the runs differ: `run(k)` depends on `k`).
pub fn assert_threads_match_serial<F>(run: F)
where
    F: Fn(usize) -> Vec<f64> + Copy + Send + 'static,
{
    let serial: Vec<Vec<f64>> = (0..8).map(run).collect();
    let handles: Vec<_> = (0..8).map(|k| std::thread::spawn(move || run(k))).collect();
    let parallel: Vec<Vec<f64>> = handles.into_iter().map(|h| h.join().unwrap()).collect();
    assert_eq!(serial, parallel);
    assert_ne!(serial[0], serial[1]);
}

/// `cycles` × (instantiate → initialize → `steps` steps of 1 ms → free);
/// returns the RSS growth in KiB between the first 10 % and the end.
pub fn instance_cycles<M: fmi_export::FmuModel>(
    api: Exports2,
    cycles: usize,
    steps: usize,
    interface: fmi_export::Interface,
) -> Option<i64> {
    let me = interface == fmi_export::Interface::ModelExchange;
    rss_growth(cycles, || {
        let s = if me {
            TestInstance::<M>::new_model_exchange(api, "cycle")
        } else {
            TestInstance::<M>::new(api, "cycle")
        };
        s.initialize();
        if me {
            s.enter_continuous_time();
        }
        for j in 0..steps {
            let t = j as f64 * 1e-3;
            let status = if me {
                s.euler(t, 1e-3)
            } else {
                s.step(t, 1e-3)
            };
            assert_eq!(status, fmi2Status::OK);
        }
    })
}

/// One FMI 3.0 run through the exported fmi3* symbols: instantiate for
/// `interface`, set `input` to `value`, initialize, then `steps` steps of
/// 1 ms (fmi3DoStep, or in Model Exchange the importer's explicit Euler step
/// on the states), reading `output` after each; freed at the end.
pub fn fmi3_run<M: fmi_export::FmuModel>(
    api: &crate::fuzz::fmi3::Exports3,
    interface: fmi_export::Interface,
    input: &str,
    value: f64,
    output: &str,
    steps: usize,
) -> Vec<f64> {
    let table = M::table();
    let token = CString::new(table.instantiation_token()).unwrap();
    let vr = |n: &str| table.by_name(n).unwrap().value_reference;
    let (vin, vout) = ([vr(input)], [vr(output)]);
    let nx = table.state_count();
    let me = interface == fmi_export::Interface::ModelExchange;
    let mut out = Vec::with_capacity(steps);
    // SAFETY: a test helper calling the FMU's exported functions on its
    // live instance, with arrays of the lengths passed.
    unsafe {
        let c = if me {
            (api.instantiate_me)(
                c"run".as_ptr(),
                token.as_ptr(),
                std::ptr::null(),
                0,
                0,
                std::ptr::null_mut(),
                None,
            )
        } else {
            (api.instantiate_cs)(
                c"run".as_ptr(),
                token.as_ptr(),
                std::ptr::null(),
                0,
                0,
                0,
                0,
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                None,
                None,
            )
        };
        assert!(!c.is_null(), "fmi3 instantiation failed");
        let ok = fmi2Status::OK;
        assert_eq!(
            (api.set_float64)(c, vin.as_ptr(), 1, [value].as_ptr(), 1),
            ok
        );
        assert_eq!((api.enter_initialization_mode)(c, 0, 0.0, 0.0, 0, 0.0), ok);
        assert_eq!((api.exit_initialization_mode)(c), ok);
        if me {
            let (mut a, mut b, mut d, mut e, mut f, mut t) = (0, 0, 0, 0, 0, 0.0);
            assert_eq!(
                (api.update_discrete_states)(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut t),
                ok
            );
            assert_eq!((api.enter_continuous_time_mode)(c), ok);
        }
        let (mut x, mut dx) = (vec![0.0; nx], vec![0.0; nx]);
        for k in 0..steps {
            let t = k as f64 * 1e-3;
            if me {
                assert_eq!((api.get_continuous_states)(c, x.as_mut_ptr(), nx), ok);
                assert_eq!(
                    (api.get_continuous_state_derivatives)(c, dx.as_mut_ptr(), nx),
                    ok
                );
                for (xi, di) in x.iter_mut().zip(&dx) {
                    *xi += 1e-3 * di;
                }
                assert_eq!((api.set_time)(c, t + 1e-3), ok);
                assert_eq!((api.set_continuous_states)(c, x.as_ptr(), nx), ok);
            } else {
                let (mut e, mut term, mut early, mut last) = (0, 0, 0, 0.0);
                assert_eq!(
                    (api.do_step)(c, t, 1e-3, 1, &mut e, &mut term, &mut early, &mut last),
                    ok
                );
            }
            let mut y = [0.0];
            assert_eq!(
                (api.get_float64)(c, vout.as_ptr(), 1, y.as_mut_ptr(), 1),
                ok
            );
            out.push(y[0]);
        }
        assert_eq!((api.terminate)(c), ok);
        (api.free_instance)(c);
    }
    out
}

/// The robustness tests every FMU crate runs against its own exported
/// symbols (glob-import the crate in the test file): the fuzzer (short run;
/// `WMR_FUZZ_SEQUENCES` / `WMR_FUZZ_SEED` for long ones), 10 000 instance
/// cycles with flat resident memory, and eight instances on eight threads
/// matching one-by-one runs bit for bit (`input` is set per instance,
/// `output` compared).
#[macro_export]
macro_rules! robustness_tests {
    ($model:ty, input = $input:literal, output = $output:literal) => {
        #[test]
        fn random_call_sequences_never_crash_and_errors_change_nothing() {
            $crate::fuzz_with_env::<$model>(
                $crate::fmi2_api!(),
                $crate::fmi_export::Interface::CoSimulation,
            );
        }

        #[test]
        fn random_fmi3_co_simulation_sequences_never_crash_and_errors_change_nothing() {
            $crate::fuzz3_with_env::<$model>(
                $crate::fmi3_api!(),
                $crate::fmi_export::Interface::CoSimulation,
            );
        }

        #[test]
        fn random_fmi3_model_exchange_sequences_never_crash_and_errors_change_nothing() {
            $crate::fuzz3_with_env::<$model>(
                $crate::fmi3_api!(),
                $crate::fmi_export::Interface::ModelExchange,
            );
        }

        #[test]
        fn random_model_exchange_sequences_never_crash_and_errors_change_nothing() {
            $crate::fuzz_with_env::<$model>(
                $crate::fmi2_api!(),
                $crate::fmi_export::Interface::ModelExchange,
            );
        }

        #[test]
        fn ten_thousand_instance_cycles_keep_resident_memory_flat() {
            $crate::in_own_process(
                &$crate::test_path(
                    module_path!(),
                    "ten_thousand_instance_cycles_keep_resident_memory_flat",
                ),
                || {
                    for interface in [
                        $crate::fmi_export::Interface::CoSimulation,
                        $crate::fmi_export::Interface::ModelExchange,
                    ] {
                        let growth = $crate::instance_cycles::<$model>(
                            $crate::fmi2_api!(),
                            10_000,
                            100,
                            interface,
                        );
                        let id = <$model as $crate::fmi_export::FmuModel>::table()
                            .info
                            .model_identifier;
                        $crate::assert_flat_memory(
                            growth,
                            &format!("{id} ({}), 10,000 instance cycles", interface.name()),
                        );
                    }
                },
            );
        }

        #[test]
        fn eight_instances_on_threads_match_one_by_one_bit_for_bit() {
            let run = |k: usize| -> Vec<f64> {
                let f = $crate::TestInstance::<$model>::new($crate::fmi2_api!(), "thread");
                f.initialize();
                f.set($input, 0.3 * k as f64);
                (0..1500)
                    .map(|j| {
                        assert_eq!(
                            f.step(j as f64 * 1e-3, 1e-3),
                            $crate::fmi_export::ffi::fmi2Status::OK
                        );
                        f.get($output)
                    })
                    .collect()
            };
            $crate::assert_threads_match_serial(run);
        }

        #[test]
        fn fmi3_instance_cycles_keep_memory_flat_and_threads_match_serial_runs() {
            $crate::in_own_process(
                &$crate::test_path(
                    module_path!(),
                    "fmi3_instance_cycles_keep_memory_flat_and_threads_match_serial_runs",
                ),
                || {
                    let api = $crate::fmi3_api!();
                    for interface in [
                        $crate::fmi_export::Interface::CoSimulation,
                        $crate::fmi_export::Interface::ModelExchange,
                    ] {
                        let growth = $crate::rss_growth(5_000, || {
                            $crate::fmi3_run::<$model>(&api, interface, $input, 0.1, $output, 10);
                        });
                        $crate::assert_flat_memory(
                            growth,
                            &format!("FMI 3.0 {}, 5,000 instance cycles", interface.name()),
                        );
                        let run = move |k: usize| {
                            $crate::fmi3_run::<$model>(
                                &api,
                                interface,
                                $input,
                                0.3 * k as f64,
                                $output,
                                1000,
                            )
                        };
                        $crate::assert_threads_match_serial(run);
                    }
                },
            );
        }

        #[test]
        fn eight_model_exchange_instances_on_threads_match_one_by_one_bit_for_bit() {
            let run = |k: usize| -> Vec<f64> {
                let f = $crate::TestInstance::<$model>::new_model_exchange(
                    $crate::fmi2_api!(),
                    "thread-me",
                );
                f.set($input, 0.3 * k as f64);
                f.initialize();
                f.enter_continuous_time();
                (0..1500)
                    .map(|j| {
                        assert_eq!(
                            f.euler(j as f64 * 1e-3, 1e-3),
                            $crate::fmi_export::ffi::fmi2Status::OK
                        );
                        f.get($output)
                    })
                    .collect()
            };
            $crate::assert_threads_match_serial(run);
        }
    };
}

/// A test binary's counting allocator and the test that the FMU's step path
/// (fmi2SetReal of every real input, fmi2GetReal of every real output,
/// fmi2DoStep) allocates nothing after a warm-up: no per-step allocation,
/// formatting or string work on the path every master calls. Use it alone in
/// its own test file (the allocator is the binary's).
#[macro_export]
macro_rules! no_alloc_test {
    ($model:ty) => {
        struct Counting;

        std::thread_local! {
            /// Set on the test's own thread while it counts: the test
            /// harness's other threads (its timer, its output capture)
            /// allocate as they please, more so on a loaded machine.
            static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
        }
        static ALLOCATIONS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

        // SAFETY: forwards to the system allocator unchanged; only counts.
        unsafe impl std::alloc::GlobalAlloc for Counting {
            unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
                if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
                    ALLOCATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
                // SAFETY: the caller's layout, forwarded.
                unsafe { std::alloc::System.alloc(layout) }
            }
            unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
                // SAFETY: forwarded; `ptr` came from `alloc` above.
                unsafe { std::alloc::System.dealloc(ptr, layout) }
            }
            unsafe fn realloc(
                &self,
                ptr: *mut u8,
                layout: std::alloc::Layout,
                new: usize,
            ) -> *mut u8 {
                if COUNTING.try_with(|c| c.get()).unwrap_or(false) {
                    ALLOCATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                }
                // SAFETY: forwarded; `ptr` came from `alloc` above.
                unsafe { std::alloc::System.realloc(ptr, layout, new) }
            }
        }

        #[global_allocator]
        static GLOBAL: Counting = Counting;

        #[test]
        fn the_step_path_allocates_nothing() {
            use std::sync::atomic::Ordering;
            use $crate::fmi_export::model_description::{BaseType, Causality};
            let api = $crate::fmi2_api!();
            let f = $crate::TestInstance::<$model>::new(api, "no-alloc");
            f.initialize();
            let table = <$model as $crate::fmi_export::FmuModel>::table();
            let real = |c: Causality| -> Vec<u32> {
                table
                    .vars
                    .iter()
                    .filter(|v| v.causality == c && v.base_type() == BaseType::Real)
                    .map(|v| v.value_reference)
                    .collect()
            };
            let (ins, outs) = (real(Causality::Input), real(Causality::Output));
            let mut inputs = vec![0.0; ins.len()];
            let mut outputs = vec![0.0; outs.len()];
            // SAFETY: the live instance; arrays of the lengths passed.
            let st = unsafe { (api.get_real)(f.c, ins.as_ptr(), ins.len(), inputs.as_mut_ptr()) };
            assert_eq!(
                st,
                $crate::fmi_export::ffi::fmi2Status::OK,
                "{}",
                f.log.dump()
            );
            let mut step = |k: usize| {
                let t = k as f64 * 1e-3;
                // SAFETY: the live instance; arrays of the lengths passed.
                unsafe {
                    let s1 = (api.set_real)(f.c, ins.as_ptr(), ins.len(), inputs.as_ptr());
                    let s2 = (api.get_real)(f.c, outs.as_ptr(), outs.len(), outputs.as_mut_ptr());
                    let s3 = (api.do_step)(f.c, t, 1e-3, 1);
                    (s1, s2, s3)
                }
            };
            for k in 0..100 {
                let ok = $crate::fmi_export::ffi::fmi2Status::OK;
                assert_eq!(step(k), (ok, ok, ok), "{}", f.log.dump());
            }
            // The counter sees allocations (so a zero below means something).
            COUNTING.with(|c| c.set(true));
            drop(std::hint::black_box(vec![1u8; 16]));
            COUNTING.with(|c| c.set(false));
            assert_eq!(ALLOCATIONS.swap(0, Ordering::SeqCst), 1);
            let mut statuses = Vec::with_capacity(1000);
            COUNTING.with(|c| c.set(true));
            for k in 100..1100 {
                statuses.push(step(k));
            }
            COUNTING.with(|c| c.set(false));
            let n = ALLOCATIONS.load(Ordering::SeqCst);
            let ok = $crate::fmi_export::ffi::fmi2Status::OK;
            assert!(
                statuses.iter().all(|s| *s == (ok, ok, ok)),
                "{}",
                f.log.dump()
            );
            assert_eq!(n, 0, "{n} allocations in 1000 steps of set, get and step");
        }
    };
}

/// The FMI 3.0 description declares what the FMI 2.0 one does, from the
/// same table: every variable with its value reference, causality,
/// variability, start and unit; the states in the same order with the same
/// derivatives; output dependencies naming the same variables; the modes
/// as enumerations. Where FMI 3.0 declares a state array, FMI 2.0 declares
/// its elements at the structural parameters' start values (and the
/// structural parameters are UInt64 `structuralParameter`s, FMI 3.0-only
/// ones included). Both parse with this crate's readers.
pub fn check_fmi3_matches_fmi2<M: fmi_export::FmuModel>() {
    use model_description::fmi3::Variable3;
    let table = M::table();
    let md2 = model_description::from_xml(&fmi_export::fmi2::xml::model_description_xml(table))
        .expect("the FMI 2.0 description parses");
    let md3 = model_description::from_xml3(&fmi_export::fmi3::xml::model_description3_xml(table))
        .expect("the FMI 3.0 description parses");
    assert_eq!(md3.independent().unwrap().name(), "time");
    let is_element = |name: &str| table.by_name(name).is_some_and(|v| v.element_of.is_some());
    let scalars2: Vec<_> = md2
        .variables()
        .iter()
        .filter(|v| !is_element(&v.name))
        .collect();
    let vars3: Vec<_> = md3.variables()[1..]
        .iter()
        .filter(|v| {
            let a = v.attributes();
            a.dimensions.is_empty() && !table.by_name(&a.name).is_some_and(|t| t.fmi3_only)
        })
        .collect();
    assert_eq!(scalars2.len(), vars3.len());
    let arrays3 = md3.variables().iter().filter(|v| v.is_array()).count();
    assert_eq!(arrays3, 2 * table.arrays.len());
    for (v2, v3) in scalars2.into_iter().zip(vars3) {
        let a = v3.attributes();
        assert_eq!((&v2.name, v2.value_reference), (&a.name, a.value_reference));
        if table.by_name(&v2.name).unwrap().structural {
            assert!(matches!(v3, Variable3::UInt64(_)), "{}", v2.name);
            assert_eq!(
                a.causality,
                Some(model_description::Causality::StructuralParameter)
            );
            continue;
        }
        assert_eq!(v2.causality, a.causality, "{}", v2.name);
        assert_eq!(v2.variability, a.variability, "{}", v2.name);
        // The unit is on the declared Float64Type in FMI 3.0.
        let unit3 = a.declared_type.as_ref().and_then(|t| {
            md3.type_definitions
                .as_ref()?
                .types
                .iter()
                .map(|k| k.definition())
                .find(|d| &d.name == t)?
                .unit
                .clone()
        });
        if matches!(v3, Variable3::Float64(_)) {
            assert_eq!(v2.unit(), unit3.as_deref(), "{}", v2.name);
            let nominal2 = v2.real.as_ref().and_then(|r| r.nominal);
            let nominal3 = a.declared_type.as_ref().and_then(|t| {
                md3.type_definitions
                    .as_ref()?
                    .types
                    .iter()
                    .map(|k| k.definition())
                    .find(|d| &d.name == t)?
                    .nominal
                    .clone()
            });
            assert_eq!(nominal2.map(|n| n.to_string()), nominal3, "{}", v2.name);
        }
        let start2 = v2.start().map(|s| match s {
            model_description::StartValue::Real(x) => x.to_string(),
            model_description::StartValue::Integer(i) => i.to_string(),
            model_description::StartValue::Boolean(b) => b.to_string(),
            model_description::StartValue::String(s) => s,
        });
        assert_eq!(
            start2.as_deref(),
            v3.start_values().first().copied(),
            "{}",
            v2.name
        );
        let var = table.by_name(&v2.name).unwrap();
        match (var.enumeration, v3) {
            (Some(e), Variable3::Enumeration(a)) => {
                assert_eq!(a.declared_type.as_deref(), Some(e.name))
            }
            (None, Variable3::Enumeration(_)) => panic!("{} is no enumeration", v2.name),
            (Some(_), _) => panic!("{} should be an enumeration", v2.name),
            _ => {}
        }
    }
    let vr_of_index = |i: u32| md2.variable_by_index(i).unwrap().value_reference;
    let ders2: Vec<u32> = md2
        .model_structure
        .derivatives()
        .iter()
        .map(|u| vr_of_index(u.index))
        .collect();
    // FMI 3.0 derivatives, an array expanded to its FMI 2.0 elements.
    let ders3: Vec<u32> = md3
        .model_structure
        .continuous_state_derivatives
        .iter()
        .flat_map(|u| match table.array_by_vr3(u.value_reference) {
            Some((k, _)) => table
                .vars
                .iter()
                .filter(|v| v.element_of == Some(k) && v.is_derivative())
                .map(|v| v.value_reference)
                .collect(),
            None => vec![u.value_reference],
        })
        .collect();
    assert_eq!(ders2, ders3);
    assert_eq!(ders3.len(), table.state_count());
    for (o2, o3) in md2
        .model_structure
        .outputs()
        .iter()
        .zip(&md3.model_structure.outputs)
    {
        assert_eq!(vr_of_index(o2.index), o3.value_reference);
        let d2: Option<Vec<u32>> = o2
            .dependencies
            .as_ref()
            .map(|d| d.0.iter().map(|&i| vr_of_index(i)).collect());
        // An element known stands for its array in FMI 3.0.
        let mut d2: Option<Vec<u32>> = d2.map(|d| {
            d.into_iter()
                .map(|vr| {
                    let v = table.by_value_reference(vr).unwrap();
                    table.known_vr3(v.name)
                })
                .collect()
        });
        // FMI 3.0 lists time where the output changes with it; FMI 2.0
        // cannot.
        let on_time = table
            .by_value_reference(o3.value_reference)
            .and_then(|v| v.depends_on.as_ref())
            .is_some_and(|d| d.contains(&fmi_export::TIME));
        if let Some(d) = &mut d2 {
            if on_time {
                d.push(fmi_export::TIME_VR);
            }
            d.sort_unstable();
            d.dedup();
        }
        assert_eq!(d2, o3.dependencies.as_ref().map(|d| d.0.clone()));
    }
    let mut iu2: Vec<u32> = md2
        .model_structure
        .initial_unknowns()
        .iter()
        .map(|u| vr_of_index(u.index))
        .filter(|&vr| table.by_value_reference(vr).unwrap().element_of.is_none())
        .collect();
    for a in &table.arrays {
        iu2.extend([a.value_reference, a.value_reference + 1]);
    }
    let iu3: Vec<u32> = md3
        .model_structure
        .initial_unknowns
        .iter()
        .map(|u| u.value_reference)
        .collect();
    assert_eq!(iu2, iu3);
    assert_ne!(md3.instantiation_token, md2.guid);
}
