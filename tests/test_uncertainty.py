"""The aircraft definition's uncertainty properties (neutral by default) and the scenario's [vehicle]
and [aero] tables that set them.

References: the closed forms of the definition (aircraft/hl20/README.md): C = scale C_NASA + bias,
the pitching moment qbar S cbar Cm, a surface group's increments times its scale (NASA's DAVE-ML
build-up evaluated by flightctl.vehicle.daveml), the weight times the mass scale, the CG moved by the
shift, the principal inertias about the CG times the inertia scale."""

import pytest

from flightctl.flight.loop import fly
from flightctl.flight.scenario import ScenarioError, apply_overrides, load_scenario
from flightctl.control.pid import PidAutopilot
from flightctl.vehicle.sim import InitialCondition, Simulation
from test_aero_checkcases import DML_SURFACE, OUTPUTS, evaluate_in_jsbsim

NEUTRAL = ["vehicle.mass_scale=1.0", "vehicle.cg_x_shift_in=0.0", "vehicle.cg_z_shift_in=0.0",
           "vehicle.inertia_scale=1.0",
           *(f"aero.{c}_{k}={v}" for c in ("CL", "CD", "CY", "Cl", "Cm", "Cn") for k, v in (("scale", 1.0), ("bias", 0.0))),
           *(f"aero.{g}_effectiveness_scale=1.0" for g in ("wing_flaps", "body_flaps", "rudder"))]
STATE = {"ALP_UNLIM": 9.0, "BETA": 2.0, "XMACH": 0.7, "PB": 0.05, "QB": -0.02, "RB": 0.03, "VRW": 0.0,
         "H_rwy": 3000.0, "DWFL": 8.0, "DWFR": -5.0, "DBFUL": -20.0, "DBFUR": -35.0, "DBFLL": 25.0,
         "DBFLR": 10.0, "DRUD": -7.0, "DLG": 0.0}
MASS_KEYS = ("weight", "cg_x", "cg_y", "cg_z", "ixx", "iyy", "izz", "ixy", "ixz", "iyz")


@pytest.fixture(scope="module")
def sim():
    return Simulation()


def _short(*sets):
    return apply_overrides(load_scenario("nominal"), ["sim.t_max_s=3.0", *sets])


def test_neutral_values_fly_bit_identical_and_a_dispersion_does_not():
    plain = fly(_short(), PidAutopilot()).digest()
    assert fly(_short(*NEUTRAL), PidAutopilot()).digest() == plain
    assert fly(_short("aero.Cm_bias=0.002"), PidAutopilot()).digest() != plain


def test_the_scenario_tables_are_validated_with_their_ranges():
    sc = _short("vehicle.mass_scale=1.05", "aero.Cm_bias=-0.01", "aero.rudder_effectiveness_scale=0.5")
    assert (sc.vehicle.mass_scale, sc.aero.bias["Cm"], sc.aero.effectiveness_scale["rudder"]) == (1.05, -0.01, 0.5)
    assert sc.to_dict()["aero"]["Cm_bias"] == -0.01 and sc.to_dict()["vehicle"]["mass_scale"] == 1.05
    with pytest.raises(ScenarioError, match=r"vehicle.mass_scale = 3.0 is out of range \[0.5, 2.0\]"):
        _short("vehicle.mass_scale=3.0")
    with pytest.raises(ScenarioError, match=r"aero.CM_bias is not a known key"):
        _short("aero.CM_bias=0.01")


def test_a_cm_bias_moves_the_aerodynamic_pitching_moment_by_qbar_s_cbar_times_it(sim):
    evaluate_in_jsbsim(sim, STATE)
    m0, cm0 = sim.get("m_aero"), sim.get("Cm")
    for bias in (0.01, -0.037):
        sim.set("Cm_bias", bias)
        sim.run_ic()
        qsc = sim.get("qbar_area") * sim["metrics/cbarw-ft"]
        assert sim.get("Cm") - cm0 == pytest.approx(bias, rel=1e-9)
        assert sim.get("m_aero") - m0 == pytest.approx(qsc * bias, rel=1e-9)
    sim.set("Cm_bias", 0.0)
    sim.run_ic()
    assert sim.get("m_aero") == m0


def test_a_coefficient_scale_and_bias_compose_as_written(sim, dave_model):
    out, actual = evaluate_in_jsbsim(sim, STATE)
    ref = dave_model.evaluate(actual)
    sim.set_aero_uncertainty(scale={"CL": 1.1, "Cn": 0.8}, bias={"CL": 0.02, "Cn": -0.001})
    sim.run_ic()
    assert sim.get("CL") == pytest.approx(1.1 * ref["CL"] + 0.02, abs=1e-9)
    assert sim.get("Cn") == pytest.approx(0.8 * ref["CN"] - 0.001, abs=1e-9)
    assert sim.get("CD") == pytest.approx(ref["CD"], abs=1e-9)
    sim.set_aero_uncertainty(scale={"CL": 1.0, "Cn": 1.0}, bias={"CL": 0.0, "Cn": 0.0})


@pytest.mark.parametrize("group,suffixes", [("wing_flaps", ("WFL", "WFR")),
                                            ("body_flaps", ("BFUL", "BFUR", "BFLL", "BFLR")),
                                            ("rudder", ("RUD",))])
def test_a_group_effectiveness_scale_scales_its_surfaces_increments(sim, dave_model, group, suffixes):
    out, actual = evaluate_in_jsbsim(sim, STATE)
    ref = dave_model.evaluate(actual)
    k = 0.6
    sim.set_aero_uncertainty(effectiveness_scale={group: k})
    sim.run_ic()
    for dml, name in OUTPUTS.items():
        inc = sum(ref[_increment(dml, suf)] for suf in suffixes)
        assert sim.get(name) - out[dml] == pytest.approx((k - 1.0) * inc, abs=1e-9), (group, name)
    sim.set_aero_uncertainty(effectiveness_scale={group: 1.0})


def _increment(dml_output: str, suffix: str) -> str:
    """The DAVE-ML variable of one surface's increment to one coefficient (the rudder's lateral ones
    carry its sign: sCYRUD, sCRRUD, sCNRUD)."""
    signed = "s" if suffix == "RUD" and dml_output in ("CY", "CR", "CN") else ""
    return f"{signed}{dml_output}{suffix}"


def _mass(sim):
    sim.run_ic()
    return {k: sim.get(k) for k in MASS_KEYS}


def test_mass_scale_cg_shift_and_inertia_scale_against_their_closed_forms():
    sim = Simulation()
    sim.initialize(InitialCondition(x_rwy_ft=-50000.0, y_rwy_ft=0.0, h_rwy_ft=20000.0, psi_rwy_deg=0.0,
                                    gamma_deg=-10.0, keas_kt=250.0))
    base = _mass(sim)
    assert (base["weight"], base["ixx"], base["iyy"], base["izz"]) == (19100.0, 7512.0, 33594.0, 35644.0)
    for mass_scale, dx, dz, k in ((1.08, 0.0, 0.0, 1.0), (1.0, 6.0, -3.0, 1.0), (1.0, 0.0, 0.0, 0.85),
                                  (0.93, -4.5, 2.0, 1.2)):
        sim.set_mass_dispersion(mass_scale, dx, dz, k)
        m = _mass(sim)
        assert m["weight"] == pytest.approx(mass_scale * base["weight"], rel=1e-12)  # inertia/weight-lbs
        assert m["cg_x"] == pytest.approx(base["cg_x"] + dx, abs=1e-9)
        assert m["cg_z"] == pytest.approx(base["cg_z"] + dz, abs=1e-9)
        assert m["cg_y"] == pytest.approx(0.0, abs=1e-9)
        for a in ("ixx", "iyy", "izz"):
            assert m[a] == pytest.approx(k * base[a], rel=1e-9), (mass_scale, dx, dz, k, a)
        for a in ("ixy", "ixz", "iyz"):
            assert m[a] == pytest.approx(0.0, abs=1e-6)
    sim.set_mass_dispersion()
    assert _mass(sim) == base  # neutral restores the vehicle exactly


def test_a_heavier_vehicle_is_trimmed_at_more_lift():
    """The flight writes [vehicle] before its trim: the initial condition holds the dispersed weight."""
    from flightctl.flight.initial import apply_dispersions, initial_condition

    def trim_alpha(*sets):  # subsonic, where the trim reaches the 1-g lift (supersonic it is moment-bound)
        sim = Simulation()
        sc = _short("initial.keas_kt=300.0", "initial.h_rwy_ft=10000.0", "initial.gamma_deg=-18.0", *sets)
        apply_dispersions(sim, sc)
        return initial_condition(sim, sc).alpha_deg

    assert trim_alpha("vehicle.mass_scale=1.1") > trim_alpha() + 0.1


def test_surface_names_of_the_check_cases_cover_every_surface():
    from flightctl.vehicle.surfaces import GROUP_OF_SURFACE

    assert set(DML_SURFACE.values()) == set(GROUP_OF_SURFACE)
