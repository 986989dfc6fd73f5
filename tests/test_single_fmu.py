"""`harness run model.fmu`: one FMU run alone, without a scenario, as
`fmpy simulate` runs it — compared with FMPy on our FMUs (Co-Simulation bit
for bit, Model Exchange within the tolerance) and on the C test FMUs."""

import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.util import read_csv

import cosim
import me_fmus

PLANT_INPUTS = {"tau_R": 6.0, "tau_L": 5.0, "slip_profile": 1}


def run_alone(harness_bin, fmu, out, *args, check=True):
    """`harness run FMU`; (its plain-named cross-check CSV, stderr)."""
    p = subprocess.run([str(harness_bin), "run", str(fmu), "--out", str(out), "--no-plots",
                        "--cross-check-csv", *args], capture_output=True, text=True)
    if not check:
        return p.returncode, p.stderr
    assert p.returncode == 0, p.stderr
    return read_csv(out / f"{fmu.stem}_out.csv"), p.stderr


def sets(values):
    return [a for k, v in values.items() for a in ("--set", f"{k}={v}")]


def fmpy_loop(fmu, stop, h, parameters):
    """The plant alone on FMPy's FMU2Slave/FMU3Slave at t_k = k h with the
    constant step h, as the master steps it: the outputs at every point."""
    slave = cosim.Slave(fmu, "p", parameters)
    n = round(stop / h)
    rows = [slave.outputs()]
    for k in range(n):
        slave.fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        rows.append(slave.outputs())
    names = [v.name for v in slave.real_out + slave.bool_out]
    slave.close()
    return names, np.array(rows)


@pytest.mark.parametrize("fmi3", [False, True])
def test_one_co_simulation_fmu_equals_fmpy(harness_bin, plant_fmu, plant_fmu3, tmp_path, fmi3):
    fmu = plant_fmu3 if fmi3 else plant_fmu
    ours, err = run_alone(harness_bin, fmu, tmp_path / "out", "--stop", "2", "--step", "0.001",
                          *sets(PLANT_INPUTS))
    # Bit for bit with FMPy's slave stepped as the master steps.
    names, rows = fmpy_loop(fmu, 2.0, 0.001, PLANT_INPUTS)
    assert len(ours) == len(rows) == 2001
    for k, name in enumerate(names):
        np.testing.assert_array_equal(ours[name], rows[:, k], err_msg=name)
    # simulate_fmu steps by differences of its grid times, (k+1) h - k h,
    # which differ from h in the last bits: equal to round-off, not to the bit.
    theirs = simulate_fmu(str(fmu), stop_time=2.0, output_interval=0.001, start_values=PLANT_INPUTS)
    assert len(theirs) == 2001
    np.testing.assert_allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    outputs = [n for n in theirs.dtype.names if n != "time"]
    assert set(outputs) <= set(ours.dtype.names), (outputs, ours.dtype.names)
    for name in outputs:
        np.testing.assert_allclose(ours[name], theirs[name], rtol=1e-11, atol=1e-15, err_msg=name)
    # The run moved: a comparison of two runs at rest would prove nothing.
    assert abs(ours["x_P"][-1] - ours["x_P"][0]) > 0.1


def test_one_fmu_as_model_exchange_matches_fmpys_cvode(harness_bin, plant_fmu, tmp_path):
    ours, err = run_alone(harness_bin, plant_fmu, tmp_path / "out", "--interface", "me", "--stop", "2",
                          "--step", "0.01", "--rtol", "1e-10", *sets(PLANT_INPUTS))
    assert "Model Exchange" in err, err
    theirs = simulate_fmu(str(plant_fmu), fmi_type="ModelExchange", stop_time=2.0, output_interval=0.01,
                          relative_tolerance=1e-10, start_values=PLANT_INPUTS)
    # FMPy records an event's time twice (before and after it); the master
    # once, after it.
    theirs = theirs[np.append(np.diff(theirs["time"]) > 0, True)]
    assert len(ours) == len(theirs) == 201
    np.testing.assert_allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    for name in ["x_P", "y_P", "theta", "dphi_R", "dphi_L"]:
        np.testing.assert_allclose(ours[name], theirs[name], rtol=0, atol=1e-6, err_msg=name)
    assert abs(ours["x_P"][-1] - ours["x_P"][0]) > 0.1


@pytest.mark.parametrize("fmi3", [False, True])
def test_a_model_exchange_fmu_alone_gets_fmpys_defaults(harness_bin, tmp_path, fmi3):
    # Van der Pol (ME only, DefaultExperiment stop 20 s and tolerance, no
    # step): no option given, the rows are FMPy's (every 0.02 s).
    me_fmus.build("vanderpol", tmp_path, fmi3=fmi3)
    fmu = tmp_path / f"vanderpol{'3' if fmi3 else ''}.fmu"
    ours, err = run_alone(harness_bin, fmu, tmp_path / "out")
    assert "FMPy's output interval" in err, err
    theirs = simulate_fmu(str(fmu))
    assert len(ours) == len(theirs) == 1001
    np.testing.assert_allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    names = [n for n in theirs.dtype.names if n != "time"]
    assert names
    for name in names:
        # Both integrate to the DefaultExperiment's tolerance, 1e-6.
        np.testing.assert_allclose(ours[name], theirs[name], rtol=0, atol=2e-3, err_msg=name)


def test_single_fmu_options_are_checked(harness_bin, plant_fmu, tmp_path):
    code, err = run_alone(harness_bin, plant_fmu, tmp_path / "a", "--set", "no_such=1", check=False)
    assert code == 1 and 'no variable "no_such"' in err, err
    code, err = run_alone(harness_bin, plant_fmu, tmp_path / "b", "--interface", "fmu", check=False)
    assert code == 1 and 'use "cs" or "me"' in err, err
    code, err = run_alone(harness_bin, tmp_path / "missing.fmu", tmp_path / "c", check=False)
    assert code == 1 and "missing.fmu" in err, err
    scenario = tmp_path / "s.toml"
    scenario.write_text(f'stop_time = 1.0\nstep = 0.1\n[[instance]]\nname = "p"\nfmu = "{plant_fmu}"\n')
    code, err = run_alone(harness_bin, scenario, tmp_path / "d", "--interface", "me", check=False)
    assert code == 1 and "--interface chooses a single FMU's interface" in err, err
