"""The SMC/SMDO autopilot (seed chapter sec. 8.3, eqs. 8.44-8.62) on the HL-20."""

import math
import re

import numpy as np
import pytest

from flightctl.control.allocation.mixer import NasaMixer
from flightctl.control.smc_autopilot import SmcAutopilot, SmcConfig, SmcConfigError
from flightctl.control.effectiveness import EffectivenessModel
from flightctl.vehicle.sim import InitialCondition, Simulation
from flightctl.core.state import GuidanceCommand, VehicleState
from flightctl.flight.trim import trim_glide

G0 = 32.174049


@pytest.fixture(scope="module")
def sim():
    return Simulation()


def _ic(alpha, mach, beta=0.0, p=0.0, q=0.0):
    return InitialCondition(-3e4, 0, 20000, 0, -10, mach=mach, alpha_deg=alpha, beta_deg=beta, p_rps=p, q_rps=q)


def _alphadot_nz(sim, **kw):
    sim.initialize(_ic(**kw))
    return sim["aero/alphadot-rad_sec"], -sim.get("fbz") / (sim.get("mass") * G0)


@pytest.mark.parametrize("mach,alpha,beta", [(0.7, 8.0, 0.0), (0.7, 8.0, 4.0), (0.9, 12.0, 0.0), (1.2, 6.0, 3.0)])
def test_outer_loop_nz_row_against_jsbsim_finite_differences(sim, mach, alpha, beta):
    """The Nz row of eq. 8.44 derived in docs/smc_autopilot.md, b_q = qbar S C_Nalpha / W and
    b_p = -b_q tan(beta) cos(alpha), against central differences of the JSBSim model:
    dNz/dt per unit q (or p) = (dNz/dalpha) (d alphadot / dq)."""
    d = 0.02
    dadq = (_alphadot_nz(sim, alpha=alpha, mach=mach, beta=beta, q=d)[0] - _alphadot_nz(sim, alpha=alpha, mach=mach, beta=beta, q=-d)[0]) / (2 * d)
    dadp = (_alphadot_nz(sim, alpha=alpha, mach=mach, beta=beta, p=d)[0] - _alphadot_nz(sim, alpha=alpha, mach=mach, beta=beta, p=-d)[0]) / (2 * d)
    dnda = (_alphadot_nz(sim, alpha=alpha + 0.5, mach=mach, beta=beta)[1] - _alphadot_nz(sim, alpha=alpha - 0.5, mach=mach, beta=beta)[1]) / math.radians(1.0)
    st = sim.initialize(_ic(alpha, mach, beta))
    ap = SmcAutopilot()
    b_p, b_q, c21, c22 = ap._outer_matrix(sim.read_state(VehicleState()), 0.0)
    assert b_q == pytest.approx(dnda * dadq, rel=0.01)
    assert b_p == pytest.approx(dnda * dadp, rel=0.01, abs=1e-3)
    assert (c21, c22) == (1.0, pytest.approx(math.tan(math.radians(st.theta_deg)) * math.sin(math.radians(st.phi_deg))))


@pytest.mark.parametrize(
    "kwargs,condition",
    [
        (dict(k_nz=0.0), "condition (a)"),
        (dict(k_q=-1.0), "condition (a)"),
        (dict(k_p=0.9, k_phi=1.0), "condition (b)"),
        (dict(k_r=1.0, k_nz=1.0), "condition (b)"),
        (dict(tau_q=1.5, k_nz=1.0), "condition (c)"),
        (dict(tau_nz=2.0), "condition (c)"),
    ],
)
def test_parameter_conditions_refused(kwargs, condition):
    """Sec. 8.3.3: (a) K_i > 0; (b) K_inner > K_outer; (c) 1/tau_i > K_outer."""
    with pytest.raises(SmcConfigError, match=re.escape(condition)):
        SmcAutopilot(SmcConfig(**kwargs))


def test_default_configuration_meets_the_conditions():
    SmcConfig().check()


def test_tracks_nz_and_roll_steps_at_a_trimmed_glide(sim):
    """Nz +0.15 g and roll 20 deg steps from a 250 KEAS trimmed glide: tracked, continuous commands.
    (The roll converges slowly: in the turn the seed's SAS, r = (g/U) sin(phi), leaves about 2 deg
    of sideslip at this alpha, whose dihedral effect takes most of the body flaps' roll authority.)"""
    tr = trim_glide(sim, h_rwy_ft=10000, keas_kt=250)
    st = sim.read_state(VehicleState())
    ap = SmcAutopilot()
    ap.trim_virtual_deg = (tr.wing_flap_deg, 0.0, 0.0)
    cmd = GuidanceCommand(nz_cmd_g=st.nz_g, phi_cmd_deg=0.0, speedbrake_cmd_deg=15.0)
    ap.reset(st, cmd)
    mix = NasaMixer()
    nz0 = st.nz_g
    log = []
    for k in range(int(13 * 120)):
        if k == 1 * 120:
            cmd.nz_cmd_g = nz0 + 0.15
        if k == 6 * 120:
            cmd.phi_cmd_deg = 20.0
        if k % 2 == 0:
            v = ap.step(st, cmd, 1 / 60)
            sim.set_surface_commands(mix.allocate(v.pitch_deg, v.roll_deg, v.yaw_deg, 15.0).commands_deg)
        sim.step()
        sim.read_state(st)
        log.append((st.t_s, st.nz_g, st.phi_deg, st.beta_deg, v.pitch_deg))
    a = np.array(log)
    t = a[:, 0]
    late_nz = (t > 5.5) & (t < 6.0)  # 4.5-5 s after the step (the tau = 1 s estimate filter settles slowly)
    assert np.max(np.abs(a[late_nz, 1] - (nz0 + 0.15))) < 0.03
    late_phi = t > 12.0
    assert np.max(np.abs(a[late_phi, 2] - 20.0)) < 1.5
    assert np.max(np.abs(a[:, 3])) < 3.0  # turn coordination keeps sideslip within 3 deg
    # continuous control (no relay chattering): away from the two command steps, which pass
    # straight through the proportional terms, the virtual command moves < 1 deg per 1/60 s
    dp = np.abs(np.diff(a[:, 4]))
    away = (np.abs(t[1:] - 1.0) > 0.1) & (np.abs(t[1:] - 6.0) > 0.1)
    assert np.max(dp[away]) < 1.0


def test_telemetry_holds_the_seed_figures_signals():
    names = SmcAutopilot.telemetry_names
    for n in ("sigma_nz", "sigma_phi", "s_nz", "s_phi", "dhat_nz", "dhat_phi", "p_c_dps", "q_c_dps", "r_c_total_dps",
              "sigma_p", "sigma_q", "sigma_r", "s_p", "s_q", "s_r", "dhat_p", "dhat_q", "dhat_r", "L_c_rps2", "M_c_rps2", "N_c_rps2"):
        assert n in names


def test_conditions_hold_over_the_gain_schedule():
    """K_Nz and K_M scale with sqrt(qbar/qbar_ref) in [gain_scale_min, gain_scale_max]: condition (b)
    at the largest scale (K_N 1.5 against K_Nz 1.3 x 1.2 = 1.56) and (c) against the largest K_Nz."""
    with pytest.raises(SmcConfigError, match=re.escape("condition (b)") + ".*gain scale 1.2"):
        SmcAutopilot(SmcConfig(k_r=1.5))
    SmcAutopilot(SmcConfig(k_r=1.5, qbar_ref_psf=0.0))  # constant gains: 1.5 > 1.3 holds
    with pytest.raises(SmcConfigError, match=re.escape("condition (c)")):
        SmcAutopilot(SmcConfig(tau_nz=0.65))  # 1/0.65 = 1.54 < 1.3 x 1.2
    with pytest.raises(SmcConfigError, match="estimate_filters"):
        SmcConfig(estimate_filters="ffx").check()


@pytest.mark.parametrize("zeta", [0.6, 1.0, 1.6])
def test_command_model_is_the_exact_second_order_step(zeta):
    """x'' = wn^2 (c - x) - 2 zeta wn x' from rest: x(t) against the closed-form step response
    (Ogata, Modern Control Engineering, 5.3), sampled at the autopilot's step."""
    from flightctl.control.smc_autopilot import _Reference

    wn, dt = 4.0, 1.0 / 60.0
    ref = _Reference(wn, zeta)
    ref.reset(0.0)
    for k in range(1, 121):
        x = ref.step(1.0, dt)
        t = k * dt
        if zeta < 1.0:
            wd = wn * math.sqrt(1 - zeta * zeta)
            exact = 1 - math.exp(-zeta * wn * t) * (math.cos(wd * t) + zeta / math.sqrt(1 - zeta * zeta) * math.sin(wd * t))
        elif zeta == 1.0:
            exact = 1 - math.exp(-wn * t) * (1 + wn * t)
        else:
            r = math.sqrt(zeta * zeta - 1)
            s1, s2 = -wn * (zeta - r), -wn * (zeta + r)
            exact = 1 + (s2 * math.exp(s1 * t) - s1 * math.exp(s2 * t)) / (s1 - s2)
        assert x == pytest.approx(exact, abs=1e-12)


def test_onboard_direct_lift_against_jsbsim(sim):
    """CN per virtual pitch deg through NASA's mixer (flightctl.control.effectiveness, the known
    direct lift of the SMC's Nz channel) against a central difference of JSBSim's CL, CD at 250 KEAS,
    +/-1 deg about zero virtual pitch as the table is (NASA's flap tables kink at 0)."""
    mixer, m = NasaMixer(), EffectivenessModel()
    cn = []
    for de in (-1.0, 1.0):
        surf = dict(zip(("left_wing_flap", "right_wing_flap", "left_upper_body_flap", "right_upper_body_flap",
                         "left_lower_body_flap", "right_lower_body_flap", "rudder"), mixer.allocate(de, 0, 0, 0).commands_deg))
        st = sim.initialize(InitialCondition(-3e4, 0, 8000, 0, -14, keas_kt=250.0, alpha_deg=9.0, surfaces_deg=surf))
        a = math.radians(9.0)
        cn.append(sim.get("CL") * math.cos(a) + sim.get("CD") * math.sin(a))
    assert m.cn_pitch_per_deg(st.mach, 9.0, 0.0) == pytest.approx((cn[1] - cn[0]) / 2.0, rel=0.05)


def test_known_sideslip_moments_act_at_once_with_the_onboard_derivatives(sim):
    """known_sideslip: a sideslip that appears between two steps changes the roll (and with
    "roll+yaw" the yaw) acceleration command at once, by the bare airframe's moment from the onboard
    Cl_beta (Cn_beta): L_c -= qbar S b Cl_beta beta / Ixx, N_c -= qbar S b Cn_beta beta / Izz (all
    of it with known_sideslip_fraction 1, half with the default 0.5), while the observers, reset at
    zero sideslip, are the same in every configuration; "off", the commands do not see it yet. The
    default is "roll" at half."""
    assert SmcConfig().known_sideslip == "roll"
    assert SmcConfig().known_sideslip_fraction == 0.5
    tr = trim_glide(sim, h_rwy_ft=3000, keas_kt=220)
    st = sim.read_state(VehicleState())
    cmd = GuidanceCommand(nz_cmd_g=st.nz_g, phi_cmd_deg=0.0, speedbrake_cmd_deg=15.0)
    configs = {known: SmcConfig(known_sideslip=known, known_sideslip_fraction=1.0) for known in ("off", "roll", "roll+yaw")}
    configs["half"] = SmcConfig()  # the default: "roll" at half
    out = {}
    for known, cfg in configs.items():
        ap = SmcAutopilot(cfg)
        ap.trim_virtual_deg = (tr.wing_flap_deg, 0.0, 0.0)
        s0 = sim.read_state(VehicleState())
        ap.reset(s0, cmd)
        s0.beta_deg = 3.0  # a lateral gust's sideslip, nothing else changed
        ap.step(s0, cmd, 1 / 60)
        out[known] = (ap.L_c, ap.M_c, ap.N_c)
    em = EffectivenessModel()
    clb, cnb = em.beta_derivatives_per_deg(st.mach, st.alpha_deg, 15.0)
    c = SmcConfig()
    k = st.qbar_psf * c.area_ft2 * em.b_ft * 3.0
    for known in ("roll", "roll+yaw"):
        assert out[known][0] - out["off"][0] == pytest.approx(-k * clb / c.ixx, rel=1e-9)
        assert out[known][1] == out["off"][1]
    assert out["roll+yaw"][2] - out["off"][2] == pytest.approx(-k * cnb / c.izz, rel=1e-9)
    assert out["roll"][2] == out["off"][2]
    assert out["half"][0] - out["off"][0] == pytest.approx(-0.5 * k * clb / c.ixx, rel=1e-9)
    assert out["half"][1:] == out["off"][1:]
    assert -k * clb / c.ixx > 0.1  # 3 deg is worth more than 0.1 rad/s^2 of roll acceleration here
    with pytest.raises(SmcConfigError, match="known_sideslip"):
        SmcAutopilot(SmcConfig(known_sideslip=True))
    for bad in (0.0, -0.5, 1.5):
        with pytest.raises(SmcConfigError, match="known_sideslip_fraction"):
            SmcAutopilot(SmcConfig(known_sideslip_fraction=bad))
