#!/usr/bin/env python3
"""Run a `harness sweep` on a Dask cluster: one task per run, each task runs
that run of the sweep in the worker's own process through the `wmr_fmu`
package (README "From Python"; no master process per run), the rows are
gathered in run order and written as the same CSV `harness sweep` writes.

    python python/dask_sweep.py harness/sweeps/slip-disturbance.toml --out sweep.csv
    python python/dask_sweep.py SWEEP.toml --out sweep.csv --scheduler tcp://scheduler:8786

Without --scheduler a LocalCluster with one single-threaded worker process
per core is started. With a real cluster, every worker needs `wmr_fmu`
installed (`pip install ./python`) and the sweep file and any FMUs it names
under the same paths; the FMUs a built-in scenario names (wmr_plant.fmu,
wmr_controller.fmu) are looked for in WMR_FMU_DIR, which is passed to the
tasks as the client sees it (default: the FMUs inside the package).
"""

import argparse
import os
import pathlib
import sys


def run_one(sweep, index, fmu_dir):
    """A Dask task: one run of the sweep, its CSV row."""
    import wmr_fmu
    if fmu_dir:
        os.environ["WMR_FMU_DIR"] = fmu_dir
    return wmr_fmu.sweep_file_run(sweep, index)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sweep", help="a sweep file, or 'builtin' for the built-in sweep")
    ap.add_argument("--out", required=True, help="the CSV file to write")
    ap.add_argument("--scheduler", help="address of a running Dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, default=os.cpu_count(), help="LocalCluster worker processes")
    args = ap.parse_args(argv)

    import wmr_fmu
    from dask.distributed import Client, LocalCluster

    sweep = None if args.sweep == "builtin" else str(pathlib.Path(args.sweep).resolve())
    n, header = wmr_fmu.sweep_file_plan(sweep)
    fmu_dir = os.environ.get("WMR_FMU_DIR", str(wmr_fmu.fmus.plant().parent))
    if args.scheduler:
        client = Client(args.scheduler)
        cluster = None
    else:
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = client.map(run_one, [sweep] * n, range(n), [fmu_dir] * n, pure=False)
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
