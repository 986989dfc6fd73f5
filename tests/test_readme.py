"""The README's "Using the FMUs elsewhere" snippets, run as a user would
paste them (from the repository root), so they cannot go stale."""

import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def snippet(name):
    text = (ROOT / "README.md").read_text()
    m = re.search(r"<!-- snippet: " + re.escape(name) + r" -->\n```\w*\n(.*?)```", text, re.S)
    assert m, f"README has no snippet {name!r}"
    return m.group(1)


@pytest.mark.parametrize("name", ["fmpy", "fmpy-me", "fmpy-fmi3", "fmpy-fmi3-structural", "libcosim"])
def test_python_snippets_run(name, plant_fmu, controller_fmu, harness_bin):
    p = subprocess.run([sys.executable, "-c", snippet(name)], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr


def test_omsimulator_snippet_writes_the_ssp(harness_bin, plant_fmu):
    first = snippet("omsimulator").splitlines()[0]
    ssp = ROOT / "target" / "example2-nn.ssp"
    # A file left by an earlier run must not make the test pass.
    ssp.unlink(missing_ok=True)
    p = subprocess.run(first, shell=True, cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert ssp.is_file()
    import zipfile
    with zipfile.ZipFile(ssp) as z:
        names = z.namelist()
    assert "SystemStructure.ssd" in names and any(n.endswith(".fmu") for n in names), names


def test_swap_scenario_in_readme_is_the_tested_file():
    assert snippet("swap-scenario") == (ROOT / "tests" / "thirdparty" / "swap-unicycle.toml").read_text()


def test_pythonfmu_host_snippet_sets_a_loadable_libpython():
    cmd = snippet("pythonfmu-host").split("target/release/harness")[0] + "python3 -c 'import ctypes, os; ctypes.CDLL(os.environ[\"LD_PRELOAD\"])'"
    p = subprocess.run(cmd.replace("\\\n", " "), shell=True, cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


def test_readme_results_table_is_what_the_code_produces(harness_bin, plant_fmu, tmp_path):
    p = subprocess.run([str(harness_bin), "-q", "demo", "--no-sweep", "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    report = (tmp_path / "report.md").read_text()
    readme = (ROOT / "README.md").read_text()
    for name in ("results-table", "claims", "coupling"):
        fresh = block(report, name)
        assert fresh.count("\n") >= 2, f"the report's {name} block is empty"
        assert block(readme, name) == fresh, f"README's {name} is stale: run `cargo xtask demo`"


def block(text, name):
    m = re.search(f"<!-- {name} -->\n(.*?)<!-- /{name} -->", text, re.S)
    assert m, f"no block {name}"
    return m.group(1)


def fingerprint(table, sweep_files):
    import hashlib
    text = table + "".join(p.read_text() for p in sweep_files)
    return hashlib.sha256(text.encode()).hexdigest()


BUILT_IN_SWEEPS = [ROOT / "harness" / "sweeps" / f for f in
                   ("slip-disturbance.toml", "nn-limit.toml", "tau-limit.toml")]


def test_readme_sweep_summary_belongs_to_its_table_and_the_sweep_files():
    """The sweep lines are written by `cargo xtask demo`, never typed; their
    fingerprint (SHA-256 of the results table and the three sweep files)
    ties them to the table the test above checks against the code, so a
    model or sweep change without a new main job fails here."""
    readme = (ROOT / "README.md").read_text()
    summary = block(readme, "sweep-summary")
    m = re.search(r"<!-- fingerprint: ([0-9a-f]{64}) -->", summary)
    assert m, "the README's sweep summary has no fingerprint: run `cargo xtask demo`"
    assert m.group(1) == fingerprint(block(readme, "results-table"), BUILT_IN_SWEEPS), (
        "the README's sweep summary is older than its results table or the sweep files: "
        "run `cargo xtask demo`")
    # One line per sweep and law, with the run counts the sweep files give.
    runs = [int(n) for n in re.findall(r"\*\* \((\d+) runs", summary)]
    assert runs == [490, 490, 30, 30, 147, 147], runs


def test_the_sweep_summary_says_what_its_rows_say(harness_bin, plant_fmu, tmp_path):
    """The summary's generator against a small sweep: every count and worst
    value recomputed here from sweep.csv (a failed run counts as lost)."""
    import csv
    sweep = tmp_path / "small.toml"
    sweep.write_text('''name = "small"
base = "builtin:example2-nn"
stop_time = 6.0
[grid]
"controller.law" = [0, 1]
"plant.disturbance_scale" = [0.0, 3.0]
"plant.slip_scale" = [0.0, 3.0, 60.0]
"controller.seed" = [1, 2]
[heatmap]
x = "plant.slip_scale"
y = "plant.disturbance_scale"
per = "controller.law"
threshold = 0.05
max_error = 0.05
torque_limit = 95.0
labels = ["NN law", "FL law"]
''')
    out = tmp_path / "out"
    p = subprocess.run([str(harness_bin), "-q", "sweep", str(sweep), "--out", str(out)],
                       capture_output=True, text=True)
    assert p.returncode in (0, 3), p.stderr
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    findings = (out / "findings.md").read_text()
    lines = [l for l in findings.splitlines() if l.startswith("- **small, ")]
    assert len(lines) == 2, findings
    crits = [("final_error", 0.05, True, 3), ("max_error_after_5s", 0.05, False, 2),
             ("max_abs_torque", 95.0, False, 0)]
    for law, line in zip(("0", "1"), lines):
        mine = [r for r in rows if r["controller.law"] == law]
        cells = {}
        for r in mine:
            cells.setdefault((r["plant.disturbance_scale"], r["plant.slip_scale"]), []).append(r)
        expect = [f"({len(mine)} runs, {len(cells)} grid points"]
        for col, bound, mean, digits in crits:
            lost, worst = 0, float("-inf")
            for runs in cells.values():
                ok = [float(r[col]) for r in runs if r["status"] == "ok"]
                v = (sum(ok) / len(ok) if mean else max(ok)) if ok else float("nan")
                if v == v:
                    worst = max(worst, v)
                if len(ok) < len(runs) or v > bound:
                    lost += 1
            expect.append(f"at {lost} of {len(cells)} (worst {worst:.{digits}f} ")
        failed = sum(r["status"] != "ok" for r in mine)
        if failed:
            expect.append(f"; {failed} runs failed (counted as lost)")
        for e in expect:
            assert e in line, f"{e!r} not in {line!r}"
    # The grid holds a slip (60 ×) where FL's runs diverge: the failed
    # branch above was exercised.
    assert any(r["status"] != "ok" for r in rows if r["controller.law"] == "1"), rows


def test_every_model_reference_names_a_section_of_docs_model_md():
    """Code, descriptions and docs cite docs/model.md by section; each cited
    section exists, and the repository no longer cites a file it does not
    hold (the contract file outside the repository)."""
    import re
    model = (ROOT / "docs" / "model.md").read_text()
    sections = set(re.findall(r"^## (\d+)\.", model, re.M))
    assert sections == {str(k) for k in range(1, 15)}, sections
    cited, stale = set(), []
    for path in ROOT.rglob("*"):
        if any(p in path.parts for p in ("target", ".venv", ".git", "results")) or not path.is_file():
            continue
        if path.suffix not in {".rs", ".toml", ".py", ".md", ".c", ".xml"}:
            continue
        text = path.read_text(errors="replace")
        if "MODEL" + ".md" in text:
            stale.append(str(path.relative_to(ROOT)))
        for m in re.finditer(r"docs/model\.md §(\d+)(?:[–-](\d+))?", text):
            cited.add(m.group(1))
            if m.group(2):
                cited.add(m.group(2))
    assert not stale, f"files citing the old contract file: {stale}"
    assert cited and cited <= sections, cited - sections


def test_readme_links_to_files_resolve():
    import re
    readme = (ROOT / "README.md").read_text()
    for target in re.findall(r"\]\(([^)#:]+)\)", readme):
        assert (ROOT / target).exists(), target
