"""The sensors part: what guidance and the autopilots measure, taken at the steps they run; and the
two transport delays (measurements, commands) as delay lines of whole physics steps.

With the scenario's ``[sensors]`` at ``ideal`` (the default) the measurement is the true state
itself and neither delay line is scheduled: the flight is the one it always was. Otherwise:
  sensor delay   (measurement delay of N >= 1 steps) runs at every physics step and copies the true
                 state into a preallocated ring of N + 1 states; the sensors at step k read the
                 state of step k - N (the initial state before step N);
  sensors        the sensor model (:class:`flightctl.flight.sensors_model.SensorModel`) on that state;
  command delay  (command delay of N >= 1 steps) takes the allocator's commands of step k into a ring
                 and writes them to JSBSim at step k + N (JSBSim holds the previous ones meanwhile).
"""

from __future__ import annotations

from dataclasses import fields

from flightctl.core.state import VehicleState
from flightctl.flight.parts.base import NEVER, FlightContext
from flightctl.flight.sensors_model import SensorModel, is_ideal, steps_of_ms

_STATE_FIELDS = tuple(f.name for f in fields(VehicleState))


class TruthSensors:
    """Ideal sensors: the measured state is the true state itself (no copy; guidance and autopilots
    treat it as read-only). A sensor model returns its own VehicleState from ``measure``."""

    def measure(self, truth: VehicleState, k: int) -> VehicleState:
        return truth


class SensorDelayPart:
    """The true state of the last N + 1 physics steps, for a measurement delay of N >= 1 steps."""

    name = "sensor_delay"
    needs_truth = True
    follows = ()

    def __init__(self, steps: int):
        if steps < 1:
            raise ValueError(f"SensorDelayPart: steps = {steps} is out of range [1, inf)")
        self.steps = steps
        self.ring = [VehicleState() for _ in range(steps + 1)]

    def _copy(self, src: VehicleState, dst: VehicleState) -> None:
        for f in _STATE_FIELDS:
            setattr(dst, f, getattr(src, f))

    def start(self, ctx: FlightContext) -> int:
        self.ctx = ctx
        for slot in self.ring:  # before step N the sensors see the initial state
            self._copy(ctx.truth, slot)
        return 0

    def step(self, k: int) -> int:
        self._copy(self.ctx.truth, self.ring[k % len(self.ring)])
        return k + 1

    def state(self, k: int) -> VehicleState:
        """The true state of step k - N."""
        return self.ring[(k - self.steps) % len(self.ring)]


class SensorsPart:
    name = "sensors"
    needs_truth = True
    follows = ("guidance", "autopilot")

    def __init__(self, model=None, delay: SensorDelayPart | None = None):
        self.model = model if model is not None else TruthSensors()
        self.delay = delay

    def start(self, ctx: FlightContext) -> int:
        self.ctx = ctx
        self._measure = self.model.measure
        self._source = self.delay.state if self.delay is not None else None
        self.step(0)
        return 0

    def step(self, k: int) -> int:
        ctx = self.ctx
        ctx.meas = self._measure(ctx.truth if self._source is None else self._source(k), k)
        return NEVER


class CommandDelayPart:
    """The allocator's commands reach JSBSim ``steps`` physics steps after they are computed. The
    allocator runs every ``every`` steps from step 0, so the commands are due at steps
    ``steps + j every``; a ring holds those not yet sent."""

    name = "command_delay"
    needs_truth = False
    follows = ()

    def __init__(self, steps: int, every: int):
        if steps < 1 or every < 1:
            raise ValueError(f"CommandDelayPart: steps = {steps}, every = {every}; both in [1, inf)")
        self.steps, self.every = steps, every
        self.ring = [[0.0] * 7 for _ in range(steps // every + 2)]
        self.pushed = self.sent = 0

    def push(self, cmds) -> None:
        self.ring[self.pushed % len(self.ring)][:] = cmds
        self.pushed += 1

    def start(self, ctx: FlightContext) -> int:
        self._send = ctx.sim.set_surface_commands
        ctx.send_cmds = self.push  # the allocator's commands go into the delay line
        return self.steps

    def step(self, k: int) -> int:
        if self.sent < self.pushed:
            self._send(self.ring[self.sent % len(self.ring)])
            self.sent += 1
        return k + self.every


def sensor_parts(scenario, rate_hz: float, autopilot_every: int) -> list:
    """The parts of the scenario's sensors, in schedule order: [SensorsPart] when ideal; with a
    model, the delay lines it asks for."""
    values = scenario.sensors.values()
    if is_ideal(values):
        return [SensorsPart()]
    parts = []
    n_cmd = steps_of_ms(values["command_delay_ms"], rate_hz)
    if n_cmd > 0:
        parts.append(CommandDelayPart(n_cmd, autopilot_every))
    n_meas = steps_of_ms(values["measurement_delay_ms"], rate_hz)
    delay = SensorDelayPart(n_meas) if n_meas > 0 else None
    if delay is not None:
        parts.append(delay)
    parts.append(SensorsPart(SensorModel(values, scenario.seed, 1.0 / rate_hz), delay))
    return parts
