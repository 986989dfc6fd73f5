//! What both fuzzers share: the report, the random source, the status
//! check and the Model Exchange state-vector calls, whose C signature is
//! the same in FMI 2.0 and 3.0 (instance pointer, array, length).

use std::ptr::{null, null_mut};

use rand_chacha::ChaCha8Rng;
use rand_core::RngCore;

use fmi_export::ffi::fmi2Status;

/// What a fuzz run did.
#[derive(Debug, Default, Clone)]
pub struct Report {
    pub sequences: u64,
    pub calls: u64,
    /// Count per status (OK, Warning, Discard, Error, Fatal).
    pub statuses: [u64; 5],
    pub instantiations_refused: u64,
}

/// The fuzzers' random source (shared with `fuzz3`).
pub(crate) struct Rng(pub(crate) ChaCha8Rng);

impl Rng {
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        self.0.next_u64() % n.max(1)
    }
    pub(crate) fn chance(&mut self, percent: u64) -> bool {
        self.below(100) < percent
    }
    pub(crate) fn real(&mut self) -> f64 {
        const SPECIAL: [f64; 10] = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            1e-300,
            1e300,
            -1e300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        if self.chance(30) {
            SPECIAL[self.below(SPECIAL.len() as u64) as usize]
        } else {
            (self.0.next_u64() as f64 / u64::MAX as f64 - 0.5) * 20.0
        }
    }
    pub(crate) fn step(&mut self) -> f64 {
        const H: [f64; 10] = [
            1e-3,
            1e-3,
            2e-3,
            1e-4,
            1e-9,
            0.0,
            -1e-3,
            f64::NAN,
            f64::INFINITY,
            1e300,
        ];
        H[self.below(H.len() as u64) as usize]
    }
}

/// Checks a status and counts it.
pub(crate) fn status(report: &mut Report, s: fmi2Status) -> fmi2Status {
    report.calls += 1;
    let i = s as usize;
    assert!(i <= 4, "illegal status {s:?}");
    report.statuses[i] += 1;
    s
}

pub(crate) fn same(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The state-vector functions of Model Exchange have the same C signature
/// in FMI 2.0 and 3.0 (instance pointer, array, length).
pub(crate) type SetVector =
    unsafe extern "C" fn(*mut std::ffi::c_void, *const f64, usize) -> fmi2Status;
pub(crate) type GetVector =
    unsafe extern "C" fn(*mut std::ffi::c_void, *mut f64, usize) -> fmi2Status;

/// A random length: mostly `nx`, sometimes a wrong one.
fn length(rng: &mut Rng, nx: usize) -> usize {
    if rng.chance(85) {
        nx
    } else {
        rng.below(nx as u64 + 3) as usize
    }
}

/// Set the continuous states (`func` names `set` in the message) to random
/// values, with a right or wrong length or NULL; a refused set must leave
/// the states bit-identical.
///
/// # Safety
/// `c` must be a live instance of the FMU whose functions `set` and `get` are.
pub(crate) unsafe fn set_states(
    rng: &mut Rng,
    report: &mut Report,
    c: *mut std::ffi::c_void,
    nx: usize,
    set: SetVector,
    get: GetVector,
    func: &str,
) {
    let n = length(rng, nx);
    let x: Vec<f64> = (0..n).map(|_| rng.real()).collect();
    let mut before = vec![0.0; nx];
    // SAFETY: the caller's instance; arrays of the lengths passed.
    unsafe {
        let readable = get(c, before.as_mut_ptr(), nx) == fmi2Status::OK;
        let p = if rng.chance(5) { null() } else { x.as_ptr() };
        if status(report, set(c, p, n)) == fmi2Status::Error && readable {
            let mut after = vec![0.0; nx];
            assert_eq!(get(c, after.as_mut_ptr(), nx), fmi2Status::OK);
            assert!(same(&before, &after), "a refused {func} changed the states");
        }
    }
}

/// One of `getters` (derivatives, states, nominals) with a right or wrong
/// length or NULL.
///
/// # Safety
/// `c` must be a live instance of the FMU whose functions the getters are.
pub(crate) unsafe fn get_vector(
    rng: &mut Rng,
    report: &mut Report,
    c: *mut std::ffi::c_void,
    nx: usize,
    getters: &[GetVector],
) {
    let n = length(rng, nx);
    let mut out = vec![0.0; n];
    let p = if rng.chance(5) {
        null_mut()
    } else {
        out.as_mut_ptr()
    };
    let get = getters[rng.below(getters.len() as u64) as usize];
    // SAFETY: the caller's instance; `out` holds `n` values (or is NULL).
    status(report, unsafe { get(c, p, n) });
}
