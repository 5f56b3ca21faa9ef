"""The seed chapter's satellite-formation case (secs. 8.4-8.5): Hill's equations (8.63), the force-free
ellipse (8.64-8.67), the SMDO of (8.70), the PWM thrusters (Fig. 8.12), the integral sliding variable
(8.68-8.69), and the ``flightctl formation`` command."""

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flightctl.cli import main
from flightctl.formation import (
    KM_PER_TAU2_IN_MPS2,
    MEAN_MOTION_RPS,
    REFERENCE,
    TAU_S,
    FormationConfig,
    HillPlant,
    PwmThrusters,
    natural_frequency_damping,
    simulate,
)
from flightctl.formation.control import TAU_SMDO
from flightctl.formation.hill import hill_rhs

TWO_PI = 2.0 * math.pi


def test_orbit_constants_are_the_seeds():
    """Sec. 8.5: a 100.7 min orbit, so tau = 1 is 961.6 s."""
    assert TAU_S == pytest.approx(961.6, abs=0.05)
    assert MEAN_MOTION_RPS * 100.7 * 60.0 == pytest.approx(TWO_PI)


def test_the_ellipse_solves_the_force_free_hill_equations():
    """(8.64)-(8.66) in (8.63) with u = d = 0: every coordinate is a sinusoid of tau, so its second
    derivative is minus itself; Hill's right-hand side must give exactly that."""
    for tau in np.linspace(0.0, 7.0, 15):
        s = REFERENCE.state(tau)
        acc = hill_rhs(s, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))[3:]
        assert acc == pytest.approx([-s[0], -s[1], -s[2]], abs=1e-15)


def test_force_free_motion_from_8_67_stays_on_the_closed_form_ellipse():
    """Started at (8.67), the follower flies the ellipse (8.64)-(8.66) for ten orbits: with the exact
    discrete step and with an independent adaptive integration of (8.63)."""
    plant = HillPlant(0.05, dist_amp_km=(0.0, 0.0, 0.0))
    state = list(REFERENCE.initial_state())
    worst = 0.0
    n = int(round(10 * TWO_PI / 0.05))
    for k in range(1, n + 1):
        state = plant.step(state, (k - 1) * 0.05, (0.0, 0.0, 0.0))
        worst = max(worst, max(abs(a - b) for a, b in zip(state, REFERENCE.state(k * 0.05))))
    assert worst < 1e-11  # km, over 10 orbits (0.5 km ellipse)
    sol = solve_ivp(lambda t, y: hill_rhs(y, (0, 0, 0), (0, 0, 0)), (0.0, 10 * TWO_PI), REFERENCE.initial_state(),
                    rtol=1e-12, atol=1e-14, dense_output=True)
    taus = np.linspace(0.0, 10 * TWO_PI, 200)
    ref = np.array([REFERENCE.state(t) for t in taus]).T
    assert np.max(np.abs(sol.sol(taus) - ref)) < 1e-9


def test_the_exact_step_matches_an_adaptive_integration_with_control_and_disturbance():
    plant = HillPlant(0.3, dist_amp_km=(0.5, 0.4, 0.3), dist_omega=0.6, dist_phase=0.2)
    x0, tau0, u = [0.1, -0.2, 0.3, 0.05, -0.02, 0.01], 1.7, (0.2, -0.1, 0.05)

    def rhs(t, y):
        return hill_rhs(y, u, plant.disturbance(t))

    ref = solve_ivp(rhs, (tau0, tau0 + 0.3), x0, rtol=1e-12, atol=1e-15).y[:, -1]
    assert plant.step(x0, tau0, u) == pytest.approx(ref, abs=1e-12)


def test_pwm_pulses_are_applied_exactly():
    """N centred pulses per step, against an adaptive integration that stops at every edge."""
    n, h = 10, 10 * 0.1 / TAU_S  # ten 10 Hz periods
    plant = HillPlant(h, dist_amp_km=(0.5, 0.5, 0.5), pulses_per_step=n)
    a, frac = (4.0, -4.0, 2.0), (0.3, 0.7, 1.0)
    T = h / n
    x = np.array([0.1, -0.2, 0.3, 0.05, -0.02, 0.01])
    tau0 = 3.0
    for j in range(n):
        c = tau0 + (j + 0.5) * T
        edges = sorted({tau0 + j * T, tau0 + (j + 1) * T, *(c - 0.5 * f * T for f in frac), *(c + 0.5 * f * T for f in frac)})
        for t0, t1 in zip(edges[:-1], edges[1:]):
            mid = 0.5 * (t0 + t1)
            u = [a[i] if abs(mid - c) < 0.5 * frac[i] * T else 0.0 for i in range(3)]
            x = solve_ivp(lambda t, y: hill_rhs(y, u, plant.disturbance(t)), (t0, t1), x, rtol=1e-13, atol=1e-16).y[:, -1]
    got = plant.step_pulses([0.1, -0.2, 0.3, 0.05, -0.02, 0.01], tau0, a, [f * T for f in frac])
    assert got == pytest.approx(x, abs=1e-13)


def test_the_pwm_average_over_a_period_equals_the_command_within_its_resolution():
    """Fig. 8.12: outside the dead band and below saturation, one period's mean thrust is the command
    to within half a quantum of thrust; below the dead band nothing fires; above a_max it stays on."""
    thr = PwmThrusters()
    a, res, db = thr.a_max_km_tau2, thr.resolution_km_tau2, thr.dead_band_km_tau2
    assert res == pytest.approx(0.5 * a * thr.quantum_s / thr.period_s)
    worst = 0.0
    for u in np.linspace(db, a, 2001):
        for sign in (1.0, -1.0):
            level, frac = thr.modulate(sign * u)
            assert frac * round(thr.period_s / thr.quantum_s) == pytest.approx(round(frac * thr.period_s / thr.quantum_s))
            worst = max(worst, abs(level * frac - sign * u))
    assert worst <= res * (1 + 1e-12)
    assert worst > 0.9 * res  # the bound is the resolution, not slack
    assert thr.modulate(0.99 * db) == (0.0, 0.0)
    assert thr.modulate(-3.0 * a) == (-a, 1.0)


def _steady(run, column):
    c = run.columns
    sel = c["tau"] >= run.config.transient_tau
    return c["tau"][sel], c[column][sel] / KM_PER_TAU2_IN_MPS2


def test_the_smdo_estimate_converges_to_the_sine_disturbance():
    """(8.70) in the loop: the super-twisting SMDO reconstructs the disturbance d = 0.5 sin(0.6 tau)
    (it estimates psi = -d plus the tracking-error terms); the relay SMDO's estimate is -d through its
    lag filter 0.05 v' = -v + 2 sign(s), (8.25)-(8.26): amplitude 1/sqrt(1 + (w tau_f)^2), delay
    atan(w tau_f), so it misses d by A w tau_f/sqrt(1 + (w tau_f)^2) = 0.015 km/tau^2."""
    A, w = 0.5, 0.6
    st = simulate(FormationConfig("super-twisting", days=0.3))
    tau, dhat = _steady(st, "d_hat_x_mps2")
    assert len(tau) > 100
    assert np.max(np.abs(dhat + A * np.sin(w * tau))) < 1e-3  # 0.2 % of the amplitude
    relay = simulate(FormationConfig("smdo", days=0.3))
    tau, dhat = _steady(relay, "d_hat_x_mps2")
    wt = w * TAU_SMDO
    lagged = -A / math.sqrt(1.0 + wt * wt) * np.sin(w * tau - math.atan(wt))
    lag_error = A * wt / math.sqrt(1.0 + wt * wt)
    assert np.max(np.abs(dhat + A * np.sin(w * tau))) == pytest.approx(lag_error, rel=0.25)
    assert np.max(np.abs(dhat - lagged)) < 0.3 * lag_error  # the rest: the tracking-error terms of psi


def test_the_integral_sliding_variable_gives_the_chapters_damping_and_natural_frequency():
    """(8.69): sigma = e' + 1.8 e + int e = 0 gives e'' + 1.8 e' + e = 0, natural frequency 1 rad/tau
    and damping 0.9. In the loop (no disturbance), once sigma has collapsed (K = 10), the error follows
    that closed form from its state at tau = 1."""
    assert natural_frequency_damping() == (1.0, pytest.approx(0.9))
    run = simulate(FormationConfig("super-twisting", days=0.25, dist_amp_km=0.0, step_s=1.0))
    c = run.columns
    zeta, wn = 0.9, 1.0
    wd = wn * math.sqrt(1.0 - zeta * zeta)
    for a in ("x", "y", "z"):
        tau, e = c["tau"], c[f"e_{a}_km"]
        i0 = int(np.searchsorted(tau, 1.0))
        t0 = tau[i0]
        e0 = e[i0]
        de0 = (e[i0 + 1] - e[i0 - 1]) / (tau[i0 + 1] - tau[i0 - 1])
        sel = (tau >= t0) & (tau <= 8.0)
        s = tau[sel] - t0
        closed = np.exp(-zeta * wn * s) * (e0 * np.cos(wd * s) + (de0 + zeta * wn * e0) / wd * np.sin(wd * s))
        scale = max(abs(e0), abs(de0))
        assert np.max(np.abs(e[sel] - closed)) < 0.01 * scale, a


def test_weekly_delta_v_is_the_cost_of_cancelling_the_disturbance():
    """In the steady state the thrusters cancel d = 0.5 sin(0.6 tau) km/tau^2: n * 0.5 * 2/pi km/s per
    unit tau, 208.2 m/s per axis per week (the seed's Table 8.2 prints 0.21 'm/s')."""
    per_week = MEAN_MOTION_RPS * 1000.0 * 0.5 * 2.0 / math.pi * 7 * 86400.0 / TAU_S
    assert per_week == pytest.approx(208.2, abs=0.1)
    half_period = math.pi / 0.6  # |d| repeats every half period of d
    for ctl, pwm in (("smdo", True), ("conventional", False)):
        run = simulate(FormationConfig(ctl, pwm, days=0.4))
        c = run.columns
        t0 = run.config.transient_tau
        t1 = t0 + half_period * math.floor((c["tau"][-1] - t0) / half_period)
        for a in ("x", "y", "z"):
            dv = np.interp([t0, t1], c["tau"], c[f"dv_{a}_mps"])
            assert (dv[1] - dv[0]) / ((t1 - t0) * TAU_S) * 7 * 86400.0 == pytest.approx(per_week, rel=0.01), (ctl, a)


def _read_rrd(path):
    from rerun.chunk import RrdReader

    data = {}
    for chunk in RrdReader(path).stream():
        rb = chunk.to_record_batch()
        d = data.setdefault(("static:" if chunk.is_static else "") + chunk.entity_path, {})
        for name in rb.schema.names:
            col = rb.column(name)
            if name in ("flight_time", "log_time"):
                col = col.cast("int64")
            d.setdefault(name, []).extend(col.to_pylist())
    return data


def test_cli_json_prints_exactly_the_summary_fields(tmp_path, capsys):
    out = tmp_path / "run"
    rrd = tmp_path / "run.rrd"
    assert main(["formation", "--pwm", "--days", "0.3", "--out", str(out), "--json", "--rerun-save", str(rrd)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert list(s) == ["controller", "pwm", "ss_error_km", "dv_week_mps", "duty_cycle"]
    assert s["controller"] == "smdo" and s["pwm"] is True
    assert set(s["ss_error_km"]) == {"x", "y", "z"} and all(0 < v < 2e-3 for v in s["ss_error_km"].values())
    assert s["dv_week_mps"] == pytest.approx(3 * 208.2, rel=0.05)
    assert 0.0 < s["duty_cycle"] < 0.2
    for name in ("timeseries.parquet", "pulses.parquet", "summary.json", "control.png", "pwm.png", "trajectory.png",
                 "errors.png"):
        assert (out / name).is_file(), name
    saved = json.loads((out / "summary.json").read_text())
    assert {k: saved[k] for k in s} == s
    # the Rerun recording (flightctl/viz/formation.py): follower at every recorded row, the
    # reference ellipse, and the pulses of the window (10 per board step, four points each)
    from flightctl.flight.results import RunResult

    cols = RunResult.load(out).columns
    data = _read_rrd(rrd)
    follower = np.array([p[0] for p in data["/formation/follower"]["Points3D:positions"]])
    np.testing.assert_allclose(follower, np.stack([cols["x_km"], cols["y_km"], cols["z_km"]], axis=1), rtol=1e-6, atol=1e-7)
    ellipse = np.array(data["static:/formation/reference"]["LineStrips3D:strips"][0][0])
    np.testing.assert_allclose(np.hypot(ellipse[:, 0], ellipse[:, 1] / 2.0), 0.5, rtol=1e-6)
    np.testing.assert_allclose(ellipse[:, 2], math.sqrt(3.0) * ellipse[:, 0], atol=1e-6)
    firings = data["/formation/ts/firings/x"]["Scalars:scalars"]
    assert len(firings) == 4 * 10 * 5 and {round(abs(v[0]), 9) for v in firings} == {0.0, 5.0}  # 5-s window, mm/s^2


@pytest.mark.parametrize("argv, key", [
    (["--days", "0.1"], "--days"),
    (["--days", "nan"], "--days"),
    (["--controller", "conventional", "--pwm"], "--pwm"),
    (["--pwm", "--step-s", "0.25"], "--step-s"),
    (["--step-s", "-1"], "--step-s"),
])
def test_cli_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, argv, key):
    out = tmp_path / "run"
    assert main(["formation", *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0], err
    assert not out.exists()
