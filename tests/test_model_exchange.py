"""FMI 2.0 Model Exchange of both FMUs (docs/model.md §12), through FMPy:
the description, the plant alone against an independent solution with the
slip onset as a time event, and the closed loop in continuous time — both
FMUs integrated together by scipy — against the monolithic continuous-time
reference of wmr-model (`continuous-reference`, Dormand–Prince at 1e-12)."""

import os
import pathlib
import subprocess
from ctypes import POINTER, c_double, c_int, c_void_p

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model
from fmpy.validation import validate_fmu

import reference_model as ref
import results
from conftest import ROOT, readme_states
from me_loop import ME3Instance, MEInstance, continuous_loop

PLANT_STATES = ["x_M", "y_M", "theta", "dphi_R", "dphi_L"]


def short(x):
    """Two significant digits, as the README writes them (4.4e-9)."""
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def test_both_fmus_validate_and_offer_both_interfaces(plant_fmu, controller_fmu):
    for fmu in (plant_fmu, controller_fmu):
        assert validate_fmu(str(fmu)) == []
        md = read_model_description(str(fmu))
        assert md.modelExchange and md.coSimulation
        assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier
        assert md.modelExchange.canGetAndSetFMUstate and md.modelExchange.canSerializeFMUstate
    # The plant has time events only; the controller's zeta1 guard three
    # event indicators (docs/model.md §6, §12).
    assert read_model_description(str(plant_fmu)).numberOfEventIndicators == 0
    assert read_model_description(str(controller_fmu)).numberOfEventIndicators == 3


def test_plant_states_derivatives_and_dependencies(plant_fmu):
    md = read_model_description(str(plant_fmu))
    assert [d.variable.derivative.name for d in md.derivatives] == PLANT_STATES
    assert [d.variable.name for d in md.derivatives] == [f"der({s})" for s in PLANT_STATES]
    deps = {d.variable.name: {k.name for k in d.dependencies} for d in md.derivatives}
    assert deps["der(x_M)"] == {"theta", "dphi_R", "dphi_L", "ext_slip_R", "ext_slip_L", "ext_slip_lat"}
    assert deps["der(theta)"] == {"dphi_R", "dphi_L", "ext_slip_R", "ext_slip_L"}
    assert deps["der(dphi_R)"] == {"dphi_R", "dphi_L", "tau_R", "tau_L", "ext_slip_R", "ext_slip_L",
                                   "ext_slip_lat", "ext_tau_d_R", "ext_tau_d_L"}
    by_name = {v.name: v for v in md.modelVariables}
    assert float(by_name["dphi_R"].nominal) == 10.0
    out_deps = {u.variable.name: {k.name for k in u.dependencies} for u in md.outputs}
    assert out_deps["x_P"] == {"x_M", "theta"}
    # An output that is a state depends on that state (docs/model.md §14).
    assert out_deps["x_M"] == {"x_M"} and out_deps["dphi_L"] == {"dphi_L"}


def test_controller_states_are_the_weights_for_the_declared_network(controller_fmu):
    md = read_model_description(str(controller_fmu))
    states = [d.variable.derivative.name for d in md.derivatives]
    # Ŵ (11×2) row by row, then V̂ (5×10) row by row (docs/model.md §12).
    assert len(states) == 22 + 50
    assert states[:3] == ["W_hat[1,1]", "W_hat[1,2]", "W_hat[2,1]"]
    assert states[22:24] == ["V_hat[1,1]", "V_hat[1,2]"] and states[-1] == "V_hat[5,10]"
    n_hidden = next(v for v in md.modelVariables if v.name == "n_hidden")
    assert int(n_hidden.start) == 10


def plant_me(plant_fmu, stop, tau, slip, dist, onset=2.0):
    return simulate_fmu(
        str(plant_fmu), fmi_type="ModelExchange", stop_time=stop, output_interval=0.01,
        relative_tolerance=1e-11,
        start_values={"tau_R": tau[0], "tau_L": tau[1], "slip_profile": slip,
                      "disturbance_profile": dist, "slip_onset": onset},
        output=PLANT_STATES + ["x_P", "y_P", "slip_R", "slip_lat"],
    )


@pytest.mark.parametrize("onset", [2.0, 1.2345678901])
def test_plant_me_in_cvode_matches_the_independent_solution_and_hits_the_onset(plant_fmu, onset):
    tau = (6.0, 5.0)
    res = plant_me(plant_fmu, 6.0, tau, 1, 1, onset)
    # The event time appears twice (before and after the event); the states
    # are continuous there.
    times = np.unique(res["time"])
    x = ref.trajectory(times, tau, slip_profile=1, disturbance=True, onset=onset)[
        np.searchsorted(times, res["time"])]
    err = np.max(np.hypot(res["x_M"] - x[:, 0], res["y_M"] - x[:, 1]))
    print(f"plant ME (CVode, rtol 1e-11), onset {onset}: max position error {err:.2e} m")
    assert err < 1e-6, err
    assert np.max(np.abs(res["theta"] - x[:, 2])) < 1e-6
    assert np.max(np.abs(res["dphi_R"] - x[:, 3])) < 1e-5
    # The onset is an event: two rows at exactly that time, slip off before,
    # on after — no solver step across the jump.
    at = np.flatnonzero(res["time"] == onset)
    assert len(at) == 2, res["time"][(res["time"] > onset - 0.02) & (res["time"] < onset + 0.02)]
    assert res["slip_lat"][at[0]] == 0.0 and res["slip_lat"][at[1]] == 0.5
    assert res["slip_R"][at[1]] == pytest.approx(2 * np.sin(onset), abs=1e-12)
    assert np.ptp(res["x_M"]) > 1.0


def reference_bin():
    path = pathlib.Path(os.environ.get("WMR_CONTINUOUS_REFERENCE",
                                       ROOT / "target" / "release" / "continuous-reference"))
    if not path.is_file():
        pytest.fail(f"{path} does not exist: run `cargo build --release -p wmr-bench` first")
    return path


def monolithic(example, law, stop, tmp_path, n_hidden=10):
    out = tmp_path / f"reference-{example}-{law}-{n_hidden}.csv"
    subprocess.run([str(reference_bin()), "--example", str(example), "--law", str(law), "--stop", str(stop),
                    "--interval", "0.01", "--rtol", "1e-12", "--n-hidden", str(n_hidden), "--out", str(out)],
                   check=True)
    return np.genfromtxt(out, delimiter=",", names=True)


# Stated tolerance of the continuous closed loop against the monolithic
# reference; both are continuous-time solutions at tight tolerances (scipy
# DOP853 at 1e-10 here, Dormand–Prince 5(4) at 1e-12 there), so the
# difference is solver error only: measured 4.4e-9 m (Example 1), 1.3e-9 m
# (Example 2), 5.4e-9 m (FMI 3.0, n_hidden = 3), 9.4e-10 m through the
# master; the bound is about ten times the largest.
CONTINUOUS_TOLERANCE_M = 5e-8


@pytest.mark.parametrize("example", [1, 2])
def test_closed_loop_in_continuous_time_matches_the_monolithic_reference(plant_fmu, controller_fmu, example,
                                                                         tmp_path):
    ref_rows = monolithic(example, 0, 40.0, tmp_path)
    rows, nfev = continuous_loop(plant_fmu, controller_fmu, 40.0, np.unique(ref_rows["time"]),
                                 {"law": 0, "trajectory": example - 1}, rtol=1e-10, atol=1e-10)
    assert len(rows) == len(ref_rows)
    assert np.array_equal(rows[:, 0], ref_rows["time"])
    d = np.hypot(rows[:, 1] - ref_rows["x_P"], rows[:, 2] - ref_rows["y_P"])
    print(f"Example {example}: ME closed loop vs monolithic continuous reference: max |dP| = {d.max():.2e} m "
          f"({nfev} right-hand-side evaluations of both FMUs)")
    assert d.max() < CONTINUOUS_TOLERANCE_M
    readme_states(f"Example {example}: {short(d.max())} m")
    # The loop really tracks (not two solutions at rest).
    assert np.ptp(rows[:, 1]) > 5.0


@pytest.mark.parametrize("n_hidden", [20, 3])
def test_fmi3_closed_loop_with_structural_n_hidden_matches_the_monolithic_reference(plant_fmu3, controller_fmu3,
                                                                                    n_hidden, tmp_path):
    """FMI 3.0 keeps n_hidden settable in Model Exchange: set in
    Configuration Mode, the controller has (n+1)·2 + 5·n states (FMU3Model
    asks the FMU), and the loop integrates that network."""
    ref_rows = monolithic(1, 0, 40.0, tmp_path, n_hidden=n_hidden)
    rows, nfev = continuous_loop(plant_fmu3, controller_fmu3, 40.0, np.unique(ref_rows["time"]),
                                 {"law": 0, "trajectory": 0}, rtol=1e-10, atol=1e-10,
                                 fmi3=True, ctrl_structural={"n_hidden": n_hidden})
    assert np.array_equal(rows[:, 0], ref_rows["time"])
    d = np.hypot(rows[:, 1] - ref_rows["x_P"], rows[:, 2] - ref_rows["y_P"])
    print(f"FMI 3.0 ME, n_hidden = {n_hidden}: max |dP| = {d.max():.2e} m vs monolithic ({nfev} evaluations)")
    assert d.max() < CONTINUOUS_TOLERANCE_M
    readme_states(f"n_hidden = {n_hidden}: {short(d.max())} m")
    assert np.ptp(rows[:, 1]) > 5.0


def test_the_1ms_cosimulation_differs_from_the_continuous_loop_by_the_zero_order_hold(harness_bin, tmp_path):
    """What the ZOH on torques and measurements costs (stated in the README)."""
    ref_rows = monolithic(1, 0, 10.0, tmp_path)
    out = tmp_path / "cs"
    subprocess.run([str(harness_bin), "run", "--builtin", "example1-nn", "--stop", "10", "--out", str(out),
                    "--no-plots"], check=True, env={**os.environ, "WMR_FMU_DIR": os.environ.get(
                        "WMR_FMU_DIR", str(ROOT / "target" / "fmu"))})
    cs = results.read(out / "results.csv")
    ref_t = ref_rows["time"]
    keep = np.r_[True, np.diff(ref_t) > 0]  # one row per time (the one before the onset's event)
    xp = np.interp(cs["time"], ref_t[keep], ref_rows["x_P"][keep])
    yp = np.interp(cs["time"], ref_t[keep], ref_rows["y_P"][keep])
    d = np.hypot(cs["plant.x_P"] - xp, cs["plant.y_P"] - yp)
    print(f"1 ms co-simulation vs continuous loop, Example 1 NN, first 10 s: max |dP| = {d.max() * 1e3:.2f} mm "
          f"at t = {cs['time'][d.argmax()]:.2f} s")
    # Measured 3.06 mm: the hold's effect, within a factor of two.
    assert 1.5e-3 < d.max() < 6e-3
    readme_states(f"up to **{d.max() * 1e3:.1f} mm** in P")


def test_n_hidden_is_fixed_in_model_exchange_and_free_in_co_simulation(controller_fmu):
    md = read_model_description(str(controller_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = extract(str(controller_fmu))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="wmr_controller", instanceName="me")
    fmu.instantiate()
    fmu.setInteger([vr["n_hidden"]], [10])
    with pytest.raises(FMICallException):
        fmu.setInteger([vr["n_hidden"]], [20])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert fmu.getInteger([vr["n_hidden"]]) == [10]
    fmu.freeInstance()
    # Co-Simulation keeps the parameter.
    res = simulate_fmu(str(controller_fmu), stop_time=0.01, step_size=1e-3, start_values={"n_hidden": 20},
                       output=["tau_R"])
    assert np.all(np.isfinite(res["tau_R"]))


def test_me_fmu_state_round_trip_and_cs_functions_refused(plant_fmu):
    inst = MEInstance(plant_fmu, "me", {"slip_onset": 0.5})
    assert inst.event_iteration() == 0.5
    x0 = inst.get_states()
    inst.fmu.setTime(0.1)
    d0 = inst.derivatives()
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    inst.set_states(x0 + 0.01)
    assert not np.array_equal(inst.derivatives(), d0)
    inst.fmu.setFMUstate(inst.fmu.deSerializeFMUstate(blob))
    assert np.array_equal(inst.derivatives(), d0) and np.array_equal(inst.get_states(), x0)
    inst.fmu.freeFMUstate(state)
    # A NaN state and a wrong length are refused; the states keep their values.
    bad = x0.copy()
    bad[2] = np.nan
    with pytest.raises(FMICallException):
        inst.set_states(bad)
    with pytest.raises(FMICallException):
        inst.fmu.setContinuousStates(x0.ctypes.data_as(POINTER(c_double)), 4)
    assert np.array_equal(inst.get_states(), x0)
    # fmi2DoStep is a Co-Simulation function: fmi2Error on this instance.
    do_step = inst.fmu.dll.fmi2DoStep
    do_step.argtypes, do_step.restype = [c_void_p, c_double, c_double, c_int], c_int
    assert do_step(inst.fmu.component, 0.1, 0.01, 1) == 3
    inst.terminate()


def guard_inputs(stop=4.0):
    """Measurements and an external target that make ζ1 = x_D - x_M (θ = 0)
    fall linearly from 0.2 m through zero: it crosses zeta1_min = 0.05 at
    1.5 s, zero at 2 s and -0.05 at 2.5 s."""
    t = np.linspace(0.0, stop, 401)
    dtype = [("time", float), ("x_D_in", float), ("dx_D_in", float)]
    return np.array([(tt, 0.2 - 0.1 * tt, -0.1) for tt in t], dtype=dtype)


GUARD_START = {"trajectory": 2, "law": 1, "dphi_R": 2.0, "dphi_L": 1.0, "y_D_in": 0.3}


@pytest.mark.parametrize("interface", ["ModelExchange", "CoSimulation"])
def test_the_zeta1_guard_switches_at_located_events_in_model_exchange(controller_fmu, interface):
    # Regression: in Model Exchange h_clamped flipped and tau_R jumped
    # (51.25 to -57.87 between x_M = -0.001 and +0.001) inside
    # Continuous-Time Mode, with no event indicator declared. Now the guard
    # holds its sign between events located on zeta1, zeta1 -/+ zeta1_min;
    # CVode (FMPy) finds them, and the result matches Co-Simulation.
    kw = dict(fmi_type=interface, start_values=GUARD_START, input=guard_inputs(), stop_time=4.0,
              output=["tau_R", "h_clamped", "zeta1"], output_interval=0.001)
    if interface == "CoSimulation":
        kw["step_size"] = 0.001
    r = simulate_fmu(str(controller_fmu), **kw)
    t, tau, clamped = r["time"], r["tau_R"], r["h_clamped"].astype(bool)
    on = t[clamped]
    assert abs(on[0] - 1.5) < 2e-3 and abs(on[-1] - 2.5) < 2e-3, (on[0], on[-1])
    # tau_R jumps once, where zeta1 crosses zero.
    jumps = np.flatnonzero(np.abs(np.diff(tau)) > 10.0)
    assert len(jumps) == 1 and abs(t[jumps[0]] - 2.0) < 2e-3, t[jumps]
    before, after = tau[t < 1.99], tau[t > 2.01]
    assert np.all(np.isfinite(tau))
    assert np.sign(before[-1]) != np.sign(after[0])
    if interface == "ModelExchange":
        # FMPy's Co-Simulation row at t holds the torque of the inputs of
        # t - 1 ms (set before the step that ends at t): shifted by that
        # step, the two agree away from the switching times.
        h = 0.001
        cs = simulate_fmu(str(controller_fmu), **dict(kw, fmi_type="CoSimulation", step_size=h))
        away = np.all([np.abs(t - te) > 0.01 for te in (1.5, 2.0, 2.5)], axis=0) & (t < 3.9)
        assert np.abs(tau[away] - np.interp(t[away] + h, cs["time"], cs["tau_R"])).max() < 1e-9


@pytest.mark.parametrize("which", ["plant-fmi2", "plant-fmi3", "controller-fmi2"])
def test_directional_derivatives_equal_central_differences_in_fmpy(plant_fmu, plant_fmu3, controller_fmu, which):
    """FMPy's fmi2/fmi3GetDirectionalDerivative of every state derivative
    and output, one known (state or input) at a time, against
    fourth-order central differences of FMPy's own reads, at random points
    (docs/model.md §14). The controller's measurement stays a few metres
    from the line's start, away from h's singularity."""
    fmu, fmi3 = {"plant-fmi2": (plant_fmu, False), "plant-fmi3": (plant_fmu3, True),
                 "controller-fmi2": (controller_fmu, False)}[which]
    md = read_model_description(str(fmu))
    if fmi3:
        # FMPy 0.3.32 reads FMI 3.0's providesDirectionalDerivatives under
        # FMI 2.0's singular name and so always reports False: the file says.
        import xml.etree.ElementTree as ET
        import zipfile
        root = ET.fromstring(zipfile.ZipFile(fmu).read("modelDescription.xml"))
        assert all(root.find(e).get("providesDirectionalDerivatives") == "true"
                   for e in ("ModelExchange", "CoSimulation"))
    else:
        assert md.modelExchange.providesDirectionalDerivative and md.coSimulation.providesDirectionalDerivative
    inst = (ME3Instance if fmi3 else MEInstance)(fmu, "dd", {})
    inst.event_iteration()
    states = [d.variable.derivative.name for d in md.derivatives]
    inputs = [v.name for v in md.modelVariables if v.causality == "input" and v.type in ("Real", "Float64")]
    unknowns = inst.refs([d.variable.name for d in md.derivatives] + [u.variable.name for u in md.outputs
                                                                      if u.variable.type in ("Real", "Float64")])
    rng = np.random.default_rng(14)
    scale = 3.0 if which.startswith("plant") else 1.0
    worst = 0.0
    for _ in range(3):
        x0 = inst.get_states() + rng.uniform(-0.5, 0.5, len(states))
        inst.set_states(x0)
        inst.set(inst.refs(inputs), list(rng.uniform(-scale, scale, len(inputs))))
        for known in states + inputs:
            kvr = inst.refs([known])
            if fmi3:
                dd = np.array(inst.fmu.getDirectionalDerivative(unknowns, kvr, [1.0], len(unknowns)))
            else:
                dd = np.array(inst.fmu.getDirectionalDerivative(unknowns, kvr, [1.0]))

            def at(e):
                if known in states:
                    x = x0.copy()
                    x[states.index(known)] += e
                    inst.set_states(x)
                else:
                    v0 = inst.get(kvr)[0]
                    inst.set(kvr, [v0 + e])
                values = np.array(inst.get(unknowns))
                if known in states:
                    inst.set_states(x0)
                else:
                    inst.set(kvr, [v0])
                return values

            e = 1e-3
            fd = (8 * (at(e) - at(-e)) - (at(2 * e) - at(-2 * e))) / (12 * e)
            err = np.abs(dd - fd) / (1 + np.abs(dd))
            assert np.all(err <= 1e-7), (known, dd, fd)
            worst = max(worst, err.max())
    inst.terminate()
    print(f"{which}: worst relative difference {worst:.1e}")
