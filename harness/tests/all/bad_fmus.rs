//! The master against broken FMUs: every one gets a clear error and a
//! non-zero exit, never a crash or a write outside its folders.

use crate::support;

use std::io::Write;
use std::path::{Path, PathBuf};

use support::*;

fn zip_with(path: &Path, entries: &[(&str, &[u8])], symlink: Option<(&str, &str)>) -> PathBuf {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let o = zip::write::SimpleFileOptions::default();
    for (name, data) in entries {
        zip.start_file(*name, o).unwrap();
        zip.write_all(data).unwrap();
    }
    if let Some((name, target)) = symlink {
        zip.add_symlink(name, target, o).unwrap();
    }
    zip.finish().unwrap();
    path.to_path_buf()
}

fn run_one(dir: &Path, fmu: &Path, extra: &[&str]) -> std::process::Output {
    let s = scenario(
        dir,
        "s.toml",
        &format!("stop_time = 2.0\nstep = 0.01\n[[instance]]\nname = \"g\"\nfmu = \"{}\"\nparameters = {{ mode = 4, u = 1.0 }}\n", fmu.display()),
    );
    let mut args = vec!["run", s.to_str().unwrap(), "--no-plots", "--out"];
    let out = dir.join("out");
    args.push(out.to_str().unwrap());
    args.extend_from_slice(extra);
    harness(&args, dir)
}

const MD: &str = include_str!("../../../tests/fmus/cs/gain.xml");

#[test]
fn zip_slip_and_symlink_entries_are_refused_and_nothing_is_written_outside() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let md = MD.replace("GUID_PLACEHOLDER", GAIN_GUID);
    let victim = std::env::temp_dir().join(format!("wmr-zip-slip-{}.txt", std::process::id()));
    let name = format!("../{}", victim.file_name().unwrap().to_string_lossy());
    for (label, fmu) in [
        (
            "dotdot",
            zip_with(
                &d.join("a.fmu"),
                &[("modelDescription.xml", md.as_bytes()), (&name, b"pwned")],
                None,
            ),
        ),
        (
            "absolute",
            zip_with(
                &d.join("b.fmu"),
                &[
                    ("modelDescription.xml", md.as_bytes()),
                    (victim.to_str().unwrap(), b"pwned"),
                ],
                None,
            ),
        ),
        (
            "symlink",
            zip_with(
                &d.join("c.fmu"),
                &[("modelDescription.xml", md.as_bytes())],
                Some(("binaries", "/etc")),
            ),
        ),
    ] {
        let out = harness(&["inspect", fmu.to_str().unwrap()], d);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{label}: {err}");
        assert!(
            err.contains("outside the FMU folder") || err.contains("symbolic link"),
            "{label}: {err}"
        );
        assert!(
            !victim.exists(),
            "{label}: wrote outside the extraction folder"
        );
    }
}

#[test]
fn malformed_descriptions_and_entity_bombs_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let bomb = "<?xml version=\"1.0\"?>\n<!DOCTYPE lolz [<!ENTITY lol \"lol\"><!ENTITY lol2 \"&lol;&lol;&lol;&lol;\"><!ENTITY lol3 \"&lol2;&lol2;&lol2;\">]>\n<fmiModelDescription fmiVersion=\"2.0\" modelName=\"&lol3;\" guid=\"g\"><ModelVariables/><ModelStructure/></fmiModelDescription>";
    for (label, xml, needle) in [
        ("garbage", "this is not xml <<<", "cannot read modelDescription.xml"),
        ("truncated", &MD[..MD.len() / 2], "cannot read modelDescription.xml"),
        ("bomb", bomb, "entity"),
        ("fmi1", "<fmiModelDescription fmiVersion=\"1.0\" modelName=\"m\" guid=\"g\"><ModelVariables/><ModelStructure/></fmiModelDescription>", "fmiVersion"),
    ] {
        let fmu = zip_with(&d.join(format!("{label}.fmu")), &[("modelDescription.xml", xml.as_bytes())], None);
        let out = harness(&["inspect", fmu.to_str().unwrap()], d);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "{label}: {err}");
        assert!(err.contains(needle), "{label}: {err}");
    }
}

#[test]
fn an_fmu_that_never_returns_is_stopped_by_the_timeout_with_results_kept() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    let t0 = std::time::Instant::now();
    let out = run_one(d, &g, &["--timeout", "1"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(
        err.contains("instance g did not return from an FMI call within 1 s"),
        "{err}"
    );
    assert!(t0.elapsed().as_secs_f64() < 20.0);
    let r = cosim_engine::Results::read(&d.join("out/results.csv")).unwrap();
    let last = *r.time().last().unwrap();
    assert!(
        (last - 1.0).abs() < 1e-9,
        "rows up to the hanging step are kept: last {last}"
    );
}

/// Regression: a zip bomb (a small archive that inflates to far more than
/// any FMU) was extracted until the disk was full. The total size is
/// capped, declared and actual, with a clear error.
#[test]
fn a_zip_bomb_is_refused_with_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let md = MD.replace("GUID_PLACEHOLDER", GAIN_GUID);
    let zeros = vec![0u8; 3 << 20];
    let fmu = zip_with(
        &d.join("bomb.fmu"),
        &[
            ("modelDescription.xml", md.as_bytes()),
            ("resources/zeros.bin", &zeros),
        ],
        None,
    );
    assert!(
        std::fs::metadata(&fmu).unwrap().len() < 100_000,
        "it compresses"
    );
    let dest = d.join("x");
    std::fs::create_dir(&dest).unwrap();
    let e = cosim_engine::archive::extract_limited(&fmu, &dest, 1 << 20)
        .unwrap_err()
        .report();
    assert!(
        e.contains("more than the 1048576 bytes") && e.contains("zip bomb"),
        "{e}"
    );
    // Under the limit it extracts.
    let dest = d.join("y");
    std::fs::create_dir(&dest).unwrap();
    cosim_engine::archive::extract_limited(&fmu, &dest, 4 << 20).unwrap();
    assert_eq!(
        std::fs::metadata(dest.join("resources/zeros.bin"))
            .unwrap()
            .len(),
        3 << 20
    );
}

/// Regression: extraction folders (`harness-fmu-*` in the temporary
/// directory) were left behind when a run failed or was stopped by the
/// watchdog (which exits at once, running no destructors).
#[test]
fn extraction_folders_are_removed_when_a_run_fails_or_times_out() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let g = gain_fmu(d, "gain", &Gain::default());
    let tmp = d.join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    for (mode, extra) in [(1, vec![]), (4, vec!["--timeout", "1"])] {
        let s = scenario(
            d,
            &format!("s{mode}.toml"),
            &format!(
                "stop_time = 2.0\nstep = 0.01\n[[instance]]\nname = \"g\"\nfmu = \"{}\"\nparameters = {{ mode = {mode}, u = 1.0 }}\n",
                g.display()
            ),
        );
        let out_dir = d.join(format!("out{mode}"));
        let mut args = vec![
            "run",
            s.to_str().unwrap(),
            "--no-plots",
            "--out",
            out_dir.to_str().unwrap(),
        ];
        args.extend(extra);
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_harness"))
            .args(&args)
            .env("TMPDIR", &tmp)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(3), "mode {mode}: {}", stderr(&out));
        let left: Vec<_> = std::fs::read_dir(&tmp)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert!(left.is_empty(), "mode {mode}: left behind {left:?}");
    }
}
