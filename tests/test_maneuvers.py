"""Handling maneuvers with identical commands (flightctl.analysis.maneuvers, `flightctl maneuvers`):
the step metrics against closed forms, the same command history for both autopilots, and the
SMC/SMDO's handling targets of the landing-robustness work (90 % of an Nz step within 1.0 s,
overshoot <= 15 %, bank-step rise <= 2 s, no limit cycle: surface rate RMS after settling in calm
air <= 2 deg/s)."""

import json
import math

import numpy as np
import pytest

from flightctl.analysis import maneuvers as M

FAST = [c for c in M.CONDITIONS if c.name in ("M0.9/30kft", "300KEAS/10kft", "250KEAS/5kft")]
MAN = {m.name: m for m in M.MANEUVERS}


def test_step_metrics_of_a_first_order_response():
    """y = A (1 - exp(-t/tau)): rise 10-90 % = tau ln 9, 2 % settling = tau ln 50, no overshoot,
    steady error A exp(-T/tau) (averaged over the last 2 s)."""
    tau, amp, t_step, end = 0.5, 0.3, 1.0, 7.0
    t = np.arange(0.0, end + 1e-9, 1.0 / 600.0)
    y = np.where(t < t_step, 0.0, amp * (1.0 - np.exp(-(t - t_step) / tau)))
    c = np.where(t < t_step, 0.0, amp)
    m = M.step_metrics(t, y, c, t_step, end)
    assert m["rise_s"] == pytest.approx(tau * math.log(9.0), abs=2e-3)
    assert m["settling_s"] == pytest.approx(tau * math.log(50.0), abs=2e-3)
    assert m["overshoot_pct"] == 0.0
    tail = (t >= end - 2.0)
    assert m["steady_error"] == pytest.approx(float(np.mean(amp * np.exp(-(t[tail] - t_step) / tau))), rel=1e-6)


def _t90(result) -> float:
    t, y, c = np.asarray(result["t_s"]), np.asarray(result["nz_g"]), np.asarray(result["nz_cmd_g"])
    pre, win = (t >= M.SETTLE_S - M.PRE_S) & (t < M.SETTLE_S), t >= M.SETTLE_S
    y0 = y[pre].mean()
    frac = (y[win] - y0) / (c[win][-1] - y0)
    return float(t[win][np.flatnonzero(frac >= 0.9)[0]] - M.SETTLE_S)


@pytest.mark.parametrize("cond", FAST, ids=lambda c: c.name)
@pytest.mark.parametrize("name", ["nz_step_up", "nz_step_down"])
def test_smc_nz_step_targets(cond, name):
    r = M.fly_maneuver("smc", cond, MAN[name], "calm")
    rec = M.maneuver_record("smc", cond, MAN[name], "calm", r)
    assert _t90(r) <= 1.0
    assert rec["overshoot_pct"] <= 15.0
    assert rec["settled_surface_rate_rms_dps"] <= 2.0


@pytest.mark.parametrize("cond", M.CONDITIONS, ids=lambda c: c.name)
def test_smc_bank_step_targets(cond):
    r = M.fly_maneuver("smc", cond, MAN["bank_step"], "calm")
    rec = M.maneuver_record("smc", cond, MAN["bank_step"], "calm", r)
    assert rec["rise_s"] <= 2.0
    assert rec["overshoot_pct"] <= 15.0
    assert rec["settled_surface_rate_rms_dps"] <= 2.0


def test_both_autopilots_fly_the_same_commands():
    """The point of the maneuvers: the commands are a script of time alone, so the two autopilots'
    command columns are identical sample for sample (and their responses differ)."""
    cond, man = M.CONDITIONS[1], MAN["bank_reversal"]
    gam = M.trimmed_gamma_deg(cond)
    a, b = (M.fly_maneuver(c, cond, man, "light", gamma_deg=gam) for c in ("smc", "pid"))
    for col in ("nz_cmd_g", "phi_cmd_deg", "r_cmd_dps", "speedbrake_cmd_deg", "gear_cmd_norm"):
        assert np.array_equal(a[col], b[col]), col
    assert not np.array_equal(a["phi_deg"], b["phi_deg"])


def test_maneuvers_command_json_fields(capsys):
    from flightctl.cli import main

    assert main(["maneuvers", "--controllers", "pid", "--conditions", "300KEAS/10kft", "--maneuvers", "bank_step",
                 "--turbulence", "calm", "--json"]) == 0
    recs = json.loads(capsys.readouterr().out)
    assert len(recs) == 1
    assert {"controller", "condition", "maneuver", "turbulence", "rise_s", "overshoot_pct", "settling_s",
            "steady_error", "surface_rate_rms_dps"} <= set(recs[0])
    assert recs[0]["maneuver"] == "bank_step" and recs[0]["turbulence"] == "calm"
    assert main(["maneuvers", "--maneuvers", "loop"]) == 2
