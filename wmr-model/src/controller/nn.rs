//! The three-layer neural network of docs/model.md §7 (paper eqs. 15, 23, 27, 28):
//! input x̄ (5), hidden layer of N2 sigmoids plus bias, output f̂ (2), and the
//! e-modified back-propagation tuning laws of Ŵ and V̂.
//!
//! Over 700 lines with its unit tests (660 of code): one cohesive thing, the
//! network and the tuning laws that update it, kept beside each other.

use nalgebra::{DMatrix, SVector, Vector2};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

/// x̄ = [1, φ̇_R, φ̇_L, κ1, κ2]ᵀ (docs/model.md §7).
pub type Xbar = SVector<f64, 5>;

/// Ŵ ((N2+1)×2) and V̂ (5×N2): the learning state, a continuous state of
/// the controller (docs/model.md §7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    pub w: DMatrix<f64>,
    pub v: DMatrix<f64>,
}

/// The forward pass at one x̄, and the buffers the kernels below work in
/// (sized on first use, then reused: no allocation per evaluation).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Forward {
    /// z = V̂ᵀ x̄ (N2).
    pub z: Vec<f64>,
    /// σ̂ = [1, sig(z1), …, sig(zN2)] (N2+1).
    pub sigma: Vec<f64>,
    /// The diagonal of σ̂′ below its zero first row: sig(zj)(1 − sig(zj)) (N2).
    pub dsigma: Vec<f64>,
    /// f̂ = Ŵᵀ σ̂.
    pub f_hat: Vector2<f64>,
    /// The kernels' buffers, hidden units padded to [`Layout::c`].
    k: Hidden,
    /// The weights and their rate in the packed layout (see [`Layout`]).
    packed: Vec<f64>,
    rate: Vec<f64>,
}

/// The hidden layer at one stage, [`Layout::c`] lanes each (the lanes
/// past N2 are kept at zero).
#[derive(Debug, Clone, PartialEq, Default)]
struct Hidden {
    /// z_j.
    z: Vec<f64>,
    /// σ̂_{j+1} = sig(z_j).
    s: Vec<f64>,
    /// σ̂′_j = sig(z_j)(1 − sig(z_j)).
    d: Vec<f64>,
    /// σ̂′_j z_j.
    sz: Vec<f64>,
    /// g_j = (Ŵ_{j+1,0} φ_0 + Ŵ_{j+1,1} φ_1) σ̂′_j.
    g: Vec<f64>,
}

/// Whether this processor has AVX (asked once).
#[cfg(target_arch = "x86_64")]
fn has_avx() -> bool {
    static HAS: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *HAS.get_or_init(|| std::arch::is_x86_feature_detected!("avx"))
}

/// A function compiled twice, for the baseline and for 256-bit AVX, and
/// chosen at run time. AVX adds, multiplies and divides doubles exactly as
/// SSE2 does (IEEE 754; no fused multiply-add, Rust never contracts), so
/// both give the same bits; AVX only puts four doubles through an
/// instruction. `NAME::base` is the baseline build (for tests that compare).
macro_rules! avx_dispatch {
    ($(#[$doc:meta])* $vis:vis fn $name:ident($($a:ident : $t:ty),* $(,)?) $(-> $r:ty)? $body:block) => {
        #[allow(dead_code)]
        $vis mod $name {
            #[allow(unused_imports)]
            use super::*;
            #[allow(clippy::too_many_arguments)]
            #[inline(always)]
            pub fn base($($a: $t),*) $(-> $r)? $body
            #[cfg(target_arch = "x86_64")]
            #[allow(clippy::too_many_arguments)]
            #[target_feature(enable = "avx")]
            pub fn avx($($a: $t),*) $(-> $r)? {
                base($($a),*)
            }
        }
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($a: $t),*) $(-> $r)? {
            #[cfg(target_arch = "x86_64")]
            if has_avx() {
                // SAFETY: the processor has AVX (checked at run time).
                return unsafe { $name::avx($($a),*) };
            }
            $name::base($($a),*)
        }
    };
}

/// Σ a_k b_k in the summation order of nalgebra's `dot` (0.34 and 0.35
/// alike; the first implementation used it through `tr_mul_to`): blocks of eight products
/// into eight accumulators, the accumulators added pairwise (0+4, 1+5, 2+6,
/// 3+7), then the remaining products one by one. Keeping this order keeps
/// every result bit-identical to that implementation while the loop stays a
/// plain slice loop.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    let n = a.len().min(b.len());
    let mut acc = [0.0f64; 8];
    let mut i = 0;
    while n - i >= 8 {
        for k in 0..8 {
            acc[k] += a[i + k] * b[i + k];
        }
        i += 8;
    }
    let mut res = 0.0;
    res += acc[0] + acc[4];
    res += acc[1] + acc[5];
    res += acc[2] + acc[6];
    res += acc[3] + acc[7];
    for k in i..n {
        res += a[k] * b[k];
    }
    res
}

/// The logistic function sig(z) = 1/(1 + e^−z).
#[inline]
pub fn sig(z: f64) -> f64 {
    1.0 / (1.0 + (-z).exp())
}

/// x̄ from the wheel speeds and κ.
pub fn xbar(wheels: &Vector2<f64>, kappa: &Vector2<f64>) -> Xbar {
    Xbar::from([1.0, wheels[0], wheels[1], kappa[0], kappa[1]])
}

/// The scalars of the tuning laws at one stage time: x̄, φ and α ‖φ‖.
/// They depend on the (held) measurement and the target only, not on the
/// weights, so the integration computes them once per distinct stage time.
#[derive(Debug, Clone, Copy, Default)]
pub struct StageInput {
    pub x: [f64; 5],
    pub phi: [f64; 2],
    /// α ‖φ‖.
    pub damp: f64,
}

impl StageInput {
    /// `alpha` · ‖φ‖ with nalgebra's norm, as the tuning law writes it.
    pub fn new(x: &Xbar, phi: &Vector2<f64>, alpha: f64) -> StageInput {
        StageInput {
            x: [x[0], x[1], x[2], x[3], x[4]],
            phi: [phi[0], phi[1]],
            damp: alpha * phi.norm(),
        }
    }
}

/// Where the kernels keep the weights: one slice holding Ŵ's bias row
/// (`[Ŵ_00, Ŵ_01, 0, 0]`), Ŵ's hidden rows column by column (`Ŵ_{j+1,k}`
/// at `4 + k c + j`), then V̂ row by row (`V̂_ij` at `4 + 2c + i c + j`),
/// every row of hidden units padded with zeros to `c`, N2 rounded up to a
/// multiple of four. With the hidden units contiguous and in whole groups
/// of four, z = V̂ᵀ x̄, σ̂′ and every rate run four units per AVX
/// instruction without remainders, and each element-wise update of the
/// integration is one loop over one slice. The padding lanes hold zeros
/// and their rates are zero, so they stay zero and never reach a result.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Layout {
    n: usize,
    c: usize,
}

impl Layout {
    #[inline(always)]
    fn of(n: usize) -> Layout {
        Layout {
            n,
            c: n.div_ceil(4) * 4,
        }
    }

    #[inline(always)]
    fn len(&self) -> usize {
        4 + 7 * self.c
    }

    fn pack(&self, w: &Weights, out: &mut [f64]) {
        let (n, c) = (self.n, self.c);
        let (w, v) = (w.w.as_slice(), w.v.as_slice());
        let out = &mut out[..self.len()];
        out.fill(0.0);
        for k in 0..2 {
            out[k] = w[k * (n + 1)];
            out[4 + k * c..4 + k * c + n].copy_from_slice(&w[k * (n + 1) + 1..(k + 1) * (n + 1)]);
        }
        let mut rows = Self::rows_mut(&mut out[4 + 2 * c..], c, n);
        for (j, col) in v.chunks_exact(5).enumerate() {
            for (row, &x) in rows.iter_mut().zip(col) {
                row[j] = x;
            }
        }
    }

    fn unpack(&self, p: &[f64], w: &mut Weights) {
        let (n, c) = (self.n, self.c);
        let (w, v) = (w.w.as_mut_slice(), w.v.as_mut_slice());
        for k in 0..2 {
            w[k * (n + 1)] = p[k];
            w[k * (n + 1) + 1..(k + 1) * (n + 1)].copy_from_slice(&p[4 + k * c..4 + k * c + n]);
        }
        let rows: [&[f64]; 5] = std::array::from_fn(|i| &p[4 + (2 + i) * c..4 + (2 + i) * c + n]);
        for (j, col) in v.chunks_exact_mut(5).enumerate() {
            for (x, row) in col.iter_mut().zip(rows) {
                *x = row[j];
            }
        }
    }

    /// V̂'s five rows in `p` (packed from V̂'s start), `n` long each.
    fn rows_mut(p: &mut [f64], c: usize, n: usize) -> [&mut [f64]; 5] {
        let (r0, p) = p.split_at_mut(c);
        let (r1, p) = p.split_at_mut(c);
        let (r2, p) = p.split_at_mut(c);
        let (r3, p) = p.split_at_mut(c);
        [
            &mut r0[..n],
            &mut r1[..n],
            &mut r2[..n],
            &mut r3[..n],
            &mut p[..n],
        ]
    }

    /// Whether every weight (not the padding) in `p` is finite.
    fn all_finite(&self, p: &[f64]) -> bool {
        let (n, c) = (self.n, self.c);
        p[..2].iter().all(|x| x.is_finite())
            && (0..7).all(|r| p[4 + r * c..4 + r * c + n].iter().all(|x| x.is_finite()))
    }
}

impl Hidden {
    fn fit(&mut self, c: usize) {
        for b in [
            &mut self.z,
            &mut self.s,
            &mut self.d,
            &mut self.sz,
            &mut self.g,
        ] {
            b.clear();
            b.resize(c, 0.0);
        }
    }

    /// z = V̂ᵀ x̄, σ̂, σ̂′ and σ̂′ z at the packed weights `p` (docs/model.md
    /// §7). Each z_j sums in [`dot`]'s order for five terms,
    /// ((((0 + V̂_0j x̄_0) + V̂_1j x̄_1) + …) + V̂_4j x̄_4), here for four j at
    /// once. Every length comes from the layout (constants where the
    /// caller's is), so the loops have known trip counts.
    #[inline(always)]
    fn eval(&mut self, l: Layout, p: &[f64], x: &[f64; 5]) {
        let Hidden { z, s, d, sz, .. } = self;
        hidden(l, &p[4 + 2 * l.c..4 + 7 * l.c], x, z, s, d, sz);
    }

    /// The rates of the tuning laws (packed like `p`), after
    /// [`Hidden::eval`] at the same weights (docs/model.md §7, paper eqs.
    /// 27, 28): dŴ_ik = H1 ((σ̂_i − σ̂′_i z_i) φ_k − α‖φ‖ Ŵ_ik) (the bias row
    /// has σ̂_0 = 1 and no σ̂′ term), dV̂_ij = H2 (x̄_i g_j − α‖φ‖ V̂_ij).
    ///
    /// Each group of four rates goes to `emit` with its packed index as it
    /// is computed (the integration folds it into its sums and next stage
    /// point there, instead of storing the rates and reading them back).
    #[inline(always)]
    fn rates(
        &mut self,
        l: Layout,
        p: &[f64],
        st: &StageInput,
        h1: f64,
        h2: f64,
        emit: impl FnMut(usize, [f64; 4]),
    ) {
        let Hidden { s, d, sz, g, .. } = self;
        rates(l, p, (s, d, sz), g, st, (h1, h2), emit);
    }
}

/// The kernel of [`Hidden::eval`] (the slices are arguments, so the
/// compiler knows they do not overlap; `vt` is V̂ packed).
#[inline(always)]
fn hidden(
    l: Layout,
    vt: &[f64],
    x: &[f64; 5],
    z: &mut [f64],
    s: &mut [f64],
    d: &mut [f64],
    sz: &mut [f64],
) {
    let (n, c) = (l.n, l.c);
    let (vt, z, s, d, sz) = (
        &vt[..5 * c],
        &mut z[..c],
        &mut s[..c],
        &mut d[..c],
        &mut sz[..c],
    );
    for q in (0..c / 4).map(|i| 4 * i) {
        let mut acc = [0.0; 4];
        for (i, &xi) in x.iter().enumerate() {
            let v = ld(vt, i * c + q);
            acc = lanes(|k| acc[k] + v[k] * xi);
        }
        st(z, q, acc);
    }
    // The exponentials one by one (libm), the rest four at a time.
    for (e, zj) in s[..n].iter_mut().zip(z.iter()) {
        *e = (-zj).exp();
    }
    for q in (0..c / 4).map(|i| 4 * i) {
        let (e, zq) = (ld(s, q), ld(z, q));
        let sg = lanes(|k| 1.0 / (1.0 + e[k]));
        let dq = lanes(|k| sg[k] * (1.0 - sg[k]));
        st(s, q, sg);
        st(d, q, dq);
        st(sz, q, lanes(|k| dq[k] * zq[k]));
    }
    // The padding lanes back to zero (their σ̂ would be 1/(1 + z) here).
    for b in [s, d, sz] {
        b[n..].fill(0.0);
    }
}

/// Four lanes of `a` from `i`.
#[inline(always)]
fn ld(a: &[f64], i: usize) -> [f64; 4] {
    let a = &a[i..i + 4];
    [a[0], a[1], a[2], a[3]]
}

/// Four lanes into `a` from `i`.
#[inline(always)]
fn st(a: &mut [f64], i: usize, v: [f64; 4]) {
    let [x0, x1, x2, x3] = v;
    let a = &mut a[i..i + 4];
    a[0] = x0;
    a[1] = x1;
    a[2] = x2;
    a[3] = x3;
}

/// `f` lane by lane: the kernels work on four hidden units at a time as
/// local arrays, which the compiler keeps in one AVX register (two SSE2
/// registers in the baseline build) — local arrays cannot overlap the
/// buffers, so nothing stops it from doing so.
#[inline(always)]
fn lanes(f: impl Fn(usize) -> f64) -> [f64; 4] {
    [f(0), f(1), f(2), f(3)]
}

/// The kernel of [`Hidden::rates`]: `(s, d, sz)` from [`hidden`], `g` its
/// buffer, `(h1, h2)` the learning rates.
#[inline(always)]
fn rates(
    l: Layout,
    p: &[f64],
    (s, d, sz): (&[f64], &[f64], &[f64]),
    g: &mut [f64],
    st_in: &StageInput,
    (h1, h2): (f64, f64),
    mut emit: impl FnMut(usize, [f64; 4]),
) {
    let c = l.c;
    let p = &p[..l.len()];
    let (s, d, sz, g) = (&s[..c], &d[..c], &sz[..c], &mut g[..c]);
    let (phi, damp) = (st_in.phi, st_in.damp);
    for q in (0..c / 4).map(|i| 4 * i) {
        let (w0, w1, dq) = (ld(p, 4 + q), ld(p, 4 + c + q), ld(d, q));
        st(g, q, lanes(|k| (w0[k] * phi[0] + w1[k] * phi[1]) * dq[k]));
    }
    let bias = |k: usize| h1 * ((1.0 - 0.0) * phi[k] - damp * p[k]);
    emit(0, [bias(0), bias(1), 0.0, 0.0]);
    for (k, &phik) in phi.iter().enumerate() {
        for q in (0..c / 4).map(|i| 4 * i) {
            let at = 4 + k * c + q;
            let (w, sq, szq) = (ld(p, at), ld(s, q), ld(sz, q));
            emit(at, lanes(|m| h1 * ((sq[m] - szq[m]) * phik - damp * w[m])));
        }
    }
    for (i, &xi) in st_in.x.iter().enumerate() {
        for q in (0..c / 4).map(|i| 4 * i) {
            let at = 4 + (2 + i) * c + q;
            let (v, gq) = (ld(p, at), ld(g, q));
            emit(at, lanes(|m| h2 * (xi * gq[m] - damp * v[m])));
        }
    }
}

impl Forward {
    /// Size the buffers for `n` hidden units (no allocation when they fit).
    fn fit(&mut self, n: usize) {
        if self.z.len() != n {
            let l = Layout::of(n);
            self.z = vec![0.0; n];
            self.sigma = vec![0.0; n + 1];
            self.dsigma = vec![0.0; n];
            self.k.fit(l.c);
            self.packed = vec![0.0; l.len()];
            self.rate = vec![0.0; l.len()];
        }
    }

    /// The hidden layer at `from` and x̄ (the public fields), and with
    /// `rate` = (H1, H2) the tuning law's rates into `self.rate`.
    fn eval(&mut self, from: &Weights, s: &StageInput, rate: Option<(f64, f64)>) {
        let n = from.n_hidden();
        let l = Layout::of(n);
        self.fit(n);
        l.pack(from, &mut self.packed);
        self.k.eval(l, &self.packed, &s.x);
        self.z.copy_from_slice(&self.k.z[..n]);
        self.sigma[0] = 1.0;
        self.sigma[1..].copy_from_slice(&self.k.s[..n]);
        self.dsigma.copy_from_slice(&self.k.d[..n]);
        if let Some((h1, h2)) = rate {
            let rate = &mut self.rate;
            self.k
                .rates(l, &self.packed, s, h1, h2, |at, k| st(rate, at, k));
        }
    }
}

/// The buffers of the weight integration over a step: the network's, the
/// weights at the start of the substep, two stage points, the running RK4
/// sum (all packed) and the stage inputs of the step.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    pub fwd: Forward,
    base: Vec<f64>,
    stage: [Vec<f64>; 2],
    sum: Vec<f64>,
    stages: Vec<StageInput>,
}

/// The packed buffers [`rk4`] works in.
struct Rk4Buffers<'a> {
    base: &'a mut [f64],
    s0: &'a mut [f64],
    s1: &'a mut [f64],
    sum: &'a mut [f64],
}

/// RK4 substeps of `dt` on the packed weights `base`, `stages` holding each
/// substep's inputs at t_k, t_k + dt/2 (both middle stages) and t_k + dt.
/// The arithmetic of docs/model.md §7's RK4 element by element, each
/// element-wise update one pass: stage points w + k·(dt/2), w + k·dt, the
/// sum ((k1 + 2 k2) + 2 k3) + k4 accumulated in that order, w += sum · dt/6.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn rk4(
    l: Layout,
    stages: &[StageInput],
    h1: f64,
    h2: f64,
    dt: f64,
    k: &mut Hidden,
    b: Rk4Buffers<'_>,
) {
    let len = l.len();
    let (base, s0, s1) = (&mut b.base[..len], &mut b.s0[..len], &mut b.s1[..len]);
    let sum = &mut b.sum[..len];
    let (half, dt6) = (0.5 * dt, dt / 6.0);
    for sti in stages.chunks_exact(3) {
        // k1 at the substep's start: sum = k1, stage = w + k1 dt/2.
        k.eval(l, base, &sti[0].x);
        k.rates(l, base, &sti[0], h1, h2, |at, r| {
            let w = ld(base, at);
            st(sum, at, r);
            st(s0, at, lanes(|m| w[m] + r[m] * half));
        });
        // k2 at the midpoint: sum += 2 k2, stage = w + k2 dt/2.
        k.eval(l, s0, &sti[1].x);
        k.rates(l, s0, &sti[1], h1, h2, |at, r| {
            let (w, a) = (ld(base, at), ld(sum, at));
            st(sum, at, lanes(|m| a[m] + r[m] * 2.0));
            st(s1, at, lanes(|m| w[m] + r[m] * half));
        });
        // k3 at the midpoint: sum += 2 k3, stage = w + k3 dt.
        k.eval(l, s1, &sti[1].x);
        k.rates(l, s1, &sti[1], h1, h2, |at, r| {
            let (w, a) = (ld(base, at), ld(sum, at));
            st(sum, at, lanes(|m| a[m] + r[m] * 2.0));
            st(s0, at, lanes(|m| w[m] + r[m] * dt));
        });
        // k4 at the end: w += (sum + k4) dt/6.
        k.eval(l, s0, &sti[2].x);
        k.rates(l, s0, &sti[2], h1, h2, |at, r| {
            let (w, a) = (ld(base, at), ld(sum, at));
            st(base, at, lanes(|m| w[m] + (a[m] + r[m] * 1.0) * dt6));
        });
    }
}

avx_dispatch! {
    /// The common size N2 = 10 (docs/model.md §7's default): [`rk4`] with
    /// every length a constant (unrolled, no bounds checks).
    fn rk4_n10(stages: &[StageInput], h1: f64, h2: f64, dt: f64, k: &mut Hidden, b: Rk4Buffers<'_>) {
        rk4(Layout::of(10), stages, h1, h2, dt, k, b)
    }
}

avx_dispatch! {
    /// Any other N2: [`rk4`] with the lengths known at run time.
    fn rk4_any(n: usize, stages: &[StageInput], h1: f64, h2: f64, dt: f64, k: &mut Hidden, b: Rk4Buffers<'_>) {
        rk4(Layout::of(n), stages, h1, h2, dt, k, b)
    }
}

impl Scratch {
    /// The stage inputs of a step with `substeps` substeps, to be filled
    /// by the caller (three per substep) before [`Scratch::integrate`].
    pub fn stage_inputs(&mut self, substeps: usize) -> &mut [StageInput] {
        self.stages.resize(3 * substeps, StageInput::default());
        &mut self.stages[..]
    }

    /// Size the buffers for `weights` and pack them into the base.
    fn load(&mut self, weights: &Weights) -> Layout {
        let l = Layout::of(weights.n_hidden());
        self.fwd.fit(l.n);
        let [s0, s1] = &mut self.stage;
        for b in [&mut self.base, &mut self.sum, s0, s1] {
            b.resize(l.len(), 0.0);
        }
        l.pack(weights, &mut self.base);
        l
    }

    /// The stage inputs, the network's buffers and the integration's, apart.
    fn parts(&mut self) -> (&[StageInput], &mut Hidden, Rk4Buffers<'_>) {
        let [s0, s1] = &mut self.stage;
        let b = Rk4Buffers {
            base: &mut self.base,
            s0,
            s1,
            sum: &mut self.sum,
        };
        (&self.stages, &mut self.fwd.k, b)
    }

    /// RK4 over the stage inputs filled in by [`Scratch::stage_inputs`] with
    /// substeps of `dt`, gains H1, H2. The weights are updated only when all
    /// results are finite; the return value says whether they were.
    pub fn integrate(&mut self, weights: &mut Weights, dt: f64, h1: f64, h2: f64) -> bool {
        let l = self.load(weights);
        let (stages, k, b) = self.parts();
        if l.n == 10 {
            rk4_n10(stages, h1, h2, dt, k, b);
        } else {
            rk4_any(l.n, stages, h1, h2, dt, k, b);
        }
        let finite = l.all_finite(&self.base);
        if finite {
            l.unpack(&self.base, weights);
        }
        finite
    }
}

impl Weights {
    /// Initial weights uniform in [lo, hi] from ChaCha8 seeded with `seed`
    /// (`seed_from_u64`, rand_chacha 0.9: the same numbers on every platform).
    /// Each draw is the top 53 bits of a `u64` scaled to [0, 1). Order: Ŵ
    /// row by row, then V̂ row by row. With lo = hi every weight is lo.
    pub fn init(n_hidden: usize, lo: f64, hi: f64, seed: u64) -> Weights {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut draw = || lo + (hi - lo) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64);
        let mut w = DMatrix::zeros(n_hidden + 1, 2);
        for i in 0..n_hidden + 1 {
            for j in 0..2 {
                w[(i, j)] = draw();
            }
        }
        let mut v = DMatrix::zeros(5, n_hidden);
        for i in 0..5 {
            for j in 0..n_hidden {
                v[(i, j)] = draw();
            }
        }
        Weights { w, v }
    }

    /// N2.
    pub fn n_hidden(&self) -> usize {
        self.v.ncols()
    }

    /// Whether the shapes belong together ((N2+1)×2 and 5×N2).
    pub fn shapes_match(&self) -> bool {
        self.w.ncols() == 2 && self.v.nrows() == 5 && self.w.nrows() == self.v.ncols() + 1
    }

    pub fn is_finite(&self) -> bool {
        self.w.as_slice().iter().all(|x| x.is_finite())
            && self.v.as_slice().iter().all(|x| x.is_finite())
    }

    /// The forward pass (docs/model.md §7).
    pub fn forward(&self, x: &Xbar) -> Forward {
        let mut f = Forward::default();
        self.forward_into(x, &mut f);
        f
    }

    /// dŴ/dt = H1 (σ̂ φᵀ − σ̂′ V̂ᵀ x̄ φᵀ − α ‖φ‖ Ŵ) and
    /// dV̂/dt = H2 (x̄ φᵀ Ŵᵀ σ̂′ − α ‖φ‖ V̂) (docs/model.md §7, paper eqs. 27, 28).
    pub fn derivative(
        &self,
        x: &Xbar,
        phi: &Vector2<f64>,
        h1: f64,
        h2: f64,
        alpha: f64,
    ) -> Weights {
        let mut out = self.clone();
        self.derivative_into(&mut Forward::default(), x, phi, h1, h2, alpha, &mut out);
        out
    }

    /// The forward pass into `f`'s existing buffers (no allocation once
    /// they have the right size); the arithmetic of docs/model.md §7.
    pub fn forward_into(&self, x: &Xbar, f: &mut Forward) {
        let rows = self.n_hidden() + 1;
        f.eval(self, &StageInput::new(x, &Vector2::zeros(), 0.0), None);
        let w = self.w.as_slice();
        f.f_hat = Vector2::new(dot(&w[..rows], &f.sigma), dot(&w[rows..2 * rows], &f.sigma));
    }

    /// [`Weights::derivative`] into `out` (shaped like `self`), with `fwd`'s
    /// buffers (it holds the forward pass at `x` afterwards, without f̂).
    #[allow(clippy::too_many_arguments)]
    pub fn derivative_into(
        &self,
        fwd: &mut Forward,
        x: &Xbar,
        phi: &Vector2<f64>,
        h1: f64,
        h2: f64,
        alpha: f64,
        out: &mut Weights,
    ) {
        fwd.eval(self, &StageInput::new(x, phi, alpha), Some((h1, h2)));
        Layout::of(self.n_hidden()).unpack(&fwd.rate, out);
    }
}

impl Weights {
    /// The directional derivative of the tuning law (docs/model.md §7,
    /// §14): how dŴ/dt and dV̂/dt move when the weights move by `dw`, x̄ by
    /// `dx` and φ by `dphi`, into `out` (shaped like `self`). Plain loops
    /// over the equations, differentiated line by line (with
    /// d sig = σ′ dz and d σ′ = σ′ (1 − 2 sig) dz); not on the hot path
    /// (an importer's Jacobian asks for it), checked against differences
    /// of [`Weights::derivative`].
    #[allow(clippy::too_many_arguments)]
    pub fn derivative_tangent(
        &self,
        dw: &Weights,
        x: &Xbar,
        dx: &[f64; 5],
        phi: &Vector2<f64>,
        dphi: &Vector2<f64>,
        (h1, h2, alpha): (f64, f64, f64),
        out: &mut Weights,
    ) {
        let norm = phi.norm();
        let dnorm = if norm > 0.0 {
            phi.dot(dphi) / norm
        } else {
            0.0
        };
        let (damp, ddamp) = (alpha * norm, alpha * dnorm);
        let (w, v, dwm, dvm) = (&self.w, &self.v, &dw.w, &dw.v);
        // The bias row: H1 (φᵀ − α ‖φ‖ Ŵ_0).
        for k in 0..2 {
            out.w[(0, k)] = h1 * (dphi[k] - (ddamp * w[(0, k)] + damp * dwm[(0, k)]));
        }
        for j in 0..self.n_hidden() {
            let z: f64 = (0..5).map(|i| v[(i, j)] * x[i]).sum();
            let dz: f64 = (0..5).map(|i| dvm[(i, j)] * x[i] + v[(i, j)] * dx[i]).sum();
            let s = sig(z);
            let d = s * (1.0 - s);
            let (ds, dd) = (d * dz, d * (1.0 - 2.0 * s) * dz);
            // Ŵ's hidden rows: H1 ((σ̂ − σ̂′ z) φᵀ − α ‖φ‖ Ŵ).
            let (a, da) = (s - d * z, ds - dd * z - d * dz);
            for k in 0..2 {
                out.w[(j + 1, k)] = h1
                    * (da * phi[k] + a * dphi[k]
                        - (ddamp * w[(j + 1, k)] + damp * dwm[(j + 1, k)]));
            }
            // V̂: H2 (x̄ g_j − α ‖φ‖ V̂) with g_j = (Ŵ_{j+1} · φ) σ̂′_j.
            let wphi = w[(j + 1, 0)] * phi[0] + w[(j + 1, 1)] * phi[1];
            let dwphi = dwm[(j + 1, 0)] * phi[0]
                + w[(j + 1, 0)] * dphi[0]
                + dwm[(j + 1, 1)] * phi[1]
                + w[(j + 1, 1)] * dphi[1];
            let (g, dg) = (wphi * d, dwphi * d + wphi * dd);
            for i in 0..5 {
                out.v[(i, j)] =
                    h2 * (dx[i] * g + x[i] * dg - (ddamp * v[(i, j)] + damp * dvm[(i, j)]));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_and_constant_initialization() {
        let w = Weights::init(10, 0.5, 0.5, 7);
        assert_eq!((w.w.nrows(), w.w.ncols()), (11, 2));
        assert_eq!((w.v.nrows(), w.v.ncols()), (5, 10));
        assert!(w.w.iter().chain(w.v.iter()).all(|&x| x == 0.5));
        assert!(w.shapes_match());
        let d = w.derivative(&Xbar::zeros(), &Vector2::new(1.0, 2.0), 10.0, 10.0, 0.5);
        assert_eq!(
            (d.w.nrows(), d.w.ncols(), d.v.nrows(), d.v.ncols()),
            (11, 2, 5, 10)
        );
    }

    #[test]
    fn seeded_weights_are_reproducible_and_in_range() {
        let a = Weights::init(10, 0.0, 1.0, 1);
        assert_eq!(a, Weights::init(10, 0.0, 1.0, 1));
        assert_ne!(a, Weights::init(10, 0.0, 1.0, 2));
        assert!(a
            .w
            .iter()
            .chain(a.v.iter())
            .all(|&x| (0.0..1.0).contains(&x)));
        // Pin the generator: the first draw of seed 1 never changes.
        let first = a.w[(0, 0)];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert_eq!(first, (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64);
    }

    /// f̂ with constant weights c: every hidden unit is sig(c·Σx̄), so
    /// f̂_k = c (1 + N2 sig(c Σ x̄)).
    #[test]
    fn f_hat_with_constant_weights_by_hand() {
        let c = 0.3;
        let w = Weights::init(4, c, c, 0);
        let x = Xbar::from([1.0, 2.0, -1.0, 0.5, 0.25]);
        let s = sig(c * x.sum());
        let fwd = w.forward(&x);
        let expected = c * (1.0 + 4.0 * s);
        assert!((fwd.f_hat[0] - expected).abs() < 1e-14);
        assert!((fwd.f_hat[1] - expected).abs() < 1e-14);
        assert!((fwd.dsigma[2] - s * (1.0 - s)).abs() < 1e-15);
    }

    /// The kernels with N2 = 10 as a constant and with N2 known at run
    /// time, each for the baseline and for AVX, give the same bits (same
    /// arithmetic, same order); and the dot product keeps nalgebra's order.
    #[test]
    fn constant_and_run_time_sizes_agree_bit_for_bit() {
        let w0 = Weights::init(10, -2.0, 2.0, 5);
        let stages: Vec<StageInput> = (0..30)
            .map(|k| {
                let x = Xbar::from([1.0, 3.7 - 0.1 * k as f64, -2.2, 0.9, -1.4 + 0.05 * k as f64]);
                StageInput::new(&x, &Vector2::new(0.3, -0.8 + 0.01 * k as f64), 0.5)
            })
            .collect();
        let run = |which: usize| {
            let mut sc = Scratch::default();
            sc.stage_inputs(10).copy_from_slice(&stages);
            let mut w = w0.clone();
            let l = sc.load(&w);
            let (st, k, b) = sc.parts();
            match which {
                0 => rk4_n10(st, 10.0, 7.0, 1e-4, k, b),
                1 => rk4_n10::base(st, 10.0, 7.0, 1e-4, k, b),
                2 => rk4_any(10, st, 10.0, 7.0, 1e-4, k, b),
                _ => rk4_any::base(10, st, 10.0, 7.0, 1e-4, k, b),
            }
            l.unpack(&sc.base, &mut w);
            run_bits(&w)
        };
        let first = run(0);
        assert_ne!(first, run_bits(&w0));
        for which in 1..4 {
            assert_eq!(run(which), first, "variant {which}");
        }
        let a: Vec<f64> = (0..11).map(|k| 0.1 + k as f64 / 3.0).collect();
        let b: Vec<f64> = (0..11).map(|k| 1e-3 * (k as f64 - 5.0).powi(3)).collect();
        let na =
            nalgebra::DVector::from_vec(a.clone()).dot(&nalgebra::DVector::from_vec(b.clone()));
        assert_eq!(dot(&a, &b).to_bits(), na.to_bits());
        let (a5, b5) = (&a[..5], &b[..5]);
        let na5 = DMatrix::from_column_slice(5, 1, a5).tr_mul(&Xbar::from_column_slice(b5))[0];
        assert_eq!(dot(a5, b5).to_bits(), na5.to_bits());
    }

    fn run_bits(w: &Weights) -> Vec<u64> {
        w.w.iter().chain(w.v.iter()).map(|x| x.to_bits()).collect()
    }

    /// Packing and unpacking are inverse; the padding is zero.
    #[test]
    fn packing_round_trips() {
        let w = Weights::init(5, -1.0, 1.0, 3);
        let l = Layout::of(5);
        assert_eq!((l.c, l.len()), (8, 60));
        let mut p = vec![f64::NAN; l.len()];
        l.pack(&w, &mut p);
        assert_eq!(p[4 + 2 * 8 + 8 + 2], w.v[(1, 2)], "V̂ row by row after Ŵ");
        assert_eq!(
            p[4 + 8 + 3],
            w.w[(4, 1)],
            "Ŵ's hidden rows column by column"
        );
        assert!(p[4 + 5..4 + 8].iter().all(|&x| x == 0.0));
        assert!(l.all_finite(&p));
        let mut back = Weights::init(5, 0.0, 0.0, 0);
        l.unpack(&p, &mut back);
        assert_eq!(back, w);
        p[4 + 6] = f64::NAN;
        assert!(l.all_finite(&p), "the padding is not a weight");
        p[4 + 4] = f64::INFINITY;
        assert!(!l.all_finite(&p));
    }

    /// The tuning laws against a direct matrix evaluation of eqs. 27, 28.
    #[test]
    fn derivative_matches_the_matrix_formulas() {
        let w = Weights::init(3, -0.5, 0.5, 11);
        let x = Xbar::from([1.0, 0.4, -0.7, 1.5, -2.0]);
        let phi = Vector2::new(0.3, -0.8);
        let (h1, h2, alpha) = (10.0, 7.0, 0.5);
        let fwd = w.forward(&x);
        let d = w.derivative(&x, &phi, h1, h2, alpha);
        let n = 3;
        let mut sp = DMatrix::zeros(n + 1, n);
        for j in 0..n {
            sp[(j + 1, j)] = fwd.dsigma[j];
        }
        let xd = DMatrix::from_column_slice(5, 1, x.as_slice());
        let phid = DMatrix::from_column_slice(2, 1, phi.as_slice());
        let sig = DMatrix::from_column_slice(n + 1, 1, fwd.sigma.as_slice());
        let nphi = phi.norm();
        let dw = (&sig * phid.transpose()
            - &sp * w.v.transpose() * &xd * phid.transpose()
            - &w.w * (alpha * nphi))
            * h1;
        let dv = (&xd * phid.transpose() * w.w.transpose() * &sp - &w.v * (alpha * nphi)) * h2;
        assert!((dw - d.w).norm() < 1e-13);
        assert!((dv - d.v).norm() < 1e-13);
    }
}
