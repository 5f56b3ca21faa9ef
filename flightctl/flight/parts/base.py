"""What the parts of a flight share: the flight context and the part protocol.

A part is one block of the flight (sensors, guidance, autopilot, allocator, environment, recorder,
streamer, progress) with its own rate. It declares

  name         its name, which other parts' ``follows`` refer to;
  needs_truth  True if it reads the full vehicle state at the steps it runs (the loop then reads
               JSBSim's whole state before them; between such steps only the height is read);
  follows      names of parts it runs with: it is due at every step at which one of them is due
               (the sensors measure for guidance and the autopilot, the allocator runs with the
               autopilot); its own return values are then ignored;
  start(ctx)   called once, in the schedule's order, after JSBSim's initial condition; returns the
               first physics step at which it is due;
  step(k)      runs at physics step k, at which it is due; returns the next step at which it is
               due (> k), or NEVER.

Parts talk through the :class:`FlightContext` (the vehicle state, the measurement, the guidance,
virtual and surface commands, the event log), never through the loop. The monitor
(:mod:`flightctl.flight.parts.monitor`) is the one part that runs after JSBSim's step, at every step.
"""

from __future__ import annotations

import sys
from typing import Protocol

NEVER = sys.maxsize
"""The step of a part that is not due again."""


class FlightContext:
    """The state one flight's parts share (one per flight; nothing global)."""

    __slots__ = ("sim", "scenario", "rate_hz", "dt_s", "k_last", "truth", "meas", "gcmd", "vcmd", "cmds",
                 "events", "telemetry_stale", "alpha_active", "alpha_imposed_deg", "initial", "send_cmds",
                 "failures")

    def __init__(self, sim, scenario, truth, initial, k_last: int):
        self.sim = sim
        self.scenario = scenario
        self.rate_hz = sim.rate_hz
        self.dt_s = sim.dt_s
        self.k_last = k_last  # the last physics step the loop reaches (timeout)
        self.truth = truth  # the vehicle state, read from JSBSim in place (flightctl.core.state)
        self.initial = initial  # the JSBSim initial condition the flight started from
        self.meas = truth  # what the flight software measures (the sensors part sets it)
        self.gcmd = None  # GuidanceCommand
        self.vcmd = None  # VirtualCommand
        self.cmds = None  # the seven surface commands, deg, in SURFACE_ORDER
        self.send_cmds = sim.set_surface_commands  # how the allocator's commands reach JSBSim (or a delay line)
        self.failures: list[tuple[int, str, float]] = []  # detected faults: (surface index, kind, value)
        self.events: list[dict] = []
        self.telemetry_stale = True  # the autopilot stepped since its internals were last recorded
        self.alpha_active = False  # the imposed angle of attack (the seed's gust) is on
        self.alpha_imposed_deg = 0.0

    def event(self, t_s: float, kind: str, text: str) -> None:
        self.events.append({"t_s": t_s, "kind": kind, "text": text})


class Part(Protocol):
    name: str
    needs_truth: bool
    follows: tuple[str, ...]

    def start(self, ctx: FlightContext) -> int: ...

    def step(self, k: int) -> int: ...
