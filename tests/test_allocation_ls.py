"""Constrained allocator (bounded least squares, flightctl.allocation_ls).

References: NasaMixer (TM-107580 mixer) and its moments through the same onboard surface
derivatives (linear model M = Bs (x - x0)); NASA's position limits (reference README) and the
30 deg/s rate limit (seed Remark 8.5 for elevons/rudders); least-squares optimality (no feasible
point has a lower objective; KKT sign conditions on the bounds).
"""

import math
import random

import numpy as np
import pytest

from flightctl.allocation import LIMITS_DEG, SURFACE_ORDER, AllocationResult, NasaMixer
from flightctl.allocation_ls import W_M, W_REG, W_SB, ConstrainedAllocator
from flightctl.effectiveness import EffectivenessModel


@pytest.fixture(scope="module")
def em():
    return EffectivenessModel()


def _linear_moments(em, cond, sb, cmds):
    bs = np.array(em.surface_coeffs(cond[0], cond[1], sb))
    return bs @ (np.array(cmds) - np.array(em.base_deflection_deg(sb)))


def _objective(em, cond, sb, demand, x):
    """The allocator's documented objective, written out independently."""
    bs = np.array(em.surface_coeffs(cond[0], cond[1], sb))
    x0 = np.array(em.base_deflection_deg(sb))
    t = np.array([em.s_ft2 * em.b_ft / em.ixx, em.s_ft2 * em.cbar_ft / em.iyy, em.s_ft2 * em.b_ft / em.izz])
    t = t / np.max(np.linalg.norm(bs * t[:, None], axis=1))
    u = np.asarray(x) - x0
    m = W_M * t * (bs @ u - demand)
    s = W_SB * (0.5 * (x[4] + x[5]) - x0[4])
    return float(m @ m + s * s + W_REG ** 2 * u @ u)


def test_interface_matches_nasa_mixer(em):
    ca = ConstrainedAllocator(em)
    assert ca.name == "constrained"
    with pytest.raises(ValueError, match="set_condition"):
        ca.allocate(0.0, 0.0, 0.0, 0.0)
    ca.set_condition(0.6, 6.0, 245.0)
    r = ca.allocate(1.0, 0.0, 0.0, 10.0)
    assert isinstance(r, AllocationResult) and len(r.commands_deg) == len(r.saturated) == len(SURFACE_ORDER)
    with pytest.raises(ValueError, match="qbar_psf"):
        ca.set_condition(0.6, 6.0, 0.0)
    with pytest.raises(ValueError, match="dt_s"):
        ca.set_dt(-0.02)


@pytest.mark.parametrize("cond", [(0.6, 6.0, 245.0), (0.95, 11.0, 400.0), (0.45, 9.0, 170.0), (2.2, 12.0, 420.0)])
@pytest.mark.parametrize("sb", [30.0, 37.0])
def test_unconstrained_reproduces_nasa_mixer_moments(em, cond, sb):
    """Where NasaMixer does not clamp (speedbrake 30-45 deg, small commands), its moments through
    the onboard derivatives equal the virtual demand, and the allocator reproduces them."""
    ca = ConstrainedAllocator(em)
    ca.set_condition(*cond)
    for pitch, roll, yaw in ((2.0, 1.0, 0.5), (-3.0, -2.0, 1.5), (0.0, 4.0, -3.0), (8.0, 0.0, 0.0)):
        mixer = NasaMixer().allocate(pitch, roll, yaw, sb)
        assert not mixer.any_saturated
        m_mix = _linear_moments(em, cond, sb, mixer.commands_deg)
        r = ca.allocate(pitch, roll, yaw, sb)
        assert not r.any_saturated
        m_ca = _linear_moments(em, cond, sb, r.commands_deg)
        assert np.max(np.abs(m_ca - m_mix)) < 1e-6
        assert np.max(np.abs(np.array(ca.residual_coeffs))) < 1e-9
        # Secondary objective met when unconstrained, up to the tertiary term's pull of order
        # (W_REG/W_SB)^2 times the deflections: lower flaps' mean at the speedbrake.
        u_max = max(abs(c - c0) for c, c0 in zip(r.commands_deg, em.base_deflection_deg(sb)))
        tol = 10.0 * (W_REG / W_SB) ** 2 * max(u_max, 1.0)
        assert 0.5 * (r.commands_deg[4] + r.commands_deg[5]) == pytest.approx(sb, abs=tol)


def test_demand_uses_nasa_mixer_effectiveness_at_speedbrake_zero(em):
    """At SB 0 the mixer's differential flaps clamp; the demand is still the virtual B (central
    difference through the mixer) times the command, and the allocator meets it."""
    cond = (0.6, 6.0, 245.0)
    ca = ConstrainedAllocator(em)
    ca.set_condition(*cond)
    r = ca.allocate(-2.0, 3.0, 1.0, 0.0)
    bv = np.array(em.virtual_coeffs(0.6, 6.0, 0.0))
    demand = bv @ np.array([3.0, -2.0, 1.0])
    assert np.array(ca.demand_coeffs) == pytest.approx(demand, rel=1e-12)
    assert _linear_moments(em, cond, 0.0, r.commands_deg) == pytest.approx(demand, abs=1e-9)
    for c, (lo, hi) in zip(r.commands_deg, LIMITS_DEG):
        assert lo <= c <= hi


def test_position_and_rate_limits_respected(em):
    ca = ConstrainedAllocator(em)
    ca.set_condition(0.8, 8.0, 300.0)
    dt = 0.02
    ca.set_dt(dt)
    ca.reset(NasaMixer().allocate(0.0, 0.0, 0.0, 20.0).commands_deg)
    rng = random.Random(7)
    prev = list(ca.result.commands_deg)
    any_rate_sat = False
    for _ in range(200):
        cmd = (rng.uniform(-40, 40), rng.uniform(-40, 40), rng.uniform(-40, 40), rng.uniform(0, 60))
        r = ca.allocate(*cmd)
        for i, (c, (lo, hi)) in enumerate(zip(r.commands_deg, LIMITS_DEG)):
            assert lo - 1e-12 <= c <= hi + 1e-12, (SURFACE_ORDER[i], c)
            assert abs(c - prev[i]) <= 30.0 * dt + 1e-9, (SURFACE_ORDER[i], c, prev[i])
            if abs(abs(c - prev[i]) - 30.0 * dt) < 1e-9 and r.saturated[i]:
                any_rate_sat = True
        prev = list(r.commands_deg)
    assert any_rate_sat  # the random steps are far beyond 0.6 deg per call: rate limits must bind


def test_rate_limited_step_reports_saturation_and_residual(em):
    ca = ConstrainedAllocator(em)
    ca.set_condition(0.6, 6.0, 245.0)
    ca.set_dt(0.02)
    ca.reset(list(em.base_deflection_deg(30.0)))
    r = ca.allocate(10.0, 0.0, 0.0, 30.0)  # 10 deg of elevator demand in one 0.6 deg step
    assert r.any_saturated
    assert abs(ca.residual_coeffs[1]) > 0.0
    # Without the rate limit (set_dt(None)) the same demand is met exactly.
    ca.set_dt(None)
    ca.reset(list(em.base_deflection_deg(30.0)))
    ca.allocate(10.0, 0.0, 0.0, 30.0)
    assert max(abs(x) for x in ca.residual_coeffs) < 1e-9


# Demands beyond the seven surfaces' authority (found by scanning full virtual commands): the
# residual is 83 %, 62 % and 18 % of the demand.
INFEASIBLE = [((2.5, 20.0, 200.0), (30.0, 30.0, -30.0, 60.0)), ((3.5, 10.0, 200.0), (30.0, 30.0, 30.0, 60.0)),
              ((2.5, 20.0, 200.0), (-30.0, 30.0, -30.0, 0.0))]


@pytest.mark.parametrize("cond,cmd", INFEASIBLE)
def test_infeasible_demand_degrades_to_least_squares(em, cond, cmd):
    """The result stays within limits, reports the residual, beats NasaMixer's clamped deflections
    and every random feasible point on the documented objective, and satisfies the KKT conditions."""
    ca = ConstrainedAllocator(em)
    ca.set_condition(*cond)
    r = ca.allocate(*cmd)
    sb = cmd[3]
    demand = np.array(ca.demand_coeffs)
    x = np.array(r.commands_deg)
    for c, (lo, hi) in zip(x, LIMITS_DEG):
        assert lo <= c <= hi
    achieved = _linear_moments(em, cond, sb, x)
    assert np.array(ca.residual_coeffs) == pytest.approx(demand - achieved, abs=1e-12)
    f_ca = _objective(em, cond, sb, demand, x)
    f_mix = _objective(em, cond, sb, demand, NasaMixer().allocate(*cmd).commands_deg)
    assert f_ca <= f_mix + 1e-12
    rng = np.random.default_rng(3)
    lo = np.array([lo for lo, _ in LIMITS_DEG])
    hi = np.array([hi for _, hi in LIMITS_DEG])
    for _ in range(300):
        trial = np.clip(x + rng.normal(0.0, 3.0, 7), lo, hi)
        assert f_ca <= _objective(em, cond, sb, demand, trial) + 1e-12
    # KKT: free surfaces have zero gradient; saturated ones are on a bound.
    h = 1e-4
    for i in range(7):
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        g = (_objective(em, cond, sb, demand, xp) - _objective(em, cond, sb, demand, xm)) / (2 * h)
        on_bound = min(x[i] - lo[i], hi[i] - x[i]) < 1e-9
        if r.saturated[i]:
            assert on_bound
        elif not on_bound:
            assert abs(g) < 1e-6 * max(1.0, f_ca), (SURFACE_ORDER[i], g)
    assert r.any_saturated
    assert np.max(np.abs(ca.residual_coeffs)) > 0.1 * np.max(np.abs(demand))


def test_infeasible_residual_is_reported_in_angular_acceleration(em):
    cond = (2.5, 20.0, 200.0)
    ca = ConstrainedAllocator(em)
    ca.set_condition(*cond)
    ca.allocate(30.0, 30.0, -30.0, 60.0)
    k = (em.s_ft2 * em.b_ft / em.ixx, em.s_ft2 * em.cbar_ft / em.iyy, em.s_ft2 * em.b_ft / em.izz)
    for res_c, res_a, kk in zip(ca.residual_coeffs, ca.residual_rps2, k):
        assert res_a == pytest.approx(200.0 * kk * res_c, rel=1e-12)
    assert max(abs(x) for x in ca.residual_rps2) > 1e-3
    assert math.isfinite(sum(ca.residual_rps2))


def test_active_set_solver_matches_scipy_bvls(em):
    """Reference: scipy.optimize.lsq_linear (bounded-variable least squares) on the documented
    stacked least-squares problem, built here from the weights, limits and rate bounds."""
    from scipy.optimize import lsq_linear

    ca = ConstrainedAllocator(em)
    rng = random.Random(5)
    lim_lo = np.array([lo for lo, _ in LIMITS_DEG])
    lim_hi = np.array([hi for _, hi in LIMITS_DEG])
    for trial in range(150):
        cond = (rng.uniform(0.3, 3.2), rng.uniform(-2.0, 30.0), rng.uniform(50.0, 500.0))
        ca.set_condition(*cond)
        prev = None
        if trial % 2:
            ca.set_dt(0.02)
            prev = np.array([rng.uniform(lo, hi) for lo, hi in LIMITS_DEG])
            ca.reset(list(prev))
        else:
            ca.set_dt(None)
            ca.reset()
        pitch, roll, yaw, sb = (rng.uniform(-35, 35), rng.uniform(-35, 35), rng.uniform(-35, 35), rng.uniform(0, 60))
        r = ca.allocate(pitch, roll, yaw, sb)
        clamp = lambda z: min(max(z, -30.0), 30.0)  # noqa: E731
        demand = np.array(em.virtual_coeffs(cond[0], cond[1], sb)) @ np.array([clamp(roll), clamp(pitch), clamp(yaw)])
        bs = np.array(em.surface_coeffs(cond[0], cond[1], sb))
        x0 = np.array(em.base_deflection_deg(sb))
        t = np.array([em.s_ft2 * em.b_ft / em.ixx, em.s_ft2 * em.cbar_ft / em.iyy, em.s_ft2 * em.b_ft / em.izz])
        t = t / np.max(np.linalg.norm(bs * t[:, None], axis=1))
        a = np.vstack([W_M * bs * t[:, None], np.eye(7)[[4]] * 0.5 * W_SB + np.eye(7)[[5]] * 0.5 * W_SB,
                       W_REG * np.eye(7)])
        b = np.concatenate([W_M * t * demand, [0.0], np.zeros(7)])
        lo, hi = lim_lo.copy(), lim_hi.copy()
        if prev is not None:
            lo, hi = np.maximum(lo, prev - 0.6), np.minimum(hi, prev + 0.6)
        lo, hi = lo - x0, hi - x0
        held = hi - lo <= 1e-12
        u_ref = np.where(held, lo, 0.0)
        if (~held).any():
            sol = lsq_linear(a[:, ~held], b - a[:, held] @ u_ref[held], bounds=(lo[~held], hi[~held]),
                             method="bvls", tol=1e-14)
            u_ref[~held] = sol.x
        u = np.array(r.commands_deg) - x0
        assert np.max(np.abs(u - u_ref)) < 1e-4, trial
        assert np.max(np.abs(bs @ (u - u_ref))) < 1e-9, trial
        assert np.all(u >= lo - 1e-12) and np.all(u <= hi + 1e-12)
