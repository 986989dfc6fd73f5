#!/usr/bin/env python3
"""Timings for `cargo xtask bench`: Example 1 with the NN law, 40 s at 1 ms,
driven by (c) a minimal FMPy FMU2Slave loop and (d) libcosim on the
exported SSP. Prints one JSON object: {"fmpy": [seconds...], "libcosim": [...],
"fmpy_final_error": e, "libcosim_final_error": e}."""

import json
import sys
import time

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1] / "tests"))


def fmpy_once(plant, ctrl):
    from cosim import MEASURED, Slave
    p = Slave(plant, "plant", {"slip_profile": 1, "disturbance_profile": 1})
    c = Slave(ctrl, "controller", {"law": 0, "trajectory": 0})
    pm, cm = p.refs(MEASURED), c.refs(MEASURED)
    ct, pt = c.refs(["tau_R", "tau_L"]), p.refs(["tau_R", "tau_L"])
    ce = c.refs(["pos_error"])
    h, n = 1e-3, 40000
    t0 = time.perf_counter()
    for k in range(n):
        t = k * h
        c.fmu.setReal(cm, p.fmu.getReal(pm))
        p.fmu.setReal(pt, c.fmu.getReal(ct))
        p.fmu.doStep(t, h)
        c.fmu.doStep(t, h)
    dt = time.perf_counter() - t0
    c.fmu.setReal(cm, p.fmu.getReal(pm))
    e = c.fmu.getReal(ce)[0]
    p.close()
    c.close()
    return dt, e


def libcosim_once(ssp):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.ERROR)
    ex = CosimExecution.from_ssp_file(ssp)
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    ci = ex.slave_index_from_instance_name("controller")
    vr = {v.name.decode(): v.reference for v in ex.slave_variables(ci)}
    t0 = time.perf_counter()
    ex.step(40000)
    dt = time.perf_counter() - t0
    return dt, obs.last_real_values(ci, [vr["pos_error"]])[0]


def main():
    plant, ctrl, ssp, repeat = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    out = {"fmpy": [], "libcosim": []}
    for _ in range(repeat):
        dt, e = fmpy_once(plant, ctrl)
        out["fmpy"].append(dt)
        out["fmpy_final_error"] = e
    for _ in range(repeat):
        dt, e = libcosim_once(ssp)
        out["libcosim"].append(dt)
        out["libcosim_final_error"] = e
    print(json.dumps(out))


if __name__ == "__main__":
    main()
