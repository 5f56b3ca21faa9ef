"""The tuning protocol (flightctl.analysis.tuning, docs/tuning.md): the cost's touchdown-margin part in
closed form, the search on a tiny training set, refused configurations, the held-out split."""

import math
import subprocess
import sys
from pathlib import Path

import pytest

from flightctl.analysis import tuning as T
from flightctl.analysis.metrics import TOUCHDOWN_LIMITS

ROOT = Path(__file__).resolve().parent.parent
MID = {"x_rwy_ft": 2250.0, "y_rwy_ft": 0.0, "sink_rate_fps": 0.0, "keas_kt": 192.5, "phi_deg": 0.0, "beta_deg": 0.0}


def test_margin_cost_is_zero_in_the_middle_of_the_box():
    assert T.margin_cost(MID) == (0.0, True)


def test_margin_cost_closed_form_near_and_beyond_a_limit():
    # sink 4.9 ft/s against the one-sided 5 ft/s: margin (5 - 4.9) / 5 = 0.02, below M_WANT
    td = dict(MID, sink_rate_fps=4.9)
    cost, ok = T.margin_cost(td)
    assert ok and cost == pytest.approx(T.W_MARGIN * (T.M_WANT - 0.02) ** 2, rel=1e-12)
    # 210 KEAS in 170-215: margin min(40, 5) / 22.5; plus sink 6 (fails: margin -0.2, and W_FAIL)
    td = dict(MID, keas_kt=210.0, sink_rate_fps=6.0)
    cost, ok = T.margin_cost(td)
    want = T.W_MARGIN * (T.M_WANT - 5.0 / 22.5) ** 2 + T.W_MARGIN * (T.M_WANT + 0.2) ** 2 + T.W_FAIL
    assert not ok and cost == pytest.approx(want, rel=1e-12)
    # no touchdown value: the crash cost alone
    assert T.margin_cost(None) == (T.W_CRASH, False)
    assert {lim.key for lim in TOUCHDOWN_LIMITS} == set(MID)


def test_every_space_holds_its_defaults_inside_its_bounds():
    for name, space in T.SPACES.items():
        for p in space:
            assert p.lo < p.default < p.hi, (name, p)
            assert p.from_unit(p.to_unit(p.default)) == pytest.approx(p.default, rel=1e-12)
        T.make(name, {p.name: p.default for p in space})  # the defaults are a valid autopilot
    # the spaces start from the shipped autopilots, as the registry builds them (the defaults are read
    # from SmcConfig and the PID's TUNED_* factors); the PID's parameter names map onto its gain
    # factors and prefilter
    from flightctl.control import make_autopilot

    assert T.make("smc", {p.name: p.default for p in T.SPACES["smc"]}).cfg == make_autopilot("smc").cfg
    pid, shipped = T.make("pid", {p.name: p.default for p in T.SPACES["pid"]}), make_autopilot("pid")
    assert (pid.gain_scales, pid.low_speed_gain_scales, pid.nz_rate_gps) == (
        shipped.gain_scales, shipped.low_speed_gain_scales, shipped.nz_rate_gps)
    from flightctl.control.pid import TUNED_LOW_SPEED_GAIN_SCALES, PidAutopilot

    moved = T.make("pid", {"kn_low": 2.0, "kq_low": 0.7})
    want = PidAutopilot(low_speed_gain_scales=dict(TUNED_LOW_SPEED_GAIN_SCALES, kn=2.0, kq=0.7))
    assert moved.low_speed_gain_scales == want.low_speed_gain_scales != shipped.low_speed_gain_scales


def test_refused_configuration_costs_w_refused_without_flying():
    # K_L below K_phi violates the seed's condition (b): refused before any flight
    ev = T.evaluate("smc", {"k_p": 1.0, "k_phi": 2.0}, ["nominal"], [1], mapper=lambda f, jobs: pytest.fail("flew"))
    assert (ev.cost, ev.inside, ev.flights) == (T.W_REFUSED, 0, 0)


# a short training flight: the approach's last 1,500 ft on the outer glideslope (28 s of flight)
SHORT = ("initial.x_rwy_ft=-10621.0", "initial.h_rwy_ft=1500.0", "initial.keas_kt=300.0", "initial.gamma_deg=-20.0")


def test_tune_on_a_tiny_training_set():
    res = T.tune("pid", ["approach"], [11], evaluations=3, extra=SHORT)
    hist = res["history"]
    assert len(hist) == 3
    space = {p.name: p for p in T.SPACES["pid"]}
    assert hist[0].values == {n: p.default for n, p in space.items()}  # starts exactly from the defaults
    assert res["default"] is hist[0]
    assert res["best"].cost == min(e.cost for e in hist) <= hist[0].cost
    for e in hist:
        assert e.flights == 1 and math.isfinite(e.cost) and e.cost >= 0.0
        assert all(space[n].lo <= v <= space[n].hi for n, v in e.values.items())
    # the same evaluation again: the same cost (deterministic flights)
    again = T.evaluate("pid", hist[1].values, ["approach"], [11], extra=SHORT)
    assert again.cost == hist[1].cost


def test_tune_tool_refuses_overlapping_seeds():
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "tune.py"), "--controller", "smc", "--train-seeds", "1-5",
                        "--holdout-seeds", "5-9"], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "overlap" in r.stderr
