"""Input extrapolation (`input_extrapolation = "linear"`): the master reads
the first time derivatives of the connected outputs where the source FMU
gives them (maxOutputDerivativeOrder >= 1) and sets them on the inputs
they feed where the target interpolates (FMI 2.0 canInterpolateInputs);
both of our FMUs do both (docs/model.md §13). Against a loop of our own on
FMPy that makes the same calls, and against the continuous-time loop."""

import os
import pathlib
import subprocess

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

import results
from conftest import readme_states
from cosim import MEASURED, closed_loop
from test_model_exchange import monolithic

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "harness" / "scenarios" / "extrapolation" / "example1-nn-linear-5ms.toml"


def master(harness_bin, fmu_dir, tmp_path, path, name, *extra):
    out = tmp_path / name
    p = subprocess.run([str(harness_bin), "run", str(path), "--no-plots", "--out", str(out), *extra],
                       capture_output=True, text=True, env={**os.environ, "WMR_FMU_DIR": str(fmu_dir)})
    assert p.returncode == 0, p.stderr
    return results.read(out / "results.csv"), p.stdout + p.stderr


def test_our_fmus_declare_interpolated_inputs_and_output_derivatives(plant_fmu, controller_fmu, plant_fmu3,
                                                                       controller_fmu3):
    for fmu in (plant_fmu, controller_fmu):
        cs = read_model_description(str(fmu)).coSimulation
        assert cs.canInterpolateInputs and cs.maxOutputDerivativeOrder == 1, fmu
    for fmu in (plant_fmu3, controller_fmu3):
        assert read_model_description(str(fmu)).coSimulation.maxOutputDerivativeOrder == 1, fmu


@pytest.mark.parametrize("jacobi", [False, True])
def test_the_master_is_fmpys_extrapolating_loop_bit_for_bit(harness_bin, plant_fmu, controller_fmu, tmp_path,
                                                             jacobi):
    path = SCENARIO
    if jacobi:
        path = tmp_path / "jacobi.toml"
        path.write_text(SCENARIO.read_text().replace('input_extrapolation = "linear"',
                                                     'input_extrapolation = "linear"\nalgorithm = "jacobi"'))
    ours, log = master(harness_bin, plant_fmu.parent, tmp_path, path, "linear", "--stop", "2",
                       "--record-interval", "0.005")
    assert "input extrapolation: 10 inputs ramp" in log, log
    t, theirs = closed_loop(plant_fmu, controller_fmu, 2.0, step=0.005, jacobi=jacobi, extrapolate=True,
                            plant_params={"slip_profile": 1, "disturbance_profile": 1},
                            ctrl_params={"law": 0, "trajectory": 0})
    assert len(ours["time"]) == len(t) == 401
    for name in ["plant.x_P", "plant.y_P", "plant.dphi_R", "controller.tau_R", "controller.tau_L",
                 "controller.W_norm"]:
        assert np.array_equal(ours[name], theirs[name]), name
    # The ramps change the run: the same loop with inputs held differs.
    _, held = closed_loop(plant_fmu, controller_fmu, 2.0, step=0.005, jacobi=jacobi,
                          plant_params={"slip_profile": 1, "disturbance_profile": 1},
                          ctrl_params={"law": 0, "trajectory": 0})
    assert np.abs(ours["plant.x_P"] - held["plant.x_P"]).max() > 1e-4


def test_the_exported_ssp_keeps_the_extrapolation(harness_bin, plant_fmu, tmp_path):
    """SSP 1.0 has no such setting: this master's annotation carries it."""
    ssp = tmp_path / "linear.ssp"
    p = subprocess.run([str(harness_bin), "export-ssp", str(SCENARIO), "--out", str(ssp)], capture_output=True,
                       text=True, env={**os.environ, "WMR_FMU_DIR": str(plant_fmu.parent)})
    assert p.returncode == 0, p.stderr
    a, log = master(harness_bin, plant_fmu.parent, tmp_path, ssp, "ssp", "--stop", "0.2")
    assert "input extrapolation: 10 inputs ramp" in log, log
    b, _ = master(harness_bin, plant_fmu.parent, tmp_path, SCENARIO, "toml", "--stop", "0.2")
    assert np.array_equal(a["plant.x_P"], b["plant.x_P"])


def step_once(path, fmi3, inputs):
    """One instance of `path` (CS), initialized, given `inputs`, stepped
    10 ms: the derivatives of its Real outputs."""
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.name for v in md.modelVariables if v.causality == "output" and v.type in ("Real", "Float64")]
    kind = FMU3Slave if fmi3 else FMU2Slave
    fmu = kind(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
               instanceName="x")
    fmu.instantiate()
    if fmi3:
        fmu.enterInitializationMode(startTime=0.0)
    else:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    refs, values = [vr[k] for k in inputs], list(inputs.values())
    (fmu.setFloat64 if fmi3 else fmu.setReal)(refs, values)
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    (fmu.setFloat64 if fmi3 else fmu.setReal)(refs, values)
    get = fmu.getOutputDerivatives if fmi3 else fmu.getRealOutputDerivatives
    rates = get([vr[o] for o in outs], [1] * len(outs))
    fmu.terminate()
    fmu.freeInstance()
    return dict(zip(outs, rates))


def test_fmi3_output_derivatives_are_fmi2s(plant_fmu, controller_fmu, plant_fmu3, controller_fmu3):
    """fmi3GetOutputDerivatives gives the same numbers as FMI 2.0's call."""
    plant_in = {"tau_R": 7.0, "tau_L": -3.0}
    ctrl_in = dict(zip(MEASURED, [0.1, -0.2, 0.3, 0.5, 0.2, 0.1, 3.0, 2.5]))
    for two, three, inputs in [(plant_fmu, plant_fmu3, plant_in), (controller_fmu, controller_fmu3, ctrl_in)]:
        a, b = step_once(two, False, inputs), step_once(three, True, inputs)
        assert a == b
        assert any(v != 0.0 for v in a.values())
    # The plant's x_M changes at its velocity dx_M.
    assert step_once(plant_fmu, False, plant_in)["x_M"] != 0.0


def test_an_fmi3_controller_ramps_the_fmi2_plants_torques_only(harness_bin, plant_fmu, controller_fmu3,
                                                               tmp_path):
    """FMI 3.0 has no input derivatives: the FMI 3.0 controller's torques
    ramp into the FMI 2.0 plant, its measurements are held."""
    text = SCENARIO.read_text().replace('fmu = "wmr_controller.fmu"', f'fmu = "{controller_fmu3}"')
    path = tmp_path / "mixed.toml"
    path.write_text(text)
    _, log = master(harness_bin, plant_fmu.parent, tmp_path, path, "mixed", "--stop", "0.1")
    assert ("input extrapolation: 2 inputs ramp with their sources' output derivatives "
            "(controller.tau_R -> plant.tau_R, controller.tau_L -> plant.tau_L)") in " ".join(log.split()), log


def test_extrapolation_that_cannot_ramp_anything_says_so(harness_bin, plant_fmu, plant_fmu3, controller_fmu3,
                                                         tmp_path):
    text = (SCENARIO.read_text().replace('fmu = "wmr_controller.fmu"', f'fmu = "{controller_fmu3}"')
            .replace('fmu = "wmr_plant.fmu"', f'fmu = "{plant_fmu3}"'))
    path = tmp_path / "fmi3.toml"
    path.write_text(text)
    _, log = master(harness_bin, plant_fmu.parent, tmp_path, path, "fmi3", "--stop", "0.1")
    assert 'input_extrapolation = "linear" changes nothing' in log, log
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.read_text().replace('"linear"', '"cubic"'))
    p = subprocess.run([str(harness_bin), "run", str(bad), "--no-plots", "--out", str(tmp_path / "bad")],
                       capture_output=True, text=True, env={**os.environ, "WMR_FMU_DIR": str(plant_fmu.parent)})
    assert p.returncode != 0 and 'input_extrapolation "cubic" is not "hold" or "linear"' in p.stderr, p.stderr


def error_against(ref, cs):
    """max |P − P_ref| over the run, and over t < 2 s (before the slip's
    onset, where no jump happens)."""
    ref_t = ref["time"]
    keep = np.r_[True, np.diff(ref_t) > 0]
    xp = np.interp(cs["time"], ref_t[keep], ref["x_P"][keep])
    yp = np.interp(cs["time"], ref_t[keep], ref["y_P"][keep])
    d = np.hypot(cs["plant.x_P"] - xp, cs["plant.y_P"] - yp)
    return d.max(), d[cs["time"] < 2.0].max()


def test_extrapolation_against_the_continuous_loop(harness_bin, plant_fmu, tmp_path):
    """Example 1, 10 s, against the continuous-time loop (PERFORMANCE.md's
    table). Before the slip's onset the ramps make the coupling error
    second order in the step; the onset itself (a jump in slip velocity
    just after t = 2 s that the controller sees one step late, whatever
    the inputs do in between, docs/model.md §4) adds a first-order error."""
    ref = monolithic(1, 0, 10.0, tmp_path)
    rows = {}
    for h in (0.0005, 0.001, 0.005, 0.01):
        for how in ("hold", "linear"):
            cs, _ = master(harness_bin, plant_fmu.parent, tmp_path, SCENARIO, f"{how}-{h}", "--stop", "10",
                           "--step", str(h), "--record-interval", "0.01", "--input-extrapolation", how)
            rows[h, how] = error_against(ref, cs)
    print("step | hold: max |dP| (t < 2 s) | linear: max |dP| (t < 2 s)   [mm]")
    for h in (0.0005, 0.001, 0.005, 0.01):
        (a, a2), (b, b2) = rows[h, "hold"], rows[h, "linear"]
        print(f"{h * 1e3:g} ms | {a * 1e3:.3f} ({a2 * 1e3:.3f}) | {b * 1e3:.3f} ({b2 * 1e3:.3f})")
        assert b < 0.7 * a, (h, a, b)
    # Before the onset: first order held, second order ramped (halving the
    # step divides the error by 2 and by 4).
    hold_ratio = rows[0.001, "hold"][1] / rows[0.0005, "hold"][1]
    ramp_ratio = rows[0.001, "linear"][1] / rows[0.0005, "linear"][1]
    print(f"before the onset, 1 ms / 0.5 ms: hold {hold_ratio:.2f}, linear {ramp_ratio:.2f}")
    assert 1.7 < hold_ratio < 2.3 and 3.4 < ramp_ratio < 4.8, (hold_ratio, ramp_ratio)
    mm = lambda h, how, k=0: f"{rows[h, how][k] * 1e3:.2f}"
    for h in (0.0005, 0.001, 0.005, 0.01):
        readme_states(f"| {h * 1e3:g} ms | {mm(h, 'hold')} | {mm(h, 'linear')} | {mm(h, 'hold', 1)} | "
                      f"{mm(h, 'linear', 1)} |")
    readme_states(f"divides it by {hold_ratio:.1f} held, by {ramp_ratio:.1f} ramped")
    readme_states(f"({rows[0.01, 'linear'][0] * 1e3:.1f} mm against {mm(0.001, 'hold')} mm)")
    readme_states(f"before the onset only ({rows[0.005, 'linear'][1] * 1e3:.1f} against {mm(0.001, 'hold', 1)} mm)")
