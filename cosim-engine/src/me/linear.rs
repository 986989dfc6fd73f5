//! A Model Exchange group linearized at a point: ẋ ≈ A δx + B δu,
//! y ≈ C δx + D δu, with the group's connections inside it eliminated (the
//! free inputs u are those the group's exchange does not set: from
//! Co-Simulation instances or from nobody; the outputs y every Real output
//! of its members). From the members' directional derivatives where they
//! all provide them (`tangent`: the same chain rule as the implicit
//! solvers' Jacobian), else by central differences of the group's
//! right-hand side and outputs. `harness linearize` writes it.

/// One variable of the linearization: its instance (index in the system)
/// and value reference.
pub type VarId = (usize, u32);

/// The matrices (row-major) and what their rows and columns are.
#[derive(Debug, Clone)]
pub struct Linearization {
    /// The time of the point.
    pub time: f64,
    /// The states, in the order of the group's state vector.
    pub states: Vec<VarId>,
    pub inputs: Vec<VarId>,
    pub outputs: Vec<VarId>,
    /// nx × nx, nx × nu, ny × nx, ny × nu.
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub d: Vec<f64>,
    /// From directional derivatives (else central differences).
    pub exact: bool,
}

impl Linearization {
    /// The eigenvalues of A (real, imaginary), by faer's eigenvalue
    /// decomposition, sorted by real part then imaginary part; `None`
    /// where it does not converge.
    pub fn eigenvalues(&self) -> Option<Vec<(f64, f64)>> {
        let n = self.states.len();
        let a = faer::Mat::<f64>::from_fn(n, n, |i, j| self.a[i * n + j]);
        let mut ev: Vec<(f64, f64)> = if n == 0 {
            Vec::new()
        } else {
            a.eigenvalues().ok()?.iter().map(|z| (z.re, z.im)).collect()
        };
        ev.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
        Some(ev)
    }
}

/// Central differences of `f` around `x0`, column by column: `f(x)`
/// writes its values into the slice; the step is 1e-6 · max(1, |x_j|).
pub(super) fn central_columns<E>(
    x0: &[f64],
    rows: usize,
    mut f: impl FnMut(&[f64], &mut [f64]) -> Result<(), E>,
) -> Result<Vec<f64>, E> {
    let n = x0.len();
    let mut jac = vec![0.0; rows * n];
    let (mut x, mut hi, mut lo) = (x0.to_vec(), vec![0.0; rows], vec![0.0; rows]);
    for j in 0..n {
        let h = 1e-6 * x0[j].abs().max(1.0);
        x[j] = x0[j] + h;
        f(&x, &mut hi)?;
        x[j] = x0[j] - h;
        f(&x, &mut lo)?;
        x[j] = x0[j];
        for i in 0..rows {
            jac[i * n + j] = (hi[i] - lo[i]) / (2.0 * h);
        }
    }
    Ok(jac)
}
