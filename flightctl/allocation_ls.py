"""Constrained control allocation: bounded least squares over the seven HL-20 surfaces (pure computation).

Same interface as :class:`flightctl.allocation.NasaMixer` (``allocate(pitch_deg, roll_deg, yaw_deg,
speedbrake_deg) -> AllocationResult``, ``reset()``, ``name``) plus ``set_condition(mach, alpha_deg,
qbar_psf)`` (the loop calls it at the control rate) and ``set_dt(dt_s)`` (rate limits).

Both allocators accept the same virtual commands. The requested (roll, pitch, yaw) virtual degrees -
clamped to +/-30 deg like the mixer - are turned into the moment-coefficient demand they would produce
through NasaMixer, using the onboard effectiveness model (flightctl.effectiveness):

    d = Bv(M, alpha, SB) [roll, pitch, yaw]            (dCl, dCm_cg, dCn_cg about the CG)

and the seven deflections x solve the bounded least-squares problem

    min  W_M^2 |T (Bs (x - x0) - d)|^2  +  W_SB^2 ((x_LL + x_LR)/2 - SB)^2  +  W_REG^2 |x - x0|^2
    s.t. max(lo_i, x_prev_i - R dt) <= x_i <= min(hi_i, x_prev_i + R dt)

  Bs   3x7 per-surface derivatives at the condition (per deg), x0 the speedbrake's base deflection
       (NasaMixer's schedule: lower flaps SB, upper flaps -SB/3 up to 15 deg then 10 - SB);
  T    diag(S b/Ixx, S cbar/Iyy, S b/Izz) / s: rows in angular acceleration per unit qbar, so the three
       axes are weighted by the angular acceleration they lose, divided by a common scale s (the
       largest row norm of that matrix) so that one unit ~ one degree of the most effective surface
       combination; the problem is then independent of qbar;
  W_M = 1000   moments first;
  W_SB = 10    secondary: the lower body flaps' mean opening at the speedbrake command (drag intent);
  W_REG = 0.01 tertiary: the smallest departure from x0 (makes the solution unique); its bias on the
               moments when unconstrained is of order (W_REG/W_M)^2 = 1e-10 of the deflections;
  lo, hi       NASA's position limits (flightctl.allocation.LIMITS_DEG); R = 30 deg/s times dt from the
               previous command (no rate bound before the first command after reset() - unless reset(commands_deg)
               gave one - or without set_dt).
Solved with scipy.optimize.lsq_linear (method "bvls", an exact active-set method); a surface whose
bounds coincide is held and moved to the right-hand side.

A surface is reported saturated when its solution sits on a bound (position or rate) that binds, i.e.
the objective's gradient points out of the box there (KKT multiplier above tolerance). When the demand
is infeasible the result is the weighted least-squares compromise; ``residual_coeffs`` (dCl, dCm, dCn
demanded minus achieved) and ``residual_rps2`` (the same in angular acceleration at the condition's qbar)
say by how much.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import lsq_linear

from .allocation import LIMITS_DEG, VIRTUAL_LIMIT_DEG, AllocationResult, speedbrake_flaps
from .effectiveness import EffectivenessModel

W_M = 1000.0
W_SB = 10.0
W_REG = 0.01
RATE_LIMIT_DPS = 30.0
KKT_TOL = 1e-2 * W_REG ** 2  # a multiplier worth 0.01 deg of the tertiary term
LL, LR = 4, 5  # lower body flaps in SURFACE_ORDER


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


class ConstrainedAllocator:
    """Bounded least-squares allocator of the virtual commands over the seven surfaces."""

    name = "constrained"

    def __init__(self, model: EffectivenessModel | None = None, rate_limit_dps: float = RATE_LIMIT_DPS):
        if not rate_limit_dps > 0.0:
            raise ValueError(f"rate_limit_dps = {rate_limit_dps} is out of range (0, inf)")
        self.model = model if model is not None else EffectivenessModel()
        self.rate_limit_dps = float(rate_limit_dps)
        self._k = (
            self.model.s_ft2 * self.model.b_ft / self.model.ixx,
            self.model.s_ft2 * self.model.cbar_ft / self.model.iyy,
            self.model.s_ft2 * self.model.b_ft / self.model.izz,
        )
        self._lo = np.array([lo for lo, _ in LIMITS_DEG])
        self._hi = np.array([hi for _, hi in LIMITS_DEG])
        self.dt_s: float | None = None
        self.mach: float | None = None
        self.alpha_deg = 0.0
        self.qbar_psf = 0.0
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, commands_deg=None) -> None:
        """Forget the previous command; ``commands_deg`` (7, SURFACE_ORDER), if given, becomes the
        previous command the first rate limit starts from (e.g. the trimmed surfaces)."""
        self.result = AllocationResult([0.0] * 7, [False] * 7)
        self._prev: list[float] | None = None
        if commands_deg is not None:
            if len(commands_deg) != 7:
                raise ValueError(f"reset: commands_deg has {len(commands_deg)} values, expected 7 (SURFACE_ORDER)")
            for i, (c, (lo, hi)) in enumerate(zip(commands_deg, LIMITS_DEG)):
                if not lo <= c <= hi:
                    raise ValueError(f"reset: commands_deg[{i}] = {c} is out of range [{lo}, {hi}]")
            self._prev = [float(c) for c in commands_deg]
            self.result.commands_deg[:] = self._prev
        self.demand_coeffs = (0.0, 0.0, 0.0)
        self.achieved_coeffs = (0.0, 0.0, 0.0)
        self.residual_coeffs = (0.0, 0.0, 0.0)
        self.residual_rps2 = (0.0, 0.0, 0.0)

    def set_condition(self, mach: float, alpha_deg: float, qbar_psf: float) -> None:
        """Flight condition for the effectiveness look-up (called at the control rate)."""
        if not math.isfinite(mach) or not math.isfinite(alpha_deg):
            raise ValueError(f"set_condition: non-finite mach={mach} or alpha_deg={alpha_deg}")
        if not 0.0 < qbar_psf < math.inf:
            raise ValueError(f"set_condition: qbar_psf = {qbar_psf} is out of range (0, inf)")
        self.mach = float(mach)
        self.alpha_deg = float(alpha_deg)
        self.qbar_psf = float(qbar_psf)

    def set_dt(self, dt_s: float | None) -> None:
        """Allocation interval for the rate limits (None: no rate limit)."""
        if dt_s is not None and not 0.0 < dt_s < math.inf:
            raise ValueError(f"set_dt: dt_s = {dt_s} is out of range (0, inf)")
        self.dt_s = None if dt_s is None else float(dt_s)

    # ------------------------------------------------------------- allocation
    def allocate(self, pitch_deg: float, roll_deg: float, yaw_deg: float, speedbrake_deg: float) -> AllocationResult:
        if self.mach is None:
            raise ValueError("ConstrainedAllocator.allocate: call set_condition(mach, alpha_deg, qbar_psf) first")
        lim = VIRTUAL_LIMIT_DEG
        v = (_clamp(roll_deg, -lim, lim), _clamp(pitch_deg, -lim, lim), _clamp(yaw_deg, -lim, lim))
        sb = _clamp(speedbrake_deg, 0.0, 60.0)
        m = self.model
        bv = m.virtual_coeffs(self.mach, self.alpha_deg, sb)
        bs = np.array(m.surface_coeffs(self.mach, self.alpha_deg, sb))
        demand = np.array([sum(bv[i][j] * v[j] for j in range(3)) for i in range(3)])
        upper, lower = speedbrake_flaps(sb)
        x0 = np.array([0.0, 0.0, upper, upper, lower, lower, 0.0])

        t = np.array(self._k)
        am = bs * t[:, None]
        scale = float(np.max(np.linalg.norm(am, axis=1)))
        if not scale > 0.0:
            scale = 1.0
        tm = t / scale
        # Stacked least squares in u = x - x0.
        a = np.zeros((3 + 1 + 7, 7))
        b = np.zeros(3 + 1 + 7)
        a[:3] = W_M * bs * tm[:, None]
        b[:3] = W_M * tm * demand
        a[3, LL] = a[3, LR] = 0.5 * W_SB
        b[3] = W_SB * (lower - 0.5 * (x0[LL] + x0[LR]))
        a[4:] = W_REG * np.eye(7)
        lo, hi = self._lo.copy(), self._hi.copy()
        if self._prev is not None and self.dt_s is not None:
            step = self.rate_limit_dps * self.dt_s
            prev = np.array(self._prev)
            lo = np.maximum(lo, prev - step)
            hi = np.minimum(hi, prev + step)
        lo_u, hi_u = lo - x0, hi - x0
        fixed = hi_u - lo_u <= 1e-12
        u = np.where(fixed, lo_u, 0.0)
        free = ~fixed
        if free.any():
            rhs = b - a[:, fixed] @ u[fixed]
            sol = lsq_linear(a[:, free], rhs, bounds=(lo_u[free], hi_u[free]), method="bvls", tol=1e-12)
            u[free] = np.clip(sol.x, lo_u[free], hi_u[free])
        x = x0 + u
        # Saturation: on a bound whose KKT multiplier is positive.
        grad = a.T @ (a @ u - b)
        gtol = KKT_TOL
        span = 1e-9
        at_lo = u <= lo_u + span
        at_hi = u >= hi_u - span
        sat = (at_lo & (grad > gtol)) | (at_hi & (grad < -gtol))
        achieved = bs @ u
        res = demand - achieved
        q = self.qbar_psf
        cmds = self.result.commands_deg
        flags = self.result.saturated
        for i in range(7):
            cmds[i] = float(x[i])
            flags[i] = bool(sat[i])
        self._prev = list(cmds)
        self.demand_coeffs = tuple(float(z) for z in demand)
        self.achieved_coeffs = tuple(float(z) for z in achieved)
        self.residual_coeffs = tuple(float(z) for z in res)
        self.residual_rps2 = tuple(float(q * k * z) for k, z in zip(self._k, res))
        return self.result
