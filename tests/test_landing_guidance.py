"""Wind-aware approach and flare (docs/guidance.md, "Wind" and "Flare"): the wind estimate against the
closed-form kinematics, the aim-point and speed allowance, the flare hold's load factor, the gear
latch, the lateral law's crab feed-forward against a point mass slowing in a crosswind, the flare's
bank limit tapering to wings level, and the scripted guidance of the handling maneuvers."""

import math

import pytest

from flightctl.core.state import VehicleState
from flightctl.guidance import profiles as pr
from flightctl.guidance.autoland import PH_FLARE, AutolandGuidance
from flightctl.guidance.scripted import ScriptedGuidance
from flightctl.guidance.wind_estimate import KT_PER_FPS, WindEstimator, air_velocity_rwy_fps

D2R = math.pi / 180.0
G_FPS2 = 32.174


def _air_state(t=0.0, vtas=400.0, alpha=8.0, beta=2.0, phi=10.0, theta=-5.0, psi=3.0, wind=(0.0, 0.0, 0.0), **kw):
    """A state whose ground velocity is its air velocity (from the attitude) plus ``wind`` (runway
    x, y, down; the velocity of the air)."""
    s = VehicleState(t_s=t, vtas_fps=vtas, alpha_deg=alpha, beta_deg=beta, phi_deg=phi, theta_deg=theta,
                     psi_rwy_deg=psi, **kw)
    ax, ay, az = air_velocity_rwy_fps(s)
    s.vx_rwy_fps, s.vy_rwy_fps, s.hdot_fps = ax + wind[0], ay + wind[1], -(az + wind[2])
    return s


def test_air_velocity_is_the_rotated_body_vector():
    # wings level, no sideslip, pitch = alpha (level flight): the air velocity lies along the heading
    s = VehicleState(vtas_fps=300.0, alpha_deg=6.0, theta_deg=6.0, psi_rwy_deg=30.0)
    x, y, z = air_velocity_rwy_fps(s)
    assert x == pytest.approx(300.0 * math.cos(30 * D2R), abs=1e-9)
    assert y == pytest.approx(300.0 * math.sin(30 * D2R), abs=1e-9)
    assert z == pytest.approx(0.0, abs=1e-9)
    # the rotation keeps the speed whatever the attitude
    s = VehicleState(vtas_fps=250.0, alpha_deg=17.0, beta_deg=-4.0, phi_deg=35.0, theta_deg=-12.0, psi_rwy_deg=-80.0)
    assert math.hypot(*air_velocity_rwy_fps(s)) == pytest.approx(250.0, rel=1e-12)


def test_wind_estimate_recovers_the_wind_and_its_signs():
    est = WindEstimator(tau_s=5.0)
    # 20 ft/s of air moving toward -x (against the landing direction: a headwind) and 10 ft/s toward
    # +y (from the left: a crosswind from the left is negative)
    est.update(_air_state(wind=(-20.0, 10.0, 0.0)))
    assert est.headwind_kt == pytest.approx(20.0 * KT_PER_FPS, abs=1e-9)
    assert est.crosswind_kt == pytest.approx(-10.0 * KT_PER_FPS, abs=1e-9)


def test_wind_estimate_filters_with_its_time_constant():
    # a wind step after the first sample: the discrete first-order filter's closed form
    tau, dt, n = 5.0, 0.1, 50
    est = WindEstimator(tau_s=tau)
    est.update(_air_state(t=0.0))
    for i in range(1, n + 1):
        est.update(_air_state(t=i * dt, wind=(-30.0, 0.0, 0.0)))
    k = dt / (tau + dt)
    assert est.wx_fps == pytest.approx(-30.0 * (1.0 - (1.0 - k) ** n), rel=1e-9)
    with pytest.raises(ValueError, match="tau_s"):
        WindEstimator(tau_s=0.0)


class _Wind:
    def __init__(self, headwind_kt):
        self.headwind_kt = headwind_kt


@pytest.mark.parametrize("hw, dx, dv", [
    (10.0, 10.0 * pr.K_AIM_FT_PER_KT, 10.0 * pr.K_V_HEADWIND),
    (40.0, min(40.0 * pr.K_AIM_FT_PER_KT, pr.DX_AIM_MAX_FT), pr.DV_HEADWIND_MAX_KT),
    # a tailwind moves the aim point back; beyond the 5-kt deadband it lowers the speed targets 1 kt
    # per kt, at most 6 kt (profiles.K_V_TAILWIND, TAILWIND_DEADBAND_KT, DV_TAILWIND_MAX_KT)
    (-4.0, -4.0 * pr.K_AIM_FT_PER_KT, 0.0),
    (-8.0, -8.0 * pr.K_AIM_FT_PER_KT, -3.0),
    (-25.0, -25.0 * pr.K_AIM_FT_PER_KT, -6.0),
])
def test_wind_allowance_and_its_freeze(hw, dx, dv):
    al = AutolandGuidance(wind=_Wind(hw))
    al.wind_allowance(5000.0)
    assert (al.dx_aim_ft, al.dv_kt) == (pytest.approx(dx), pytest.approx(dv))
    al.wind_allowance(pr.H_AIM_FREEZE_FT - 1.0)  # the last update: frozen from here on
    al.wind.headwind_kt = 0.0
    al.wind_allowance(500.0)
    assert (al.dx_aim_ft, al.dv_kt) == (pytest.approx(dx), pytest.approx(dv))


def test_speed_allowance_raises_the_ogs_speed_target():
    al = AutolandGuidance(wind=_Wind(12.0))
    al.wind_allowance(8000.0)
    s = VehicleState(keas_kt=pr.KEAS_OGS_KT + 12.0 * pr.K_V_HEADWIND)  # exactly on the raised target
    al.sb_cmd = pr.SB_NOM_OGS_DEG
    assert al._speedbrake(s, 8000.0, 0.0) == pytest.approx(pr.SB_NOM_OGS_DEG)


def _flare_state(h, hdot, theta, phi=0.0, t=0.0, keas=200.0):
    return VehicleState(t_s=t, x_rwy_ft=1500.0, h_rwy_ft=h, hdot_fps=hdot, vx_rwy_fps=330.0, keas_kt=keas,
                        theta_deg=theta, phi_deg=phi, alpha_deg=theta, gamma_deg=0.0, vtas_fps=330.0)


@pytest.mark.parametrize("theta, phi", [(14.0, 0.0), (19.0, 0.0), (15.0, 4.0)])
def test_flare_hold_commands_level_flight_at_its_attitude(theta, phi):
    # Vertical acceleration from the body-axis specific forces: hddot = g (nx sin(theta) +
    # nz cos(theta) cos(phi) - 1); with the flare's body-x specific force near zero, hddot = 0 needs
    # nz = 1 / (cos(theta) cos(phi)): 3 % above 1 g at 14 deg, 6 % at 19 deg.
    al = AutolandGuidance()
    al.phase = PH_FLARE
    al.nz_hold = 1.0
    h = al.geom.h_td_ft + pr.H_FLARE_HOLD_FT - 1.0
    # sinking exactly at the flare's reference: no sink-rate correction on top of the hold
    s = _flare_state(h, 0.0, theta, phi)
    s.hdot_fps = al.geom.flare_hdot_ref_fps(h) - al._slow_sink_fps(s)
    nz = al.step(s)[0]
    assert al.holding
    assert nz == pytest.approx(1.0 / (math.cos(theta * D2R) * math.cos(phi * D2R)), rel=1e-12)


@pytest.mark.parametrize("hdot, push", [(0.0, True), (0.8, True), (-0.4, True), (-0.6, False), (-1.2, False)])
def test_flare_hold_pushes_only_a_float(hdot, push):
    # Sinking slower than the reference (about -1.6 ft/s one foot above touchdown) gives a downward
    # correction K_HDOT_HOLD (hdot_ref - hdot), -0.16 g at hdot = 0: capped at DNZ_HOLD_PUSH_G, and
    # applied only in a float (hdot above HDOT_HOLD_FLOAT_FPS); a slow but real sink keeps level
    # flight's load factor.
    al = AutolandGuidance()
    al.phase = PH_FLARE
    al.nz_hold = 1.0
    al.holding = True
    h = al.geom.h_td_ft + 1.0
    theta = 16.0
    nz = al.step(_flare_state(h, hdot, theta))[0]
    nz_level = 1.0 / math.cos(theta * D2R)
    dn = pr.K_HDOT_HOLD * (al.geom.flare_hdot_ref_fps(h) - hdot)
    assert dn < -pr.DNZ_HOLD_PUSH_G  # every case here sinks slower than the reference
    assert al.holding
    assert nz == pytest.approx(nz_level - (pr.DNZ_HOLD_PUSH_G if push else 0.0), rel=1e-12)


def test_gear_latches_down():
    al = AutolandGuidance()
    s = _flare_state(pr.H_GEAR_FT - 10.0, -10.0, 5.0, t=0.0)
    assert al.step(s)[3] is True
    s2 = _flare_state(pr.H_GEAR_FT + 400.0, 20.0, 5.0, t=0.1)  # a climb back above the gear height
    assert al.step(s2)[3] is True


def test_scripted_guidance_depends_on_time_only():
    steps = [(1.0, "nz_g", 0.3), (2.0, "phi_deg", 20.0), (3.0, "nz_g", -0.3), (4.0, "r_dps", 0.5)]
    a, b = ScriptedGuidance(steps, nz_base_g=0.98), ScriptedGuidance(steps, nz_base_g=0.98)
    assert a.command_at(0.5) == (0.98, 0.0, 0.0)
    assert a.command_at(2.5) == (pytest.approx(1.28), 20.0, 0.0)
    assert a.command_at(4.0) == (pytest.approx(0.68), 20.0, 0.5)
    # two very different vehicles get the same command history
    for t in (0.0, 1.0, 2.0, 3.5):
        ca = a.step(VehicleState(t_s=t, nz_g=3.0, phi_deg=-40.0))
        cb = b.step(VehicleState(t_s=t, nz_g=-1.0, phi_deg=60.0, h_rwy_ft=1.0))
        assert (ca.nz_cmd_g, ca.phi_cmd_deg, ca.r_cmd_dps) == (cb.nz_cmd_g, cb.phi_cmd_deg, cb.r_cmd_dps)
    with pytest.raises(ValueError, match="channel"):
        ScriptedGuidance([(1.0, "q_dps", 1.0)])


def test_gear_comes_down_low_even_before_the_approach():
    # a vehicle still in TAEM (never inside the A/L windows) below the gear height: gear down, and it stays
    from flightctl.guidance import Guidance

    g = Guidance()
    s = VehicleState(t_s=0.0, x_rwy_ft=-60000.0, y_rwy_ft=-20000.0, h_rwy_ft=8000.0, vx_rwy_fps=400.0,
                     hdot_fps=-40.0, keas_kt=250.0, mach=0.4, qbar_psf=210.0, vtas_fps=420.0, gamma_deg=-5.0)
    g.reset(s)
    assert g.step(s).gear_down is False
    low = VehicleState(t_s=1.0, x_rwy_ft=-60000.0, y_rwy_ft=-20000.0, h_rwy_ft=pr.H_GEAR_FT - 50.0, vx_rwy_fps=400.0,
                       hdot_fps=-40.0, keas_kt=250.0, mach=0.4, qbar_psf=210.0, vtas_fps=420.0, gamma_deg=-5.0)
    c = g.step(low)
    assert g.phase < 4 and c.gear_down is True
    assert g.step(VehicleState(**{**{f: getattr(low, f) for f in low.__slots__}, "t_s": 2.0, "h_rwy_ft": 900.0})).gear_down


class _CrossWind:
    """A wind estimate (the guidance reads headwind_kt and wy_fps): air moving toward -y is a
    crosswind from the right."""

    def __init__(self, wy_fps):
        self.headwind_kt, self.wy_fps = 0.0, wy_fps


def _fly_crab(feed_forward, wy=-33.8, v0=400.0, decel=-5.0, t_end=40.0, dt=0.1):
    """Point-mass lateral kinematics on the outer glideslope under the A/L guidance, with an autopilot
    that flies the commanded bank exactly and holds zero sideslip: the air velocity points along the
    heading psi (from the runway axis), psi' = g tan(phi) / V, and the ground track is air velocity
    plus wind. The airspeed falls at a constant rate, and the crab angle asin(-wy / V) has to grow
    with it: a steady turn into the wind. The feed-forward uses the wind estimate: without one
    (``feed_forward`` False) the law is the feedback alone. Returns (y, phi) at t_end."""
    al = AutolandGuidance(wind=_CrossWind(wy) if feed_forward else None)
    psi, y, phi, t = math.asin(-wy / v0), 0.0, 0.0, 0.0
    while t < t_end - 1e-9:
        v = v0 + decel * t
        vx, vy = v * math.cos(psi), v * math.sin(psi) + wy
        s = VehicleState(t_s=t, x_rwy_ft=-30000.0, h_rwy_ft=8000.0, y_rwy_ft=y, vx_rwy_fps=vx, vy_rwy_fps=vy,
                         vtas_fps=v, keas_kt=300.0, phi_deg=phi, gamma_deg=-20.0, theta_deg=-10.0)
        phi = al.step(s)[1]
        psi += G_FPS2 * math.tan(phi * D2R) / v * dt
        y += vy * dt
        t += dt
    return y, phi


def test_a_slowing_vehicle_in_a_crosswind_banks_into_it_without_a_standing_offset():
    # Holding the ground track on the runway axis, V sin(psi) = -wy: while V falls, psi' = -V' tan(psi) / V,
    # and a coordinated turn psi' = g tan(phi) / V asks for tan(phi) = -V' tan(psi) / g (the guidance writes
    # it with the ground speed's rate, vxdot = V' / cos(psi): vxdot wy / (g V), the same). 20 kt from the
    # right, 5 ft/s^2 of airspeed loss at 200 ft/s: 1.5 deg of right bank.
    wy, decel = -33.8, -5.0
    v_end = 400.0 + decel * 40.0
    psi_end = math.asin(-wy / v_end)
    phi_need = math.degrees(math.atan(-decel * math.tan(psi_end) / G_FPS2))
    # without the feed-forward the lateral law phi = -K_Y (y + T_Y ydot) can only bank by standing off
    # downwind, y = -phi / K_Y in a steady turn; here the bank still grows (the crab angle doubles over
    # the run) and the lead term T_Y ydot carries a fifth of it
    y0, phi0 = _fly_crab(False)
    assert phi0 == pytest.approx(phi_need, rel=0.05)
    assert y0 == pytest.approx(-phi_need / pr.K_Y_AL, rel=0.25)
    assert y0 < -15.0
    # with it the bank comes from the wind estimate and the deceleration: no offset left
    y1, phi1 = _fly_crab(True)
    assert phi1 == pytest.approx(phi_need, rel=0.05)
    assert abs(y1) < 0.1 * abs(y0)


@pytest.mark.parametrize("h_above_td, lim", [(40.0 - pr.H_CG_TOUCHDOWN_FT, pr.PHI_MAX_FLARE_DEG),
                                             (0.5 * (40.0 - pr.H_CG_TOUCHDOWN_FT + pr.H_FLARE_HOLD_FT), 0.5 * pr.PHI_MAX_FLARE_DEG),
                                             (pr.H_FLARE_HOLD_FT, 0.0), (2.0, 0.0)])
def test_the_flare_bank_limit_tapers_to_wings_level_at_the_hold(h_above_td, lim):
    # 5 deg at the flare height (40 ft of CG height), half way down half of it, 0 from the hold height on
    al = AutolandGuidance()
    al.phase = PH_FLARE
    assert al.geom.h_flare_ft == 40.0 and pr.PHI_MAX_HOLD_DEG == 0.0
    h = al.geom.h_td_ft + h_above_td
    far_left = VehicleState(y_rwy_ft=-500.0, vy_rwy_fps=0.0)  # the law asks for a hard right bank
    assert al._lateral(far_left, h) == pytest.approx(lim, abs=1e-12)
    assert al._lateral(VehicleState(y_rwy_ft=500.0), h) == pytest.approx(-lim, abs=1e-12)
