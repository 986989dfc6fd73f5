"""The FMI 3.0 FMUs (`target/fmu/fmi3/`), the same binaries as the FMI 2.0
ones behind the FMI 3.0 functions and descriptions from the same tables:
FMPy validates them; FMI 3.0 Co-Simulation through FMPy's FMU3Slave gives
the FMI 2.0 results bit for bit for all four built-in examples; FMI 3.0
Model Exchange matches FMI 2.0 Model Exchange to solver tolerance; the
FMI 3.0-only functions answer as the description says."""

import ctypes
import math
import os
import subprocess
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_size_t, c_uint8, c_uint32, c_void_p

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

import results
from conftest import readme_states
from cosim import closed_loop
from test_other_tools import BUILTINS, VENV_BIN




def test_fmpy_validates_both_fmi3_fmus(plant_fmu3, controller_fmu3):
    for fmu in (plant_fmu3, controller_fmu3):
        assert validate_fmu(str(fmu)) == []
        md = read_model_description(str(fmu))
        assert md.fmiVersion == "3.0" and md.modelExchange and md.coSimulation


@pytest.mark.parametrize("builtin", sorted(BUILTINS))
def test_fmi3_cosimulation_is_bit_identical_to_fmi2(plant_fmu, controller_fmu, plant_fmu3, controller_fmu3,
                                                     builtin):
    stop = 40.0
    t2, r2 = closed_loop(plant_fmu, controller_fmu, stop, ctrl_params=BUILTINS[builtin])
    t3, r3 = closed_loop(plant_fmu3, controller_fmu3, stop, ctrl_params=BUILTINS[builtin])
    assert np.array_equal(t2, t3)
    assert set(r2) == set(r3)
    for name in r2:
        assert np.array_equal(r2[name].view(np.uint64), r3[name].view(np.uint64)), name
    print(f"{builtin}: {len(r2)} outputs x {len(t2)} rows, FMI 3.0 == FMI 2.0 bit for bit")


def test_structural_n_hidden_in_fmi3_cosimulation_is_n_hidden_in_fmi2(plant_fmu, controller_fmu, plant_fmu3,
                                                                      controller_fmu3):
    """n_hidden = 20 set in FMI 3.0 Configuration Mode (n_sigma follows) runs
    the same network as the FMI 2.0 parameter: bit-identical outputs."""
    params = {"law": 0, "trajectory": 0, "n_hidden": 20}
    t2, r2 = closed_loop(plant_fmu, controller_fmu, 5.0, ctrl_params=params)
    t3, r3 = closed_loop(plant_fmu3, controller_fmu3, 5.0, ctrl_params=params)
    t10, r10 = closed_loop(plant_fmu3, controller_fmu3, 5.0, ctrl_params={"law": 0, "trajectory": 0})
    for name in r2:
        assert np.array_equal(r2[name].view(np.uint64), r3[name].view(np.uint64)), name
    # ... and a different network from the default one.
    assert not np.array_equal(r3["controller.tau_R"], r10["controller.tau_R"])


def test_fmi3_model_exchange_matches_fmi2_model_exchange(plant_fmu, plant_fmu3):
    kw = dict(fmi_type="ModelExchange", stop_time=6.0, relative_tolerance=1e-10, output_interval=0.01,
              start_values={"tau_R": 6.0, "tau_L": 5.0}, output=["x_P", "y_P", "slip_lat"])
    r2, r3 = simulate_fmu(str(plant_fmu), **kw), simulate_fmu(str(plant_fmu3), **kw)
    assert np.array_equal(r2["time"], r3["time"])
    d = np.max(np.hypot(r2["x_P"] - r3["x_P"], r2["y_P"] - r3["y_P"]))
    print(f"plant ME: FMI 3.0 vs FMI 2.0 (CVode, rtol 1e-10): max |dP| = {d:.2e} m")
    assert d < 1e-7
    assert len(np.flatnonzero(r3["time"] == 2.0)) == 2


class Raw:
    """The FMI 3.0 functions through ctypes, for what FMPy does not wrap."""

    def __init__(self, fmu):
        self.md = read_model_description(str(fmu))
        self.dll = ctypes.CDLL(os.path.join(extract(str(fmu)), "binaries", "x86_64-linux",
                                            f"{self.md.coSimulation.modelIdentifier}.so"))
        self.messages = []
        LOG = ctypes.CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)
        self.log = LOG(lambda env, status, cat, msg: self.messages.append(msg.decode()))
        f = self.dll.fmi3InstantiateCoSimulation
        f.restype = c_void_p
        f.argtypes = [c_char_p, c_char_p, c_char_p, c_uint8, c_uint8, c_uint8, c_uint8, c_void_p, c_size_t,
                      c_void_p, LOG, c_void_p]
        self.instantiate_cs = f

    def cs(self, token=None, event_mode=0):
        token = (token or self.md.guid).encode()
        return self.instantiate_cs(b"raw", token, None, 0, 1, event_mode, 0, None, 0, None, self.log, None)


def test_variable_dependencies_are_the_model_structure(controller_fmu3, plant_fmu3):
    for fmu in (plant_fmu3, controller_fmu3):
        raw = Raw(fmu)
        c = raw.cs()
        assert c
        n_of = raw.dll.fmi3GetNumberOfVariableDependencies
        n_of.argtypes = [c_void_p, c_uint32, POINTER(c_size_t)]
        get = raw.dll.fmi3GetVariableDependencies
        get.argtypes = [c_void_p, c_uint32, POINTER(c_size_t), POINTER(c_uint32), POINTER(c_size_t),
                        POINTER(c_int), c_size_t]
        # Every known: the inputs, the states and the independent variable
        # (an unknown without a dependencies list may depend on time too).
        knowns = sorted(v.valueReference for v in raw.md.modelVariables
                        if v.causality in ("input", "independent")
                        or any(d.variable.derivative is v for d in raw.md.derivatives))
        for u in raw.md.outputs + raw.md.derivatives:
            n = c_size_t()
            assert n_of(c, u.variable.valueReference, byref(n)) == 0
            deps = (c_uint32 * n.value)()
            kinds = (c_int * n.value)()
            e1, e2 = (c_size_t * n.value)(), (c_size_t * n.value)()
            assert get(c, u.variable.valueReference, e1, deps, e2, kinds, n.value) == 0
            declared = (knowns if u.dependencies is None
                        else sorted(d.valueReference for d in u.dependencies))
            # A scalar lists its knowns with element index 0; an array
            # (der(W_hat), der(V_hat)) lists them for each element 1..size,
            # row by row, on whole arrays and scalars (index 0).
            size = math.prod(u.variable.shape) if u.variable.shape else 1
            elements = [0] if not u.variable.shape else list(range(1, size + 1))
            assert list(e1) == [e for e in elements for _ in declared], u.variable.name
            assert list(deps) == declared * len(elements), u.variable.name
            assert set(e2) <= {0}
            assert set(kinds) <= {5}  # fmi3Dependent
            if n.value:
                assert get(c, u.variable.valueReference, e1, deps, e2, kinds, n.value + 1) == 3
        raw.dll.fmi3FreeInstance.argtypes = [c_void_p]
        raw.dll.fmi3FreeInstance(c)


def test_fmi3_refusals_name_their_reason(plant_fmu3):
    raw = Raw(plant_fmu3)
    assert not raw.cs(token="{wrong}")
    assert any("instantiationToken {wrong} does not match" in m for m in raw.messages)
    assert not raw.cs(event_mode=1)
    assert any("hasEventMode" in m for m in raw.messages)
    se = raw.dll.fmi3InstantiateScheduledExecution
    se.restype = c_void_p
    assert not se(b"se", raw.md.guid.encode(), None, 0, 1, None, raw.log, None, None, None)
    assert any("not Scheduled Execution" in m for m in raw.messages)
    c = raw.cs()
    vr = (c_uint32 * 1)(0)
    for name in ("fmi3EnterConfigurationMode", "fmi3EnterStepMode", "fmi3EvaluateDiscreteStates"):
        f = getattr(raw.dll, name)
        f.argtypes = [c_void_p]
        assert f(c) == 3, name
    get_f32 = raw.dll.fmi3GetFloat32
    get_f32.argtypes = [c_void_p, POINTER(c_uint32), c_size_t, c_void_p, c_size_t]
    assert get_f32(c, vr, 1, None, 1) == 3
    assert any("not a variable of this type" in m for m in raw.messages)
    # An FMI 2.0 function on an FMI 3.0 instance.
    raw.dll.fmi2Terminate.argtypes = [c_void_p]
    assert raw.dll.fmi2Terminate(c) == 3
    assert any("instantiated through the FMI 3.0 functions" in m for m in raw.messages)
    raw.dll.fmi3FreeInstance.argtypes = [c_void_p]
    raw.dll.fmi3FreeInstance(c)


def test_fmi3_do_step_reports_its_out_arguments(plant_fmu3):
    raw = Raw(plant_fmu3)
    c = raw.cs()
    d = raw.dll
    d.fmi3EnterInitializationMode.argtypes = [c_void_p, c_uint8, c_double, c_double, c_uint8, c_double]
    d.fmi3ExitInitializationMode.argtypes = [c_void_p]
    assert d.fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 1, 1.0) == 0
    assert d.fmi3ExitInitializationMode(c) == 0
    d.fmi3DoStep.argtypes = [c_void_p, c_double, c_double, c_uint8, POINTER(c_uint8), POINTER(c_uint8),
                             POINTER(c_uint8), POINTER(c_double)]
    ev, term, early, last = c_uint8(7), c_uint8(7), c_uint8(7), c_double(-1)
    assert d.fmi3DoStep(c, 0.0, 0.5, 1, byref(ev), byref(term), byref(early), byref(last)) == 0
    assert (ev.value, term.value, early.value, last.value) == (0, 0, 0, 0.5)
    # Past stopTime: refused, the last successful time stays.
    assert d.fmi3DoStep(c, 0.5, 1.0, 1, byref(ev), byref(term), byref(early), byref(last)) == 3
    assert last.value == 0.5
    assert d.fmi3DoStep(c, 0.5, 0.1, 1, None, byref(term), byref(early), byref(last)) == 3
    d.fmi3FreeInstance.argtypes = [c_void_p]
    d.fmi3FreeInstance(c)


def test_fmu_manipulation_toolbox_checks_the_fmi3_fmus(plant_fmu3, controller_fmu3):
    for fmu in (plant_fmu3, controller_fmu3):
        p = subprocess.run([os.path.join(VENV_BIN, "fmutool"), "-input", str(fmu), "-check"],
                           capture_output=True, text=True)
        print(p.stdout[-2000:], p.stderr[-2000:])
        assert p.returncode == 0, p.stdout + p.stderr


def master_loop(harness_bin, tmp_path, plant, ctrl, n_hidden, stop, interface=None, extra=""):
    """The built-in Example 1 through the Rust master on these FMUs, with
    the controller's structural n_hidden set from the scenario; every step
    recorded."""
    me = f'interface = "{interface}"\n' if interface else ""
    scenario = tmp_path / f"n{n_hidden}{interface or ''}.toml"
    scenario.write_text(
        f'name = "n{n_hidden}"\nstop_time = {stop}\nstep = 0.001\nauto_connect = true\n{extra}'
        f'[[instance]]\nname = "plant"\nfmu = "{plant}"\nparameters = {{ slip_profile = 1, disturbance_profile = 1 }}\n{me}'
        f'[[instance]]\nname = "controller"\nfmu = "{ctrl}"\n'
        f'parameters = {{ law = "neuralNetwork", trajectory = 0, n_hidden = {n_hidden} }}\n{me}')
    out = tmp_path / f"out-{n_hidden}{interface or ''}"
    p = subprocess.run([str(harness_bin), "run", str(scenario), "--out", str(out), "--no-plots", "-q"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return results.read(out / "results.csv")


@pytest.mark.parametrize("n_hidden", [3, 20])
def test_the_master_sets_n_hidden_in_configuration_mode_as_fmpy_does(harness_bin, plant_fmu3, controller_fmu3,
                                                                     tmp_path, n_hidden):
    ours = master_loop(harness_bin, tmp_path, plant_fmu3, controller_fmu3, n_hidden, 2.0)
    t, theirs = closed_loop(plant_fmu3, controller_fmu3, 2.0,
                            plant_params={"slip_profile": 1, "disturbance_profile": 1},
                            ctrl_params={"law": 0, "trajectory": 0, "n_hidden": n_hidden})
    assert len(ours["time"]) == len(t) == 2001
    for name in ["plant.x_P", "plant.y_P", "controller.tau_R", "controller.tau_L", "controller.pos_error",
                 "controller.W_norm"]:
        assert np.array_equal(ours[name].view(np.uint64), theirs[name].view(np.uint64)), name
    default = master_loop(harness_bin, tmp_path, plant_fmu3, controller_fmu3, 10, 2.0)
    assert not np.array_equal(ours["controller.tau_R"], default["controller.tau_R"])


def test_n_hidden_sizes_the_model_exchange_states(harness_bin, plant_fmu3, controller_fmu3, tmp_path):
    # (20 + 1)·2 + 5·20 = 142 weight states: the master reads the structural
    # parameters back after Configuration Mode (n_sigma follows n_hidden)
    # and checks the FMU's count against the description at those values;
    # the loop then integrates that network, as the monolithic reference of
    # the same network does.
    from test_model_exchange import CONTINUOUS_TOLERANCE_M, monolithic, short
    ours = master_loop(harness_bin, tmp_path, plant_fmu3, controller_fmu3, 20, 10.0, interface="me",
                       extra='solver = "tsit45"\nrtol = 1e-10\natol = 1e-10\n')
    ref = monolithic(1, 0, 10.0, tmp_path, n_hidden=20)
    rows = np.rint(ref["time"] / 0.001).astype(int)
    d = np.hypot(ours["plant.x_P"][rows] - ref["x_P"], ours["plant.y_P"][rows] - ref["y_P"])
    print(f"FMI 3.0 ME through the master, n_hidden = 20: max |dP| = {d.max():.2e} m vs monolithic")
    assert d.max() < CONTINUOUS_TOLERANCE_M
    readme_states(f"the monolithic reference of that network to {short(d.max())} m")
    assert np.ptp(ours["plant.x_P"]) > 1.0
