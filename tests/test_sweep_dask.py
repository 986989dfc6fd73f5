"""The sweep distributed with Dask (python/dask_sweep.py) on a LocalCluster
gives the same rows as `harness sweep` on all cores."""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
SMALL = ROOT / "tests" / "sweeps" / "small.toml"


def test_dask_and_rust_sweeps_agree_row_for_row(harness_bin, plant_fmu, tmp_path):
    p = subprocess.run([str(harness_bin), "-q", "sweep", str(SMALL), "--out", str(tmp_path / "rust")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    rust = (tmp_path / "rust" / "sweep.csv").read_text()
    p = subprocess.run([sys.executable, str(ROOT / "python" / "dask_sweep.py"), str(SMALL),
                        "--out", str(tmp_path / "dask.csv"), "--workers", "2", "--harness", str(harness_bin)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    dask = (tmp_path / "dask.csv").read_text()
    assert dask == rust
    rows = rust.strip().splitlines()
    assert len(rows) == 13 and all(r.endswith(",ok") for r in rows[1:])
    findings = (tmp_path / "rust" / "findings.md").read_text()
    assert "controller.law = 0" in findings and (tmp_path / "rust" / "heatmap-1.png").is_file()
