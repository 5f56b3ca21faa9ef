"""NASA's HL-20 aerodynamic model inside JSBSim, verified against NASA's own data.

References: NASA TM-107580 (Jackson, Cruz, Ragsdale 1992) as encoded in
HL20_aero.dml ("Mod L", 2011-03-07) with its 25 static check cases.

How a check case is evaluated through JSBSim: its alpha, beta, Mach, body rates,
height above the runway, surfaces and gear are set as JSBSim initial conditions
and commands, ``run_ic()`` is called (actuators start settled) and
``aero/hl20/*`` is read. NASA's cases give Mach with a true airspeed that no real
atmosphere matches (Mach 0.8 at 300 ft/s); JSBSim derives the true airspeed from
Mach and its standard atmosphere. True airspeed enters the build-up only through
the rate-damping terms (p b/2V, q c/2V, r b/2V), so:
  * cases with zero body rates are compared with NASA's expected outputs directly;
  * every case is also compared with the reference build-up (flightctl.vehicle.daveml)
    evaluated at JSBSim's actual state, true airspeed included.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flightctl.vehicle.sim import SURFACES, InitialCondition, Simulation

TOL = 1e-5  # NASA's expected outputs (the check cases' own tolerance is 1e-6 to 5e-6)
TOL_INTERP = 1e-9  # the same build-up evaluated by the interpreter: only round-off differs
DML_SURFACE = {
    "DWFL": "left_wing_flap",
    "DWFR": "right_wing_flap",
    "DBFUL": "left_upper_body_flap",
    "DBFUR": "right_upper_body_flap",
    "DBFLL": "left_lower_body_flap",
    "DBFLR": "right_lower_body_flap",
    "DRUD": "rudder",
}
OUTPUTS = {"CL": "CL", "CD": "CD", "CY": "CY", "CR": "Cl", "CM": "Cm", "CN": "Cn"}


def evaluate_in_jsbsim(sim: Simulation, inputs: dict[str, float]) -> tuple[dict, dict]:
    """Set a DAVE-ML input vector as JSBSim's state, run_ic, return (outputs, actual inputs)."""
    mach = inputs["XMACH"]
    ic = InitialCondition(
        x_rwy_ft=-10000.0,
        y_rwy_ft=0.0,
        h_rwy_ft=inputs["H_rwy"],
        psi_rwy_deg=0.0,
        gamma_deg=0.0,
        mach=mach if mach >= 0.05 else None,
        keas_kt=None if mach >= 0.05 else 20.0,
        alpha_deg=inputs["ALP_UNLIM"],
        beta_deg=inputs["BETA"],
        p_rps=inputs["PB"],
        q_rps=inputs["QB"],
        r_rps=inputs["RB"],
        surfaces_deg={DML_SURFACE[k]: inputs[k] for k in DML_SURFACE},
    )
    sim.initialize(ic)
    # Gear extension is continuous in NASA's model (0-90 deg); set the command directly.
    sim.set("gear_cmd", inputs["DLG"] / 90.0)
    sim.run_ic()
    actual = {
        "ALP_UNLIM": sim["aero/alpha-deg"],
        "BETA": sim["aero/beta-deg"],
        "XMACH": sim["velocities/mach"],
        "PB": sim["velocities/p-aero-rad_sec"],
        "QB": sim["velocities/q-aero-rad_sec"],
        "RB": sim["velocities/r-aero-rad_sec"],
        "VRW": sim["velocities/vt-fps"],
        "H_rwy": sim["position/h-agl-ft"],
        "DLG": sim["gear/gear-pos-norm"] * 90.0,
    }
    pos = sim.surface_positions()
    for k, name in DML_SURFACE.items():
        actual[k] = pos[SURFACES.index(name)]
    out = {k: sim.get(v) for k, v in OUTPUTS.items()}
    return out, actual


@pytest.fixture(scope="module")
def sim():
    return Simulation()


def test_all_25_nasa_check_cases(sim, dave_model):
    assert len(dave_model.check_cases) == 25
    rows = []
    for case in dave_model.check_cases:
        out, actual = evaluate_in_jsbsim(sim, case.inputs)
        # The state JSBSim holds is the case's state (apart from true airspeed).
        for k in ("ALP_UNLIM", "BETA", "PB", "QB", "RB", "DLG", *DML_SURFACE):
            assert actual[k] == pytest.approx(case.inputs[k], abs=1e-9), (case.name, k)
        if case.inputs["XMACH"] >= 0.05:
            assert actual["XMACH"] == pytest.approx(case.inputs["XMACH"], abs=1e-9), case.name
        # JSBSim measures h-agl along its own local vertical: within 0.1 ft of the geodetic height set.
        assert actual["H_rwy"] == pytest.approx(case.inputs["H_rwy"], abs=0.2), case.name
        ref = dave_model.evaluate(actual)
        for k in OUTPUTS:
            assert abs(out[k] - ref[k]) < TOL_INTERP, (case.name, k, out[k], ref[k])
        rates_zero = case.inputs["PB"] == case.inputs["QB"] == case.inputs["RB"] == 0.0
        if rates_zero:
            for k in OUTPUTS:
                expected, tol = case.outputs[k]
                assert abs(out[k] - expected) < max(TOL, tol), (case.name, k, out[k], expected)
        rows.append((case.name, rates_zero))
    # 22 of NASA's 25 cases have zero rates and are compared with NASA's numbers directly.
    assert sum(1 for _, direct in rows if direct) == 22


def test_rate_cases_match_nasa_at_nasa_airspeed(dave_model):
    """The three rate cases: the reference build-up at NASA's own (inconsistent) airspeed
    reproduces NASA's numbers, so the JSBSim comparison above at JSBSim's airspeed is the
    same build-up, not a different model."""
    for case in dave_model.check_cases:
        if case.inputs["PB"] or case.inputs["QB"] or case.inputs["RB"]:
            ref = dave_model.evaluate(case.inputs)
            for k in OUTPUTS:
                expected, _ = case.outputs[k]
                assert abs(ref[k] - expected) < TOL, (case.name, k)


def test_random_states_across_the_envelope(sim, dave_model):
    """300 random states (alpha, beta, Mach, rates, every surface, gear, height): JSBSim's
    build-up equals an independent evaluation of NASA's file at JSBSim's state to 1e-9 (the
    generated functions are NASA's algebra with its tables inlined; only round-off differs)."""
    rng = np.random.default_rng(20261213)
    worst = 0.0
    for _ in range(300):
        inputs = {
            "ALP_UNLIM": rng.uniform(-6.0, 34.0),  # beyond both ends of the alpha limiter
            "BETA": rng.uniform(-8.0, 8.0),
            "XMACH": rng.uniform(0.15, 4.3),  # below 0.3 and above 4.0: clamped
            "PB": rng.uniform(-1.0, 1.0),
            "QB": rng.uniform(-0.5, 0.5),
            "RB": rng.uniform(-0.5, 0.5),
            "VRW": 0.0,
            "H_rwy": float(rng.choice([rng.uniform(2.0, 40.0), rng.uniform(40.0, 60000.0)])),
            "DWFL": rng.uniform(-30, 30),
            "DWFR": rng.uniform(-30, 30),
            "DBFUL": rng.uniform(-60, 0),
            "DBFUR": rng.uniform(-60, 0),
            "DBFLL": rng.uniform(0, 60),
            "DBFLR": rng.uniform(0, 60),
            "DRUD": rng.uniform(-30, 30),
            "DLG": float(rng.choice([0.0, 90.0, rng.uniform(0, 90)])),
        }
        out, actual = evaluate_in_jsbsim(sim, inputs)
        ref = dave_model.evaluate(actual)
        for k in OUTPUTS:
            err = abs(out[k] - ref[k])
            worst = max(worst, err)
            assert err < TOL_INTERP, (inputs, k, out[k], ref[k])
    assert math.isfinite(worst)


def test_alpha_imposed_replaces_flow_angle(sim, dave_model):
    """aero/alpha-imposed-*: while active the build-up sees the imposed angle (the seed's
    severe head-wind gust: 25 deg imposed)."""
    inputs = {k: 0.0 for k in dave_model.inputs}
    inputs.update(ALP_UNLIM=8.0, XMACH=0.6, H_rwy=5000.0, VRW=1.0)
    out_free, actual = evaluate_in_jsbsim(sim, inputs)
    sim.set("alpha_imposed", 25.0)
    sim.set("alpha_imposed_active", 1.0)
    sim.run_ic()
    imposed = {k: sim.get(v) for k, v in OUTPUTS.items()}
    ref = dave_model.evaluate({**actual, "ALP_UNLIM": 25.0})
    for k in OUTPUTS:
        assert abs(imposed[k] - ref[k]) < TOL_INTERP
    assert imposed["CL"] > out_free["CL"] + 0.3
    sim.set("alpha_imposed_active", 0.0)
    sim.run_ic()
    assert sim.get("CL") == pytest.approx(out_free["CL"], abs=1e-12)
