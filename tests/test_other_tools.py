"""Our FMUs in other people's tools: fmu-manipulation-toolbox's checker,
and FMPy driving the closed loop in the master's documented order, compared
value by value with the Rust master's CSV."""

import os
import subprocess
import sys

import numpy as np
import pytest

import results
from cosim import closed_loop

VENV_BIN = os.path.dirname(sys.executable)


@pytest.mark.parametrize("which", ["plant_fmu", "controller_fmu"])
def test_fmu_manipulation_toolbox_check_passes(which, request):
    fmu = request.getfixturevalue(which)
    p = subprocess.run([os.path.join(VENV_BIN, "fmutool"), "-input", str(fmu), "-check"],
                       capture_output=True, text=True)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "This FMU seems to be compliant with FMI-2.0" in out, out
    assert "No semantic error" in out, out


def run_master(harness_bin, tmp_path, builtin, extra=()):
    out = tmp_path / builtin
    p = subprocess.run([str(harness_bin), "-q", "run", "--builtin", builtin, "--out", str(out), "--no-plots", *extra],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return results.read(out / "results.csv")


BUILTINS = {
    "example1-nn": {"law": 0, "trajectory": 0},
    "example1-fl": {"law": 1, "trajectory": 0},
    "example2-nn": {"law": 0, "trajectory": 1},
    "example2-fl": {"law": 1, "trajectory": 1},
}


@pytest.mark.parametrize("builtin", sorted(BUILTINS))
def test_fmpy_closed_loop_agrees_with_the_rust_master(harness_bin, plant_fmu, controller_fmu, tmp_path, builtin):
    master = run_master(harness_bin, tmp_path, builtin)
    t, fmpy = closed_loop(plant_fmu, controller_fmu, 40.0,
                          plant_params={"slip_profile": 1, "disturbance_profile": 1},
                          ctrl_params=BUILTINS[builtin])
    # The master records every 10th communication point and the stop time.
    idx = np.rint(master["time"] / 1e-3).astype(int)
    assert np.allclose(t[idx], master["time"], rtol=0, atol=1e-12)
    columns = [c for c in master if c != "time"]
    assert set(columns) == set(fmpy), set(columns) ^ set(fmpy)
    worst = max(np.max(np.abs(fmpy[c][idx] - master[c])) for c in columns)
    print(f"{builtin}: {len(columns)} columns x {len(idx)} rows, max difference {worst:.3e}")
    assert worst <= 1e-9
