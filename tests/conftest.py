"""Shared fixtures: where the packaged FMUs are.

`cargo xtask test` builds them and passes their paths in WMR_FMU_<ID>;
running pytest by hand after `cargo xtask fmu` finds them in target/fmu.
"""

import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def fmu_path(identifier: str) -> pathlib.Path:
    path = pathlib.Path(
        os.environ.get(f"WMR_FMU_{identifier.upper()}", ROOT / "target" / "fmu" / f"{identifier}.fmu")
    )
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
def harness_bin() -> pathlib.Path:
    path = pathlib.Path(os.environ.get("WMR_HARNESS", ROOT / "target" / "release" / "harness"))
    if not path.is_file():
        pytest.fail(f"{path} does not exist: run `cargo build --release -p harness` first")
    return path
