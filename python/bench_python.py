#!/usr/bin/env python3
"""Timings for `cargo xtask bench`: the wmr_fmu package beside FMPy on the
same work, median of 3 runs each (run with the Python of target/wheel-venv,
where xtask installed the wheel, numpy and FMPy; prints a Markdown table).

- one FMU alone, Co-Simulation, 40 s at 1 ms with a row every step:
  wmr_fmu.simulate_fmu vs fmpy.simulate_fmu with the same arguments (the
  plant, and the controller);
- the closed loop, Example 1 with the NN law, 40 s at 1 ms:
  wmr_fmu.simulate(builtin("example1-nn")) (33 outputs recorded every
  10 ms) vs FMPy's FMU2Slave loop of tests/cosim.py (nothing recorded).
"""

import pathlib
import statistics
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
# The installed package, not the source folder this script sits in.
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() != HERE]

import numpy as np  # noqa: E402
from fmpy import simulate_fmu as fmpy_simulate_fmu  # noqa: E402

import wmr_fmu  # noqa: E402

sys.path.insert(0, str(HERE.parent / "tests"))


def median_time(f, n=3):
    times, out = [], None
    for _ in range(n):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def fmpy_loop(plant, ctrl):
    from cosim import MEASURED, Slave
    p = Slave(str(plant), "plant", {"slip_profile": 1, "disturbance_profile": 1})
    c = Slave(str(ctrl), "controller", {"law": 0, "trajectory": 0})
    pm, cm = p.refs(MEASURED), c.refs(MEASURED)
    ct, pt = c.refs(["tau_R", "tau_L"]), p.refs(["tau_R", "tau_L"])
    h = 1e-3
    for k in range(40000):
        t = k * h
        c.fmu.setReal(cm, p.fmu.getReal(pm))
        p.fmu.setReal(pt, c.fmu.getReal(ct))
        p.fmu.doStep(t, h)
        c.fmu.doStep(t, h)
    c.fmu.setReal(cm, p.fmu.getReal(pm))
    e = c.fmu.getReal(c.refs(["pos_error"]))[0]
    p.fmu.terminate()
    c.fmu.terminate()
    return e


def main():
    rows = []
    for model in ("plant", "controller"):
        fmu = str(getattr(wmr_fmu.fmus, model)())
        kw = dict(stop_time=40.0, output_interval=0.001)
        ours_t, ours = median_time(lambda: wmr_fmu.simulate_fmu(fmu, **kw))
        theirs_t, theirs = median_time(lambda: fmpy_simulate_fmu(fmu, **kw))
        same = all(np.array_equal(np.asarray(ours[n], float), np.asarray(theirs[n], float))
                   for n in ours.dtype.names)
        rows.append((f"simulate_fmu, the {model} alone (CS, 40 s at 1 ms, 40 001 rows)", ours_t, theirs_t,
                     "bit for bit" if same else "DIFFERENT"))
    plant, ctrl = wmr_fmu.fmus.plant(), wmr_fmu.fmus.controller()
    ours_t, ours = median_time(lambda: wmr_fmu.simulate(wmr_fmu.builtin("example1-nn")))
    theirs_t, e = median_time(lambda: fmpy_loop(plant, ctrl))
    d = abs(ours["controller.pos_error"][-1] - e)
    rows.append(("Example 1 loop (40 s at 1 ms): simulate vs FMPy's FMU2Slave loop", ours_t, theirs_t,
                 f"final error differs by {d:.1e} m"))
    print("\n## wmr_fmu beside FMPy (median of 3)\n")
    print("| work | wmr_fmu | FMPy | FMPy / wmr_fmu | results |\n|---|---|---|---|---|")
    for what, a, b, same in rows:
        print(f"| {what} | {a:.3f} s | {b:.3f} s | {b / a:.1f}× | {same} |")


if __name__ == "__main__":
    main()
