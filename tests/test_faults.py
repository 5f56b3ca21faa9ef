"""Actuator faults inside the aircraft definition, flown by JSBSim's flight controls (driven here
through flightctl.vehicle.sim.Simulation's catalogued properties; aircraft/hl20/README.md).

References (closed forms of the generated actuator: two 40 rad/s lags, then the rate limit, then the
position limits; a large step is rate limited from its first physics step): a jam holds the jam
position; a hardover ramps at the rate limit to its stop and stays; a float ramps at the rate limit
to 0 deg and stays; a reduced rate limit ramps at that rate; loss of effectiveness scales the
surface's increments, as NASA's DAVE-ML build-up (flightctl.vehicle.daveml) gives them, by its
factor."""

import pytest

from flightctl.vehicle.sim import SURFACE_LIMITS_DEG, SURFACES, InitialCondition, Simulation
from test_aero_checkcases import OUTPUTS, evaluate_in_jsbsim
from test_uncertainty import STATE, _increment

RATE_DPS = 30.0
SUFFIX = {"left_wing_flap": "WFL", "right_wing_flap": "WFR", "left_upper_body_flap": "BFUL",
          "right_upper_body_flap": "BFUR", "left_lower_body_flap": "BFLL", "right_lower_body_flap": "BFLR",
          "rudder": "RUD"}


def _flying(surfaces=None) -> Simulation:
    sim = Simulation()
    sim.initialize(InitialCondition(x_rwy_ft=-60000.0, y_rwy_ft=0.0, h_rwy_ft=25000.0, psi_rwy_deg=0.0,
                                    gamma_deg=-12.0, keas_kt=280.0, surfaces_deg=surfaces or {}))
    return sim


def _run(sim, surface: str, n: int) -> list[float]:
    out = []
    for _ in range(n):
        sim.step()
        out.append(sim.get(f"{surface}_pos"))
    return out


def _ramp(p0: float, target: float, rate_dps: float, dt: float, n: int) -> list[float]:
    """Rate-limited approach: p0 + rate t toward the target, then the target."""
    sign = 1.0 if target > p0 else -1.0
    return [target if sign * (p0 + sign * rate_dps * dt * k - target) >= 0.0 else p0 + sign * rate_dps * dt * k
            for k in range(1, n + 1)]


def test_a_jam_holds_the_position_at_the_jam_value_from_its_time_on():
    sim = _flying({"left_lower_body_flap": 20.0})
    s = "left_lower_body_flap"
    _run(sim, s, 30)
    sim.set(f"{s}_jam", 10.0)
    sim.set(f"{s}_jam_active", 1.0)
    held = []
    for k in range(240):  # commands keep moving; the surface does not
        sim.set(f"{s}_cmd", 20.0 + 30.0 * ((k // 40) % 2))
        sim.step()
        held.append(sim.get(f"{s}_pos"))
    assert held == [10.0] * 240
    sim.set(f"{s}_jam_active", 0.0)  # released, the actuator's own position again (it kept following)
    sim.step()
    assert sim.get(f"{s}_pos") == pytest.approx(sim[f"fcs/{s.replace('_', '-')}-actuator-deg"], abs=0.0)
    assert sim.get(f"{s}_pos") != 10.0


@pytest.mark.parametrize("surface,direction,p0", [("left_wing_flap", 1.0, -10.0), ("rudder", -1.0, 5.0),
                                                  ("right_upper_body_flap", -1.0, 0.0),
                                                  ("left_lower_body_flap", 1.0, 0.0)])
def test_a_hardover_runs_to_its_stop_at_the_rate_limit_and_stays(surface, direction, p0):
    sim = _flying({surface: p0})
    _run(sim, surface, 10)
    assert sim.get(f"{surface}_pos") == pytest.approx(p0, abs=1e-12)
    sim.set(f"{surface}_hardover", direction)
    lo, hi = SURFACE_LIMITS_DEG[surface]
    stop = hi if direction > 0 else lo
    n = 400
    got = _run(sim, surface, n)
    want = _ramp(p0, stop, RATE_DPS, sim.dt_s, n)
    # (the last 1e-14 is the lags' tail: they settle long before the ramp ends)
    assert max(abs(a - b) for a, b in zip(got, want)) < 1e-9
    assert sum(abs(p - stop) < 1e-9 for p in got) > 100  # reached and held


def test_a_float_goes_to_zero_at_the_rate_limit_and_stays_whatever_the_command():
    s = "right_wing_flap"
    sim = _flying({s: 20.0})
    sim.set(f"{s}_float_active", 1.0)
    got = []
    for k in range(200):
        sim.set(f"{s}_cmd", -25.0 if k % 50 < 25 else 25.0)
        sim.step()
        got.append(sim.get(f"{s}_pos"))
    want = _ramp(20.0, 0.0, RATE_DPS, sim.dt_s, 200)
    assert max(abs(a - b) for a, b in zip(got, want)) < 1e-8
    assert all(abs(p) < 1e-8 for p in got[-100:])


def test_a_reduced_rate_limit_ramps_at_that_rate():
    s = "left_upper_body_flap"
    sim = _flying({s: -5.0})
    sim.set(f"{s}_rate_limit", 12.0)
    sim.set(f"{s}_cmd", -45.0)
    got = _run(sim, s, 480)
    want = _ramp(-5.0, -45.0, 12.0, sim.dt_s, 480)
    assert max(abs(a - b) for a, b in list(zip(got, want))[:390]) < 1e-9  # the ramp, 3.33 s long
    assert got[-1] == pytest.approx(-45.0, abs=1e-6)
    # a healthy actuator (30 deg/s) makes the same 45-deg travel in 1.5 s
    other = "right_upper_body_flap"
    sim.set(f"{other}_cmd", -45.0)
    healthy = _run(sim, other, 200)
    assert healthy[178] == pytest.approx(-44.75, abs=1e-9) and healthy[-1] == pytest.approx(-45.0, abs=1e-6)


@pytest.fixture(scope="module")
def sim():
    return Simulation()


@pytest.mark.parametrize("surface", SURFACES)
def test_loss_of_effectiveness_scales_that_surfaces_increments_by_its_factor(sim, dave_model, surface):
    """Every coefficient (the moments Cl, Cm, Cn about NASA's reference point included) moves by
    (factor - 1) times the surface's own increment from NASA's build-up; the other surfaces' stay."""
    out, actual = evaluate_in_jsbsim(sim, STATE)
    ref = dave_model.evaluate(actual)
    for factor in (0.5, 0.0):
        sim.set(f"{surface}_effectiveness", factor)
        sim.run_ic()
        for dml, name in OUTPUTS.items():
            inc = ref[_increment(dml, SUFFIX[surface])]
            assert sim.get(name) - out[dml] == pytest.approx((factor - 1.0) * inc, abs=1e-9), (surface, name)
    assert any(abs(ref[_increment(d, SUFFIX[surface])]) > 1e-4 for d in ("CM", "CR", "CN"))  # a real moment
    sim.set(f"{surface}_effectiveness", 1.0)


def test_loss_of_effectiveness_composes_with_the_group_scale(sim, dave_model):
    out, actual = evaluate_in_jsbsim(sim, STATE)
    ref = dave_model.evaluate(actual)
    sim.set("left_wing_flap_effectiveness", 0.5)
    sim.set("wing_flaps_effectiveness_scale", 0.8)
    sim.run_ic()
    assert sim["aero/hl20/left-wing-flap-effectiveness-total"] == pytest.approx(0.4, rel=1e-15)
    want = out["CM"] + (0.4 - 1.0) * ref["CMWFL"] + (0.8 - 1.0) * ref["CMWFR"]
    assert sim.get("Cm") == pytest.approx(want, abs=1e-9)
    sim.set("left_wing_flap_effectiveness", 1.0)
    sim.set("wing_flaps_effectiveness_scale", 1.0)
