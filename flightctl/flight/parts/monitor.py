"""The monitor part: the events monitor after every physics step, and the end of the flight.

It runs at every physics step, after JSBSim's. Where the loop has read the full state it updates the
monitor with it (divergence at those steps), with the contact flags once the CG is within reach of
a contact point; between them it reads only the geodetic height, and the contact flags once the CG
is that low, so touchdown and crash are found at their exact physics step. It ends the flight on a
crash or divergence, or ``rollout_s`` after the main-gear touchdown.
"""

from __future__ import annotations

from flightctl.flight.events import GROUND_PROXIMITY_FT, LANDED, RUNNING, EventMonitor
from flightctl.flight.parts.base import FlightContext

CONTACT_MARGIN_FT = 5.0  # contact flags read below (farthest contact point from the CG + this)
NO_CONTACT = (False, False, False)


class MonitorPart:
    name = "monitor"

    def __init__(self, monitor: EventMonitor | None = None):
        self.monitor = monitor if monitor is not None else EventMonitor()
        self.t_touchdown_s: float | None = None

    def start(self, ctx: FlightContext) -> None:
        self.ctx = ctx
        sim = ctx.sim
        # Ground contact can only happen with the CG within reach of a contact point; below this
        # height every physics step reads the contact flags (5 ft above the reach covers the one
        # step between JSBSim's ground reactions and its integration at any plausible sink rate).
        self.h_contact_ft = max(sim.contact_reach_ft + CONTACT_MARGIN_FT, GROUND_PROXIMITY_FT)
        # Between full reads the contact gate uses the geodetic height above the runway's elevation
        # (a plain read; JSBSim's height above the terrain queries the terrain, 5 times the cost):
        # it differs from h_agl by < 0.5 ft anywhere on the approach, 1e-4 ft near the runway, so 1 ft
        # of slack keeps the gate conservative.
        self.h_gate_sl_ft = self.h_contact_ft + 1.0 + sim.runway.elevation_ft
        self._get_h_sl, self._get_h, self._contacts = sim.get_h_sl, sim.get_h_agl, sim.contacts
        self._read_state, self._update = sim.read_state, self.monitor.update
        self._monitor = self.monitor
        self.rollout_s = ctx.scenario.sim.rollout_s

    @property
    def status(self) -> str:
        return self.monitor.status

    def step(self, k: int, fresh: bool) -> bool:
        """After JSBSim's step k; ``fresh``: the loop has just read the full state. True ends the flight."""
        truth = self.ctx.truth
        if fresh:
            self._update(truth, *(self._contacts() if truth.h_rwy_ft < self.h_contact_ft else NO_CONTACT))
        elif self._get_h_sl() < self.h_gate_sl_ft:
            h = self._get_h()
            if h < self.h_contact_ft:
                c = self._contacts()
                if c[0] or c[1] or c[2] or h < GROUND_PROXIMITY_FT:
                    self._read_state(truth)
                    self._update(truth, *c)
        status = self._monitor.status
        if status == RUNNING:
            return False
        if status == LANDED:
            if self.t_touchdown_s is None:
                td = self._monitor.touchdown
                self.t_touchdown_s = td.t_s
                self.ctx.event(td.t_s, "touchdown", f"touchdown {td.sink_rate_fps:.2f} ft/s, {td.keas_kt:.1f} KEAS, "
                               f"x {td.x_rwy_ft:.0f} ft, y {td.y_rwy_ft:.1f} ft")
            return self.ctx.sim.t_s - self.t_touchdown_s >= self.rollout_s
        return True  # crashed or diverged

