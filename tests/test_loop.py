"""The flight loop: rates, ordering and the recorder, with a scripted autopilot."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from flightctl.loop import SURFACE_COLUMNS, STATE_COLUMNS, fly
from flightctl.results import RunResult
from flightctl.scenario import apply_overrides, load_scenario


@dataclass
class V:
    pitch_deg: float = 0.0
    roll_deg: float = 0.0
    yaw_deg: float = 0.0
    speedbrake_deg: float = 0.0


class Scripted:
    """Each call commands a distinct rudder angle and remembers when it was called."""

    name = "scripted"
    rate_hz = 60.0
    telemetry_names = ("calls",)

    def reset(self, state, cmd):
        self.v = V()
        self.calls = []

    def step(self, state, cmd, dt_s):
        self.calls.append((state.t_s, dt_s))
        self.v.yaw_deg = 0.01 * (len(self.calls) % 100)
        self.v.pitch_deg = -10.0 + 0.5 * state.q_rps * 57.3
        return self.v

    def telemetry(self, out):
        out[0] = len(self.calls)


@pytest.fixture(scope="module")
def run():
    sc = apply_overrides(load_scenario("nominal"), ["sim.t_max_s=3.0", "wind.turbulence=\"none\""])
    ap = Scripted()
    return fly(sc, ap), ap


def test_rates_and_ordering(run):
    result, ap = run
    t = result["t_s"]
    assert np.allclose(np.diff(t), 1 / 120)  # one row per physics step at 120 Hz
    call_t = np.array([c[0] for c in ap.calls])
    # reset-time call plus one call every 2 physics steps (60 Hz) with dt = 1/60
    assert np.allclose(np.diff(call_t[1:]), 1 / 60)
    assert all(c[1] == pytest.approx(1 / 60) for c in ap.calls)
    # the command computed at step k is the one written to JSBSim at step k (same row)
    calls = result["ctl_calls"]
    expected = 0.01 * (calls % 100)
    assert np.allclose(result["rudder_cmd_deg"], np.clip(expected, -30, 30))
    # and JSBSim's actuator responds in that same step: position moves toward it from row k+1
    k = int(np.argmax(np.diff(result["rudder_cmd_deg"]) != 0)) + 1
    assert result["rudder_pos_deg"][k + 1] != result["rudder_pos_deg"][k]
    assert result.summary["metadata"]["autopilot_rate_hz"] == 60.0


def test_recorder_columns_and_units(run, tmp_path):
    result, _ = run
    for name in ("t_s", "phase", "x_rwy_ft", "y_rwy_ft", "h_rwy_ft", "keas_kt", "mach", "qbar_psf", "alpha_deg",
                 "beta_deg", "phi_deg", "theta_deg", "psi_deg", "p_dps", "q_dps", "r_dps", "nz_g", "nz_cmd_g",
                 "phi_cmd_deg", "r_cmd_dps", "speedbrake_cmd_deg", "gear_pos_norm", "left_wing_flap_cmd_deg",
                 "left_wing_flap_pos_deg", "rudder_pos_deg", "ctl_calls"):
        assert name in result.columns, name
    # units: degrees per second from rad/s, feet from the runway frame
    from flightctl.guidance.profiles import NOMINAL_TAEM_INTERFACE as ti

    assert result["h_rwy_ft"][0] == pytest.approx(ti["h_rwy_ft"], abs=1.0)

    assert result["x_rwy_ft"][0] == pytest.approx(ti["x_rwy_ft"], abs=1.0)
    assert result["mach"][0] == pytest.approx(ti["mach"], abs=1e-6)
    q = np.gradient(result["theta_deg"], result["t_s"])
    wings_level = np.abs(result["phi_deg"]) < 1
    assert np.allclose(q[wings_level][5:-5], result["q_dps"][wings_level][5:-5], atol=0.3)
    # the run saves and loads back
    result.save(tmp_path / "run")
    back = RunResult.load(tmp_path / "run")
    assert set(back.columns) == set(result.columns)
    assert np.array_equal(back["alpha_deg"], result["alpha_deg"])
    assert back.summary["status"] == result.summary["status"] == "timeout"


def test_deterministic(run):
    sc = apply_overrides(load_scenario("nominal"), ["sim.t_max_s=3.0", "wind.turbulence=\"none\""])
    again = fly(sc, Scripted())
    assert np.array_equal(again["alpha_deg"], run[0]["alpha_deg"])
