"""Constrained allocator (bounded least squares, flightctl.control.allocation.constrained).

References: NasaMixer (TM-107580 mixer) and its moments through the same onboard surface slopes
(linear model M = Bs (x - x0), central or one-sided); JSBSim's angular accelerations for the
allocated deflections; NASA's position limits (reference README) and the 30 deg/s rate limit (seed
Remark 8.5, elevons/rudders); scipy.optimize.lsq_linear (bvls) on the documented stacked problem;
least-squares optimality (no feasible point has a lower objective; KKT sign conditions).
"""

import math
import random

import numpy as np
import pytest

from flightctl.control.allocation.mixer import AllocationResult, NasaMixer
from flightctl.vehicle.surfaces import LIMITS_DEG, SURFACE_ORDER
from flightctl.control.allocation.constrained import W_M, W_REG, W_SB, ConstrainedAllocator
from flightctl.control.effectiveness import EffectivenessModel

LIM_LO = np.array([lo for lo, _ in LIMITS_DEG])
LIM_HI = np.array([hi for _, hi in LIMITS_DEG])


@pytest.fixture(scope="module")
def em():
    return EffectivenessModel()


def _bs(em, cond, sb, sides=None):
    if sides is None:
        return np.array(em.surface_coeffs(cond[0], cond[1], sb))
    up, dn = (np.array(m) for m in em.surface_coeffs_sided(cond[0], cond[1], sb))
    return np.where(np.array(sides)[None, :] > 0, up, dn)


def _moments(em, cond, sb, cmds, one_sided):
    """Linear-model moments of a deflection set: central slopes, or each surface's one-sided slope
    on the side it moved to."""
    u = np.array(cmds) - np.array(em.base_deflection_deg(sb))
    if not one_sided:
        return _bs(em, cond, sb) @ u
    return _bs(em, cond, sb, np.where(u >= 0.0, 1, -1)) @ u


def _stacked(em, sb, demand, bs):
    """The documented least-squares problem in u = x - x0: rows W_M T Bs, the speedbrake row, W_REG I."""
    t = np.array([em.s_ft2 * em.b_ft / em.ixx, em.s_ft2 * em.cbar_ft / em.iyy, em.s_ft2 * em.b_ft / em.izz])
    t = t / np.max(np.linalg.norm(bs * t[:, None], axis=1))
    sb_row = np.zeros(7)
    sb_row[4] = sb_row[5] = 0.5 * W_SB
    a = np.vstack([W_M * bs * t[:, None], sb_row, W_REG * np.eye(7)])
    b = np.concatenate([W_M * t * np.asarray(demand), [0.0], np.zeros(7)])
    return a, b


def _objective(em, sb, demand, bs, x):
    a, b = _stacked(em, sb, demand, bs)
    r = a @ (np.asarray(x) - np.array(em.base_deflection_deg(sb))) - b
    return float(r @ r)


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
    with pytest.raises(ValueError, match="commands_deg"):
        ca.reset([0.0] * 6)


@pytest.mark.parametrize("one_sided", [True, False])
@pytest.mark.parametrize("cond", [(0.6, 6.0, 245.0), (0.95, 11.0, 400.0), (0.45, 9.0, 170.0), (2.2, 12.0, 420.0)])
@pytest.mark.parametrize("sb", [30.0, 37.0])
def test_unconstrained_reproduces_nasa_mixer_moments(em, cond, sb, one_sided):
    """Where NasaMixer does not clamp (speedbrake 30-45 deg, |pitch| < 15 deg), its moments through
    the onboard slopes equal the virtual demand, and the allocator reproduces them."""
    ca = ConstrainedAllocator(em, one_sided=one_sided)
    ca.set_condition(*cond)
    for pitch, roll, yaw in ((2.0, 1.0, 0.5), (-3.0, -2.0, 1.5), (0.0, 4.0, -3.0), (8.0, 0.0, 0.0)):
        mixer = NasaMixer().allocate(pitch, roll, yaw, sb)
        assert not mixer.any_saturated
        m_mix = _moments(em, cond, sb, mixer.commands_deg, one_sided)
        r = ca.allocate(pitch, roll, yaw, sb)
        assert not r.any_saturated
        m_ca = _moments(em, cond, sb, r.commands_deg, one_sided)
        assert np.max(np.abs(m_ca - m_mix)) < 1e-6
        assert np.max(np.abs(np.array(ca.demand_coeffs) - m_mix)) < 1e-9
        assert np.max(np.abs(np.array(ca.residual_coeffs))) < 1e-9
        # Secondary objective met when unconstrained, up to the tertiary term's pull of order
        # (W_REG/W_SB)^2 times the deflections: lower flaps' mean at the speedbrake.
        u_max = max(abs(c - c0) for c, c0 in zip(r.commands_deg, em.base_deflection_deg(sb)))
        tol = 10.0 * (W_REG / W_SB) ** 2 * max(u_max, 1.0)
        assert 0.5 * (r.commands_deg[4] + r.commands_deg[5]) == pytest.approx(sb, abs=tol)


def test_demand_is_nasa_mixer_effectiveness_at_speedbrake_zero(em):
    """At SB 0 the mixer's differential flaps clamp; the demand is the virtual slope through the
    mixer (central, or the one-sided column of each command's sign) times the command."""
    cond, v = (0.6, 6.0, 245.0), np.array([3.0, -2.0, 1.0])  # (roll, pitch, yaw)
    central = ConstrainedAllocator(em, one_sided=False)
    central.set_condition(*cond)
    r = central.allocate(-2.0, 3.0, 1.0, 0.0)
    demand = np.array(em.virtual_coeffs(0.6, 6.0, 0.0)) @ v
    assert np.array(central.demand_coeffs) == pytest.approx(demand, rel=1e-12)
    assert _moments(em, cond, 0.0, r.commands_deg, False) == pytest.approx(demand, abs=1e-9)
    sided = ConstrainedAllocator(em)
    sided.set_condition(*cond)
    r = sided.allocate(-2.0, 3.0, 1.0, 0.0)
    up, dn = (np.array(m) for m in em.virtual_coeffs_sided(0.6, 6.0, 0.0))
    demand = np.where(v[None, :] >= 0, up, dn) @ v
    assert np.array(sided.demand_coeffs) == pytest.approx(demand, rel=1e-12)
    assert _moments(em, cond, 0.0, r.commands_deg, True) == pytest.approx(demand, abs=1e-9)
    # ... which is what the mixer itself produces through the one-sided surface slopes.
    mix = NasaMixer().allocate(-2.0, 3.0, 1.0, 0.0).commands_deg
    assert _moments(em, cond, 0.0, mix, True) == pytest.approx(demand, abs=1e-9)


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
    assert abs(ca.residual_coeffs[1]) > 0.5 * abs(ca.demand_coeffs[1])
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
    """Central-slope problem (one pass): the result stays within limits, reports the residual, beats
    NasaMixer's clamped deflections and every random feasible point on the documented objective, and
    satisfies the KKT conditions."""
    ca = ConstrainedAllocator(em, one_sided=False)
    ca.set_condition(*cond)
    r = ca.allocate(*cmd)
    sb = cmd[3]
    demand = np.array(ca.demand_coeffs)
    bs = _bs(em, cond, sb)
    x = np.array(r.commands_deg)
    assert np.all(x >= LIM_LO) and np.all(x <= LIM_HI)
    achieved = _moments(em, cond, sb, x, False)
    assert np.array(ca.residual_coeffs) == pytest.approx(demand - achieved, abs=1e-12)
    f_ca = _objective(em, sb, demand, bs, x)
    assert f_ca <= _objective(em, sb, demand, bs, NasaMixer().allocate(*cmd).commands_deg) + 1e-12
    rng = np.random.default_rng(3)
    for _ in range(300):
        trial = np.clip(x + rng.normal(0.0, 3.0, 7), LIM_LO, LIM_HI)
        assert f_ca <= _objective(em, sb, demand, bs, trial) + 1e-12
    h = 1e-4
    for i in range(7):
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        g = (_objective(em, sb, demand, bs, xp) - _objective(em, sb, demand, bs, xm)) / (2 * h)
        on_bound = min(x[i] - LIM_LO[i], LIM_HI[i] - x[i]) < 1e-9
        if r.saturated[i]:
            assert on_bound
            assert (g > 0) if x[i] - LIM_LO[i] < 1e-9 else (g < 0)  # the bound holds it back
        elif not on_bound:
            assert abs(g) < 1e-6 * max(1.0, f_ca), (SURFACE_ORDER[i], g)
    assert r.any_saturated
    assert np.max(np.abs(ca.residual_coeffs)) > 0.1 * np.max(np.abs(demand))


@pytest.mark.parametrize("cond,cmd", INFEASIBLE)
def test_infeasible_demand_one_sided_stays_within_limits(em, cond, cmd):
    ca = ConstrainedAllocator(em)
    ca.set_condition(*cond)
    r = ca.allocate(*cmd)
    x = np.array(r.commands_deg)
    assert np.all(x >= LIM_LO) and np.all(x <= LIM_HI)
    assert r.any_saturated
    achieved = _moments(em, cond, cmd[3], x, True)
    assert np.array(ca.residual_coeffs) == pytest.approx(np.array(ca.demand_coeffs) - achieved, abs=1e-12)


def test_infeasible_residual_is_reported_in_angular_acceleration(em):
    ca = ConstrainedAllocator(em)
    ca.set_condition(2.5, 20.0, 200.0)
    ca.allocate(30.0, 30.0, -30.0, 60.0)
    k = (em.s_ft2 * em.b_ft / em.ixx, em.s_ft2 * em.cbar_ft / em.iyy, em.s_ft2 * em.b_ft / em.izz)
    for res_c, res_a, kk in zip(ca.residual_coeffs, ca.residual_rps2, k):
        assert res_a == pytest.approx(200.0 * kk * res_c, rel=1e-12)
    assert max(abs(x) for x in ca.residual_rps2) > 1e-3
    assert math.isfinite(sum(ca.residual_rps2))


@pytest.mark.parametrize("one_sided", [False, True])
def test_active_set_solver_matches_scipy_bvls(em, one_sided):
    """Reference: scipy.optimize.lsq_linear (bounded-variable least squares) on the documented
    stacked problem of the allocator's final pass, built here from the weights, limits, rate
    bounds and (one-sided) the side cuts at x0."""
    from scipy.optimize import lsq_linear

    ca = ConstrainedAllocator(em, one_sided=one_sided)
    rng = random.Random(5)
    agree = 0
    for trial in range(120):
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
        x0 = np.array(em.base_deflection_deg(sb))
        bs = _bs(em, cond, sb, ca.sides)
        a, b = _stacked(em, sb, ca.demand_coeffs, bs)
        lo, hi = LIM_LO.copy(), LIM_HI.copy()
        if prev is not None:
            lo, hi = np.maximum(lo, prev - 0.6), np.minimum(hi, prev + 0.6)
        lo, hi = lo - x0, hi - x0
        if ca.sides is not None:
            s = np.array(ca.sides)
            lo = np.where(s > 0, np.maximum(lo, 0.0), lo)
            hi = np.where(s < 0, np.minimum(hi, 0.0), hi)
        held = hi - lo <= 1e-12
        u_ref = np.where(held, lo, 0.0)
        if (~held).any():
            sol = lsq_linear(a[:, ~held], b - a[:, held] @ u_ref[held], bounds=(lo[~held], hi[~held]),
                             method="bvls", tol=1e-14)
            u_ref[~held] = sol.x
        u = np.array(r.commands_deg) - x0
        assert np.all(u >= lo - 1e-12) and np.all(u <= hi + 1e-12)
        f = lambda z: float(np.sum((a @ z - b) ** 2))  # noqa: E731
        # Never worse than bvls (which itself stops short on a few of these ill-conditioned cases) ...
        assert f(u) <= f(u_ref) + 1e-9 * max(1.0, f(u_ref)), trial
        # ... and optimal by the KKT conditions of this convex problem (gradient 2 a'(a u - b)).
        grad = 2.0 * a.T @ (a @ u - b)
        gtol = 1e-5  # well below the tertiary term's gradient (2 W_REG^2 u ~ 1e-3 per 5 deg)
        for i in range(7):
            if hi[i] - lo[i] <= 1e-12:
                continue
            if u[i] <= lo[i] + 1e-9:
                assert grad[i] >= -gtol, (trial, i, grad[i])
            elif u[i] >= hi[i] - 1e-9:
                assert grad[i] <= gtol, (trial, i, grad[i])
            else:
                assert abs(grad[i]) <= gtol, (trial, i, grad[i])
        agree += np.max(np.abs(bs @ (u - u_ref))) < 1e-9
    assert agree >= 110  # the moments agree with bvls's in almost every case


def test_warm_start_reaches_the_cold_start_optimum_with_fewer_solves(em, monkeypatch):
    """Reference: the same allocation solved from a cold start (a fresh allocator given the same
    previous command). A smooth 60-Hz command history with the rate limits binding: the warm-started
    allocator's commands agree with the cold solution to the KKT tolerance's 0.02 deg (the
    module docstring) on every step, with the same objective to 1e-7, and take at most half of the
    cold start's Cholesky solves."""
    import flightctl.control.allocation.constrained as con

    solves = [0]
    chol = con._chol_solve

    def counting(a, r):
        solves[0] += 1
        return chol(a, r)

    monkeypatch.setattr(con, "_chol_solve", counting)
    warm = ConstrainedAllocator(em)
    warm.set_dt(1.0 / 60.0)
    n_warm = n_cold = 0
    worst = 0.0
    for k in range(300):
        t = k / 60.0
        cond = (0.7 - 0.1 * t, 8.0 + 4.0 * math.sin(0.7 * t), 250.0)
        cmd = (6.0 * math.sin(1.3 * t), 12.0 * math.sin(2.9 * t), 4.0 * math.cos(2.1 * t), 20.0 + 10.0 * math.sin(0.4 * t))
        prev = None if k == 0 else list(warm.result.commands_deg)
        cold = ConstrainedAllocator(em)
        cold.reset(prev)
        cold.set_dt(1.0 / 60.0)
        cold.set_condition(*cond)
        s0 = solves[0]
        xc = list(cold.allocate(*cmd).commands_deg)
        n_cold += solves[0] - s0
        warm.set_condition(*cond)
        s0 = solves[0]
        xw = list(warm.allocate(*cmd).commands_deg)
        n_warm += solves[0] - s0
        assert warm.sides == cold.sides, k
        worst = max(worst, max(abs(a - b) for a, b in zip(xw, xc)))
        bs = _bs(em, cond[:2], cmd[3], cold.sides)
        fw, fc = (_objective(em, cmd[3], cold.demand_coeffs, bs, x) for x in (xw, xc))
        assert abs(fw - fc) <= 1e-7, k  # KKT_TOL (1e-6) times 0.02 deg, with margin
    assert worst <= 0.02
    assert n_warm <= 0.5 * n_cold, (n_warm, n_cold)


# ------------------------------------------------------------------------ vs JSBSim
@pytest.mark.parametrize("mach,alpha,sb,h", [(0.6, 6.0, 30.0, 20000.0), (0.6, 6.0, 0.0, 20000.0),
                                             (0.9, 4.0, 45.0, 25000.0), (1.6, 12.0, 15.0, 40000.0)])
def test_allocated_deflections_produce_the_demand_in_jsbsim(em, mach, alpha, sb, h):
    """On the table grid, the one-sided allocator's deflections produce the demanded angular
    accelerations in JSBSim (and so do NasaMixer's), within 1 % of the largest; the central-slope
    linearisation does not (NASA's wing-flap tables kink at 0 deg: TE-down pitch power at Mach 0.9
    is 40 % of TE-up)."""
    from flightctl.vehicle.sim import SURFACES, InitialCondition, Simulation

    sim = Simulation()

    def accel(surf):
        st = sim.initialize(InitialCondition(x_rwy_ft=0.0, y_rwy_ft=0.0, h_rwy_ft=h, psi_rwy_deg=0.0,
                                             gamma_deg=0.0, mach=mach, alpha_deg=alpha,
                                             surfaces_deg=dict(zip(SURFACES, surf))))
        return np.array([sim[f"accelerations/{c}dot-rad_sec2"] for c in "pqr"]), st

    a0, st = accel(em.base_deflection_deg(sb))
    k = np.array([em.s_ft2 * em.b_ft / em.ixx, em.s_ft2 * em.cbar_ft / em.iyy, em.s_ft2 * em.b_ft / em.izz])
    ca = ConstrainedAllocator(em)
    ca.set_condition(st.mach, st.alpha_deg, st.qbar_psf)
    for cmd in ((2.0, 1.0, 0.5), (-4.0, 3.0, -2.0), (6.0, -5.0, 3.0)):
        r = ca.allocate(*cmd, sb)
        demand = st.qbar_psf * k * np.array(ca.demand_coeffs)
        got = accel(r.commands_deg)[0] - a0
        mixer = accel(NasaMixer().allocate(*cmd, sb).commands_deg)[0] - a0
        scale = np.max(np.abs(demand))
        assert np.max(np.abs(got - demand)) < 0.01 * scale, (cmd, got, demand)
        assert np.max(np.abs(mixer - demand)) < 0.01 * scale, (cmd, mixer, demand)
