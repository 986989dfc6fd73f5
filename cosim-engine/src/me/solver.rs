//! The diffsol side of a group: the problem's and the solvers' types (on
//! nalgebra matrices, with boxed closures so that the types can be named
//! and kept between communication points), the [`Engine`] that owns a
//! problem and the solver borrowing it, and diffsol's errors as the
//! master's. Nothing here calls an FMU; the closures that do are made in
//! [`super::group`].

use crate::error::RunError;
use crate::scenario::Method;
use diffsol::{NalgebraLU, NalgebraMat, NalgebraVec};

pub(super) type M = NalgebraMat<f64>;
pub(super) type V = NalgebraVec<f64>;
pub(super) type LS = NalgebraLU<f64>;

/// The integrator's closures: boxed, so that the problem's type can be
/// named and kept in the group between communication points.
pub(super) type RhsFn = Box<dyn Fn(&V, &V, f64, &mut V) + Send>;
pub(super) type JacFn = Box<dyn Fn(&V, &V, f64, &V, &mut V) + Send>;
pub(super) type InitFn = Box<dyn Fn(&V, f64, &mut V) + Send>;
pub(super) type Eqn = diffsol::OdeSolverEquations<
    M,
    diffsol::Closure<M, RhsFn, JacFn>,
    diffsol::ConstantClosure<M, InitFn>,
    diffsol::UnitCallable<M>,
    diffsol::UnitCallable<M>,
    diffsol::UnitCallable<M>,
>;
pub(super) type Problem = diffsol::OdeSolverProblem<Eqn>;

/// One of diffsol's solvers on the group's problem.
pub(super) enum Solver {
    Bdf(diffsol::Bdf<'static, Eqn, diffsol::NewtonNonlinearSolver<M, LS, diffsol::NoLineSearch>>),
    Sdirk(diffsol::Sdirk<'static, Eqn, LS>),
    Explicit(diffsol::ExplicitRk<'static, Eqn>),
}

/// The problem and its solver, kept for the whole run: a multistep method
/// keeps its history and its Jacobian across communication points. The
/// closures reach the FMUs through `bridge`, which points at the group's
/// [`Bridge`] only while [`Group::advance`] or [`Group::initialize`] runs
/// (null otherwise).
///
/// The solver borrows the problem for its whole life, so the two live in
/// one value. The problem is owned through a raw pointer rather than a
/// `Box`: moving a `Box` asserts that it is the only way to the value
/// (Stacked Borrows), which would invalidate the solver's shared borrow
/// each time the Engine moves (it is taken out of and put back into the
/// integration at every segment). Soundness rests on three facts: the
/// problem is allocated once (`Box::into_raw`) and never moved or
/// mutated, only shared references to it are ever made, and `Drop` ends
/// the solver before it frees the problem.
pub(super) struct Engine {
    pub(super) solver: std::mem::ManuallyDrop<Solver>,
    pub(super) problem: std::ptr::NonNull<Problem>,
}

impl Engine {
    /// The solver's current states.
    pub(super) fn y(&self) -> &V {
        use diffsol::OdeSolverMethod;
        match &*self.solver {
            Solver::Bdf(s) => s.state().y,
            Solver::Sdirk(s) => s.state().y,
            Solver::Explicit(s) => s.state().y,
        }
    }

    /// The states at `t` within the last step, from the dense output.
    pub(super) fn interpolate(
        &self,
        t: f64,
        y: &mut V,
    ) -> Result<(), diffsol::error::DiffsolError> {
        use diffsol::OdeSolverMethod;
        match &*self.solver {
            Solver::Bdf(s) => s.interpolate_inplace(t, y),
            Solver::Sdirk(s) => s.interpolate_inplace(t, y),
            Solver::Explicit(s) => s.interpolate_inplace(t, y),
        }
    }
}

impl Drop for Engine {
    fn drop(&mut self) {
        // SAFETY: the solver is dropped exactly once, here, before the
        // problem it borrows; the problem came from Box::into_raw in
        // Group::engine and is freed exactly once, here, after the last
        // borrow of it (the solver's) has ended.
        unsafe {
            std::mem::ManuallyDrop::drop(&mut self.solver);
            drop(Box::from_raw(self.problem.as_ptr()));
        }
    }
}

// SAFETY: the Engine is the only owner of the problem (nothing else holds
// the pointer) and the solver's closures are `Send`; moving both to
// another thread together is what moving a Box<Problem> would be.
unsafe impl Send for Engine {}

pub(super) fn master_error(call: &'static str, time: f64, problem: String) -> RunError {
    RunError {
        instance: "(master)".into(),
        call,
        time,
        problem,
        log: vec![],
    }
}

pub(super) fn solver_failed(method: Method, t: f64, e: diffsol::error::DiffsolError) -> RunError {
    use diffsol::error::{DiffsolError as D, OdeSolverError as O};
    // Only a failure of the step-size control says "stiff" about an
    // explicit method; other failures get no advice that may be wrong.
    let stiff = matches!(
        e,
        D::OdeSolverError(O::StepSizeTooSmall { .. } | O::TooManyErrorTestFailures { .. })
    );
    let hint = if method.is_explicit() && stiff {
        "; an explicit method failing like this usually means a stiff system: use solver = \"bdf\""
    } else {
        ""
    };
    master_error(
        "integrator",
        t,
        format!("the {} integrator failed: {e}{hint}", method.name()),
    )
}

/// Whether diffsol refused a stop time because it is within its round-off
/// (100 ε (|t| + |h|)) of the current time: the stop is reached.
pub(super) fn at_stop(e: &diffsol::error::DiffsolError) -> bool {
    matches!(
        e,
        diffsol::error::DiffsolError::OdeSolverError(
            diffsol::error::OdeSolverError::StopTimeAtCurrentTime
        )
    )
}

/// An explicit method that needs more steps than this in one run is
/// stopped: the system is almost certainly stiff.
pub const EXPLICIT_STEP_LIMIT: u64 = 200_000;
