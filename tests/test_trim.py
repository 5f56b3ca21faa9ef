"""Trim of a steady wings-level glide (reference README, 'Properties of the model')."""

import numpy as np
import pytest

from flightctl.vehicle.sim import Simulation
from flightctl.flight.trim import TrimError, trim_glide
from flightctl.vehicle.surfaces import LIMITS_DEG, SURFACE_ORDER


@pytest.fixture(scope="module")
def sim():
    return Simulation()


def test_300_keas_glide_matches_the_reference(sim):
    """README: steady glide at 300 KEAS, 10,000 ft, wing-flap trim: about -18.6 deg, no speedbrake."""
    r = trim_glide(sim, h_rwy_ft=10000, keas_kt=300)
    assert r.gamma_deg == pytest.approx(-18.6, abs=0.1)
    assert r.residual < 1e-7
    assert r.keas_kt == pytest.approx(300, abs=1e-6)
    assert -30 < r.wing_flap_deg < 30


def test_speedbrake_steepens_the_glide(sim):
    clean = trim_glide(sim, h_rwy_ft=10000, keas_kt=300)
    braked = trim_glide(sim, h_rwy_ft=10000, keas_kt=300, speedbrake_deg=30)
    assert braked.gamma_deg < clean.gamma_deg - 5


def test_trimmed_glide_flown_open_loop_holds_alpha_and_q_for_5s(sim):
    r = trim_glide(sim, h_rwy_ft=10000, keas_kt=300)
    alpha, q = [], []
    for _ in range(int(5 * sim.rate_hz)):
        sim.step()
        alpha.append(sim.get("alpha"))
        q.append(sim.get("q"))
    assert np.max(np.abs(np.array(alpha) - r.alpha_deg)) < 0.1  # deg
    assert np.max(np.abs(q)) < np.radians(0.1)


def test_gear_down_in_ground_effect_needs_high_alpha(sim):
    """README: 1-g in ground effect, gear down, alpha about 15-19 deg at 180-200 KEAS."""
    r = trim_glide(sim, h_rwy_ft=8.0, keas_kt=190, gear_down=True)
    assert 14.0 < r.alpha_deg < 20.0


def test_no_trim_beyond_the_wing_flaps_authority(sim):
    """README: the wing flaps run out of pitch authority near 155-160 KEAS in ground effect."""
    with pytest.raises(TrimError, match="no trimmed glide at 140 KEAS"):
        trim_glide(sim, h_rwy_ft=8.0, keas_kt=140, gear_down=True)
    with pytest.raises(TrimError, match="wing flaps would need more than their 30 deg"):
        trim_glide(sim, h_rwy_ft=80000, mach=2.2)


def test_bad_arguments(sim):
    with pytest.raises(ValueError, match="exactly one of keas_kt or mach"):
        trim_glide(sim, h_rwy_ft=1000)
    with pytest.raises(ValueError, match=r"speedbrake_deg = 70 is out of range \[0, 60\]"):
        trim_glide(sim, h_rwy_ft=1000, keas_kt=250, speedbrake_deg=70)


def test_held_flap_at_its_flush_position_is_the_symmetric_trim(sim):
    """A body flap held where the speedbrake puts it changes nothing: the three-axis trim finds the
    symmetric glide (equal wing flaps, no rudder)."""
    clean = trim_glide(sim, h_rwy_ft=3000, keas_kt=307)
    held = trim_glide(sim, h_rwy_ft=3000, keas_kt=307, held_deg={"left_lower_body_flap": 0.0})
    assert held.alpha_deg == pytest.approx(clean.alpha_deg, abs=1e-7)
    assert held.gamma_deg == pytest.approx(clean.gamma_deg, abs=1e-7)
    assert held.wing_flap_deg == pytest.approx(clean.wing_flap_deg, abs=1e-6)
    assert abs(held.wing_flap_diff_deg) < 1e-6 and abs(held.rudder_deg) < 1e-6


@pytest.mark.parametrize("flap, deg", [("left_lower_body_flap", 40.0), ("right_upper_body_flap", -30.0)])
def test_jammed_flap_trim_balances_all_three_axes(sim, flap, deg):
    """Force balance of a steady glide (L/D = -cot gamma, closed form) and JSBSim's rolling,
    pitching and yawing moments about the CG at zero, with the jammed flap's asymmetry taken by the
    wing flaps' difference and the rudder; the glide is steeper than the healthy one."""
    clean = trim_glide(sim, h_rwy_ft=3000, keas_kt=307)
    r = trim_glide(sim, h_rwy_ft=3000, keas_kt=307, held_deg={flap: deg})
    assert r.residual < 1e-7
    assert r.lift_to_drag == pytest.approx(-1.0 / np.tan(np.radians(r.gamma_deg)), rel=1e-6)
    qsb = sim.get("qbar_area") * sim["metrics/bw-ft"]
    for moment in ("l_aero", "m_aero", "n_aero"):
        assert abs(sim.get(moment)) < 1e-6 * qsb
    assert dict(r.surfaces)[flap] == deg
    assert abs(r.wing_flap_diff_deg) > 1.0 and abs(r.rudder_deg) > 1.0
    assert r.gamma_deg < clean.gamma_deg - 2.0


def test_jammed_flap_trim_flown_open_loop_holds_pitch_and_yaw(sim):
    """The trimmed glide with a flap jammed at +40 deg, flown open loop for 3 s: alpha, q and r stay
    put; the side force left unbalanced (0.024 g) slowly builds sideslip, and with it a roll rate
    of under 1 deg/s."""
    r = trim_glide(sim, h_rwy_ft=3000, keas_kt=307, held_deg={"left_lower_body_flap": 40.0})
    alpha, q, rr, p = [], [], [], []
    for _ in range(int(3 * sim.rate_hz)):
        sim.step()
        alpha.append(sim.get("alpha"))
        p.append(sim.get("p"))
        q.append(sim.get("q"))
        rr.append(sim.get("r"))
    assert np.max(np.abs(np.array(alpha) - r.alpha_deg)) < 0.02
    assert np.max(np.abs(q)) < np.radians(0.2) and np.max(np.abs(rr)) < np.radians(0.2)
    assert np.max(np.abs(p)) < np.radians(1.0)


def test_held_flap_bad_arguments(sim):
    with pytest.raises(ValueError, match="held_deg key 'rudder' is not a body flap"):
        trim_glide(sim, h_rwy_ft=3000, keas_kt=307, held_deg={"rudder": 5.0})
    with pytest.raises(ValueError, match=r"held_deg\['left_lower_body_flap'\] = -5.0 is out of range \[0, 60\]"):
        trim_glide(sim, h_rwy_ft=3000, keas_kt=307, held_deg={"left_lower_body_flap": -5.0})
    with pytest.raises(ValueError, match="pitch_effector must be 'wing_flaps'"):
        trim_glide(sim, h_rwy_ft=3000, keas_kt=307, pitch_effector="mixer", held_deg={"left_lower_body_flap": 5.0})


@pytest.mark.parametrize("flap, deg", [("left_lower_body_flap", 40.0), ("right_upper_body_flap", -40.0)])
def test_free_flap_trim_balances_all_three_axes_and_is_no_steeper_than_the_flush_one(sim, flap, deg):
    """With every other surface free (the other body flaps too) the trim still balances lift, drag
    (L/D = -cot gamma) and JSBSim's three CG moments, holds the jammed flap where it is, keeps every
    surface in NASA's travel, and finds a glide at least as flat as the one with the other body
    flaps flush (its solutions are among the free trim's)."""
    flush = trim_glide(sim, h_rwy_ft=3000, keas_kt=307, held_deg={flap: deg})
    r = trim_glide(sim, h_rwy_ft=3000, keas_kt=307, held_deg={flap: deg}, free_flaps=True)
    assert r.residual < 1e-7
    assert r.lift_to_drag == pytest.approx(-1.0 / np.tan(np.radians(r.gamma_deg)), rel=1e-6)
    qsb = sim.get("qbar_area") * sim["metrics/bw-ft"]
    for moment in ("l_aero", "m_aero", "n_aero"):
        assert abs(sim.get(moment)) < 1e-6 * qsb
    surfaces = dict(r.surfaces)
    assert surfaces[flap] == deg
    for name, (lo, hi) in zip(SURFACE_ORDER, LIMITS_DEG):
        assert lo - 1e-9 <= surfaces[name] <= hi + 1e-9, name
    assert r.gamma_deg >= flush.gamma_deg - 1e-6


def test_free_flaps_trim_the_glide_the_wing_flaps_alone_cannot(sim):
    """A lower body flap jammed at +60 deg, 200 KEAS, gear down: on the wing flaps and rudder alone
    (the other body flaps flush) the wing flaps run out of travel; with the other body flaps free
    (an upper flap raised against the jammed flap's nose-down moment) the glide trims."""
    held = {"left_lower_body_flap": 60.0}
    with pytest.raises(TrimError, match="wing flap"):
        trim_glide(sim, h_rwy_ft=100, keas_kt=200, gear_down=True, held_deg=held)
    r = trim_glide(sim, h_rwy_ft=100, keas_kt=200, gear_down=True, held_deg=held, free_flaps=True)
    assert r.residual < 1e-7
    surfaces = dict(r.surfaces)
    assert min(surfaces["left_upper_body_flap"], surfaces["right_upper_body_flap"]) < -5.0
    assert 2.0 < r.lift_to_drag < 4.09  # below the healthy vehicle's 4.09 there (docs/faults.md)


def test_free_flaps_bad_arguments(sim):
    with pytest.raises(ValueError, match=r"speedbrake_deg = 10.0 with free_flaps; allowed: 0"):
        trim_glide(sim, h_rwy_ft=3000, keas_kt=307, speedbrake_deg=10.0, held_deg={"left_lower_body_flap": 5.0},
                   free_flaps=True)
