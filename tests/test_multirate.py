"""Multi-rate Co-Simulation: an instance with `step_multiple = m` steps
every m base steps over m·h (libcosim's decimation factor), its inputs held
between its steps, its outputs those at the end of its last step."""

import subprocess
import zipfile

import numpy as np
import pytest

import types_fmus
from test_fmi3_types import columns


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("multirate")
    return {n: types_fmus.build(n, d) for n in ("statespace3", "loopgain3")}


def run(harness_bin, scenario, out, ok=True):
    p = subprocess.run([str(harness_bin), "run", str(scenario), "--out", str(out), "--no-plots"],
                       capture_output=True, text=True)
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def scenario(tmp_path, name, step, ss, multiple=None, extra=""):
    m = f"step_multiple = {multiple}\n" if multiple else ""
    text = (f'name = "{name}"\nstop_time = 2.0\nstep = {step}\n'
            f'[[instance]]\nname = "ss"\nfmu = "{ss}"\nparameters = {{ u = 0.3 }}\n{m}{extra}')
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def test_an_instance_stepping_every_fifth_base_step_is_the_run_at_five_times_the_step(harness_bin, fmus, tmp_path):
    ss = fmus["statespace3"]
    run(harness_bin, scenario(tmp_path, "fine", 0.01, ss, multiple=5), tmp_path / "fine")
    run(harness_bin, scenario(tmp_path, "coarse", 0.05, ss), tmp_path / "coarse")
    fine, coarse = columns(tmp_path / "fine" / "results.csv"), columns(tmp_path / "coarse" / "results.csv")
    assert len(fine["time"]) == 201 and len(coarse["time"]) == 41
    x = np.array([float(v) for v in fine["ss.x[1]"]])
    xc = np.array([float(v) for v in coarse["ss.x[1]"]])
    # At its own points, bit for bit; in between, its outputs hold the
    # values at the end of its last step (it is ahead of the base grid).
    assert np.array_equal(x[::5], xc)
    held = x.reshape(-1)[1:].reshape(40, 5)
    assert np.all(held == held[:, :1]), "outputs constant between its steps"
    assert np.array_equal(held[:, 0], xc[1:])
    assert np.ptp(x) > 0.1, "it moves (u is not its equilibrium)"


def test_a_multiple_that_does_not_divide_the_run_ends_with_a_shorter_step(harness_bin, fmus, tmp_path):
    ss = fmus["statespace3"]
    run(harness_bin, scenario(tmp_path, "m7", 0.01, ss, multiple=7), tmp_path / "m7")
    r = columns(tmp_path / "m7" / "results.csv")
    assert len(r["time"]) == 201
    # 200 = 28·7 + 4: the last step of its own, from t = 1.96, is 4 base
    # steps long and reaches the stop time: the rows after 1.96 hold x(2).
    x = np.array([float(v) for v in r["ss.x[1]"]])
    assert x[196] != x[197] and len(set(x[197:])) == 1
    assert x[189] != x[190] and len(set(x[190:196])) == 1, "7 base steps each before"


@pytest.mark.parametrize("multiple, edit, needle", [
    ("0", None, "step_multiple must be a whole number of base steps, at least 1"),
    ("3", b'canHandleVariableCommunicationStepSize="true"',
     "with step_multiple = 3 its last step is shorter (200 base steps are not a multiple of 3)"),
    ("2", "me", "step_multiple applies to Co-Simulation instances"),
])
def test_bad_step_multiples_are_refused(harness_bin, fmus, tmp_path, multiple, edit, needle):
    ss = fmus["statespace3"]
    extra = ""
    if isinstance(edit, bytes):
        fixed = tmp_path / "fixed.fmu"
        with zipfile.ZipFile(ss) as zin, zipfile.ZipFile(fixed, "w") as zout:
            for item in zin.namelist():
                data = zin.read(item)
                if item == "modelDescription.xml":
                    data = data.replace(edit, b'canHandleVariableCommunicationStepSize="false"')
                zout.writestr(item, data)
        ss = fixed
    elif edit == "me":
        extra = 'interface = "me"\n'
    p = run(harness_bin, scenario(tmp_path, "bad", 0.01, ss, multiple=multiple, extra=extra), tmp_path / "o",
            ok=False)
    assert p.returncode == 1 and needle in p.stderr, p.stderr


def test_the_paper_loop_with_the_controller_at_5_ms_tracks_and_holds_its_torques(harness_bin, plant_fmu, tmp_path):
    import os
    import pathlib
    import results
    path = pathlib.Path(__file__).resolve().parents[1] / "harness" / "scenarios" / "multirate" / \
        "example1-nn-controller-5ms.toml"
    p = subprocess.run([str(harness_bin), "run", str(path), "--stop", "10", "--no-plots", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, env={**os.environ, "WMR_FMU_DIR": str(plant_fmu.parent)})
    assert p.returncode == 0, p.stderr
    r = results.read(tmp_path / "o" / "results.csv")
    tau = r["controller.tau_R"]
    assert len(tau) == 10001
    # Between the controller's steps nothing reaches it: its inputs hold,
    # so the rows 5j+1 … 5j+4 read the same torques (row 5j reads them
    # after its inputs are set anew, before its step).
    blocks = tau[:-1].reshape(-1, 5)
    assert np.all(blocks[:, 1:] == blocks[:, 1:2])
    assert np.count_nonzero(np.diff(blocks[:, 1])) > 1000
    # The plant at 1 ms still moves between them, and the robot tracks.
    assert np.count_nonzero(np.diff(r["plant.x_P"][1:6])) == 4
    e = r["controller.pos_error"]
    print(f"controller at 5 ms: max error after 5 s {e[r['time'] > 5].max():.4f} m")
    assert e[r["time"] > 5].max() < 0.1
    from conftest import readme_states
    readme_states(f"it tracks: {e[r['time'] > 5].max():.3f} m after 5 s")
