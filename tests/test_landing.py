"""Full flights from the TAEM interface to touchdown (issue limits: 500-4,000 ft past the threshold,
within 30 ft of the centreline, sink <= 5 ft/s, 170-215 KEAS, roll within 5 deg, sideslip within 3 deg)."""

import numpy as np
import pytest

from flightctl.autopilot.smc import SmcAutopilot
from flightctl.loop import fly
from flightctl.metrics import touchdown_check
from flightctl.scenario import load_scenario

# The SMC/SMDO nominal touchdown as flown when this test was written (light Dryden turbulence,
# seed 1). Behaviour-preserving changes (speed-ups, refactoring) must reproduce it to round-off;
# a deliberate change of the flight updates these numbers in the same commit.
NOMINAL_SMC_TOUCHDOWN = {
    "t_s": 304.09166666666664,
    "sink_rate_fps": 2.2581615341865984,
    "keas_kt": 177.1696684180751,
    "x_rwy_ft": 2745.1204412595494,
    "y_rwy_ft": -10.69644919072698,
    "phi_deg": 2.8024705750952683,
    "beta_deg": 0.9258342490069021,
}


@pytest.fixture(scope="module")
def nominal_smc():
    return fly(load_scenario("nominal"), SmcAutopilot())


def test_smc_nominal_lands_within_every_limit(nominal_smc):
    r = nominal_smc
    assert r.status == "landed", r.summary["reason"]
    check = touchdown_check(r.summary["touchdown"])
    assert check["all_pass"], {k: v for k, v in check["checks"].items() if not v["pass"]}


def test_nominal_touchdown_unchanged_beyond_round_off(nominal_smc):
    td = nominal_smc.summary["touchdown"]
    for key, value in NOMINAL_SMC_TOUCHDOWN.items():
        assert td[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key


def test_flights_are_deterministic(nominal_smc):
    again = fly(load_scenario("nominal"), SmcAutopilot())
    for col in ("h_rwy_ft", "nz_g", "rudder_cmd_deg", "wind_down_fps"):
        assert np.array_equal(again[col], nominal_smc[col]), col
