"""Fault-aware guidance: a detected body flap held far from flush shortens the TAEM track, keeps the
longer track's references and flies a steeper outer glideslope (flightctl.guidance.Guidance.set_failure,
TaemGuidance.fault_mode; docs/faults.md).

References: the profile constants (flightctl.guidance.profiles: JAM_STEEP_DEG, GAMMA_OGS_JAM_DEG,
DX_EXIT_FAULT_FT, X_HAC_EXIT_FAULT_MIN_FT) and the nominal tables E_NOM_FT / H_REF_FT the references
are read from; a glideslope of angle gamma through the aim point X_AIM_OGS_FT has the height
(rtg + X_AIM_OGS_FT) tan(gamma) on the final.
"""

import math

import pytest

from flightctl.analysis.metrics import touchdown_check
from flightctl.control import make_autopilot
from flightctl.flight.loop import FlightConfig, fly
from flightctl.flight.scenario import apply_overrides, load_scenario

from flightctl.core.state import VehicleState
from flightctl.guidance import Guidance, profiles as pr
from flightctl.guidance.taem import PH_ACQ, PH_HAC, TaemGuidance
from flightctl.vehicle.surfaces import SURFACE_ORDER

LL = SURFACE_ORDER.index("left_lower_body_flap")
RU = SURFACE_ORDER.index("right_upper_body_flap")
RUDDER = SURFACE_ORDER.index("rudder")
X_FAULT = min(pr.X_HAC_EXIT_FT + pr.DX_EXIT_FAULT_FT, pr.X_HAC_EXIT_FAULT_MIN_FT)


def state(x=-42000.0, y=-150000.0, h=70000.0, mach=2.0):
    """Abeam the runway as from the TAEM interface; supersonic, where no minimum entry point is
    taken for energy."""
    return VehicleState(t_s=60.0, x_rwy_ft=x, y_rwy_ft=y, h_rwy_ft=h, vx_rwy_fps=600.0, vy_rwy_fps=1800.0,
                        hdot_fps=-150.0, vtas_fps=2000.0, mach=mach, qbar_psf=250.0, gamma_deg=-4.0)


def test_a_big_jam_in_the_acquisition_moves_the_hac_exit_and_steepens_the_glideslope():
    g = Guidance()
    g.reset(state())
    g.step(state())
    assert g.taem.phase == PH_ACQ and g.taem.x_exit == pr.X_HAC_EXIT_FT
    what = g.set_failure(LL, "jam", 40.0)
    assert what and "left_lower_body_flap" in what
    assert g.taem.x_exit == X_FAULT
    move = X_FAULT - pr.X_HAC_EXIT_FT
    assert 0.5 * move < g.taem.drtg_ft < 1.5 * move  # the track saved: about the final's shortening
    assert g.al.geom.gamma_ogs_deg == pr.GAMMA_OGS_JAM_DEG
    assert g.al.geom.x_aim_ogs_ft == pr.X_AIM_OGS_FT  # the same aim point
    assert g.set_failure(RU, "jam", -50.0) is None  # once
    assert g.taem.x_exit == X_FAULT


@pytest.mark.parametrize("index,kind,value", [
    (LL, "jam", pr.JAM_STEEP_DEG - 0.1),  # within the speedbrake's margin
    (RU, "jam", -(pr.JAM_STEEP_DEG - 0.1)),
    (LL, "float", 0.0),  # floats at flush
    (LL, "loss_of_effectiveness", 0.5),  # not held
    (RUDDER, "jam", 25.0),  # not a body flap
])
def test_faults_that_cost_no_glide_change_nothing(index, kind, value):
    g = Guidance()
    g.reset(state())
    g.step(state())
    geom = g.al.geom
    assert g.set_failure(index, kind, value) is None
    assert g.taem.x_exit == pr.X_HAC_EXIT_FT and g.taem.drtg_ft == 0.0 and g.al.geom is geom


def test_a_hardover_is_judged_at_its_stop():
    g = Guidance()
    g.reset(state())
    g.step(state())
    assert g.set_failure(RU, "hardover", -1.0)  # the upper flap's stop: -60 deg
    assert g.taem.x_exit == X_FAULT


def test_no_fault_mode_once_the_hac_or_the_approach_has_begun():
    g = Guidance()
    g.reset(state())
    g.step(state())
    g.taem.phase = PH_HAC
    assert g.set_failure(LL, "jam", 50.0) is None
    g = Guidance()
    g.reset(state())
    g.step(state())
    g.phase = 4  # OUTER_GLIDESLOPE
    assert g.set_failure(LL, "jam", 50.0) is None
    assert g.al.geom.gamma_ogs_deg == pr.GAMMA_OGS_DEG


def test_the_references_are_the_longer_tracks_and_the_final_no_higher_than_the_steep_glideslope():
    taem = TaemGuidance(side=1)
    s = state()
    taem.step(s)
    rtg0 = taem.rtg_ft
    assert taem.e_ref_ft == pytest.approx(pr.energy_nominal_ft(rtg0), abs=1e-9)
    assert taem.fault_mode(pr.GAMMA_OGS_JAM_DEG)
    s.t_s += 0.5
    taem.step(s)
    d = taem.drtg_ft
    assert 0.5 * pr.DX_EXIT_FAULT_FT < d < 1.5 * pr.DX_EXIT_FAULT_FT
    assert taem.rtg_ft == pytest.approx(rtg0 - d, abs=50.0)  # d is the track saved (the vehicle moved 0.5 s)
    # the energy reference is the nominal one of the longer track: the saving is energy in hand
    assert taem.e_ref_ft == pytest.approx(pr.energy_nominal_ft(taem.rtg_ft + d), abs=1e-9)
    assert taem.h_ref_ft == pytest.approx(pr.altitude_reference(taem.rtg_ft + d)[0], abs=1e-9)
    # on the final, the altitude reference is the steep glideslope where that is lower
    f = TaemGuidance(side=1)
    f.step(state())
    assert f.fault_mode(pr.GAMMA_OGS_JAM_DEG)
    f.phase = 3  # PREFINAL: rtg = -x
    x = X_FAULT + 1000.0
    f.step(state(x=x, y=0.0, h=9000.0, mach=0.8))
    h_gs = (-x + pr.X_AIM_OGS_FT) * math.tan(math.radians(pr.GAMMA_OGS_JAM_DEG))
    assert f.h_ref_ft == pytest.approx(min(h_gs, pr.altitude_reference(-x + f.drtg_ft)[0]), abs=1e-9)
    assert f.h_ref_ft == pytest.approx(h_gs, abs=1e-9)


@pytest.mark.parametrize("fault_mode", [True, False])
def test_a_lower_flap_jammed_at_30_deg_lands_faster_with_the_fault_mode(monkeypatch, fault_mode):
    """One of the training flights of docs/faults.md (seed 11, the SMC/SMDO, the left lower body flap
    jammed at +30 deg at 120 s, detected 0.5 s later, constrained allocator): with the fault mode it
    lands inside every limit (197 KEAS, 1.0 ft/s); without it (the threshold out of reach) it arrives
    slower: in 0.5.0 at 164 KEAS and 6.9 ft/s, outside the limits; from 0.6.0, whose minimum entry
    point keeps the energy it saves (docs/guidance.md 4), at 177 KEAS and 3.4 ft/s, inside; in 0.9.0
    (the SMC/SMDO knowing the rolling moment of sideslip) at 159 KEAS and 4.8 ft/s, outside on
    speed. With the fault mode it lands inside every limit in every version since 0.5.0."""
    if not fault_mode:
        monkeypatch.setattr(pr, "JAM_STEEP_DEG", 1e9)
    sc = apply_overrides(load_scenario("jam-lower-body-flap"), ["seed=11", "faults.0.position_deg=30.0",
                                                                "faults.0.t_s=120.0"])
    r = fly(sc, make_autopilot("smc"), config=FlightConfig(allocator="constrained"))
    told = [e for e in r.summary["events"] if e["text"].startswith("guidance reconfigured")]
    assert bool(told) == fault_mode
    td = r.summary["touchdown"]
    assert td is not None
    if fault_mode:
        assert touchdown_check(td)["all_pass"], td
        assert told[0]["t_s"] == pytest.approx(120.5, abs=0.5)  # at the guidance's next update
        assert td["keas_kt"] > 185.0
    else:
        assert td["keas_kt"] < 180.0
