"""The controller FMU as an outside user loads it: FMPy validation, the
torques at constant inputs against an independent numpy evaluation of
docs/model.md §6-8, and the closed loop with the plant (docs/model.md §11)."""

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import readme_states
from cosim import closed_loop

MEAS = dict(x_M=0.2, y_M=0.1, theta=0.3, dx_M=0.4, dy_M=-0.1, dtheta=0.2, dphi_R=3.0, dphi_L=2.0)
ROBOT = dict(m_G=10.0, I_G=4.0, a=0.2, C=0.5, m_W=2.0, I_W=0.1, I_D=0.05, b=0.3, r=0.15)


def test_validates_without_problems(controller_fmu):
    assert validate_fmu(str(controller_fmu)) == []


def test_torques_depend_on_every_input(controller_fmu):
    md = read_model_description(str(controller_fmu))
    inputs = {v.name for v in md.modelVariables if v.causality == "input"}
    # No dependencies attribute: the torques may depend on every known
    # (every input, and in Model Exchange every weight state).
    outputs = {u.variable.name: u for u in md.outputs}
    assert outputs["tau_R"].dependencies is None and outputs["tau_L"].dependencies is None
    deps = {n: {d.name for d in u.dependencies} for n, u in outputs.items() if u.dependencies is not None}
    # The weight norms depend on no input, only on the weight states.
    assert not deps["W_norm"] & inputs and len(deps["W_norm"]) == 22
    assert deps["V_1_1"] == {"V_hat[1,1]"}


def expected_torque(law, t=0.0, c=0.5, n_hidden=10):
    """docs/model.md §5-8 written out again with numpy, for the line trajectory."""
    r, b, C = ROBOT["r"], ROBOT["b"], ROBOT["C"]
    th = MEAS["theta"]
    pD = np.array([3 + 0.75 * t, -2 + 0.5 * t])
    dpD, ddpD = np.array([0.75, 0.5]), np.zeros(2)
    R_T = np.array([[np.cos(th), np.sin(th)], [-np.sin(th), np.cos(th)]])
    zeta = R_T @ (pD - np.array([MEAS["x_M"], MEAS["y_M"]]))
    dv = dpD - np.array([MEAS["dx_M"], MEAS["dy_M"]])
    zd = R_T @ dv + MEAS["dtheta"] * np.array([zeta[1], -zeta[0]])
    lam, K = np.array([2.0, 2.0]), np.array([6.0, 6.0])
    e = zeta - np.array([C, 0.0])
    phi = zd + lam * e
    z1 = zeta[0] if abs(zeta[0]) >= 0.05 else np.copysign(0.05, zeta[0])
    h = np.array([[(zeta[1] / b - 1) * r / 2, -(zeta[1] / b + 1) * r / 2], [-z1 * r / (2 * b), z1 * r / (2 * b)]])
    mu = r * (MEAS["dphi_R"] - MEAS["dphi_L"]) / (2 * b)
    s, co = np.sin(th), np.cos(th)
    psi = np.array([
        zd[1] * mu + ddpD[0] * co + ddpD[1] * s - dpD[0] * mu * s + dpD[1] * mu * co,
        -zd[0] * mu - ddpD[0] * s + ddpD[1] * co - dpD[0] * mu * co - dpD[1] * mu * s,
    ])
    hinv = np.linalg.inv(h)
    kappa = hinv @ (lam * zd + psi)
    import reference_model as ref
    M, _ = ref.matrices()
    M_hat = 0.7 * M
    v = np.array([MEAS["dphi_R"], MEAS["dphi_L"]])
    if law == 0:
        xbar = np.array([1.0, v[0], v[1], kappa[0], kappa[1]])
        V = np.full((5, n_hidden), c)
        W = np.full((n_hidden + 1, 2), c)
        sigma = np.concatenate([[1.0], 1 / (1 + np.exp(-(V.T @ xbar)))])
        f_hat = W.T @ sigma
        return M_hat @ hinv @ (-K * phi - f_hat)
    B_hat = 0.7 * ROBOT["m_G"] * ROBOT["a"] * r**2 / (2 * b) * mu * np.array([[0, 1], [-1, 0]])
    return M_hat @ (hinv @ (-K * phi) - kappa) + B_hat @ v


@pytest.mark.parametrize("law", [0, 1])
def test_fmpy_drives_the_controller_alone_with_constant_inputs(controller_fmu, law):
    res = simulate_fmu(
        str(controller_fmu), stop_time=0.01, step_size=1e-3, output_interval=1e-3,
        start_values={**MEAS, "law": law, "w_init_min": 0.5, "w_init_max": 0.5},
        output=["tau_R", "tau_L"],
    )
    tau = expected_torque(law)
    assert abs(res["tau_R"][0] - tau[0]) < 1e-9 and abs(res["tau_L"][0] - tau[1]) < 1e-9, (res[0], tau)
    if law == 1:
        # The FL law has no memory, but the target moves: at t the torque is that of t.
        t1 = expected_torque(1, t=0.01)
        assert abs(res["tau_R"][-1] - t1[0]) < 1e-9


def run_example_1(plant_fmu, controller_fmu, law, stop=20.0):
    t, out = closed_loop(plant_fmu, controller_fmu, stop, ctrl_params={"law": law, "trajectory": 0})
    return t, out["controller.pos_error"]


def test_closed_loop_nn_tracks_example_1_and_fl_is_visibly_worse(plant_fmu, controller_fmu):
    t, nn = run_example_1(plant_fmu, controller_fmu, 0)
    _, fl = run_example_1(plant_fmu, controller_fmu, 1)
    after = t > 10.0
    last5 = t >= t[-1] - 5.0
    print(f"Example 1: NN max error after 10 s {nn[after].max():.4f} m, mean last 5 s {nn[last5].mean():.4f} m; "
          f"FL mean last 5 s {fl[last5].mean():.4f} m")
    assert nn[after].max() < 0.05
    assert fl[last5].mean() > 5 * nn[last5].mean()
    readme_states(f"max ‖P − D‖ after 10 s {nn[after].max():.3f} m, mean over the last 5 s "
                  f"{nn[last5].mean():.3f} m; the FL baseline's mean over the last 5 s is {fl[last5].mean():.2f} m")
