"""The master imports FMI 3.0 FMUs, Co-Simulation and Model Exchange
(cosim-engine's `import3`, the description seen through its scalar view):
the project's FMI 3.0 FMUs run bit-identical to the FMI 2.0 ones in
Co-Simulation and as one Model Exchange group agree with the monolithic
continuous-time reference; a third-party FMI 3.0 plant made with pythonfmu3
runs in the paper's loop through the master and FMPy alike; clocks,
Scheduled Execution and variables the master cannot exchange are refused
with errors that name them."""

import subprocess
import sys
import zipfile
import os

import numpy as np
import pytest

from conftest import ROOT
from test_me_import import SCENARIOS, run_master
from test_model_exchange import CONTINUOUS_TOLERANCE_M, monolithic
from test_swap_plant import master_and_fmpy_agree

HERE = ROOT / "tests"


def fmi3_copy(text):
    return text.replace('fmu = "wmr_plant.fmu"', 'fmu = "fmi3/wmr_plant.fmu"').replace(
        'fmu = "wmr_controller.fmu"', 'fmu = "fmi3/wmr_controller.fmu"')


@pytest.mark.parametrize("builtin", ["example1-nn", "example1-fl", "example2-nn", "example2-fl"])
def test_fmi3_cosimulation_is_bit_identical_to_fmi2(builtin, plant_fmu, plant_fmu3, harness_bin, tmp_path):
    text = (ROOT / "harness" / "scenarios" / f"{builtin}.toml").read_text()
    three = fmi3_copy(text)
    assert three.count("fmi3/") == 2
    fmu_dir = plant_fmu.parent
    assert (fmu_dir / "fmi3" / "wmr_plant.fmu").samefile(plant_fmu3)
    _, _, r2, _ = run_master(harness_bin, tmp_path, "two", text, "--stop", "6", fmu_dir=fmu_dir)
    _, err, r3, _ = run_master(harness_bin, tmp_path, "three", three, "--stop", "6", fmu_dir=fmu_dir)
    a = (tmp_path / "out-two" / "results.csv").read_bytes()
    b = (tmp_path / "out-three" / "results.csv").read_bytes()
    assert len(r2) == 601 and a == b


@pytest.mark.parametrize("example", [1, 2])
def test_fmi3_model_exchange_group_matches_the_monolithic_reference(example, plant_fmu, harness_bin, tmp_path):
    ref_rows = monolithic(example, 0, 40.0, tmp_path)
    toml = fmi3_copy((SCENARIOS / "example1-me.toml").read_text())
    _, err, res, events = run_master(harness_bin, tmp_path, f"me3-{example}", toml,
                                     "--set", f"controller.trajectory={example - 1}", fmu_dir=plant_fmu.parent)
    t, idx = np.unique(ref_rows["time"], return_index=True)
    assert np.allclose(res["time_s"], t)
    d = np.hypot(res["plantx_P_m"] - ref_rows["x_P"][idx], res["planty_P_m"] - ref_rows["y_P"][idx])
    print(f"FMI 3.0, Example {example}: master ME group vs monolithic reference: max |dP| = {d.max():.1e} m")
    assert d.max() < CONTINUOUS_TOLERANCE_M
    assert np.ptp(res["plantx_P_m"]) > 5.0


@pytest.fixture(scope="module")
def unicycle3_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("unicycle3")
    p = subprocess.run([os.path.join(os.path.dirname(sys.executable), "pythonfmu3"), "build",
                        "-f", str(HERE / "thirdparty" / "Unicycle3.py"),
                        str(HERE / "thirdparty" / "unicycle_model.py"), "-d", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    assert (out / "Unicycle3.fmu").is_file()
    scenario = (HERE / "thirdparty" / "swap-unicycle.toml").read_text().replace(
        'fmu = "Unicycle.fmu"', 'fmu = "Unicycle3.fmu"')
    (out / "swap-unicycle3.toml").write_text(scenario)
    return out


@pytest.mark.parametrize("fmi3_controller", [False, True])
def test_pythonfmu3_plant_in_the_loop_through_the_master_and_fmpy(unicycle3_dir, controller_fmu, controller_fmu3,
                                                                    harness_bin, fmi3_controller):
    ctrl = controller_fmu3 if fmi3_controller else controller_fmu
    scenario = unicycle3_dir / "swap-unicycle3.toml"
    if fmi3_controller:
        text = scenario.read_text().replace('fmu = "wmr_controller.fmu"', 'fmu = "fmi3/wmr_controller.fmu"')
        scenario = unicycle3_dir / "swap-unicycle3-fmi3.toml"
        scenario.write_text(text)
    master_and_fmpy_agree(scenario, unicycle3_dir / f"master-{fmi3_controller}", unicycle3_dir / "Unicycle3.fmu",
                          ctrl, harness_bin)


def fake_fmu3(path, body, interfaces='<CoSimulation modelIdentifier="x"/>'):
    md = f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="x" instantiationToken="{{x}}">
  {interfaces}
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    {body}
  </ModelVariables>
  <ModelStructure/>
</fmiModelDescription>
"""
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", md)
    return path


def test_clocks_and_scheduled_execution_are_refused_by_name(harness_bin, tmp_path):
    clocked = fake_fmu3(tmp_path / "clocked.fmu", '<Clock name="tick" valueReference="1" causality="input" '
                                                  'variability="discrete" intervalVariability="constant" '
                                                  'intervalDecimal="0.1"/>')
    code, err, _, _ = run_master(harness_bin, tmp_path, "clocked",
                                 f'step = 0.1\nstop_time = 1.0\n[[instance]]\nname = "c"\nfmu = "{clocked}"\n',
                                 check=False)
    assert code == 1 and 'FMI 3.0 clocks (variable "tick")' in err, err
    se = fake_fmu3(tmp_path / "se.fmu", "", interfaces='<ScheduledExecution modelIdentifier="x"/>')
    code, err, _, _ = run_master(harness_bin, tmp_path, "se",
                                 f'step = 0.1\nstop_time = 1.0\n[[instance]]\nname = "s"\nfmu = "{se}"\n',
                                 check=False)
    assert code == 1 and "only FMI 3.0 Scheduled Execution" in err, err


def test_an_fmi3_array_is_set_whole_or_by_element_and_refused_with_the_reason(plant_fmu, harness_bin, tmp_path):
    toml = fmi3_copy((ROOT / "harness" / "scenarios" / "example1-nn.toml").read_text())
    code, err, _, _ = run_master(harness_bin, tmp_path, "array", toml, "--stop", "0.01",
                                 "--set", "controller.W_hat=5", check=False, fmu_dir=plant_fmu.parent)
    assert code == 1
    assert ("parameter controller.W_hat: it is an array of shape [11, 2]; give its 22 values as a list"
            in err), err
    # The weights are local states: a list or an element is refused as such.
    code, err, _, _ = run_master(harness_bin, tmp_path, "array", toml, "--stop", "0.01",
                                 "--set", "controller.W_hat[2,1]=5", check=False, fmu_dir=plant_fmu.parent)
    assert code == 1
    assert 'parameter controller.W_hat[2,1]: it has causality="local"' in err, err
    # A UInt64 structural parameter is set (in Configuration Mode).
    code, err, _, _ = run_master(harness_bin, tmp_path, "uint64", toml, "--stop", "0.01",
                                 "--set", "controller.n_hidden=5", fmu_dir=plant_fmu.parent)
    assert code == 0, err
