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
import os
import pathlib
import sys

import numpy as np

from . import _native
from ._native import FmuError, ScenarioError, SimulationError, WmrFmuError

__all__ = ["simulate", "builtin", "builtins", "fmus", "Result", "Builtin",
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
      make one expect (the lines `harness run` prints).
    """

    def __array_finalize__(self, obj):
        for a in ("units", "summary", "events", "metrics", "notes"):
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


def simulate(scenario, stop_time=None, step=None, set=None, record=None, solver=None, rtol=None,
             progress=False, *, start_time=None, record_interval=None, atol=None, max_step=None):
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
    """
    if isinstance(set, dict):
        set = [f"{k}={v}" for k, v in set.items()]
    ov = dict(start_time=start_time, stop_time=stop_time, step=step, record_interval=record_interval,
              set=list(set) if set is not None else None, solver=solver, rtol=rtol, atol=atol,
              max_step=max_step)
    kw = dict(overrides=ov, record=list(record) if record is not None else None,
              progress=_progress_callback(progress))
    if isinstance(scenario, Builtin):
        kw.update(text=scenario.text, base=str(_FMUS), origin=f"built-in {scenario.name}")
    elif isinstance(scenario, dict):
        kw.update(text=_native.toml_of_json(json.dumps(scenario)), base=os.getcwd(), origin="scenario dict")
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
