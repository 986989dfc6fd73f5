//! Output folders: the master never mixes its files with another run's,
//! and never deletes a file it did not write.
//!
//! A folder the master writes into carries a marker file that lists the
//! files the master wrote there. Before a run, a folder that does not exist
//! or is empty is used as it is; a folder with the marker is cleared of
//! exactly the files its marker lists (and of marked sub-folders, the same
//! way); a non-empty folder without the marker is refused. When the run is
//! over, whether it succeeded or not, the files that appeared in the folder
//! since it was prepared are listed in the marker ([`OutDir`]'s drop): a
//! user's `my-figure.png` put there before or after the run is never on
//! the list and is never removed.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

/// The marker's file name.
pub const MARKER: &str = ".harness-output";

const HEADER: &str = "This folder was written by harness. A new run here removes the files \
listed below (the ones harness wrote) and nothing else.\nfiles:\n";

/// Whether a file name is one the master writes into an output folder: the
/// rule for markers written before the marker listed its files.
fn is_ours(name: &str) -> bool {
    matches!(
        name,
        "results.csv" | "report.md" | "index.html" | "sweep.csv" | "findings.md" | "events.csv"
    ) || name.ends_with("_out.csv")
        || name.ends_with(".png")
        || name.ends_with(".svg")
}

/// The files a marker lists; `None` for a marker without a list.
fn listed(marker: &Path) -> Option<Vec<String>> {
    let text = std::fs::read_to_string(marker).ok()?;
    let (_, list) = text.split_once("\nfiles:\n")?;
    Some(
        list.lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.contains(['/', '\\']) && *l != ".." && *l != ".")
            .map(String::from)
            .collect(),
    )
}

/// The names of the files directly in `dir`.
fn files_in(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n != MARKER)
                .collect()
        })
        .unwrap_or_default()
}

/// A prepared output folder. Dropping it lists in the marker the files the
/// run added (see the module documentation).
#[derive(Debug)]
pub struct OutDir {
    dir: PathBuf,
    before: BTreeSet<String>,
}

impl Drop for OutDir {
    fn drop(&mut self) {
        let ours: Vec<String> = files_in(&self.dir)
            .into_iter()
            .filter(|n| !self.before.contains(n))
            .collect();
        let _ = std::fs::write(
            self.dir.join(MARKER),
            format!(
                "{HEADER}{}",
                ours.iter().map(|n| format!("{n}\n")).collect::<String>()
            ),
        );
    }
}

/// Make `dir` ready for a new run's files (see the module doc).
pub fn prepare(dir: &Path) -> Result<OutDir> {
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
    std::fs::write(dir.join(MARKER), HEADER)
        .with_context(|| format!("cannot write in output folder {}", dir.display()))?;
    Ok(OutDir {
        dir: dir.to_path_buf(),
        before: files_in(dir),
    })
}

/// Remove the master's files from a marked folder, recursively into marked
/// sub-folders (which are removed when nothing else is left in them).
fn clear(dir: &Path) -> Result<()> {
    let list = listed(&dir.join(MARKER));
    for entry in std::fs::read_dir(dir)? {
        let entry = entry?;
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        let kind = entry.file_type()?;
        let ours = match &list {
            Some(l) => l.contains(&name),
            None => is_ours(&name),
        };
        if kind.is_dir() && path.join(MARKER).is_file() {
            clear(&path)?;
            std::fs::remove_file(path.join(MARKER))?;
            // Left in place if the user put other files there.
            let _ = std::fs::remove_dir(&path);
        } else if kind.is_file() && ours {
            std::fs::remove_file(&path)
                .with_context(|| format!("cannot remove the old {}", path.display()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run into a folder holding an earlier run's plots left them beside
    /// the new CSV; and (regression) a rerun deleted a user's
    /// `my-figure.png`, because every PNG counted as the master's: only the
    /// files the marker lists go.
    #[test]
    fn stale_files_of_an_earlier_run_are_removed_and_foreign_folders_refused() {
        let d = tempfile::tempdir().unwrap();
        let out = d.path().join("run");
        {
            let _run = prepare(&out).unwrap();
            for f in [
                "results.csv",
                "weights.png",
                "weights.svg",
                "report.md",
                "events.csv",
            ] {
                std::fs::write(out.join(f), "old").unwrap();
            }
            let sub = out.join("example1");
            let _sub = prepare(&sub).unwrap();
            std::fs::write(sub.join("errors.png"), "old").unwrap();
        }
        // The user's own files, put there after the run.
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        std::fs::write(out.join("my-figure.png"), "mine").unwrap();
        drop(prepare(&out).unwrap());
        let mut left: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, [MARKER, "my-figure.png", "notes.txt"]);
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
