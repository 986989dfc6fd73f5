"""The sweep distributed with Dask (python/dask_sweep.py: each task runs its
run in the worker's process through wmr_fmu) on a LocalCluster gives the
same rows as `harness sweep` on all cores."""

import os
import pathlib
import subprocess
import sys

HARNESS = pathlib.Path(os.environ["WMR_HARNESS"])
SOURCE = pathlib.Path(os.environ["WMR_SOURCE"])
SMALL = SOURCE / "tests" / "sweeps" / "small.toml"


def test_dask_and_rust_sweeps_agree_row_for_row(tmp_path):
    import wmr_fmu
    env = dict(os.environ, WMR_FMU_DIR=str(wmr_fmu.fmus.plant().parent))
    p = subprocess.run([str(HARNESS), "-q", "sweep", str(SMALL), "--out", str(tmp_path / "rust")],
                       capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    rust = (tmp_path / "rust" / "sweep.csv").read_text()
    # The example as a user runs it, from its own folder's copy (the package
    # it imports is the installed wheel).
    example = tmp_path / "dask_sweep.py"
    example.write_text((SOURCE / "python" / "dask_sweep.py").read_text())
    p = subprocess.run([sys.executable, str(example), str(SMALL), "--out", str(tmp_path / "dask.csv"),
                        "--workers", "2"], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert p.returncode == 0, p.stdout + p.stderr
    dask = (tmp_path / "dask.csv").read_text()
    assert dask == rust
    rows = rust.strip().splitlines()
    assert len(rows) == 13 and all(r.endswith(",ok") for r in rows[1:])
    findings = (tmp_path / "rust" / "findings.md").read_text()
    assert "controller.law = 0" in findings and (tmp_path / "rust" / "heatmap-1.png").is_file()
    # One run by hand: the row `harness sweep --run 4` prints.
    p = subprocess.run([str(HARNESS), "-q", "sweep", str(SMALL), "--run", "4"], capture_output=True, text=True,
                       env=env)
    assert p.returncode == 0, p.stderr
    os.environ["WMR_FMU_DIR"] = env["WMR_FMU_DIR"]
    assert wmr_fmu.sweep_file_run(SMALL, 4) == p.stdout.strip() == rows[5]
    assert wmr_fmu.sweep_file_plan(SMALL) == (12, rows[0])
