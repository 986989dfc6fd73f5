"""The Jacobi algorithm (`algorithm = "jacobi"`): after a start in
dependency order, every output is read before any input is set and every
instance steps at once, in parallel. Against a Jacobi loop of our own on
FMPy, and against libcosim's fixed-step algorithm on the exported SSP."""

import os
import pathlib
import subprocess

import numpy as np

import results
from cosim import closed_loop

SCENARIO = pathlib.Path(__file__).resolve().parents[1] / "harness" / "scenarios" / "jacobi" / "example1-nn-jacobi.toml"


def master(harness_bin, plant_fmu, tmp_path, path, name, *extra):
    out = tmp_path / name
    p = subprocess.run([str(harness_bin), "run", str(path), "--stop", "2", "--record-interval", "0.001",
                        "--no-plots", "--out", str(out), *extra], capture_output=True, text=True,
                       env={**os.environ, "WMR_FMU_DIR": str(plant_fmu.parent)})
    assert p.returncode == 0, p.stderr
    return results.read(out / "results.csv"), p.stdout + p.stderr


def test_jacobi_through_the_master_is_fmpys_jacobi_loop_bit_for_bit(harness_bin, plant_fmu, controller_fmu,
                                                                     tmp_path):
    ours, log = master(harness_bin, plant_fmu, tmp_path, SCENARIO, "jacobi")
    assert "Jacobi" in log, log
    t, theirs = closed_loop(plant_fmu, controller_fmu, 2.0, jacobi=True,
                            plant_params={"slip_profile": 1, "disturbance_profile": 1},
                            ctrl_params={"law": 0, "trajectory": 0})
    assert len(ours["time"]) == len(t) == 2001
    for name in ["plant.x_P", "plant.y_P", "controller.tau_R", "controller.tau_L", "controller.pos_error"]:
        assert np.array_equal(ours[name], theirs[name]), name
    # Not Gauss–Seidel: the torques answer the previous point's measurements.
    gs, _ = master(harness_bin, plant_fmu, tmp_path, SCENARIO.parents[1] / "example1-nn.toml", "gs")
    assert np.array_equal(ours["controller.tau_R"][:1], gs["controller.tau_R"][:1]), "the same start"
    assert not np.array_equal(ours["controller.tau_R"], gs["controller.tau_R"])
    d = np.hypot(ours["plant.x_P"] - gs["plant.x_P"], ours["plant.y_P"] - gs["plant.y_P"]).max()
    print(f"Jacobi vs Gauss-Seidel, 2 s at 1 ms: max |dP| = {d:.2e} m")


def test_bad_algorithm_is_refused(harness_bin, plant_fmu, tmp_path):
    text = SCENARIO.read_text().replace('algorithm = "jacobi"', 'algorithm = "parallel"')
    path = tmp_path / "bad.toml"
    path.write_text(text)
    p = subprocess.run([str(harness_bin), "run", str(path), "--out", str(tmp_path / "o")], capture_output=True,
                       text=True, env={**os.environ, "WMR_FMU_DIR": str(plant_fmu.parent)})
    assert p.returncode == 1 and 'algorithm "parallel" is not "gauss_seidel" or "jacobi"' in p.stderr, p.stderr


def test_libcosim_runs_the_exported_jacobi_scenario_as_the_master_does(harness_bin, plant_fmu, tmp_path):
    """libcosim's fixed-step algorithm steps every slave, then transfers
    every connection: Jacobi. On the SSP the master exports from the Jacobi
    scenario the two agree to round-off over 10 s (the Gauss–Seidel run
    differs from libcosim by millimetres, tests/test_libcosim.py); the start
    does not differ either (the first torques are equal: both begin from
    consistent initial values)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    env = {**os.environ, "WMR_FMU_DIR": str(plant_fmu.parent)}
    ssp = tmp_path / "jacobi.ssp"
    p = subprocess.run([str(harness_bin), "-q", "export-ssp", str(SCENARIO), "--out", str(ssp)],
                       capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    p = subprocess.run([str(harness_bin), "-q", "run", str(ssp), "--out", str(tmp_path / "m"), "--no-plots",
                        "--stop", "10", "--record-interval", "0.001"], capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    ours = results.read(tmp_path / "m" / "results.csv")
    ex = CosimExecution.from_ssp_file(str(ssp))
    ci, pi = (ex.slave_index_from_instance_name(n) for n in ("controller", "plant"))
    vc = {v.name.decode(): v.reference for v in ex.slave_variables(ci)}
    vp = {v.name.decode(): v.reference for v in ex.slave_variables(pi)}
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    x, tau = [], []
    for _ in range(10000):
        ex.step(1)
        x.append(obs.last_real_values(pi, [vp["x_P"]])[0])
        tau.append(obs.last_real_values(ci, [vc["tau_R"]])[0])
    dx = np.abs(np.array(x) - ours["plant.x_P"][1:10001]).max()
    dtau = np.abs(np.array(tau) - ours["controller.tau_R"][1:10001])
    print(f"Jacobi: master vs libcosim over 10 s: max |dx_P| = {dx:.1e} m, max |dtau_R| = {dtau.max():.1e} N.m")
    assert dx < 1e-9 and dtau.max() < 1e-6
    assert dtau[0] == 0.0
    from conftest import readme_states
    readme_states(f"agree to {dx:.0e} m")


def test_an_fmu_instantiable_once_per_process_gets_one_instance_and_the_masters_thread(harness_bin, tmp_path):
    """canBeInstantiatedOnlyOncePerProcess: a second instance would share
    the FMU's globals, so it is refused; under Jacobi the one instance steps
    on the master's thread."""
    import zipfile
    import types_fmus
    normal = types_fmus.build("loopgain3", tmp_path / "normal")
    once = tmp_path / "once.fmu"
    with zipfile.ZipFile(normal) as zin, zipfile.ZipFile(once, "w") as zout:
        for item in zin.namelist():
            data = zin.read(item)
            if item == "modelDescription.xml":
                data = data.replace(b'<CoSimulation modelIdentifier="loopgain3"',
                                    b'<CoSimulation modelIdentifier="loopgain3" '
                                    b'canBeInstantiatedOnlyOncePerProcess="true"')
            zout.writestr(item, data)

    def scenario(name, second):
        path = tmp_path / f"{name}.toml"
        path.write_text(f'name = "{name}"\nstop_time = 0.1\nstep = 0.01\nalgorithm = "jacobi"\n'
                        f'[[instance]]\nname = "g1"\nfmu = "{once}"\n'
                        f'[[instance]]\nname = "g2"\nfmu = "{second}"\n')
        return subprocess.run([str(harness_bin), "run", str(path), "--out", str(tmp_path / name), "--no-plots"],
                              capture_output=True, text=True)

    p = scenario("two", once)
    assert p.returncode == 1, p.stderr
    assert ("instances g1 and g2 both use the FMU loopgain3, which can be instantiated only once per process"
            in p.stderr), p.stderr
    # Another FMU beside it (the same model from another file counts as the
    # same FMU: it is refused too).
    assert scenario("copy", normal).returncode == 1
    p = scenario("one", types_fmus.build("statespace3", tmp_path / "other"))
    assert p.returncode == 0, p.stderr
    assert ("2 Co-Simulation instances step at once on" in p.stderr + p.stdout and
            "(g1 on the master's thread: its FMU can be instantiated only once per process)" in p.stderr + p.stdout), \
        p.stderr + p.stdout
