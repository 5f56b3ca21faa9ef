"""HAC and approach geometry against hand-computed cases (docs/guidance.md sections 3-4)."""

import math

import pytest

from flightctl.guidance import geometry as geo
from flightctl.guidance.autoland import default_geometry


def test_hac_radius_shuttle_form():
    # R = Rf + k theta^2 (guidance.md: Rf 14,000 ft, k 0.093 ft/deg^2): 180 deg -> 14,000 + 3,013.2
    assert geo.hac_radius_ft(180.0, 14000.0, 0.093) == pytest.approx(17013.2)
    assert geo.hac_radius_ft(-5.0, 14000.0, 0.093) == 14000.0


def test_hac_arc_length_closed_form():
    # integral of R dtheta: pi/180 (Rf th + k th^3/3); 90 deg with k = 0 is a quarter circle
    assert geo.hac_arc_ft(90.0, 10000.0, 0.0) == pytest.approx(math.pi / 2 * 10000.0)
    assert geo.hac_arc_ft(360.0, 14000.0, 0.093) == pytest.approx(
        math.pi / 180 * (14000 * 360 + 0.093 * 360 ** 3 / 3))


def test_tangent_straight_in_on_centreline():
    # vehicle on the extended centreline behind the HAC: tangent point is the exit, no turn
    t = geo.hac_tangent(-200000.0, 0.0, -40000.0, 14000.0, 1, 14000.0, 0.1)
    assert t.turn_deg == 0.0
    assert (t.xt_ft, t.yt_ft) == (pytest.approx(-40000.0), pytest.approx(0.0, abs=1e-6))
    assert t.leg_ft == pytest.approx(160000.0)


def test_tangent_abeam_circle_k0():
    # hand case: right-turn HAC (k = 0, R = 10,000 ft) centred at (0, 10,000); vehicle at
    # (0, 30,000) i.e. 20,000 ft from the centre on its far side.  Tangent leg length
    # sqrt(d^2 - R^2) = 17,320.5 ft, straight-leg heading = bearing(-90) - asin(R/d)(30) = -120 deg,
    # turn remaining from -120 to 0 turning right = 120 deg.
    t = geo.hac_tangent(0.0, 30000.0, 0.0, 10000.0, 1, 10000.0, 0.0)
    assert t.leg_ft == pytest.approx(math.sqrt(20000.0 ** 2 - 10000.0 ** 2))
    assert t.psi_t_deg == pytest.approx(-120.0)
    assert t.turn_deg == pytest.approx(120.0)
    # the tangent point lies on the circle and the leg is perpendicular to the radius there
    assert math.hypot(t.xt_ft - 0.0, t.yt_ft - 10000.0) == pytest.approx(10000.0)
    rx, ry = t.xt_ft, t.yt_ft - 10000.0
    lx, ly = math.cos(math.radians(t.psi_t_deg)), math.sin(math.radians(t.psi_t_deg))
    assert rx * lx + ry * ly == pytest.approx(0.0, abs=1e-6)


def test_tangent_mirror_symmetry():
    a = geo.hac_tangent(-150000.0, -60000.0, -38000.0, 13500.0, 1, 13500.0, 0.175)
    b = geo.hac_tangent(-150000.0, 60000.0, -38000.0, -13500.0, -1, 13500.0, 0.175)
    assert a.turn_deg == pytest.approx(b.turn_deg)
    assert a.leg_ft == pytest.approx(b.leg_ft)
    assert a.psi_t_deg == pytest.approx(-b.psi_t_deg)


def test_spiral_tangent_is_self_consistent():
    # iterated radius equals R(turn) at the converged tangent
    t = geo.hac_tangent(100000.0, -90000.0, -38000.0, -13500.0, -1, 13500.0, 0.175)
    assert t.radius_ft == pytest.approx(geo.hac_radius_ft(t.turn_deg, 13500.0, 0.175), abs=2.0)


def test_turn_remaining_directions():
    assert geo.turn_remaining_deg(-90.0, 1) == pytest.approx(90.0)  # right turn from -90 to 0
    assert geo.turn_remaining_deg(-90.0, -1) == pytest.approx(270.0)
    assert geo.turn_remaining_deg(90.0, -1) == pytest.approx(90.0)


def test_preflare_tangent_points_hand_case():
    # OGS 20 deg aimed at -7,500 ft, IGS 1.5 deg aimed at +1,000 ft, R 20,000 ft (hand computed):
    # intersection x_i = (t_o x_ao - t_i x_ai)/(t_o - t_i); tangent distance R tan(18.5/2)
    g = geo.ApproachGeometry(20.0, -7500.0, 1.5, 1000.0, 20000.0, 60.0, 2.5, 370.0, 5.0)
    to, ti = math.tan(math.radians(20)), math.tan(math.radians(1.5))
    xi = (to * -7500.0 - ti * 1000.0) / (to - ti)
    d = 20000.0 * math.tan(math.radians(9.25))
    assert g.x_int_ft == pytest.approx(xi)
    assert g.x_pf1_ft == pytest.approx(xi - d * math.cos(math.radians(20)))
    assert g.x_pf2_ft == pytest.approx(xi + d * math.cos(math.radians(1.5)))


def _check_continuity(g):
    eps = 1e-3
    for xb in (g.x_pf1_ft, g.x_pf2_ft, g.x_fl_ft):
        h0, s0, _ = g.reference(xb - eps)
        h1, s1, _ = g.reference(xb + eps)
        assert h1 == pytest.approx(h0, abs=1e-3), xb  # value continuous
        assert s1 == pytest.approx(s0, abs=1e-5), xb  # slope continuous
        # numerical slope across the joint agrees with the analytic one
        hm, _, _ = g.reference(xb - 1.0)
        hp, _, _ = g.reference(xb + 1.0)
        assert (hp - hm) / 2.0 == pytest.approx(s0, abs=2e-4), xb


def test_height_reference_continuity_default_and_hand_geometry():
    _check_continuity(default_geometry())
    _check_continuity(geo.ApproachGeometry(20.0, -7500.0, 1.5, 1000.0, 20000.0, 60.0, 2.5, 370.0, 5.0))


def test_flare_geometry_and_time_law_agree():
    g = default_geometry()
    # touchdown: h reaches h_td at x_td with slope -sink/V
    h, s, _ = g.reference(g.x_td_ft)
    assert h == pytest.approx(g.h_td_ft, abs=1e-6)
    assert -s * g.v_flare_fps == pytest.approx(g.sink_td_fps)
    # at flare entry the sink law equals the IGS sink at the design speed
    assert g.flare_hdot_ref_fps(g.h_flare_ft) == pytest.approx(
        -g.v_flare_fps * math.tan(math.radians(g.gamma_igs_deg)))
    # the x-profile is the time law at constant speed: hdot = V dh/dx at any height in the flare
    x = 0.5 * (g.x_fl_ft + g.x_td_ft)
    h, s, _ = g.reference(x)
    assert g.v_flare_fps * s == pytest.approx(g.flare_hdot_ref_fps(h))


def test_touchdown_point_in_box():
    g = default_geometry()
    assert 500.0 < g.x_td_ft < 4000.0


def test_bad_input_rejected():
    with pytest.raises(ValueError, match="gamma_ogs_deg"):
        geo.ApproachGeometry(50.0, -7500.0, 1.5, 1000.0, 20000.0, 60.0, 2.5, 370.0, 5.0)
