//! The three-layer neural network of docs/model.md §7 (paper eqs. 15, 23, 27, 28):
//! input x̄ (5), hidden layer of N2 sigmoids plus bias, output f̂ (2), and the
//! e-modified back-propagation tuning laws of Ŵ and V̂.

use nalgebra::{DMatrix, DVector, SVector, Vector2};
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

/// The forward pass at one x̄.
#[derive(Debug, Clone, PartialEq)]
pub struct Forward {
    /// z = V̂ᵀ x̄ (N2).
    pub z: DVector<f64>,
    /// σ̂ = [1, sig(z1), …, sig(zN2)] (N2+1).
    pub sigma: DVector<f64>,
    /// The diagonal of σ̂′ below its zero first row: sig(zj)(1 − sig(zj)) (N2).
    pub dsigma: DVector<f64>,
    /// f̂ = Ŵᵀ σ̂.
    pub f_hat: Vector2<f64>,
}

/// Whether this processor has AVX (asked once).
#[cfg(target_arch = "x86_64")]
fn has_avx() -> bool {
    static HAS: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *HAS.get_or_init(|| std::arch::is_x86_feature_detected!("avx"))
}

/// A function compiled twice, for the baseline and for 256-bit AVX, and
/// chosen at run time. AVX adds and multiplies doubles exactly as SSE2
/// does (IEEE 754; no fused multiply-add, Rust never contracts), so both
/// give the same bits; AVX only puts four doubles through an instruction.
/// `NAME::base` is the baseline build (for tests that compare the two).
macro_rules! avx_dispatch {
    ($vis:vis fn $name:ident($($a:ident : $t:ty),* $(,)?) $body:block) => {
        #[allow(dead_code)]
        $vis mod $name {
            #[allow(unused_imports)]
            use super::*;
            #[allow(clippy::too_many_arguments)]
            #[inline(always)]
            pub fn base($($a: $t),*) $body
            #[cfg(target_arch = "x86_64")]
            #[allow(clippy::too_many_arguments)]
            #[target_feature(enable = "avx")]
            pub fn avx($($a: $t),*) {
                base($($a),*)
            }
        }
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($a: $t),*) {
            #[cfg(target_arch = "x86_64")]
            if has_avx() {
                // SAFETY: the processor has AVX (checked at run time).
                return unsafe { $name::avx($($a),*) };
            }
            $name::base($($a),*)
        }
    };
}

/// Σ a_k b_k in the summation order of nalgebra 0.35's `dot` (which the
/// first implementation used through `tr_mul_to`): blocks of eight products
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
        fwd: &Forward,
        x: &Xbar,
        phi: &Vector2<f64>,
        h1: f64,
        h2: f64,
        alpha: f64,
    ) -> Weights {
        let mut out = self.clone();
        self.derivative_into(fwd, x, phi, h1, h2, alpha, &mut out);
        out
    }

    /// self + k · d.
    pub fn plus_scaled(&self, d: &Weights, k: f64) -> Weights {
        let mut out = self.clone();
        self.plus_scaled_into(d, k, &mut out);
        out
    }

    /// out = self + k · d, elementwise, into existing storage. Plain slice
    /// loops (nalgebra's generic iterators cost ~40 instructions an element
    /// here); the same arithmetic, element by element.
    pub fn plus_scaled_into(&self, d: &Weights, k: f64, out: &mut Weights) {
        avx_dispatch! {
            fn lanes(o: &mut [f64], a: &[f64], b: &[f64], k: f64) {
                for ((o, a), b) in o.iter_mut().zip(a).zip(b) {
                    *o = a + b * k;
                }
            }
        }
        lanes(out.w.as_mut_slice(), self.w.as_slice(), d.w.as_slice(), k);
        lanes(out.v.as_mut_slice(), self.v.as_slice(), d.v.as_slice(), k);
    }

    /// The RK4 update self += (((k1 + 2 k2) + 2 k3) + k4) · dt6 in one pass,
    /// element by element in that order (the arithmetic of four
    /// `add_scaled` passes, so the same bits, without three of the passes).
    pub fn rk4_update(&mut self, k: [&Weights; 4], dt6: f64) {
        avx_dispatch! {
            fn lanes(w: &mut [f64], k1: &[f64], k2: &[f64], k3: &[f64], k4: &[f64], dt6: f64) {
                for ((((w, a), b), c), d) in w.iter_mut().zip(k1).zip(k2).zip(k3).zip(k4) {
                    let s = ((a + b * 2.0) + c * 2.0) + d * 1.0;
                    *w += s * dt6;
                }
            }
        }
        let [k1, k2, k3, k4] = k;
        lanes(
            self.w.as_mut_slice(),
            k1.w.as_slice(),
            k2.w.as_slice(),
            k3.w.as_slice(),
            k4.w.as_slice(),
            dt6,
        );
        lanes(
            self.v.as_mut_slice(),
            k1.v.as_slice(),
            k2.v.as_slice(),
            k3.v.as_slice(),
            k4.v.as_slice(),
            dt6,
        );
    }

    /// self += k · d (same arithmetic as `self.plus_scaled(d, k)`).
    pub fn add_scaled(&mut self, d: &Weights, k: f64) {
        fn lanes(a: &mut [f64], b: &[f64], k: f64) {
            for (a, b) in a.iter_mut().zip(b) {
                *a += b * k;
            }
        }
        lanes(self.w.as_mut_slice(), d.w.as_slice(), k);
        lanes(self.v.as_mut_slice(), d.v.as_slice(), k);
    }

    /// The forward pass into `f`'s existing buffers (no allocation once
    /// they have the right size); the arithmetic of docs/model.md §7.
    pub fn forward_into(&self, x: &Xbar, f: &mut Forward) {
        let n = self.n_hidden();
        if f.z.len() != n {
            *f = Forward {
                z: DVector::zeros(n),
                sigma: DVector::zeros(n + 1),
                dsigma: DVector::zeros(n),
                f_hat: Vector2::zeros(),
            };
        }
        let (v, w, x) = (self.v.as_slice(), self.w.as_slice(), x.as_slice());
        let (z, sigma, dsigma) = (
            f.z.as_mut_slice(),
            f.sigma.as_mut_slice(),
            f.dsigma.as_mut_slice(),
        );
        let mut f_hat = [0.0; 2];
        if n == fixed::N {
            fixed::forward(v, w, x, z, sigma, dsigma, &mut f_hat);
        } else {
            forward_any(n, v, w, x, z, sigma, dsigma, &mut f_hat);
        }
        f.f_hat = Vector2::new(f_hat[0], f_hat[1]);
    }

    /// [`Weights::derivative`] into `out` (shaped like `self`).
    #[allow(clippy::too_many_arguments)]
    pub fn derivative_into(
        &self,
        fwd: &Forward,
        x: &Xbar,
        phi: &Vector2<f64>,
        h1: f64,
        h2: f64,
        alpha: f64,
        out: &mut Weights,
    ) {
        let n = self.n_hidden();
        let damp = alpha * phi.norm();
        let phi = [phi[0], phi[1]];
        let (w, v) = (self.w.as_slice(), self.v.as_slice());
        let (sigma, dsigma, z) = (
            fwd.sigma.as_slice(),
            fwd.dsigma.as_slice(),
            fwd.z.as_slice(),
        );
        let (ow, ov) = (out.w.as_mut_slice(), out.v.as_mut_slice());
        let rates = Rates { h1, h2, damp, phi };
        if n == fixed::N {
            fixed::derivative(&rates, w, v, sigma, dsigma, z, x.as_slice(), ow, ov);
        } else {
            derivative_any(n, &rates, w, v, sigma, dsigma, z, x.as_slice(), ow, ov);
        }
    }
}

/// The scalars of the tuning laws at one stage.
struct Rates {
    h1: f64,
    h2: f64,
    /// α ‖φ‖.
    damp: f64,
    phi: [f64; 2],
}

/// The kernels of the network written once, as a macro over the sizes, so
/// that the common size gets fixed-size arrays (the compiler unrolls and
/// vectorises the element-wise loops, no bounds checks) and every other
/// size the same code on slices. Both do the same arithmetic in the same
/// order (docs/model.md §7; the dot products in nalgebra's order, see [`dot`]),
/// hence the same bits.
macro_rules! kernels {
    ($forward:ident, $derivative:ident, $($arr:tt)*) => {
        /// z = V̂ᵀ x̄, σ̂ and σ̂′, f̂ = Ŵᵀ σ̂ (V̂ and Ŵ column-major).
        #[allow(clippy::too_many_arguments)]
        #[inline(always)]
        fn $forward(
            v: &$($arr)*![5],
            w: &$($arr)*![2, 1],
            x: &[f64],
            z: &mut $($arr)*![1],
            sigma: &mut $($arr)*![1, 1],
            dsigma: &mut $($arr)*![1],
            f_hat: &mut [f64; 2],
        ) {
            let (n, rows) = (z.len(), sigma.len());
            for j in 0..n {
                z[j] = dot(&v[5 * j..5 * j + 5], &x[..5]);
            }
            sigma[0] = 1.0;
            for j in 0..n {
                let s = sig(z[j]);
                sigma[j + 1] = s;
                dsigma[j] = s * (1.0 - s);
            }
            for k in 0..2 {
                f_hat[k] = dot(&w[k * rows..(k + 1) * rows], &sigma[..]);
            }
        }

        /// dŴ/dt and dV̂/dt (paper eqs. 27, 28) into `ow`, `ov`.
        #[allow(clippy::too_many_arguments)]
        #[inline(always)]
        fn $derivative(
            r: &Rates,
            w: &$($arr)*![2, 1],
            v: &$($arr)*![5],
            sigma: &$($arr)*![1, 1],
            dsigma: &$($arr)*![1],
            z: &$($arr)*![1],
            x: &[f64],
            ow: &mut $($arr)*![2, 1],
            ov: &mut $($arr)*![5],
        ) {
            let (n, rows) = (z.len(), sigma.len());
            // σ̂′ V̂ᵀ x̄ = σ̂′ z: zero in the bias row.
            for k in 0..2 {
                ow[k * rows] = r.h1 * ((sigma[0] - 0.0) * r.phi[k] - r.damp * w[k * rows]);
                for i in 1..rows {
                    let sz = dsigma[i - 1] * z[i - 1];
                    ow[k * rows + i] =
                        r.h1 * ((sigma[i] - sz) * r.phi[k] - r.damp * w[k * rows + i]);
                }
            }
            for j in 0..n {
                let g = (w[j + 1] * r.phi[0] + w[rows + j + 1] * r.phi[1]) * dsigma[j];
                for i in 0..5 {
                    ov[5 * j + i] = r.h2 * (x[i] * g - r.damp * v[5 * j + i]);
                }
            }
        }
    };
}

/// The common size N2 = 10 (docs/model.md §7's default) on arrays.
mod fixed {
    #[cfg(target_arch = "x86_64")]
    use super::has_avx;
    use super::{dot, sig, Rates};

    pub const N: usize = 10;

    /// An array type of `k·N (+ m)` elements.
    macro_rules! arr {
        [$k:expr] => { [f64; $k * N] };
        [$k:expr, $m:expr] => { [f64; $k * (N + $m)] };
    }

    kernels!(forward_k, derivative_k, arr);

    fn a<const L: usize>(s: &[f64]) -> &[f64; L] {
        s.try_into().expect("sized by the caller")
    }

    fn m<const L: usize>(s: &mut [f64]) -> &mut [f64; L] {
        s.try_into().expect("sized by the caller")
    }

    avx_dispatch! {
        pub(super) fn forward(
            v: &[f64],
            w: &[f64],
            x: &[f64],
            z: &mut [f64],
            sigma: &mut [f64],
            dsigma: &mut [f64],
            f_hat: &mut [f64; 2],
        ) {
            forward_k(a(v), a(w), x, m(z), m(sigma), m(dsigma), f_hat)
        }
    }

    avx_dispatch! {
        pub(super) fn derivative(
            r: &Rates,
            w: &[f64],
            v: &[f64],
            sigma: &[f64],
            dsigma: &[f64],
            z: &[f64],
            x: &[f64],
            ow: &mut [f64],
            ov: &mut [f64],
        ) {
            derivative_k(r, a(w), a(v), a(sigma), a(dsigma), a(z), x, m(ow), m(ov))
        }
    }
}

/// Any other size, on slices.
macro_rules! slice_of {
    [$($t:tt)*] => { [f64] };
}
kernels!(forward_slices, derivative_slices, slice_of);

#[allow(clippy::too_many_arguments)]
fn forward_any(
    n: usize,
    v: &[f64],
    w: &[f64],
    x: &[f64],
    z: &mut [f64],
    sigma: &mut [f64],
    dsigma: &mut [f64],
    f_hat: &mut [f64; 2],
) {
    forward_slices(
        &v[..5 * n],
        &w[..2 * (n + 1)],
        x,
        &mut z[..n],
        &mut sigma[..n + 1],
        &mut dsigma[..n],
        f_hat,
    )
}

#[allow(clippy::too_many_arguments)]
fn derivative_any(
    n: usize,
    r: &Rates,
    w: &[f64],
    v: &[f64],
    sigma: &[f64],
    dsigma: &[f64],
    z: &[f64],
    x: &[f64],
    ow: &mut [f64],
    ov: &mut [f64],
) {
    derivative_slices(
        r,
        &w[..2 * (n + 1)],
        &v[..5 * n],
        &sigma[..n + 1],
        &dsigma[..n],
        &z[..n],
        x,
        &mut ow[..2 * (n + 1)],
        &mut ov[..5 * n],
    )
}

/// Empty (no allocation: the integration takes its scratch out and puts it
/// back every step); [`Weights::forward_into`] sizes it on first use.
impl Default for Forward {
    fn default() -> Self {
        Forward {
            z: DVector::zeros(0),
            sigma: DVector::zeros(0),
            dsigma: DVector::zeros(0),
            f_hat: Vector2::zeros(),
        }
    }
}

/// Buffers of the weight integration, sized once: the forward pass, the
/// four RK4 stage derivatives, the stage point and a copy of the weights
/// at the start of the step (to keep them if the step goes non-finite).
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    pub fwd: Forward,
    /// k1, k2, k3, k4, stage, saved.
    bufs: Vec<Weights>,
}

impl Scratch {
    /// Make the buffers fit weights shaped like `w`.
    pub fn fit(&mut self, w: &Weights) {
        let fits = self
            .bufs
            .first()
            .is_some_and(|s| s.w.shape() == w.w.shape() && s.v.shape() == w.v.shape());
        if !fits {
            self.bufs = vec![w.clone(); 6];
        }
    }

    /// The forward buffers and [k1, k2, k3, k4, stage, saved], after [`Scratch::fit`].
    pub fn parts(&mut self) -> (&mut Forward, &mut [Weights]) {
        (&mut self.fwd, &mut self.bufs)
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
        let fwd = w.forward(&Xbar::from([1.0, 2.0, 3.0, 0.1, -0.2]));
        let d = w.derivative(
            &fwd,
            &Xbar::zeros(),
            &Vector2::new(1.0, 2.0),
            10.0,
            10.0,
            0.5,
        );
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

    /// The fixed-size kernels of the common size and the slice kernels of
    /// every other size give the same bits (same arithmetic, same order).
    #[test]
    fn fixed_and_slice_kernels_agree_bit_for_bit() {
        let w = Weights::init(fixed::N, -2.0, 2.0, 5);
        let x = Xbar::from([1.0, 3.7, -2.2, 0.9, -1.4]);
        let n = fixed::N;
        let (mut z1, mut s1, mut d1, mut f1) =
            (vec![0.0; n], vec![0.0; n + 1], vec![0.0; n], [0.0; 2]);
        let (mut z2, mut s2, mut d2, mut f2) = (z1.clone(), s1.clone(), d1.clone(), [0.0; 2]);
        let (v, ww) = (w.v.as_slice(), w.w.as_slice());
        fixed::forward(v, ww, x.as_slice(), &mut z1, &mut s1, &mut d1, &mut f1);
        forward_any(n, v, ww, x.as_slice(), &mut z2, &mut s2, &mut d2, &mut f2);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            (bits(&z1), bits(&s1), bits(&d1), bits(&f1)),
            (bits(&z2), bits(&s2), bits(&d2), bits(&f2))
        );
        // The run-time choice (AVX where the processor has it) and SSE2 agree.
        let (mut z3, mut s3, mut d3, mut f3) = (z1.clone(), s1.clone(), d1.clone(), [0.0; 2]);
        fixed::forward::base(v, ww, x.as_slice(), &mut z3, &mut s3, &mut d3, &mut f3);
        assert_eq!(bits(&f1), bits(&f3));
        assert_eq!((bits(&z1), bits(&d1)), (bits(&z3), bits(&d3)));
        let r = Rates {
            h1: 10.0,
            h2: 7.0,
            damp: 0.37,
            phi: [0.3, -0.8],
        };
        let (mut ow1, mut ov1) = (vec![0.0; 2 * (n + 1)], vec![0.0; 5 * n]);
        let (mut ow2, mut ov2) = (ow1.clone(), ov1.clone());
        fixed::derivative(&r, ww, v, &s1, &d1, &z1, x.as_slice(), &mut ow1, &mut ov1);
        derivative_any(
            n,
            &r,
            ww,
            v,
            &s1,
            &d1,
            &z1,
            x.as_slice(),
            &mut ow2,
            &mut ov2,
        );
        assert_eq!((bits(&ow1), bits(&ov1)), (bits(&ow2), bits(&ov2)));
        // And the dot product keeps nalgebra's order exactly.
        let a: Vec<f64> = (0..11).map(|k| 0.1 + k as f64 / 3.0).collect();
        let b: Vec<f64> = (0..11).map(|k| 1e-3 * (k as f64 - 5.0).powi(3)).collect();
        let na =
            nalgebra::DVector::from_vec(a.clone()).dot(&nalgebra::DVector::from_vec(b.clone()));
        assert_eq!(dot(&a, &b).to_bits(), na.to_bits());
        let (a5, b5) = (&a[..5], &b[..5]);
        let na5 = DMatrix::from_column_slice(5, 1, a5).tr_mul(&Xbar::from_column_slice(b5))[0];
        assert_eq!(dot(a5, b5).to_bits(), na5.to_bits());
    }

    /// The tuning laws against a direct matrix evaluation of eqs. 27, 28.
    #[test]
    fn derivative_matches_the_matrix_formulas() {
        let w = Weights::init(3, -0.5, 0.5, 11);
        let x = Xbar::from([1.0, 0.4, -0.7, 1.5, -2.0]);
        let phi = Vector2::new(0.3, -0.8);
        let (h1, h2, alpha) = (10.0, 7.0, 0.5);
        let fwd = w.forward(&x);
        let d = w.derivative(&fwd, &x, &phi, h1, h2, alpha);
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
