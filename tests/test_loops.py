"""Algebraic loops solved by the Rust master, not refused: two
direct-feedthrough gains in a loop (Co-Simulation and a Model Exchange
group), against their closed-form fixed point; a nonlinear loop against
scipy's root; a loop that has no solution, named with its residual."""

import math
import re
import pathlib
import shutil
import subprocess

import numpy as np
import pytest

import me_fmus
import types_fmus
import results
from conftest import cofmupy, readme_states
from test_fmi3_types import columns

SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / "harness" / "scenarios" / "loops"


@pytest.fixture(scope="module")
def gain(tmp_path_factory):
    return types_fmus.build("loopgain3", tmp_path_factory.mktemp("loop"))


def pair(tmp_path, fmu, p1, p2, extra="", interface=None):
    me = f'interface = "{interface}"\n' if interface else ""
    # `extra` (a [loops] table) last: the keys after a table header are its.
    text = (f'name = "loop"\nstop_time = 1.0\nstep = 0.01\n'
            'connections = ["g1.y -> g2.u", "g2.y -> g1.u"]\n'
            f'[[instance]]\nname = "g1"\nfmu = "{fmu}"\nparameters = {{ {p1} }}\n{me}'
            f'[[instance]]\nname = "g2"\nfmu = "{fmu}"\nparameters = {{ {p2} }}\n{me}{extra}')
    path = tmp_path / "loop.toml"
    path.write_text(text)
    return path


def run(harness_bin, scenario, tmp_path, ok=True):
    p = subprocess.run([str(harness_bin), "run", str(scenario), "--out", str(tmp_path / "o"), "--no-plots"],
                       capture_output=True, text=True)
    if ok:
        assert p.returncode == 0, p.stderr
    return p


@pytest.mark.parametrize("interface", ["cs", "me"])
def test_a_linear_loop_of_two_gains_is_its_closed_form_fixed_point(harness_bin, gain, tmp_path, interface):
    # y1 = a1·y2 + b1 + s(t), y2 = a2·y1 + b2 + s(t), s = sin(w t):
    # y1 = (a1·(b2 + s) + b1 + s) / (1 − a1·a2).
    a1, b1, a2, b2, w = 0.5, 1.0, -3.0, 0.25, 2.0
    s = pair(tmp_path, gain, f"a = {a1}, b = {b1}, w = {w}", f"a = {a2}, b = {b2}, w = {w}",
             interface=interface)
    p = run(harness_bin, s, tmp_path)
    r = columns(tmp_path / "o" / "results.csv")
    t = np.array([float(x) for x in r["time"]])
    sn = np.sin(w * t)
    want1 = (a1 * (b2 + sn) + b1 + sn) / (1 - a1 * a2)
    want2 = a2 * want1 + b2 + sn
    y1 = np.array([float(x) for x in r["g1.y"]])
    y2 = np.array([float(x) for x in r["g2.y"]])
    assert len(t) == 101
    assert np.abs(y1 - want1).max() < 1e-12 and np.abs(y2 - want2).max() < 1e-12
    # The log names the loop and how it was solved, and what it took:
    # linear, so Newton needs its Jacobian once and then one step.
    log = p.stdout + p.stderr
    assert "algebraic loop g1.y, g2.y (torn at g1.y)" in log, log
    if interface == "cs":
        assert "solved at every exchange (newton, tolerance 1e-10; [loops])" in log, log
        line = next(x for x in log.splitlines() if "solves," in x)
        assert "101 solves" in line, line
        assert "at most 4" in line, line


def test_a_nonlinear_loop_converges_to_the_root(harness_bin, gain, tmp_path):
    # y1 = 2·tanh(y2) + 1, y2 = −0.8·y1 + 0.3: one equation in y1.
    s = pair(tmp_path, gain, "a = 2.0, b = 1.0, nl = 1.0", "a = -0.8, b = 0.3")
    run(harness_bin, s, tmp_path)
    r = columns(tmp_path / "o" / "results.csv")
    y1 = float(r["g1.y"][-1])
    f = lambda y: 2 * math.tanh(-0.8 * y + 0.3) + 1 - y  # noqa: E731
    lo, hi = -5.0, 5.0
    for _ in range(200):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if f(lo) * f(mid) > 0 else (lo, mid)
    assert abs(y1 - lo) < 1e-9, (y1, lo)


@pytest.mark.parametrize("extra, needles", [
    ("", ["algebraic loop", "did not converge in 100 iterations", "g1.y, g2.y (torn at g1.y)",
          "[loops] tolerance, max_iterations and method tune it"]),
    ('[loops]\nmethod = "fixed_point"\nmax_iterations = 7\n', ["did not converge in 7 iterations"]),
])
def test_a_loop_without_a_solution_is_named_with_its_residual(harness_bin, gain, tmp_path, extra, needles):
    # y1 = y2 + 1, y2 = y1: no fixed point.
    s = pair(tmp_path, gain, "a = 1.0, b = 1.0", "a = 1.0, b = 0.0", extra=extra)
    p = run(harness_bin, s, tmp_path, ok=False)
    assert p.returncode == 3, p.stderr
    for n in needles:
        assert n in p.stderr, p.stderr
    assert "|residual|" in p.stderr


@pytest.mark.parametrize("loops, needle", [
    ('method = "secant"', '[loops] method "secant" is not "newton" or "fixed_point"'),
    ("tolerance = -1.0", "[loops] tolerance -1 must be a positive number"),
    ("relaxation = 1.5", "[loops] relaxation 1.5 must be in (0, 1]"),
    ("max_iterations = 0", "[loops] max_iterations must be at least 1"),
    ("damping = 1.0", "unknown field `damping`"),
])
def test_bad_loop_settings_are_refused(harness_bin, gain, tmp_path, loops, needle):
    s = pair(tmp_path, gain, "a = 0.5", "a = 0.5", extra=f"[loops]\n{loops}\n")
    p = run(harness_bin, s, tmp_path, ok=False)
    assert p.returncode == 1 and needle in p.stderr, p.stderr


@pytest.mark.parametrize("params", ["a = -3.0, b = 0.25, w = 2.0", "a = -0.8, b = 0.3"])
def test_the_jacobian_from_directional_derivatives(harness_bin, tmp_path, params):
    # The same loops (linear, and through tanh) with FMUs that declare and
    # provide fmi3GetDirectionalDerivative: the Jacobian is their chain
    # rule along the loop, once (Broyden keeps it), saving the first
    # exchange's finite-difference evaluation; the answers equal the
    # finite-difference runs' to the loop's tolerance. A wrong derivative costs iterations, never
    # the answer: convergence is judged by the residual.
    first = "a = 0.5, b = 1.0, w = 2.0" if "w" in params else "a = 2.0, b = 1.0, nl = 1.0, w = 3.0"
    runs = {}
    for name, kw in [("fd", {}), ("exact", dict(directional=True)),
                     ("wrong", dict(directional=True, defines=["DD_WRONG"]))]:
        fmu = types_fmus.build("loopgain3", tmp_path / name, **kw)
        d = tmp_path / f"run-{name}"
        d.mkdir()
        p = run(harness_bin, pair(d, fmu, first, params), d)
        r = columns(d / "o" / "results.csv")
        line = next(x for x in (p.stdout + p.stderr).splitlines() if "solves," in x)
        runs[name] = (np.array([float(x) for x in r["g1.y"]]), line)
    fd, exact, wrong = runs["fd"], runs["exact"], runs["wrong"]
    assert "Jacobians from directional derivatives" not in fd[1], fd[1]
    assert "(1 Jacobians from directional derivatives)" in exact[1], exact[1]
    most = lambda line: int(re.search(r"at most (\d+)", line)[1])  # noqa: E731
    assert most(exact[1]) == most(fd[1]) - 1, (exact[1], fd[1])
    assert most(wrong[1]) > most(exact[1]), wrong[1]
    # Equal to the loop's tolerance (1e-10; the linear loop to rounding).
    assert np.abs(exact[0] - fd[0]).max() < 1e-10 and np.abs(wrong[0] - fd[0]).max() < 1e-10


def test_the_jacobian_from_fmi2_directional_derivatives_in_a_model_exchange_group(harness_bin, tmp_path):
    # FMI 2.0 Model Exchange gains y = k·u + x (x' = −x, x(0) = 1) in a
    # loop, in one group: the loop is solved at every exchange and every
    # right-hand side, with fmi2GetDirectionalDerivative where declared.
    runs = {}
    for name, directional in [("fd", False), ("exact", True)]:
        fmu = me_fmus.build("gain", tmp_path / name, directional=directional)
        d = tmp_path / f"run-{name}"
        d.mkdir()
        p = run(harness_bin, pair(d, fmu, "k = 0.5", "k = -3.0", interface="me"), d)
        r = columns(d / "o" / "results.csv")
        lines = [x for x in (p.stdout + p.stderr).splitlines() if "solves," in x]
        runs[name] = (np.array([float(x) for x in r["g1.y"]]), np.array([float(x) for x in r["g2.y"]]), lines)
    (y1, y2, fd), (e1, e2, exact) = runs["fd"], runs["exact"]
    assert len(fd) == len(exact) == 2, (fd, exact)
    assert not any("directional" in x for x in fd)
    assert all("(1 Jacobians from directional derivatives)" in x and "at most 3" in x for x in exact), exact
    assert all("at most 4" in x for x in fd), fd
    assert np.abs(e1 - y1).max() < 1e-10 and np.abs(e2 - y2).max() < 1e-10
    # y1 = 0.5·y2 + x, y2 = −3·y1 + x: y2 = −3·y1 + (y1 − 0.5·y2), so
    # 1.5·y2 = −2·y1.
    assert np.abs(1.5 * e2 + 2 * e1).max() < 1e-9


def test_the_two_gains_scenario_file_runs_as_documented(harness_bin, gain, tmp_path):
    shutil.copy(SCENARIOS / "two-gains.toml", tmp_path / "two-gains.toml")
    shutil.copy(gain, tmp_path / "loopgain3.fmu")
    p = run(harness_bin, tmp_path / "two-gains.toml", tmp_path)
    r = columns(tmp_path / "o" / "results.csv")
    t = np.array([float(x) for x in r["time"]])
    s = np.sin(2.0 * t)
    want = (0.5 * (0.25 + s) + 1.0 + s) / (1 + 0.5 * 3.0)
    assert np.abs(np.array([float(x) for x in r["g1.y"]]) - want).max() < 1e-12
    line = next(x for x in (p.stdout + p.stderr).splitlines() if "solves," in x)
    # 4 evaluations at the first exchange (a substitution step, which does
    # not converge, then the Jacobian and a Newton step), 2 at the 100 after.
    assert "101 solves, 2.02 evaluations per exchange on average, at most 4" in line, line


def test_a_loop_only_declared_costs_one_evaluation_and_changes_nothing(harness_bin, plant_fmu, controller_fmu,
                                                                      tmp_path):
    # Example 1 with the plant declared as feeding through (every output on
    # every input): torn at the torques (the smaller cut), whose first guess
    # is stale; the substitution step that follows is the fixed point, bit
    # for bit the declared run.
    env_dir = str(plant_fmu.parent)
    runs = {}
    for name, path in [("loop", SCENARIOS / "example1-nn-declared-loop.toml"),
                       ("declared", SCENARIOS.parent / "example1-nn.toml")]:
        p = subprocess.run([str(harness_bin), "run", str(path), "--stop", "5", "--no-plots",
                            "--out", str(tmp_path / name)], capture_output=True, text=True,
                           env={**__import__("os").environ, "WMR_FMU_DIR": env_dir})
        assert p.returncode == 0, p.stderr
        runs[name] = (results.read(tmp_path / name / "results.csv"), p.stdout + p.stderr)
    (loop, log), (declared, _) = runs["loop"], runs["declared"]
    assert "algebraic loop" in log and "torn at" in log, log
    line = next(x for x in log.splitlines() if "solves," in x)
    assert "(torn at controller.tau_R, controller.tau_L)" in line, line
    assert "5001 solves, 2.00 evaluations per exchange on average, at most 2" in line, line
    for col in ["plant.x_P", "plant.y_P", "controller.tau_R", "controller.pos_error"]:
        assert np.array_equal(loop[col], declared[col]), col


def test_loop_settings_without_a_loop_are_said_to_change_nothing(harness_bin, gain, tmp_path):
    path = tmp_path / "open.toml"
    path.write_text(f'name = "open"\nstop_time = 0.1\nstep = 0.01\nconnections = ["g1.y -> g2.u"]\n'
                    f'[[instance]]\nname = "g1"\nfmu = "{gain}"\n[[instance]]\nname = "g2"\nfmu = "{gain}"\n'
                    '[loops]\ntolerance = 1e-12\n')
    p = run(harness_bin, path, tmp_path)
    assert "[loops] changes nothing: the scenario has no algebraic loop to solve" in p.stdout + p.stderr


def test_two_gains_beside_cofmupy(harness_bin, cofmupy_python, tmp_path):
    """The two gains against their fixed point, ours (Newton, the default)
    beside CoFmuPy's Jacobi and Gauss–Seidel, iterative and not: the
    largest error over 1 s (steps of 10 ms) and the evaluations (ours) or
    fmi3DoStep calls per FMU (CoFmuPy's) per step. The scenario's loop gain
    a1·a2 = −1.5 makes every fixed-point iteration diverge; a2 = −0.5
    (−0.25) lets it converge."""
    # CoFmuPy iterates only with FMU states (typed.h has them; this build
    # declares them).
    fmu = types_fmus.build("loopgain3", tmp_path / "rollback", rollback=True)
    table = {}
    for a2 in (-3.0, -0.5):
        s = pair(tmp_path, fmu, "a = 0.5, b = 1.0, w = 2.0", f"a = {a2}, b = 0.25, w = 2.0")
        p = run(harness_bin, s, tmp_path)
        r = columns(tmp_path / "o" / "results.csv")
        t = np.array([float(x) for x in r["time"]])
        want = lambda t: (0.5 * (0.25 + np.sin(2 * t)) + 1.0 + np.sin(2 * t)) / (1 - 0.5 * a2)  # noqa: E731
        e = np.abs(np.array([float(x) for x in r["g1.y"]]) - want(t)).max()
        line = next(x for x in (p.stdout + p.stderr).splitlines() if "solves," in x)
        n = float(re.search(r"([0-9.]+) evaluations per exchange", line)[1])
        table[("ours, newton", a2)] = (e, n)
        variants = [(m, it) for m in ("jacobi", "gauss_seidel") for it in (False, True)]
        specs = [{"fmus": [{"id": "g1", "path": str(fmu), "initialization": dict(a=0.5, b=1.0, w=2.0)},
                           {"id": "g2", "path": str(fmu), "initialization": dict(a=a2, b=0.25, w=2.0)}],
                  "connections": [["g1", "y", "g2", "u"], ["g2", "y", "g1", "u"]],
                  "method": m, "iterative": it, "step": 0.01, "stop": 1.0, "outputs": [["g1", "y"]]}
                 for m, it in variants]
        for (m, it), c in zip(variants, cofmupy(cofmupy_python, specs)):
            e = np.abs(np.array(c["outputs"]["g1.y"]) - want(np.array(c["time"]))).max()
            name = f"CoFmuPy {m.replace('_', '-')}{', iterative' if it else ''}"
            table[(name, a2)] = (e, c["do_steps"] / c["steps"] / 2)
    for (name, a2), (e, n) in table.items():
        print(f"| {name} | {a2 * 0.5:g} | {e:.2e} | {n:.2f} |")
    for a2 in (-3.0, -0.5):
        assert table[("ours, newton", a2)][0] < 1e-12
    # Diverging, and said by nobody: CoFmuPy runs on for its ten
    # iterations at most and proceeds.
    for name in ("CoFmuPy jacobi, iterative", "CoFmuPy gauss-seidel, iterative"):
        assert table[(name, -3.0)][0] > 1e6 and table[(name, -3.0)][1] == 10.0
        # Converging: to its absolute tolerance of 1e-3.
        assert 1e-5 < table[(name, -0.5)][0] < 1e-3 * 1.5, table[(name, -0.5)]
    for (name, a2), (e, n) in table.items():
        shown = "< 1e-12" if name.startswith("ours") else f"{e:.1e}"
        readme_states(f"| {name} | {a2 * 0.5:g} | {shown} | {n:.2f} |")
