"""The wmr-fmu co-simulation master in-process from Python.

The Rust engine that `harness run` drives runs here without a process or
a CSV file in between: a scenario (a TOML or SSP file, one FMU, a dict in
the TOML's layout, or a built-in) goes in, a numpy structured array comes
out (``time`` and one field per recorded variable, ``instance.variable``),
bit-identical to `harness run`'s ``results.csv``::

    import wmr_fmu
    r = wmr_fmu.simulate(wmr_fmu.builtin("example1-nn"), stop_time=10)
    r["plant.x_P"], r.metrics["final_error"]

The engine runs on a thread of its own and the caller's thread waits
without the GIL: two Python threads run two simulations at once. Ctrl-C
stops a run after its running step and raises ``KeyboardInterrupt`` with
the rows so far in its ``result`` attribute. Errors are
:class:`ScenarioError` (the scenario), :class:`FmuError` (an FMU) and
:class:`SimulationError` (the run; its ``result`` holds the rows before the
failure), all :class:`WmrFmuError`, with the engine's messages.
"""

import json
import math
import os
import pathlib
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile

import numpy as np

from . import _native
from ._native import FmuError, ScenarioError, SimulationError, WmrFmuError

__all__ = ["simulate", "simulate_fmu", "sweep", "sweep_file_plan", "sweep_file_run", "Scenario", "builtin", "builtins", "fmus", "Result", "Builtin",
           "WmrFmuError", "ScenarioError", "FmuError", "SimulationError"]

_FMUS = pathlib.Path(__file__).resolve().parent / "fmus"


class Result(np.ndarray):
    """A run's rows: a structured array (``time``, then one field per
    recorded variable, ``instance.variable``) with the run's

    - ``units``: field name -> unit (or None),
    - ``summary``: steps, rows, end time and how the run ended,
    - ``events``: the Model Exchange events handled, (time, kind) pairs,
    - ``metrics``: the report's metrics (final error, max |τ| …) or None,
    - ``notes``: what the run does differently from what its settings may
      make one expect (the lines `harness run` prints),
    - ``log``: what the FMUs logged, ``"[instance] status (category):
      message"``, each instance's last 200 lines in order, instance by
      instance (the warnings and errors among them are also printed, as
      `harness run` and FMPy's logger print them).
    """

    def __array_finalize__(self, obj):
        for a in ("units", "summary", "events", "metrics", "notes", "log"):
            setattr(self, a, getattr(obj, a, None))


def _result(d):
    names = d.get("names") or ["time"]
    cols = d.get("columns") or [b""]
    arrays = [np.frombuffer(c, dtype=np.float64) if isinstance(c, bytes) else np.array(c, dtype=object)
              for c in cols]
    dtype = [(n, a.dtype) for n, a in zip(names, arrays)]
    out = np.empty(len(arrays[0]), dtype=dtype)
    for n, a in zip(names, arrays):
        out[n] = a
    r = out.view(Result)
    r.units = dict(zip(names, d.get("units") or [None]))
    r.summary = d.get("summary")
    r.events = list(d.get("events") or [])
    r.metrics = d.get("metrics")
    r.notes = list(d.get("notes") or [])
    r.log = list(d.get("log") or [])
    return r


class Builtin:
    """A built-in scenario (`harness list-builtins`), wired to the FMUs
    inside this package; :func:`simulate` takes it."""

    def __init__(self, name):
        text = _native.builtin_text(name)
        if text is None:
            raise ScenarioError(f"no built-in scenario {name!r}; there are {', '.join(builtins())}")
        self.name = name
        self.text = text

    def __repr__(self):
        return f"wmr_fmu.builtin({self.name!r})"


def builtin(name):
    """The built-in scenario ``name`` (``example1-nn``, ``example1-fl``,
    ``example2-nn``, ``example2-fl``), for :func:`simulate`."""
    return Builtin(name)


def builtins():
    """The built-in scenarios' names."""
    return list(_native.builtin_names())


class _Fmus:
    """The paper's FMUs inside this package: ``fmus.plant()``,
    ``fmus.controller()`` (FMI 2.0; ``fmi="3.0"`` for FMI 3.0), paths to
    the .fmu files that FMPy or any FMI tool loads."""

    @staticmethod
    def _path(model, fmi):
        if fmi not in ("2.0", "3.0"):
            raise FmuError(f"fmi must be \"2.0\" or \"3.0\", not {fmi!r}")
        p = _FMUS / ("fmi3" if fmi == "3.0" else "") / f"wmr_{model}.fmu"
        if not p.is_file():
            raise FmuError(f"{p} is not in this build of wmr_fmu: the wheel was built without the FMUs "
                           "(copy target/fmu into python/wmr_fmu/fmus before building it)")
        return p

    def plant(self, fmi="2.0"):
        """The robot with wheel slip (docs/model.md §2–4) as an FMU path."""
        return self._path("plant", fmi)

    def controller(self, fmi="2.0"):
        """The NN (or feedback-linearization) controller as an FMU path."""
        return self._path("controller", fmi)


fmus = _Fmus()


def _progress_callback(progress):
    if not progress:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        tqdm = None
    state = {}

    def cb(done, total):
        if total == 0:
            return
        if tqdm is not None:
            bar = state.get("bar") or state.setdefault("bar", tqdm(total=total, unit="step"))
            bar.update(done - bar.n)
        else:
            sys.stderr.write(f"\r{done}/{total} steps ({100 * done // total} %)")
    cb.state = state
    return cb


class Scenario:
    """A scenario built in Python, in the scenario TOML's layout (README
    "Scenarios"): instances, connections, parameters, the interface and the
    integrator; :func:`simulate` and :func:`sweep` take it, ``to_toml()``
    writes the file `harness run` reads and ``to_ssp(path)`` an SSP
    archive (with the FMUs inside) for OMSimulator and other SSP tools.

    >>> s = wmr_fmu.Scenario("loop", stop_time=10, step=0.001, auto_connect=True)
    >>> s.add("plant", wmr_fmu.fmus.plant(), slip_profile=1)
    >>> s.add("controller", wmr_fmu.fmus.controller(), law=0)
    >>> r = wmr_fmu.simulate(s)
    """

    def __init__(self, name="scenario", **settings):
        self.settings = {"name": name, **settings}
        self.instances = []
        self.connections = []

    def add(self, name, fmu, interface=None, **parameters):
        """An instance of ``fmu`` (a path) named ``name``, with its
        parameters; ``interface`` is ``"cs"`` or ``"me"``."""
        inst = {"name": name, "fmu": os.fspath(fmu)}
        if interface is not None:
            inst["interface"] = interface
        if parameters:
            inst["parameters"] = dict(parameters)
        self.instances.append(inst)
        return self

    def connect(self, source, target, gain=None, offset=None):
        """``source`` (``instance.output``) feeds ``target``
        (``instance.input``), optionally times ``gain`` plus ``offset``."""
        if gain is None and offset is None:
            self.connections.append(f"{source} -> {target}")
        else:
            c = {"from": source, "to": target}
            if gain is not None:
                c["gain"] = float(gain)
            if offset is not None:
                c["offset"] = float(offset)
            self.connections.append(c)
        return self

    def set(self, variable, value):
        """A parameter or start value, ``instance.variable``."""
        inst, var = variable.split(".", 1)
        for i in self.instances:
            if i["name"] == inst:
                i.setdefault("parameters", {})[var] = value
                return self
        raise ScenarioError(f"set {variable}: no instance {inst!r} (add it first)")

    def solver(self, method=None, rtol=None, atol=None, max_step=None):
        """The Model Exchange integrator: ``bdf``, ``esdirk34``, ``tr_bdf2``
        or ``tsit45``, and its tolerances."""
        for k, v in (("solver", method), ("rtol", rtol), ("atol", atol), ("max_step", max_step)):
            if v is not None:
                self.settings[k] = v
        return self

    def metrics(self, error, torques=(), finals=()):
        """The report's and the sweep's metrics: the tracking error's column
        (``instance.variable``), the torques' and the columns whose final
        values are reported."""
        self.settings["metrics"] = {"error": error, "torques": list(torques), "finals": list(finals)}
        return self

    def to_dict(self):
        d = dict(self.settings)
        d["instance"] = [dict(i) for i in self.instances]
        if self.connections:
            d["connections"] = [c for c in self.connections if isinstance(c, str)] or None
            tables = [c for c in self.connections if isinstance(c, dict)]
            if tables:
                d["connection"] = tables
        return {k: v for k, v in d.items() if v is not None}

    def to_toml(self, path=None):
        """The scenario as TOML text (written to ``path`` if given)."""
        text = _native.toml_of_json(json.dumps(self.to_dict()))
        if path is not None:
            pathlib.Path(path).write_text(text)
        return text

    def to_ssp(self, path):
        """The scenario as an SSP archive at ``path`` (its FMUs inside)."""
        _native.export_ssp(self.to_toml(), os.getcwd(), os.fspath(path))
        return pathlib.Path(path)


def sweep(scenario, grid, workers=0, stop_time=None):
    """Run ``scenario`` once per point of ``grid`` (``{"instance.variable":
    [values…]}``, the first key varying slowest) on ``workers`` threads (0:
    every core), in this process: the engine's sweep, as `harness sweep`
    runs it. Returns a structured array, one row per run: the parameters'
    values, the metrics (``final_error``, ``max_error_after_5s``,
    ``rms_error_after_10s``, ``max_abs_torque`` and the scenario's final
    values) and ``error`` (empty where the run worked). The scenario needs
    metrics (a ``[metrics]`` table, as the built-ins have)."""
    with tempfile.TemporaryDirectory(prefix="wmr-fmu-sweep-") as tmp:
        if isinstance(scenario, Builtin):
            # Its FMUs (relative names) are this package's.
            base = str(pathlib.Path(tmp) / f"{scenario.name}.toml")
            pathlib.Path(base).write_text(re.sub(r'^fmu = "([^"/]+\.fmu)"',
                                                 lambda m: f"fmu = {json.dumps(str(_FMUS / m.group(1)))}",
                                                 scenario.text, flags=re.M))
        elif isinstance(scenario, (Scenario, dict)):
            d = scenario.to_dict() if isinstance(scenario, Scenario) else scenario
            base = str(pathlib.Path(tmp) / "base.toml")
            pathlib.Path(base).write_text(_native.toml_of_json(json.dumps(d)))
        elif isinstance(scenario, (str, os.PathLike)):
            base = str(pathlib.Path(scenario).resolve())
        else:
            raise ScenarioError(f"a scenario is a path, a dict, a Scenario or wmr_fmu.builtin(...), "
                                f"not {type(scenario).__name__}")
        spec = {"name": "python-sweep", "base": base, "grid": {k: list(v) for k, v in grid.items()}}
        if stop_time is not None:
            spec["stop_time"] = float(stop_time)
        names, finals, rows = _native.sweep(_native.toml_of_json(json.dumps(spec)), os.getcwd(), int(workers))
    metrics = ["final_error", "max_error_after_5s", "rms_error_after_10s", "max_abs_torque", *finals]
    first = rows[0][0] if rows else [0.0] * len(names)
    dtype = ([(n, object if isinstance(v, str) else np.float64) for n, v in zip(names, first)]
             + [(m, np.float64) for m in metrics] + [("error", object)])
    out = np.empty(len(rows), dtype=dtype)
    for k, (params, ms, err) in enumerate(rows):
        out[k] = (*params, *ms, err)
    return out


def sweep_file_plan(path=None):
    """A sweep file's (`harness sweep`'s TOML; None: the built-in sweep)
    number of runs and CSV header, for distributing its runs (the Dask
    example, python/dask_sweep.py)."""
    return _native.sweep_file_plan(None if path is None else os.fspath(path))


def sweep_file_run(path, index):
    """Run ``index`` of a sweep file (None: the built-in sweep) in this
    process: its CSV row, exactly as ``harness sweep FILE --run K`` prints
    it (FMUs named without a folder are looked for in ``$WMR_FMU_DIR``)."""
    return _native.sweep_file_run(None if path is None else os.fspath(path), int(index))


def simulate(scenario, stop_time=None, step=None, set=None, record=None, solver=None, rtol=None,
             progress=False, *, start_time=None, record_interval=None, atol=None, max_step=None,
             debug_logging=False):
    """Run ``scenario`` in-process and return its rows as a :class:`Result`.

    ``scenario``: a path (TOML, ``.ssp``/``.ssd``, or one ``.fmu`` run alone
    with every output recorded), a dict in the scenario TOML's layout
    (relative FMU paths start from the current folder), or
    :func:`builtin`. The keywords override the scenario as `harness run`'s
    options do: ``stop_time``, ``step`` (the communication step),
    ``set`` (a dict ``{"instance.variable": value}`` or a list of
    ``"instance.variable=value"``), ``record`` (the variables to record),
    ``solver``/``rtol``/``atol``/``max_step`` (Model Exchange), and
    ``progress=True`` draws a progress bar (tqdm if installed).
    The FMUs' warnings and errors are printed on stderr (as `harness run`
    prints them); ``debug_logging=True`` switches the FMUs' debug logging on
    and prints every message they log (as `harness run -v`); either way the
    messages are on the result's ``log``.
    """
    if isinstance(set, dict):
        set = [f"{k}={v}" for k, v in set.items()]
    ov = dict(start_time=start_time, stop_time=stop_time, step=step, record_interval=record_interval,
              set=list(set) if set is not None else None, solver=solver, rtol=rtol, atol=atol,
              max_step=max_step)
    kw = dict(overrides=ov, record=list(record) if record is not None else None,
              progress=_progress_callback(progress), debug_logging=bool(debug_logging))
    if isinstance(scenario, Builtin):
        kw.update(text=scenario.text, base=str(_FMUS), origin=f"built-in {scenario.name}")
    elif isinstance(scenario, (dict, Scenario)):
        d = scenario.to_dict() if isinstance(scenario, Scenario) else scenario
        kw.update(text=_native.toml_of_json(json.dumps(d)), base=os.getcwd(), origin="scenario dict")
    elif isinstance(scenario, (str, os.PathLike)):
        kw.update(path=os.fspath(scenario))
    else:
        raise ScenarioError(f"a scenario is a path, a dict or wmr_fmu.builtin(...), not {type(scenario).__name__}")
    try:
        d = _native.run(**kw)
    except (KeyboardInterrupt, SimulationError) as e:
        if isinstance(getattr(e, "result", None), dict):
            e.result = _result(e.result)
        raise
    finally:
        bar = getattr(kw["progress"], "state", {}).get("bar")
        if bar is not None:
            bar.close()
    return _result(d)


def _description(filename):
    """The root element of an FMU's modelDescription.xml (a .fmu or a
    folder)."""
    p = pathlib.Path(filename)
    try:
        if p.is_dir():
            return ET.parse(p / "modelDescription.xml").getroot()
        with zipfile.ZipFile(p) as z:
            return ET.fromstring(z.read("modelDescription.xml"))
    except (OSError, KeyError, zipfile.BadZipFile, ET.ParseError) as e:
        raise FmuError(f"{p}: no readable modelDescription.xml ({e})") from None


def _auto_interval(t):
    """FMPy's `auto_interval`: a round interval that divides t into 500 to
    1000 steps (fmpy.util)."""
    h = 10 ** (round(math.log10(t)) - 3)
    n = t / h
    if n >= 2500:
        h *= 5
    elif n >= 2000:
        h *= 4
    elif n >= 1000:
        h *= 2
    elif n <= 200:
        h /= 5
    elif n <= 500:
        h /= 2
    return h


def simulate_fmu(filename, start_time=None, stop_time=None, step_size=None, output_interval=None,
                 start_values=None, input=None, output=None, fmi_type=None, relative_tolerance=None,
                 **fmpy_options):
    """One FMU with the names and meanings of ``fmpy.simulate_fmu``: an FMPy
    user changes the import. Returns a structured array with ``time`` and
    the recorded variables' plain names (FMPy's layout).

    - ``start_time``/``stop_time``: else the DefaultExperiment's, else 0 and
      start + 1 s.
    - ``output_interval``: the rows' interval. Co-Simulation steps at it
      (default: the FMU's ``fixedInternalStepSize`` or DefaultExperiment
      ``stepSize``, doubled until at most 1000 steps, else FMPy's
      ``auto_interval``); Model Exchange records at it (default: FMPy's
      ``step_size`` rule, 10^(round(log10 span) − 3), doubled likewise).
    - ``start_values``: ``{name: value}``; ``input``: a structured array
      with ``time`` and one field per input, interpolated as FMPy does;
      ``output``: the variables to record (default: every output).
    - ``fmi_type``: ``"CoSimulation"`` or ``"ModelExchange"`` (default: CS
      where the FMU has it); ``relative_tolerance``: the Model Exchange
      integrator's (default the DefaultExperiment's, else 1e-5 as FMPy).

    Where it differs from FMPy: Model Exchange is integrated by the
    master's error-controlled BDF (``step_size`` sets only the default
    output interval; ``solver`` may be FMPy's ``"CVode"`` only; the result
    agrees with CVode within the tolerance); the rows at an event are not
    doubled (``record_events=True`` is refused, FMPy's default is not
    applied); ``validate=False`` is refused (the master always checks);
    every value is a float64 (FMPy keeps Integer and Boolean types).
    ``debug_logging=True`` switches the FMU's debug logging on and prints its
    messages, as FMPy's does. FMPy's options for its own machinery (``fmi_call_logger``, ``fmu_instance``,
    ``remote_platform`` …) are refused by name.
    """
    bad = sorted(set(fmpy_options) - {"solver", "validate", "record_events", "debug_logging"})
    if bad:
        raise ScenarioError(f"simulate_fmu does not take {', '.join(bad)} (FMPy's options for its own machinery; "
                            f"wmr_fmu runs the FMU in its Rust master)")
    # Accepted only where the master does what they ask: FMPy's default
    # solver (an error-controlled integrator; the master's BDF stands in),
    # rows at events not doubled, start values always checked.
    if fmpy_options.get("solver", "CVode") != "CVode":
        raise ScenarioError(f"solver={fmpy_options['solver']!r}: Model Exchange is integrated by the master's "
                            "error-controlled BDF (FMPy's 'CVode' stands for it); a fixed-step 'Euler' is not offered")
    if fmpy_options.get("record_events") is True:
        raise ScenarioError("record_events=True: the master records one row per output point and does not double "
                            "the rows at events (pass record_events=False)")
    if fmpy_options.get("validate") is False:
        raise ScenarioError("validate=False: the master always checks the FMU and the start values "
                            "(an unknown start value is an error)")
    md = _description(filename)
    de = md.find("DefaultExperiment")
    dattr = (lambda k: float(de.get(k)) if de is not None and de.get(k) is not None else None)
    has_cs, has_me = md.find("CoSimulation") is not None, md.find("ModelExchange") is not None
    if fmi_type is None:
        fmi_type = "CoSimulation" if has_cs else "ModelExchange"
    if fmi_type not in ("CoSimulation", "ModelExchange"):
        raise ScenarioError(f'fmi_type must be "CoSimulation" or "ModelExchange", not {fmi_type!r}')
    start = float(start_time) if start_time is not None else (dattr("startTime") or 0.0)
    stop = float(stop_time) if stop_time is not None else (dattr("stopTime") if dattr("stopTime") is not None
                                                           else start + 1.0)
    span = stop - start
    if output_interval is None:
        if fmi_type == "CoSimulation":
            cs = md.find("CoSimulation")
            fixed = cs.get("fixedInternalStepSize") if cs is not None else None
            output_interval = float(fixed) if fixed is not None else dattr("stepSize")
        else:
            output_interval = float(step_size) if step_size is not None else 10 ** (round(math.log10(span)) - 3)
        if output_interval is not None:
            while span / output_interval > 1000:
                output_interval *= 2
        else:
            output_interval = _auto_interval(span)
    output_interval = float(output_interval)
    if relative_tolerance is not None and fmi_type == "CoSimulation":
        raise ScenarioError("relative_tolerance applies to Model Exchange here: the master gives a Co-Simulation "
                            "FMU no tolerance (FMPy passes it to fmi2SetupExperiment)")
    rtol = relative_tolerance if relative_tolerance is not None else (dattr("tolerance") or 1e-5)
    values = [f"{k}={_value_text(v)}" for k, v in (start_values or {}).items()]
    instance = _native.fmu_instance_name(os.fspath(filename))
    if output is not None:
        # FMPy records in the model description's order, whatever the order asked.
        order = {v.get("name"): k for k, v in enumerate(md.find("ModelVariables") or [])}
        missing = [n for n in output if n not in order]
        if missing:
            raise ScenarioError(f"output: the FMU has no variable {', '.join(map(repr, missing))}")
        output = sorted(output, key=order.get)
    kw = dict(overrides=dict(start_time=start, stop_time=stop, step=output_interval, record_interval=output_interval,
                             set=values, rtol=float(rtol) if fmi_type == "ModelExchange" else None),
              record=[f"{instance}.{n}" for n in output] if output is not None else None,
              interface="me" if fmi_type == "ModelExchange" else "cs", path=os.fspath(filename),
              grid_steps=True, debug_logging=bool(fmpy_options.get("debug_logging", False)))
    with tempfile.TemporaryDirectory(prefix="wmr-fmu-input-") as tmp:
        if input is not None:
            kw["inputs"] = _input_table(input, pathlib.Path(tmp) / "input.csv")
        d = _native.run(**kw)
    r = _result(d)
    plain = [n.split(".", 1)[1] if n.startswith(instance + ".") else n for n in r.dtype.names]
    out = np.asarray(r).copy()
    out.dtype.names = plain
    return out


def _value_text(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _input_table(signals, path):
    """FMPy's ``input`` array as the master's signal table (a CSV with
    ``time`` and one column per input, every value's shortest repr, which
    reads back bit for bit)."""
    names = signals.dtype.names
    if not names or names[0] != "time":
        raise ScenarioError("input: a structured array whose first field is 'time' (FMPy's layout)")
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for row in signals:
            f.write(",".join(repr(float(x)) for x in row) + "\n")
    return str(path)
