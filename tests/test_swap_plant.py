"""A third-party plant swapped in: a unicycle written in Python with
pythonfmu (tests/thirdparty/Unicycle.py), other variable names, driven by our
controller through FMPy and through the Rust master with a name-mapping
scenario (tests/thirdparty/swap-unicycle.toml)."""

import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig

import numpy as np
import pytest

import results
from cosim import closed_loop

HERE = pathlib.Path(__file__).parent
NAMES = dict(x_M="pos_x", y_M="pos_y", theta="yaw", dx_M="vel_x", dy_M="vel_y", dtheta="yaw_rate",
             dphi_R="w_right", dphi_L="w_left", tau_R="torque_right", tau_L="torque_left")


@pytest.fixture(scope="module")
def unicycle_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("unicycle")
    p = subprocess.run([os.path.join(os.path.dirname(sys.executable), "pythonfmu"), "build",
                        "-f", str(HERE / "thirdparty" / "Unicycle.py"),
                        str(HERE / "thirdparty" / "unicycle_model.py"), "-d", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    assert (out / "Unicycle.fmu").is_file()
    shutil.copy(HERE / "thirdparty" / "swap-unicycle.toml", out / "swap-unicycle.toml")
    return out


def python_host_environment():
    """What a non-Python host needs to run a pythonfmu FMU: libpython
    preloaded (the FMU resolves Python's symbols from the process) and a
    module path that holds the pythonfmu package."""
    libpython = pathlib.Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    assert libpython.is_file(), f"{libpython}: this Python has no shared libpython"
    env = dict(os.environ)
    env["LD_PRELOAD"] = str(libpython)
    env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
    return env


def test_fmpy_runs_our_controller_on_the_unicycle(unicycle_dir, controller_fmu):
    t, out = closed_loop(unicycle_dir / "Unicycle.fmu", controller_fmu, 20.0,
                         ctrl_params={"law": 0, "trajectory": 0}, plant_names=NAMES, plant_instance="robot")
    e = out["controller.pos_error"]
    print(f"FMPy: NN on the unicycle, max error after 10 s {e[t > 10].max():.5f} m")
    assert e[t > 10].max() < 0.1


def master_and_fmpy_agree(scenario, out, plant_fmu, controller_fmu, harness_bin):
    """Run the mapped scenario through the master (libpython preloaded) and
    the same loop through FMPy: the robot tracks, and the two agree to 1e-9."""
    env = python_host_environment()
    env["WMR_FMU_DIR"] = str(controller_fmu.parent)
    p = subprocess.run([str(harness_bin), "-q", "run", str(scenario), "--out", str(out), "--no-plots"],
                       capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    m = results.read(out / "results.csv")
    after = m["time"] > 10
    print(f"master: NN on {plant_fmu.name}, max error after 10 s {m['controller.pos_error'][after].max():.5f} m")
    assert m["controller.pos_error"][after].max() < 0.1
    t, fmpy = closed_loop(plant_fmu, controller_fmu, 20.0,
                          ctrl_params={"law": 0, "trajectory": 0}, plant_names=NAMES, plant_instance="robot")
    for col in ["robot.pos_x", "robot.yaw", "controller.tau_R", "controller.pos_error"]:
        assert np.max(np.abs(m[col] - fmpy[col])) <= 1e-9, col


def test_rust_master_runs_the_mapped_scenario_and_agrees_with_fmpy(unicycle_dir, controller_fmu, harness_bin):
    master_and_fmpy_agree(unicycle_dir / "swap-unicycle.toml", unicycle_dir / "master",
                          unicycle_dir / "Unicycle.fmu", controller_fmu, harness_bin)


def test_without_libpython_the_master_says_what_to_do(unicycle_dir, harness_bin, controller_fmu):
    env = dict(os.environ, WMR_FMU_DIR=str(controller_fmu.parent))
    env.pop("LD_PRELOAD", None)
    p = subprocess.run([str(harness_bin), "run", str(unicycle_dir / "swap-unicycle.toml"), "--out",
                        str(unicycle_dir / "nopy")], capture_output=True, text=True, env=env)
    assert p.returncode == 1
    assert "hint: the FMU expects a Python interpreter" in p.stderr, p.stderr


def test_without_direct_feedthrough_false_the_declared_loop_is_solved(unicycle_dir, controller_fmu, harness_bin):
    # pythonfmu declares no dependencies: FMI reads every output as
    # depending on every input, a loop with the controller's feedthrough.
    # The master solves it (the substitution step after the first guess is
    # the fixed point: the plant's outputs do not really depend on the
    # torques) and the run equals the declared one.
    text = (unicycle_dir / "swap-unicycle.toml").read_text().replace("direct_feedthrough = false\n", "")
    assert "\ndirect_feedthrough" not in text
    (unicycle_dir / "swap-loop.toml").write_text(text)
    env = python_host_environment()
    env["WMR_FMU_DIR"] = str(controller_fmu.parent)
    out = {}
    for name in ["swap-unicycle", "swap-loop"]:
        p = subprocess.run([str(harness_bin), "run", str(unicycle_dir / f"{name}.toml"), "--stop", "2",
                            "--out", str(unicycle_dir / f"short-{name}"), "--no-plots"],
                           capture_output=True, text=True, env=env)
        assert p.returncode == 0, p.stderr
        out[name] = (results.read(unicycle_dir / f"short-{name}" / "results.csv"), p.stdout + p.stderr)
    log = out["swap-loop"][1]
    assert "algebraic loop" in log and "2.00 evaluations per exchange on average" in log, log
    a, b = out["swap-unicycle"][0], out["swap-loop"][0]
    for col in ["robot.pos_x", "robot.yaw", "controller.tau_R", "controller.pos_error"]:
        assert np.max(np.abs(a[col] - b[col])) <= 1e-12, col
