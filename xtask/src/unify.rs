//! The wheel's build and the release build resolve the same features.
//!
//! cargo resolves features per invocation: maturin builds the extension
//! crate (`python/`) alone, the release build everything else with rust-fmi
//! on, and a dependency both share is compiled once only when both turn on
//! the same features in it. serde with `alloc` in one and without it in the
//! other rebuilt some 35 crates for the wheel (150 s of a 2-core CI run).
//! `python/Cargo.toml` therefore names, unused, the features the release
//! build turns on; [`check`] finds a dependency that has drifted (after an
//! update, a new crate) and says which line to add.

use anyhow::{bail, Context, Result};
use std::collections::{BTreeMap, BTreeSet};

use crate::{cargo, root, say, RELEASE_PACKAGES};

/// A package (`name vX.Y.Z`) and each feature set it is built with (a
/// build dependency can be built twice: for the host and for the target).
type Resolved = BTreeMap<String, BTreeSet<BTreeSet<String>>>;

/// `cargo tree`'s resolved features for the packages `args` select.
fn resolve(args: &[&str]) -> Result<Resolved> {
    let out = cargo()
        .current_dir(root())
        .args(["tree", "-e", "normal,build", "--prefix", "none"])
        .args(["--format", "{p}|{f}"])
        .args(args)
        .output()
        .context("cannot start cargo tree")?;
    if !out.status.success() {
        bail!(
            "cargo tree {args:?} failed: {}",
            String::from_utf8_lossy(&out.stderr).trim_end()
        );
    }
    Ok(parse(&String::from_utf8_lossy(&out.stdout)))
}

/// The lines of `cargo tree --format "{p}|{f}" --prefix none`: `name vX
/// (path)|f1,f2`, with ` (*)` after a package printed before.
fn parse(text: &str) -> Resolved {
    let mut resolved = Resolved::new();
    for line in text.lines() {
        let Some((package, features)) = line.split_once('|') else {
            continue;
        };
        // `name vX.Y.Z` without the path or `(proc-macro)`.
        let package = package.split(' ').take(2).collect::<Vec<_>>().join(" ");
        let features = features.trim_end_matches(" (*)");
        let set = features
            .split(',')
            .filter(|f| !f.is_empty())
            .map(str::to_string)
            .collect();
        resolved.entry(package).or_default().insert(set);
    }
    resolved
}

/// Every dependency of the extension crate that the release build also
/// builds, with a feature set the release build does not build it with.
fn drifted(release: &Resolved, wheel: &Resolved) -> Vec<String> {
    let mut out = Vec::new();
    for (package, sets) in wheel {
        // Our own crates differ on purpose (harness without rust-fmi) or
        // are the extension itself.
        let Some(theirs) = release.get(package) else {
            continue;
        };
        if package.starts_with("harness ") {
            continue;
        }
        for set in sets.difference(theirs) {
            let wanted: Vec<_> = theirs
                .iter()
                .map(|s| s.iter().cloned().collect::<Vec<_>>())
                .collect();
            out.push(format!(
                "{package}: the wheel builds it with {:?}, the release build with {wanted:?}",
                set.iter().collect::<Vec<_>>()
            ));
        }
    }
    out
}

/// Fail naming every dependency whose features the two builds resolve
/// differently (see the module documentation).
pub fn check(features: &str) -> Result<()> {
    let mut args: Vec<&str> = Vec::new();
    if !features.is_empty() {
        args.extend(["--features", features]);
    }
    for p in RELEASE_PACKAGES {
        args.extend(["-p", p]);
    }
    let release = resolve(&args)?;
    let wheel = resolve(&["-p", "wmr-fmu-python"])?;
    let drift = drifted(&release, &wheel);
    if drift.is_empty() {
        return Ok(());
    }
    if features.is_empty() {
        // Without rust-fmi the release build turns on fewer features than
        // python/Cargo.toml names: the wheel then rebuilds them, slower but
        // correct.
        say!(
            "xtask: NOTE: without rust-fmi the wheel builds {} dependencies with other features",
            drift.len()
        );
        return Ok(());
    }
    bail!(
        "the wheel (python/) would build {} shared dependencies with other features than the \
         release build, and so compile them twice; name the release build's features for them \
         in python/Cargo.toml's unify-… dependencies:\n  {}",
        drift.len(),
        drift.join("\n  ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A host and a target build of one package are two sets; the wheel's
    /// set must be one of them; our harness crate is exempt.
    #[test]
    fn drift_is_a_feature_set_the_release_build_lacks() {
        let release = parse(
            "serde v1.0.1|alloc,std\nlibc v0.2.1|std\nlibc v0.2.1|align,std (*)\n\
             harness v0.1.0 (/x/harness)|rust-fmi\npyo3 v0.27.0|\n",
        );
        let wheel = parse(
            "serde v1.0.1|std\nlibc v0.2.1 (proc-macro)|align,std\nharness v0.1.0 (/x)|\n\
             only-here v1.0.0|x\n",
        );
        let d = drifted(&release, &wheel);
        assert_eq!(d.len(), 1, "{d:?}");
        assert!(
            d[0].starts_with("serde v1.0.1: the wheel builds it with [\"std\"]"),
            "{d:?}"
        );
    }
}
