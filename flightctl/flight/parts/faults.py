"""The faults part: the scenario's ``[[faults]]`` written into JSBSim's fault properties at their
time (aircraft/hl20/README.md: JSBSim's flight controls fly them), and the fault-detection signal
``detect_delay_s`` later.

A fault at ``t_s`` acts from the first physics step at or after ``t_s``; it is an event (``fault``).
Its detection, at the first step at or after ``t_s + detect_delay_s``, is an event
(``fault_detected``) and appends ``(surface index, kind, value)`` to the context's ``failures``,
which the allocator part passes to an allocator that reconfigures
(:meth:`flightctl.control.allocation.constrained.ConstrainedAllocator.set_failure`). A fault
without ``detect_delay_s`` is never detected: the flight software flies on as if nothing happened.
"""

from __future__ import annotations

import math

from flightctl.flight.events import FAULT, FAULT_DETECTED
from flightctl.flight.parts.base import NEVER, FlightContext
from flightctl.vehicle.surfaces import SURFACE_ORDER

# kind -> the Simulation catalog keys it writes, as (key suffix, value from the fault's value)
_WRITES = {
    "jam": (("jam", lambda v: v), ("jam_active", lambda v: 1.0)),
    "hardover": (("hardover", lambda v: v),),
    "float": (("float_active", lambda v: 1.0),),
    "loss_of_effectiveness": (("effectiveness", lambda v: v),),
    "rate_limit": (("rate_limit", lambda v: v),),
}


def first_step_at(t_s: float, rate_hz: float) -> int:
    """The first physics step k with k / rate_hz >= t_s (to the clock's rounding)."""
    return max(0, int(math.ceil(t_s * rate_hz - 1e-9)))


class FaultsPart:
    name = "faults"
    needs_truth = False
    follows = ()

    def __init__(self, faults):
        self.faults = tuple(faults)

    def start(self, ctx: FlightContext) -> int:
        self.ctx = ctx
        rate = ctx.rate_hz
        todo = []
        for i, f in enumerate(self.faults):
            todo.append((first_step_at(f.t_s, rate), i, 0, f))
            if f.detect_delay_s is not None:
                todo.append((first_step_at(f.t_s + f.detect_delay_s, rate), i, 1, f))
        self.todo = sorted(todo, key=lambda a: a[:3])  # by step; a fault before its detection
        return self.todo[0][0] if self.todo else NEVER

    def step(self, k: int) -> int:
        ctx = self.ctx
        t = k / ctx.rate_hz
        while self.todo and self.todo[0][0] <= k:
            _, _, detect, f = self.todo.pop(0)
            if detect:
                for s in f.surfaces:
                    ctx.failures.append((SURFACE_ORDER.index(s), f.kind, f.value(s)))
                ctx.event(t, FAULT_DETECTED, f"fault detected ({f.detect_delay_s:g} s after it): {f.describe()}")
            else:
                for s in f.surfaces:
                    v = f.value(s)
                    for key, of in _WRITES[f.kind]:
                        ctx.sim.set(f"{s}_{key}", of(v))
                ctx.event(t, FAULT, f"fault: {f.describe()}")
        return self.todo[0][0] if self.todo else NEVER
