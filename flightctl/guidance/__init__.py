"""TAEM and approach/landing guidance for the HL-20 (pure computation: no jsbsim, no I/O).

How the flight loop calls it
----------------------------
    g = Guidance()
    g.reset(state)                 # at the TAEM interface
    every simulation frame:
        cmd = g.step(state)        # returns a GuidanceCommand
Guidance runs at its own, phase-dependent rate (``rate_hz``: 2 Hz in TAEM, 10 Hz in approach and
landing).  ``step`` may be called every frame: when ``needs_update(state.t_s)`` is False it returns
the held command (zero-order hold) unchanged; otherwise it computes a new one.  A caller that
prefers to schedule itself calls ``step`` only when ``needs_update`` is True - the result is the
same.  All internal rate limits and integrators use dt from successive update times (state.t_s).
The command object returned is owned by the guidance and reused (no allocation per step).

Phases (GuidanceCommand.phase indexes PHASE_NAMES):
  0 S_TURN, 1 ACQUISITION, 2 HEADING_ALIGNMENT, 3 PREFINAL      (TAEM, 2 Hz)
  4 OUTER_GLIDESLOPE, 5 PREFLARE, 6 INNER_GLIDESLOPE, 7 FINAL_FLARE, 8 ROLLOUT  (A/L, 10 Hz)
"""

from __future__ import annotations

import math
from dataclasses import replace

from flightctl.guidance import profiles
from flightctl.guidance.autoland import AutolandGuidance
from flightctl.guidance.taem import PH_PREFINAL, TaemGuidance
from flightctl.guidance.wind_estimate import WindEstimator
from flightctl.core.state import GuidanceCommand, VehicleState
from flightctl.vehicle.surfaces import HELD_FAULT_KINDS, LIMITS_DEG, SURFACE_ORDER

_BODY_FLAPS = tuple(i for i, name in enumerate(SURFACE_ORDER) if name.endswith("body_flap"))

PHASE_NAMES = [
    "S_TURN",
    "ACQUISITION",
    "HEADING_ALIGNMENT",
    "PREFINAL",
    "OUTER_GLIDESLOPE",
    "PREFLARE",
    "INNER_GLIDESLOPE",
    "FINAL_FLARE",
    "ROLLOUT",
]
TAEM_RATE_HZ = 2.0
AL_RATE_HZ = 10.0
_AL_FIRST_PHASE = 4

__all__ = ["PHASE_NAMES", "Guidance", "TAEM_RATE_HZ", "AL_RATE_HZ", "profiles"]


class Guidance:
    """TAEM + autoland guidance.  reset(state) then step(state) -> GuidanceCommand."""

    def __init__(self, hac_side: int | None = None, taem_rate_hz: float = TAEM_RATE_HZ,
                 al_rate_hz: float = AL_RATE_HZ):
        if hac_side not in (None, 1, -1):
            raise ValueError(f"Guidance: hac_side={hac_side!r} not in (None, +1 right, -1 left)")
        if not (0.1 <= taem_rate_hz <= 100.0 and 0.1 <= al_rate_hz <= 100.0):
            raise ValueError("Guidance: rates must lie in [0.1, 100] Hz")
        self.wind = WindEstimator(profiles.WIND_TAU_S)
        self.taem = TaemGuidance(side=hac_side, wind=self.wind)
        self.al = AutolandGuidance(wind=self.wind)
        self.taem_rate_hz = taem_rate_hz
        self.al_rate_hz = al_rate_hz
        self.cmd = GuidanceCommand()
        self.t_last = None
        self.phase = 1

    @property
    def rate_hz(self) -> float:
        """Update rate of the current phase."""
        return self.al_rate_hz if self.phase >= _AL_FIRST_PHASE else self.taem_rate_hz

    def reset(self, state: VehicleState | None = None) -> None:
        self.taem.reset()
        self.al.reset()
        self.wind.reset()
        self.cmd = GuidanceCommand(nz_cmd_g=1.0, phase=1)
        self.t_last = None
        self.phase = 1
        if state is not None:
            self.taem.side = self.taem.forced_side or self.taem.choose_side(state)
            # the gear is never retracted: a flight that starts with it down keeps it down
            self.al.gear_down = state.gear_pos_norm > 0.5
            # a flight that starts on the approach (inside the A/L windows) starts in A/L
            if self._al_ready(state):
                self.phase = _AL_FIRST_PHASE

    def set_failure(self, index: int, kind: str, value: float) -> str | None:
        """A detected actuator fault (the flight software's detection signal, as the constrained
        allocator gets it: surface ``index`` in SURFACE_ORDER, ``kind``, the kind's value). A body
        flap held (jam, hardover, float) JAM_STEEP_DEG or more from flush, detected before the
        heading alignment, puts the TAEM in its fault mode (TaemGuidance.fault_mode) and the
        approach on GAMMA_OGS_JAM_DEG through the same aim point; anything else changes nothing.
        Returns what was done (for the event log), or None."""
        if index not in _BODY_FLAPS or kind not in HELD_FAULT_KINDS:
            return None
        lo, hi = LIMITS_DEG[index]
        pos = value if kind == "jam" else (hi if value > 0 else lo) if kind == "hardover" else 0.0
        if abs(pos) < profiles.JAM_STEEP_DEG or self.phase >= _AL_FIRST_PHASE:
            return None
        gam = profiles.GAMMA_OGS_JAM_DEG
        if not self.taem.fault_mode(gam):
            return None
        self.al.geom = replace(self.al.geom, gamma_ogs_deg=gam)
        return (f"{SURFACE_ORDER[index]} held at {pos:+.1f} deg: HAC exit at {self.taem.x_exit:.0f} ft, "
                f"the {self.taem.drtg_ft:.0f} ft of track it saves kept as energy, {gam:g}-deg outer glideslope")

    def needs_update(self, t_s: float) -> bool:
        """True when a new command is due at time t_s (1/rate_hz after the last update)."""
        return self.t_last is None or t_s >= self.t_last + 1.0 / self.rate_hz - 1e-6

    @property
    def hac_side(self) -> int:
        return self.taem.side

    def _al_ready(self, s: VehicleState) -> bool:
        g = self.al.geom
        if s.h_rwy_ft < profiles.H_AL_FORCE_FT:
            return True
        if s.h_rwy_ft > profiles.H_AL_MAX_FT:
            return False
        dh = s.h_rwy_ft - g.ogs_height_ft(s.x_rwy_ft - self.al.dx_aim_ft)
        dgam = s.gamma_deg + g.gamma_ogs_deg
        return (abs(s.y_rwy_ft) < profiles.Y_AL_WINDOW_FT and abs(dh) < profiles.H_AL_WINDOW_FT
                and abs(dgam) < profiles.GAMMA_AL_WINDOW_DEG)

    def step(self, state: VehicleState) -> GuidanceCommand:
        if not self.needs_update(state.t_s):
            return self.cmd
        t_prev = self.t_last
        self.t_last = state.t_s
        self.wind.update(state)
        c = self.cmd
        if self.phase < _AL_FIRST_PHASE:
            nz, phi, sb, ph = self.taem.step(state)
            self.al.wind_allowance(state.h_rwy_ft)
            if state.h_rwy_ft < profiles.H_GEAR_FT:
                self.al.gear_down = True  # low in TAEM (a vehicle that never reached the approach): gear down all the same
            if ph == PH_PREFINAL and self._al_ready(state):
                self.phase = _AL_FIRST_PHASE
                gear, dx, dv = self.al.gear_down, self.al.dx_aim_ft, self.al.dv_kt
                self.al.reset()
                self.al.gear_down, self.al.dx_aim_ft, self.al.dv_kt = gear, dx, dv
                if self.taem.gamma_final_deg is None:  # (the fault mode's glideslope stays)
                    # a headwind steepens the outer glideslope over the ground (profiles)
                    gam = profiles.ogs_gamma_for_headwind_deg(self.wind.headwind_kt)
                    if gam != self.al.geom.gamma_ogs_deg:
                        self.al.geom = replace(self.al.geom, gamma_ogs_deg=gam)
                self.al.sb_cmd = sb
                self.al.t_prev = t_prev  # rate limits continue across the handover
                self.al.dnz = nz - math.cos(math.radians(state.gamma_deg)) / max(
                    math.cos(math.radians(state.phi_deg)), 0.5)
            else:
                self.phase = ph
                c.nz_cmd_g, c.phi_cmd_deg, c.speedbrake_cmd_deg = nz, phi, sb
                c.gear_down, c.r_cmd_dps, c.phase = self.al.gear_down, 0.0, ph
                c.energy_ref_ft, c.energy_err_ft = self.taem.e_ref_ft, self.taem.e_err_ft
                return c
        nz, phi, sb, gear, ph = self.al.step(state)
        self.phase = ph
        c.nz_cmd_g, c.phi_cmd_deg, c.speedbrake_cmd_deg = nz, phi, sb
        c.gear_down, c.r_cmd_dps, c.phase = gear, 0.0, ph
        c.energy_ref_ft = c.energy_err_ft = math.nan  # the TAEM's energy reference is not flown in A/L
        return c
