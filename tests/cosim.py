"""A minimal closed loop of the two FMUs driven by FMPy's FMU2Slave (or
FMU3Slave for FMI 3.0 FMUs), in the
order the Rust master documents (README, "Order of evaluation"): at each
communication point t_k = k h, get all plant outputs (no direct
feedthrough), set the controller's measurement inputs, get all controller
outputs (the torques are direct feedthrough), set the plant's torques, then
step the plant and the controller from t_k over h. A last exchange happens at
the stop time."""

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

MEASURED = ["x_M", "y_M", "theta", "dx_M", "dy_M", "dtheta", "dphi_R", "dphi_L"]


class Slave:
    """An instantiated, initialized FMU with name-based access."""

    def __init__(self, path, name, parameters=None):
        self.name = name
        self.md = read_model_description(str(path))
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.dir = extract(str(path))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        kind = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = kind(
            guid=self.md.guid, unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name,
        )
        self.fmu.instantiate()
        parameters = dict(parameters or {})
        # FMI 3.0 structural parameters (the controller's n_hidden) are set
        # in Configuration Mode, before everything else.
        structural = {k: v for k, v in parameters.items() if self.vars[k].causality == "structuralParameter"}
        if structural:
            self.fmu.enterConfigurationMode()
            self.fmu.setUInt64([self.vars[k].valueReference for k in structural], [int(v) for v in structural.values()])
            self.fmu.exitConfigurationMode()
        for k, v in parameters.items():
            var = self.vars[k]
            if k in structural:
                continue
            if var.type == "Enumeration" and self.fmi3:
                self.fmu.setInt64([var.valueReference], [int(v)])
            elif var.type == "Int32":
                self.fmu.setInt32([var.valueReference], [int(v)])
            elif var.type in ("Integer", "Enumeration"):
                self.fmu.setInteger([var.valueReference], [int(v)])
            elif var.type == "Boolean":
                self.fmu.setBoolean([var.valueReference], [bool(v)])
            else:
                self.set_real([var.valueReference], [float(v)])
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.real_out = [v for v in self.md.modelVariables
                         if v.causality == "output" and v.type in ("Real", "Float64")]
        self.bool_out = [v for v in self.md.modelVariables if v.causality == "output" and v.type == "Boolean"]
        self.real_vrs = [v.valueReference for v in self.real_out]
        self.bool_vrs = [v.valueReference for v in self.bool_out]

    def refs(self, names):
        return [self.vars[n].valueReference for n in names]

    def get_real(self, vrs):
        return self.fmu.getFloat64(vrs) if self.fmi3 else self.fmu.getReal(vrs)

    def set_real(self, vrs, values):
        return self.fmu.setFloat64(vrs, values) if self.fmi3 else self.fmu.setReal(vrs, values)

    def outputs(self):
        """All outputs, Real then Boolean (as 0/1)."""
        vals = list(self.get_real(self.real_vrs))
        if self.bool_vrs:
            vals += [float(b) for b in self.fmu.getBoolean(self.bool_vrs)]
        return vals

    def output_names(self):
        return [f"{self.name}.{v.name}" for v in self.real_out + self.bool_out]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def closed_loop(plant_fmu, ctrl_fmu, stop, step=1e-3, plant_params=None, ctrl_params=None,
                plant_names=None, plant_instance="plant", jacobi=False, extrapolate=False):
    """Run the loop; returns (times, {"instance.output": values}) with a row
    per communication point and one at the stop time. `plant_names` maps
    the controller's names (x_M, ..., tau_R, tau_L) to another plant's.
    With `jacobi`, every point after the start reads all outputs of both
    before it sets any input (the controller's torques then reflect the
    measurements of the previous point). With `extrapolate` (FMI 2.0),
    the first derivatives of the connected outputs follow the values:
    fmi2GetRealOutputDerivatives of the plant's measurements and the
    controller's torques, fmi2SetRealInputDerivatives on the inputs they
    feed (Gauss–Seidel: after every value, in the same order; Jacobi: read
    with the values, set with them)."""
    names = plant_names or {}
    rename = lambda n: names.get(n, n)
    plant = Slave(plant_fmu, plant_instance, plant_params)
    ctrl = Slave(ctrl_fmu, "controller", ctrl_params)
    p_meas = plant.refs([rename(n) for n in MEASURED])
    c_meas = ctrl.refs(MEASURED)
    c_tau = ctrl.refs(["tau_R", "tau_L"])
    p_tau = plant.refs([rename("tau_R"), rename("tau_L")])
    n = int(round(stop / step))
    names = plant.output_names() + ctrl.output_names()
    rows = np.empty((n + 1, len(names)))
    try:
        for k in range(n + 1):
            t = k * step
            rate = lambda s, vrs: s.fmu.getRealOutputDerivatives(vrs, [1] * len(vrs))
            ramp = lambda s, vrs, v: s.fmu.setRealInputDerivatives(vrs, [1] * len(vrs), v)
            if jacobi and k > 0:
                p_out, meas = plant.outputs(), plant.get_real(p_meas)
                c_out, tau = ctrl.outputs(), ctrl.get_real(c_tau)
                if extrapolate:
                    dmeas, dtau = rate(plant, p_meas), rate(ctrl, c_tau)
                ctrl.set_real(c_meas, meas)
                plant.set_real(p_tau, tau)
                if extrapolate:
                    ramp(ctrl, c_meas, dmeas)
                    ramp(plant, p_tau, dtau)
            else:
                p_out = plant.outputs()
                ctrl.set_real(c_meas, plant.get_real(p_meas))
                c_out = ctrl.outputs()
                plant.set_real(p_tau, ctrl.get_real(c_tau))
                if extrapolate:
                    ramp(ctrl, c_meas, rate(plant, p_meas))
                    ramp(plant, p_tau, rate(ctrl, c_tau))
            rows[k] = p_out + c_out
            if k < n:
                plant.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
                ctrl.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
    finally:
        plant.close()
        ctrl.close()
    return np.arange(n + 1) * step, {name: rows[:, i] for i, name in enumerate(names)}
