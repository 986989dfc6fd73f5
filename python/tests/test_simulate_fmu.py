"""wmr_fmu.simulate_fmu against fmpy.simulate_fmu with the same arguments
(FMPy is installed beside the wheel in the test venv): Co-Simulation bit
for bit, Model Exchange within the tolerance, on the paper's plant and on
third-party C test FMUs."""

import os
import pathlib

import numpy as np
import pytest
from fmpy import simulate_fmu as fmpy_simulate_fmu

import wmr_fmu

TEST_FMUS = pathlib.Path(os.environ["WMR_TEST_FMUS"])

# A ramp, a jump at 1 s, then held (FMPy's `input` layout).
SIGNALS = np.array([(0.0, 0.0, 0.0), (1.0, 6.0, 4.0), (1.0, 2.0, 2.0), (2.0, 5.0, 5.0)],
                   dtype=[("time", float), ("tau_R", float), ("tau_L", float)])
# Held values with a jump at 1 s: constant between events, where FMPy's
# CVode is exact too (it applies inputs at output points and events only).
STEPS = np.array([(0.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 3.0, 2.0), (3.0, 3.0, 2.0)],
                 dtype=[("time", float), ("tau_R", float), ("tau_L", float)])


def bits(a):
    return np.asarray(a, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("fmi", ["2.0", "3.0"])
def test_co_simulation_equals_fmpy_bit_for_bit(fmi):
    fmu = str(wmr_fmu.fmus.plant(fmi=fmi))
    kw = dict(stop_time=3.0, start_values={"tau_R": 2.0, "tau_L": 1.5, "slip_profile": 1})
    ours, theirs = wmr_fmu.simulate_fmu(fmu, **kw), fmpy_simulate_fmu(fmu, **kw)
    assert ours.dtype.names == theirs.dtype.names
    assert len(ours) == len(theirs) > 100
    for name in ours.dtype.names:
        assert np.array_equal(bits(ours[name]), bits(theirs[name].astype(np.float64))), name


def test_co_simulation_with_an_input_array_and_outputs_chosen_equals_fmpy():
    fmu = str(wmr_fmu.fmus.plant())
    kw = dict(stop_time=3.0, output_interval=0.001, input=SIGNALS, output=["x_P", "y_P", "dphi_R"])
    ours, theirs = wmr_fmu.simulate_fmu(fmu, **kw), fmpy_simulate_fmu(fmu, **kw)
    # In the model description's order, as FMPy records them.
    assert ours.dtype.names == theirs.dtype.names
    assert set(ours.dtype.names) == {"time", "x_P", "y_P", "dphi_R"}
    assert len(ours) == len(theirs) == 3001
    # The interpolated inputs agree to round-off (FMPy interpolates in
    # Python, the master in Rust), the runs to 1e-10 relative.
    for name in ours.dtype.names:
        np.testing.assert_allclose(ours[name], theirs[name], rtol=1e-10, atol=1e-12, err_msg=name)
    assert np.ptp(ours["dphi_R"]) > 1.0


def test_model_exchange_with_an_input_array_agrees_with_cvode():
    fmu = str(wmr_fmu.fmus.plant())
    kw = dict(fmi_type="ModelExchange", stop_time=3.0, output_interval=0.01, relative_tolerance=1e-10,
              input=STEPS)
    ours, theirs = wmr_fmu.simulate_fmu(fmu, **kw), fmpy_simulate_fmu(fmu, **kw)
    # FMPy doubles the rows at events (record_events); the master does not.
    theirs = theirs[np.append(np.diff(theirs["time"]) > 0, True)]
    assert len(ours) == len(theirs) == 301
    for name in ["x_P", "y_P", "theta", "dphi_R", "dphi_L"]:
        np.testing.assert_allclose(ours[name], theirs[name], rtol=0, atol=1e-7, err_msg=name)


def test_a_third_party_model_exchange_fmu_agrees_with_cvode():
    fmu = str(TEST_FMUS / "vanderpol.fmu")
    kw = dict(stop_time=5.0, relative_tolerance=1e-8, start_values={"mu": 2.0})
    ours, theirs = wmr_fmu.simulate_fmu(fmu, **kw), fmpy_simulate_fmu(fmu, **kw)
    assert ours.dtype.names == theirs.dtype.names
    assert np.array_equal(ours["time"], theirs["time"])
    for name in ours.dtype.names[1:]:
        np.testing.assert_allclose(ours[name], theirs[name], rtol=0, atol=1e-5, err_msg=name)


def test_options_of_fmpys_own_machinery_are_refused_by_name():
    # Accepted only where they ask for what the master does.
    with pytest.raises(wmr_fmu.ScenarioError, match="solver='Euler'"):
        wmr_fmu.simulate_fmu(str(wmr_fmu.fmus.plant()), solver="Euler")
    with pytest.raises(wmr_fmu.ScenarioError, match="record_events=True"):
        wmr_fmu.simulate_fmu(str(wmr_fmu.fmus.plant()), record_events=True)
    with pytest.raises(wmr_fmu.ScenarioError, match="validate=False"):
        wmr_fmu.simulate_fmu(str(wmr_fmu.fmus.plant()), validate=False)
    with pytest.raises(wmr_fmu.ScenarioError, match="relative_tolerance"):
        wmr_fmu.simulate_fmu(str(wmr_fmu.fmus.plant()), relative_tolerance=1e-6)
    ok = wmr_fmu.simulate_fmu(str(wmr_fmu.fmus.plant()), stop_time=0.1, solver="CVode", record_events=False,
                              validate=True)
    assert len(ok) > 1
    with pytest.raises(wmr_fmu.ScenarioError, match="fmi_call_logger"):
        wmr_fmu.simulate_fmu(str(wmr_fmu.fmus.plant()), fmi_call_logger=print)
    with pytest.raises(wmr_fmu.ScenarioError, match="tau_Q"):
        wmr_fmu.simulate_fmu(str(wmr_fmu.fmus.plant()), start_values={"tau_Q": 1.0})
    with pytest.raises(wmr_fmu.FmuError):
        wmr_fmu.simulate_fmu(str(TEST_FMUS / "nothing.fmu"))


def test_debug_logging_prints_the_fmus_messages_as_fmpys_does(capfd):
    quiet = wmr_fmu.simulate_fmu(str(wmr_fmu.fmus.plant()), stop_time=0.1)
    assert "initial state" not in capfd.readouterr().err
    loud = wmr_fmu.simulate_fmu(str(wmr_fmu.fmus.plant()), stop_time=0.1, debug_logging=True)
    assert "initial state" in capfd.readouterr().err
    assert loud.tobytes() == quiet.tobytes()
