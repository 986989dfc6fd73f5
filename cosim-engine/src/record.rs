//! Results as CSV: a header `time [s],instance.variable [unit],…`, one row
//! per recorded communication point, written as the run goes (buffered,
//! flushed at least once a second of wall time with
//! [`Recorder::flush_every`], at the end, and whenever the run stops).
//! Numbers are written in the shortest form that reads back bit for bit,
//! with an exponent where that is shorter (ryu); strings are quoted.

use std::io::{BufWriter, Write};
use std::path::Path;
use std::sync::{Arc, Mutex, Weak};
use std::time::Duration;

use crate::error::{error, fail, Context, Result};

type Shared = Arc<Mutex<BufWriter<std::fs::File>>>;

/// Writes result rows. The writer is shared (behind an uncontended mutex)
/// so that a watchdog or a timer can flush the rows so far.
pub struct Recorder {
    /// The file; `None` for a recorder that only keeps the rows
    /// ([`Recorder::in_memory`]).
    out: Option<Shared>,
    /// The time of the last row written (NaN before the first).
    last: f64,
    /// The rows as [`Results::read`] would read the file back (a run's
    /// results file only): the report needs no second pass over the file.
    kept: Option<Results>,
    /// Per column of `kept`: whether a field did not read as a number.
    is_text: Vec<bool>,
}

/// A handle that flushes a recorder from another thread.
#[derive(Clone)]
pub struct Flusher(Option<Shared>);

impl Flusher {
    /// Flush complete rows (a row is written under the lock, so a flush
    /// never ends inside one).
    pub fn flush(&self) {
        if let Some(Ok(mut w)) = self.0.as_ref().map(|w| w.try_lock()) {
            let _ = w.flush();
        }
    }
}

/// One recorded value.
#[derive(Debug, Clone, Copy)]
pub enum Field<'a> {
    Num(f64),
    /// A String variable's bytes (UTF-8 as the FMU gave them).
    Text(&'a [u8]),
}

/// A unit as people write it: FMI unit names join factors with a dot
/// (`N.m`, `kg.m2`); headers, plots and reports write `N·m`, `kg·m2`, so
/// that one spelling is used everywhere the master shows a unit.
pub fn display_unit(unit: &str) -> String {
    unit.replace('.', "·")
}

fn header_name(name: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) if !u.is_empty() => format!("{name} [{}]", display_unit(u)),
        _ => name.to_string(),
    }
}

/// A header field, quoted when it holds a comma, quote or line break.
pub fn csv_name(name: &str) -> String {
    if name.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", name.replace('"', "\"\""))
    } else {
        name.to_string()
    }
}

/// The shortest text that parses back to exactly `v` (exponent form where
/// it is shorter: 2.2250738585072014e-308, not 326 digits).
pub fn write_number(out: &mut impl Write, v: f64) -> std::io::Result<()> {
    let mut b = ryu::Buffer::new();
    out.write_all(b.format(v).as_bytes())
}

fn write_text(out: &mut impl Write, t: &[u8]) -> std::io::Result<()> {
    out.write_all(b"\"")?;
    for part in t.split_inclusive(|&c| c == b'"') {
        out.write_all(part)?;
        if part.last() == Some(&b'"') {
            out.write_all(b"\"")?;
        }
    }
    out.write_all(b"\"")
}

impl Recorder {
    /// Create the file and write the header.
    pub fn create(path: &Path, columns: &[(String, Option<String>)]) -> Result<Recorder> {
        let rec = Self::create_with_header(
            path,
            "time [s]",
            columns.iter().map(|(n, u)| header_name(n, u.as_deref())),
        )?;
        Ok(rec.keeping(columns))
    }

    /// A recorder that keeps the rows in memory only (no file, nothing
    /// formatted): [`Recorder::take_results`] gives them as a file written
    /// by [`Recorder::create`] would read back.
    pub fn in_memory(columns: &[(String, Option<String>)]) -> Recorder {
        Recorder {
            out: None,
            last: f64::NAN,
            kept: None,
            is_text: Vec::new(),
        }
        .keeping(columns)
    }

    /// This recorder, keeping its rows for [`Recorder::take_results`].
    fn keeping(mut self, columns: &[(String, Option<String>)]) -> Recorder {
        let rec = &mut self;
        let width = columns.len() + 1;
        rec.kept = Some(Results {
            names: std::iter::once("time".to_string())
                .chain(columns.iter().map(|(n, _)| n.clone()))
                .collect(),
            units: std::iter::once(Some("s".to_string()))
                .chain(
                    columns
                        .iter()
                        .map(|(_, u)| u.as_deref().filter(|u| !u.is_empty()).map(display_unit)),
                )
                .collect(),
            columns: vec![Vec::new(); width],
            texts: vec![None; width],
        });
        rec.is_text = vec![false; width];
        self
    }

    /// Room for `rows` kept rows, so that recording them allocates nothing.
    pub fn reserve(&mut self, rows: usize) {
        if let Some(k) = &mut self.kept {
            for (c, col) in k.columns.iter_mut().enumerate() {
                if !self.is_text[c] {
                    col.reserve(rows);
                }
            }
        }
    }

    /// The rows written so far, as [`Results::read`] reads the file (the
    /// numbers bit for bit: the file holds their shortest round-trip
    /// text); `None` for a recorder that keeps none (`create_plain`).
    pub fn take_results(&mut self) -> Option<Results> {
        let mut r = self.kept.take()?;
        for (c, text) in self.is_text.iter().enumerate() {
            if *text {
                r.columns[c].fill(f64::NAN);
            } else {
                r.texts[c] = None;
            }
        }
        Some(r)
    }

    /// Create the file with the plain names of an FMI cross-check result
    /// (`time`, then the variable names without units).
    pub fn create_plain(path: &Path, names: &[String]) -> Result<Recorder> {
        Self::create_with_header(path, "time", names.iter().cloned())
    }

    fn create_with_header(
        path: &Path,
        time: &str,
        names: impl Iterator<Item = String>,
    ) -> Result<Recorder> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create folder {}", dir.display()))?;
        }
        let file = std::fs::File::create(path)
            .with_context(|| format!("cannot create results file {}", path.display()))?;
        let mut out = BufWriter::with_capacity(1 << 16, file);
        let mut header = vec![time.to_string()];
        header.extend(names.map(|n| csv_name(&n)));
        writeln!(out, "{}", header.join(","))?;
        Ok(Recorder {
            out: Some(Arc::new(Mutex::new(out))),
            last: f64::NAN,
            kept: None,
            is_text: Vec::new(),
        })
    }

    /// A handle for a watchdog.
    pub fn flusher(&self) -> Flusher {
        Flusher(self.out.clone())
    }

    /// Flush complete rows every `period` of wall time from a background
    /// thread, which ends by itself once the recorder is dropped.
    pub fn flush_every(&self, period: Duration) {
        let Some(out) = &self.out else { return };
        let weak: Weak<Mutex<BufWriter<std::fs::File>>> = Arc::downgrade(out);
        let tick = Duration::from_millis(50).min(period);
        std::thread::spawn(move || {
            let mut waited = Duration::ZERO;
            loop {
                std::thread::sleep(tick);
                waited += tick;
                let Some(out) = weak.upgrade() else { return };
                if waited >= period {
                    waited = Duration::ZERO;
                    Flusher(Some(out)).flush();
                }
            }
        });
    }

    /// One row. Floats are written in their shortest round-trip form, so
    /// reading the file back gives the recorded values bit for bit.
    pub fn row<'a>(
        &mut self,
        t: f64,
        values: impl Iterator<Item = Field<'a>>,
    ) -> std::io::Result<()> {
        self.last = t;
        if let Some(k) = &mut self.kept {
            k.columns[0].push(t);
        }
        let Some(out) = &self.out else {
            // Kept only: nothing to format.
            if let Some(k) = &mut self.kept {
                for (c, v) in (1..).zip(values) {
                    keep(k, &mut self.is_text[c], c, v);
                }
            }
            return Ok(());
        };
        let mut out = out
            .lock()
            .map_err(|_| std::io::Error::other("results writer poisoned"))?;
        write_number(&mut *out, t)?;
        for (c, v) in (1..).zip(values) {
            out.write_all(b",")?;
            match v {
                Field::Num(x) => write_number(&mut *out, x)?,
                Field::Text(b) => write_text(&mut *out, b)?,
            }
            if let Some(k) = &mut self.kept {
                keep(k, &mut self.is_text[c], c, v);
            }
        }
        out.write_all(b"\n")
    }

    /// The time of the last row written; `None` before the first.
    pub fn last_time(&self) -> Option<f64> {
        (!self.last.is_nan()).then_some(self.last)
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        match &self.out {
            Some(out) => out
                .lock()
                .map_err(|_| std::io::Error::other("results writer poisoned"))?
                .flush(),
            None => Ok(()),
        }
    }
}

/// One field into the kept results of column `c` as the file reads back: a
/// text that parses as a number is that number (as in [`Results::read`]),
/// any other makes the column a text column.
fn keep(k: &mut Results, is_text: &mut bool, c: usize, v: Field) {
    match v {
        // The file's "NaN" reads back as the one quiet NaN.
        Field::Num(x) => k.columns[c].push(if x.is_nan() { f64::NAN } else { x }),
        Field::Text(b) => {
            let text = String::from_utf8_lossy(b);
            match text.parse::<f64>() {
                Ok(x) => k.columns[c].push(x),
                Err(_) => {
                    *is_text = true;
                    k.columns[c].push(f64::NAN);
                }
            }
            k.texts[c]
                .get_or_insert_with(Vec::new)
                .push(text.into_owned());
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if let Some(Ok(mut w)) = self.out.as_ref().map(|w| w.lock()) {
            let _ = w.flush();
        }
    }
}

/// A results file read back: column names without units, units, and data
/// column by column (column 0 is time). A column whose fields are not all
/// numbers is a text column: its values are in `texts`, its numbers NaN.
pub struct Results {
    pub names: Vec<String>,
    pub units: Vec<Option<String>>,
    pub columns: Vec<Vec<f64>>,
    /// Per column: the text values of a text column, `None` for numbers.
    pub texts: Vec<Option<Vec<String>>>,
}

impl Results {
    pub fn read(path: &Path) -> Result<Results> {
        let file = std::fs::File::open(path)
            .with_context(|| format!("cannot open results {}", path.display()))?;
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(file);
        let header = reader
            .headers()
            .map_err(|e| error!(Results, "{}: {e}", path.display()))?
            .clone();
        if header.is_empty() {
            fail!(Results, "{}: empty file", path.display());
        }
        let (mut names, mut units) = (Vec::new(), Vec::new());
        for h in header.iter() {
            match h.split_once(" [") {
                Some((n, u)) => {
                    names.push(n.to_string());
                    units.push(Some(u.trim_end_matches(']').to_string()));
                }
                None => {
                    names.push(h.to_string());
                    units.push(None);
                }
            }
        }
        if names.first().map(String::as_str) != Some("time") {
            fail!(Results, "{}: the first column is not time", path.display());
        }
        // Numbers are parsed straight from the fields; a column that holds
        // something else is a text column, whose fields are collected in a
        // second pass (only then: results of our FMUs are all numbers).
        let width = names.len();
        let mut columns: Vec<Vec<f64>> = vec![Vec::new(); width];
        let mut is_text = vec![false; width];
        let mut record = csv::ByteRecord::new();
        let mut line = 1;
        while reader
            .read_byte_record(&mut record)
            .map_err(|e| error!(Results, "{} line {}: {e}", path.display(), line + 1))?
        {
            line += 1;
            if record.len() != width {
                fail!(
                    Results,
                    "{} line {line}: {} fields, expected {width}",
                    path.display(),
                    record.len()
                );
            }
            for (c, f) in record.iter().enumerate() {
                let x = std::str::from_utf8(f)
                    .ok()
                    .and_then(|t| t.parse::<f64>().ok());
                match x {
                    Some(x) => columns[c].push(x),
                    None if c == 0 => fail!(
                        Results,
                        "{} line {line}: time {:?} is not a number",
                        path.display(),
                        String::from_utf8_lossy(f)
                    ),
                    None => {
                        is_text[c] = true;
                        columns[c].push(f64::NAN);
                    }
                }
            }
        }
        let mut texts: Vec<Option<Vec<String>>> = vec![None; width];
        if is_text.iter().any(|&t| t) {
            let file = std::fs::File::open(path)
                .with_context(|| format!("cannot open results {}", path.display()))?;
            let mut again = csv::ReaderBuilder::new()
                .has_headers(true)
                .from_reader(file);
            for (c, t) in texts.iter_mut().enumerate() {
                if is_text[c] {
                    *t = Some(Vec::with_capacity(columns[c].len()));
                    columns[c].fill(f64::NAN);
                }
            }
            for rec in again.records() {
                let rec = rec.map_err(|e| error!(Results, "{}: {e}", path.display()))?;
                for (c, t) in texts.iter_mut().enumerate() {
                    if let Some(t) = t {
                        t.push(rec[c].to_string());
                    }
                }
            }
        }
        Ok(Results {
            names,
            units,
            columns,
            texts,
        })
    }

    /// Whether column `k` holds numbers.
    pub fn is_numeric(&self, k: usize) -> bool {
        self.texts.get(k).is_none_or(Option::is_none)
    }

    /// The column of that name.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    pub fn time(&self) -> &[f64] {
        &self.columns[0]
    }

    /// The first column whose name ends with `.suffix`.
    pub fn find(&self, suffix: &str) -> Option<(&str, &[f64])> {
        self.names
            .iter()
            .position(|n| n.ends_with(&format!(".{suffix}")))
            .map(|i| (self.names[i].as_str(), self.columns[i].as_slice()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(v: f64) -> String {
        let mut out = Vec::new();
        write_number(&mut out, v).unwrap();
        String::from_utf8(out).unwrap()
    }

    /// Regression: 2.2250738585072014e-308 was
    /// written as a 326-character decimal.
    #[test]
    fn csv_numbers_take_the_exponent_form_where_it_is_shorter_and_read_back_exactly() {
        assert_eq!(text(2.2250738585072014e-308), "2.2250738585072014e-308");
        assert_eq!(text(1e300), "1e300");
        assert_eq!(text(0.001), "0.001");
        assert_eq!(text(-3.5), "-3.5");
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..100_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if !v.is_finite() {
                continue;
            }
            let t = text(v);
            assert!(t.len() <= 24, "{t}");
            assert_eq!(t.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{t}");
        }
    }

    /// The flusher is what gets rows to the file while the buffer is far
    /// from full (a long run recording a row every few seconds): without it
    /// the row stays in the buffer, with it the row arrives within periods.
    /// (Regression: the CLI test's 60 s limit passed with the flusher
    /// removed, because 64 KiB of rows filled the buffer anyway.)
    #[test]
    fn the_flusher_writes_buffered_rows_and_nothing_else_does() {
        let d = tempfile::tempdir().unwrap();
        let rows = |p: &std::path::Path| {
            std::fs::read_to_string(p)
                .map_or(0, |t| t.lines().filter(|l| l.starts_with("1.0,")).count())
        };
        let cols = [("a.x".to_string(), None)];
        let quiet = d.path().join("quiet.csv");
        let mut rec = Recorder::create(&quiet, &cols).unwrap();
        rec.row(1.0, [Field::Num(2.0)].into_iter()).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(300));
        assert_eq!(rows(&quiet), 0, "no flusher: the row waits in the buffer");
        let flushed = d.path().join("flushed.csv");
        let mut rec2 = Recorder::create(&flushed, &cols).unwrap();
        rec2.flush_every(std::time::Duration::from_millis(100));
        rec2.row(1.0, [Field::Num(2.0)].into_iter()).unwrap();
        let start = std::time::Instant::now();
        while rows(&flushed) == 0 {
            assert!(start.elapsed().as_secs() < 30, "the flusher wrote nothing");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        drop((rec, rec2));
    }

    #[test]
    fn strings_are_quoted_and_read_back() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("r.csv");
        let mut rec = Recorder::create(
            &p,
            &[("a.s".into(), None), ("a.x".into(), Some("m".into()))],
        )
        .unwrap();
        rec.row(
            0.0,
            [Field::Text(b"say \"hi\", twice"), Field::Num(1.5)].into_iter(),
        )
        .unwrap();
        rec.row(0.5, [Field::Text(b""), Field::Num(2.0)].into_iter())
            .unwrap();
        drop(rec);
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(
            text.contains("0.0,\"say \"\"hi\"\", twice\",1.5\n"),
            "{text}"
        );
        let r = Results::read(&p).unwrap();
        assert_eq!(
            r.texts[1].as_deref(),
            Some(&["say \"hi\", twice".to_string(), String::new()][..])
        );
        assert_eq!(r.column("a.x").unwrap(), &[1.5, 2.0]);
        assert!(r.is_numeric(2) && !r.is_numeric(1));
    }

    /// The rows kept in memory equal the file read back, bit for bit: the
    /// report is made from them instead of a second pass over the file.
    #[test]
    fn the_kept_rows_are_the_file_read_back() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("r.csv");
        let cols = [
            ("a.s".to_string(), None),
            ("a.n".to_string(), None),
            ("a.x".to_string(), Some("N.m".to_string())),
            ("a.y".to_string(), Some(String::new())),
        ];
        let mut rec = Recorder::create(&p, &cols).unwrap();
        let nums = [0.1 + 0.2, 2.2250738585072014e-308, f64::NAN, -0.0, 1e300];
        for (k, &x) in nums.iter().enumerate() {
            let s = format!("say \"{k}\", twice");
            let n = k.to_string();
            rec.row(
                k as f64 * 0.001,
                [
                    Field::Text(s.as_bytes()),
                    Field::Text(n.as_bytes()),
                    Field::Num(x),
                    Field::Num(-x),
                ]
                .into_iter(),
            )
            .unwrap();
        }
        let kept = rec.take_results().unwrap();
        drop(rec);
        let read = Results::read(&p).unwrap();
        assert_eq!((&kept.names, &kept.units), (&read.names, &read.units));
        assert_eq!(kept.texts, read.texts);
        for (a, b) in kept.columns.iter().zip(&read.columns) {
            let bits = |c: &[f64]| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(a), bits(b));
        }
        // A String column whose values all read as numbers is numbers.
        assert!(!kept.is_numeric(1) && kept.is_numeric(2));
        // Kept only, without a file: the same.
        let mut mem = Recorder::in_memory(&cols);
        for (k, &x) in nums.iter().enumerate() {
            let s = format!("say \"{k}\", twice");
            let n = k.to_string();
            let row = [
                Field::Text(s.as_bytes()),
                Field::Text(n.as_bytes()),
                Field::Num(x),
                Field::Num(-x),
            ];
            mem.row(k as f64 * 0.001, row.into_iter()).unwrap();
        }
        let mem = mem.take_results().unwrap();
        assert_eq!(
            (&mem.names, &mem.units, &mem.texts),
            (&read.names, &read.units, &read.texts)
        );
        let bits = |r: &Results| {
            r.columns
                .iter()
                .map(|c| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&mem), bits(&read));
    }
}
