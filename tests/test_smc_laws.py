"""SMC/SMDO laws on known plants (seed eqs. 8.5-8.8, 8.32-8.36).

Plants (integrated with RK4 sub-steps, control held between samples):
  first order   y'  = -y + b u + d(t),                     b = 2
  second order  y'' = -sin(y) - 0.5 y' + b u + d(t),        b = 1.5
with d(t) = 0.5 sin 2t + 0.3 cos 3t (|d| <= 0.8, |d'| <= 1.9, so L = 2 for the
super-twisting SMDO, and rho = 1 > sup|d| for the relay SMDO) and y_c = sin(t/2).
With e = y_c - y: psi_bar0 = y_c^(r) - f, Delta_psi_bar = -d, u = v / b (8.34, 8.36).
"""

import math

import pytest

from flightctl.control.smc.laws import AsymptoticSMC, FiniteTimeSMC, finite_time_exponents, hurwitz_gains, sliding_variable
from flightctl.control.smc.observers import RelaySMDO, SuperTwistingSMDO


def dist(t):
    return 0.5 * math.sin(2.0 * t) + 0.3 * math.cos(3.0 * t)


def yc(t, i=0):
    return (0.5**i) * (math.sin, math.cos, lambda x: -math.sin(x), lambda x: -math.cos(x))[i % 4](0.5 * t)


def sim_first_order(law, dt, t_end, y0=1.0, d=dist, exact_dpsi=False, nsub=10):
    b = 2.0
    y = y0
    out = []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        e = yc(t) - y
        kw = {"dpsi_est": -d(t)} if exact_dpsi else {}
        v = law.step((e,), yc(t, 1) + y, dt, **kw)
        out.append((t, e, law.sigma, law.dpsi_est))
        u = v / b
        h = dt / nsub
        for j in range(nsub):
            tt = t + j * h
            f = lambda tq, yq: -yq + b * u + d(tq)  # noqa: E731
            k1 = f(tt, y)
            k2 = f(tt + h / 2, y + h / 2 * k1)
            k3 = f(tt + h / 2, y + h / 2 * k2)
            k4 = f(tt + h, y + h * k3)
            y += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out


def sim_second_order(law, dt, t_end, y0=1.0, nsub=10):
    b = 1.5
    y, yd = y0, 0.0

    def acc(tq, a, ad, u):
        return -math.sin(a) - 0.5 * ad + b * u + dist(tq)

    out = []
    for k in range(int(round(t_end / dt))):
        t = k * dt
        e, ed = yc(t) - y, yc(t, 1) - yd
        v = law.step((e, ed), yc(t, 2) - (-math.sin(y) - 0.5 * yd), dt)
        out.append((t, e, ed, law.dpsi_est, law.sigma))
        u = v / b
        h = dt / nsub
        for j in range(nsub):
            tt = t + j * h
            a1, b1 = yd, acc(tt, y, yd, u)
            a2, b2 = yd + h / 2 * b1, acc(tt + h / 2, y + h / 2 * a1, yd + h / 2 * b1, u)
            a3, b3 = yd + h / 2 * b2, acc(tt + h / 2, y + h / 2 * a2, yd + h / 2 * b2, u)
            a4, b4 = yd + h * b3, acc(tt + h, y + h * a3, yd + h * b3, u)
            y += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            yd += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
    return out


def late(out, t0, col):
    return max(abs(row[col]) for row in out if row[0] >= t0)


# --- eq. 8.8 and helpers -----------------------------------------------------------------


def test_exponents_follow_recursion_8_8_and_closed_form():
    for r in range(1, 6):
        alpha = 0.7
        a = finite_time_exponents(r, alpha)
        assert a[-1] == alpha
        ext = a + (1.0,)  # alpha_{r+1} = 1
        for j in range(1, r):  # alpha_j = ext[j-1]; 8.8: alpha_{j} = alpha_{j+1} alpha_{j+2} / (2 alpha_{j+2} - alpha_{j+1})
            assert ext[j - 1] == pytest.approx(ext[j] * ext[j + 1] / (2.0 * ext[j + 1] - ext[j]))
        for j in range(1, r + 1):
            assert a[j - 1] == pytest.approx(alpha / (alpha + (r + 1 - j) * (1.0 - alpha)))
    # r = 2: Bhat & Bernstein's double integrator, alpha_1 = alpha / (2 - alpha)
    assert finite_time_exponents(2, 0.6) == pytest.approx((0.6 / 1.4, 0.6))
    with pytest.raises(ValueError, match="alpha"):
        finite_time_exponents(2, 1.0)


def test_hurwitz_gains_and_sliding_variable():
    # (lambda + 2)^3 = lambda^3 + 6 lambda^2 + 12 lambda + 8  ->  (k_1, k_2, k_3) = (8, 12, 6)
    assert hurwitz_gains(3, 2.0) == (8.0, 12.0, 6.0)
    # eq. 8.5 with r = 3: sigma = e'' + c_1 e' + c_0 e
    assert sliding_variable((1.0, 2.0, 3.0), (4.0, 5.0)) == pytest.approx(3.0 + 5.0 * 2.0 + 4.0 * 1.0)


@pytest.mark.parametrize(
    "make",
    [
        lambda: AsymptoticSMC(0.0),
        lambda: AsymptoticSMC(1.0, (-1.0,)),  # 8.6: lambda - 1 is not Hurwitz
        lambda: AsymptoticSMC(1.0, (0.1, 0.0)),  # lambda^2 + 0*lambda + 0.1: marginal
        lambda: FiniteTimeSMC((1.0, 0.0), 0.5),
        lambda: FiniteTimeSMC((1.0,), 1.5),
        lambda: FiniteTimeSMC((1.0, 1.0), 0.5, observer=object()),
    ],
)
def test_bad_parameters_raise(make):
    with pytest.raises(ValueError):
        make()


# --- asymptotic SMC/SMDO, 8.32-8.34 -------------------------------------------------------


def test_asymptotic_law_gives_sigma_dot_equals_minus_k_sigma():
    # eq. 8.33: with the disturbance compensated exactly, sigma(t) = sigma_0 exp(-K t)
    K, dt = 4.0, 0.001
    out = sim_first_order(AsymptoticSMC(K), dt, 1.5, y0=1.0, exact_dpsi=True)
    s0 = out[0][2]
    assert s0 == pytest.approx(-1.0)
    for t, _, sig, _ in out[::100]:
        assert sig == pytest.approx(s0 * math.exp(-K * t), abs=0.01)


@pytest.mark.parametrize("dt", [0.02, 0.01])
def test_asymptotic_smdo_first_order_plant(dt):
    # 8.32-8.34 with the super-twisting SMDO (8.29-8.30): sigma_dot = -K sigma + (Delta_psi - est),
    # so after the transient |e| <= sup|est error| / K (+ hold effects); without the SMDO |e| ~ sup|d|/K.
    K = 4.0
    with_obs = sim_first_order(AsymptoticSMC(K, observer=SuperTwistingSMDO(2.0)), dt, 10.0)
    est_err = max(abs(row[3] + dist(row[0])) for row in with_obs if row[0] >= 3.0)
    assert est_err <= 1.25 * 2.0 * dt  # observer: (L/2 + plant-rate quadrature) dt; measured 1.2 dt
    assert late(with_obs, 3.0, 1) <= 2.0 * est_err / K
    no_obs = sim_first_order(AsymptoticSMC(K), dt, 10.0)
    assert late(no_obs, 3.0, 1) > 0.1  # sup|d|/K-sized error, 0.17
    assert late(with_obs, 3.0, 1) < 0.06 * late(no_obs, 3.0, 1)


def test_asymptotic_smdo_with_relay_observer():
    # 8.23-8.27 inside 8.34: the O(tau) estimate (8.28) leaves |e| ~ tau*sup|d'| / K
    K, tau, dt = 4.0, 0.05, 0.01
    out = sim_first_order(AsymptoticSMC(K, observer=RelaySMDO(1.0, tau, substeps=20)), dt, 10.0)
    assert late(out, 3.0, 1) <= 1.9 * tau / K * 1.2  # measured 0.023 <= 0.029
    assert late(out, 3.0, 1) > 0.002  # clearly worse than the super-twisting SMDO (0.004 at 100 Hz)


def test_asymptotic_smdo_second_order_plant_at_50hz():
    # r = 2: sigma = e' + c_0 e (8.5), in the sliding mode e' = -c_0 e (8.6): e -> 0
    dt, K, c0 = 0.02, 5.0, 2.0
    out = sim_second_order(AsymptoticSMC(K, (c0,), observer=SuperTwistingSMDO(2.0)), dt, 12.0)
    ref = sim_second_order(AsymptoticSMC(K, (c0,)), dt, 12.0)
    assert late(out, 6.0, 4) < 0.01  # near the sliding surface sigma = 0 (measured 6.9e-3)
    assert late(out, 6.0, 1) < 0.005  # measured 0.0022
    assert late(out, 6.0, 2) < 0.01
    assert late(out, 6.0, 1) < 0.1 * late(ref, 6.0, 1)


def test_lumped_asymptotic_law_leaves_the_c_terms_to_the_observer():
    # c_terms_known=False: psi0 = psi_bar0 and v = psi_bar0 + est + K sigma (the form of 8.70); the
    # observer then estimates Delta_psi_bar + c_0 e', and the loop still closes (second-order plant)
    K, c0, e_derivs = 5.0, 2.0, (0.3, -0.4)
    law = AsymptoticSMC(K, (c0,), c_terms_known=False)
    assert law.step(e_derivs, 0.7, 0.01, dpsi_est=0.1) == pytest.approx(0.7 + 0.1 + K * (-0.4 + c0 * 0.3))
    assert law.psi0 == 0.7
    known = AsymptoticSMC(K, (c0,))
    assert known.step(e_derivs, 0.7, 0.01, dpsi_est=0.1) == pytest.approx(0.7 + c0 * -0.4 + 0.1 + K * (-0.4 + c0 * 0.3))
    out = sim_second_order(AsymptoticSMC(K, (c0,), observer=SuperTwistingSMDO(10.0), c_terms_known=False), 0.01, 12.0)
    assert late(out, 6.0, 1) < 0.005


# --- finite-time SMC/SMDO, 8.7-8.8, 8.35-8.36 ----------------------------------------------


def test_finite_time_law_first_order_closed_form():
    # r = 1, eq. 8.7: e' = -k |e|^alpha sign(e)  =>  |e|^(1-alpha) = |e0|^(1-alpha) - k (1-alpha) t,
    # reaching e = 0 at T = |e0|^(1-alpha) / (k (1-alpha)) = 1 s for e0 = 1, k = 2, alpha = 0.5.
    k, alpha, dt = 2.0, 0.5, 0.001
    out = sim_first_order(FiniteTimeSMC((k,), alpha), dt, 2.0, y0=-1.0, d=lambda t: 0.0, exact_dpsi=True)
    T = 1.0 / (k * (1.0 - alpha))
    for t, e, _, _ in out[::50]:
        closed = max(0.0, 1.0 - k * (1.0 - alpha) * t) ** (1.0 / (1.0 - alpha))
        assert e == pytest.approx(closed, abs=0.005)
    assert out[int(0.9 * T / dt)][1] > 0.005  # not there yet at 0.9 T ...
    assert late(out, 1.05 * T, 1) < 1e-5  # ... and at zero (to the sampling residual) by 1.05 T
    asym = sim_first_order(AsymptoticSMC(k), dt, 2.0, y0=-1.0, d=lambda t: 0.0, exact_dpsi=True)
    assert late(asym, 1.05 * T, 1) > 0.01  # an exponential law with the same gain is still at e^-2


def test_finite_time_smdo_first_order_plant_with_disturbance():
    # 8.35 with the super-twisting SMDO on e (8.20-8.22, 8.31); Remark 8.3
    dt = 0.02
    out = sim_first_order(FiniteTimeSMC((2.0,), 0.5, observer=SuperTwistingSMDO(2.0)), dt, 10.0)
    assert late(out, 3.0, 1) < 2e-3  # measured 6e-4
    no_obs = sim_first_order(FiniteTimeSMC((2.0,), 0.5), dt, 10.0)
    assert late(no_obs, 3.0, 1) > 10.0 * late(out, 3.0, 1)


@pytest.mark.parametrize("dt", [0.02, 0.01])
def test_finite_time_smdo_second_order_plant(dt):
    # r = 2: 8.7 with (k_1, k_2) from (lambda + 2)^2 and alpha = 0.6 (8.8: alpha_1 = 0.6/1.4);
    # e and e' settle to sampling-level residuals in finite time despite the disturbance.
    law = FiniteTimeSMC(hurwitz_gains(2, 2.0), 0.6, observer=SuperTwistingSMDO(2.0))
    out = sim_second_order(law, dt, 10.0)
    settle = max(row[0] for row in out if abs(row[1]) >= 0.01)
    assert settle < 2.5  # measured 1.84 s from e0 = -1
    assert late(out, 6.0, 1) < 1e-4  # measured 1.4e-5 at 50 Hz
    assert late(out, 6.0, 2) < 3e-3
    asym = sim_second_order(AsymptoticSMC(5.0, (2.0,), observer=SuperTwistingSMDO(2.0)), dt, 10.0)
    assert late(out, 6.0, 1) < 0.1 * late(asym, 6.0, 1)


def test_reset_reinitialises_observer_and_state():
    law = AsymptoticSMC(3.0, observer=SuperTwistingSMDO(1.0))
    first = [law.step((0.5,), 0.1, 0.02) for _ in range(5)]
    law.reset()
    assert law.k == 0 and law.v == 0.0
    again = [law.step((0.5,), 0.1, 0.02) for _ in range(5)]
    assert again == first
    with pytest.raises(ValueError, match="dpsi_est"):
        law.step((0.5,), 0.1, 0.02, dpsi_est=0.0)
