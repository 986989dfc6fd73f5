"""The Python package (issue 28): the wheel users install (`cargo xtask
wheel`: abi3, its native module linked for glibc 2.17 like the FMUs, passed
in WMR_WHEEL) installed into a fresh venv (no editable install, nothing of
the source tree on sys.path) with only numpy, pytest, FMPy (to compare
with), matplotlib (the README's example) and Dask (the distributed sweep)
beside it, and the package's own suite (python/tests) run there against the
CLI built for this run; and the wheel `pip install ./python` builds, which
must give the same results."""

import os
import pathlib
import shutil
import subprocess
import sys

import me_fmus
import pytest
from conftest import ROOT, fmu_path
from test_readme import snippet


def test_the_wheel_installs_into_a_fresh_venv_and_passes_its_own_tests(tmp_path, harness_bin):
    # The paper's FMUs go inside the package (the folder is ignored by git).
    fmus = ROOT / "python" / "wmr_fmu" / "fmus"
    (fmus / "fmi3").mkdir(parents=True, exist_ok=True)
    for name in ("wmr_plant", "wmr_controller"):
        shutil.copyfile(fmu_path(name), fmus / f"{name}.fmu")
        shutil.copyfile(fmu_path(name, fmi3=True), fmus / "fmi3" / f"{name}.fmu")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    # The wheel as `pip install ./python` builds it (PEP 517: pip fetches
    # maturin into an isolated build environment, which runs cargo).
    wheels = tmp_path / "wheels"
    p = subprocess.run([str(py), "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(ROOT / "python")],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-3000:]
    (built_by_pip,) = wheels.glob("wmr_fmu-*-cp39-abi3-*.whl")
    # The wheel to ship: for every CPython >= 3.9 on Linux x86-64 with glibc
    # 2.17 or newer (xtask/tests/packaging.rs checks its symbol versions).
    if "WMR_WHEEL" not in os.environ:
        pytest.fail("WMR_WHEEL is not set: run `cargo xtask wheel` and set it to the wheel it wrote")
    wheel = pathlib.Path(os.environ["WMR_WHEEL"])
    tags = wheel.name.removesuffix(".whl").split("-")[2:]
    assert wheel.name.startswith("wmr_fmu-") and tags[:2] == ["cp39", "abi3"], wheel.name
    assert "manylinux2014_x86_64" in tags[2].split("."), wheel.name
    pins = [line.strip() for line in (ROOT / "tests" / "requirements.txt").read_text().splitlines()
            if line.startswith(("numpy==", "pytest==", "fmpy==", "dask[distributed]=="))] + ["matplotlib==3.11.2"]
    p = subprocess.run([str(py), "-m", "pip", "install", "-q", str(wheel), *pins], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-3000:]
    test_fmus = tmp_path / "test-fmus"
    test_fmus.mkdir()
    for model in ("misbehaving", "vanderpol"):
        me_fmus.build(model, test_fmus)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "WMR_FMU_DIR")}
    env.update(WMR_HARNESS=str(harness_bin), WMR_SCENARIOS=str(ROOT / "harness" / "scenarios"),
               WMR_TEST_FMUS=str(test_fmus), WMR_SOURCE=str(ROOT))
    p = subprocess.run([str(py), "-m", "pytest", "-q", "-p", "no:cacheprovider", "--import-mode=importlib",
                        str(ROOT / "python" / "tests")], capture_output=True, text=True, cwd=tmp_path, env=env)
    print(p.stdout[-2000:])
    assert p.returncode == 0, p.stdout[-6000:] + p.stderr[-2000:]
    assert " passed" in p.stdout and "failed" not in p.stdout
    # The README's "From Python" example, as a user runs it after `pip install`.
    p = subprocess.run([str(py), "-c", snippet("from-python")], capture_output=True, text=True, cwd=tmp_path,
                       env=env)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stdout.strip() == snippet("from-python-output").strip(), p.stdout
    assert (tmp_path / "from-python.png").stat().st_size > 5000
    # The stubs and the typed marker are in the wheel.
    import zipfile
    names = zipfile.ZipFile(wheel).namelist()
    assert {"wmr_fmu/__init__.pyi", "wmr_fmu/py.typed", "wmr_fmu/fmus/wmr_plant.fmu",
            "wmr_fmu/fmus/fmi3/wmr_controller.fmu"} <= set(names), names

    # pip's own build gives the same results as the shipped wheel.
    run = ("import sys, numpy, wmr_fmu; r = wmr_fmu.simulate(wmr_fmu.builtin('example1-nn'), stop_time=1.0); "
           "numpy.save(sys.argv[1], r)")
    subprocess.run([str(py), "-c", run, str(tmp_path / "shipped.npy")], check=True, cwd=tmp_path, env=env)
    p = subprocess.run([str(py), "-m", "pip", "install", "-q", "--force-reinstall", "--no-deps", str(built_by_pip)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-3000:]
    subprocess.run([str(py), "-c", run, str(tmp_path / "pip.npy")], check=True, cwd=tmp_path, env=env)
    import numpy
    shipped, by_pip = numpy.load(tmp_path / "shipped.npy"), numpy.load(tmp_path / "pip.npy")
    assert len(shipped) > 50 and shipped.dtype == by_pip.dtype
    assert shipped.tobytes() == by_pip.tobytes()
