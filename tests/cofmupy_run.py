"""Runs a system of Co-Simulation FMUs with CoFmuPy's DefaultMaster and
prints its results as JSON: the peer the loop and oscillator tests compare
our master with. Run by the Python of the CoFmuPy venv (`cargo xtask test`
makes it: CoFmuPy 1.0.0 pins FMPy 0.3.20, the main venv has 0.3.32), with
one JSON argument, a list of runs (one process imports CoFmuPy once):

    [{"fmus": [{"id", "path", "initialization"}], "connections": [[from_id,
     from_var, to_id, to_var]], "method": "jacobi" | "gauss_seidel",
     "iterative": bool, "step": h, "stop": t_end, "outputs": [[id, var]]}, …]

CoFmuPy records each row at the time a step starts with the outputs at its
end: the times printed are the outputs' (t + h). Every fmi2DoStep /
fmi3DoStep is counted, for the iterations per step."""

import json
import sys

from cofmupy.master import DefaultMaster


def main(spec):
    connections = {}
    for src, out, dst, inp in spec["connections"]:
        connections.setdefault((src, out), []).append((dst, inp))
    ids = [f["id"] for f in spec["fmus"]]
    master = DefaultMaster(spec["fmus"], connections, [ids], cosim_method=spec["method"],
                           iterative=spec["iterative"])
    steps = [0]
    for handler in master.fmu_handlers.values():
        do_step = handler.fmu.doStep

        def counted(*args, _do_step=do_step, **kwargs):
            steps[0] += 1
            return _do_step(*args, **kwargs)

        handler.fmu.doStep = counted
    master.init_simulation()
    h = spec["step"]
    n = round(spec["stop"] / h)
    for _ in range(n):
        master.do_step(h)
    r = master.get_results()
    return {
        "time": [t + h for t in r["time"]],
        "outputs": {f"{i}.{v}": [float(x) for x in r[(i, v)]] for i, v in spec["outputs"]},
        "do_steps": steps[0],
        "steps": n,
    }


if __name__ == "__main__":
    result = [main(spec) for spec in json.loads(sys.argv[1])]
    # CoFmuPy prints its own lines on stdout: the result is the last one.
    print("\n" + json.dumps(result))
