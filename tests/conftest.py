"""Shared fixtures: NASA's HL-20 model, which the repository carries (aircraft/hl20/source), and the
platform the stored flight digests were written on."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
HL20_DML = ROOT / "aircraft" / "hl20" / "source" / "HL20_aero.dml"
HL20_DML_SHA256 = "8c34d52b4cc3aac5c72daa85a61f2b23daee3034949a5e8d72d4d06049e5ed09"  # NASA's DAVEtools file, Mod L
DIGESTS = ROOT / "tests" / "data" / "flight_digests.json"


@pytest.fixture(scope="session")
def dave_model():
    from flightctl.vehicle import daveml

    return daveml.load(HL20_DML)


@pytest.fixture(scope="session")
def this_platform():
    from flightctl.flight.results import platform_fingerprint

    return platform_fingerprint()


@pytest.fixture
def digests_platform(this_platform):
    """The platform that wrote tests/data/flight_digests.json; skips a test of bit-identity on any
    other (flightctl.flight.results.platform_fingerprint: libm and JSBSim's version decide the last bits)."""
    recorded = json.loads(DIGESTS.read_text())["_platform"]
    if this_platform != recorded:
        pytest.skip(f"recorded on another platform ({recorded}; here {this_platform}): bit-identity holds per "
                    "platform; python tools/flight_digests.py --write records this one")
    return recorded
