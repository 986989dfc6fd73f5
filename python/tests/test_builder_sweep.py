"""The scenario builder (to_toml, to_ssp) and the in-process sweep."""

import os
import pathlib
import subprocess
import zipfile

import numpy as np
import pytest

import wmr_fmu

HARNESS = pathlib.Path(os.environ["WMR_HARNESS"])


def loop(stop_time=2.0, law=0):
    s = wmr_fmu.Scenario("loop", stop_time=stop_time, step=0.001, record_interval=0.01, auto_connect=True)
    s.add("plant", wmr_fmu.fmus.plant(), slip_profile=1, disturbance_profile=1)
    s.add("controller", wmr_fmu.fmus.controller(), law=law, trajectory=0)
    return s.metrics("controller.pos_error", ["controller.tau_R", "controller.tau_L"],
                     ["controller.W_norm", "controller.V_norm"])


def same(a, b):
    assert a.dtype.names == b.dtype.names and len(a) == len(b)
    for n in a.dtype.names:
        assert np.array_equal(np.asarray(a[n], float).view(np.uint64), np.asarray(b[n], float).view(np.uint64)), n


def test_the_builder_is_the_builtin_and_its_toml_and_ssp_run_the_same(tmp_path):
    # Built by hand, Example 1 equals the built-in (which records the same
    # outputs: every output of both).
    ours = wmr_fmu.simulate(loop())
    same(ours, wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=2.0))
    toml = loop().to_toml(tmp_path / "loop.toml")
    assert 'name = "loop"' in toml and (tmp_path / "loop.toml").read_text() == toml
    same(ours, wmr_fmu.simulate(tmp_path / "loop.toml"))
    # The CLI reads the file the builder wrote.
    out = tmp_path / "cli"
    p = subprocess.run([str(HARNESS), "run", str(tmp_path / "loop.toml"), "--out", str(out), "--no-plots", "-q"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    ssp = loop().to_ssp(tmp_path / "loop.ssp")
    assert {"SystemStructure.ssd", "resources/wmr_plant.fmu"} <= set(zipfile.ZipFile(ssp).namelist())
    same(ours, wmr_fmu.simulate(ssp))


def test_connections_with_gains_and_set_and_the_solver():
    s = wmr_fmu.Scenario("me", stop_time=1.0, step=0.01)
    s.add("plant", wmr_fmu.fmus.plant(), interface="me")
    s.set("plant.tau_R", 2.0).solver("tsit45", rtol=1e-9)
    r = wmr_fmu.simulate(s, record=["plant.dphi_R"])
    assert r["plant.dphi_R"][-1] != 0
    with pytest.raises(wmr_fmu.ScenarioError, match="no instance 'robot'"):
        s.set("robot.tau_R", 1.0)
    t = wmr_fmu.Scenario("g").add("a", wmr_fmu.fmus.plant()).connect("a.x_P", "a.tau_R", gain=2.0)
    assert 'gain = 2.0' in t.to_toml()


def test_the_sweep_runs_in_process_and_equals_single_runs():
    grid = {"controller.law": [0, 1], "plant.slip_scale": [0.0, 1.5]}
    rows = wmr_fmu.sweep(wmr_fmu.builtin("example1-nn"), grid, workers=2, stop_time=2.0)
    assert rows.dtype.names[:2] == ("controller.law", "plant.slip_scale")
    assert len(rows) == 4 and all(e == "" for e in rows["error"])
    # The first key varies slowest; each row's metrics are its single run's.
    assert list(rows["controller.law"]) == [0, 0, 1, 1]
    for row in rows:
        law, scale = int(row["controller.law"]), float(row["plant.slip_scale"])
        single = wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=2.0,
                                  set={"controller.law": law, "plant.slip_scale": scale})
        assert row["final_error"] == single.metrics["final_error"], (law, scale)
        assert row["max_abs_torque"] == single.metrics["max_abs_torque"]
    # Every grid value is checked before the first run: a bad one is an
    # error naming it, not a sweep of failed runs.
    with pytest.raises(wmr_fmu.ScenarioError, match="plant.slip_scale = abc"):
        wmr_fmu.sweep(loop(), {"plant.slip_scale": [1.0, "abc"]}, stop_time=0.5)
    with pytest.raises(wmr_fmu.ScenarioError, match="nope"):
        wmr_fmu.sweep(loop(), {"plant.nope": [1.0]})
