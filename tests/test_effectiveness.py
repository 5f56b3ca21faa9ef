"""Onboard effectiveness model (B_A of seed eq. 8.47) vs NASA's DAVE-ML and JSBSim.

References: the generator must reproduce the committed tables byte for byte; derivatives at grid
points equal central differences of NASA's DAVE-ML evaluated directly; angular accelerations equal
JSBSim's (accelerations/{p,q,r}dot-rad_sec2 at zero body rates, Ixz = 0) for +/-1 deg surface
perturbations; the MRP->CG transfer signs equal JSBSim's moments/{m,n}-aero-lbsft (JSBSim does the
transfer itself from AERORP and CG); virtual_commands is the inverse of virtual_b.
"""

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flightctl.control.allocation.mixer import NasaMixer
from flightctl.vehicle.surfaces import LIMITS_DEG
from flightctl.control.effectiveness import DATA_PATH, EffectivenessModel
from flightctl.vehicle.sim import SURFACES, InitialCondition, Simulation

from conftest import HL20_DML, ROOT

X_CG, X_MRP, L_FT, B_FT = 0.555, 0.54, 28.24, 13.89


def _load_tool():
    spec = importlib.util.spec_from_file_location("gen_effectiveness", ROOT / "tools" / "gen_effectiveness.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def tool():
    return _load_tool()


@pytest.fixture(scope="module")
def em():
    return EffectivenessModel()


@pytest.fixture(scope="module")
def sim():
    return Simulation()


def test_json_regenerates_byte_for_byte(tool):
    assert HL20_DML.is_file(), HL20_DML
    assert tool.generate(str(HL20_DML)) == DATA_PATH.read_text()


def test_incremental_evaluator_equals_full_evaluation(tool, dave_model):
    inc = tool.IncrementalEvaluator(dave_model)
    ref_in = tool._inputs(0.9, 4.0, [3.0, -2.0, -5.0, -5.0, 15.0, 15.0, 4.0])
    ref = dave_model.evaluate(ref_in)
    for change in ({"DWFL": 7.0}, {"DRUD": -6.0}, {"ALP_UNLIM": 13.3}, {"DBFUR": -22.0, "DBFLL": 41.0}):
        ins = {**ref_in, **change}
        assert inc.evaluate_near(ref_in, ref, ins) == dave_model.evaluate(ins)


def _dml_cg(model, tool, mach, alpha, surf):
    v = model.evaluate(tool._inputs(mach, alpha, surf))
    a = math.radians(alpha)
    cn = v["CL"] * math.cos(a) + v["CD"] * math.sin(a)
    dx = (X_CG - X_MRP) * L_FT
    return v["CR"], v["CM"] + dx / L_FT * cn, v["CN"] + dx / B_FT * v["CY"]


@pytest.mark.parametrize("mach,alpha,sb", [(0.9, 10.0, 15.0), (2.5, 20.0, 45.0)])
def test_grid_derivatives_equal_dml_central_differences(em, tool, dave_model, mach, alpha, sb):
    base = list(em.base_deflection_deg(sb))
    bs = em.surface_coeffs(mach, alpha, sb)
    for j in range(7):
        lo, hi = LIMITS_DEG[j]
        xp, xm = min(base[j] + 1, hi), max(base[j] - 1, lo)
        sp, sm = list(base), list(base)
        sp[j], sm[j] = xp, xm
        fp, fm = _dml_cg(dave_model, tool, mach, alpha, sp), _dml_cg(dave_model, tool, mach, alpha, sm)
        for k in range(3):
            assert bs[k][j] == pytest.approx((fp[k] - fm[k]) / (xp - xm), rel=1e-7, abs=1e-12)  # 8 digits stored
    assert em.cl(mach, alpha, sb) == pytest.approx(dave_model.evaluate(tool._inputs(mach, alpha, base))["CL"], rel=1e-7)


# ------------------------------------------------------------------------- vs JSBSim
def _accel(sim, mach, alpha, surf, h_ft, beta=0.0):
    ic = InitialCondition(x_rwy_ft=0.0, y_rwy_ft=0.0, h_rwy_ft=h_ft, psi_rwy_deg=0.0, gamma_deg=0.0, mach=mach,
                          alpha_deg=alpha, beta_deg=beta, surfaces_deg=dict(zip(SURFACES, surf)))
    st = sim.initialize(ic)
    assert st.p_rps == st.q_rps == st.r_rps == 0.0
    return (sim["accelerations/pdot-rad_sec2"], sim["accelerations/qdot-rad_sec2"],
            sim["accelerations/rdot-rad_sec2"]), st


# (Mach, alpha, speedbrake, h_rwy, tol_dominant, tol_column): the largest entry of each surface's
# column (its main axis) within tol_dominant of JSBSim's, relatively, every entry within tol_column
# of that largest entry. On the grid the model equals JSBSim up to JSBSim's own table arithmetic;
# between Mach and alpha breakpoints (speedbrake on its breakpoints) the trilinear interpolation
# error measured on the main axis is <= 0.7 %, cross-axis up to 5.2 % of the main entry (the
# rudder's rolling moment at Mach 1.4). Between speedbrake breakpoints the error is larger (see
# docs/effectiveness.md: NASA's flap tables are piecewise linear in deflection).
JSB_POINTS = [
    (0.6, 6.0, 0.0, 20000.0, 1e-4, 1e-4),
    (0.95, 10.0, 15.0, 30000.0, 1e-4, 1e-4),
    (2.0, 8.0, 30.0, 60000.0, 1e-4, 1e-4),
    (0.45, 9.0, 30.0, 15000.0, 0.01, 0.02),
    (0.7, 5.0, 0.0, 20000.0, 0.01, 0.02),
    (1.4, 13.0, 45.0, 45000.0, 0.01, 0.06),
]


@pytest.mark.parametrize("mach,alpha,sb,h,tol_dom,tol_col", JSB_POINTS)
def test_surface_b_matches_jsbsim(em, sim, mach, alpha, sb, h, tol_dom, tol_col):
    base = list(em.base_deflection_deg(sb))
    _, st = _accel(sim, mach, alpha, base, h)
    b = em.surface_b(st.mach, st.alpha_deg, sb, st.qbar_psf)
    for j in range(7):
        lo, hi = LIMITS_DEG[j]
        xp, xm = min(base[j] + 1, hi), max(base[j] - 1, lo)
        sp, sm = list(base), list(base)
        sp[j], sm[j] = xp, xm
        ap, _ = _accel(sim, mach, alpha, sp, h)
        am, _ = _accel(sim, mach, alpha, sm, h)
        jsb = [(ap[k] - am[k]) / (xp - xm) for k in range(3)]
        kd = max(range(3), key=lambda k: abs(jsb[k]))
        scale = abs(jsb[kd])
        assert scale > 1e-3, (SURFACES[j], jsb)
        assert b[kd][j] == pytest.approx(jsb[kd], rel=tol_dom), (SURFACES[j], kd)
        for k in range(3):
            assert b[k][j] == pytest.approx(jsb[k], abs=tol_col * scale), (SURFACES[j], k, b[k][j], jsb[k])


@pytest.mark.parametrize("mach,alpha,sb,h", [(0.6, 6.0, 30.0, 20000.0), (0.8, 12.0, 0.0, 20000.0)])
def test_virtual_b_matches_jsbsim_through_nasa_mixer(em, sim, mach, alpha, sb, h):
    _, st = _accel(sim, mach, alpha, list(em.base_deflection_deg(sb)), h)
    b = em.virtual_b(st.mach, st.alpha_deg, sb, st.qbar_psf)
    mixer = NasaMixer()
    for col, channel in enumerate(("roll", "pitch", "yaw")):
        acc = []
        for s in (1.0, -1.0):
            cmd = {"pitch": 0.0, "roll": 0.0, "yaw": 0.0, channel: s}
            surf = list(mixer.allocate(cmd["pitch"], cmd["roll"], cmd["yaw"], sb).commands_deg)
            acc.append(_accel(sim, mach, alpha, surf, h)[0])
        jsb = [(acc[0][k] - acc[1][k]) / 2.0 for k in range(3)]
        scale = max(abs(x) for x in jsb)
        for k in range(3):
            assert b[k][col] == pytest.approx(jsb[k], abs=1e-4 * scale), (channel, k)


def test_cg_transfer_signs_match_jsbsim(em, sim):
    """JSBSim moves the MRP (AERORP) moments to the CG itself: the differences must be
    +(x_cg - x_mrp) L/cbar * CN in pitch and +(x_cg - x_mrp) L/b * CY in yaw (nose up, nose right)."""
    _, st = _accel(sim, 0.6, 8.0, [0.0] * 7, 20000.0, beta=5.0)
    q, s = sim["aero/qbar-psf"], 286.45
    a = math.radians(sim["aero/alpha-deg"])
    cl, cd, cy = sim["aero/hl20/CL"], sim["aero/hl20/CD"], sim["aero/hl20/CY"]
    cm_mrp, cn_mrp = sim["aero/hl20/Cm"], sim["aero/hl20/Cn"]
    cn_force = cl * math.cos(a) + cd * math.sin(a)
    assert cn_force > 0.1 and abs(cy) > 0.01
    cm_cg = sim["moments/m-aero-lbsft"] / (q * s * L_FT)
    cn_cg = sim["moments/n-aero-lbsft"] / (q * s * B_FT)
    assert (cm_cg - cm_mrp) / cn_force == pytest.approx(+(X_CG - X_MRP), rel=1e-9)
    assert (cn_cg - cn_mrp) / cy == pytest.approx(+(X_CG - X_MRP) * L_FT / B_FT, rel=1e-9)
    # The tables use the same transfer: base Cm about the CG at a grid point (beta 0).
    _, st = _accel(sim, 0.6, 8.0, [0.0] * 7, 20000.0)
    cm_jsb = sim["moments/m-aero-lbsft"] / (sim["aero/qbar-psf"] * s * L_FT)
    assert em.cm_cg(0.6, 8.0, 0.0) == pytest.approx(cm_jsb, rel=1e-6, abs=1e-9)


def test_cl_cd_cn_alpha_match_jsbsim(em, sim):
    mach, alpha, sb = 0.8, 10.0, 15.0
    base = list(em.base_deflection_deg(sb))
    _accel(sim, mach, alpha, base, 20000.0)
    assert em.cl(mach, alpha, sb) == pytest.approx(sim["aero/hl20/CL"], rel=1e-7)
    assert em.cd(mach, alpha, sb) == pytest.approx(sim["aero/hl20/CD"], rel=1e-7)
    cn = []
    for a in (alpha + 0.5, alpha - 0.5):
        _accel(sim, mach, a, base, 20000.0)
        r = math.radians(sim["aero/alpha-deg"])
        cn.append(sim["aero/hl20/CL"] * math.cos(r) + sim["aero/hl20/CD"] * math.sin(r))
    assert em.cn_alpha_per_rad(mach, alpha, sb) == pytest.approx((cn[0] - cn[1]) / math.radians(1.0), rel=1e-6)


@pytest.mark.parametrize("mach,alpha,sb", [(0.3, 16.0, 15.0), (0.6, 8.0, 0.0), (0.9, 12.0, 30.0)])
def test_sideslip_derivatives_match_jsbsim(em, sim, mach, alpha, sb):
    """Cl_beta and Cn_beta about the CG (the SMC/SMDO's known sideslip moments) against JSBSim's own
    rolling and yawing moments at +/-2 deg of beta, on a grid point (no interpolation): the dihedral
    effect is stable (Cl_beta < 0: wind from the right rolls left) and so is the weathercock."""
    base = list(em.base_deflection_deg(sb))
    mom = []
    for beta in (2.0, -2.0):
        _accel(sim, mach, alpha, base, 20000.0, beta=beta)
        q = sim["aero/qbar-psf"] * 286.45 * B_FT
        mom.append((sim["moments/l-aero-lbsft"] / q, sim["moments/n-aero-lbsft"] / q, sim["aero/beta-deg"]))
    dbeta = mom[0][2] - mom[1][2]
    assert dbeta == pytest.approx(4.0, abs=1e-6)
    clb, cnb = em.beta_derivatives_per_deg(mach, alpha, sb)
    assert clb < 0.0 and cnb > 0.0
    assert clb == pytest.approx((mom[0][0] - mom[1][0]) / dbeta, rel=1e-6)
    assert cnb == pytest.approx((mom[0][1] - mom[1][1]) / dbeta, rel=1e-6)


# --------------------------------------------------------------------- B_A inversion
@pytest.mark.parametrize("mach,alpha,sb,qbar", [
    (0.3, -2.0, 0.0, 80.0), (0.6, 6.0, 30.0, 245.0), (0.62, 7.3, 22.0, 250.0),
    (0.97, 15.5, 40.0, 300.0), (1.6, 27.0, 45.0, 500.0), (2.5, 30.0, 5.0, 150.0)])
def test_virtual_commands_invert_virtual_b(em, mach, alpha, sb, qbar):
    b = em.virtual_b(mach, alpha, sb, qbar)
    for x in ((1.0, 2.0, -3.0), (-10.0, 0.5, 4.0), (0.0, 0.0, 1.0)):  # (roll, pitch, yaw)
        acc = [sum(b[i][j] * x[j] for j in range(3)) for i in range(3)]
        pitch, roll, yaw = em.virtual_commands(mach, alpha, sb, qbar, *acc)
        assert (roll, pitch, yaw) == pytest.approx(x, rel=1e-9, abs=1e-9)


def test_virtual_commands_regularised_where_rudder_is_ineffective(em):
    """NASA's rudder has no effect at Mach >= 3: the yaw column vanishes, the yaw command is 0 and
    roll/pitch are the (damped) least-squares solution (reference: the pseudo-inverse)."""
    b = em.virtual_b(3.5, 8.0, 15.0, 200.0)
    assert all(b[i][2] == 0.0 for i in range(3))
    acc = (0.3, -0.2, 0.05)
    pitch, roll, yaw = em.virtual_commands(3.5, 8.0, 15.0, 200.0, *acc)
    x_ls = np.linalg.lstsq(np.array(b), np.array(acc), rcond=None)[0]
    assert yaw == 0.0
    assert (roll, pitch) == pytest.approx((x_ls[0], x_ls[1]), rel=0.02)
    # Continuity of the regularisation: a slightly effective rudder (Mach 2.99, interpolated).
    p1 = em.virtual_commands(2.999, 8.0, 15.0, 200.0, *acc)
    p2 = em.virtual_commands(2.9999, 8.0, 15.0, 200.0, *acc)
    assert all(math.isfinite(z) for z in p1 + p2)
    assert p1[0] == pytest.approx(p2[0], rel=0.01)


def test_interpolation_is_clamped_at_table_ends(em):
    assert em.cl(0.1, 5.0, 0.0) == em.cl(0.3, 5.0, 0.0)
    assert em.cl(5.0, 40.0, 60.0) == em.cl(4.0, 30.0, 45.0)
    assert em.surface_coeffs(0.6, -5.0, -3.0) == em.surface_coeffs(0.6, -2.0, 0.0)
    # Midway between breakpoints: the average (linear in each coordinate).
    assert em.cd(0.7, 6.0, 0.0) == pytest.approx(0.5 * (em.cd(0.6, 6.0, 0.0) + em.cd(0.8, 6.0, 0.0)), rel=1e-12)


def test_one_look_up_schedules_give_the_single_methods_numbers_bit_for_bit(em):
    # the SMC/SMDO's schedule reads these from one look-up: the same corners summed in the same
    # order as the methods called one by one (on and between breakpoints, clamped beyond the grid)
    rng = np.random.default_rng(7)
    points = [(0.3, 16.0, 15.0), (0.9, 4.0, 0.0), (5.0, 40.0, 60.0)]
    points += [(float(rng.uniform(0.2, 4.2)), float(rng.uniform(-4.0, 32.0)), float(rng.uniform(0.0, 50.0)))
               for _ in range(200)]
    for mach, alpha, sb in points:
        qbar = float(rng.uniform(20.0, 500.0))
        cna, b, cnp, cm = em.schedule_terms(mach, alpha, sb, qbar)
        assert (cna, b) == em.schedule(mach, alpha, sb, qbar)
        assert cna == em.cn_alpha_per_rad(mach, alpha, sb) and b == em.virtual_b(mach, alpha, sb, qbar)
        assert cnp == em.cn_pitch_per_deg(mach, alpha, sb) and cm == em.cm_cg(mach, alpha, sb)


def test_bad_input_is_a_value_error(em):
    with pytest.raises(ValueError, match="qbar_psf"):
        em.virtual_b(0.6, 5.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="non-finite"):
        em.surface_b(float("nan"), 5.0, 0.0, 100.0)


def test_onboard_modules_never_import_jsbsim():
    code = ("import sys, flightctl.control.effectiveness, flightctl.control.allocation.constrained; "
            "assert 'jsbsim' not in sys.modules, 'jsbsim imported'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=str(ROOT))


# ------------------------------------------------------------------ one-sided slopes
def test_one_sided_slopes_match_jsbsim_and_differ_at_the_wing_flap_kink(em, sim):
    """NASA's wing-flap tables have a breakpoint at 0 deg: the one-sided slopes are JSBSim's
    forward/backward differences, the central one their mean, and at Mach 0.9 the TE-down pitch
    power is about 40 % of the TE-up one."""
    mach, alpha, sb, h = 0.9, 4.0, 0.0, 25000.0
    base = list(em.base_deflection_deg(sb))
    a0, st = _accel(sim, mach, alpha, base, h)
    up, dn = em.surface_b_sided(st.mach, st.alpha_deg, sb, st.qbar_psf)
    central = em.surface_b(st.mach, st.alpha_deg, sb, st.qbar_psf)
    for j in (0, 1, 6):  # wing flaps and rudder (both sides free at SB 0)
        sp, sm = list(base), list(base)
        sp[j], sm[j] = 1.0, -1.0
        ap, _ = _accel(sim, mach, alpha, sp, h)
        am, _ = _accel(sim, mach, alpha, sm, h)
        for k in range(3):
            assert up[k][j] == pytest.approx(ap[k] - a0[k], rel=1e-5, abs=1e-9)
            assert dn[k][j] == pytest.approx(a0[k] - am[k], rel=1e-5, abs=1e-9)
            assert central[k][j] == pytest.approx(0.5 * (up[k][j] + dn[k][j]), rel=1e-6, abs=1e-12)
    assert up[1][0] / dn[1][0] == pytest.approx(0.40, abs=0.03)


@pytest.mark.parametrize("mach,alpha,sb,h", [(0.6, 6.0, 30.0, 20000.0), (0.9, 4.0, 45.0, 25000.0),
                                             (1.2, 10.0, 0.0, 35000.0), (0.95, 16.0, 30.0, 30000.0)])
def test_sided_b_a_through_nasa_mixer_achieves_the_commanded_accelerations_in_jsbsim(em, sim, mach, alpha, sb, h):
    """Closed chain eq. 8.47 -> 8.48 on the table grid: NasaMixer(virtual_commands_sided(a_c)) gives
    a_c in JSBSim within 0.1 % of the largest; the central-difference B_A misses by 3-45 % here."""
    a0, st = _accel(sim, mach, alpha, list(em.base_deflection_deg(sb)), h)
    mixer = NasaMixer()
    for acc_c in ((0.3, -0.2, 0.05), (-0.5, 0.3, -0.1), (0.1, 0.4, 0.0)):
        pitch, roll, yaw = em.virtual_commands_sided(st.mach, st.alpha_deg, sb, st.qbar_psf, *acc_c)
        got, _ = _accel(sim, mach, alpha, list(mixer.allocate(pitch, roll, yaw, sb).commands_deg), h)
        scale = max(abs(x) for x in acc_c)
        for k in range(3):
            assert got[k] - a0[k] == pytest.approx(acc_c[k], abs=1e-3 * scale), (acc_c, k)
        # The sided matrix of those signs maps the commands back to a_c (round trip).
        b = em.virtual_b_sided(st.mach, st.alpha_deg, sb, st.qbar_psf, roll, pitch, yaw)
        back = [b[i][0] * roll + b[i][1] * pitch + b[i][2] * yaw for i in range(3)]
        assert back == pytest.approx(list(acc_c), rel=1e-9, abs=1e-12)
