"""Error-controlled communication steps (`step_control = { tol = … }`):
steps rejected, rolled back through the FMU states and retried smaller
where a coupling output leaves what its input assumed over the step; the
steps land on the recorded rows. Against the continuous-time loop, per
tolerance, beside fixed steps (README's table)."""

import os
import pathlib
import re
import subprocess

import numpy as np

import results
import types_fmus
from conftest import readme_states
from test_extrapolation import error_against
from test_model_exchange import monolithic

ROOT = pathlib.Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "harness" / "scenarios" / "step-control" / "example1-nn-tol1e-4.toml"
FIXED = ROOT / "harness" / "scenarios" / "example1-nn.toml"


def run(harness_bin, fmu_dir, tmp_path, path, name, *extra, ok=True):
    out = tmp_path / name
    p = subprocess.run([str(harness_bin), "run", str(path), "--no-plots", "--out", str(out), *extra],
                       capture_output=True, text=True, env={**os.environ, "WMR_FMU_DIR": str(fmu_dir)})
    if not ok:
        assert p.returncode != 0, p.stdout
        return p.stderr
    assert p.returncode == 0, p.stderr
    return results.read(out / "results.csv"), p.stdout + p.stderr


def stats(log):
    m = re.search(r"step control: (\d+) steps accepted \(([0-9.e-]+) s to ([0-9.e-]+) s\), (\d+) rejected, "
                  r"(\d+) retried after fmi2Discard, (\d+) accepted at min_step", log)
    assert m, log
    return {"accepted": int(m[1]), "smallest": float(m[2]), "largest": float(m[3]), "rejected": int(m[4]),
            "discarded": int(m[5]), "forced": int(m[6])}


def with_tol(tmp_path, tol, extrapolation="linear"):
    text = SCENARIO.read_text().replace("tol = 1e-4", f"tol = {tol:g}")
    text = text.replace('input_extrapolation = "linear"', f'input_extrapolation = "{extrapolation}"')
    path = tmp_path / f"tol-{tol:g}-{extrapolation}.toml"
    path.write_text(text)
    return path


def test_rows_land_on_the_recording_points_and_the_log_counts_the_steps(harness_bin, plant_fmu, tmp_path):
    ours, log = run(harness_bin, plant_fmu.parent, tmp_path, SCENARIO, "sc", "--stop", "4")
    fixed, _ = run(harness_bin, plant_fmu.parent, tmp_path, FIXED, "fixed", "--stop", "4")
    assert len(ours["time"]) == len(fixed["time"]) == 401
    assert np.abs(ours["time"] - fixed["time"]).max() < 1e-12
    st = stats(log)
    assert st["rejected"] > 0 and st["largest"] > st["smallest"], st
    assert st["largest"] <= 0.01 + 1e-12 and st["smallest"] >= 1e-6 * (1 - 1e-9), st
    # The slip's onset just after t = 2 s is a jump no step can follow
    # (docs/model.md §4): the step shrinks to min_step there, and no
    # further.
    assert st["forced"] >= 1 and st["smallest"] <= 1e-6 * (1 + 1e-9), st
    assert "step control: tolerance 1e-4" in log, log


def test_step_control_against_the_continuous_loop(harness_bin, plant_fmu, tmp_path):
    """Example 1, 10 s: max |P − P_continuous| and the steps taken, for
    three tolerances (ramped inputs) beside fixed steps."""
    ref = monolithic(1, 0, 10.0, tmp_path)
    table = []
    for h in (0.001, 0.0001):
        cs, log = run(harness_bin, plant_fmu.parent, tmp_path, FIXED, f"fixed-{h}", "--stop", "10", "--step",
                      str(h), "--record-interval", "0.01", "--input-extrapolation", "linear")
        table.append((f"fixed {h * 1e3:g} ms, linear", round(10 / h), error_against(ref, cs)[0]))
    errors, steps = [], []
    for tol in (1e-3, 1e-4, 1e-5):
        cs, log = run(harness_bin, plant_fmu.parent, tmp_path, with_tol(tmp_path, tol), f"tol-{tol}", "--stop",
                      "10")
        st = stats(log)
        e = error_against(ref, cs)[0]
        errors.append(e)
        steps.append(st["accepted"] + st["rejected"])
        table.append((f"tol {tol:g}, linear", st["accepted"], e))
        print(f"tol {tol:g}: {st}")
    for name, n, e in table:
        print(f"| {name} | {n} | {e * 1e3:.4f} mm |")
    # A tighter tolerance: smaller errors, more steps.
    assert errors[0] > errors[1] > errors[2], errors
    assert steps[0] < steps[1] < steps[2], steps
    for name, n, e in table:
        readme_states(f"| {name} | {n} | {e * 1e3:.3f} |")
    readme_states(f"within {errors[2] * 1e6:.1f} µm of the continuous loop in {table[-1][1]:,} steps")
    readme_states(f"is {table[1][2] * 1e3:.3f} mm away after {table[1][1]:,}")


def test_what_step_control_cannot_do_is_refused(harness_bin, plant_fmu, tmp_path):
    # An FMU that cannot roll back.
    gain = types_fmus.build("loopgain3", tmp_path / "gain")
    text = (f'name = "g"\nstop_time = 1.0\nstep = 0.01\nstep_control = {{ tol = 1e-3 }}\n'
            f'[[instance]]\nname = "g1"\nfmu = "{gain}"\n')
    path = tmp_path / "gain.toml"
    path.write_text(text)
    err = run(harness_bin, plant_fmu.parent, tmp_path, path, "gain", ok=False)
    assert 'instance g1 declares canGetAndSetFMUstate="false"' in err, err
    # Model Exchange, Jacobi, multi-rate, a bad tolerance.
    base = SCENARIO.read_text()
    for change, message in [
        (('name = "plant"', 'name = "plant"\ninterface = "me"'), "instance plant runs as Model Exchange"),
        (('auto_connect = true', 'auto_connect = true\nalgorithm = "jacobi"'), "step_control runs Gauss-Seidel"),
        (('name = "controller"', 'name = "controller"\nstep_multiple = 5'), "has step_multiple = 5"),
        (("tol = 1e-4", "tol = -1"), "step_control tol -1 must be positive"),
        (("min_step = 1e-6", "min_step = 0.1"), "step_control needs 0 < min_step <= step <= max_step"),
    ]:
        p = tmp_path / "bad.toml"
        p.write_text(base.replace(*change))
        err = run(harness_bin, plant_fmu.parent, tmp_path, p, "bad", ok=False)
        assert message in err, (change, err)
    # A max_step beyond the rows is said, not silently capped.
    p = tmp_path / "long.toml"
    p.write_text(base.replace("min_step = 1e-6", "min_step = 1e-6, max_step = 0.05"))
    _, log = run(harness_bin, plant_fmu.parent, tmp_path, p, "long", "--stop", "0.1")
    assert "max_step 0.05 s is longer than the recording interval 0.01 s" in log, log
    # SSP has no place for it.
    p = subprocess.run([str(harness_bin), "export-ssp", str(SCENARIO), "--out", str(tmp_path / "x.ssp")],
                       capture_output=True, text=True, env={**os.environ, "WMR_FMU_DIR": str(plant_fmu.parent)})
    assert p.returncode != 0 and "sets step_control" in p.stderr, p.stderr
