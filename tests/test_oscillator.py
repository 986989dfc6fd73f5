"""The two-mass oscillator split force–displacement into two Co-Simulation
FMUs (tests/oscillator.py, harness/scenarios/coupling/two-mass-oscillator.toml):
every row against the coupled system's exact solution, for our master's
Gauss–Seidel, Jacobi, input extrapolation and step control, beside
CoFmuPy's Jacobi and Gauss–Seidel, iterative and not, on the same FMUs
(README's table)."""

import os
import pathlib
import re
import shutil
import subprocess

import numpy as np
import pytest

import oscillator as osc
import results
from conftest import cofmupy, readme_states

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "harness" / "scenarios" / "coupling" / "two-mass-oscillator.toml"


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("osc")
    osc.build(d)
    shutil.copy(SCENARIO, d / SCENARIO.name)
    return d


def ours(harness_bin, fmu_dir, name, *args, text=None):
    """Our master on the scenario (or `text`): its rows, the error of
    x1 and x2 against the exact solution, and the log."""
    path = fmu_dir / SCENARIO.name
    if text is not None:
        path = fmu_dir / f"{name}.toml"
        path.write_text(text)
    out = fmu_dir / name
    p = subprocess.run([str(harness_bin), "run", str(path), "--no-plots", "--out", str(out), *args],
                       capture_output=True, text=True, timeout=300,
                       env={**os.environ, "WMR_FMU_DIR": str(fmu_dir)})
    assert p.returncode == 0, p.stderr
    r = results.read(out / "results.csv")
    return r, error(r["time"], r["left.x"], r["right.x"]), p.stdout + p.stderr


def error(t, x1, x2):
    z = osc.exact(t)
    return max(np.abs(np.asarray(x1) - z[:, 0]).max(), np.abs(np.asarray(x2) - z[:, 2]).max())


def scenario_with(**changes):
    text = SCENARIO.read_text()
    for key, value in changes.items():
        line = f"{key} = {value}\n"
        if re.search(rf"^{key} = ", text, re.M):
            text = re.sub(rf"^{key} = .*\n", line, text, flags=re.M)
        else:
            text = text.replace("connections = ", line + "connections = ", 1)
    return text


def test_one_mass_alone_is_its_damped_oscillation_in_fmpy(fmu_dir):
    # The FMU itself, on FMPy: m·a = −k·x − d·v from x0, no coupling.
    from fmpy import simulate_fmu

    m, k, d, x0 = 1.0, 10.0, 0.2, 0.1
    r = simulate_fmu(str(fmu_dir / "oscillator.fmu"), stop_time=5.0, output_interval=0.01,
                     start_values=dict(m=m, k=k, d=d, x0=x0), output=["x", "v"])
    wd = np.sqrt(k / m - (d / (2 * m)) ** 2)
    s = d / (2 * m)
    t = r["time"]
    want = x0 * np.exp(-s * t) * (np.cos(wd * t) + s / wd * np.sin(wd * t))
    assert np.abs(r["x"] - want).max() < 1e-9


def test_the_scenario_file_runs_to_its_exact_solution(harness_bin, fmu_dir):
    r, e, _ = ours(harness_bin, fmu_dir, "gs")
    assert len(r["time"]) == 1001
    # The rows start consistent: the right mass's force from the left's x0.
    assert r["right.F_out"][0] == pytest.approx(-200.0 * 0.1)
    assert e < 1e-2, e


def cofmupy_spec(method, iterative, h, fmu):
    # CoFmuPy starts every input at 0 or at the value its configuration
    # gives: the consistent initial inputs (our master's first exchange
    # computes them) are given, as a CoFmuPy user has to.
    left = dict(osc.LEFT, F_in=-osc.RIGHT["kc"] * osc.LEFT["x0"])
    right = dict(osc.RIGHT, x_in=osc.LEFT["x0"])
    return {"fmus": [{"id": "left", "path": str(fmu), "initialization": left},
                     {"id": "right", "path": str(fmu), "initialization": right}],
            "connections": [["left", "x", "right", "x_in"], ["left", "v", "right", "v_in"],
                            ["right", "F_out", "left", "F_in"]],
            "method": method, "iterative": iterative, "step": h, "stop": 10.0,
            "outputs": [["left", "x"], ["right", "x"]]}


def test_ours_beside_cofmupy_against_the_exact_solution(harness_bin, fmu_dir, cofmupy_python):
    """Max |x − x_exact| of both masses over 10 s (rows every 10 ms) and
    the fmi2DoStep calls per step and FMU, for 1 ms and 10 ms steps."""
    table = {}
    for h in (0.001, 0.01):
        ms = f"{h * 1e3:g} ms"
        for name, args, text in [
            ("ours Gauss-Seidel", ["--step", str(h)], None),
            ("ours Jacobi", [], scenario_with(step=h, algorithm='"jacobi"')),
            ("ours linear extrapolation", ["--step", str(h), "--input-extrapolation", "linear"], None),
        ]:
            r, e, _ = ours(harness_bin, fmu_dir, f"{name.split()[-1]}-{h}", *args, text=text)
            table[(name, ms)] = (e, 1.0)
            if name == "ours Jacobi":
                jacobi = r
        variants = [(m, it) for m in ("jacobi", "gauss_seidel") for it in (False, True)]
        specs = [cofmupy_spec(m, it, h, fmu_dir / "oscillator.fmu") for m, it in variants]
        for (method, iterative), c in zip(variants, cofmupy(cofmupy_python, specs)):
            t = np.array(c["time"])
            rows = np.isclose(np.round(t / 0.01) * 0.01, t, rtol=0, atol=1e-9)
            e = error(t[rows], np.array(c["outputs"]["left.x"])[rows], np.array(c["outputs"]["right.x"])[rows])
            name = f"CoFmuPy {method.replace('_', '-')}{', iterative' if iterative else ''}"
            table[(name, ms)] = (e, c["do_steps"] / c["steps"] / 2)
            if method == "jacobi" and not iterative:
                # Given the same consistent start, CoFmuPy's Jacobi is
                # ours: every output read before any input is set.
                x = np.array(c["outputs"]["left.x"])[rows]
                assert np.abs(x - jacobi["left.x"][1:]).max() < 1e-12
    for (name, ms), (e, n) in table.items():
        print(f"| {name} | {ms} | {e * 1e3:.4f} mm | {n:.2f} |")
    g = lambda name, ms="1 ms": table[(name, ms)][0]  # noqa: E731
    # Ours: the dependency-ordered exchange is closer than either Jacobi or
    # CoFmuPy's sequential Gauss–Seidel; the ramped inputs are second
    # order, hundreds of times closer.
    assert g("ours Gauss-Seidel") < g("ours Jacobi") and g("ours Gauss-Seidel") < g("CoFmuPy gauss-seidel")
    assert g("ours linear extrapolation") * 100 < g("ours Gauss-Seidel")
    assert g("ours linear extrapolation", "10 ms") < g("ours Gauss-Seidel")
    # CoFmuPy's iterations (a fixed tolerance of 1e-3, ten at most) buy
    # little: they converge to inputs held at the step's end, first order
    # as well.
    for m in ("jacobi", "gauss-seidel"):
        it, plain = table[(f"CoFmuPy {m}, iterative", "1 ms")], table[(f"CoFmuPy {m}", "1 ms")]
        assert it[1] > 1.5 and it[0] > plain[0] / 2, (it, plain)
    for (name, ms), (e, n) in table.items():
        readme_states(f"| {name} | {ms} | {e * 1e3:.3f} | {n:.2f} |")


def test_step_control_lands_on_the_rows_and_tightens_with_the_tolerance(harness_bin, fmu_dir):
    # Was a hang: a retry near a row lengthened back onto it for ever.
    errors, counts = [], []
    for tol in (1e-3, 1e-4, 1e-5):
        text = scenario_with(step=0.01, input_extrapolation='"linear"',
                             step_control=f"{{ tol = {tol:g}, min_step = 1e-6, max_step = 0.01 }}")
        r, e, log = ours(harness_bin, fmu_dir, f"tol-{tol:g}", text=text)
        assert len(r["time"]) == 1001 and np.abs(r["time"] - np.arange(1001) * 0.01).max() < 1e-12
        m = re.search(r"step control: (\d+) steps accepted", log)
        assert m, log
        errors.append(e)
        counts.append(int(m[1]))
        print(f"tol {tol:g}: {m[1]} steps, {e * 1e3:.5f} mm")
    assert errors[0] > errors[1] > errors[2] and counts[0] < counts[1] < counts[2], (errors, counts)
    # Held inputs too (a first-order estimate: small steps).
    text = scenario_with(step=0.01, step_control="{ tol = 1e-3, min_step = 1e-6, max_step = 0.01 }")
    r, e, log = ours(harness_bin, fmu_dir, "held", text=text)
    assert len(r["time"]) == 1001 and "steps accepted" in log
    for tol, n, e in zip((1e-3, 1e-4, 1e-5), counts, errors):
        readme_states(f"| step control, tol {tol:g}, linear | {n:,} | {e * 1e3:.4f} |")
