"""The autopilot part and the allocator part that follows it: virtual commands at the autopilot's
rate, surface commands written to JSBSim then (JSBSim holds them in between), or into the command
delay line (:mod:`flightctl.flight.parts.sensors`).

The allocator part also carries the fault-detection signal (the context's ``failures``, set by
:mod:`flightctl.flight.parts.faults`) to an allocator that reconfigures (``set_failure``): before
each allocation after a detection it tells it the new failures and the surfaces' measured
positions. An allocator without ``set_failure`` (NASA's mixer) flies on unchanged; the event log
says so.
"""

from __future__ import annotations

from flightctl.flight.events import RECONFIGURED
from flightctl.flight.parts.base import NEVER, FlightContext
from flightctl.vehicle.surfaces import HELD_FAULT_KINDS, SURFACE_ORDER


class AutopilotPart:
    """Runs every ``every`` physics steps: the autopilot's actual rate is the physics rate / every."""

    name = "autopilot"
    needs_truth = False  # it reads the measurement
    follows = ()

    def __init__(self, autopilot, every: int):
        self.autopilot = autopilot
        self.every = every

    def start(self, ctx: FlightContext) -> int:
        self.ctx = ctx
        ap = self.autopilot
        self.dt_s = self.every / ctx.rate_hz
        # Bumpless start: the autopilot learns the trim deflections the flight starts with.
        if hasattr(ap, "trim_virtual_deg"):
            ap.trim_virtual_deg = ctx.initial.trim_virtual_deg
        ap.reset(ctx.meas, ctx.gcmd)
        # one step on the initial state before the first physics step (its integrators and
        # observers start from it; the allocator starts from its command)
        ctx.vcmd = ap.step(ctx.meas, ctx.gcmd, self.dt_s)
        self._step = ap.step
        return 0

    def step(self, k: int) -> int:
        ctx = self.ctx
        ctx.vcmd = self._step(ctx.meas, ctx.gcmd, self.dt_s)
        ctx.telemetry_stale = True
        return k + self.every


class AllocatorPart:
    """The virtual commands to the seven surfaces, then to JSBSim."""

    name = "allocator"
    needs_truth = False
    follows = ("autopilot",)

    def __init__(self, allocator, autopilot_every: int):
        self.allocator = allocator
        self.autopilot_every = autopilot_every
        self.conditioned = hasattr(allocator, "set_condition")  # it schedules on (Mach, alpha, qbar)

    def start(self, ctx: FlightContext) -> int:
        self.ctx = ctx
        a = self.allocator
        self._allocate = a.allocate
        self._set_cmds = ctx.send_cmds
        self.reconfigures = hasattr(a, "set_failure")
        self.n_failures = 0  # detected failures passed on so far
        self.held = False  # a failed surface is held: its measured position goes to the allocator
        if self.conditioned:
            a.reset(list(ctx.initial.surfaces_deg.get(s, 0.0) for s in SURFACE_ORDER))
            a.set_dt(self.autopilot_every / ctx.rate_hz)
            m = ctx.meas
            a.set_condition(m.mach, m.alpha_deg, m.qbar_psf)
        v = ctx.vcmd
        ctx.cmds = self._allocate(v.pitch_deg, v.roll_deg, v.yaw_deg, v.speedbrake_deg).commands_deg
        return 0

    def _reconfigure(self, k: int) -> None:
        ctx = self.ctx
        new = ctx.failures[self.n_failures:]
        self.n_failures = len(ctx.failures)
        names = ", ".join(f"{SURFACE_ORDER[i]} ({kind})" for i, kind, _ in new)
        if not self.reconfigures:
            ctx.event(k / ctx.rate_hz, RECONFIGURED, f"not reallocated: the {self.allocator.name} allocator "
                      f"does not reconfigure ({names})")
            return
        for i, kind, value in new:
            self.allocator.set_failure(i, kind, value)
            self.held = self.held or kind in HELD_FAULT_KINDS
        self._pos = ctx.sim.surface_position_getters
        ctx.event(k / ctx.rate_hz, RECONFIGURED, f"reallocated by the {self.allocator.name} allocator: {names}")

    def step(self, k: int) -> int:
        ctx = self.ctx
        if len(ctx.failures) != self.n_failures:
            self._reconfigure(k)
        if self.held:
            p = self._pos
            self.allocator.set_surface_positions((p[0](), p[1](), p[2](), p[3](), p[4](), p[5](), p[6]()))
        if self.conditioned:
            m = ctx.meas
            self.allocator.set_condition(m.mach, m.alpha_deg, m.qbar_psf)
        v = ctx.vcmd
        cmds = ctx.cmds = self._allocate(v.pitch_deg, v.roll_deg, v.yaw_deg, v.speedbrake_deg).commands_deg
        self._set_cmds(cmds)
        return NEVER
