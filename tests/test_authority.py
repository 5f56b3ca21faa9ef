"""The roll authority a sideslip leaves (flightctl.analysis.authority), against NASA's DAVE-ML build-up
and the onboard effectiveness tables generated from it (tools/gen_effectiveness.py)."""

import numpy as np
import pytest

from flightctl.analysis.authority import SURFACE_INPUTS, demand_summary, roll_authority, sideslip_demand
from flightctl.control.effectiveness import EffectivenessModel

OUT_OF_GROUND_EFFECT_FT = 10000.0  # the tables' condition: gear up, H_rwy 10,000 ft


@pytest.mark.parametrize("mach,alpha,sb", [(0.3, 16.0, 15.0), (0.3, 12.0, 30.0), (0.6, 8.0, 0.0)])
def test_one_degree_of_aileron_is_the_tables_one_sided_roll_slope(dave_model, mach, alpha, sb):
    # the tables' virtual roll column is (Cl(+1 deg) - Cl(0)) and (Cl(0) - Cl(-1 deg)) through
    # NasaMixer at zero pitch, from the same model (stored to 8 significant digits)
    up, dn, _, _ = roll_authority(dave_model, mach, alpha, 500.0, OUT_OF_GROUND_EFFECT_FT, 0.0, 0.0, sb,
                                  aileron_deg=1.0)
    t_up, t_dn = EffectivenessModel().virtual_coeffs_sided(mach, alpha, sb)
    assert up == pytest.approx(t_up[0][0], rel=1e-6)
    assert -dn == pytest.approx(t_dn[0][0], rel=1e-6)


def test_closed_speedbrake_full_aileron_moves_one_flap_of_each_pair(dave_model):
    # speedbrake shut: the upper flaps sit on their 0-deg stop (range -60..0) and the lower on theirs
    # (0..60), so +30 deg of virtual aileron moves only the right upper flap (to -30) and the left
    # lower flap (to +30): the authority is NASA's increment of exactly that pair
    up, dn, cl0, base = roll_authority(dave_model, 0.3, 15.0, 380.0, 30.0, 1.0, 0.0, 0.0)
    ins = dict(base)
    ins["DBFUR"], ins["DBFLL"] = -30.0, 30.0
    assert [base[n] for n in SURFACE_INPUTS[2:6]] == [0.0, 0.0, 0.0, 0.0]
    assert up == pytest.approx(dave_model.evaluate(ins)["CR"] - cl0, rel=1e-12)
    assert up > 0.0 > dn  # + aileron rolls right (NASA's CR + right wing down)
    # with the speedbrake open all four flaps move, and the same command rolls harder
    up_open, _, _, _ = roll_authority(dave_model, 0.3, 15.0, 380.0, 30.0, 1.0, 0.0, 25.0)
    assert up_open > 1.3 * up


def _columns(beta, h=50.0, gear=1.0):
    n = len(beta)
    return {"h_rwy_ft": np.full(n, h), "gear_pos_norm": np.full(n, gear), "mach": np.full(n, 0.3),
            "alpha_deg": np.full(n, 15.0), "vtas_fps": np.full(n, 380.0), "v_pitch_deg": np.full(n, -5.0),
            "v_speedbrake_deg": np.full(n, 8.0), "beta_deg": np.asarray(beta, dtype=float)}


def test_sideslip_demand_is_linear_in_sideslip_and_zero_without_it(dave_model):
    # NASA's lateral build-up is linear in beta: the demand is |Cl_beta beta| / authority
    d = sideslip_demand(dave_model, _columns([0.0, 1.0, 2.0, -2.0]), every=1)
    assert d[0] == 0.0
    assert d[2] == pytest.approx(2.0 * d[1], rel=1e-9)
    assert d[3] == pytest.approx(d[2], rel=1e-9)
    # one degree of sideslip at the flare's alpha takes a third or more of the roll control
    assert 0.3 < d[1] < 0.5


def test_sideslip_demand_samples_only_the_band_with_the_gear_down(dave_model):
    assert len(sideslip_demand(dave_model, _columns([1.0] * 12), every=6)) == 2
    assert len(sideslip_demand(dave_model, _columns([1.0] * 3, h=150.0), every=1)) == 0
    assert len(sideslip_demand(dave_model, _columns([1.0] * 3, gear=0.5), every=1)) == 0
    with pytest.raises(ValueError, match="every"):
        sideslip_demand(dave_model, _columns([1.0]), every=0)


def test_demand_summary():
    s = demand_summary(np.array([0.1, 0.4, 0.6, 1.2]))
    assert s["n"] == 4 and s["median"] == pytest.approx(0.5)
    assert s["over_half"] == 0.5 and s["over_one"] == 0.25
    assert demand_summary(np.empty(0))["median"] is None
