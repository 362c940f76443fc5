"""Fixtures of the Python tests. Nothing is built here: test.sh builds the
FMU (`cargo fmu`) before pytest runs; a missing FMU
or reference binary is a failure, not a skip."""

import shutil
import sys
import tempfile
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from helpers import FMU_PATH, TRMS_BIN, built  # noqa: E402


@pytest.fixture(scope="session")
def fmu_path():
    return built(FMU_PATH, "cargo fmu")


@pytest.fixture(scope="session", autouse=True)
def _fmu_is_built(fmu_path):
    """Every test needs the FMU: without it each one fails with the message
    above (never a silent skip)."""
    return fmu_path


@pytest.fixture(scope="session")
def trms_bin():
    return built(TRMS_BIN, "cargo build --release -p trms-tools --bin trms")


@pytest.fixture(scope="session")
def model_description(fmu_path):
    from fmpy import read_model_description
    return read_model_description(str(fmu_path))


@pytest.fixture(scope="session")
def unzipped(fmu_path):
    """The FMU extracted once, for the low-level (FMU2Slave) tests."""
    from fmpy import extract
    d = extract(str(fmu_path), unzipdir=tempfile.mkdtemp(prefix="trms-fmu-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture
def new(model_description, unzipped):
    """A factory of instances (fmu_api.Slave), all freed at the end of the
    test."""
    from fmu_api import Slave
    made = []

    def make(**kwargs):
        s = Slave(model_description, unzipped, **kwargs)
        made.append(s)
        return s
    yield make
    for s in made:
        s.free()
