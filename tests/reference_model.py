"""An independent solution of the docs/model.md plant equations (§1-4), written
from the text of docs/model.md with numpy/scipy and nothing shared with the Rust
code, to check the FMU's trajectory."""

import numpy as np
from scipy.integrate import solve_ivp

P = dict(m_G=10.0, I_G=4.0, a=0.2, C=0.5, m_W=2.0, I_W=0.1, I_D=0.05, b=0.3, r=0.15)


def matrices(p=P):
    m_G, I_G, a, m_W, I_W, I_D, b, r = (p[k] for k in ("m_G", "I_G", "a", "m_W", "I_W", "I_D", "b", "r"))
    m11 = m_G * (r**2 / 4 + a**2 * r**2 / (4 * b**2)) + r**2 / (4 * b**2) * (I_G + 2 * I_D) + 2 * m_W * r**2 + I_W
    m12 = m_G * (r**2 / 4 - a**2 * r**2 / (4 * b**2)) - r**2 / (4 * b**2) * (I_G + 2 * I_D)
    Q1 = m_G * r / 4 * (1 + a**2 / b**2) + r / (4 * b**2) * (I_G + 2 * I_D)
    Q2 = m_G * r / 4 * (1 - a**2 / b**2) - r / (4 * b**2) * (I_G + 2 * I_D)
    M = np.array([[m11, m12], [m12, m11]])
    Q = np.array([[Q1, Q2], [Q2, Q1]])
    return M, Q


def slip(t, on):
    """(gamma_dot_R, gamma_dot_L, eta_dot), (gamma_ddot_R, gamma_ddot_L, eta_ddot)."""
    if not on:
        return np.zeros(3), np.zeros(3)
    return (
        np.array([2 * np.sin(t), 1.5 * np.cos(0.5 * t), 0.5]),
        np.array([2 * np.cos(t), -0.75 * np.sin(0.5 * t), 0.0]),
    )


def tau_d(t, on):
    if not on:
        return np.zeros(2)
    return np.array([3 + np.sin(0.5 * t), 2.5 + np.cos(0.4 * t)])


def rhs(t, x, tau, slip_on, dist_on, p=P):
    M, Q = matrices(p)
    r, b, a, m_G = p["r"], p["b"], p["a"], p["m_G"]
    th, vR, vL = x[2], x[3], x[4]
    s, sdd = slip(t, slip_on)
    Theta = r * (vR + vL) / 2
    mu = r * (vR - vL) / (2 * b)
    Omega = Theta + (s[0] + s[1]) / 2
    omega = mu + (s[0] - s[1]) / (2 * b)
    eta = s[2]
    B = m_G * a * r**2 / (2 * b) * omega * np.array([[0, 1], [-1, 0]])
    Ceta = m_G * r / 2 * omega * np.array([1.0, 1.0])
    G = m_G * a * r / (2 * b) * np.array([1.0, -1.0])
    v = np.array([vR, vL])
    rhs_v = np.asarray(tau) - B @ v - Q @ sdd[:2] - Ceta * eta - G * sdd[2] - tau_d(t, dist_on)
    vdot = np.linalg.solve(M, rhs_v)
    return [Omega * np.cos(th) - eta * np.sin(th), Omega * np.sin(th) + eta * np.cos(th), omega, vdot[0], vdot[1]]


def initial_state(x_P0=0.5, y_P0=0.0, theta0=0.1, C=P["C"]):
    return np.array([x_P0 - C * np.cos(theta0), y_P0 - C * np.sin(theta0), theta0, 0.0, 0.0])


def trajectory(times, tau, slip_profile, disturbance, onset=2.0):
    """States at `times` for constant torques; with slip the integration is
    split at the onset (slip on strictly after it)."""
    x0 = initial_state()
    times = np.asarray(times)
    pieces = [(times[0], min(onset, times[-1]), False)]
    if slip_profile and times[-1] > onset:
        pieces.append((onset, times[-1], True))
    elif times[-1] > onset:
        pieces = [(times[0], times[-1], False)]
    out = np.empty((len(times), 5))
    x = x0
    for t0, t1, on in pieces:
        mask = (times >= t0) & (times <= t1)
        sol = solve_ivp(
            rhs, (t0, t1), x, args=(tau, on, disturbance), method="DOP853",
            rtol=1e-12, atol=1e-12, t_eval=times[mask], dense_output=False,
        )
        assert sol.success, sol.message
        out[mask] = sol.y.T
        x = solve_ivp(rhs, (t0, t1), x, args=(tau, on, disturbance), method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
    return out
