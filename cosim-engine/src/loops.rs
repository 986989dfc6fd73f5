//! Algebraic loops: outputs that depend directly on each other through
//! the connections (direct feedthrough all the way round). At a
//! communication point — and in every right-hand side of a Model Exchange
//! group — such a loop is a system of equations x = G(x) in its *tear*
//! variables: guess the torn outputs, set the inputs they feed, evaluate
//! the rest of the loop in dependency order, read the torn outputs again.
//!
//! This module holds what is independent of FMUs: finding the loops
//! (strongly connected components of the output graph), choosing a small
//! set of outputs to tear, and the solver — Newton's method on
//! F(x) = G(x) − x with a finite-difference Jacobian kept up to date by
//! Broyden's update, falling back to a relaxed fixed point when Newton
//! does not make progress. The exchange ([`crate::exchange`]) evaluates G.
//!
//! The first guess is the torn outputs read before any input of the loop
//! is set, and the first step a substitution x ← G(x): where a dependency
//! is only declared (an exporter that lists every input for every output),
//! the loop is solved in one or two evaluations, its inputs set to exactly
//! the values a run without it sets.

/// How loops are solved: `[loops]` in a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopSettings {
    /// Converged when |G(x)ᵢ − xᵢ| ≤ tolerance · (1 + |G(x)ᵢ|) for every tear.
    pub tolerance: f64,
    /// Evaluations of the loop per solve before giving up (the Jacobian's
    /// columns not counted).
    pub max_iterations: u32,
    pub method: LoopMethod,
    /// The fixed point's step: x ← x + relaxation · (G(x) − x).
    pub relaxation: f64,
}

impl Default for LoopSettings {
    fn default() -> LoopSettings {
        LoopSettings {
            tolerance: 1e-10,
            max_iterations: 100,
            method: LoopMethod::Newton,
            relaxation: 0.5,
        }
    }
}

/// The iteration: Newton's (with the fixed point as fallback), or the
/// fixed point alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopMethod {
    Newton,
    FixedPoint,
}

impl LoopMethod {
    pub fn name(self) -> &'static str {
        match self {
            LoopMethod::Newton => "newton",
            LoopMethod::FixedPoint => "fixed_point",
        }
    }
}

/// One loop of an exchange plan: actions `start..end` evaluate it from the
/// guesses in its tear slots (an action before `start` reads the first
/// guess).
#[derive(Debug, Clone, PartialEq)]
pub struct LoopBlock {
    pub start: usize,
    pub end: usize,
    /// The torn outputs' slots.
    pub tears: Vec<usize>,
    /// Every output of the loop (its slots, for messages).
    pub members: Vec<usize>,
    /// Newton needs numbers: a tear that is not a Real (an Integer, a
    /// Boolean) makes the loop a plain substitution.
    pub real: bool,
    pub settings: LoopSettings,
}

/// The strongly connected components of the graph `succ` (node → its
/// successors), each in ascending order, the components in a topological
/// order of the graph they form (a component before those it feeds).
/// Tarjan's algorithm, iterative.
pub fn components(succ: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let n = succ.len();
    let mut index = vec![usize::MAX; n];
    let mut low = vec![0; n];
    let mut on_stack = vec![false; n];
    let mut stack = Vec::new();
    let mut out = Vec::new();
    let mut next = 0;
    for root in 0..n {
        if index[root] != usize::MAX {
            continue;
        }
        // (node, position among its successors)
        let mut work = vec![(root, 0usize)];
        index[root] = next;
        low[root] = next;
        next += 1;
        stack.push(root);
        on_stack[root] = true;
        while let Some(&mut (v, ref mut k)) = work.last_mut() {
            if let Some(&w) = succ[v].get(*k) {
                *k += 1;
                if index[w] == usize::MAX {
                    index[w] = next;
                    low[w] = next;
                    next += 1;
                    stack.push(w);
                    on_stack[w] = true;
                    work.push((w, 0));
                } else if on_stack[w] {
                    low[v] = low[v].min(index[w]);
                }
                continue;
            }
            work.pop();
            if let Some(&(u, _)) = work.last() {
                low[u] = low[u].min(low[v]);
            }
            if low[v] == index[v] {
                let mut c = Vec::new();
                loop {
                    let w = stack.pop().expect("v is on the stack");
                    on_stack[w] = false;
                    c.push(w);
                    if w == v {
                        break;
                    }
                }
                c.sort_unstable();
                out.push(c);
            }
        }
    }
    // Tarjan finds a component after every component it feeds.
    out.reverse();
    out
}

/// Whether a component is a loop: more than one node, or a node that
/// feeds itself.
pub fn is_loop(c: &[usize], succ: &[Vec<usize>]) -> bool {
    c.len() > 1 || succ[c[0]].contains(&c[0])
}

/// A small set of nodes of component `c` whose outgoing edges, once cut,
/// leave it without a cycle: greedily the node on most cycles by the
/// measure (edges in × edges out inside what is left), until no cycle
/// remains. Ties go to the lowest node, so the choice is reproducible.
pub fn tear(c: &[usize], succ: &[Vec<usize>]) -> Vec<usize> {
    let mut torn: Vec<usize> = Vec::new();
    loop {
        // The graph of `c` without the torn nodes' outgoing edges.
        let inside = |v: &usize| c.binary_search(v).is_ok();
        let local: Vec<Vec<usize>> = c
            .iter()
            .map(|v| {
                if torn.contains(v) {
                    Vec::new()
                } else {
                    succ[*v]
                        .iter()
                        .filter(|w| inside(w))
                        .map(|w| c.binary_search(w).expect("inside"))
                        .collect()
                }
            })
            .collect();
        let cyclic: Vec<Vec<usize>> = components(&local)
            .into_iter()
            .filter(|k| is_loop(k, &local))
            .collect();
        if cyclic.is_empty() {
            torn.sort_unstable();
            return torn;
        }
        let k = &cyclic[0];
        let score = |i: usize| {
            let out = local[i].iter().filter(|w| k.contains(w)).count();
            let inn = k.iter().filter(|&&j| local[j].contains(&i)).count();
            out * inn
        };
        let best = *k
            .iter()
            .max_by(|&&a, &&b| score(a).cmp(&score(b)).then(b.cmp(&a)))
            .expect("a cycle has nodes");
        torn.push(c[best]);
    }
}

/// Why a solve stopped without converging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotConverged {
    pub iterations: u32,
    /// The largest |G(x)ᵢ − xᵢ| and its tear.
    pub residual: f64,
    pub worst: usize,
}

/// What a solve failed on: the evaluation (an FMU's error), or the loop.
#[derive(Debug)]
pub enum Failure<E> {
    Eval(E),
    NotConverged(NotConverged),
}

/// What the solver asks of the loop.
pub enum Request<'a> {
    /// Set the guess `x`, return G(x) in `g`.
    Evaluate { x: &'a [f64], g: &'a mut [f64] },
    /// G's Jacobian at the x last evaluated, row-major.
    Jacobian(&'a mut [f64]),
}

/// Counts over a run, for the log.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoopStats {
    pub solves: u64,
    /// Evaluations of the loop, the Jacobian's columns included.
    pub evaluations: u64,
    /// The most evaluations one solve took.
    pub most: u32,
    /// Solves that fell back from Newton to the fixed point.
    pub fallbacks: u64,
    /// Jacobians from the FMUs' directional derivatives (each instead of
    /// one evaluation per tear).
    pub exact_jacobians: u64,
}

/// One line for the run's log: a loop and what solving it took, `per`
/// naming what a solve is for ("exchange", "right-hand side").
pub fn report(described: &str, st: &LoopStats, per: &str) -> String {
    if st.solves == 0 {
        return format!("algebraic loop {described}: never solved");
    }
    let mut line = format!(
        "algebraic loop {described}: {} solves, {:.2} evaluations per {per} on average, at most {}",
        st.solves,
        st.evaluations as f64 / st.solves as f64,
        st.most
    );
    if st.exact_jacobians > 0 {
        line += &format!(
            " ({} Jacobians from directional derivatives)",
            st.exact_jacobians
        );
    }
    if st.fallbacks > 0 {
        line += &format!(
            " ({} fell back from Newton to the fixed point)",
            st.fallbacks
        );
    }
    line
}

/// The solver of one loop, its buffers allocated once (a solve allocates
/// nothing).
#[derive(Debug, Default)]
pub struct LoopSolver {
    x: Vec<f64>,
    g: Vec<f64>,
    r: Vec<f64>,
    xp: Vec<f64>,
    gp: Vec<f64>,
    dx: Vec<f64>,
    /// F's Jacobian, row-major, and a copy that elimination overwrites.
    jac: Vec<f64>,
    work: Vec<f64>,
    /// The Jacobian is kept from one solve to the next (Broyden keeps it
    /// current); built again when a Newton step makes no progress.
    have_jacobian: bool,
    /// Whether a solve begins with a substitution step (x ← G(x)): until
    /// one does not converge. A loop that is only declared converges at
    /// that step, and its inputs then get exactly the values a run without
    /// the loop sets (a Newton step x + dx would round).
    skip_substitution: bool,
    pub stats: LoopStats,
}

/// Converged when every |G(x)ᵢ − xᵢ| ≤ tol · (1 + |G(x)ᵢ|).
fn converged(r: &[f64], g: &[f64], tol: f64) -> bool {
    r.iter()
        .zip(g)
        .all(|(r, g)| r.abs() <= tol * (1.0 + g.abs()))
}

fn worst(r: &[f64]) -> (usize, f64) {
    r.iter().enumerate().fold(
        (0, 0.0),
        |(i, m), (j, v)| if v.abs() > m { (j, v.abs()) } else { (i, m) },
    )
}

/// Solve `a · x = b` in place (`a` n×n row-major, overwritten; `b` becomes
/// x) by Gaussian elimination with partial pivoting; false if singular.
fn gauss(a: &mut [f64], b: &mut [f64]) -> bool {
    let n = b.len();
    for col in 0..n {
        let p = (col..n)
            .max_by(|&i, &j| a[i * n + col].abs().total_cmp(&a[j * n + col].abs()))
            .expect("rows left");
        let pivot = a[p * n + col];
        if !pivot.is_finite() || pivot.abs() < 1e-300 {
            return false;
        }
        if p != col {
            for k in 0..n {
                a.swap(p * n + k, col * n + k);
            }
            b.swap(p, col);
        }
        for i in col + 1..n {
            let f = a[i * n + col] / a[col * n + col];
            if f != 0.0 {
                for k in col..n {
                    a[i * n + k] -= f * a[col * n + k];
                }
                b[i] -= f * b[col];
            }
        }
    }
    for col in (0..n).rev() {
        let mut s = b[col];
        for k in col + 1..n {
            s -= a[col * n + k] * b[k];
        }
        b[col] = s / a[col * n + col];
    }
    b.iter().all(|v| v.is_finite())
}

impl LoopSolver {
    pub fn new(n: usize) -> LoopSolver {
        LoopSolver {
            x: vec![0.0; n],
            g: vec![0.0; n],
            r: vec![0.0; n],
            xp: vec![0.0; n],
            gp: vec![0.0; n],
            dx: vec![0.0; n],
            jac: vec![0.0; n * n],
            work: vec![0.0; n * n],
            have_jacobian: false,
            skip_substitution: false,
            stats: LoopStats::default(),
        }
    }

    /// The first guess, for the caller to fill before [`LoopSolver::solve`].
    pub fn guess_mut(&mut self) -> &mut [f64] {
        &mut self.x
    }

    /// Solve x = G(x) from the guess in [`LoopSolver::guess_mut`];
    /// `eval(x, g)` sets the guess and returns G(x) in `g`. On success the
    /// last evaluation was at the accepted x (the FMUs hold its inputs)
    /// and the number of evaluations is returned. The Jacobian is by
    /// finite differences ([`LoopSolver::solve_with`] takes an exact one).
    pub fn solve<E>(
        &mut self,
        s: &LoopSettings,
        real: bool,
        mut eval: impl FnMut(&[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<u32, Failure<E>> {
        self.solve_with(s, real, |r| match r {
            Request::Evaluate { x, g } => eval(x, g).map(|()| true),
            Request::Jacobian(_) => Ok(false),
        })
    }

    /// [`LoopSolver::solve`] with `f` answering both requests: an
    /// evaluation, and G's Jacobian at the x last evaluated (row-major,
    /// ∂Gᵢ/∂xⱼ at i·n + j), or `Ok(false)` where there is none (the
    /// columns are then forward differences, one evaluation each).
    pub fn solve_with<E>(
        &mut self,
        s: &LoopSettings,
        real: bool,
        mut f: impl FnMut(Request<'_>) -> Result<bool, E>,
    ) -> Result<u32, Failure<E>> {
        macro_rules! eval {
            ($x:expr, $g:expr) => {
                f(Request::Evaluate { x: $x, g: $g }).map(|_| ())
            };
        }
        let n = self.x.len();
        let mut evals = 0u32;
        eval!(&self.x, &mut self.g).map_err(Failure::Eval)?;
        evals += 1;
        let newton = real && s.method == LoopMethod::Newton;
        let mut fixed_point = !newton;
        let mut rebuilt = false;
        let mut stalls = 0;
        let mut iterations = 1;
        let result = loop {
            for i in 0..n {
                self.r[i] = self.g[i] - self.x[i];
            }
            if converged(&self.r, &self.g, s.tolerance) {
                break Ok(evals);
            }
            if iterations >= s.max_iterations {
                let (worst, residual) = worst(&self.r);
                break Err(Failure::NotConverged(NotConverged {
                    iterations,
                    residual,
                    worst,
                }));
            }
            iterations += 1;
            if iterations == 2 && !self.skip_substitution {
                self.x.copy_from_slice(&self.g);
                eval!(&self.x, &mut self.g).map_err(Failure::Eval)?;
                evals += 1;
                for i in 0..n {
                    self.r[i] = self.g[i] - self.x[i];
                }
                self.skip_substitution = !converged(&self.r, &self.g, s.tolerance);
                continue;
            }
            if fixed_point {
                // Integers and Booleans are substituted as they are.
                let w = if real { s.relaxation } else { 1.0 };
                for i in 0..n {
                    self.x[i] += w * self.r[i];
                }
                eval!(&self.x, &mut self.g).map_err(Failure::Eval)?;
                evals += 1;
                continue;
            }
            if !self.have_jacobian && f(Request::Jacobian(&mut self.jac)).map_err(Failure::Eval)? {
                // F = G − x.
                for i in 0..n {
                    self.jac[i * n + i] -= 1.0;
                }
                self.stats.exact_jacobians += 1;
                self.have_jacobian = true;
            }
            if !self.have_jacobian {
                // F's Jacobian by forward differences, column by column.
                for j in 0..n {
                    self.xp.copy_from_slice(&self.x);
                    let h = f64::EPSILON.sqrt() * self.x[j].abs().max(1.0);
                    self.xp[j] += h;
                    eval!(&self.xp, &mut self.gp).map_err(Failure::Eval)?;
                    evals += 1;
                    for i in 0..n {
                        let fp = self.gp[i] - self.xp[i];
                        self.jac[i * n + j] = (fp - self.r[i]) / h;
                    }
                }
                self.have_jacobian = true;
            }
            self.work.copy_from_slice(&self.jac);
            for i in 0..n {
                self.dx[i] = -self.r[i];
            }
            if !gauss(&mut self.work, &mut self.dx) {
                self.have_jacobian = false;
                if rebuilt {
                    fixed_point = true;
                    self.stats.fallbacks += 1;
                }
                rebuilt = true;
                continue;
            }
            let before = worst(&self.r).1;
            for i in 0..n {
                self.xp[i] = self.x[i] + self.dx[i];
            }
            eval!(&self.xp, &mut self.gp).map_err(Failure::Eval)?;
            evals += 1;
            // Broyden's update of the Jacobian with the step taken:
            // J += ((F(x+dx) − F(x)) − J·dx) · dxᵀ / (dxᵀ·dx).
            let dd: f64 = self.dx.iter().map(|d| d * d).sum();
            let mut after = 0.0f64;
            for i in 0..n {
                let f_new = self.gp[i] - self.xp[i];
                after = after.max(f_new.abs());
                if dd > 0.0 {
                    let jd: f64 = (0..n).map(|k| self.jac[i * n + k] * self.dx[k]).sum();
                    let c = (f_new - self.r[i] - jd) / dd;
                    for k in 0..n {
                        self.jac[i * n + k] += c * self.dx[k];
                    }
                }
            }
            self.x.copy_from_slice(&self.xp);
            self.g.copy_from_slice(&self.gp);
            if after.is_finite() && after < before {
                stalls = 0;
            } else {
                // No progress: a fresh Jacobian first, then the fixed point.
                stalls += 1;
                if !rebuilt {
                    self.have_jacobian = false;
                    rebuilt = true;
                } else if stalls >= 2 {
                    fixed_point = true;
                    self.stats.fallbacks += 1;
                }
            }
        };
        self.stats.solves += 1;
        self.stats.evaluations += u64::from(evals);
        self.stats.most = self.stats.most.max(evals);
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_come_in_topological_order() {
        // 0 → 1 ⇄ 2 → 3, 3 → 3
        let succ = vec![vec![1], vec![2], vec![1, 3], vec![3]];
        let c = components(&succ);
        assert_eq!(c, vec![vec![0], vec![1, 2], vec![3]]);
        assert!(!is_loop(&c[0], &succ));
        assert!(is_loop(&c[1], &succ));
        assert!(is_loop(&c[2], &succ), "a self-loop");
    }

    #[test]
    fn tearing_cuts_every_cycle_with_few_nodes() {
        // Two cycles through node 1: 0 → 1 → 0 and 1 → 2 → 1.
        let succ = vec![vec![1], vec![0, 2], vec![1]];
        assert_eq!(tear(&[0, 1, 2], &succ), vec![1]);
        // A ring of four: one tear.
        let ring = vec![vec![1], vec![2], vec![3], vec![0]];
        assert_eq!(tear(&[0, 1, 2, 3], &ring).len(), 1);
    }

    /// Two gains in a loop: x = a·(b·x + u); Newton finds the fixed point
    /// of the affine map in one step after its Jacobian.
    #[test]
    fn newton_solves_a_linear_loop_in_one_step() {
        let (a, b, u) = (0.5, -3.0, 2.0);
        let mut s = LoopSolver::new(1);
        let evals = s
            .solve(&LoopSettings::default(), true, |x, g| {
                g[0] = a * (b * x[0] + u);
                Ok::<(), ()>(())
            })
            .unwrap();
        let want = a * u / (1.0 - a * b);
        // G(x0), a substitution step (which does not converge), one
        // Jacobian column, the Newton step: converged.
        assert_eq!(evals, 4);
        // The next solve keeps the Jacobian: G(x0), then the Newton step.
        s.guess_mut()[0] = 5.0;
        let again = s
            .solve(&LoopSettings::default(), true, |x, g| {
                g[0] = a * (b * x[0] + u);
                Ok::<(), ()>(())
            })
            .unwrap();
        assert_eq!(again, 2);
        let mut g = [0.0];
        s.guess_mut()[0] = want;
        let _ = s.solve(&LoopSettings::default(), true, |x, g2| {
            g2[0] = a * (b * x[0] + u);
            g[0] = g2[0];
            Ok::<(), ()>(())
        });
        assert!((g[0] - want).abs() < 1e-12);
    }

    /// Two tears, x = A·x + c: with the Jacobian handed over (A), the
    /// first solve is G(x0), a substitution step and one Newton step; by
    /// forward differences two more evaluations (its columns) and here a
    /// second Newton step (differences are not exact).
    #[test]
    fn an_exact_jacobian_replaces_the_finite_difference_columns() {
        let (a, c) = ([[0.2, -1.5], [0.7, 0.1]], [1.0, -2.0]);
        let g = |x: &[f64], out: &mut [f64]| {
            for i in 0..2 {
                out[i] = a[i][0] * x[0] + a[i][1] * x[1] + c[i];
            }
        };
        let mut exact = LoopSolver::new(2);
        let n_exact = exact
            .solve_with(&LoopSettings::default(), true, |r| {
                match r {
                    Request::Evaluate { x, g: out } => g(x, out),
                    Request::Jacobian(j) => {
                        j.copy_from_slice(&[a[0][0], a[0][1], a[1][0], a[1][1]])
                    }
                }
                Ok::<bool, ()>(true)
            })
            .unwrap();
        let mut fd = LoopSolver::new(2);
        let n_fd = fd
            .solve(&LoopSettings::default(), true, |x, out| {
                g(x, out);
                Ok::<(), ()>(())
            })
            .unwrap();
        assert_eq!((n_exact, n_fd), (3, 6));
        assert_eq!(exact.stats.exact_jacobians, 1);
        assert_eq!(fd.stats.exact_jacobians, 0);
        // The fixed point: (I − A) x = c.
        let det = (1.0 - a[0][0]) * (1.0 - a[1][1]) - a[0][1] * a[1][0];
        let x0 = ((1.0 - a[1][1]) * c[0] + a[0][1] * c[1]) / det;
        assert!((exact.x[0] - x0).abs() < 1e-12 && (fd.x[0] - x0).abs() < 1e-9);
    }

    #[test]
    fn a_declared_loop_that_is_not_one_costs_one_evaluation() {
        let mut s = LoopSolver::new(2);
        s.guess_mut().copy_from_slice(&[1.0, 2.0]);
        let evals = s
            .solve(&LoopSettings::default(), true, |_, g| {
                g.copy_from_slice(&[1.0, 2.0]);
                Ok::<(), ()>(())
            })
            .unwrap();
        assert_eq!(evals, 1);
        // A stale guess (torn where the guess is read before its inputs'
        // sources are fresh): the substitution step lands on the values
        // exactly, as a run without the loop would set them.
        s.guess_mut().copy_from_slice(&[0.0, 0.0]);
        let mut last = [f64::NAN; 2];
        let evals = s
            .solve(&LoopSettings::default(), true, |x, g| {
                last.copy_from_slice(x);
                g.copy_from_slice(&[0.1, 0.7]);
                Ok::<(), ()>(())
            })
            .unwrap();
        assert_eq!(evals, 2);
        assert_eq!(last, [0.1, 0.7]);
    }

    #[test]
    fn a_nonlinear_loop_converges_and_a_divergent_one_is_reported() {
        // x = cos(x): Newton with Broyden.
        let mut s = LoopSolver::new(1);
        let mut last = 0.0;
        s.solve(&LoopSettings::default(), true, |x, g| {
            g[0] = x[0].cos();
            last = x[0];
            Ok::<(), ()>(())
        })
        .unwrap();
        assert!((last - 0.739_085_133_215_160_6).abs() < 1e-9);
        // x = 2x + 1 diverges under substitution: the fixed point alone
        // gives up after max_iterations, naming the residual.
        let settings = LoopSettings {
            method: LoopMethod::FixedPoint,
            relaxation: 1.0,
            max_iterations: 20,
            ..Default::default()
        };
        s.guess_mut()[0] = 0.0;
        match s.solve(&settings, true, |x, g| {
            g[0] = 2.0 * x[0] + 1.0;
            Ok::<(), ()>(())
        }) {
            Err(Failure::NotConverged(n)) => {
                assert_eq!(n.iterations, 20);
                assert!(n.residual > 1e5);
            }
            other => panic!("{other:?}"),
        }
    }
}
