//! The report's metrics (the report's criteria, docs/model.md §11): final error = mean ‖P − D‖
//! over the last 5 s, max error after 5 s, RMS error over [10 s, end],
//! max |τ|, and final values (weight norms).

use anyhow::{anyhow, Result};

use cosim_engine::MetricsSpec;
use cosim_engine::Results;

#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    pub final_error: f64,
    pub max_error_after_5s: f64,
    pub rms_error_after_10s: f64,
    pub max_abs_torque: f64,
    /// (column, value at the final time).
    pub finals: Vec<(String, f64)>,
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

impl Metrics {
    /// Without a `[metrics]` table: use the first `*.pos_error` column and the
    /// `*.tau_R`/`*.tau_L` columns if there are any; no metrics otherwise.
    pub fn by_default(r: &Results) -> Result<Option<Metrics>> {
        let Some((error, _)) = r.find("pos_error") else {
            return Ok(None);
        };
        let torques = ["tau_R", "tau_L"]
            .iter()
            .filter_map(|s| r.find(s).map(|(n, _)| n.to_string()))
            .collect();
        let spec = MetricsSpec {
            error: error.to_string(),
            torques,
            finals: vec![],
        };
        Metrics::compute(r, &spec).map(Some)
    }

    /// Check before a run that every column the spec names will be
    /// recorded (`names`: the recorded columns, `instance.variable`).
    pub fn check(spec: &MetricsSpec, names: &[String]) -> Result<()> {
        let wanted = std::iter::once(&spec.error)
            .chain(&spec.torques)
            .chain(&spec.finals);
        let missing: Vec<&str> = wanted
            .filter(|n| !names.iter().any(|c| c == *n))
            .map(String::as_str)
            .collect();
        if missing.is_empty() {
            Ok(())
        } else {
            Err(anyhow!(
                "[metrics] names {} but the run does not record {}; add {} to `record` \
                 (or remove it from [metrics])",
                missing.join(", "),
                if missing.len() == 1 { "it" } else { "them" },
                if missing.len() == 1 { "it" } else { "them" }
            ))
        }
    }

    /// Compute from recorded results, with the columns the spec names.
    pub fn compute(r: &Results, spec: &MetricsSpec) -> Result<Metrics> {
        let col = |n: &str| {
            r.column(n)
                .ok_or_else(|| anyhow!("metrics: no recorded column {n:?}"))
        };
        let t = r.time();
        let e = col(&spec.error)?;
        let end = *t.last().ok_or_else(|| anyhow!("metrics: no rows"))?;
        let pick = |from: f64| {
            t.iter()
                .zip(e)
                .filter(move |(ti, _)| **ti >= from - 1e-12)
                .map(|(_, x)| *x)
        };
        let final_error = mean(pick(end - 5.0));
        let max_error_after_5s = pick(5.0).fold(f64::NAN, f64::max);
        let rms_error_after_10s = mean(pick(10.0).map(|x| x * x)).sqrt();
        let mut max_abs_torque = 0.0f64;
        for n in &spec.torques {
            max_abs_torque = col(n)?.iter().fold(max_abs_torque, |m, x| m.max(x.abs()));
        }
        let finals = spec
            .finals
            .iter()
            .map(|n| Ok((n.clone(), *col(n)?.last().expect("rows exist"))))
            .collect::<Result<Vec<_>>>()?;
        Ok(Metrics {
            final_error,
            max_error_after_5s,
            rms_error_after_10s,
            max_abs_torque,
            finals,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_on_a_known_signal() {
        // e(t) = 1 for t < 10, then 0.5; 0.5 s sampling over 20 s.
        let t: Vec<f64> = (0..=40).map(|k| k as f64 * 0.5).collect();
        let e: Vec<f64> = t
            .iter()
            .map(|&x| if x < 10.0 { 1.0 } else { 0.5 })
            .collect();
        let tau: Vec<f64> = t.iter().map(|&x| -x).collect();
        let r = Results {
            names: vec!["time".into(), "c.e".into(), "c.tau".into()],
            units: vec![None; 3],
            columns: vec![t, e, tau],
            texts: vec![None; 3],
        };
        let spec = MetricsSpec {
            error: "c.e".into(),
            torques: vec!["c.tau".into()],
            finals: vec!["c.e".into()],
        };
        let m = Metrics::compute(&r, &spec).unwrap();
        assert_eq!(m.final_error, 0.5);
        assert_eq!(m.max_error_after_5s, 1.0);
        assert!((m.rms_error_after_10s - 0.5).abs() < 1e-15);
        assert_eq!(m.max_abs_torque, 20.0);
        assert_eq!(m.finals, vec![("c.e".to_string(), 0.5)]);
        let bad = MetricsSpec {
            error: "c.nope".into(),
            torques: vec![],
            finals: vec![],
        };
        assert!(Metrics::compute(&r, &bad)
            .unwrap_err()
            .to_string()
            .contains("c.nope"));
    }
}
