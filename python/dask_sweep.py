#!/usr/bin/env python3
"""Run a `harness sweep` on a Dask cluster: one task per run, each task runs
the Rust master binary for that run (`harness sweep FILE --run K`), the rows
are gathered in run order and written as the same CSV `harness sweep` writes.

    python python/dask_sweep.py harness/sweeps/slip-disturbance.toml --out sweep.csv
    python python/dask_sweep.py SWEEP.toml --out sweep.csv --scheduler tcp://scheduler:8786

Without --scheduler a LocalCluster with one single-threaded worker process
per core is started. With a real cluster, every worker must see the harness
binary, the sweep file and the FMUs under the same paths (a shared file
system, or the same checkout built on every node); WMR_FMU_DIR is passed to
the tasks as the client sees it.
"""

import argparse
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def harness_output(harness, args, env=None):
    p = subprocess.run([str(harness), "-q", *args], capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise RuntimeError(f"harness {' '.join(args)} failed ({p.returncode}): {p.stderr.strip()}")
    return p.stdout.strip()


def run_one(harness, sweep, index, fmu_dir):
    """A Dask task: one run of the sweep, its CSV row."""
    env = dict(os.environ)
    if fmu_dir:
        env["WMR_FMU_DIR"] = fmu_dir
    return harness_output(harness, ["sweep", sweep, "--run", str(index)], env)


def sweep_args(sweep):
    return ["--builtin"] if sweep == "builtin" else [str(pathlib.Path(sweep).resolve())]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", help="a sweep file, or 'builtin' for the built-in sweep")
    ap.add_argument("--out", required=True, help="the CSV file to write")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=os.cpu_count(), help="LocalCluster worker processes")
    ap.add_argument("--harness", default=os.environ.get("WMR_HARNESS", str(ROOT / "target" / "release" / "harness")))
    args = ap.parse_args(argv)

    from dask.distributed import Client, LocalCluster

    harness = str(pathlib.Path(args.harness).resolve())
    spec = sweep_args(args.sweep)
    n = int(harness_output(harness, ["sweep", *spec, "--count"]))
    header = harness_output(harness, ["sweep", *spec, "--header"])
    fmu_dir = os.environ.get("WMR_FMU_DIR", str(ROOT / "target" / "fmu"))
    sweep_arg = spec[0]
    if args.scheduler:
        client = Client(args.scheduler)
        cluster = None
    else:
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = client.map(run_one, [harness] * n, [sweep_arg] * n, range(n), [fmu_dir] * n, pure=False)
        rows = client.gather(futures)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(header + "\n" + "".join(r + "\n" for r in rows))
    print(f"wrote {out}: {n} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
