"""`harness run model.fmu`: one FMU run alone, without a scenario, as
`fmpy simulate` runs it — compared with FMPy on our FMUs (Co-Simulation bit
for bit, Model Exchange within the tolerance) and on the C test FMUs."""

import re
import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.util import read_csv

import cosim
import me_fmus
from conftest import readme_states

PLANT_INPUTS = {"tau_R": 6.0, "tau_L": 5.0, "slip_profile": 1}


def run_alone(harness_bin, fmu, out, *args, check=True, name=None):
    """`harness run FMU`; (its plain-named cross-check CSV, stderr)."""
    p = subprocess.run([str(harness_bin), "run", str(fmu), "--out", str(out), "--no-plots",
                        "--cross-check-csv", *args], capture_output=True, text=True)
    if not check:
        return p.returncode, p.stderr
    assert p.returncode == 0, p.stderr
    return read_csv(out / f"{name or fmu.stem}_out.csv"), p.stderr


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


# Input signals: a ramp, a jump at 1 s (two rows at one time) and a table
# that ends before the run (its last values hold, and the run says so).
SIGNALS = np.array([(0.0, 0.0, 0.0), (1.0, 6.0, 4.0), (1.0, 2.0, 2.0), (2.0, 5.0, 5.0)],
                   dtype=[("time", float), ("tau_R", float), ("tau_L", float)])


def write_signals(path, header="time [s],tau_R [N.m],tau_L [N.m]"):
    path.write_text(header + "\n" + "".join(f"{float(t)!r},{float(a)!r},{float(b)!r}\n" for t, a, b in SIGNALS))
    return path


@pytest.mark.parametrize("fmi3", [False, True])
def test_input_signals_match_fmpys_input_in_co_simulation(harness_bin, plant_fmu, plant_fmu3, tmp_path, fmi3):
    fmu = plant_fmu3 if fmi3 else plant_fmu
    csv = write_signals(tmp_path / "signals.csv")
    ours, err = run_alone(harness_bin, fmu, tmp_path / "out", "--stop", "3", "--step", "0.001", "--input", str(csv))
    assert "cover 0 s to 2 s of the run's 0 s to 3 s" in err, err
    theirs = simulate_fmu(str(fmu), stop_time=3.0, output_interval=0.001, input=SIGNALS)
    assert len(ours) == len(theirs) == 3001
    for name in ["x_P", "y_P", "theta", "dphi_R", "dphi_L"]:
        np.testing.assert_allclose(ours[name], theirs[name], rtol=1e-10, atol=1e-12, err_msg=name)
    # The signals drove the run: with no input the robot stays at rest.
    assert np.ptp(ours["dphi_R"]) > 1.0


# Held values with a jump at 1 s: constant between events, where FMPy's
# CVode run is exact too.
STEPS = np.array([(0.0, 1.0, 1.0), (1.0, 1.0, 1.0), (1.0, 3.0, 2.0), (3.0, 3.0, 2.0)],
                 dtype=[("time", float), ("tau_R", float), ("tau_L", float)])


def test_input_signals_match_fmpys_input_in_model_exchange(harness_bin, plant_fmu, tmp_path):
    csv = tmp_path / "steps.csv"
    csv.write_text("time,tau_R,tau_L\n" + "".join(f"{float(t)!r},{float(a)!r},{float(b)!r}\n" for t, a, b in STEPS))
    me = ("--interface", "me", "--stop", "3", "--step", "0.01", "--rtol", "1e-10")
    ours, err = run_alone(harness_bin, plant_fmu, tmp_path / "out", *me, "--input", str(csv))
    # The jump at 1 s is a time event of the integration, beside the plant's own.
    _, without = run_alone(harness_bin, plant_fmu, tmp_path / "none", *me)
    events = [int(re.search(r"events: (\d+) time", e).group(1)) for e in (err, without)]
    assert events[0] == events[1] + 1, (err, without)
    theirs = simulate_fmu(str(plant_fmu), fmi_type="ModelExchange", stop_time=3.0, output_interval=0.01,
                          relative_tolerance=1e-10, input=STEPS)
    theirs = theirs[np.append(np.diff(theirs["time"]) > 0, True)]
    assert len(ours) == len(theirs) == 301
    for name in ["x_P", "y_P", "theta", "dphi_R", "dphi_L"]:
        np.testing.assert_allclose(ours[name], theirs[name], rtol=0, atol=1e-7, err_msg=name)
    assert np.ptp(ours["dphi_R"]) > 1.0


def test_interpolated_inputs_in_model_exchange_are_the_limit_of_co_simulation(harness_bin, plant_fmu, tmp_path):
    # FMPy's CVode sets inputs only at output points and root evaluations
    # (fmpy/sundials: f() does not apply them), so on a ramp it holds each
    # value over CVode's whole internal step: no reference there. The master
    # sets them at every right-hand side; Co-Simulation holds them over each
    # step, so its error against the Model Exchange run must shrink with
    # the step, about linearly, towards it.
    csv = write_signals(tmp_path / "signals.csv")
    me, _ = run_alone(harness_bin, plant_fmu, tmp_path / "me", "--interface", "me", "--stop", "3",
                      "--step", "0.01", "--rtol", "1e-10", "--input", str(csv))
    errors = []
    for h, every in [(0.001, 10), (0.0001, 100)]:
        cs, _ = run_alone(harness_bin, plant_fmu, tmp_path / f"cs{every}", "--stop", "3", "--step", str(h),
                          "--input", str(csv))
        errors.append(np.max(np.abs(cs["x_P"][::every] - me["x_P"])))
    print("Co-Simulation against Model Exchange, h = 1 ms, 0.1 ms:", errors)
    assert errors[1] < errors[0] / 5, errors
    assert errors[1] < 1e-3, errors
    readme_states(f"({errors[0] * 1e3:.1f} mm at 1 ms, {errors[1] * 1e3:.2f} mm at 0.1 ms)")


def test_a_jump_between_communication_points_is_said_for_co_simulation(harness_bin, plant_fmu, tmp_path):
    # Co-Simulation gets inputs at communication points only: a jump off the
    # grid reaches the FMU up to a step late, and the run says so; on the
    # grid it says nothing.
    for at, said in [(1.0, False), (1.0005, True)]:
        csv = tmp_path / f"jump{at}.csv"
        csv.write_text(f"time,tau_R,tau_L\n0,0,0\n{at!r},1,1\n{at!r},2,2\n3,2,2\n")
        _, err = run_alone(harness_bin, plant_fmu, tmp_path / f"out{at}", "--stop", "2", "--step", "0.001",
                           "--input", str(csv))
        assert ("fall between communication points (the first at 1.0005 s)" in err) == said, err


def test_a_scenario_names_each_instances_signal_table(harness_bin, plant_fmu, tmp_path):
    write_signals(tmp_path / "signals.csv")
    scenario = tmp_path / "with-inputs.toml"
    scenario.write_text(f'name = "wmr_plant"\nstop_time = 3.0\nstep = 0.001\n[[instance]]\nname = "wmr_plant"\n'
                        f'fmu = "{plant_fmu}"\ninputs = "signals.csv"\n')
    from_scenario, _ = run_alone(harness_bin, scenario, tmp_path / "a", name="wmr_plant")
    alone, _ = run_alone(harness_bin, plant_fmu, tmp_path / "b", "--stop", "3", "--step", "0.001",
                         "--input", str(tmp_path / "signals.csv"))
    for name in alone.dtype.names:
        np.testing.assert_array_equal(from_scenario[name], alone[name], err_msg=name)


@pytest.mark.parametrize("header,rows,message", [
    ("time,tau_X", "0,1\n", 'input signal "tau_X"'),
    ("time,x_P", "0,1\n", 'causality="output"; a signal table feeds inputs only'),
    ("time,tau_R [rad]", "0,1\n", "the table's unit \"rad\" is not the input's \"N.m\""),
    ("time,tau_R", "0,1\n-1,2\n", "line 3: time -1 s goes back"),
    ("time,tau_R", "0,1\n1,oops\n", "line 3, column 2"),
])
def test_bad_signal_tables_are_refused(harness_bin, plant_fmu, tmp_path, header, rows, message):
    csv = tmp_path / "bad.csv"
    csv.write_text(header + "\n" + rows)
    code, err = run_alone(harness_bin, plant_fmu, tmp_path / "out", "--input", str(csv), check=False)
    assert code == 1 and message in err, err


@pytest.mark.parametrize("fmi3", [False, True])
def test_a_held_input_changes_only_at_its_events(harness_bin, tmp_path, fmi3):
    # The C gain (ME): x' = n - x, y = k u + x + n, n a discrete Integer
    # input. The table ramps u and steps n at 0.3005 s and 0.5505 s (between
    # rows of the 1 ms output interval): each change is a time event, n
    # holds in between, x follows the closed form; FMPy's input= agrees.
    me_fmus.build("gain", tmp_path, fmi3=fmi3)
    fmu = tmp_path / f"gain{'3' if fmi3 else ''}.fmu"
    table = np.array([(0.0, 0.0, 0), (0.3005, 0.3005, 2), (0.5505, 0.5505, -1), (1.0, 1.0, -1)],
                     dtype=[("time", float), ("u", float), ("n", np.int32)])
    csv = tmp_path / "held.csv"
    csv.write_text("time,u,n\n" + "".join(f"{t!r},{u!r},{n}\n" for t, u, n in table.tolist()))
    ours, err = run_alone(harness_bin, fmu, tmp_path / "out", "--rtol", "1e-10", "--input", str(csv))
    assert "events: 2 time" in err, err
    t = ours["time"]
    t1, t2 = 0.3005, 0.5505
    x1 = np.exp(-t1)
    x2 = 2 + (x1 - 2) * np.exp(-(t2 - t1))
    x = np.where(t < t1, np.exp(-t), np.where(t < t2, 2 + (x1 - 2) * np.exp(-(t - t1)),
                                              -1 + (x2 + 1) * np.exp(-(t - t2))))
    n = np.where(t < t1, 0, np.where(t < t2, 2, -1))
    np.testing.assert_allclose(ours["y"], 0.5 * t + x + n, rtol=0, atol=1e-7)
    theirs = simulate_fmu(str(fmu), input=table, relative_tolerance=1e-10)
    # FMPy adds a row at each event; the rows on the output grid compare.
    on_grid = np.abs(theirs["time"] * 1000 - np.rint(theirs["time"] * 1000)) < 1e-6
    theirs = theirs[on_grid]
    assert len(theirs) == len(ours) == 1001
    np.testing.assert_allclose(ours["y"], theirs["y"], rtol=0, atol=1e-7)


def test_fmi3_aliases_name_their_variables(harness_bin, tmp_path):
    # The C gain's FMI 3.0 description calls k also `gain` (<Alias>): a
    # scenario's record and --set may use either name; the column keeps the
    # variable's own name. (An alias on an output makes FMPy 0.3.32's
    # validator expect the alias among the InitialUnknowns, which list value
    # references: its quirk, so the alias sits on the parameter.)
    me_fmus.build("gain", tmp_path, fmi3=True)
    fmu = tmp_path / "gain3.fmu"
    scenario = tmp_path / "alias.toml"
    scenario.write_text(f'name = "alias"\nstop_time = 1.0\nrecord = ["m.y", "m.gain"]\n[[instance]]\nname = "m"\n'
                        f'fmu = "{fmu}"\nparameters = {{ u = 2.0 }}\n')
    by_alias, _ = run_alone(harness_bin, scenario, tmp_path / "a", "--set", "m.gain=1.5", name="alias")
    by_name, _ = run_alone(harness_bin, fmu, tmp_path / "b", "--set", "u=2.0", "--set", "k=1.5")
    assert by_alias.dtype.names == ("time", "y", "k")
    assert (by_alias["k"] == 1.5).all()
    np.testing.assert_array_equal(by_alias["y"], by_name["y"])
    # y = k u + x with x = e^-t: the alias really set k.
    np.testing.assert_allclose(by_alias["y"], 1.5 * 2.0 + np.exp(-by_alias["time"]), atol=1e-6)
