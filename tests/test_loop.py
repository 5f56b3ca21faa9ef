"""The flight loop: rates, ordering and the recorder, with a scripted autopilot; the reduced-rate
state reads (full state at the autopilot, guidance and recording steps) against full-rate flights:
the same rows, the same touchdown at its physics step."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from flightctl.control.pid import PidAutopilot
from flightctl.control.smc_autopilot import SmcAutopilot
from flightctl.flight.loop import FlightConfig, fly
from flightctl.flight.parts.recorder import STATE_COLUMNS, SURFACE_COLUMNS
from flightctl.flight.results import RunResult
from flightctl.flight.scenario import apply_overrides, load_scenario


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


SHORT = ["sim.t_max_s=3.0", "wind.turbulence=\"none\""]


@pytest.fixture(scope="module")
def run():
    """Recorded at the default rate (one row per autopilot step)."""
    ap = Scripted()
    return fly(apply_overrides(load_scenario("nominal"), SHORT), ap), ap


@pytest.fixture(scope="module")
def run_full():
    """The same flight recorded at every physics step."""
    ap = Scripted()
    return fly(apply_overrides(load_scenario("nominal"), SHORT), ap, config=FlightConfig(record_every=1)), ap


def test_default_records_at_the_autopilot_rate(run, run_full):
    result, _ = run
    meta = result.summary["metadata"]
    assert meta["physics_rate_hz"] == 120.0 and meta["autopilot_rate_hz"] == 60.0
    assert meta["record_rate_hz"] == 60.0
    assert np.allclose(np.diff(result["t_s"]), 1 / 60)
    assert len(result) == 3 * 60 + 1  # t = 0, 1/60, ..., 3 s
    full, _ = run_full
    assert full.summary["metadata"]["record_rate_hz"] == 120.0
    assert np.allclose(np.diff(full["t_s"]), 1 / 120) and len(full) == 3 * 120 + 1


def test_fewer_rows_same_flight(run, run_full):
    """Every default row is the full-rate row of the same physics step, bit for bit, and the
    autopilot saw the same states at the same times (its inputs do not depend on the recorder)."""
    result, ap = run
    full, ap_full = run_full
    for name in result.columns:
        assert np.array_equal(result[name], full[name][::2], equal_nan=True), name
    assert ap.calls == ap_full.calls


def test_recording_interval_not_a_multiple_of_the_autopilot_step():
    """record_every = 3 with the autopilot every 2 steps: the state is read at both sets of
    steps, the rows are those of the full-rate flight at every third step."""
    sc = apply_overrides(load_scenario("nominal"), ["sim.t_max_s=1.0", "wind.turbulence=\"none\""])
    r3 = fly(sc, Scripted(), config=FlightConfig(record_every=3))
    r1 = fly(sc, Scripted(), config=FlightConfig(record_every=1))
    assert r3.summary["metadata"]["record_rate_hz"] == 40.0
    for name in r3.columns:
        assert np.array_equal(r3[name], r1[name][::3], equal_nan=True), name


@pytest.mark.parametrize("bad", [0, -2, 1.5, True])
def test_bad_record_interval_is_one_line_error(bad):
    sc = apply_overrides(load_scenario("nominal"), SHORT)
    with pytest.raises(ValueError, match="record_every"):
        fly(sc, Scripted(), config=FlightConfig(record_every=bad))


def _final_approach(x_ft: float):
    """A straight-in start on the 20 deg outer glideslope (aim point 6500 ft before the
    threshold), ahead of the HAC exit: guidance hands over to approach and landing at once."""
    h = math.tan(math.radians(20.0)) * (-6500.0 - x_ft)
    return apply_overrides(load_scenario("nominal"), [
        f"initial.x_rwy_ft={x_ft}", "initial.y_rwy_ft=0.0", f"initial.h_rwy_ft={h:.1f}", "initial.psi_rwy_deg=0.0",
        "initial.keas_kt=300.0", "initial.gamma_deg=-20.0", "sim.t_max_s=150.0", "sim.rollout_s=0.5",
        "wind.turbulence=\"none\""])


@pytest.fixture(scope="module")
def landing_between_rows():
    """(reference flown with record_every=1, default-rate flight) of the first final approach
    whose main-gear contact falls on a physics step that is neither an autopilot nor a
    recording step of the default rate (odd at 120 Hz / 60 Hz)."""
    for x in (-40000.0, -41000.0, -42000.0, -43000.0):
        ref = fly(_final_approach(x), SmcAutopilot(), config=FlightConfig(record_every=1))
        td = ref.summary["touchdown"]
        assert ref.status == "landed", ref.summary["reason"]
        if round(td["t_s"] * 120) % 2 == 1:
            return ref, fly(_final_approach(x), SmcAutopilot())
    pytest.fail("no start in the list touches down on an odd physics step")


def test_touchdown_between_two_recorded_rows_is_found_at_its_physics_step(landing_between_rows):
    ref, r = landing_between_rows
    td_ref, td = ref.summary["touchdown"], r.summary["touchdown"]
    k_td = round(td["t_s"] * 120)
    assert k_td % 2 == 1  # no row and no autopilot step at the contact step
    assert not np.any(np.isclose(r["t_s"], td["t_s"], rtol=0, atol=1e-9))
    assert td == td_ref  # time and every condition, exactly
    # the reference's first row with the main gear on the runway is the contact step: the gear
    # is down then and the CG at touchdown height (the monitor's conditions of that step)
    i = int(np.argmax(np.isclose(ref["t_s"], td_ref["t_s"], rtol=0, atol=1e-9)))
    assert ref["gear_pos_norm"][i] > 0.99 and ref["h_rwy_ft"][i] < 10.0
    assert td["sink_rate_fps"] == -ref["hdot_fps"][i] and td["x_rwy_ft"] == ref["x_rwy_ft"][i]
    ev = [e for e in r.events if e["kind"] == "touchdown"]
    ev_ref = [e for e in ref.events if e["kind"] == "touchdown"]
    assert ev == ev_ref and len(ev) == 1


def test_touchdown_and_end_identical_at_both_recording_rates(landing_between_rows):
    """Same autopilot inputs, so the same flight: identical touchdown, status, events, step count,
    and the default rows are every other full-rate row."""
    ref, r = landing_between_rows
    assert r.summary["touchdown"] == ref.summary["touchdown"]
    assert r.status == ref.status and r.events == ref.events
    assert r.summary["metadata"]["physics_steps"] == ref.summary["metadata"]["physics_steps"]
    for name in ("h_rwy_ft", "nz_g", "nz_cmd_g", "rudder_cmd_deg", "ctl_sigma_q"):
        assert np.array_equal(r[name], ref[name][::2]), name


def test_crash_with_the_gear_up_ends_at_the_same_step():
    """A scripted straight 20 deg glide into the runway that never asks for the gear (the real guidance
    lowers it below 300 ft in every phase): the crash is found at the same physics step at both rates."""
    from flightctl.guidance.scripted import ScriptedGuidance

    sc = _final_approach(-15000.0)

    def glide():
        return ScriptedGuidance(nz_base_g=math.cos(math.radians(20.0)), speedbrake_deg=20.0, gear_down=False)

    ref = fly(sc, PidAutopilot(), guidance=glide(), config=FlightConfig(record_every=1))
    r = fly(sc, PidAutopilot(), guidance=glide())
    assert ref.status == r.status == "crashed" and "gear not down" in r.summary["reason"]
    assert r.events == ref.events
    assert r.summary["metadata"]["physics_steps"] == ref.summary["metadata"]["physics_steps"]


def test_rates_and_ordering(run_full):
    result, ap = run_full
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


def test_cli_record_every(tmp_path, capsys):
    """``flightctl fly --record-every N``: rows every N physics steps (metadata says the rate);
    a bad N is one line on stderr and exit code 2."""
    from flightctl.cli import main
    from flightctl.flight.results import RunResult

    assert main(["fly", "nominal", "--controller", "pid", "--record-every", "0", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--record-every" in err
    out = tmp_path / "r4"
    main(["fly", "nominal", "--controller", "pid", "--record-every", "4", "--set", "sim.t_max_s=1.0", "--out", str(out)])
    r = RunResult.load(out)
    assert r.summary["metadata"]["record_rate_hz"] == 30.0
    assert len(r) == 31 and np.allclose(np.diff(r["t_s"]), 4 / 120)
