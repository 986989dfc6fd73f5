//! The three-layer neural network of MODEL.md §7 (paper eqs. 15, 23, 27, 28):
//! input x̄ (5), hidden layer of N2 sigmoids plus bias, output f̂ (2), and the
//! e-modified back-propagation tuning laws of Ŵ and V̂.

use nalgebra::{DMatrix, DVector, SVector, Vector2};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use serde::{Deserialize, Serialize};

/// x̄ = [1, φ̇_R, φ̇_L, κ1, κ2]ᵀ (MODEL.md §7).
pub type Xbar = SVector<f64, 5>;

/// Ŵ ((N2+1)×2) and V̂ (5×N2): the learning state, a continuous state of
/// the controller (MODEL.md §7).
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

/// Σ a_k b_k in the summation order of nalgebra 0.35's `dot` (which the
/// first implementation used through `tr_mul_to`): blocks of eight products
/// into eight accumulators, the accumulators added pairwise (0+4, 1+5, 2+6,
/// 3+7), then the remaining products one by one. Keeping this order keeps
/// every result bit-identical to that implementation while the loop stays a
/// plain slice loop.
#[inline]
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
        self.w.iter().chain(self.v.iter()).all(|x| x.is_finite())
    }

    /// The forward pass (MODEL.md §7).
    pub fn forward(&self, x: &Xbar) -> Forward {
        let mut f = Forward::default();
        self.forward_into(x, &mut f);
        f
    }

    /// dŴ/dt = H1 (σ̂ φᵀ − σ̂′ V̂ᵀ x̄ φᵀ − α ‖φ‖ Ŵ) and
    /// dV̂/dt = H2 (x̄ φᵀ Ŵᵀ σ̂′ − α ‖φ‖ V̂) (MODEL.md §7, paper eqs. 27, 28).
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
        fn lanes(o: &mut [f64], a: &[f64], b: &[f64], k: f64) {
            for ((o, a), b) in o.iter_mut().zip(a).zip(b) {
                *o = a + b * k;
            }
        }
        lanes(out.w.as_mut_slice(), self.w.as_slice(), d.w.as_slice(), k);
        lanes(out.v.as_mut_slice(), self.v.as_slice(), d.v.as_slice(), k);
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
    /// they have the right size); the arithmetic of MODEL.md §7.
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
        // z = V̂ᵀ x̄ and f̂ = Ŵᵀ σ̂ column by column (both matrices are
        // column-major), each as a dot product in nalgebra's order.
        let (v, w, x) = (self.v.as_slice(), self.w.as_slice(), x.as_slice());
        for (zj, col) in f.z.iter_mut().zip(v.chunks_exact(5)) {
            *zj = dot(col, x);
        }
        let sigma = f.sigma.as_mut_slice();
        sigma[0] = 1.0;
        for ((s, ds), &z) in sigma[1..]
            .iter_mut()
            .zip(f.dsigma.iter_mut())
            .zip(f.z.iter())
        {
            let v = sig(z);
            *s = v;
            *ds = v * (1.0 - v);
        }
        for (fk, col) in f.f_hat.iter_mut().zip(w.chunks_exact(n + 1)) {
            *fk = dot(col, sigma);
        }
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
        let rows = self.n_hidden() + 1;
        let damp = alpha * phi.norm();
        let (w, v) = (self.w.as_slice(), self.v.as_slice());
        let (sigma, dsigma, z) = (
            fwd.sigma.as_slice(),
            fwd.dsigma.as_slice(),
            fwd.z.as_slice(),
        );
        // Column-major: Ŵ column j holds rows 0..=N2 at j·(N2+1).
        let (w0, w1) = w.split_at(rows);
        let (o0, o1) = out.w.as_mut_slice().split_at_mut(rows);
        for (j, (oc, wc)) in [(o0, w0), (o1, w1)].into_iter().enumerate() {
            for i in 0..rows {
                let sz = if i == 0 {
                    0.0
                } else {
                    dsigma[i - 1] * z[i - 1]
                };
                oc[i] = h1 * ((sigma[i] - sz) * phi[j] - damp * wc[i]);
            }
        }
        let x = x.as_slice();
        for (j, (oc, vc)) in out
            .v
            .as_mut_slice()
            .chunks_exact_mut(5)
            .zip(v.chunks_exact(5))
            .enumerate()
        {
            let g = (w0[j + 1] * phi[0] + w1[j + 1] * phi[1]) * dsigma[j];
            for i in 0..5 {
                oc[i] = h2 * (x[i] * g - damp * vc[i]);
            }
        }
    }
}

impl Default for Forward {
    fn default() -> Self {
        Forward {
            z: DVector::zeros(0),
            sigma: DVector::zeros(1),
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
