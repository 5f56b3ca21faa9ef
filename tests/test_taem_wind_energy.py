"""The TAEM energy reference in wind (flightctl.guidance.taem.TaemGuidance.wind_energy_ft,
docs/guidance.md section 5.1).

Along a glide dE/ds_ground = (D/W) V/V_g: the nominal profile E_nom(rtg) was built in still air
(V_g = V), so in a wind each stretch of it costs E_nom'(rtg) (V/V_g - 1) more, V the profile's true
airspeed sqrt(2g(E_nom - h_ref)) and V_g the ground speed along the predicted track. The reference here
is that integral by adaptive quadrature (scipy), independent of the guidance's 16-interval sum."""

import math

import pytest
from scipy.integrate import quad

from flightctl.guidance import profiles as pr
from flightctl.guidance.taem import TaemGuidance

G = 32.174
FPS_PER_KT = 6076.11548556 / 3600.0


class _Wind:
    def __init__(self, wx_fps, wy_fps):
        self.wx_fps, self.wy_fps = wx_fps, wy_fps

    @property
    def headwind_kt(self):
        return -self.wx_fps / FPS_PER_KT


def _v(r):
    return math.sqrt(2.0 * G * (pr.energy_nominal_ft(r) - pr.altitude_reference(r)[0]))


def _allowance_ft(headwind_kt):
    v0 = pr.KEAS_OGS_KT * FPS_PER_KT
    dv = pr.headwind_speed_allowance_kt(headwind_kt) * FPS_PER_KT  # (test_landing_guidance checks it)
    return ((v0 + dv) ** 2 - v0 ** 2) / (2.0 * G * pr.SIGMA_ALLOWANCE)


def test_no_estimator_and_calm_air_add_nothing():
    assert TaemGuidance(side=1).wind_energy_ft(100000.0, 120.0, 40.0) == 0.0
    t = TaemGuidance(side=1, wind=_Wind(0.0, 0.0))
    assert t.wind_energy_ft(100000.0, 120.0, 40.0) == 0.0


@pytest.mark.parametrize("headwind_kt", [36.0, 10.0, -25.0])
def test_straight_in_headwind_matches_the_quadrature(headwind_kt):
    # on the final (rtg inside the HAC exit distance) the track heading is 0: the wind is all headwind
    w = headwind_kt * FPS_PER_KT
    t = TaemGuidance(side=1, wind=_Wind(-w, 0.0))
    rtg = 30000.0
    # the nominal energy slope is piecewise constant between the table's breakpoints
    ref = sum(quad(lambda r: pr.energy_nominal_slope(r)[1] * (_v(r) / (_v(r) - w) - 1.0), a, b)[0]
              for a, b in ((0.0, 10000.0), (10000.0, 20000.0), (20000.0, rtg)))
    got = t.wind_energy_ft(rtg, 0.0, 0.0) - _allowance_ft(headwind_kt)
    # 16 midpoint intervals across the slope's kinks at 10,000 and 20,000 ft: within 3 %
    assert got == pytest.approx(ref, rel=0.03)
    # a headwind costs energy, a tailwind gives some back (about 12 % of the 9,700 ft in 36 kt)
    assert (got > 0.0) == (headwind_kt > 0.0)
    if headwind_kt == 36.0:
        assert 900.0 < got < 1500.0


def test_spiral_sees_the_wind_turn_through_the_track():
    # HAC: side +1 turns right into the final, so turn remaining theta flies heading -theta (toward
    # -y at 90 deg); a wind from the runway's left (air moving toward +y) is a headwind there and a pure
    # crosswind on the final (a little extra: V/sqrt(V^2 - c^2) - 1)
    c = 30.0 * FPS_PER_KT
    t = TaemGuidance(side=1, wind=_Wind(0.0, c))
    l_final = -t.x_exit
    arc = t.wind_energy_ft(l_final + 30000.0, 180.0, 0.0) - t.wind_energy_ft(l_final, 180.0, 0.0)
    t.side = -1  # the mirrored spiral: the same stretch is a tailwind
    arc_mirror = t.wind_energy_ft(l_final + 30000.0, 180.0, 0.0) - t.wind_energy_ft(l_final, 180.0, 0.0)
    assert arc > 0.0 > arc_mirror
    final = TaemGuidance(side=1, wind=_Wind(0.0, c)).wind_energy_ft(l_final, 0.0, 0.0)
    edges = (0.0, 10000.0, 20000.0, 30000.0, l_final)
    ref = sum(quad(lambda r: pr.energy_nominal_slope(r)[1] * (_v(r) / math.sqrt(_v(r) ** 2 - c * c) - 1.0),
                   a, b)[0] for a, b in zip(edges, edges[1:]))
    assert final == pytest.approx(ref, rel=0.05) and 0.0 < final < 100.0  # 30 kt across: tens of feet


def test_bounded():
    t = TaemGuidance(side=1, wind=_Wind(-300.0, 0.0))  # a 178-kt headwind
    assert t.wind_energy_ft(300000.0, 0.0, 0.0) == pr.DE_WIND_MAX_FT


def test_the_flown_reference_is_recorded_in_taem_and_nan_after():
    # GuidanceCommand.energy_ref_ft / energy_err_ft (the recorder's energy columns, the replay's energy
    # tab): in the TAEM the reference the speedbrake law used, NaN once the approach guidance flies
    import numpy as np
    from flightctl.core.state import VehicleState
    from flightctl.guidance import Guidance

    def state(t, x, y, h, psi=30.0, v=800.0, headwind_fps=50.0):
        c = math.cos(math.radians(psi))
        return VehicleState(t_s=t, x_rwy_ft=x, y_rwy_ft=y, h_rwy_ft=h, vx_rwy_fps=v * c - headwind_fps,
                            vy_rwy_fps=v * math.sin(math.radians(psi)), psi_rwy_deg=psi, vtas_fps=v,
                            keas_kt=280.0, mach=0.8, qbar_psf=266.0)

    g = Guidance(hac_side=1)
    s = state(0.0, -150000.0, -60000.0, 40000.0)
    g.reset(s)
    c = g.step(s)
    t = g.taem
    assert t.de_wind_ft > 0.0  # a 50 ft/s headwind estimated from ground minus air velocity
    # (this state's deficit takes the minimum entry point: the reference keeps the track it saved)
    assert t.mep and t.drtg_e_ft > 0.0
    assert c.energy_ref_ft == pr.energy_nominal_ft(t.rtg_ft + t.drtg_e_ft) + t.de_wind_ft
    assert c.energy_err_ft == pytest.approx(s.h_rwy_ft + s.vtas_fps ** 2 / (2 * G) - c.energy_ref_ft, abs=1e-6)
    # on the outer glideslope (inside the A/L windows): no TAEM reference
    s2 = state(0.5, -20000.0, 0.0, g.al.geom.ogs_height_ft(-20000.0), psi=0.0, v=500.0)
    s2.gamma_deg = -pr.GAMMA_OGS_DEG
    g2 = Guidance(hac_side=1)
    g2.reset(s2)
    c2 = g2.step(s2)
    assert c2.phase >= 4 and np.isnan(c2.energy_ref_ft) and np.isnan(c2.energy_err_ft)
