//! Results as CSV: a header `time [s],instance.variable [unit],…`, one row
//! per recorded communication point, written as the run goes (buffered,
//! flushed at the end and whenever the run stops on an error).

use std::io::{BufRead, BufWriter, Write};
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};

/// Writes result rows. The writer is shared (behind an uncontended mutex)
/// so that a watchdog can flush the rows so far if an FMU call hangs.
pub struct Recorder {
    out: std::sync::Arc<std::sync::Mutex<BufWriter<std::fs::File>>>,
}

/// A handle that flushes a recorder from another thread.
#[derive(Clone)]
pub struct Flusher(std::sync::Arc<std::sync::Mutex<BufWriter<std::fs::File>>>);

impl Flusher {
    pub fn flush(&self) {
        if let Ok(mut w) = self.0.try_lock() {
            let _ = w.flush();
        }
    }
}

fn header_name(name: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) if !u.is_empty() => format!("{name} [{u}]"),
        _ => name.to_string(),
    }
}

impl Recorder {
    /// Create the file and write the header.
    pub fn create(path: &Path, columns: &[(String, Option<String>)]) -> Result<Recorder> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create folder {}", dir.display()))?;
        }
        let file = std::fs::File::create(path)
            .with_context(|| format!("cannot create results file {}", path.display()))?;
        let mut out = BufWriter::with_capacity(1 << 16, file);
        let mut header = vec!["time [s]".to_string()];
        header.extend(columns.iter().map(|(n, u)| header_name(n, u.as_deref())));
        writeln!(out, "{}", header.join(","))?;
        Ok(Recorder {
            out: std::sync::Arc::new(std::sync::Mutex::new(out)),
        })
    }

    /// A handle for a watchdog.
    pub fn flusher(&self) -> Flusher {
        Flusher(self.out.clone())
    }

    /// One row. Floats are written in Rust's shortest round-trip form, so
    /// reading the file back gives the recorded values bit for bit.
    pub fn row(&mut self, t: f64, values: impl Iterator<Item = f64>) -> std::io::Result<()> {
        let mut out = self
            .out
            .lock()
            .map_err(|_| std::io::Error::other("results writer poisoned"))?;
        write!(out, "{t}")?;
        for v in values {
            write!(out, ",{v}")?;
        }
        out.write_all(b"\n")
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out
            .lock()
            .map_err(|_| std::io::Error::other("results writer poisoned"))?
            .flush()
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        if let Ok(mut w) = self.out.lock() {
            let _ = w.flush();
        }
    }
}

/// A results file read back: column names without units, units, and data
/// column by column (column 0 is time).
pub struct Results {
    pub names: Vec<String>,
    pub units: Vec<Option<String>>,
    pub columns: Vec<Vec<f64>>,
}

impl Results {
    pub fn read(path: &Path) -> Result<Results> {
        let file = std::fs::File::open(path)
            .with_context(|| format!("cannot open results {}", path.display()))?;
        let mut lines = std::io::BufReader::new(file).lines();
        let header = lines
            .next()
            .ok_or_else(|| anyhow!("{}: empty file", path.display()))??;
        let (mut names, mut units) = (Vec::new(), Vec::new());
        for h in header.split(',') {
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
            bail!("{}: the first column is not time", path.display());
        }
        let mut columns = vec![Vec::new(); names.len()];
        for (k, line) in lines.enumerate() {
            let line = line?;
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != names.len() {
                bail!(
                    "{} line {}: {} fields, expected {}",
                    path.display(),
                    k + 2,
                    fields.len(),
                    names.len()
                );
            }
            for (c, f) in fields.iter().enumerate() {
                columns[c].push(f.parse().map_err(|_| {
                    anyhow!("{} line {}: {f:?} is not a number", path.display(), k + 2)
                })?);
            }
        }
        Ok(Results {
            names,
            units,
            columns,
        })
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
