"""A minimal closed loop of the two FMUs driven by FMPy's FMU2Slave, in the
same order as the Rust master: at each communication point the plant's
outputs (no direct feedthrough) go to the controller, the controller's
torques (direct feedthrough) go back to the plant, then both step."""

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

MEASURED = ["x_M", "y_M", "theta", "dx_M", "dy_M", "dtheta", "dphi_R", "dphi_L"]


class Slave:
    """An instantiated FMU with name-based access."""

    def __init__(self, path, name, parameters=None):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.type = {v.name: v.type for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.fmu = FMU2Slave(
            guid=self.md.guid, unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name,
        )
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        for k, v in (parameters or {}).items():
            if self.type[k] == "Integer":
                self.fmu.setInteger([self.vr[k]], [int(v)])
            else:
                self.fmu.setReal([self.vr[k]], [float(v)])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def refs(self, names):
        return [self.vr[n] for n in names]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def closed_loop(plant_fmu, ctrl_fmu, stop, step=1e-3, plant_params=None, ctrl_params=None,
                record=("pos_error", "tau_R", "tau_L")):
    """Run the loop from 0 to `stop`; returns times and a dict of recorded
    controller outputs plus the plant's x_P, y_P, at each communication
    point before the step."""
    plant = Slave(plant_fmu, "plant", plant_params)
    ctrl = Slave(ctrl_fmu, "controller", ctrl_params)
    p_out = plant.refs(MEASURED + ["x_P", "y_P"])
    c_in = ctrl.refs(MEASURED)
    c_out = ctrl.refs(["tau_R", "tau_L"] + [r for r in record if r not in ("tau_R", "tau_L")])
    c_names = ["tau_R", "tau_L"] + [r for r in record if r not in ("tau_R", "tau_L")]
    p_in = plant.refs(["tau_R", "tau_L"])
    n = int(round(stop / step))
    times = np.arange(n) * step
    rows = np.empty((n, len(c_names) + 2))
    try:
        for k in range(n):
            t = k * step
            y = plant.fmu.getReal(p_out)
            ctrl.fmu.setReal(c_in, y[:8])
            u = ctrl.fmu.getReal(c_out)
            plant.fmu.setReal(p_in, u[:2])
            rows[k, :len(c_names)] = u
            rows[k, len(c_names):] = y[8:]
            plant.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
            ctrl.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
    finally:
        plant.close()
        ctrl.close()
    out = {name: rows[:, i] for i, name in enumerate(c_names)}
    out["x_P"], out["y_P"] = rows[:, -2], rows[:, -1]
    return times, out
