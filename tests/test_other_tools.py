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


def test_cross_check_csv_validates_in_fmpy(harness_bin, plant_fmu, tmp_path):
    """The master's --cross-check-csv output read by FMPy's own CSV reader and
    validated by its validate_result against FMPy's simulation of the same
    plant with the same inputs."""
    from fmpy import simulate_fmu
    from fmpy.util import read_csv, validate_result

    scenario = tmp_path / "plant.toml"
    scenario.write_text(
        'name = "plant"\nstop_time = 2.0\nstep = 0.001\nrecord_interval = 0.01\n'
        f'[[instance]]\nname = "plant"\nfmu = "{plant_fmu}"\n'
        "parameters = { tau_R = 1.0, tau_L = 0.5, slip_profile = 1 }\n")
    out = tmp_path / "out"
    p = subprocess.run([str(harness_bin), "-q", "run", str(scenario), "--out", str(out), "--no-plots",
                        "--cross-check-csv"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    ours = read_csv(out / "plant_out.csv")
    assert ours.dtype.names[0] == "time" and "x_M" in ours.dtype.names
    ref = simulate_fmu(str(plant_fmu), fmi_type="CoSimulation", stop_time=2.0, step_size=0.001,
                       output_interval=0.01, start_values={"tau_R": 1.0, "tau_L": 0.5, "slip_profile": 1})
    assert validate_result(ours, ref, stop_time=2.0) == 0
    # And it does fail on a result that differs.
    bad = ours.copy()
    bad["x_M"] = 2.0 * bad["x_M"] + 1.0
    assert validate_result(bad, ref, stop_time=2.0) > 0
