//! Input signals from a table (`--input signals.csv`, a scenario's
//! `inputs = "file.csv"`): a `time` column and one column per input, units
//! optional in brackets as in our own results. They are read the way FMPy's
//! `Input` reads its array (fmpy 0.3.32), so that a run here and
//! `fmpy.simulate_fmu(input=…)` see the same values: a continuous Real
//! input is interpolated linearly, a discrete one (and every Integer,
//! Boolean or Enumeration) holds its last value; two rows at the same time
//! are a jump; before the first and after the last row the end values hold.
//! The jumps and the changes of held inputs are events: a Model Exchange
//! group stops its integration there and runs an event iteration.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use model_description::BaseType;

use crate::error::{error, fail, Context, Result};
use crate::fmu::slave::{CallError, Slave};

/// The table as read.
#[derive(Debug, Clone, PartialEq)]
pub struct Signals {
    pub path: PathBuf,
    /// Non-decreasing; equal neighbours mark a jump.
    pub time: Vec<f64>,
    /// Column names without their units.
    pub names: Vec<String>,
    /// The unit in brackets after a name, if any.
    pub units: Vec<Option<String>>,
    /// One vector per column, as long as `time`.
    pub columns: Vec<Vec<f64>>,
}

/// `name [unit]` → (name, unit).
fn split_unit(field: &str) -> (String, Option<String>) {
    let f = field.trim();
    match f.strip_suffix(']').and_then(|r| r.rsplit_once(" [")) {
        Some((name, unit)) => (name.trim().to_string(), Some(unit.trim().to_string())),
        None => (f.to_string(), None),
    }
}

impl Signals {
    /// Read a CSV file: a header `time,name,…` (`time [s]` too), then rows
    /// of numbers (`true`/`false` for Booleans).
    pub fn read(path: &Path) -> Result<Signals> {
        let origin = path.display().to_string();
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_path(path)
            .with_context(|| format!("cannot read input signals {origin}"))?;
        let header = reader
            .headers()
            .with_context(|| format!("{origin}: no header"))?
            .clone();
        let fields: Vec<(String, Option<String>)> = header.iter().map(split_unit).collect();
        match fields.first() {
            Some((t, u)) if t == "time" && u.as_deref().is_none_or(|u| u == "s") => {}
            _ => fail!(
                Scenario,
                "{origin}: the first column must be `time` (in s), then one column per input; \
                 the header is {:?}",
                header.iter().collect::<Vec<_>>().join(",")
            ),
        }
        if fields.len() < 2 {
            fail!(Scenario, "{origin}: no input column after `time`");
        }
        let (names, units): (Vec<String>, Vec<Option<String>>) =
            fields[1..].iter().cloned().unzip();
        for (k, n) in names.iter().enumerate() {
            if n.is_empty() || names[..k].contains(n) {
                fail!(
                    Scenario,
                    "{origin}: column {} is empty or a repeated name {n:?}",
                    k + 2
                );
            }
        }
        let mut time = Vec::new();
        let mut columns = vec![Vec::new(); names.len()];
        for (row, record) in reader.records().enumerate() {
            // The header is line 1.
            let line = row + 2;
            let record = record.with_context(|| format!("{origin}: line {line}"))?;
            if record.len() != names.len() + 1 {
                fail!(
                    Scenario,
                    "{origin}: line {line} has {} fields, the header {}",
                    record.len(),
                    names.len() + 1
                );
            }
            let mut values = record.iter().enumerate().map(|(k, f)| {
                let v = match f {
                    "true" => Ok(1.0),
                    "false" => Ok(0.0),
                    _ => f.parse::<f64>().map_err(|_| ()),
                };
                match v {
                    Ok(v) if v.is_finite() => Ok(v),
                    _ => Err(error!(
                        Scenario,
                        "{origin}: line {line}, column {}: {f:?} is not a finite number",
                        k + 1
                    )),
                }
            });
            let t = values.next().expect("checked length")?;
            if time.last().is_some_and(|&last| t < last) {
                fail!(
                    Scenario,
                    "{origin}: line {line}: time {t} s goes back (the previous row is at {} s)",
                    time.last().unwrap()
                );
            }
            time.push(t);
            for (c, v) in columns.iter_mut().zip(values) {
                c.push(v?);
            }
        }
        if time.is_empty() {
            fail!(Scenario, "{origin}: no rows");
        }
        Ok(Signals {
            path: path.to_path_buf(),
            time,
            names,
            units,
            columns,
        })
    }

    /// The column of that name.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Column `c` at time `t`: interpolated (`discrete` false) or held; at
    /// a jump or a change the value before it, or after it with
    /// `after_event`. Outside the table the end values hold.
    pub fn value(&self, c: usize, t: f64, discrete: bool, after_event: bool) -> f64 {
        let (ts, v) = (&self.time, &self.columns[c]);
        let n = ts.len();
        if n == 1 {
            return v[0];
        }
        // The first row at or after t.
        let i0 = ts.partition_point(|&ti| ti < t);
        if i0 == 0 {
            return v[0];
        }
        if i0 == n {
            return v[n - 1];
        }
        if discrete {
            let mut i = i0 - 1;
            if after_event {
                while i + 1 < n && ts[i + 1] <= t {
                    i += 1;
                }
            }
            return v[i];
        }
        let mut i1 = i0;
        if ts[i1] == t && after_event {
            // Past a jump at t: the last row at t starts the next piece.
            while i1 + 1 < n && ts[i1 + 1] == t {
                i1 += 1;
            }
            if i1 + 1 == n {
                return v[i1];
            }
            i1 += 1;
        }
        let (t0, t1) = (ts[i1 - 1], ts[i1]);
        if t1 == t0 {
            return v[i1];
        }
        let w = (t - t0) / (t1 - t0);
        v[i1 - 1] + w * (v[i1] - v[i1 - 1])
    }

    /// The event times: every jump (two rows at one time) and every change
    /// of a held column (`held`), sorted, once each.
    pub fn events(&self, held: &[usize]) -> Vec<f64> {
        let ts = &self.time;
        let mut e: Vec<f64> = ts
            .windows(2)
            .filter(|w| w[0] == w[1])
            .map(|w| w[0])
            .collect();
        for &c in held {
            let v = &self.columns[c];
            e.extend((1..ts.len()).filter(|&i| v[i] != v[i - 1]).map(|i| ts[i]));
        }
        e.sort_by(f64::total_cmp);
        e.dedup();
        e
    }

    /// The table's time span.
    pub fn span(&self) -> (f64, f64) {
        (self.time[0], *self.time.last().unwrap())
    }
}

/// One input fed from a column of a table.
#[derive(Debug, Clone)]
pub struct SignalInput {
    /// The instance (its index in the system) and the input.
    pub inst: usize,
    pub name: String,
    pub vr: u32,
    pub ty: BaseType,
    /// Held (not interpolated): every type but a continuous Real.
    pub held: bool,
    pub signals: Arc<Signals>,
    pub column: usize,
}

impl SignalInput {
    /// Set the input to its value at `t` (after a jump or change at `t`
    /// with `after_event`).
    pub fn set(&self, slave: &mut Slave, t: f64, after_event: bool) -> Result<(), CallError> {
        let v = self.signals.value(self.column, t, self.held, after_event);
        let vr = [self.vr];
        match self.ty {
            BaseType::Real => slave.set_real(&vr, &[v], t),
            // Integers were read as f64: exact below 2^53; checked when
            // bound that the column holds whole numbers.
            BaseType::Integer => slave.set_integer(&vr, &[v as i64], t),
            BaseType::Enumeration => slave.set_enumeration(&vr, &[v as i32], t),
            BaseType::Boolean => slave.set_boolean(&vr, &[i32::from(v != 0.0)], t),
            BaseType::String => unreachable!("refused when bound"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Result<Signals> {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("s.csv");
        std::fs::write(&p, text).unwrap();
        Signals::read(&p)
    }

    #[test]
    fn values_are_interpolated_or_held_with_jumps_as_fmpy_reads_them() {
        let s = table("time [s],u [N.m],on\n0,0,0\n1,2,0\n1,5,1\n3,1,1\n").unwrap();
        assert_eq!(s.names, ["u", "on"]);
        assert_eq!(s.units[0].as_deref(), Some("N.m"));
        // Linear between rows, the end values outside.
        assert_eq!(s.value(0, 0.5, false, false), 1.0);
        assert_eq!(s.value(0, 2.0, false, false), 3.0);
        assert_eq!(s.value(0, -1.0, false, false), 0.0);
        assert_eq!(s.value(0, 9.0, false, false), 1.0);
        // The jump at 1 s: before it, after it.
        assert_eq!(s.value(0, 1.0, false, false), 2.0);
        assert_eq!(s.value(0, 1.0, false, true), 5.0);
        // Held: the value before a change until it, then the new one.
        assert_eq!(s.value(1, 0.99, true, false), 0.0);
        assert_eq!(s.value(1, 1.0, true, false), 0.0);
        assert_eq!(s.value(1, 1.0, true, true), 1.0);
        assert_eq!(s.value(1, 2.0, true, false), 1.0);
        assert_eq!(s.events(&[]), [1.0]);
        assert_eq!(s.events(&[1]), [1.0]);
        let one = table("time,u\n0.5,7\n").unwrap();
        assert_eq!(one.value(0, 3.0, false, false), 7.0);
    }

    #[test]
    fn bad_tables_are_refused_naming_the_line() {
        for (text, needle) in [
            ("t,u\n0,1\n", "first column must be `time`"),
            ("time\n0\n", "no input column"),
            ("time,u,u\n0,1,2\n", "repeated name"),
            ("time,u\n0,1\n1\n", "line 3"),
            (
                "time,u\n0,1\n1,x\n",
                "line 3, column 2: \"x\" is not a finite number",
            ),
            ("time,u\n0,1\n1,nan\n", "is not a finite number"),
            ("time,u\n1,1\n0.5,2\n", "line 3: time 0.5 s goes back"),
            ("time,u\n", "no rows"),
            ("time [ms],u\n0,1\n", "first column must be `time`"),
        ] {
            let e = table(text).unwrap_err().report();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }
}
