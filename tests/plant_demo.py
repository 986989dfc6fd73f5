"""Interim main job (until the Rust master runs the closed loop): simulate
the plant FMU open-loop with FMPy under the paper's slip and disturbance
and write the trajectory to RESULTS_DIR/plant_open_loop.csv."""

import os
import pathlib
import sys

import numpy as np
from fmpy import simulate_fmu
from fmpy.util import write_csv

out = pathlib.Path(sys.argv[1])
fmu = os.environ.get("WMR_FMU_WMR_PLANT", "target/fmu/wmr_plant.fmu")
signal = np.array([(0.0, 6.0, 5.0), (40.0, 6.0, 5.0)], dtype=[("time", float), ("tau_R", float), ("tau_L", float)])
res = simulate_fmu(fmu, stop_time=40.0, step_size=1e-3, output_interval=0.01, input=signal)
out.mkdir(parents=True, exist_ok=True)
write_csv(str(out / "plant_open_loop.csv"), res)
print(f"wrote {out / 'plant_open_loop.csv'}: {len(res)} rows, final P = ({res['x_P'][-1]:.3f}, {res['y_P'][-1]:.3f}) m")
