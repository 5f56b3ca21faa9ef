"""The guidance part: TAEM and approach/landing guidance at their own rates (zero-order hold between),
the phase events and the gear command."""

from __future__ import annotations

from flightctl.flight.events import RECONFIGURED
from flightctl.flight.parts.base import FlightContext


def next_due_step(needs_update, k0: int, dt_s: float, k_max: int) -> int:
    """The first physics step after ``k0`` at which ``needs_update(k dt_s)`` holds (``k_max + 1``
    if none up to ``k_max``). Between two guidance updates ``needs_update`` is monotone in time
    (a command is due once 1/rate has passed), so a doubling then a bisection finds the step in
    a few calls instead of one call per physics step. ``k dt_s`` is the simulation's own clock
    (:attr:`flightctl.vehicle.sim.Simulation.t_s`), so the guidance sees the times it would have seen."""
    lo, span = k0, 1
    while True:
        hi = k0 + span
        if hi > k_max:
            hi = k_max + 1
            break
        if needs_update(hi * dt_s):
            break
        lo, span = hi, 2 * span
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if needs_update(mid * dt_s):
            hi = mid
        else:
            lo = mid
    return hi


class GuidancePart:
    name = "guidance"
    needs_truth = False  # it reads the measurement
    follows = ()

    def __init__(self, guidance, phase_names):
        self.guidance = guidance
        self.phase_names = phase_names

    def _next(self, k0: int) -> int:
        nu = self._needs_update
        return k0 + 1 if nu is None else next_due_step(nu, k0, self.ctx.dt_s, self.ctx.k_last)

    def start(self, ctx: FlightContext) -> int:
        self.ctx = ctx
        g = self.guidance
        self._needs_update = getattr(g, "needs_update", None)
        g.reset(ctx.meas)
        self._set_failure = getattr(g, "set_failure", None)
        self.n_failures = 0  # detected faults passed on to the guidance so far
        ctx.gcmd = g.step(ctx.meas)
        self.last_phase = ctx.gcmd.phase
        ctx.event(0.0, "phase", f"phase {self.phase_names[self.last_phase]}")
        self.gear_down = ctx.gcmd.gear_down
        ctx.sim.set_gear(self.gear_down)
        return self._next(0)

    def step(self, k: int) -> int:
        ctx = self.ctx
        if len(ctx.failures) != self.n_failures:
            new = ctx.failures[self.n_failures:]
            self.n_failures = len(ctx.failures)
            if self._set_failure is not None:
                for f in new:
                    what = self._set_failure(*f)
                    if what:
                        ctx.event(k / ctx.rate_hz, RECONFIGURED, f"guidance reconfigured: {what}")
        gcmd = ctx.gcmd = self.guidance.step(ctx.meas)
        if gcmd.phase != self.last_phase:
            ctx.event(k / ctx.rate_hz, "phase", f"phase {self.phase_names[gcmd.phase]}")
            self.last_phase = gcmd.phase
        if gcmd.gear_down != self.gear_down:
            self.gear_down = gcmd.gear_down
            ctx.sim.set_gear(self.gear_down)
        return self._next(k)
