"""Guidance phase logic, rates and reference lines (docs/guidance.md sections 2, 5, 7)."""

import math

import pytest

from flightctl.guidance import AL_RATE_HZ, PHASE_NAMES, TAEM_RATE_HZ, Guidance, profiles as pr
from flightctl.guidance.autoland import AutolandGuidance
from flightctl.guidance.taem import PH_ACQ, PH_HAC, PH_PREFINAL, PH_STURN, TaemGuidance
from flightctl.core.state import VehicleState

G = 32.174


def _state(t=0.0, x=-150000.0, y=-60000.0, h=40000.0, psi=30.0, v=800.0, gam=-10.0, keas=280.0, q=266.0,
           mach=0.8, phi=0.0, wow=False):
    c = math.cos(math.radians(gam))
    return VehicleState(t_s=t, x_rwy_ft=x, y_rwy_ft=y, h_rwy_ft=h,
                        vx_rwy_fps=v * c * math.cos(math.radians(psi)), vy_rwy_fps=v * c * math.sin(math.radians(psi)),
                        hdot_fps=v * math.sin(math.radians(gam)), psi_rwy_deg=psi, vtas_fps=v, vground_fps=v * c,
                        keas_kt=keas, mach=mach, qbar_psf=q, gamma_deg=gam, phi_deg=phi, wow=wow)


def test_phase_names_cover_all_codes():
    assert PHASE_NAMES[PH_STURN] == "S_TURN" and PHASE_NAMES[PH_ACQ] == "ACQUISITION"
    assert PHASE_NAMES[PH_HAC] == "HEADING_ALIGNMENT" and PHASE_NAMES[PH_PREFINAL] == "PREFINAL"
    assert PHASE_NAMES[4:] == ["OUTER_GLIDESLOPE", "PREFLARE", "INNER_GLIDESLOPE", "FINAL_FLARE", "ROLLOUT"]


def test_rates_and_zero_order_hold():
    g = Guidance()
    s = _state()
    g.reset(s)
    assert g.rate_hz == TAEM_RATE_HZ == 2.0
    c = g.step(s)
    nz0 = c.nz_cmd_g
    assert not g.needs_update(0.25)  # 2 Hz: next update at 0.5 s
    s2 = _state(t=0.25, gam=-30.0)
    assert g.step(s2).nz_cmd_g == nz0  # held
    assert g.needs_update(0.5)
    assert c.r_cmd_dps == 0.0
    assert AL_RATE_HZ == 10.0


def test_acquisition_to_hac_at_1p1_radius():
    t = TaemGuidance(side=1)
    xc, yc = t.x_exit, t.rf
    # far away: acquisition
    t.step(_state(x=-200000.0, y=-50000.0, h=40000.0))
    assert t.phase == PH_ACQ
    # heading along the circle, 1.05 Rf from the centre on the far side (turn ~180 left): HAC
    t2 = TaemGuidance(side=1)
    r = 1.05 * t2.rf
    t2.step(_state(x=xc - 0.0, y=yc + r, h=20000.0, psi=180.0, mach=0.6))
    assert t2.phase == PH_HAC
    # 1.2 R away: still acquisition
    t3 = TaemGuidance(side=1)
    t3.step(_state(x=xc - 40000.0, y=yc + 1.3 * (t3.rf + t3.k * 200 ** 2), h=20000.0, psi=180.0, mach=0.6))
    assert t3.phase == PH_ACQ


def test_hac_to_prefinal_below_5_deg_turn():
    t = TaemGuidance(side=1)
    t.phase = PH_HAC
    # on the circle just before the exit: heading -3 deg (3 deg of right turn remaining)
    psi = -3.0
    x = t.x_exit + t.rf * math.sin(math.radians(psi))
    y = t.rf - t.rf * math.cos(math.radians(psi))
    t.turn_deg = 3.0
    t.step(_state(x=x, y=y, h=12000.0, psi=psi, mach=0.55))
    assert t.phase == PH_PREFINAL


def test_sturn_entered_above_energy_line_and_left_below():
    t = TaemGuidance(side=1)
    # Mach 1.0 (below MACH_SB_CLOSED, above which the speedbrake stays closed)
    s = _state(x=-250000.0, y=-20000.0, h=60000.0, v=1500.0, mach=1.0, psi=0.0)
    rtg, _ = t.predicted_rtg(s.x_rwy_ft, s.y_rwy_ft, 1)
    e_line = pr.energy_nominal_ft(rtg) + pr.energy_sturn_delta_ft(rtg)
    # put the vehicle 5,000 ft of energy above the S-turn line
    s.h_rwy_ft = e_line + 5000.0 - s.vtas_fps ** 2 / (2 * G)
    _, phi, sb, ph = t.step(s)
    assert ph == PH_STURN and sb == pr.SB_MAX_DEG
    # below nominal + STURN_EXIT_FRACTION*delta: back to acquisition
    s.t_s = 0.5
    s.h_rwy_ft = pr.energy_nominal_ft(rtg) - s.vtas_fps ** 2 / (2 * G)
    assert t.step(s)[3] == PH_ACQ


def test_speedbrake_closed_supersonic_even_in_sturn():
    # docs/guidance.md 2: through NASA's mixer the speedbrake costs supersonic pitch trim (largest
    # trimmable alpha at Mach 2: 5.1 deg closed, 2.9 deg at SB 15), so it stays shut above MACH_SB_CLOSED
    t = TaemGuidance(side=1)
    s = _state(x=-250000.0, y=-20000.0, h=60000.0, v=1500.0, mach=1.5, psi=0.0)
    rtg, _ = t.predicted_rtg(s.x_rwy_ft, s.y_rwy_ft, 1)
    s.h_rwy_ft = pr.energy_nominal_ft(rtg) + pr.energy_sturn_delta_ft(rtg) + 5000.0 - s.vtas_fps ** 2 / (2 * G)
    _, _, sb, ph = t.step(s)
    assert ph == PH_STURN and sb == 0.0
    s.mach, s.t_s = pr.MACH_SB_CLOSED - 0.01, 0.5
    assert t.step(s)[2] == pr.SB_MAX_DEG


def test_al_handover_windows_and_forced():
    g = Guidance(hac_side=1)
    geom = g.al.geom
    g.reset(_state())
    g.phase = PH_PREFINAL
    g.taem.phase = PH_PREFINAL
    x = -30000.0
    h = geom.ogs_height_ft(x)
    s = _state(t=1.0, x=x, y=0.0, h=h, psi=0.0, gam=-geom.gamma_ogs_deg, mach=0.5, keas=300.0)
    assert g.step(s).phase == 4
    # outside the height window (1,500 ft high) at 9,000 ft: stays in prefinal
    g2 = Guidance(hac_side=1)
    g2.reset(_state())
    g2.phase = g2.taem.phase = PH_PREFINAL
    s2 = _state(t=1.0, x=x, y=0.0, h=h + 1500.0, psi=0.0, gam=-geom.gamma_ogs_deg, mach=0.5)
    assert g2.step(s2).phase == PH_PREFINAL
    # below H_AL_FORCE_FT the handover is forced
    s3 = _state(t=2.0, x=-12000.0, y=800.0, h=pr.H_AL_FORCE_FT - 10.0, psi=0.0, gam=-10.0, mach=0.5)
    assert g2.step(s3).phase == 4


@pytest.mark.parametrize("headwind_kt", [0.0, 8.0, 20.0, 36.0, -25.0])
def test_al_handover_steepens_the_outer_glideslope_for_the_estimated_headwind(headwind_kt):
    # the approach's OGS is chosen at the handover from the wind estimate (profiles.ogs_gamma_for_headwind_deg);
    # the aim point is the profile's (plus the wind shift), the other segments unchanged
    g = Guidance(hac_side=1)
    geom = g.al.geom
    g.reset(_state())
    g.phase = g.taem.phase = PH_PREFINAL
    g.wind.update = lambda s: None  # hold the estimate
    g.wind.wx_fps = -headwind_kt * 6076.11548556 / 3600.0
    x = -30000.0
    s = _state(t=1.0, x=x, y=0.0, h=geom.ogs_height_ft(x), psi=0.0, gam=-geom.gamma_ogs_deg, mach=0.5, keas=300.0)
    assert g.step(s).phase == 4
    want = pr.ogs_gamma_for_headwind_deg(headwind_kt)
    assert g.al.geom.gamma_ogs_deg == want
    assert (want > pr.GAMMA_OGS_DEG) is (headwind_kt > pr.GAMMA_OGS_HW_MIN_KT)
    assert g.al.geom.x_aim_ogs_ft == geom.x_aim_ogs_ft and g.al.geom.gamma_igs_deg == geom.gamma_igs_deg
    if want == pr.GAMMA_OGS_DEG:
        assert g.al.geom is geom  # no wind beyond the threshold: the very same geometry


def test_autoland_segments_gear_and_rollout():
    al = AutolandGuidance()
    g = al.geom
    seq = []
    for t, x in enumerate([g.x_pf1_ft - 100.0, g.x_pf1_ft + 100.0, g.x_pf2_ft + 50.0]):
        h, _, _ = g.reference(x)
        out = al.step(_state(t=0.1 * t, x=x, y=0.0, h=h, psi=0.0, gam=-5.0, keas=280.0, mach=0.4))
        seq.append(out[4])
    assert seq == [4, 5, 6]
    assert al.gear_down == (g.reference(g.x_pf2_ft + 50.0)[0] < pr.H_GEAR_FT)
    out = al.step(_state(t=1.0, x=g.x_fl_ft - 200.0, y=0.0, h=pr.H_FLARE_FT - 1.0, psi=0.0, gam=-1.5, keas=230.0,
                         mach=0.35))
    assert out[4] == 7 and out[3] is True  # flare triggered by height; gear down below 300 ft
    assert abs(out[1]) <= pr.PHI_MAX_FLARE_DEG
    out = al.step(_state(t=1.1, x=2000.0, y=0.0, h=5.0, psi=0.0, gam=-0.5, keas=190.0, mach=0.29, wow=True))
    assert out[4] == 8 and out[0] == 1.0


def test_energy_lines_monotone_and_consistent():
    e = pr.E_NOM_FT
    assert all(b >= a for a, b in zip(e, e[1:]))
    assert all(d >= 0.0 for d in pr.E_STURN_DELTA_FT)
    # on the final the nominal energy is the OGS at 300 KEAS: h_ref(rtg) + V^2/2g > h_ref
    for r in (10000.0, 30000.0):
        assert pr.energy_nominal_ft(r) > pr.altitude_reference(r)[0]
    # the altitude reference meets the OGS line at the HAC exit (value within 1 ft)
    from flightctl.guidance.autoland import default_geometry
    geom = default_geometry()
    assert pr.altitude_reference(-pr.X_HAC_EXIT_FT)[0] == pytest.approx(geom.ogs_height_ft(pr.X_HAC_EXIT_FT), abs=1.0)


def test_nz_limits_respected():
    t = TaemGuidance(side=1)
    nz_prev = None
    for i in range(20):
        s = _state(t=0.5 * i, h=80000.0, gam=-40.0)  # far below/above reference: saturates
        nz, phi, sb, ph = t.step(s)
        assert pr.NZ_MIN_G <= nz <= pr.NZ_MAX_G
        assert abs(t.dnz) <= pr.DNZ_MAX_TAEM_G + 1e-12
        if nz_prev is not None:
            assert abs(t.dnz - nz_prev) <= pr.DNZ_RATE_TAEM_GPS * 0.5 + 1e-9  # 0.1 g/s rate limit
        nz_prev = t.dnz
        assert 0.0 <= sb <= 60.0 and abs(phi) <= pr.PHI_MAX_ACQ_DEG


def test_bad_side_rejected():
    with pytest.raises(ValueError, match="hac_side"):
        Guidance(hac_side=2)


def _acq_state_with_deficit(t, deficit_ft, mach=0.7):
    s = _state(x=-200000.0, y=-50000.0, h=30000.0, mach=mach)
    rtg, _ = t.predicted_rtg(s.x_rwy_ft, s.y_rwy_ft, t.side)
    s.h_rwy_ft = pr.energy_nominal_ft(rtg) - deficit_ft - s.vtas_fps ** 2 / (2 * G)
    return s


@pytest.mark.parametrize("deficit_ft, sb_deg, mep", [
    (pr.E_MEP_FT + 500.0, pr.SB_NOM_TAEM_DEG, True),  # a deficit beyond E_MEP_FT: always
    (pr.E_MEP_FLOOR_FT + 500.0, pr.SB_NOM_TAEM_DEG, False),  # a smaller one, speedbrake still open
    (pr.E_MEP_FLOOR_FT + 500.0, pr.SB_DRAG_FLOOR_DEG, True),  # ... at its drag floor: nothing to close
    (pr.E_MEP_FLOOR_FT - 500.0, pr.SB_DRAG_FLOOR_DEG, False),
])
def test_minimum_entry_point_for_a_deficit_the_speedbrake_cannot_make_up(deficit_ft, sb_deg, mep):
    # docs/guidance.md 4 and 5.1: the HAC moves 10,000 ft toward the runway when the energy is short
    # by E_MEP_FT, or by E_MEP_FLOOR_FT once the speedbrake is at its drag floor (0-15 deg: the same drag)
    t = TaemGuidance(side=1)
    t.sb_cmd = sb_deg
    t.step(_acq_state_with_deficit(t, deficit_ft))
    assert t.mep is mep
    assert t.x_exit == (pr.X_HAC_EXIT_MEP_FT if mep else pr.X_HAC_EXIT_FT)


def test_minimum_entry_point_keeps_the_track_it_saves_as_energy():
    # the move saves predicted track; the energy reference keeps it (E_nom(rtg + saved)), so the energy
    # error is the one before the move (not a surplus for the speedbrake to spend) while the altitude
    # reference is the shorter track's (before 0.6.0 the error after the move was the deficit less the
    # saving)
    t = TaemGuidance(side=1)
    t.sb_cmd = pr.SB_DRAG_FLOOR_DEG
    s = _acq_state_with_deficit(t, pr.E_MEP_FLOOR_FT + 500.0)
    rtg_long, _ = t.predicted_rtg(s.x_rwy_ft, s.y_rwy_ft, t.side)
    t.step(s)
    assert t.mep
    rtg_short, _ = t.predicted_rtg(s.x_rwy_ft, s.y_rwy_ft, t.side)
    assert rtg_long > rtg_short  # the exit moved 10,000 ft toward the runway (from here: 627 ft less track)
    assert t.drtg_e_ft == pytest.approx(rtg_long - rtg_short)
    assert t.rtg_ft == pytest.approx(rtg_short)
    assert t.e_err_ft == pytest.approx(-(pr.E_MEP_FLOOR_FT + 500.0), abs=1e-6)  # wind None: E_ref = E_nom(rtg + saved)
    assert t.h_ref_ft == pytest.approx(pr.altitude_reference(rtg_short)[0])
    t.reset()
    assert t.drtg_e_ft == 0.0


def test_outer_glideslope_for_a_headwind_keeps_the_glide_through_the_air():
    # tan(g) = tan(20 deg) V / (V - (hw - 10 kt)), V = 307 KEAS at sigma 0.862 = 330.66 kt TAS
    assert pr.ogs_gamma_for_headwind_deg(-25.0) == pr.GAMMA_OGS_DEG  # a tailwind: the profile's
    assert pr.ogs_gamma_for_headwind_deg(pr.GAMMA_OGS_HW_MIN_KT) == pr.GAMMA_OGS_DEG
    v = 307.0 / math.sqrt(0.862)
    assert v == pytest.approx(330.66, abs=0.01)
    want = math.degrees(math.atan(math.tan(math.radians(20.0)) * v / (v - 26.0)))
    assert pr.ogs_gamma_for_headwind_deg(36.0) == pytest.approx(want, abs=1e-12)
    assert want == pytest.approx(21.56, abs=0.01)
    # continuous at the threshold, monotonic, capped
    assert pr.ogs_gamma_for_headwind_deg(pr.GAMMA_OGS_HW_MIN_KT + 1e-6) == pytest.approx(pr.GAMMA_OGS_DEG, abs=1e-6)
    g = [pr.ogs_gamma_for_headwind_deg(hw) for hw in range(0, 120, 5)]
    assert g == sorted(g) and g[-1] == pr.GAMMA_OGS_WIND_MAX_DEG


def test_no_minimum_entry_point_while_supersonic():
    t = TaemGuidance(side=1)
    t.sb_cmd = 0.0
    t.step(_acq_state_with_deficit(t, pr.E_MEP_FT + 500.0, mach=1.5))
    assert not t.mep
