"""Full flights from the TAEM interface to touchdown (issue limits: 500-4,000 ft past the threshold,
within 30 ft of the centreline, sink <= 5 ft/s, 170-215 KEAS, roll within 5 deg, sideslip within 3 deg)."""

import numpy as np
import pytest

from flightctl.control.pid import PidAutopilot
from flightctl.control.smc_autopilot import SmcAutopilot, SmcConfig
from flightctl.flight.loop import fly
from flightctl.analysis.metrics import touchdown_check
from flightctl.flight.scenario import load_scenario

# The SMC/SMDO nominal touchdown as flown when this test was written (light Dryden turbulence,
# seed 1). Behaviour-preserving changes (speed-ups, refactoring) must reproduce it to round-off;
# a deliberate change of the flight updates these numbers in the same commit. Recorded on the
# platform that wrote tests/data/flight_digests.json (flightctl.flight.results.platform_fingerprint):
# where libm rounds differently the closed loop in turbulence lands elsewhere (flightctl 0.8.0 on the
# platform before this one: t 316.475 s, 2.46 ft/s, 200.6 KEAS, x 2,443 ft; on this one 316.458 s,
# 2.35 ft/s, 202.8 KEAS, x 2,438 ft), and the comparison is skipped.
NOMINAL_SMC_TOUCHDOWN = {
    "t_s": 316.46666666666664,
    "sink_rate_fps": 2.5016144517698393,
    "keas_kt": 200.7232697376901,
    "x_rwy_ft": 2441.854739958078,
    "y_rwy_ft": 0.7202100908452849,
    "phi_deg": -0.09189436242660105,
    "beta_deg": 0.7303457788953751,
}


@pytest.fixture(scope="module")
def nominal_smc():
    return fly(load_scenario("nominal"), SmcAutopilot())


def test_smc_nominal_lands_within_every_limit(nominal_smc):
    r = nominal_smc
    assert r.status == "landed", r.summary["reason"]
    check = touchdown_check(r.summary["touchdown"])
    assert check["all_pass"], {k: v for k, v in check["checks"].items() if not v["pass"]}


def test_nominal_touchdown_unchanged_beyond_round_off(digests_platform, nominal_smc):
    td = nominal_smc.summary["touchdown"]
    for key, value in NOMINAL_SMC_TOUCHDOWN.items():
        assert td[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key


def test_flights_are_deterministic(nominal_smc):
    again = fly(load_scenario("nominal"), SmcAutopilot())
    for col in ("h_rwy_ft", "nz_g", "rudder_cmd_deg", "wind_down_fps"):
        assert np.array_equal(again[col], nominal_smc[col]), col


def test_smc_seed_gust_survives_and_lands_within_every_limit():
    """The seed's severe case: 25 deg of angle of attack imposed for 3 s at 185 s."""
    r = fly(load_scenario("seed-gust"), SmcAutopilot())
    on = r["alpha_imposed_active"] > 0.5
    t_on = r["t_s"][on]
    # within one recorded row (the recorder may run below the physics rate)
    dt_row = float(r["t_s"][1] - r["t_s"][0])
    assert t_on[0] == pytest.approx(185.0, abs=dt_row + 1e-9) and t_on[-1] == pytest.approx(188.0, abs=dt_row + 1e-9)
    assert r.status == "landed", r.summary["reason"]
    check = touchdown_check(r.summary["touchdown"])
    assert check["all_pass"], {k: v for k, v in check["checks"].items() if not v["pass"]}


def test_pid_nominal_lands_within_every_limit():
    """The gain-scheduled PID baseline through the same guidance, plant and allocator."""
    r = fly(load_scenario("nominal"), PidAutopilot())
    assert r.status == "landed", r.summary["reason"]
    check = touchdown_check(r.summary["touchdown"])
    assert check["all_pass"], {k: v for k, v in check["checks"].items() if not v["pass"]}


def test_nominal_approach_keeps_the_profile_glideslope(nominal_smc):
    """The nominal's 5-kt quartering wind (3.2 kt of headwind) is below the 10-kt headwind threshold: the 20-deg outer
    glideslope, no minimum entry point, no track kept (docs/guidance.md 3.4a, 4)."""
    ap = nominal_smc.summary["approach"]
    assert ap["gamma_ogs_deg"] == 20.0 and ap["energy_track_kept_ft"] == 0.0
    assert abs(ap["dx_aim_ft"]) < 100.0


def test_windshear_flies_the_headwind_glideslope_with_the_energy_kept():
    """The windshear's 36-kt headwind aloft: the minimum entry point keeps the track it saves as
    energy, the outer glideslope over the ground is steepened (closed form at 36 kt: 21.6 deg), and
    the touchdown is inside every limit (held-out seeds 1001-1020: 17 of 20 per autopilot,
    docs/landing.md)."""
    r = fly(load_scenario("windshear"), SmcAutopilot())
    ap = r.summary["approach"]
    assert ap["energy_track_kept_ft"] > 0.0 and r.summary["hac"]["x_exit_ft"] == -28000.0
    assert 21.0 < ap["gamma_ogs_deg"] < 21.8
    assert ap["dv_kt"] == 25.0  # the speed allowance's cap
    assert r.status == "landed", r.summary["reason"]
    check = touchdown_check(r.summary["touchdown"])
    assert check["all_pass"], {k: v for k, v in check["checks"].items() if not v["pass"]}


@pytest.mark.parametrize("push", [True, False])
def test_a_float_in_the_flare_hold_is_pushed_down(monkeypatch, push):
    """Flight 12 of the body-flap-jam campaign (the left upper body flap jammed at -7.5 deg at 158 s,
    detected, constrained allocator, SMC/SMDO): the flare hold arrests the sink 0.6 ft above touchdown.
    Held at level flight's load factor (flightctl 0.6.0, no downward correction) the vehicle stays
    there for 6 s, bleeds 30 kt and touches down 4,000 ft past the threshold at 167 KEAS, below the
    170-KEAS limit; pushed down by at most DNZ_HOLD_PUSH_G while it floats, it lands inside every
    limit some 1,200 ft earlier. Flown with the SMC/SMDO as it was when the float was found
    (flightctl 0.8.0: known_sideslip "off"); the 0.9.0 default flies this flight differently and
    does not float, so it would no longer show the mechanism."""
    from flightctl.flight.loop import FlightConfig
    from flightctl.flight.scenario import apply_overrides
    from flightctl.guidance import profiles as pr

    if not push:
        monkeypatch.setattr(pr, "DNZ_HOLD_PUSH_G", 0.0)
    sc = apply_overrides(load_scenario("jam-lower-body-flap"), [
        "seed=1690370931", 'faults.0.surface="left_upper_body_flap"',
        "faults.0.position_frac=0.8746718307352872", "faults.0.t_s=158.12346459213478"])
    r = fly(sc, SmcAutopilot(SmcConfig(known_sideslip="off")), config=FlightConfig(allocator="constrained"))
    td = r.summary["touchdown"]
    assert r.status == "landed" and td is not None
    check = touchdown_check(td)
    if push:
        assert check["all_pass"], {k: v for k, v in check["checks"].items() if not v["pass"]}
        assert td["x_rwy_ft"] < 3200.0
    else:
        assert td["x_rwy_ft"] > 3800.0 and td["keas_kt"] < 170.0
