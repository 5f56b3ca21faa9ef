"""Every shipped scenario flown with every autopilot is bit-identical to the stored digests
(tests/data/flight_digests.json, written by tools/flight_digests.py): a refactoring or speed-up
changes no number of any flight. A change that alters flights on purpose rewrites the file in the
same commit and says so. Bit-identity holds on one platform (the C library's libm rounds by CPU:
flightctl.flight.results.platform_fingerprint); the file names the platform that wrote it, and elsewhere
these comparisons are skipped, saying why."""

import json
from pathlib import Path

import pytest

from flightctl.control import autopilot_names, make_autopilot
from flightctl.flight.loop import fly
from flightctl.flight.results import platform_fingerprint
from flightctl.flight.scenario import list_scenarios, load_scenario

STORED = json.loads((Path(__file__).parent / "data" / "flight_digests.json").read_text())
PLATFORM = STORED.pop("_platform")


def test_the_digests_cover_every_shipped_flight():
    assert set(STORED) == {f"{n}/{c}" for n, _ in list_scenarios() for c in autopilot_names()}
    assert set(PLATFORM) == {"jsbsim", "libc", "machine", "libm"}


def test_the_platform_fingerprint_is_repeatable(this_platform):
    assert platform_fingerprint() == this_platform and len(this_platform["libm"]) == 16


@pytest.mark.parametrize("key", sorted(STORED))
def test_flight_is_bit_identical_to_its_digest(key, digests_platform):
    name, ctl = key.split("/")
    r = fly(load_scenario(name), make_autopilot(ctl))
    want = STORED[key]
    assert (r.status, r.summary["metadata"]["physics_steps"]) == (want["status"], want["physics_steps"])
    assert r.digest() == want["digest"]
