"""Constrained control allocation: bounded least squares over the seven HL-20 surfaces (pure computation).

Same interface as :class:`flightctl.control.allocation.mixer.NasaMixer` (``allocate(pitch_deg, roll_deg, yaw_deg,
speedbrake_deg) -> AllocationResult``, ``reset()``, ``name``) plus ``set_condition(mach, alpha_deg,
qbar_psf)`` (the loop calls it at the control rate), ``set_dt(dt_s)`` (rate limits) and, for
reconfiguration after a detected actuator fault, ``set_failure(index, kind, value)`` and
``set_surface_positions(positions_deg)`` (below).

Both allocators accept the same virtual commands. The requested (roll, pitch, yaw) virtual degrees -
clamped to +/-30 deg like the mixer - are turned into the moment-coefficient demand they would produce
through NasaMixer, using the onboard effectiveness model (flightctl.control.effectiveness):

    d = Bv(M, alpha, SB) [roll, pitch, yaw]            (dCl, dCm_cg, dCn_cg about the CG)

(one_sided=True, the default: each column of Bv is the one-sided slope on the side of its command,
which is what the mixer really produces - NASA's flap tables kink at the base deflections; False:
the central differences). The seven deflections x solve the bounded least-squares problem

    min  W_M^2 |T (Bs (x - x0) - d)|^2  +  W_SB^2 ((x_LL + x_LR)/2 - SB)^2  +  W_REG^2 |x - x0|^2
    s.t. max(lo_i, x_prev_i - R dt) <= x_i <= min(hi_i, x_prev_i + R dt)

  Bs   3x7 per-surface slopes at the condition (per deg), x0 the speedbrake's base deflection
       (NasaMixer's schedule: lower flaps SB, upper flaps -SB/3 up to 15 deg then 10 - SB).
       Pass 1 uses the central slopes. With one_sided, pass 2 puts each surface on the side of x0
       pass 1 moved it to (bound cut at x0) and uses that side's slope, exact over NASA's 15-deg
       table segment; a surface held at x0 by the cut with a binding multiplier is flipped to the
       other side and the pass repeated (at most 3 passes in all);
  T    diag(S b/Ixx, S cbar/Iyy, S b/Izz) / s: rows in angular acceleration per unit qbar, so the three
       axes are weighted by the angular acceleration they lose, divided by a common scale s (the
       largest row norm of that matrix) so that one unit ~ one degree of the most effective surface
       combination; the problem is then independent of qbar;
  W_M = 1000   moments first;
  W_SB = 10    secondary: the lower body flaps' mean opening at the speedbrake command (drag intent);
  W_REG = 0.01 tertiary: the smallest departure from x0 (makes the solution unique); its bias on the
               moments when unconstrained is of order (W_REG/W_M)^2 = 1e-10 of the deflections;
  lo, hi       NASA's position limits (flightctl.control.allocation.mixer.LIMITS_DEG); R = 30 deg/s times dt from the
               previous command (no rate bound before the first command after reset() - unless reset(commands_deg)
               gave one - or without set_dt).
Solved by a small primal active-set method on the 7x7 normal equations (``box_qp``, plain Python
floats, Cholesky per iteration); tests/test_allocation_ls.py checks it against
scipy.optimize.lsq_linear (method "bvls") on the stacked least-squares form. A surface whose bounds
coincide (rate limit 0) is held there. Each pass is warm-started: pass 1 from the last
allocation's pass 1 (which bounds held which surfaces, the free ones from where they were), the
sided passes from the last allocation's final pass (a surface whose side changed since then
starts free at x0), a re-solve after a flip from the pass before it. At 60 Hz the active set
rarely changes between allocations, so most passes take one Cholesky solve instead of 4-10 from
a cold start. The optimum is the same; where a multiplier is within KKT_TOL of zero (a surface
on a bound the objective barely cares about) the cold and warm paths can stop on different,
equally optimal sets, up to about 0.01 deg apart (KKT_TOL over the weakest diagonal of H).

A surface is reported saturated when its solution sits on a position or rate bound that binds, i.e.
the objective's gradient points out of the box there (KKT multiplier above KKT_TOL); the cuts at x0
of pass 2 are not limits and are not reported. A binding bound does not by itself mean a moment
shortfall (the other surfaces may make it up). When the demand is infeasible the result is the
weighted least-squares compromise; ``residual_coeffs`` (dCl, dCm, dCn demanded minus achieved) and
``residual_rps2`` (the same in angular acceleration at the condition's qbar) say by how much, and
``sides`` the side of x0 each surface used (None with one_sided=False).

Reconfiguration. ``set_failure(i, kind, value)`` tells the allocator that surface i (SURFACE_ORDER) has
failed and how (``kind`` one of flightctl.vehicle.surfaces.FAULT_KINDS):
  jam, hardover, float   the surface is no control any more: it is held at its measured position
                         (``set_surface_positions``, given before each allocation; a hardover or a
                         float still moves, toward its stop or 0 deg), i.e. its bounds are that
                         position (its command is that position). What becomes of its moment is
                         ``held_moment``:
                         "feedback" (the default): its column of Bs is left out, so the other six
                         meet the whole demand and the held surface's moment reaches the autopilot
                         as a disturbance, taken out by its feedback (the SMC/SMDO's observers, the
                         PID's integrators) as it is without detection (``achieved_coeffs`` and the
                         residual are then the six's);
                         "model": its moment Bs_i (x_i - x0_i) enters the balance and the other
                         surfaces make up the rest at once. Bs_i is the slope at x0 (exact over
                         NASA's first 15-deg segment), so far from x0 that feed-forward is wrong by
                         a third (an upper body flap at -45 deg: roll and yaw 33 % short, pitch 30 %
                         over) and the other surfaces are driven to where their own slopes no
                         longer hold; with an upper flap jammed at -45 deg at 300 KEAS both
                         autopilots depart within seconds of the detection (docs/faults.md);
  loss_of_effectiveness  its column of Bs times ``value`` (the remaining fraction);
  rate_limit             its rate bound ``value`` deg/s instead of 30.
A surface without a failure is allocated exactly as before (the arithmetic is unchanged).

Cost (CPython): about 0.1 ms per call with one pass; with the one-sided passes, replaying the
allocations of a whole jam-lower-body-flap flight, 0.33 ms per call against 0.87 ms cold (0.4.1).
Random, unrelated commands give the warm start nothing: 0.3-0.4 ms.
"""

from __future__ import annotations

import math
from operator import mul

from flightctl.control.allocation.mixer import VIRTUAL_LIMIT_DEG, AllocationResult, speedbrake_flaps
from flightctl.vehicle.surfaces import FAULT_KINDS, HELD_FAULT_KINDS, LIMITS_DEG
from flightctl.control.effectiveness import EffectivenessModel

W_M = 1000.0
W_SB = 10.0
W_REG = 0.01
RATE_LIMIT_DPS = 30.0
KKT_TOL = 1e-2 * W_REG ** 2  # a multiplier worth 0.01 deg of the tertiary term
HELD_MOMENT_MODES = ("feedback", "model")  # what a held surface's moment does (module docstring)
LL, LR = 4, 5  # lower body flaps in SURFACE_ORDER


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


class ConstrainedAllocator:
    """Bounded least-squares allocator of the virtual commands over the seven surfaces."""

    name = "constrained"

    def __init__(self, model: EffectivenessModel | None = None, rate_limit_dps: float = RATE_LIMIT_DPS,
                 one_sided: bool = True, held_moment: str = "feedback"):
        if not rate_limit_dps > 0.0:
            raise ValueError(f"rate_limit_dps = {rate_limit_dps} is out of range (0, inf)")
        if held_moment not in HELD_MOMENT_MODES:
            raise ValueError(f"held_moment = {held_moment!r} is not one of {', '.join(HELD_MOMENT_MODES)}")
        self.held_moment = held_moment
        self.model = model if model is not None else EffectivenessModel()
        self.rate_limit_dps = float(rate_limit_dps)
        self.one_sided = bool(one_sided)
        self.sides: tuple | None = None
        self._k = (
            self.model.s_ft2 * self.model.b_ft / self.model.ixx,
            self.model.s_ft2 * self.model.cbar_ft / self.model.iyy,
            self.model.s_ft2 * self.model.b_ft / self.model.izz,
        )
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
        self._warm = None
        self._warm_sided = None
        if commands_deg is not None:
            if len(commands_deg) != 7:
                raise ValueError(f"reset: commands_deg has {len(commands_deg)} values, expected 7 (SURFACE_ORDER)")
            for i, (c, (lo, hi)) in enumerate(zip(commands_deg, LIMITS_DEG)):
                if not lo <= c <= hi:
                    raise ValueError(f"reset: commands_deg[{i}] = {c} is out of range [{lo}, {hi}]")
            self._prev = [float(c) for c in commands_deg]
            self.result.commands_deg[:] = self._prev
        self.held: set[int] = set()  # failed surfaces held at their measured positions
        self.effectiveness = [1.0] * 7
        self.rate_limits_dps = [self.rate_limit_dps] * 7
        self.positions_deg = [0.0] * 7
        self._scaled = False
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

    def set_failure(self, index: int, kind: str, value: float | None = None) -> None:
        """Surface ``index`` (SURFACE_ORDER) has failed with ``kind`` (FAULT_KINDS): held at its
        measured position (jam, hardover, float), its effectiveness times ``value``
        (loss_of_effectiveness) or its rate limited to ``value`` deg/s (rate_limit)."""
        if isinstance(index, bool) or index not in range(7):
            raise ValueError(f"set_failure: index = {index!r} is out of range: 0..6 (SURFACE_ORDER)")
        if kind not in FAULT_KINDS:
            raise ValueError(f"set_failure: kind = {kind!r} is not one of {', '.join(FAULT_KINDS)}")
        if kind in HELD_FAULT_KINDS:
            self.held.add(index)
        elif kind == "loss_of_effectiveness":
            if value is None or not 0.0 <= value <= 1.0:
                raise ValueError(f"set_failure: loss_of_effectiveness value = {value!r} is out of range [0, 1]")
            self.effectiveness[index] = float(value)
            self._scaled = True
        else:
            if value is None or not 0.0 < value <= self.rate_limit_dps:
                raise ValueError(f"set_failure: rate_limit value = {value!r} is out of range (0, {self.rate_limit_dps}]")
            self.rate_limits_dps[index] = float(value)

    def set_surface_positions(self, positions_deg) -> None:
        """The measured positions of the seven surfaces (deg, SURFACE_ORDER): where the held ones are."""
        self.positions_deg[:] = positions_deg

    def set_dt(self, dt_s: float | None) -> None:
        """Allocation interval for the rate limits (None: no rate limit)."""
        if dt_s is not None and not 0.0 < dt_s < math.inf:
            raise ValueError(f"set_dt: dt_s = {dt_s} is out of range (0, inf)")
        self.dt_s = None if dt_s is None else float(dt_s)

    # ------------------------------------------------------------- allocation
    def problem(self, pitch_deg: float, roll_deg: float, yaw_deg: float, speedbrake_deg: float,
                sides=None):
        """The quadratic program of one allocation pass, in u = x - x0 (plain lists):
        (H, g, lo_u, hi_u, x0, demand, bs) with objective u'Hu - 2 g'u (+ const) = the documented
        least-squares cost. ``sides`` None: central slopes, full bounds (pass 1); else a +1/-1 per
        surface: that side's one-sided slope and the bounds cut at x0 on that side (pass 2).
        Exposed for tests and analysis."""
        v, sb, look = self._condition(pitch_deg, roll_deg, yaw_deg, speedbrake_deg)
        return self._problem(v, sb, look, self._demand(v, sb, look), sides)

    def _condition(self, pitch_deg: float, roll_deg: float, yaw_deg: float, speedbrake_deg: float):
        """The clamped virtual commands (roll, pitch, yaw), the clamped speedbrake and the onboard
        tables at this condition, looked up once for every pass of an allocation."""
        if self.mach is None:
            raise ValueError("ConstrainedAllocator.allocate: call set_condition(mach, alpha_deg, qbar_psf) first")
        lim = VIRTUAL_LIMIT_DEG
        v = (_clamp(roll_deg, -lim, lim), _clamp(pitch_deg, -lim, lim), _clamp(yaw_deg, -lim, lim))
        sb = _clamp(speedbrake_deg, 0.0, 60.0)
        return v, sb, self.model.allocation_coeffs(self.mach, self.alpha_deg, sb)

    def _demand(self, v, sb: float, look) -> tuple:
        """The moment-coefficient demand of the virtual commands v through the mixer."""
        if self.one_sided:
            up, dn = look[3], look[4]
            c0, c1, c2 = (up if x >= 0.0 else dn for x in v)
            v0, v1, v2 = v
            return tuple(0.0 + c0[i][0] * v0 + c1[i][1] * v1 + c2[i][2] * v2 for i in range(3))
        bv = look[5]
        return tuple(bv[i][0] * v[0] + bv[i][1] * v[1] + bv[i][2] * v[2] for i in range(3))

    def _problem(self, v, sb, look, demand, sides):
        if sides is None:
            bs = look[0]
        else:
            up, dn = look[1], look[2]
            bs = tuple(tuple(up[r][c] if sides[c] > 0 else dn[r][c] for c in range(7)) for r in range(3))
        if self._scaled:  # a loss of effectiveness: that surface's column scaled
            eff = self.effectiveness
            bs = tuple(tuple(row[c] * eff[c] for c in range(7)) for row in bs)
        if self.held and self.held_moment == "feedback":  # held surfaces out of the balance
            held = self.held
            bs = tuple(tuple(0.0 if c in held else row[c] for c in range(7)) for row in bs)
        upper, lower = speedbrake_flaps(sb)
        x0 = (0.0, 0.0, upper, upper, lower, lower, 0.0)
        # Row weights: angular acceleration per unit qbar, over the largest row norm, times W_M.
        k = self._k
        scale = max(k[i] * math.sqrt(sum(c * c for c in bs[i])) for i in range(3))
        if not scale > 0.0:
            scale = 1.0
        w = tuple((W_M * k[i] / scale) ** 2 for i in range(3))
        # H = sum_i w_i Bs_i' Bs_i + W_SB^2/4 e e' (e on the lower flaps) + W_REG^2 I;  g = sum_i w_i d_i Bs_i
        # (the speedbrake row's target is 0 in u because x0 already opens the lower flaps by SB).
        b0, b1, b2 = bs
        w0, w1, w2 = w
        h = []
        for r in range(7):
            a0, a1, a2 = w0 * b0[r], w1 * b1[r], w2 * b2[r]
            h.append([a0 * b0[c] + a1 * b1[c] + a2 * b2[c] for c in range(7)])
        q = 0.25 * W_SB * W_SB
        h[LL][LL] += q
        h[LR][LR] += q
        h[LL][LR] += q
        h[LR][LL] += q
        reg = W_REG * W_REG
        for r in range(7):
            h[r][r] += reg
        d0, d1, d2 = w0 * demand[0], w1 * demand[1], w2 * demand[2]
        g = [d0 * b0[c] + d1 * b1[c] + d2 * b2[c] for c in range(7)]
        lo_u, hi_u = [0.0] * 7, [0.0] * 7
        prev = self._prev if self.dt_s is not None else None
        step = self.rate_limit_dps * self.dt_s if prev is not None else 0.0
        held, rates = self.held, self.rate_limits_dps
        for i, (lo, hi) in enumerate(LIMITS_DEG):
            if i in held:  # a failed surface: where it is, whatever the cost
                lo_u[i] = hi_u[i] = _clamp(self.positions_deg[i], lo, hi) - x0[i]
                continue
            if prev is not None:
                d = step if rates[i] == self.rate_limit_dps else rates[i] * self.dt_s
                lo = max(lo, prev[i] - d)
                hi = min(hi, prev[i] + d)
            lo_u[i] = lo - x0[i]
            hi_u[i] = hi - x0[i]
            if sides is not None:
                if sides[i] > 0:
                    lo_u[i] = max(lo_u[i], 0.0)
                else:
                    hi_u[i] = min(hi_u[i], 0.0)
        return h, g, lo_u, hi_u, x0, demand, bs

    def allocate(self, pitch_deg: float, roll_deg: float, yaw_deg: float, speedbrake_deg: float) -> AllocationResult:
        v, sb, look = self._condition(pitch_deg, roll_deg, yaw_deg, speedbrake_deg)
        demand = self._demand(v, sb, look)
        h, g, lo_u, hi_u, x0, demand, bs = self._problem(v, sb, look, demand, None)
        u, binding, state = _box_qp(h, g, lo_u, hi_u, 100, self._warm)
        self._warm = (u, state)
        self.sides = None
        if self.one_sided:
            lo_r, hi_r = lo_u, hi_u  # the real (position and rate) bounds
            # Pass 2: each surface on the side pass 1 chose (where it did not move, the side its box
            # extends to), with that side's exact segment slope and its bounds cut at x0. A surface
            # held at x0 by that cut with a binding multiplier wants the other side: flip it and
            # solve again (at most two more passes).
            sides = [1 if u[i] > 0.0 or (u[i] == 0.0 and hi_u[i] > 0.0) else -1 for i in range(7)]
            # Warm start: the last allocation's final pass, a surface whose side changed since
            # free from x0 (pass 1's solution before the first sided allocation).
            ws = self._warm_sided
            if ws is None:
                start = (u, state)
            else:
                u_s, st_s = list(ws[1]), list(ws[2])
                for i in range(7):
                    if ws[0][i] != sides[i]:
                        u_s[i], st_s[i] = 0.0, 0
                start = (u_s, st_s)
            for n_pass in range(3):
                h, g, lo_u, hi_u, x0, demand, bs = self._problem(v, sb, look, demand, sides)
                u, binding, state = _box_qp(h, g, lo_u, hi_u, 100, start)
                real = [u[i] <= lo_r[i] + 1e-9 or u[i] >= hi_r[i] - 1e-9 for i in range(7)]
                flip = [binding[i] and not real[i] and abs(u[i]) <= 1e-9 for i in range(7)]
                if not any(flip) or n_pass == 2:
                    break
                state = list(state)
                for i in range(7):
                    if flip[i]:
                        sides[i] = -sides[i]
                        state[i] = 0  # at x0, now free to move to its other side
                start = (u, state)
            self._warm_sided = (list(sides), u, state)
            # Report only real limits as saturation.
            binding = [binding[i] and real[i] for i in range(7)]
            self.sides = tuple(sides)
        cmds = self.result.commands_deg
        flags = self.result.saturated
        for i in range(7):
            cmds[i] = x0[i] + u[i]
            flags[i] = binding[i]
        self._prev = list(cmds)
        achieved = tuple(sum(bs[r][c] * u[c] for c in range(7)) for r in range(3))
        res = tuple(demand[r] - achieved[r] for r in range(3))
        qb = self.qbar_psf
        self.demand_coeffs = demand
        self.achieved_coeffs = achieved
        self.residual_coeffs = res
        self.residual_rps2 = tuple(qb * k * z for k, z in zip(self._k, res))
        return self.result


def _chol_solve(a: list[list[float]], r: list[float]) -> list[float]:
    """Solve a x = r for a small symmetric positive-definite a (lists), Cholesky."""
    n = len(r)
    lmat = [[0.0] * n for _ in range(n)]
    for i in range(n):
        li = lmat[i]
        for j in range(i + 1):
            lj = lmat[j]
            s = a[i][j]
            for k in range(j):
                s -= li[k] * lj[k]
            if i == j:
                if not s > 0.0:
                    raise ValueError("box_qp: Hessian is not positive definite")
                li[i] = math.sqrt(s)
            else:
                li[j] = s / lj[j]
    y = [0.0] * n
    for i in range(n):
        s = r[i]
        for k in range(i):
            s -= lmat[i][k] * y[k]
        y[i] = s / lmat[i][i]
    x = [0.0] * n
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= lmat[k][i] * x[k]
        x[i] = s / lmat[i][i]
    return x


def box_qp(h, g, lo, hi, max_iter: int = 100, start=None) -> tuple[list[float], list[bool]]:
    """min u'Hu - 2 g'u subject to lo <= u <= hi (H symmetric positive definite): (u, binding) of
    :func:`_box_qp`, which says how."""
    u, binding, _ = _box_qp(h, g, lo, hi, max_iter, start)
    return u, binding


def _box_qp(h, g, lo, hi, max_iter: int = 100, start=None) -> tuple[list[float], list[bool], list[int]]:
    """min u'Hu - 2 g'u subject to lo <= u <= hi, H symmetric positive definite (small, lists).

    Primal active-set method started at the clamp of u = 0, or at ``start`` = (u0, state0) (a warm
    start: state0[i] -1/+1 holds u_i at lo_i/hi_i, 0 starts it free at u0_i clamped into the box;
    a fixed variable, lo == hi, is held whatever state0 says): solve for the free variables with the
    others held on their bounds; if the step leaves the box, move to the first bound hit and hold
    that variable there; otherwise release the held variable whose multiplier has the wrong sign
    (the largest violation first); stop when none does. Variables with lo == hi stay held.
    Returns (u, binding, state): binding[i] when u_i is on a bound with a multiplier above KKT_TOL
    (the objective would decrease by leaving the box there); state the final active set, a warm
    start for the next, similar problem.
    """
    n = len(g)
    u = [0.0] * n
    state = [0] * n  # -1 held at lo, +1 held at hi, 0 free
    fixed = [False] * n
    if start is None:  # cold: u = 0 clamped into the box, a bound it is clamped to holding it
        u0, st0 = u, [-1 if lo[i] >= 0.0 else 1 if hi[i] <= 0.0 else 0 for i in range(n)]
    else:
        u0, st0 = start
    for i in range(n):
        if hi[i] - lo[i] <= 1e-12:
            u[i], state[i], fixed[i] = lo[i], -1, True
        elif st0[i] < 0:
            u[i], state[i] = lo[i], -1
        elif st0[i] > 0:
            u[i], state[i] = hi[i], 1
        else:
            u[i] = _clamp(u0[i], lo[i], hi[i])
    for _ in range(max_iter):
        free = [i for i in range(n) if state[i] == 0]
        if free:
            held = [j for j in range(n) if state[j] != 0]
            uh = [u[j] for j in held]
            rhs = [g[i] - sum(map(mul, [h[i][j] for j in held], uh)) for i in free]
            p = _chol_solve([[h[i][j] for j in free] for i in free], rhs)
            alpha, block, side = 1.0, -1, 0
            for k, i in enumerate(free):
                d = p[k] - u[i]
                if p[k] < lo[i] and d < 0.0:
                    a = (lo[i] - u[i]) / d
                    if a < alpha:
                        alpha, block, side = a, i, -1
                elif p[k] > hi[i] and d > 0.0:
                    a = (hi[i] - u[i]) / d
                    if a < alpha:
                        alpha, block, side = a, i, 1
            if block >= 0:
                for k, i in enumerate(free):
                    u[i] += alpha * (p[k] - u[i])
                u[block] = lo[block] if side < 0 else hi[block]
                state[block] = side
                continue
            for k, i in enumerate(free):
                u[i] = p[k]
        # Multipliers of the held variables: gradient of u'Hu - 2g'u is 2(Hu - g).
        worst, release = KKT_TOL, -1
        for i in range(n):
            if state[i] == 0 or fixed[i]:
                continue
            grad = sum(map(mul, h[i], u)) - g[i]
            viol = -grad if state[i] < 0 else grad  # held at lo needs grad >= 0, at hi grad <= 0
            if viol > worst:
                worst, release = viol, i
        if release < 0:
            break
        state[release] = 0
    binding = [False] * n
    for i in range(n):
        if state[i] != 0:
            grad = sum(map(mul, h[i], u)) - g[i]
            binding[i] = (grad > KKT_TOL) if state[i] < 0 else (grad < -KKT_TOL)
    return u, binding, state
