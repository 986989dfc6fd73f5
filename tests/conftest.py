"""Shared fixtures: where the packaged FMUs are.

`cargo xtask test` builds them and passes their paths in WMR_FMU_<ID>;
running pytest by hand after `cargo xtask fmu` finds them in target/fmu.
"""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def fmu_path(identifier: str, fmi3: bool = False) -> pathlib.Path:
    default = ROOT / "target" / "fmu" / ("fmi3" if fmi3 else "") / f"{identifier}.fmu"
    var = f"WMR_FMU{'3' if fmi3 else ''}_{identifier.upper()}"
    path = pathlib.Path(os.environ.get(var, default))
    if not path.is_file():
        pytest.fail(f"{path} does not exist: run `cargo xtask fmu` first")
    return path


@pytest.fixture(scope="session")
def plant_fmu() -> pathlib.Path:
    return fmu_path("wmr_plant")


@pytest.fixture(scope="session")
def controller_fmu() -> pathlib.Path:
    return fmu_path("wmr_controller")


@pytest.fixture(scope="session")
def plant_fmu3() -> pathlib.Path:
    return fmu_path("wmr_plant", fmi3=True)


@pytest.fixture(scope="session")
def controller_fmu3() -> pathlib.Path:
    return fmu_path("wmr_controller", fmi3=True)


@pytest.fixture(scope="session")
def harness_bin() -> pathlib.Path:
    path = pathlib.Path(os.environ.get("WMR_HARNESS", ROOT / "target" / "release" / "harness"))
    if not path.is_file():
        pytest.fail(f"{path} does not exist: run `cargo build --release -p harness` first")
    return path


def readme_states(text):
    """The README states this figure (as the test that measures it formats
    it): a number in the README that no command checks goes stale."""
    readme = (ROOT / "README.md").read_text()
    flat = " ".join(readme.split())
    assert text in flat, f"README.md does not state {text!r}: update it with the figure this test measured"


@pytest.fixture(scope="session")
def cofmupy_python() -> pathlib.Path:
    """The Python of CoFmuPy's venv (`cargo xtask test` makes it in
    target/cofmupy and passes it in WMR_COFMUPY_PYTHON)."""
    path = pathlib.Path(os.environ.get("WMR_COFMUPY_PYTHON", ROOT / "target" / "cofmupy" / "bin" / "python"))
    if not path.is_file():
        pytest.fail(f"{path} does not exist: `cargo xtask test` makes CoFmuPy's venv")
    return path


def cofmupy(python, specs):
    """CoFmuPy's runs (tests/cofmupy_run.py) of `specs`, in one process:
    for each, its times, outputs and fmi*DoStep count."""
    import json
    import subprocess

    p = subprocess.run([str(python), str(ROOT / "tests" / "cofmupy_run.py"), json.dumps(specs)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def pytest_collection_modifyitems(session, config, items):
    """The test that builds and installs the Python package (minutes: cargo,
    a fresh venv) first, so that with pytest-xdist it runs beside the rest
    instead of after it."""
    items.sort(key=lambda item: item.nodeid.split("::")[0] != "tests/test_python_package.py")
