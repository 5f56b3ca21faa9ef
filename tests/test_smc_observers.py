"""Sliding-mode disturbance observers against known disturbances (seed eqs. 8.17-8.31).

Test channel (closed form): x(t) = sin t - 0.5 cos 2t + 0.1 sin 5t, i.e.
x_dot = g(t) + d(t) with known rate g = cos t and unknown
d = sin 2t + 0.5 cos 5t, |d_dot| <= 2 + 2.5 = 4.5 = L, |d_ddot| <= 4 + 12.5.
The known rate is zero-order held over each step, as a controller would hold it.
"""

import math

import numpy as np
import pytest

from flightctl.control.smc.observers import RelaySMDO, SuperTwistingSMDO, super_twisting_gains

L_BOUND = 4.5  # sup |d_dot|
D_DDOT_MAX = 16.5  # sup |d_ddot|
G_DOT_MAX = 1.0  # sup |g_dot|


def d_true(t):
    return math.sin(2.0 * t) + 0.5 * math.cos(5.0 * t)


def x_true(t):
    return math.sin(t) - 0.5 * math.cos(2.0 * t) + 0.1 * math.sin(5.0 * t)


def run(obs, dt, t_end, d0=0.0):
    """Return lists (t, d_hat, s) at every sample after reset at t = 0."""
    obs.reset(x_true(0.0), d0)
    ts, dh, ss = [], [], []
    n = int(round(t_end / dt))
    for k in range(1, n + 1):
        t = k * dt
        ts.append(t)
        dh.append(obs.step(x_true(t), math.cos((k - 1) * dt), dt))
        ss.append(obs.s)
    return ts, dh, ss


def late_max(ts, vals, t0, fn=abs):
    return max(fn(v) for t, v in zip(ts, vals) if t >= t0)


def test_gains_follow_the_seed_formula():
    # text after eq. 8.31 and eq. 8.54: lambda0 = 1.5 sqrt(L), lambda1 = 1.1 L
    l0, l1 = super_twisting_gains(L_BOUND)
    assert l0 == pytest.approx(1.5 * math.sqrt(4.5))
    assert l1 == pytest.approx(4.95)
    obs = SuperTwistingSMDO(L_BOUND)
    assert (obs.lambda0, obs.lambda1) == (l0, l1)


@pytest.mark.parametrize("d0", [0.0, -3.0, 5.0])
def test_super_twisting_converges_in_finite_time_near_continuous(d0):
    # eqs. 8.19, 8.29, 8.30: s and s_dot -> 0 in finite time, omega = Delta_psi thereafter.
    # Explicit Euler at 800 Hz stands in for continuous time; the residuals are the
    # sampled super-twisting accuracy |s| <= mu0 L dt^2, |omega - d| <= mu1 L dt (Levant 2003, Thm 6).
    dt = 0.00125
    obs = SuperTwistingSMDO(L_BOUND, method="euler")
    ts, dh, ss = run(obs, dt, 3.0, d0)
    err = [h - d_true(t) for t, h in zip(ts, dh)]
    assert abs(err[0]) > 0.4  # a real initial estimation error (0.5 to 4.5)
    assert late_max(ts, ss, 2.0) <= 8.0 * L_BOUND * dt**2  # 5.6e-5; measured 3.3e-5
    assert late_max(ts, err, 2.0) <= 2.5 * L_BOUND * dt  # 0.014; measured 0.010


@pytest.mark.parametrize("d0", [0.0, -3.0, 5.0])
def test_implicit_super_twisting_at_50hz_reaches_discrete_sliding_mode(d0):
    # eqs. 8.29-8.30 discretized implicitly: after a finite time s_k == 0 exactly and
    # omega_k = mean of d over the last step (+ quadrature of g), so
    # |d_hat - d| <= (L/2 + max|g_dot|/2) dt (closed-form bound, docs/smc_library.md).
    dt = 0.02
    ts, dh, ss = run(SuperTwistingSMDO(L_BOUND), dt, 6.0, d0)
    err = [h - d_true(t) for t, h in zip(ts, dh)]
    assert late_max(ts, ss, 2.0) == 0.0
    assert late_max(ts, err, 2.0) <= 0.5 * (L_BOUND + G_DOT_MAX) * dt  # 0.055; measured 0.041


def test_implicit_super_twisting_is_exact_for_constant_disturbance():
    # Finite-time (not asymptotic) convergence, eq. 8.30: for d = const and a constant known
    # rate the implicit scheme reproduces d exactly after finitely many steps.
    obs = SuperTwistingSMDO(2.0)
    obs.reset(1.0, 0.0)
    dt, d, g = 0.02, 0.7, 0.3
    first_exact = None
    for k in range(1, 301):
        dh = obs.step(1.0 + (g + d) * k * dt, g, dt)
        if first_exact is None and abs(dh - d) < 1e-12:
            first_exact = k
        if first_exact is not None:
            assert abs(dh - d) < 1e-12 and obs.s == 0.0
    assert first_exact is not None and first_exact * dt < 2.0


def test_super_twisting_error_orders_versus_step():
    # Levant 2003 (sampled super-twisting): |s| = O(dt^2), |d_hat - d| = O(dt).
    steps = (0.005, 0.0025, 0.00125)
    s_max, e_max = [], []
    for dt in steps:
        ts, dh, ss = run(SuperTwistingSMDO(L_BOUND, method="euler"), dt, 4.0)
        s_max.append(late_max(ts, ss, 2.0))
        e_max.append(max(abs(h - d_true(t)) for t, h in zip(ts, dh) if t >= 2.0))
    for i in range(len(steps) - 1):
        assert 2.5 < s_max[i] / s_max[i + 1] < 6.5, s_max  # ~4 for order 2
        assert 1.4 < e_max[i] / e_max[i + 1] < 2.8, e_max  # ~2 for order 1
    # implicit scheme: error exactly first order
    e_imp = []
    for dt in (0.02, 0.01, 0.005):
        ts, dh, _ = run(SuperTwistingSMDO(L_BOUND), dt, 4.0)
        e_imp.append(max(abs(h - d_true(t)) for t, h in zip(ts, dh) if t >= 2.0))
    assert e_imp[0] / e_imp[1] == pytest.approx(2.0, rel=0.05)
    assert e_imp[1] / e_imp[2] == pytest.approx(2.0, rel=0.05)


def test_estimate_is_continuous_at_50hz_without_discretization_chattering():
    # Remark 8.4 / eq. 8.29: the super-twisting injection is continuous.  At 50 Hz the implicit
    # estimate moves by at most lambda1*dt per step (|Sgn| <= 1) and its second difference is
    # d_ddot*dt^2-small: it follows d, with no step-to-step zig-zag.  Explicit Euler at the same
    # rate zig-zags by ~lambda1*dt every step, the relay injection (8.23) by 2*rho.
    dt = 0.02
    lambda1 = 1.1 * L_BOUND
    ts, dh, _ = run(SuperTwistingSMDO(L_BOUND), dt, 6.0)
    inc = [(t, dh[i] - dh[i - 1]) for i, t in enumerate(ts) if i > 0]
    inc2 = [(ts[i], inc[i - 1][1] - inc[i - 2][1]) for i in range(2, len(inc) + 1)]
    assert max(abs(v) for t, v in inc if t >= 2.0) <= min(lambda1, 1.05 * L_BOUND) * dt
    assert max(abs(v) for t, v in inc2 if t >= 2.0) <= 1.2 * D_DDOT_MAX * dt**2  # 0.0079; measured 0.0065

    ts, dh_e, _ = run(SuperTwistingSMDO(L_BOUND, method="euler"), dt, 6.0)
    inc_e = [dh_e[i] - dh_e[i - 1] for i in range(1, len(dh_e))]
    zig = max(abs(inc_e[i] - inc_e[i - 1]) for i in range(1, len(inc_e)) if ts[i] >= 2.0)
    assert zig > 0.5 * lambda1 * dt  # the explicit scheme chatters at the step rate

    relay = RelaySMDO(2.0, 0.1)
    relay.reset(x_true(0.0))
    omegas = []
    for k in range(1, 301):
        relay.step(x_true(k * dt), math.cos((k - 1) * dt), dt)
        omegas.append(relay.omega)
    assert max(omegas[150:]) - min(omegas[150:]) == pytest.approx(4.0)  # raw relay: +-rho


def relay_run(tau, t_end=6.0, dt=0.001, substeps=10):
    # single-tone disturbance d = A sin(w t) with known rate cos t
    A, w = 1.0, 2.0
    obs = RelaySMDO(1.5, tau, substeps=substeps)  # rho = L + eps with L = sup|d| = 1 (8.23)
    xs = lambda t: math.sin(t) + A * (1.0 - math.cos(w * t)) / w  # noqa: E731
    obs.reset(xs(0.0))
    err = 0.0
    for k in range(1, int(round(t_end / dt)) + 1):
        t = k * dt
        dh = obs.step(xs(t), math.cos((k - 1) * dt), dt)
        if t >= t_end - 2.0 * math.pi / w:
            err = max(err, abs(dh - A * math.sin(w * t)))
    return err, A * w * tau / math.sqrt(1.0 + (w * tau) ** 2)


def test_relay_observer_error_shrinks_with_filter_time_constant():
    # eqs. 8.25-8.28: ||Delta_psi_est - Delta_psi|| = O(tau).  For a tone A sin(wt) the lag (8.25)
    # leaves the closed-form steady error A*w*tau/sqrt(1 + (w*tau)^2) <= tau*max|d_dot|.
    errs = []
    for tau in (0.2, 0.1, 0.05):
        err, closed = relay_run(tau)
        assert err == pytest.approx(closed, rel=0.1)
        assert err <= tau * 2.0 * 1.05
        errs.append(err)
    assert errs[0] > errs[1] > errs[2]
    assert errs[1] / errs[2] == pytest.approx(2.0, rel=0.15)  # first order in tau


def test_relay_filter_floor_from_step_size():
    # The O(tau) law needs tau >> step: with the relay switching every step the filtered
    # ripple is ~rho*h/tau.  At tau = 0.02 and h = 1 ms the ripple dominates; 10 sub-steps fix it.
    coarse, _ = relay_run(0.02, substeps=1)
    fine, closed = relay_run(0.02, substeps=10)
    assert fine < 0.6 * coarse
    assert fine == pytest.approx(closed, rel=0.35)


@pytest.mark.parametrize(
    "kwargs",
    [{"L": 0.0}, {"L": -1.0}, {"L": float("nan")}, {"L": 1.0, "method": "rk4"}, {"L": 1.0, "substeps": 0}],
)
def test_bad_super_twisting_parameters_raise(kwargs):
    with pytest.raises(ValueError):
        SuperTwistingSMDO(**kwargs)


def test_bad_relay_parameters_and_step_raise():
    with pytest.raises(ValueError, match="tau"):
        RelaySMDO(1.0, 0.0)
    with pytest.raises(ValueError, match="rho"):
        RelaySMDO(-1.0, 0.1)
    obs = SuperTwistingSMDO(1.0)
    obs.reset(0.0)
    with pytest.raises(ValueError, match="dt"):
        obs.step(0.0, 0.0, 0.0)


def test_step_implicit_is_step_once_its_checks_have_passed():
    # the hot path (flightctl.control.smc_autopilot._Channel) advances the observer with
    # step_implicit once takes_step_implicit says step would do exactly that: the same numbers
    a, b = SuperTwistingSMDO(3.0), SuperTwistingSMDO(3.0)
    assert not a.takes_step_implicit(1 / 60)  # not initialized
    a.reset(0.1, 0.2)
    b.reset(0.1, 0.2)
    assert not a.takes_step_implicit(1 / 60)  # sample time not checked yet
    a.step(0.1, 0.0, 1 / 60)
    b.step(0.1, 0.0, 1 / 60)
    assert a.takes_step_implicit(1 / 60) and not a.takes_step_implicit(1 / 120)
    rng = np.random.default_rng(3)
    for x, k in rng.normal(0.0, 0.05, size=(300, 2)):
        assert a.step(float(x), float(k), 1 / 60) == b.step_implicit(float(x), float(k), 1 / 60)
        assert (a.z, a.eta, a.s, a.omega, a.d_hat, a.x_prev) == (b.z, b.eta, b.s, b.omega, b.d_hat, b.x_prev)
    assert not SuperTwistingSMDO(3.0, substeps=2).takes_step_implicit(1 / 60)
