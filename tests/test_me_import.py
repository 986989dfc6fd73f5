"""The master imports FMI 2.0 Model Exchange FMUs and integrates them itself
(cosim-engine's `group`: diffsol's BDF, ESDIRK34, TR-BDF2 or Tsitouras
5(4), with time, state and step events). Third-party FMUs written in C by
these tests (tests/fmus/me, built by me_fmus.py) run through the master's
CLI and through FMPy's `simulate_fmu` (CVode), and agree within the stated
tolerances; the project's two FMUs run as one strongly coupled Model
Exchange group against the monolithic continuous-time reference."""

import math
import os
import re
import subprocess

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

import me_fmus
import results
from conftest import ROOT
from test_model_exchange import CONTINUOUS_TOLERANCE_M, monolithic

SCENARIOS = ROOT / "harness" / "scenarios" / "model-exchange"


@pytest.fixture(scope="session")
def me_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("me-fmus")
    for name in me_fmus.MODELS:
        me_fmus.build(name, d)
        me_fmus.build(name, d, fmi3=True)
    return d


@pytest.fixture(params=["2.0", "3.0"])
def fmi(request):
    """The FMI version of the C FMUs under test: each runs as FMI 2.0 and
    as FMI 3.0 Model Exchange (`<name>3.fmu`)."""
    return request.param


def fmu_file(model, fmi):
    return f"{model}{'3' if fmi == '3.0' else ''}.fmu"


def for_version(path, fmi):
    """A scenario file's text with its C FMUs in the FMI version asked for."""
    text = path.read_text()
    return text if fmi == "2.0" else re.sub(r'fmu = "(\w+)\.fmu"', r'fmu = "\g<1>3.fmu"', text)


def run_master(harness_bin, tmp_path, name, toml, *args, check=True, fmu_dir=None):
    """Run `harness run` on a scenario (text, or a file's path); (exit code,
    stderr, results, events)."""
    if isinstance(toml, str):
        scenario = tmp_path / f"{name}.toml"
        scenario.write_text(toml)
    else:
        scenario = toml
    out = tmp_path / f"out-{name}"
    env = dict(os.environ)
    if fmu_dir:
        env["WMR_FMU_DIR"] = str(fmu_dir)
    p = subprocess.run([str(harness_bin), "run", str(scenario), "--out", str(out), *args],
                       capture_output=True, text=True, env=env)
    if check:
        assert p.returncode == 0, p.stderr
    csv = out / "results.csv"
    res = np.genfromtxt(csv, delimiter=",", names=True) if csv.is_file() else None
    ev = out / "events.csv"
    events = np.genfromtxt(ev, delimiter=",", names=True, dtype=None, encoding="utf-8") if ev.is_file() else None
    return p.returncode, p.stderr, res, events


def single(me_dir, model, step, extra="", fmi="2.0"):
    return (f'name = "{model}"\nstep = {step}\n{extra}\n'
            f'[[instance]]\nname = "m"\nfmu = "{me_dir / fmu_file(model, fmi)}"\n')


def group_line(stderr):
    m = re.search(r"Model Exchange \S+: (\w+) \(.*?\), (\d+) steps, (\d+) right-hand sides", stderr)
    assert m, stderr
    return m.group(1), int(m.group(2)), int(m.group(3))


def test_the_c_fmus_are_valid_model_exchange_fmus(me_dir, fmi):
    for name in me_fmus.MODELS:
        assert validate_fmu(str(me_dir / fmu_file(name, fmi))) == [], name


# Both tools at rtol 1e-10: the difference is their integration errors.
TRAJECTORY_RTOL = 1e-6


@pytest.mark.parametrize("solver", ["bdf", "tsit45", "esdirk34"])
def test_van_der_pol_agrees_with_fmpy(me_dir, harness_bin, tmp_path, solver, fmi):
    _, err, res, _ = run_master(harness_bin, tmp_path, "vdp", single(me_dir, "vanderpol", 0.1, fmi=fmi),
                                "--solver", solver, "--rtol", "1e-10")
    fm = simulate_fmu(str(me_dir / fmu_file("vanderpol", fmi)), fmi_type="ModelExchange",
                      relative_tolerance=1e-10, output_interval=0.1)
    assert np.allclose(res["time_s"], fm["time"])
    for v in ("x0", "x1"):
        scale = np.abs(fm[v]).max()
        d = np.abs(res[f"m{v}"] - fm[v]).max() / scale
        print(f"Van der Pol, FMI {fmi}, {solver}: max |{v} - FMPy| / max |{v}| = {d:.1e}; {group_line(err)}")
        assert d < TRAJECTORY_RTOL
    assert np.ptp(res["mx0"]) > 3.9  # a limit cycle, not a solution at rest


@pytest.mark.parametrize("solver", ["esdirk34", "tr_bdf2"])
@pytest.mark.parametrize("rtol", ["1e-4", "1e-8", "1e-10"])
def test_the_sdirk_methods_solve_robertson_as_bdf_does(me_dir, harness_bin, tmp_path, solver, rtol):
    # Regression: esdirk34 and tr_bdf2 failed on Robertson at every rtol
    # ("Exceeded maximum number of nonlinear solver failures (50)" at
    # t = 0.025): diffsol counts Newton failures over the whole solve, not
    # per step. They now solve it, and bdf at the same rtol, to the
    # accuracy their order gives against bdf at rtol 1e-12 (free-running:
    # no step ends at the 1 s communication points; measured worst
    # 7.4e-4 / 1.7e-6 / 7.6e-8 relative at 1e-4 / 1e-8 / 1e-10, tr_bdf2 the
    # second-order one).
    toml = for_version(SCENARIOS / "robertson.toml", "2.0")
    rows = {}
    for s, r in ((solver, rtol), ("bdf", rtol), ("bdf", "1e-12")):
        _, err, res, _ = run_master(harness_bin, tmp_path, f"rob-{s}-{r}", toml, "--solver", s,
                                    "--rtol", r, fmu_dir=me_dir)
        rows[s, r] = res[-1]
    ref = rows["bdf", "1e-12"]
    tol = {"1e-4": 3e-3, "1e-8": 5e-6, "1e-10": 3e-7}[rtol]
    for s in (solver, "bdf"):
        for v in ("my1", "my3"):
            assert abs(rows[s, rtol][v] - ref[v]) / abs(ref[v]) < tol, (s, v, rows)
        assert abs(rows[s, rtol]["my2"] - ref["my2"]) / ref["my2"] < 10 * tol, (s, rows)


@pytest.mark.parametrize("solver", ["esdirk34", "tr_bdf2"])
@pytest.mark.parametrize("mu", [100, 1000])
def test_the_sdirk_methods_solve_stiff_van_der_pol_as_bdf_does(me_dir, harness_bin, tmp_path, solver, mu):
    # Regression: both failed on Van der Pol with mu = 100 and 1000 (the
    # run-wide cap on Newton failures); they now follow bdf through the
    # relaxation oscillation's fast jumps.
    toml = single(me_dir, "vanderpol", 0.5, f"stop_time = {2 * mu}.0\n") + f"parameters = {{ mu = {mu}.0 }}\n"
    rows = {}
    for s in (solver, "bdf"):
        _, err, res, _ = run_master(harness_bin, tmp_path, f"vdp-{s}-{mu}", toml, "--solver", s,
                                    "--rtol", "1e-8", "--atol", "1e-10")
        rows[s] = res
    a, b = rows[solver], rows["bdf"]
    assert np.ptp(b["mx0"]) > 3.9, "a relaxation oscillation"
    # Away from the jumps (where a time shift of the jump dominates), the
    # trajectories agree.
    calm = np.abs(np.gradient(b["mx0"], b["time_s"])) < 0.1
    assert calm.mean() > 0.5
    d = np.abs(a["mx0"] - b["mx0"])[calm].max() / np.abs(b["mx0"]).max()
    print(f"Van der Pol mu = {mu}, {solver} against bdf at rtol 1e-8: max relative difference {d:.1e}")
    assert d < 5e-5  # measured: 3.3e-7 … 5.2e-6


def test_robertson_is_solved_by_bdf_and_refused_by_the_explicit_method(me_dir, harness_bin, tmp_path, fmi):
    toml = for_version(SCENARIOS / "robertson.toml", fmi)
    _, err, res, _ = run_master(harness_bin, tmp_path, "rob", toml, fmu_dir=me_dir)
    method, steps, rhs = group_line(err)
    print(f"Robertson to t = 1000 s, FMI {fmi}, bdf at rtol 1e-8: {steps} steps, {rhs} right-hand sides")
    # Measured: 7470 steps, 8497 right-hand sides (the integrator lands on
    # each of the 1000 communication points).
    assert method == "bdf" and steps < 9000 and rhs < 10000
    fm = simulate_fmu(str(me_dir / fmu_file("robertson", fmi)), fmi_type="ModelExchange",
                      relative_tolerance=1e-8, output_interval=1.0)
    assert np.allclose(res["time_s"], fm["time"])
    for v in ("y1", "y2", "y3"):
        scale = np.abs(fm[v]).max()
        assert np.abs(res[f"m{v}"] - fm[v]).max() / scale < TRAJECTORY_RTOL, v
    # Mass is conserved: y1 + y2 + y3 = 1.
    assert np.abs(res["my1"] + res["my2"] + res["my3"] - 1).max() < 1e-7
    code, err, res, _ = run_master(harness_bin, tmp_path, "rob-explicit", toml, "--solver", "tsit45",
                                   check=False, fmu_dir=me_dir)
    assert code == 3, err
    assert "tsit45 needed more than 200000 steps: the system is stiff" in err
    assert 'use solver = "bdf"' in err
    assert res is not None and 10 < res["time_s"][-1] < 1000  # the results so far are kept


def ball_events(g=9.81, e=0.7, v_min=0.1, h0=1.0):
    """The bounces' times in closed form, up to the one after which the ball is at rest."""
    v, t, times = math.sqrt(2 * g * h0), math.sqrt(2 * h0 / g), []
    while True:
        times.append(t)
        v *= e
        if v < v_min:
            return times
        t += 2 * v / g


@pytest.mark.parametrize("solver", ["bdf", "tsit45"])
def test_bouncing_ball_state_events_and_termination(me_dir, harness_bin, tmp_path, solver, fmi):
    _, err, res, events = run_master(harness_bin, tmp_path, "ball", for_version(SCENARIOS / "bouncing-ball.toml", fmi),
                                     "--solver", solver, fmu_dir=me_dir)
    exact = ball_events()
    assert len(exact) == 11
    assert list(events["kind"]) == ["state"] * 11
    d = np.abs(events["time_s"] - exact).max()
    print(f"bouncing ball, FMI {fmi}, {solver}: event times within {d:.1e} s of the closed form; {group_line(err)}")
    assert d < 1e-8
    # The ball at rest ends the run cleanly at the last bounce, with a row there.
    assert "instance ball ended the simulation at t = " in err and "terminateSimulation" in err
    assert res["time_s"][-1] == pytest.approx(exact[-1], abs=1e-8)
    assert res["ballbounces"][-1] == 11 and res["ballh"][-1] == 0.0
    # FMPy (CVode) finds the same events: rows twice at each event time.
    fm = simulate_fmu(str(me_dir / fmu_file("bouncing_ball", fmi)), fmi_type="ModelExchange",
                      relative_tolerance=1e-10, output_interval=0.01)
    t = fm["time"]
    fmpy_events = t[1:][np.diff(t) == 0]
    # The last event ends FMPy's run too (one row there, before the event).
    assert len(fmpy_events) == 10
    assert np.abs(np.append(fmpy_events, t[-1]) - events["time_s"]).max() < 1e-8
    # Between events the trajectories agree.
    grid = res["time_s"][:-1]
    h = np.interp(grid, *zip(*[(tt, hh) for tt, hh in zip(t, fm["h"]) if tt not in fmpy_events]))
    assert np.abs(res["ballh"][:-1] - h).max() < 1e-6


def test_stair_time_events_hit_exactly(me_dir, harness_bin, tmp_path, fmi):
    # A communication step that does not divide the event times.
    _, err, res, events = run_master(harness_bin, tmp_path, "stair", single(me_dir, "stair", 0.03, fmi=fmi))
    # The event at the stop time is not handled: the run ends with the
    # value just before it (a time event at a communication point takes
    # effect from that point on; the point itself sees the left limit).
    assert list(events["kind"]) == ["time"] * 9
    assert np.abs(events["time_s"] - np.arange(1, 10)).max() < 1e-12
    fm = simulate_fmu(str(me_dir / fmu_file("stair", fmi)), fmi_type="ModelExchange", output_interval=0.03,
                      stop_time=res["time_s"][-1])
    # Counter k + 1 after t = k, k at t = k itself (the left limit).
    t, c = res["time_s"], res["mcounter"]
    assert np.array_equal(c, np.maximum(1, np.ceil(t - 1e-12)))
    assert 3.0 in t and c[-1] == 10 and t[-1] == 10.0
    # FMPy's rows at an event time: before the event, then after.
    first = {}
    for tt, cc in zip(fm["time"], fm["counter"]):
        first.setdefault(tt, cc)
    assert all(first[tt] == cc for tt, cc in zip(t, c) if tt in first)


@pytest.mark.parametrize("step", [0.2, 0.1, 0.25, 0.05])
def test_time_events_on_communication_points_are_the_left_limit_at_every_step(me_dir, harness_bin, tmp_path,
                                                                               step, fmi):
    # Regression: a step ended at t + h with t from the grid, and
    # 2.8000000000000003 + 0.2 lies past 3.0, so the row at 3.0 held the
    # counter after the event (4), at 9.0 with 0.05 it held 10.
    _, _, res, events = run_master(harness_bin, tmp_path, f"stair-{step}",
                                   single(me_dir, "stair", step, fmi=fmi))
    t, c = res["time_s"], res["mcounter"]
    on_integers = np.abs(t - np.round(t)) < 1e-9
    assert on_integers.sum() == 11
    # k at t = k (the left limit), k + 1 just after.
    assert np.array_equal(c[on_integers], np.maximum(1, np.round(t[on_integers])))
    assert np.array_equal(c, np.maximum(1, np.ceil(t - 1e-9)))
    assert len(events) == 9


def test_the_plant_alone_in_model_exchange_shows_no_slip_at_its_onset_row(plant_fmu, harness_bin, tmp_path):
    # Regression: with step 0.2 the row at t = 3.0 = slip_onset held the
    # slip after the onset (0.282 m/s), with step 0.25 it held 0.
    rows = {}
    for step in (0.2, 0.25):
        toml = (f'name = "plant-me"\nstop_time = 4.0\nstep = {step}\n'
                f'[[instance]]\nname = "plant"\nfmu = "{plant_fmu}"\ninterface = "me"\n'
                f'parameters = {{ slip_onset = 3.0 }}\n')
        _, _, res, _ = run_master(harness_bin, tmp_path, f"plant-{step}", toml)
        k = int(np.flatnonzero(np.abs(res["time_s"] - 3.0) < 1e-9)[0])
        col = next(n for n in res.dtype.names if n.startswith("plantslip_R"))
        rows[step] = (res[col][k], res[col][k + 1])
    for step, (at, after) in rows.items():
        assert at == 0.0, (step, at)
        assert abs(after) > 0.01, (step, after)


def test_a_group_no_one_feeds_runs_free_and_one_fed_from_outside_stops_at_every_point(plant_fmu, harness_bin,
                                                                                      tmp_path):
    # Free-running (issue 27): the plant alone has no input from outside its
    # group, so the integrator steps past the 10 ms rows and interpolates
    # them; a stop at every point took 7 847 right-hand sides at rtol 1e-6
    # (PERFORMANCE.md, 2026-12-22), 6 000 for tsit45 at every rtol.
    def plant(solver, rtol):
        return (f'name = "plant-me"\nstop_time = 10.0\nstep = 0.01\nsolver = "{solver}"\nrtol = {rtol}\n'
                f'[[instance]]\nname = "plant"\nfmu = "{plant_fmu}"\ninterface = "me"\n'
                f'parameters = {{ slip_profile = 1, disturbance_profile = 1, tau_R = 6.0, tau_L = 5.0 }}\n')
    _, _, ref, _ = run_master(harness_bin, tmp_path, "ref", plant("tsit45", 1e-13))
    for solver, rtol, most_rhs, tol in (("bdf", 1e-6, 300, 1e-3), ("bdf", 1e-10, 900, 2e-6),
                                        ("tsit45", 1e-6, 500, 2e-4)):
        _, err, res, events = run_master(harness_bin, tmp_path, f"{solver}-{rtol}", plant(solver, rtol))
        assert "free-running" in err, err
        _, steps, rhs = group_line(err)
        assert rhs <= most_rhs and steps < 1000, (solver, rtol, steps, rhs)  # 1000 points
        # Every row on its point, the slip onset a time event hit exactly.
        assert np.array_equal(res["time_s"], ref["time_s"]) and len(res) == 1001
        assert events.size == 1 and events["kind"] == "time" and events["time_s"] == 2.0
        d = np.hypot(res["plantx_P_m"] - ref["plantx_P_m"], res["planty_P_m"] - ref["planty_P_m"]).max()
        print(f"plant alone, {solver} at rtol {rtol:g}: {steps} steps, {rhs} right-hand sides, max |dP| {d:.1e} m")
        assert d < tol, (solver, rtol, d)
    # The row at the onset still shows no slip (the left limit).
    k = int(np.flatnonzero(res["time_s"] == 2.0)[0])
    col = next(n for n in res.dtype.names if n.startswith("plantslip_R"))
    assert res[col][k] == 0.0 and res[col][k + 1] != 0.0
    # The plant fed by the Co-Simulation controller stops at every point.
    _, err, res, _ = run_master(harness_bin, tmp_path, "mixed", SCENARIOS / "example1-me-plant.toml",
                                "--stop", "0.5", fmu_dir=plant_fmu.parent)
    assert "a stop at every communication point: fed from outside the group" in err, err
    _, steps, _ = group_line(err)
    assert steps >= 500, err


@pytest.mark.parametrize("mode,versions,code,message", [
    (1, ["3.0"], 1, "fmi3GetNumberOfContinuousStates returned the status -1, which is not one of the standard's values"),
    (2, ["3.0"], 1, "report 1099511627776 continuous states and 0 event indicators, but its description declares 1 and 0"),
    (3, ["3.0"], 1, "report 1 continuous states and 1099511627776 event indicators"),
    (4, ["2.0", "3.0"], 3, "returned the status 7, which is not one of the standard's values (0 to 5)"),
    (5, ["2.0", "3.0"], 3, "returned the status -3, which is not one of the standard's values (0 to 5)"),
])
def test_a_lying_fmu_gets_a_clear_error_never_a_silent_run(me_dir, harness_bin, tmp_path, mode, versions, code,
                                                           message, fmi):
    # Regression: a status outside the enumeration (−1 from an FMU that did
    # not write its result) read as success, and an FMU's sizes went
    # unchecked into allocations (2^40 states aborted the master).
    if fmi not in versions:
        pytest.skip("the FMU asks no sizes in FMI 2.0")
    rc, err, res, _ = run_master(harness_bin, tmp_path, f"liar{mode}",
                                 single(me_dir, "liar", 0.1, "", fmi=fmi)
                                 + 'interface = "me"\nparameters = { mode = %d }\n' % mode, check=False)
    assert rc == code, err
    assert message in err, err
    assert "panicked" not in err


def test_outputs_only_recorded_are_read_at_the_rows_only(me_dir, harness_bin, tmp_path):
    # The gain alone, 100 steps, a row every 10: its outputs feed nothing,
    # so the master reads them at the 11 rows (and once as the run starts,
    # for the initial event iteration's values), not at every step; the
    # rows are those of a run recording every step.
    rows = {}
    for every, name in [(0.1, "sparse"), (0.01, "dense")]:
        trace = tmp_path / f"{name}.txt"
        scenario = tmp_path / f"{name}.toml"
        scenario.write_text(single(me_dir, "gain", 0.01, extra=f"stop_time = 1.0\nrecord_interval = {every}"))
        p = subprocess.run([str(harness_bin), "run", str(scenario), "--no-plots", "--out", str(tmp_path / name)],
                           capture_output=True, text=True, env=dict(os.environ, ME_TRACE=str(trace)))
        assert p.returncode == 0, p.stderr
        rows[name] = results.read(tmp_path / name / "results.csv")
        calls = trace.read_text().split()
        reads = calls.count("fmi2GetReal")
        if name == "sparse":
            assert len(rows[name]["time"]) == 11 and reads <= 12, reads
        else:
            assert reads >= 101, reads
    dense = {k: v[::10] for k, v in rows["dense"].items()}
    for k, v in rows["sparse"].items():
        assert np.array_equal(v, dense[k]), k


@pytest.mark.parametrize("mode,message", [
    (10, "it set eventHandlingNeeded, although it was instantiated with eventModeUsed = false"),
    (11, "it set earlyReturn before the end of the step"),
])
def test_fmi3_co_simulation_step_flags_the_master_cannot_honour_are_errors(me_dir, harness_bin, tmp_path, mode,
                                                                           message):
    # Regression: fmi3DoStep's eventHandlingNeeded and earlyReturn were
    # ignored, and the master recorded values of a step the FMU had not
    # finished. The FMU is instantiated without Event Mode and without early
    # return (FMI 3.0 §4.2.1), so either flag is an error at that step.
    toml = (f'name = "flags"\nstep = 0.1\n[[instance]]\nname = "m"\nfmu = "{me_dir / "liar3.fmu"}"\n'
            f'interface = "cs"\nparameters = {{ mode = {mode} }}\n')
    code, err, res, _ = run_master(harness_bin, tmp_path, f"flags{mode}", toml, check=False)
    assert code == 3, err
    assert message in err, err
    assert "instance m failed in fmi3DoStep" in err
    # Rows up to the step before t_fail = 0.5 are kept; the last whole step
    # was x' = -x by Euler substeps.
    assert 0.4 <= res["time_s"][-1] <= 0.5
    # The same FMU without a lie runs as Co-Simulation to the end.
    ok = toml.replace(f"mode = {mode}", "mode = 0")
    _, _, res, _ = run_master(harness_bin, tmp_path, "flags-ok", ok)
    assert res["time_s"][-1] == 1.0 and abs(res["mx"][-1] - math.exp(-1.0)) < 1e-2


def test_fmi3_co_simulation_discard_and_termination_are_told_in_fmi3_terms(me_dir, harness_bin, tmp_path):
    # fmi3Discard without terminateSimulation is an error; terminateSimulation
    # ends the run cleanly at that step; both messages speak FMI 3.0 only.
    def run(mode, check):
        toml = (f'name = "stop{mode}"\nstep = 0.1\n[[instance]]\nname = "m"\nfmu = "{me_dir / "liar3.fmu"}"\n'
                f'interface = "cs"\nparameters = {{ mode = {mode} }}\n')
        return run_master(harness_bin, tmp_path, f"stop{mode}", toml, check=check)
    code, err, res, _ = run(12, False)
    assert code == 3, err
    assert "returned fmi3Discard for the step from t = 0.5 s" in err and "(terminateSimulation is false)" in err, err
    assert "fmi2" not in err, err
    code, err, res, _ = run(13, True)
    assert "fmi3DoStep returned terminateSimulation = true" in err and "fmi2" not in err, err
    assert res["time_s"][-1] == pytest.approx(0.6)


@pytest.mark.parametrize("mode,expected", [
    (6, "[m] ok (): \n"),
    (7, "[m] ok (logAll): progress 100% %s %d %n %% done\n"),
    (8, "A" * 1000),
])
def test_hostile_log_messages_are_shown_safely(me_dir, harness_bin, tmp_path, mode, expected, fmi):
    # NULL category and message, '%' in a message (FMI 3.0 messages are
    # not formats; FMI 2.0 ones were formatted by the FMU), and 70000 bytes
    # without a terminating NUL (FMI 3.0: read up to 64 KiB, then cut).
    if mode == 8 and fmi == "2.0":
        pytest.skip("an FMI 2.0 message is a printf format: the FMU's own formatting reads it")
    rc, err, _, _ = run_master(harness_bin, tmp_path, f"log{mode}",
                               single(me_dir, "liar", 0.1, "", fmi=fmi) + 'interface = "me"\nparameters = { mode = %d }\n' % mode,
                               "-v")
    assert rc == 0
    assert expected in err + "\n", err[-2000:]
    if mode == 8:
        line = next(l for l in err.splitlines() if l.startswith("[m] ok (logAll): AAAA"))
        assert line.endswith("AAAA [cut: no end of string within 64 KiB]")
        assert line.count("A") == 64 * 1024 + 1  # the 64 KiB read, and the A of "logAll"


def test_a_closed_pipe_ends_the_run_like_ctrl_c(me_dir, harness_bin, tmp_path, fmi):
    # Regression: the logger printed with eprintln!, which panics on a
    # closed stderr; the panic unwound through C into the FMU (SIGSEGV,
    # exit 139). `harness run ... -v 2>&1 | head -c 1` now stops after the
    # running step with the rows so far, exit 130.
    scenario = tmp_path / "chatty.toml"
    scenario.write_text(single(me_dir, "liar", 0.001, "stop_time = 100.0", fmi=fmi)
                        + 'interface = "me"\nparameters = { mode = 9 }\n')
    out = tmp_path / "out"
    p = subprocess.Popen([str(harness_bin), "run", str(scenario), "-v", "--no-plots", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    assert p.stdout.read(1) == b"["
    p.stdout.close()
    assert p.wait(timeout=120) == 130
    rows = np.genfromtxt(out / "results.csv", delimiter=",", names=True)
    assert 0 < rows["time_s"][-1] < 100.0


def test_a_state_event_completes_its_integrator_step_before_event_mode(me_dir, harness_bin, tmp_path, fmi):
    # Regression: the step that ends at a located state event was not
    # followed by completedIntegratorStep before Event Mode (FMI 2.0
    # §3.2.2, FMI 3.0 §3.2.1). The ball's FMU writes the calls it gets.
    trace = tmp_path / "trace.txt"
    env = dict(os.environ, ME_TRACE=str(trace))
    scenario = tmp_path / "ball.toml"
    scenario.write_text(single(me_dir, "bouncing_ball", 0.01, fmi=fmi))
    p = subprocess.run([str(harness_bin), "run", str(scenario), "--no-plots", "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    pre = "fmi3" if fmi == "3.0" else "fmi2"
    calls = trace.read_text().split()
    events = [k for k, c in enumerate(calls) if c == f"{pre}EnterEventMode"]
    assert len(events) >= 10
    for k in events:
        since = calls[:k][::-1]
        last_set = since.index(f"{pre}SetContinuousStates")
        assert f"{pre}CompletedIntegratorStep" in since[:last_set], calls[max(0, k - 8):k + 1]


@pytest.mark.parametrize("mode,message", [
    (1, "returned a non-finite derivative [0] = NaN"),
    (2, "did not end after 100 rounds (newDiscreteStatesNeeded stays true): an event storm"),
    (3, "the state event does not converge"),
    (4, "integrator failed"),
    (6, "nextEventTime = NaN: a time event needs a finite time"),
    (8, "it gave nextEventTime = 0.4 s, not after the event at 0.5 s"),
])
def test_misbehaving_me_fmus_fail_clearly_and_keep_the_results(me_dir, harness_bin, tmp_path, mode, message, fmi):
    toml = single(me_dir, "misbehaving", 0.01, fmi=fmi) + f"parameters = {{ mode = {mode} }}\n"
    code, err, res, events = run_master(harness_bin, tmp_path, f"bad{mode}", toml, check=False)
    print(f"FMI {fmi}, mode {mode}: {err.strip().splitlines()[-1]}")
    assert code == 3, err
    assert message in err, err
    assert "results up to t = " in err
    # The calls are named in the FMU's own version, and only in it.
    assert ("fmi2" not in err if fmi == "3.0" else "fmi3" not in err), err
    if mode == 1:
        call = "fmi3GetContinuousStateDerivatives" if fmi == "3.0" else "fmi2GetDerivatives"
        assert call in err, err
    if mode in (2, 6, 8):
        call = "fmi3UpdateDiscreteStates" if fmi == "3.0" else "fmi2NewDiscreteStates"
        assert call in err, err
    # The rows before the failure are kept (t_fail = 0.5, chattering at t =
    # 1): every communication point the integrator passed. A NaN (mode 1)
    # comes from an evaluation inside a step that started before 0.5, and
    # free-running the step that fails may start up to one step (here
    # about 0.07 s) before the failure.
    assert res is not None and res["time_s"][-1] >= (0.4 if mode == 1 else 0.49)
    last = float(re.search(r"results up to t = (\S+) kept", err).group(1))
    assert last == res["time_s"][-1], err


def test_a_step_event_from_completed_integrator_step_is_handled(me_dir, harness_bin, tmp_path, fmi):
    # completedIntegratorStep's enterEventMode (FMI 2.0 §3.2.2): the first
    # step that ends at or after t_fail = 0.5 asks for Event Mode once.
    toml = single(me_dir, "misbehaving", 0.01, fmi=fmi) + "parameters = { mode = 7 }\n"
    code, err, res, events = run_master(harness_bin, tmp_path, "step-event", toml)
    assert "events: 0 time, 0 state, 1 step" in err, err
    events = np.atleast_1d(events)
    assert list(events["kind"]) == ["step"]
    assert 0.5 <= float(events["time_s"][0]) < 0.6
    assert res["mx"][-1] == pytest.approx(math.exp(-2.0), rel=1e-5)


def test_misbehaving_me_fmu_terminating_at_a_time_event_ends_cleanly(me_dir, harness_bin, tmp_path, fmi):
    toml = single(me_dir, "misbehaving", 0.01, fmi=fmi) + "parameters = { mode = 5 }\n"
    code, err, res, events = run_master(harness_bin, tmp_path, "bad5", toml)
    assert "ended the simulation at t = 0.5 (it set terminateSimulation)" in err
    assert res["time_s"][-1] == 0.5
    assert res["mx"][-1] == pytest.approx(math.exp(-0.5), rel=1e-5)


def gains(me_dir, connections, fmi):
    return (f'name = "gains"\nstep = 0.1\nconnections = {connections}\n'
            + "".join(f'[[instance]]\nname = "{n}"\nfmu = "{me_dir / fmu_file("gain", fmi)}"\n' for n in "ab"))


def test_a_coupled_group_is_one_ode_and_an_algebraic_loop_is_solved_in_it(me_dir, harness_bin, tmp_path, fmi):
    # a.y = k a.u + x_a with a.u = 0; b.y = k a.y + x_b: in closed form,
    # x = exp(-t), a.y = exp(-t), b.y = 1.5 exp(-t), with no hold on b.u.
    _, err, res, _ = run_master(harness_bin, tmp_path, "chain", gains(me_dir, '["a.y -> b.u"]', fmi),
                                "--rtol", "1e-10")
    assert "Model Exchange a+b:" in err
    t = res["time_s"]
    assert np.abs(res["by"] - 1.5 * np.exp(-t)).max() < 1e-8
    # Both ways: a.y = k b.y + x, b.y = k a.y + x, x = exp(-t): the loop
    # is solved in every right-hand side, a.y = b.y = exp(-t) / (1 - k).
    code, err, res, _ = run_master(harness_bin, tmp_path, "loop",
                                   gains(me_dir, '["a.y -> b.u", "b.y -> a.u"]', fmi), "--rtol", "1e-10")
    assert code == 0, err
    assert "algebraic loop a.y, b.y (torn at a.y): inside a Model Exchange group, solved in every right-hand side" in err, err
    t = res["time_s"]
    assert np.abs(res["ay"] - 2 * np.exp(-t)).max() < 1e-8
    assert np.abs(res["by"] - 2 * np.exp(-t)).max() < 1e-8


@pytest.mark.parametrize("example", [1, 2])
def test_the_paper_loop_in_model_exchange_through_the_master(plant_fmu, controller_fmu, harness_bin, tmp_path,
                                                             example):
    """Both project FMUs imported as Model Exchange, one coupled group (the
    torques and measurements exchanged at every right-hand side), against
    the monolithic continuous-time reference."""
    ref_rows = monolithic(example, 0, 40.0, tmp_path)
    _, err, res, events = run_master(harness_bin, tmp_path, f"me-loop-{example}", SCENARIOS / "example1-me.toml",
                                     "--set", f"controller.trajectory={example - 1}",
                                     fmu_dir=plant_fmu.parent)
    t, idx = np.unique(ref_rows["time"], return_index=True)
    assert np.allclose(res["time_s"], t)
    d = np.hypot(res["plantx_P_m"] - ref_rows["x_P"][idx], res["planty_P_m"] - ref_rows["y_P"][idx])
    print(f"Example {example}: master ME group vs monolithic continuous reference: max |dP| = {d.max():.1e} m; "
          f"{group_line(err)}")
    assert d.max() < CONTINUOUS_TOLERANCE_M
    assert "Model Exchange plant+controller:" in err
    # The slip onset (t = 2 s) is the plant's time event.
    assert list(np.atleast_1d(events["kind"])) == ["time"] and np.atleast_1d(events["time_s"])[0] == 2.0
    assert np.ptp(res["plantx_P_m"]) > 5.0


def test_me_plant_with_the_cs_controller_is_a_zero_order_hold_on_the_torques(plant_fmu, controller_fmu,
                                                                              harness_bin, tmp_path):
    """The plant integrated by the master between 1 ms communication points,
    the controller stepping as Co-Simulation: torques held over each step as
    in the all-CS run, so the two differ by the plant's integration error
    only."""
    mixed_file = SCENARIOS / "example1-me-plant.toml"
    _, err, mixed, _ = run_master(harness_bin, tmp_path, "mixed", mixed_file, "--stop", "10",
                                  fmu_dir=plant_fmu.parent)
    assert "Model Exchange plant:" in err
    all_cs = mixed_file.read_text().replace('interface = "me"\n', "")
    assert all_cs.count("interface") == 0
    _, _, cs, _ = run_master(harness_bin, tmp_path, "cs", all_cs.replace("wmr_", str(plant_fmu.parent) + "/wmr_"),
                             "--stop", "10")
    d = np.hypot(mixed["plantx_P_m"] - cs["plantx_P_m"], mixed["planty_P_m"] - cs["planty_P_m"]).max()
    print(f"ME plant + CS controller vs all CS (1 ms): max |dP| = {d:.1e} m")
    # Measured 2.4e-6 m (bdf at rtol 1e-9, restarted at every point).
    assert d < 2.5e-5


@pytest.mark.parametrize("name,file", [("me-loop", "example1-me.toml"), ("me-mixed", "example1-me-plant.toml"),
                                       ("me-ball", "bouncing-ball.toml")])
def test_readme_shows_the_model_exchange_scenario_files(name, file):
    from test_readme import snippet
    shown = [l for l in snippet(name).splitlines() if l.strip()]
    text = (SCENARIOS / file).read_text()
    text = text[:text.index("[metrics]")] if "[metrics]" in text else text
    body = [l for l in text.splitlines() if l.strip() and not l.startswith("#")]
    assert shown == body


def test_the_report_shows_the_continuous_loop_beside_the_cosimulation(harness_bin, plant_fmu, tmp_path):
    p = subprocess.run([str(harness_bin), "-q", "demo", "--no-sweep", "--out", str(tmp_path)],
                       capture_output=True, text=True, env=dict(os.environ, WMR_FMU_DIR=str(plant_fmu.parent)))
    assert p.returncode == 0, p.stderr
    report = (tmp_path / "report.md").read_text()
    section = report[report.index("## The loop in continuous time"):report.index("## Figures")]
    rows = [l.split("|")[1:-1] for l in section.splitlines() if l.startswith("| example") and "[m]" not in l]
    assert [r[0].strip() for r in rows] == ["example1", "example2"], section
    for _, cont, cs, apart in rows:
        # Same law, same tracking: the hold over 1 ms moves P by millimetres.
        # Measured: final errors 0.0065/0.0063 m (Ex. 1), 0.0070/0.0069 m
        # (Ex. 2), paths 3.1/3.0 mm apart; bounds within a factor of two.
        assert abs(float(cont) - float(cs)) < 5e-4 and 1.5e-3 < float(apart) < 6e-3, section
    assert (tmp_path / "example1-nn-continuous" / "results.csv").is_file()
