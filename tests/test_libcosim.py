"""libcosim (libcosimpy) runs the SSP that the Rust master exports, with
its own fixed-step algorithm, and our FMUs load as libcosim local slaves.

libcosim's fixed-step algorithm steps every slave and then transfers all
connections (a Jacobi exchange): the torques the plant holds over
[t_k, t_k+1] were read from the controller before it received the
measurements of t_k, i.e. one 1 ms step late, while the Rust master's
Gauss–Seidel order gives the controller the measurements of t_k first. The
trajectories therefore differ by the effect of a 1 ms delay in the loop: a
few millimetres in the first seconds, below 2 mm after 5 s. The tolerances
below are those, with margin."""

import subprocess

import numpy as np
import pytest
from libcosimpy.CosimEnums import CosimVariableType
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave

import results
from conftest import readme_states

log_output_level(CosimLogLevel.WARNING)

MAX_DIFF_M = 8e-3
MAX_DIFF_AFTER_5S_M = 2e-3
FINAL_ERROR_REL = 0.10
# What libcosim passes over an SSP connection with ssc:UnitConversion m -> mm
# (measured: 1, it ignores the conversion, although the SSD defines both
# units in ssd:Units; 1000 would be the converted value).
LIBCOSIM_UNIT_CONVERSION_RATIO = 1.0


def export(harness_bin, tmp_path, builtin):
    ssp = tmp_path / f"{builtin}.ssp"
    p = subprocess.run([str(harness_bin), "-q", "export-ssp", "--builtin", builtin, "--out", str(ssp)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    out = tmp_path / "master"
    # Every step recorded (the SSP carries the built-in's 0.01 s interval).
    p = subprocess.run([str(harness_bin), "-q", "run", str(ssp), "--out", str(out), "--no-plots",
                        "--record-interval", "0.001"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return ssp, results.read(out / "results.csv")


def variables(ex, index):
    return {v.name.decode(): v.reference for v in ex.slave_variables(index)}


BUILTINS = ["example1-nn", "example1-fl", "example2-nn", "example2-fl"]


def compare(harness_bin, tmp_path, builtin):
    """libcosim's run of the exported SSP against the master's: the largest
    difference of pos_error, the largest after 5 s, and the final errors."""
    ssp, master = export(harness_bin, tmp_path, builtin)
    ex = CosimExecution.from_ssp_file(str(ssp))  # step size from the SSD's osp annotation
    assert ex.num_slaves() == 2
    ci = ex.slave_index_from_instance_name("controller")
    vr = variables(ex, ci)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    t, err = [], []
    for k in range(1, 40001):
        ex.step(1)
        if k % 10 == 0:
            t.append(k * 1e-3)
            err.append(obs.last_real_values(ci, [vr["pos_error"]])[0])
    t, err = np.array(t), np.array(err)
    ref = master["controller.pos_error"][np.rint(t / 1e-3).astype(int)]
    d = np.abs(err - ref)
    last5 = t >= 35.0
    final_lc, final_m = err[last5].mean(), ref[last5].mean()
    print(f"{builtin}: max |difference| {d.max():.2e} m, after 5 s {d[t > 5].max():.2e} m; "
          f"final error libcosim {final_lc:.4f} m, master {final_m:.4f} m")
    return d.max(), d[t > 5].max(), abs(final_lc - final_m) / final_m


@pytest.fixture(scope="module")
def measured(harness_bin, tmp_path_factory):
    return {b: compare(harness_bin, tmp_path_factory.mktemp(b), b) for b in BUILTINS}


@pytest.mark.parametrize("builtin", BUILTINS)
def test_libcosim_runs_the_exported_ssp_close_to_the_master(measured, builtin):
    d_max, d_after_5s, final_rel = measured[builtin]
    assert d_max < MAX_DIFF_M
    assert d_after_5s < MAX_DIFF_AFTER_5S_M
    assert final_rel <= FINAL_ERROR_REL


def test_readme_states_the_libcosim_figures_measured(measured):
    d_max = max(m[0] for m in measured.values())
    d_after = max(m[1] for m in measured.values())
    rel = max(m[2] for m in measured.values())
    readme_states(f"the tracking errors differ by at most {d_max * 1e3:.1f} mm "
                  f"(below {np.ceil(d_after * 1e3):.0f} mm after 5 s) and the final errors by "
                  f"{rel * 100:.0f} %")
    readme_states(f"it allows {MAX_DIFF_M * 1e3:.0f} mm, {MAX_DIFF_AFTER_5S_M * 1e3:.0f} mm and "
                  f"{FINAL_ERROR_REL * 100:.0f} %")


def test_our_fmus_load_as_libcosim_local_slaves(plant_fmu, controller_fmu):
    ex = CosimExecution.from_step_size(step_size=1_000_000)  # ns
    slaves = {}
    for name, fmu in [("plant", plant_fmu), ("controller", controller_fmu)]:
        s = CosimLocalSlave(fmu_path=str(fmu), instance_name=name)
        # libcosimpy returns a NULL slave silently when loading fails, and
        # add_local_slave would then crash: check before use.
        assert s.ptr() is not None and bool(s.ptr()), f"{name}: libcosim could not load {fmu}"
        slaves[name] = ex.add_local_slave(s)
    p, c = variables(ex, slaves["plant"]), variables(ex, slaves["controller"])
    for n in ["x_M", "y_M", "theta", "dx_M", "dy_M", "dtheta", "dphi_R", "dphi_L"]:
        ex.connect_real_variables(slaves["plant"], p[n], slaves["controller"], c[n])
    for n in ["tau_R", "tau_L"]:
        ex.connect_real_variables(slaves["controller"], c[n], slaves["plant"], p[n])
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ex.step(5000)
    e = obs.last_real_values(slaves["controller"], [c["pos_error"]])[0]
    print(f"libcosim, our FMUs, 5 s of Example 1 (NN): pos_error {e:.4f} m")
    # Measured 0.0098 m (the NN law tracking; FL would be about 0.15 m).
    assert np.isfinite(e) and e < 0.03, e


def export_and_run(harness_bin, tmp_path, name, text):
    """Write scenario `text`, export it as `name`.ssp and run that SSP
    through the master; (the .ssp, the master's results)."""
    scenario = tmp_path / f"{name}.toml"
    scenario.write_text(text)
    ssp = tmp_path / f"{name}.ssp"
    p = subprocess.run([str(harness_bin), "-q", "export-ssp", str(scenario), "--out", str(ssp)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return ssp, run_ssp(harness_bin, tmp_path / f"{name}-master", ssp)


def run_ssp(harness_bin, out, ssp):
    p = subprocess.run([str(harness_bin), "-q", "run", str(ssp), "--out", str(out), "--no-plots"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return results.read(out / "results.csv")


def test_libcosim_applies_the_exported_linear_transformation_as_the_master_does(harness_bin, plant_fmu,
                                                                                controller_fmu, tmp_path):
    # An open chain (the plant driven by constant torques, its x_M scaled
    # into the controller's input): no loop, so libcosim's Jacobi order and
    # the master's Gauss–Seidel order see the same values, one step apart
    # in libcosim (it transfers after stepping).
    ssp, master = export_and_run(harness_bin, tmp_path, "scaled",
        'name = "scaled"\nstop_time = 1.0\nstep = 0.001\n'
        'connections = [{ from = "plant.x_M", to = "controller.x_M", gain = 2.0, offset = 0.5 }]\n'
        'record = ["plant.x_M", "controller.x_M"]\n'
        f'[[instance]]\nname = "plant"\nfmu = "{plant_fmu}"\nparameters = {{ tau_R = 6.0, tau_L = 5.0 }}\n'
        f'[[instance]]\nname = "controller"\nfmu = "{controller_fmu}"\n')
    np.testing.assert_array_equal(master["controller.x_M"], 2.0 * master["plant.x_M"] + 0.5)
    assert np.ptp(master["plant.x_M"]) > 0.05
    ex = CosimExecution.from_ssp_file(str(ssp))
    pi, ci = ex.slave_index_from_instance_name("plant"), ex.slave_index_from_instance_name("controller")
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    before = master["plant.x_M"][0]
    for k in range(1, 1001):
        ex.step(1)
        x_plant = obs.last_real_values(pi, [variables(ex, pi)["x_M"]])[0]
        x_ctrl = obs.last_real_values(ci, [variables(ex, ci)["x_M"]])[0]
        # libcosim's plant is the master's to round-off (its step times
        # differ in the last bits), and its transfer applies the same
        # factor and offset — to the value of the step before, as
        # libcosim's inputs lag one step (see above).
        assert x_plant == pytest.approx(master["plant.x_M"][k], rel=1e-12), k
        assert x_ctrl == 2.0 * before + 0.5, (k, x_ctrl, before)
        before = x_plant


def controller_in_millimetres(controller_fmu, path):
    """A copy of the controller whose description says its x_M input is in
    mm (UnitDefinitions: mm = 0.001 m): the same binary, another unit."""
    import zipfile
    with zipfile.ZipFile(controller_fmu) as src, zipfile.ZipFile(path, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                text = text.replace('<Unit name="m">', '<Unit name="mm">\n      <BaseUnit m="1" factor="0.001"/>\n'
                                    '    </Unit>\n    <Unit name="m">', 1)
                head, sep, rest = text.partition('<ScalarVariable name="x_M"')
                rest = rest.replace('<Real unit="m"', '<Real unit="mm"', 1)
                data = (head + sep + rest).encode()
            dst.writestr(item, data)
    return path


def test_a_unit_conversion_on_a_connection_and_what_libcosim_does_with_it(harness_bin, plant_fmu, controller_fmu,
                                                                           tmp_path):
    ctrl = controller_in_millimetres(controller_fmu, tmp_path / "wmr_controller_mm.fmu")
    ssp, master = export_and_run(harness_bin, tmp_path, "mm",
        'name = "mm"\nstop_time = 0.5\nstep = 0.001\n'
        'connections = [{ from = "plant.x_M", to = "controller.x_M", convert_units = true }]\n'
        'record = ["plant.x_M", "controller.x_M"]\n'
        f'[[instance]]\nname = "plant"\nfmu = "{plant_fmu}"\nparameters = {{ tau_R = 6.0, tau_L = 5.0 }}\n'
        f'[[instance]]\nname = "controller"\nfmu = "{ctrl}"\n')
    # m -> mm: the value times 1000 (1/0.001, one rounding).
    np.testing.assert_array_equal(master["controller.x_M"], master["plant.x_M"] * (1.0 / 0.001))
    ex = CosimExecution.from_ssp_file(str(ssp))
    pi, ci = ex.slave_index_from_instance_name("plant"), ex.slave_index_from_instance_name("controller")
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    before = master["plant.x_M"][0]
    ratios = []
    for _ in range(100):
        ex.step(1)
        x_ctrl = obs.last_real_values(ci, [variables(ex, ci)["x_M"]])[0]
        ratios.append(x_ctrl / before)
        before = obs.last_real_values(pi, [variables(ex, pi)["x_M"]])[0]
    print(f"libcosim's controller.x_M / plant.x_M over a unit-converted connection: {min(ratios)} … {max(ratios)}")
    # libcosim (libcosimpy's) passes the raw value: a unit-converted SSP is
    # 1000 times off there; README says so. Should it start converting,
    # this fails and the README's sentence is to be changed with it.
    assert np.allclose(ratios, LIBCOSIM_UNIT_CONVERSION_RATIO, rtol=1e-12), ratios[:3]


def test_an_external_ssv_parameter_set_runs_the_same_here_and_in_libcosim(harness_bin, plant_fmu, tmp_path):
    """The plant's values moved from the SSD into resources/plant.ssv (a
    ssd:ParameterBinding with source=): both masters read them."""
    import re
    import zipfile
    inline, from_inline = export_and_run(harness_bin, tmp_path, "inline",
        'name = "ssv"\nstop_time = 0.5\nstep = 0.001\nrecord = ["plant.x_M"]\n'
        f'[[instance]]\nname = "plant"\nfmu = "{plant_fmu}"\nparameters = {{ tau_R = 6.0, tau_L = 5.0 }}\n')
    external = tmp_path / "external.ssp"
    with zipfile.ZipFile(inline) as src, zipfile.ZipFile(external, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                ssd = data.decode()
                m = re.search(r"<ssd:ParameterBinding>\s*<ssd:ParameterValues>\s*(<ssv:ParameterSet.*?</ssv:ParameterSet>)"
                              r"\s*</ssd:ParameterValues>\s*</ssd:ParameterBinding>", ssd, re.S)
                assert m, ssd
                ssv = m.group(1).replace("<ssv:ParameterSet ", '<ssv:ParameterSet xmlns:ssv='
                                         '"http://ssp-standard.org/SSP1/SystemStructureParameterValues" ', 1)
                dst.writestr("resources/plant.ssv", '<?xml version="1.0" encoding="UTF-8"?>\n' + ssv + "\n")
                data = (ssd[:m.start()] + '<ssd:ParameterBinding source="resources/plant.ssv"/>'
                        + ssd[m.end():]).encode()
            dst.writestr(item, data)
    runs = {"inline": from_inline["plant.x_M"],
            "external": run_ssp(harness_bin, tmp_path / "external", external)["plant.x_M"]}
    np.testing.assert_array_equal(runs["external"], runs["inline"])
    assert np.ptp(runs["inline"]) > 0.05
    ex = CosimExecution.from_ssp_file(str(external))
    pi = ex.slave_index_from_instance_name("plant")
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    for k in range(1, 501):
        ex.step(1)
        x = obs.last_real_values(pi, [variables(ex, pi)["x_M"]])[0]
        assert x == pytest.approx(runs["inline"][k], rel=1e-12), k
