"""Scripted guidance: a fixed command history instead of the TAEM and autoland laws (pure computation).

It stands in for :class:`flightctl.guidance.Guidance` in the flight loop where every autopilot must
see exactly the same commands whatever it does (the handling maneuvers of
:mod:`flightctl.analysis.maneuvers`): the commands depend on time only, never on the state.

The command starts from the base values given at construction (``nz_base_g``: the load factor of
the trimmed glide, cos(gamma)) and changes at the times of the ``steps`` list, each
``(t_s, channel, value)`` with channel ``"nz_g"`` (an increment on the base load factor),
``"phi_deg"`` or ``"r_dps"``; a later step of a channel replaces the earlier one.
"""

from __future__ import annotations

from flightctl.core.state import GuidanceCommand, VehicleState

CHANNELS = ("nz_g", "phi_deg", "r_dps")


class ScriptedGuidance:
    def __init__(self, steps=(), nz_base_g: float = 1.0, speedbrake_deg: float = 0.0, gear_down: bool = False,
                 rate_hz: float = 60.0, phase: int = 4):
        steps = tuple((float(t), str(ch), float(v)) for t, ch, v in steps)
        for t, ch, _ in steps:
            if ch not in CHANNELS:
                raise ValueError(f"ScriptedGuidance: channel {ch!r} is not one of {', '.join(CHANNELS)}")
            if not t >= 0.0:
                raise ValueError(f"ScriptedGuidance: step time {t} must be >= 0 s")
        if not 0.1 <= rate_hz <= 1000.0:
            raise ValueError(f"ScriptedGuidance: rate_hz = {rate_hz} is out of range [0.1, 1000]")
        self.steps = tuple(sorted(steps, key=lambda s: s[0]))
        self.nz_base_g = float(nz_base_g)
        self.speedbrake_deg = float(speedbrake_deg)
        self.gear_down = bool(gear_down)
        self.rate_hz = float(rate_hz)
        self.phase = int(phase)
        self.cmd = GuidanceCommand()
        self.t_last: float | None = None

    def command_at(self, t_s: float) -> tuple[float, float, float]:
        """(nz_cmd_g, phi_cmd_deg, r_cmd_dps) at time t_s."""
        dnz = phi = r = 0.0
        for t, ch, v in self.steps:
            if t > t_s + 1e-9:
                break
            if ch == "nz_g":
                dnz = v
            elif ch == "phi_deg":
                phi = v
            else:
                r = v
        return self.nz_base_g + dnz, phi, r

    def reset(self, state: VehicleState | None = None) -> None:
        self.t_last = None

    def needs_update(self, t_s: float) -> bool:
        return self.t_last is None or t_s >= self.t_last + 1.0 / self.rate_hz - 1e-6

    def step(self, state: VehicleState) -> GuidanceCommand:
        if not self.needs_update(state.t_s):
            return self.cmd
        self.t_last = state.t_s
        c = self.cmd
        c.nz_cmd_g, c.phi_cmd_deg, c.r_cmd_dps = self.command_at(state.t_s)
        c.speedbrake_cmd_deg, c.gear_down, c.phase = self.speedbrake_deg, self.gear_down, self.phase
        return c
