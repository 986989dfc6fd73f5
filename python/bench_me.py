#!/usr/bin/env python3
"""Model Exchange figures for `cargo xtask bench` (PERFORMANCE.md): the
plant FMU alone and the closed loop of both FMUs in Model Exchange, the Rust
master's integrators against FMPy on the same FMU, each at several
tolerances: wall time, right-hand-side evaluations (rounds of
fmi2GetDerivatives) and the error against a tight reference, so that the
tools can be compared at equal accuracy. Prints a Markdown section.

Usage: bench_me.py HARNESS CONTINUOUS_REFERENCE FMU_DIR
"""

import pathlib
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))

STOP = 10.0
TAU = {"tau_R": 6.0, "tau_L": 5.0}


def master(harness, toml, tmp, *args):
    """(seconds, rhs, steps, results) of one `harness run`."""
    path = tmp / "s.toml"
    path.write_text(toml)
    out = tmp / "out"
    t0 = time.perf_counter()
    p = subprocess.run([str(harness), "run", str(path), "--out", str(out), "--no-plots", *args],
                       capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(p.stderr)
    m = re.search(r"(\d+) steps, (\d+) right-hand sides", p.stderr)
    res = np.genfromtxt(out / "results.csv", delimiter=",", names=True)
    # The Jacobian's columns (implicit methods) and directional-derivative calls.
    j = re.search(r"(\d+) Jacobian columns (from directional derivatives \((\d+) calls\)|by differences)",
                  p.stderr)
    if j is None and re.search(r": (bdf|esdirk34|tr_bdf2) \(", p.stderr):
        raise RuntimeError(f"an implicit solver's run logged no Jacobian columns: {p.stderr}")
    jac = "–" if j is None else (f"{j.group(1)} exact, {j.group(3)} calls" if j.group(3)
                                 else f"{j.group(1)} by differences")
    return dt, int(m.group(2)), int(m.group(1)), res, jac


def plant_toml(fmu_dir, solver, rtol):
    return (f'name = "plant-me"\nstop_time = {STOP}\nstep = 0.01\nsolver = "{solver}"\nrtol = {rtol}\n'
            f'[[instance]]\nname = "plant"\nfmu = "{fmu_dir / "wmr_plant.fmu"}"\ninterface = "me"\n'
            f'parameters = {{ slip_profile = 1, disturbance_profile = 1, tau_R = 6.0, tau_L = 5.0 }}\n')


def fmpy_plant(fmu, rtol):
    """(seconds, rhs, x_P, y_P) of FMPy's simulate_fmu (CVode), the
    evaluations counted in a second, logged run."""
    from fmpy import simulate_fmu
    start = dict(slip_profile=1, disturbance_profile=1, **TAU)
    kw = dict(fmi_type="ModelExchange", stop_time=STOP, output_interval=0.01, relative_tolerance=rtol,
              start_values=start, output=["x_P", "y_P"])
    t0 = time.perf_counter()
    r = simulate_fmu(str(fmu), **kw)
    dt = time.perf_counter() - t0
    calls = [0]

    def logger(msg):
        if msg.startswith("fmi2GetDerivatives"):
            calls[0] += 1

    simulate_fmu(str(fmu), fmi_call_logger=logger, **kw)
    return dt, calls[0], r


# The master's rtol ladder for comparisons at equal accuracy.
LADDER = (1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10)


def cheapest(runs, err):
    """The run (rhs, rtol, error, label) with the fewest right-hand sides
    whose error is at most `err`, or None."""
    ok = [r for r in runs if r[2] <= err]
    return min(ok) if ok else None


def equal_accuracy(md, runs, ladder, ratio):
    """A row per run of ``runs`` ((rtol, rhs, error)): the ladder's cheapest
    run at least as accurate, and ``ratio(run's rhs, that run's rhs)``."""
    for rtol, rhs, err in runs:
        best = cheapest(ladder, err)
        if best is None:
            md.append(f"| {rtol:g} | {rhs} | {err:.1e} | none as accurate | – | – | – |")
        else:
            md.append(f"| {rtol:g} | {rhs} | {err:.1e} | {best[3]} at rtol {best[1]:g} | {best[0]} | "
                      f"{best[2]:.1e} | {ratio(rhs, best[0]):.2f} |")


def at_grid(times, values, grid):
    """Values at the grid times (FMPy repeats an event time: the first row)."""
    t, idx = np.unique(times, return_index=True)
    return np.interp(grid, t, values[idx])


def main():
    harness, reference_bin, fmu_dir = (pathlib.Path(a).resolve() for a in sys.argv[1:4])
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bench-me-"))
    md = ["\n## Model Exchange: the master's integrators and FMPy on the same FMUs\n"]
    # --- the plant alone -------------------------------------------------
    _, _, _, ref, _ = master(harness, plant_toml(fmu_dir, "tsit45", 1e-13), tmp)
    grid = ref["time_s"]
    md.append(f"The plant FMU alone in Model Exchange (torques {TAU['tau_R']}/{TAU['tau_L']} N·m, slip and "
              f"disturbance on, slip onset a time event at 2 s), {STOP:g} s, rows every 10 ms. Error: max |ΔP| "
              "against the master's Tsitouras 5(4) at rtol 1e-13.\n")
    md.append("| tool | rtol | time | right-hand sides | Jacobian columns, directional-derivative calls | "
              "max error of P [m] |\n|---|---|---|---|---|---|")
    cvode = []
    for rtol in (1e-6, 1e-8, 1e-10):
        for solver in ("bdf", "tsit45"):
            dt, rhs, _, r, jac = master(harness, plant_toml(fmu_dir, solver, rtol), tmp)
            err = np.hypot(r["plantx_P_m"] - ref["plantx_P_m"], r["planty_P_m"] - ref["planty_P_m"]).max()
            md.append(f"| master, {solver} | {rtol:g} | {dt:.3f} s | {rhs} | {jac} | {err:.1e} |")
        dt, rhs, r = fmpy_plant(fmu_dir / "wmr_plant.fmu", rtol)
        err = np.hypot(at_grid(r["time"], r["x_P"], grid) - ref["plantx_P_m"],
                       at_grid(r["time"], r["y_P"], grid) - ref["planty_P_m"]).max()
        md.append(f"| FMPy simulate_fmu (CVode BDF) | {rtol:g} | {dt:.3f} s | {rhs} | CVode's own | {err:.1e} |")
        cvode.append((rtol, rhs, err))
    # At equal accuracy: for each CVode run, the master's cheapest run (bdf
    # or tsit45 over the rtol ladder) that is at least as accurate.
    ladder = []
    for solver in ("bdf", "tsit45"):
        for rtol in LADDER:
            _, rhs, _, r, _ = master(harness, plant_toml(fmu_dir, solver, rtol), tmp)
            err = np.hypot(r["plantx_P_m"] - ref["plantx_P_m"], r["planty_P_m"] - ref["planty_P_m"]).max()
            ladder.append((rhs, rtol, err, solver))
    md.append("\nAt equal accuracy: for each CVode run, the master's run with the fewest right-hand sides that "
              f"is at least as accurate (bdf and tsit45 at rtol {', '.join(f'{r:g}' for r in LADDER)}).\n")
    md.append("| CVode rtol | CVode right-hand sides | CVode error [m] | master run | master right-hand sides | "
              "master error [m] | master / CVode |\n|---|---|---|---|---|---|---|")
    equal_accuracy(md, cvode, ladder, lambda theirs, ours: ours / theirs)
    # --- the closed loop -------------------------------------------------
    out = tmp / "reference.csv"
    subprocess.run([str(reference_bin), "--example", "1", "--law", "0", "--stop", "40", "--interval", "0.01",
                    "--rtol", "1e-12", "--out", str(out)], check=True, capture_output=True)
    lref = np.genfromtxt(out, delimiter=",", names=True)
    lgrid, idx = np.unique(lref["time"], return_index=True)
    rx, ry = lref["x_P"][idx], lref["y_P"][idx]
    scenario = (pathlib.Path(__file__).resolve().parents[1] / "harness" / "scenarios" / "model-exchange"
                / "example1-me.toml").read_text().replace('fmu = "wmr_', f'fmu = "{fmu_dir}/wmr_')
    md.append("\nThe closed loop, Example 1 with the NN law, 40 s, both FMUs in Model Exchange (77 states): the "
              "master integrates them as one group; FMPy has no coupled Model Exchange of two FMUs, so its side is "
              "`tests/me_loop.py`: FMPy's FMU2Model for both FMUs under scipy's solve_ivp (one RHS = both FMUs). "
              "Error: max |ΔP| against the monolithic continuous-time reference (wmr-model, Dormand–Prince at "
              "1e-12), rows every 10 ms.\n")
    md.append("| tool | rtol | time | right-hand sides | Jacobian columns, directional-derivative calls | "
              "max error of P [m] |\n|---|---|---|---|---|---|")
    from me_loop import continuous_loop

    def loop(solver, rtol):
        toml = scenario.replace('solver = "tsit45"', f'solver = "{solver}"').replace("rtol = 1e-10", f"rtol = {rtol}")
        dt, rhs, _, r, jac = master(harness, toml, tmp)
        return dt, rhs, jac, np.hypot(r["plantx_P_m"] - rx, r["planty_P_m"] - ry).max()
    bdf = []
    for rtol in (1e-6, 1e-8, 1e-10):
        for solver in ("tsit45", "bdf"):
            dt, rhs, jac, err = loop(solver, rtol)
            md.append(f"| master, {solver} | {rtol:g} | {dt:.3f} s | {rhs} | {jac} | {err:.1e} |")
            if solver == "bdf":
                bdf.append((rtol, rhs, err))
        for method in ("DOP853", "LSODA"):
            t0 = time.perf_counter()
            rows, nfev = continuous_loop(fmu_dir / "wmr_plant.fmu", fmu_dir / "wmr_controller.fmu", 40.0, lgrid,
                                         {"law": 0, "trajectory": 0}, method=method, rtol=rtol, atol=rtol)
            dt = time.perf_counter() - t0
            _, k = np.unique(rows[:, 0], return_index=True)
            err = np.hypot(rows[k, 1] - rx, rows[k, 2] - ry).max()
            md.append(f"| FMPy FMU2Model + scipy {method} | {rtol:g} | {dt:.3f} s | {nfev} | "
                      f"{'–' if method == 'DOP853' else 'by differences'} | {err:.1e} |")
    # At equal accuracy: each bdf run against tsit45's cheapest run that is
    # at least as accurate.
    ladder = [(rhs, rtol, err, "tsit45") for rtol in LADDER for _, rhs, _, err in [loop("tsit45", rtol)]]
    md.append("\nAt equal accuracy: each bdf run against the tsit45 run with the fewest right-hand sides that is at "
              f"least as accurate (rtol {', '.join(f'{r:g}' for r in LADDER)}).\n")
    md.append("| bdf rtol | bdf right-hand sides | bdf error [m] | tsit45 run | tsit45 right-hand sides | "
              "tsit45 error [m] | bdf / tsit45 |\n|---|---|---|---|---|---|---|")
    equal_accuracy(md, bdf, ladder, lambda bdf_rhs, tsit_rhs: bdf_rhs / tsit_rhs)
    print("\n".join(md))


if __name__ == "__main__":
    main()
