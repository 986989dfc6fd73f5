//! Directional derivatives checked through an FMU's own functions, in
//! either FMI version: every column (one known seeded) against central
//! differences of the unknowns' values at random points, every column
//! where the ModelStructure declares no dependency exactly zero, a seed
//! over all knowns equal to the sum of the columns, and the refusals of
//! bad calls. The version's calls come through [`Calls`].

use fmi_export::model_description::{BaseType, Causality};
use fmi_export::FmuModel;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// The calls the check makes on one initialized instance (Model Exchange:
/// in Continuous-Time Mode). Each panics with the FMU's log on a failure,
/// except `directional`, whose status the check inspects.
pub trait Calls {
    fn get(&mut self, vrs: &[u32], out: &mut [f64]);
    fn set(&mut self, vrs: &[u32], values: &[f64]);
    fn states(&mut self, x: &mut [f64]);
    fn set_states(&mut self, x: &[f64]);
    /// The status (0 OK … 3 Error) of the directional-derivative call.
    fn directional(
        &mut self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> i32;
    /// Everything the instance logged so far.
    fn log(&self) -> String;
}

/// One known of the check: the (FMI 2.0 scalar or element) variable it
/// is, how the call names it (an FMI 3.0 array: the array, `len` seeds,
/// this one at `index`), and how the differences move it.
struct Known<'a, M: 'static> {
    var: &'a fmi_export::Var<M>,
    call_vr: u32,
    len: usize,
    index: usize,
    /// Position in the state vector, or `None` for an input.
    state: Option<usize>,
}

/// The unknowns as the call names them (FMI 3.0: derivative arrays whole)
/// and the variable behind each value of the result.
struct Unknowns<'a, M: 'static> {
    call_vrs: Vec<u32>,
    vars: Vec<&'a fmi_export::Var<M>>,
}

/// Check `M`'s directional derivatives on `calls` at `points` random
/// points (states moved by up to half their nominal, inputs drawn in
/// ±`input_scale`), to 1e-7 relative. `me`: Model Exchange (states and
/// derivatives take part), else Co-Simulation (inputs and outputs only);
/// `fmi3`: the calls are FMI 3.0's (state arrays named whole).
pub fn check_directional<M: FmuModel>(
    calls: &mut dyn Calls,
    me: bool,
    fmi3: bool,
    points: usize,
    input_scale: f64,
) {
    let table = M::table();
    let real = |v: &fmi_export::Var<M>| v.base_type() == BaseType::Real && !v.fmi3_only;
    // The position of an element within its FMI 3.0 array (row by row, as
    // the FMI 2.0 elements are listed).
    let in_array = |v: &fmi_export::Var<M>, k: usize, der: bool| {
        table
            .vars
            .iter()
            .filter(|w| w.element_of == Some(k) && w.is_derivative() == der)
            .position(|w| std::ptr::eq(w, v))
            .expect("an element of the array")
    };
    let array_len = |k: usize, der: bool| {
        table
            .vars
            .iter()
            .filter(|w| w.element_of == Some(k) && w.is_derivative() == der)
            .count()
    };
    let mut knowns: Vec<Known<M>> = Vec::new();
    if me {
        for (pos, (s, _)) in table.state_pairs().enumerate() {
            let (call_vr, len, index) = match s.element_of {
                Some(k) if fmi3 => (
                    table.arrays[k].value_reference,
                    array_len(k, false),
                    in_array(s, k, false),
                ),
                _ => (s.value_reference, 1, 0),
            };
            knowns.push(Known {
                var: s,
                call_vr,
                len,
                index,
                state: Some(pos),
            });
        }
    }
    for v in table
        .vars
        .iter()
        .filter(|v| real(v) && v.causality == Causality::Input)
    {
        knowns.push(Known {
            var: v,
            call_vr: v.value_reference,
            len: 1,
            index: 0,
            state: None,
        });
    }
    let mut unknowns = Unknowns {
        call_vrs: Vec::new(),
        vars: Vec::new(),
    };
    for v in table.vars.iter().filter(|v| real(v)) {
        if !(v.causality == Causality::Output || (me && v.is_derivative())) {
            continue;
        }
        match v.element_of {
            Some(k) if fmi3 => {
                if in_array(v, k, true) == 0 {
                    unknowns.call_vrs.push(table.arrays[k].value_reference + 1);
                }
            }
            _ => unknowns.call_vrs.push(v.value_reference),
        }
        unknowns.vars.push(v);
    }
    // FMI 3.0 lists an array's values where the array is named: order the
    // variables the same way (the arrays' elements are contiguous and in
    // order in the table, so this only checks it).
    let n = unknowns.vars.len();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut uniform = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
    let nx = table.state_pairs().count();
    let mut x = vec![0.0; nx];
    let (mut hi, mut lo, mut col) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut checked = 0usize;
    for point in 0..points {
        // A random point near the instance's own.
        if me {
            calls.states(&mut x);
            for ((s, _), xi) in table.state_pairs().zip(&mut x) {
                *xi += 0.5 * s.nominal.unwrap_or(1.0) * uniform();
            }
            calls.set_states(&x);
        }
        for k in knowns.iter().filter(|k| k.state.is_none()) {
            calls.set(&[k.call_vr], &[input_scale * uniform()]);
        }
        let mut columns = Vec::with_capacity(knowns.len());
        for k in &knowns {
            let mut seed = vec![0.0; k.len];
            seed[k.index] = 1.0;
            let status = calls.directional(&unknowns.call_vrs, &[k.call_vr], &seed, &mut col);
            assert_eq!(
                status,
                0,
                "directional derivative w.r.t. {}: {}",
                k.var.name,
                calls.log()
            );
            // Central differences of the unknowns along this known.
            let base = match k.state {
                Some(i) => {
                    calls.states(&mut x);
                    x[i]
                }
                None => {
                    let mut b = [0.0];
                    calls.get(&[k.call_vr], &mut b);
                    b[0]
                }
            };
            let mut move_to = |calls: &mut dyn Calls, value: f64| match k.state {
                Some(i) => {
                    x[i] = value;
                    calls.set_states(&x);
                }
                None => calls.set(&[k.call_vr], &[value]),
            };
            // Fourth-order central differences (steps d and 2d) for three
            // d: the closest must agree. A wrong derivative agrees with
            // none; a right one with the step whose truncation and
            // round-off are both small (the unknowns' values reach
            // hundreds where their derivatives are 1e-3: a plain 1e-6
            // difference would lose 1e-7 to round-off alone).
            let mut fds = Vec::with_capacity(3);
            for d in [1e-2, 1e-3, 1e-4] {
                let e = d * base.abs().max(1.0);
                let mut at = |calls: &mut dyn Calls, off: f64, out: &mut Vec<f64>| {
                    move_to(calls, base + off);
                    calls.get(&unknowns.call_vrs, out);
                };
                at(calls, e, &mut hi);
                at(calls, -e, &mut lo);
                let (mut hi2, mut lo2) = (vec![0.0; n], vec![0.0; n]);
                at(calls, 2.0 * e, &mut hi2);
                at(calls, -2.0 * e, &mut lo2);
                fds.push(
                    (0..n)
                        .map(|i| (8.0 * (hi[i] - lo[i]) - (hi2[i] - lo2[i])) / (12.0 * e))
                        .collect::<Vec<f64>>(),
                );
            }
            move_to(calls, base);
            for (i, u) in unknowns.vars.iter().enumerate() {
                let declared = u.depends_on.as_ref().is_none_or(|d| {
                    d.contains(&k.var.name)
                        || k.var
                            .element_of
                            .is_some_and(|a| d.contains(&table.arrays[a].name))
                });
                if !declared {
                    assert_eq!(
                        col[i], 0.0,
                        "point {point}: d {} / d {} = {} where the ModelStructure declares no \
                         dependency",
                        u.name, k.var.name, col[i]
                    );
                }
                let best = fds
                    .iter()
                    .map(|fd| (fd[i] - col[i]).abs())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    best <= 1e-7 * (1.0 + col[i].abs()),
                    "point {point}: d {} / d {} = {} but the central differences are {:?}",
                    u.name,
                    k.var.name,
                    col[i],
                    fds.iter().map(|fd| fd[i]).collect::<Vec<_>>()
                );
                checked += 1;
            }
            columns.push(col.clone());
        }
        // One call with every known seeded is the sum of the columns.
        let mut call_vrs: Vec<u32> = Vec::new();
        let mut offsets: Vec<usize> = Vec::new();
        let mut seed: Vec<f64> = Vec::new();
        for k in &knowns {
            if !call_vrs.contains(&k.call_vr) {
                call_vrs.push(k.call_vr);
                offsets.push(seed.len());
                seed.extend((0..k.len).map(|_| uniform()));
            }
        }
        let seed_of = |k: &Known<M>| {
            let at = call_vrs
                .iter()
                .position(|&v| v == k.call_vr)
                .expect("listed");
            seed[offsets[at] + k.index]
        };
        assert_eq!(
            calls.directional(&unknowns.call_vrs, &call_vrs, &seed, &mut col),
            0,
            "{}",
            calls.log()
        );
        for (i, u) in unknowns.vars.iter().enumerate() {
            let sum: f64 = columns
                .iter()
                .zip(&knowns)
                .map(|(c, k)| c[i] * seed_of(k))
                .sum();
            assert!(
                (col[i] - sum).abs() <= 1e-12 * (1.0 + sum.abs()),
                "{}: all seeds at once {} vs the columns' sum {sum}",
                u.name,
                col[i]
            );
        }
    }
    assert!(checked > 0, "no derivative checked");
    let inputs: Vec<u32> = knowns
        .iter()
        .filter(|k| k.state.is_none())
        .map(|k| k.call_vr)
        .collect();
    refusals::<M>(calls, me, &unknowns.call_vrs, n, &inputs);
}

/// Bad calls are refused with a logged reason and write nothing.
fn refusals<M: FmuModel>(
    calls: &mut dyn Calls,
    me: bool,
    unknowns: &[u32],
    n_values: usize,
    inputs: &[u32],
) {
    let table = M::table();
    let sentinel = -12345.0;
    let mut out = vec![sentinel; n_values];
    let mut refused =
        |calls: &mut dyn Calls, u: &[u32], n: usize, k: &[u32], s: &[f64], why: &str| {
            out.fill(sentinel);
            let status = calls.directional(u, k, s, &mut out[..n]);
            assert_eq!(status, 3, "{why}: accepted");
            assert!(out.iter().all(|&o| o == sentinel), "{why}: wrote results");
            let log = calls.log();
            assert!(
                log.contains("GetDirectionalDerivative"),
                "{why}: not logged: {log}"
            );
        };
    if let Some(&input) = inputs.first() {
        refused(calls, &[input], 1, &[input], &[1.0], "an input as unknown");
        refused(
            calls,
            unknowns,
            n_values,
            &[input],
            &[f64::NAN],
            "a NaN seed",
        );
    }
    // An output that is no state is no known (in Co-Simulation no output is).
    let plain_output = table
        .vars
        .iter()
        .find(|v| v.causality == Causality::Output && (v.state.is_none() || !me));
    if let Some(o) = plain_output {
        refused(
            calls,
            unknowns,
            n_values,
            &[o.value_reference],
            &[1.0],
            "an output as known",
        );
    }
    refused(
        calls,
        unknowns,
        n_values,
        &[u32::MAX - 7],
        &[1.0],
        "an unknown value reference",
    );
}

/// Status of an FMI 2.0 call as the check's number.
fn code2(s: fmi_export::ffi::fmi2Status) -> i32 {
    s as i32
}

impl<M: FmuModel> Calls for crate::importer::TestInstance<M> {
    fn get(&mut self, vrs: &[u32], out: &mut [f64]) {
        // SAFETY: the live instance, arrays of the lengths passed.
        let s = unsafe { (self.api.get_real)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        assert_eq!(code2(s), 0, "fmi2GetReal: {}", self.log.dump());
    }
    fn set(&mut self, vrs: &[u32], values: &[f64]) {
        // SAFETY: as above.
        let s = unsafe { (self.api.set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        assert_eq!(code2(s), 0, "fmi2SetReal: {}", self.log.dump());
    }
    fn states(&mut self, x: &mut [f64]) {
        // SAFETY: as above.
        let s = unsafe { (self.api.get_continuous_states)(self.c, x.as_mut_ptr(), x.len()) };
        assert_eq!(code2(s), 0, "fmi2GetContinuousStates: {}", self.log.dump());
    }
    fn set_states(&mut self, x: &[f64]) {
        // SAFETY: as above.
        let s = unsafe { (self.api.set_continuous_states)(self.c, x.as_ptr(), x.len()) };
        assert_eq!(code2(s), 0, "fmi2SetContinuousStates: {}", self.log.dump());
    }
    fn directional(&mut self, u: &[u32], k: &[u32], seed: &[f64], out: &mut [f64]) -> i32 {
        assert_eq!((k.len(), u.len()), (seed.len(), out.len()));
        // SAFETY: as above.
        code2(unsafe {
            (self.api.get_directional_derivative)(
                self.c,
                u.as_ptr(),
                u.len(),
                k.as_ptr(),
                k.len(),
                seed.as_ptr(),
                out.as_mut_ptr(),
            )
        })
    }
    fn log(&self) -> String {
        self.log.dump()
    }
}

/// An FMI 3.0 instance for [`check_directional`], initialized (Model
/// Exchange: in Continuous-Time Mode), its log captured; freed on drop.
pub struct Instance3 {
    api: crate::fuzz::fmi3::Exports3,
    c: fmi_export::ffi::fmi3Instance,
    log: Box<std::sync::Mutex<String>>,
}

unsafe extern "C" fn capture3(
    env: fmi_export::ffi::fmi3InstanceEnvironment,
    _status: fmi_export::ffi::fmi3Status,
    category: fmi_export::ffi::fmi3String,
    message: fmi_export::ffi::fmi3String,
) {
    // SAFETY: `env` is the Mutex<String> of the Instance3 that
    // instantiated with it (it outlives the instance); the strings are the
    // FMU's NUL-terminated texts, valid during the call.
    unsafe {
        let log = &*(env as *const std::sync::Mutex<String>);
        let text = |p: *const std::ffi::c_char| {
            if p.is_null() {
                String::new()
            } else {
                std::ffi::CStr::from_ptr(p).to_string_lossy().into_owned()
            }
        };
        if let Ok(mut l) = log.lock() {
            l.push_str(&format!("[{}] {}\n", text(category), text(message)));
        }
    }
}

impl Instance3 {
    pub fn initialized<M: FmuModel>(api: crate::fuzz::fmi3::Exports3, me: bool) -> Instance3 {
        let token = std::ffi::CString::new(M::table().instantiation_token()).unwrap();
        let log = Box::new(std::sync::Mutex::new(String::new()));
        let env = &*log as *const std::sync::Mutex<String> as *mut std::ffi::c_void;
        // SAFETY: the FMU's exported functions on arguments that live
        // through the calls; `env` outlives the instance (freed in Drop
        // before the box).
        unsafe {
            let c = if me {
                (api.instantiate_me)(
                    c"dd".as_ptr(),
                    token.as_ptr(),
                    std::ptr::null(),
                    0,
                    1,
                    env,
                    Some(capture3),
                )
            } else {
                (api.instantiate_cs)(
                    c"dd".as_ptr(),
                    token.as_ptr(),
                    std::ptr::null(),
                    0,
                    1,
                    0,
                    0,
                    std::ptr::null(),
                    0,
                    env,
                    Some(capture3),
                    None,
                )
            };
            assert!(!c.is_null(), "fmi3 instantiation failed");
            let inst = Instance3 { api, c, log };
            let ok = |s: fmi_export::ffi::fmi3Status, what: &str| {
                assert_eq!(s as i32, 0, "{what}: {}", inst.log())
            };
            ok(
                (api.enter_initialization_mode)(c, 0, 0.0, 0.0, 0, 0.0),
                "enter init",
            );
            ok((api.exit_initialization_mode)(c), "exit init");
            if me {
                let (mut a, mut b, mut d, mut e, mut f, mut t) = (0, 0, 0, 0, 0, 0.0);
                ok(
                    (api.update_discrete_states)(c, &mut a, &mut b, &mut d, &mut e, &mut f, &mut t),
                    "update discrete states",
                );
                ok((api.enter_continuous_time_mode)(c), "continuous time");
            }
            inst
        }
    }
}

impl Drop for Instance3 {
    fn drop(&mut self) {
        // SAFETY: the live instance, freed once.
        unsafe { (self.api.free_instance)(self.c) }
    }
}

impl Calls for Instance3 {
    fn get(&mut self, vrs: &[u32], out: &mut [f64]) {
        // SAFETY: the live instance, arrays of the lengths passed.
        let s = unsafe {
            (self.api.get_float64)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr(), out.len())
        };
        assert_eq!(s as i32, 0, "fmi3GetFloat64: {}", self.log());
    }
    fn set(&mut self, vrs: &[u32], values: &[f64]) {
        // SAFETY: as above.
        let s = unsafe {
            (self.api.set_float64)(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
                values.len(),
            )
        };
        assert_eq!(s as i32, 0, "fmi3SetFloat64: {}", self.log());
    }
    fn states(&mut self, x: &mut [f64]) {
        // SAFETY: as above.
        let s = unsafe { (self.api.get_continuous_states)(self.c, x.as_mut_ptr(), x.len()) };
        assert_eq!(s as i32, 0, "fmi3GetContinuousStates: {}", self.log());
    }
    fn set_states(&mut self, x: &[f64]) {
        // SAFETY: as above.
        let s = unsafe { (self.api.set_continuous_states)(self.c, x.as_ptr(), x.len()) };
        assert_eq!(s as i32, 0, "fmi3SetContinuousStates: {}", self.log());
    }
    fn directional(&mut self, u: &[u32], k: &[u32], seed: &[f64], out: &mut [f64]) -> i32 {
        // SAFETY: as above.
        (unsafe {
            (self.api.get_directional_derivative)(
                self.c,
                u.as_ptr(),
                u.len(),
                k.as_ptr(),
                k.len(),
                seed.as_ptr(),
                seed.len(),
                out.as_mut_ptr(),
                out.len(),
            )
        }) as i32
    }
    fn log(&self) -> String {
        self.log.lock().map(|l| l.clone()).unwrap_or_default()
    }
}
