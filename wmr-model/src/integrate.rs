//! Classical fourth-order Runge–Kutta on fixed-size states.

use nalgebra::SVector;

/// One classical RK4 step of size `h` from `(t, x)` for `ẋ = f(t, x)`.
#[inline]
pub fn rk4<const N: usize>(
    mut f: impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N> {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &(x + k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(x + k2 * (0.5 * h)));
    let k4 = f(t + h, &(x + k3 * h));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// The number of equal substeps of at most `max_substep` that cover `span`
/// (at least one). A span that is a whole multiple of `max_substep` up to
/// rounding gets exactly that multiple, not one more.
#[inline]
pub fn substeps(span: f64, max_substep: f64) -> usize {
    let n = (span / max_substep * (1.0 - 1e-12)).ceil();
    if n.is_finite() && n >= 1.0 {
        n as usize
    } else {
        1
    }
}

/// The most substeps one communication step may take: a larger request
/// (a huge step, or a tiny substep) is refused rather than computed for
/// hours inside an importer's process.
pub const MAX_SUBSTEPS: f64 = 1e7;

/// Refuse a step of `h` that would need more than [`MAX_SUBSTEPS`] substeps.
pub fn check_substeps(h: f64, max_substep: f64) -> Result<(), String> {
    let n = h / max_substep;
    if n.is_finite() && n <= MAX_SUBSTEPS {
        Ok(())
    } else {
        Err(format!(
            "a step of {h} s would take {n:.3e} RK4 substeps of at most {max_substep} s (the limit \
             is {MAX_SUBSTEPS:e}); take smaller communication steps or a larger substep"
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector1;

    #[test]
    fn substep_counts() {
        assert_eq!(substeps(1e-3, 1e-4), 10);
        assert_eq!(substeps(1e-3 + 1e-18, 1e-4), 10);
        assert_eq!(substeps(1.05e-3, 1e-4), 11);
        assert_eq!(substeps(1e-9, 1e-4), 1);
        assert_eq!(substeps(0.0, 1e-4), 1);
    }

    #[test]
    fn rk4_is_exact_for_cubics_and_fourth_order_for_exp() {
        // ẋ = 3t² has x = t³: RK4 (Simpson) integrates it exactly.
        let x = rk4(
            |t, _| Vector1::new(3.0 * t * t),
            1.0,
            &Vector1::new(1.0),
            0.5,
        );
        assert!((x[0] - 1.5f64.powi(3)).abs() < 1e-14);
        // ẋ = x: local error ~ h⁵/120.
        let err = |h: f64| (rk4(|_, x| *x, 0.0, &Vector1::new(1.0), h)[0] - h.exp()).abs();
        let ratio = err(0.1) / err(0.05);
        assert!((ratio - 32.0).abs() < 2.0, "local error ratio {ratio}");
    }
}
