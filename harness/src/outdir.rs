//! Output folders: the master never mixes its files with another run's.
//!
//! A folder the master writes into carries a marker file. Before a run, a
//! folder that does not exist or is empty is used as it is; a folder with
//! the marker is cleared of the master's own files (results, reports,
//! figures, views, sweep tables, and sub-folders that carry the marker
//! themselves); a non-empty folder without the marker is refused, so that
//! nobody's files are deleted and no figure of another run is left beside
//! new results.

use std::path::Path;

use anyhow::{bail, Context, Result};

/// The marker's file name.
pub const MARKER: &str = ".harness-output";

/// Whether a file name is one the master writes into an output folder.
fn is_ours(name: &str) -> bool {
    matches!(
        name,
        "results.csv" | "report.md" | "index.html" | "sweep.csv" | "findings.md"
    ) || name.ends_with("_out.csv")
        || name.ends_with(".png")
        || name.ends_with(".svg")
}

/// Make `dir` ready for a new run's files (see the module doc).
pub fn prepare(dir: &Path) -> Result<()> {
    if dir.exists() {
        if !dir.is_dir() {
            bail!("output folder {} is a file, not a folder", dir.display());
        }
        let has_entries = std::fs::read_dir(dir)
            .with_context(|| format!("cannot read output folder {}", dir.display()))?
            .next()
            .is_some();
        if has_entries {
            if !dir.join(MARKER).is_file() {
                bail!(
                    "output folder {} is not empty and was not written by harness; \
                     choose another --out or empty it (harness clears only folders it made)",
                    dir.display()
                );
            }
            clear(dir)?;
        }
    } else {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    }
    std::fs::write(
        dir.join(MARKER),
        "This folder was written by harness; a new run here replaces its files.\n",
    )
    .with_context(|| format!("cannot write in output folder {}", dir.display()))
}

/// Remove the master's files from a marked folder, recursively into marked
/// sub-folders (which are removed when nothing else is left in them).
fn clear(dir: &Path) -> Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        let kind = entry.file_type()?;
        if kind.is_dir() && path.join(MARKER).is_file() {
            clear(&path)?;
            std::fs::remove_file(path.join(MARKER))?;
            // Left in place if the user put other files there.
            let _ = std::fs::remove_dir(&path);
        } else if kind.is_file() && is_ours(&name) {
            std::fs::remove_file(&path)
                .with_context(|| format!("cannot remove the old {}", path.display()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (outside review, item 6): a run into a folder holding an
    /// earlier run's plots left them beside the new CSV.
    #[test]
    fn stale_files_of_an_earlier_run_are_removed_and_foreign_folders_refused() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("run");
        prepare(&out).unwrap();
        for f in [
            "results.csv",
            "weights.png",
            "weights.svg",
            "report.md",
            "notes.txt",
        ] {
            std::fs::write(out.join(f), "old").unwrap();
        }
        let sub = out.join("example1");
        prepare(&sub).unwrap();
        std::fs::write(sub.join("errors.png"), "old").unwrap();
        prepare(&out).unwrap();
        let mut left: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, [MARKER, "notes.txt"]);
        // A folder with someone else's files is refused and left alone.
        let theirs = d.path().join("theirs");
        std::fs::create_dir(&theirs).unwrap();
        std::fs::write(theirs.join("plot.png"), "mine").unwrap();
        let e = prepare(&theirs).unwrap_err().to_string();
        assert!(e.contains("not written by harness"), "{e}");
        assert!(theirs.join("plot.png").is_file());
        // A file where the folder should be.
        let file = d.path().join("file");
        std::fs::write(&file, "x").unwrap();
        assert!(prepare(&file).is_err());
    }
}
