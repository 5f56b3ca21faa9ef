"""Flight events and end-of-run statuses (pure computation).

The monitor is fed the vehicle state and the contact flags after a physics step.
The flight loop feeds it at every step at which ground contact is possible (some
contact flag set, or the CG lower than the farthest contact point reaches, which
includes ``GROUND_PROXIMITY_FT``), so touchdown and crash are found at their exact
step, and at the recording rate otherwise (divergence). It reports:
  * touchdown: the first main-gear contact, with the sink rate, airspeed,
    position, attitude and heading error at that instant;
  * crashed: ground contact of anything but the gear (a structure point, or the
    nose gear before the mains), a sink rate at main-gear contact beyond
    ``crash_sink_rate_fps``, or the CG below the runway surface;
  * diverged: a non-finite state, or the state far outside the aerodynamic data's
    envelope (alpha, sideslip, Mach, body rates beyond the stated bounds).
The flight loop ends the run with the status instead of raising.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from flightctl.core.state import VehicleState

LANDED, CRASHED, DIVERGED, TIMEOUT, RUNNING = "landed", "crashed", "diverged", "timeout", "running"
# event kinds of an actuator fault (flightctl.flight.parts.faults): it occurs, the flight software
# detects it, the allocator reallocates (or cannot)
FAULT, FAULT_DETECTED, RECONFIGURED = "fault", "fault_detected", "reconfigured"
FAULT_EVENT_KINDS = (FAULT, FAULT_DETECTED, RECONFIGURED)
GROUND_PROXIMITY_FT = 3.0  # CG height below which a flight with the gear not down has crashed


@dataclass(frozen=True)
class EnvelopeLimits:
    """Bounds beyond which a run has diverged. NASA's data cover alpha -2 to 30 deg
    (limited per Mach), Mach 0.3-4.0; 'badly' outside means these margins."""

    alpha_min_deg: float = -15.0
    alpha_max_deg: float = 45.0
    beta_max_deg: float = 25.0
    mach_max: float = 4.5
    rate_max_rps: float = 3.0
    crash_sink_rate_fps: float = 12.0  # about 1.25 x the Shuttle main-gear design limit (9.6 ft/s)


@dataclass
class Touchdown:
    t_s: float
    sink_rate_fps: float
    keas_kt: float
    x_rwy_ft: float
    y_rwy_ft: float
    phi_deg: float
    theta_deg: float
    alpha_deg: float
    beta_deg: float
    heading_error_deg: float
    vground_fps: float

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class EventMonitor:
    limits: EnvelopeLimits = field(default_factory=EnvelopeLimits)
    status: str = RUNNING
    reason: str = ""
    touchdown: Touchdown | None = None
    t_end_s: float | None = None

    def reset(self) -> None:
        self.status, self.reason, self.touchdown, self.t_end_s = RUNNING, "", None, None

    def _end(self, status: str, reason: str, t_s: float) -> str:
        self.status, self.reason, self.t_end_s = status, reason, t_s
        return status

    def update(self, st: VehicleState, main_contact: bool, nose_contact: bool, structure_contact: bool) -> str:
        """Returns the status after this step (RUNNING while the flight goes on)."""
        if self.status not in (RUNNING, LANDED):
            return self.status
        lim = self.limits
        # one sum: NaN or inf in any term makes it non-finite
        total = (st.x_rwy_ft + st.y_rwy_ft + st.h_rwy_ft + st.alpha_deg + st.beta_deg + st.phi_deg + st.theta_deg
                 + st.p_rps + st.q_rps + st.r_rps + st.vtas_fps + st.nz_g)
        if not math.isfinite(total):
            return self._end(DIVERGED, "non-finite state", st.t_s)
        if structure_contact:
            return self._end(CRASHED, "ground contact of the airframe (not the gear)", st.t_s)
        if st.h_rwy_ft < -2.0:
            return self._end(CRASHED, f"CG {st.h_rwy_ft:.1f} ft below the runway surface", st.t_s)
        if self.touchdown is None:
            if nose_contact and not main_contact:
                return self._end(CRASHED, "nose gear touched the runway before the main gear", st.t_s)
            if main_contact:
                td = Touchdown(
                    t_s=st.t_s,
                    sink_rate_fps=-st.hdot_fps,
                    keas_kt=st.keas_kt,
                    x_rwy_ft=st.x_rwy_ft,
                    y_rwy_ft=st.y_rwy_ft,
                    phi_deg=st.phi_deg,
                    theta_deg=st.theta_deg,
                    alpha_deg=st.alpha_deg,
                    beta_deg=st.beta_deg,
                    heading_error_deg=st.psi_rwy_deg,
                    vground_fps=st.vground_fps,
                )
                self.touchdown = td
                if td.sink_rate_fps > lim.crash_sink_rate_fps:
                    return self._end(CRASHED, f"main-gear contact at {td.sink_rate_fps:.1f} ft/s sink rate", st.t_s)
                self.status = LANDED
                return LANDED
            if st.gear_pos_norm < 0.99 and st.h_rwy_ft < GROUND_PROXIMITY_FT:
                return self._end(CRASHED, f"ground contact with the gear not down, x {st.x_rwy_ft:.0f} ft from the threshold", st.t_s)
            # in the envelope (the state is finite here, so one comparison chain decides)
            rm = lim.rate_max_rps
            if (lim.alpha_min_deg <= st.alpha_deg <= lim.alpha_max_deg and abs(st.beta_deg) <= lim.beta_max_deg
                    and not st.mach > lim.mach_max and abs(st.p_rps) <= rm and abs(st.q_rps) <= rm and abs(st.r_rps) <= rm):
                return self.status
            if not lim.alpha_min_deg <= st.alpha_deg <= lim.alpha_max_deg:
                return self._end(DIVERGED, f"alpha {st.alpha_deg:.1f} deg outside [{lim.alpha_min_deg}, {lim.alpha_max_deg}]", st.t_s)
            if abs(st.beta_deg) > lim.beta_max_deg:
                return self._end(DIVERGED, f"sideslip {st.beta_deg:.1f} deg beyond {lim.beta_max_deg}", st.t_s)
            if st.mach > lim.mach_max:
                return self._end(DIVERGED, f"Mach {st.mach:.2f} beyond {lim.mach_max}", st.t_s)
            return self._end(DIVERGED, f"body rate beyond {lim.rate_max_rps} rad/s", st.t_s)
        return self.status
