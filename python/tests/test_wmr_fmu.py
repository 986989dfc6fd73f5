"""The wmr_fmu package's own tests, run by tests/test_python_package.py in a
fresh venv where only the built wheel (and numpy, pytest) is installed.

Environment: WMR_HARNESS (the CLI, to compare with bit for bit),
WMR_SCENARIOS (harness/scenarios), WMR_TEST_FMUS (third-party C test FMUs
built for this run), WMR_SOURCE (the source tree, which must not be on
sys.path).
"""

import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import wmr_fmu

HARNESS = pathlib.Path(os.environ["WMR_HARNESS"])
SCENARIOS = pathlib.Path(os.environ["WMR_SCENARIOS"])
TEST_FMUS = pathlib.Path(os.environ["WMR_TEST_FMUS"])
SOURCE = pathlib.Path(os.environ["WMR_SOURCE"])


def test_the_package_is_the_installed_wheel_not_the_source_tree():
    here = pathlib.Path(wmr_fmu.__file__).resolve()
    assert SOURCE not in here.parents, here
    assert not any(pathlib.Path(p).resolve() == SOURCE / "python" for p in sys.path if p)
    assert "site-packages" in here.parts


def cli(tmp_path, *args):
    """`harness run` on the same scenario: its results.csv as an array."""
    out = tmp_path / "cli"
    env = dict(os.environ, WMR_FMU_DIR=str(wmr_fmu.fmus.plant().parent))
    p = subprocess.run([str(HARNESS), "run", *args, "--out", str(out), "--no-plots", "-q"],
                       capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    return np.genfromtxt(out / "results.csv", delimiter=",", names=True, deletechars="", dtype=np.float64)


def same_bits(ours, theirs):
    """Every recorded column equal bit for bit (the CLI's header carries
    units, `name [unit]`; numpy's names drop the brackets' content)."""
    assert len(ours) == len(theirs)
    cols = theirs.dtype.names
    assert len(cols) == len(ours.dtype.names), (cols, ours.dtype.names)
    for ours_name, theirs_name in zip(ours.dtype.names, cols):
        a, b = np.asarray(ours[ours_name], dtype=np.float64), theirs[theirs_name]
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), (ours_name, np.abs(a - b).max())


@pytest.mark.parametrize("name", ["example1-nn", "example1-fl", "example2-nn", "example2-fl"])
def test_simulate_equals_the_cli_bit_for_bit_on_the_builtins(tmp_path, name):
    ours = wmr_fmu.simulate(wmr_fmu.builtin(name), stop_time=3)
    theirs = cli(tmp_path, "--builtin", name, "--stop", "3")
    same_bits(ours, theirs)
    assert ours.summary["ending"] == "completed" and ours.summary["rows"] == len(ours)
    assert ours.metrics is not None and np.isfinite(ours.metrics["final_error"])
    assert ours.units["time"] == "s"


def test_simulate_equals_the_cli_on_a_model_exchange_scenario_file(tmp_path):
    path = SCENARIOS / "model-exchange" / "example1-me.toml"
    os.environ["WMR_FMU_DIR"] = str(wmr_fmu.fmus.plant().parent)
    ours = wmr_fmu.simulate(path, stop_time=2)
    same_bits(ours, cli(tmp_path, str(path), "--stop", "2"))


def test_overrides_and_a_scenario_dict(tmp_path):
    scenario = {
        "name": "plant-alone", "stop_time": 1.0, "step": 0.001, "record_interval": 0.01,
        "instance": [{"name": "plant", "fmu": str(wmr_fmu.fmus.plant()),
                      "parameters": {"tau_R": 1.0, "tau_L": 0.5}}],
    }
    r = wmr_fmu.simulate(scenario, set={"plant.tau_R": 2.0}, record=["plant.x_P", "plant.dphi_R"])
    assert r.dtype.names == ("time", "plant.x_P", "plant.dphi_R")
    assert len(r) == 101 and r["time"][-1] == 1.0
    # `set` is the parameter given in the scenario, bit for bit.
    scenario["instance"][0]["parameters"]["tau_R"] = 2.0
    given = wmr_fmu.simulate(scenario, record=["plant.x_P", "plant.dphi_R"])
    assert np.array_equal(r["plant.dphi_R"], given["plant.dphi_R"])
    scenario["instance"][0]["parameters"]["tau_R"] = 1.0
    other = wmr_fmu.simulate(scenario, record=["plant.dphi_R"])
    assert not np.array_equal(r["plant.dphi_R"], other["plant.dphi_R"])


def test_the_fmus_inside_the_wheel_run_alone_and_in_fmi3():
    for fmi in ("2.0", "3.0"):
        p = wmr_fmu.fmus.plant(fmi=fmi)
        assert p.is_file() and wmr_fmu.fmus.controller(fmi=fmi).is_file()
        r = wmr_fmu.simulate(p, stop_time=0.5)
        assert len(r) > 10 and "x_P" in " ".join(r.dtype.names)


def test_errors_are_the_package_exceptions_with_the_engines_messages(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \"bad\"\nstop_time = [\n")
    with pytest.raises(wmr_fmu.ScenarioError, match="bad.toml"):
        wmr_fmu.simulate(bad)
    with pytest.raises(wmr_fmu.ScenarioError, match="not found"):
        wmr_fmu.simulate({"name": "x", "instance": [{"name": "p", "fmu": "nope.fmu"}]})
    with pytest.raises(wmr_fmu.ScenarioError, match="no built-in scenario"):
        wmr_fmu.builtin("example9")
    not_fmu = tmp_path / "x.fmu"
    not_fmu.write_bytes(b"not a zip")
    with pytest.raises(wmr_fmu.FmuError):
        wmr_fmu.simulate(not_fmu)
    with pytest.raises(wmr_fmu.ScenarioError, match="tau_Q"):
        wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=0.1, set={"plant.tau_Q": 1})
    # A derivative that turns NaN at t = 0.5 s: the run fails, the rows
    # computed before are on the exception.
    with pytest.raises(wmr_fmu.SimulationError, match="non-finite derivative") as e:
        wmr_fmu.simulate(TEST_FMUS / "misbehaving.fmu", set={"mode": 1}, step=0.01)
    rows = e.value.result
    assert isinstance(rows, wmr_fmu.Result) and 0.3 < rows["time"][-1] < 0.5
    assert issubclass(wmr_fmu.SimulationError, wmr_fmu.WmrFmuError)
    assert issubclass(wmr_fmu.FmuError, wmr_fmu.WmrFmuError)


def test_the_fmus_messages_are_on_the_result_and_printed_only_with_debug_logging(capfd):
    quiet = wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=0.05)
    loud = wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=0.05, debug_logging=True)
    printed = capfd.readouterr().err
    assert not any("initial state" in line for line in quiet.log), quiet.log
    mine = [line for line in loud.log if line.startswith("[plant]") and "initial state" in line]
    assert len(mine) == 1, loud.log
    assert mine[0] in printed
    assert loud.tobytes() == quiet.tobytes()


def test_two_threads_run_two_simulations_at_once():
    # The GIL is released while the engine runs: the two runs overlap in
    # time (with the GIL held, the second could start only after the first).
    spans = {}

    def one(k):
        t0 = time.monotonic()
        r = wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=8)
        spans[k] = (t0, time.monotonic(), len(r))
    threads = [threading.Thread(target=one, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    (a0, a1, na), (b0, b1, nb) = spans[0], spans[1]
    assert na == nb == 801
    assert a0 < b1 and b0 < a1, spans


def test_ctrl_c_stops_after_the_running_step_with_the_rows_so_far():
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    with pytest.raises(KeyboardInterrupt) as e:
        wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=10000)
    timer.cancel()
    rows = e.value.result
    assert isinstance(rows, wmr_fmu.Result)
    assert rows.summary["ending"] == "interrupted"
    assert 0 < rows["time"][-1] < 10000 and len(rows) == rows.summary["rows"]
    # The rows are the run's up to there: the same as a run stopped there.
    again = wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=float(rows["time"][-2]))
    n = len(again)
    assert np.array_equal(np.asarray(rows[:n].tolist()), np.asarray(again.tolist()))


def test_progress_draws_without_tqdm(capsys):
    # tqdm is not in the test venv: the bar is a line on stderr, redrawn
    # every 50 ms while the run goes, its last figure the steps reached.
    r = wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=20, progress=True)
    assert len(r) == 2001
    err = capsys.readouterr().err
    assert "/20000 steps (" in err, err
