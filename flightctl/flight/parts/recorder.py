"""The recorder part: one row of the time series every ``every`` physics steps (default: every
autopilot step), the state and commands of that step, packed as doubles straight into a
preallocated, uninitialised buffer (its pages become resident only as rows are written)."""

from __future__ import annotations

import math
import struct

import numpy as np

from flightctl.flight.parts.base import FlightContext
from flightctl.vehicle.surfaces import SURFACE_ORDER

RAD2DEG = 180.0 / math.pi

STATE_COLUMNS = (
    "t_s", "phase", "x_rwy_ft", "y_rwy_ft", "h_rwy_ft", "vx_rwy_fps", "vy_rwy_fps", "hdot_fps",
    "keas_kt", "vtas_fps", "mach", "qbar_psf", "alpha_deg", "beta_deg", "phi_deg", "theta_deg",
    "psi_deg", "psi_rwy_deg", "gamma_deg", "p_dps", "q_dps", "r_dps", "nz_g", "ny_g",
    "nz_cmd_g", "phi_cmd_deg", "r_cmd_dps", "speedbrake_cmd_deg", "gear_cmd_norm", "gear_pos_norm",
    "v_pitch_deg", "v_roll_deg", "v_yaw_deg", "v_speedbrake_deg",
    "wind_north_fps", "wind_east_fps", "wind_down_fps", "alpha_imposed_active", "alpha_imposed_deg",
)
SURFACE_COLUMNS = tuple(f"{s}_cmd_deg" for s in SURFACE_ORDER) + tuple(f"{s}_pos_deg" for s in SURFACE_ORDER)
# the guidance's TAEM energy reference and error (GuidanceCommand; NaN outside the TAEM), since 0.4.0:
# a run saved before has none, and readers treat them as optional
GUIDANCE_COLUMNS = ("energy_ref_ft", "energy_err_ft")


class RecorderPart:
    name = "recorder"
    needs_truth = True
    follows = ()

    def __init__(self, autopilot, every: int):
        self.autopilot = autopilot
        self.every = every
        self.ctl_names = tuple(f"ctl_{n}" for n in autopilot.telemetry_names)
        self.names = STATE_COLUMNS + SURFACE_COLUMNS + GUIDANCE_COLUMNS + self.ctl_names
        self.row = 0

    def start(self, ctx: FlightContext) -> int:
        self.ctx = ctx
        ncol = len(self.names)
        self.buf = np.empty((ctx.k_last // self.every + 2, ncol))
        self._pack = struct.Struct(f"{ncol}d").pack_into
        self._bytes = memoryview(self.buf).cast("B")
        self._row_bytes = 8 * ncol
        self._ctl = [0.0] * len(self.ctl_names)
        self._telemetry = self.autopilot.telemetry
        sim = ctx.sim
        self._pos = sim.surface_position_getters
        self._wind = sim.total_wind_getters
        return 0

    def step(self, k: int) -> int:
        ctx = self.ctx
        ctl = self._ctl
        if ctx.telemetry_stale:
            self._telemetry(ctl)  # internals change only when the autopilot steps
            ctx.telemetry_stale = False
        s, g, v, cm = ctx.truth, ctx.gcmd, ctx.vcmd, ctx.cmds
        pos0, pos1, pos2, pos3, pos4, pos5, pos6 = self._pos
        wind_n, wind_e, wind_d = self._wind
        self._pack(
            self._bytes, self.row * self._row_bytes,
            k / ctx.rate_hz, g.phase, s.x_rwy_ft, s.y_rwy_ft, s.h_rwy_ft, s.vx_rwy_fps, s.vy_rwy_fps,
            s.hdot_fps, s.keas_kt, s.vtas_fps, s.mach, s.qbar_psf, s.alpha_deg,
            s.beta_deg, s.phi_deg, s.theta_deg, s.psi_deg, s.psi_rwy_deg, s.gamma_deg,
            s.p_rps * RAD2DEG, s.q_rps * RAD2DEG, s.r_rps * RAD2DEG, s.nz_g, s.ny_g,
            g.nz_cmd_g, g.phi_cmd_deg, g.r_cmd_dps, g.speedbrake_cmd_deg,
            1.0 if g.gear_down else 0.0, s.gear_pos_norm,
            v.pitch_deg, v.roll_deg, v.yaw_deg, v.speedbrake_deg,
            wind_n(), wind_e(), wind_d(), 1.0 if ctx.alpha_active else 0.0, ctx.alpha_imposed_deg,
            cm[0], cm[1], cm[2], cm[3], cm[4], cm[5], cm[6], pos0(), pos1(), pos2(), pos3(), pos4(), pos5(), pos6(),
            g.energy_ref_ft, g.energy_err_ft, *ctl,
        )
        self.row += 1
        return k + self.every

    def columns(self) -> dict[str, np.ndarray]:
        """The recorded rows as one array per column (copies; the buffer is released)."""
        del self._bytes
        buf = self.buf[:self.row]
        out = {n: buf[:, j].copy() for j, n in enumerate(self.names)}
        self.buf = buf
        return out


class StreamerPart:
    """Pushes the rows recorded since its last push to a live streamer (Rerun), every ``rows`` rows."""

    name = "streamer"
    needs_truth = False
    follows = ()

    def __init__(self, streamer, recorder: RecorderPart, rows: int):
        self.streamer = streamer
        self.recorder = recorder
        self.rows = rows
        self.pushed = 0

    def start(self, ctx: FlightContext) -> int:
        self.every = self.rows * self.recorder.every
        # the recorder's row count reaches a multiple of ``rows`` at this step (it runs first)
        return (self.rows - 1) * self.recorder.every

    def _push(self, a: int, b: int) -> None:
        """Rows a..b-1: one 2-D block if the streamer takes one, else a dict of columns."""
        rec = self.recorder
        if hasattr(self.streamer, "push_block"):
            self.streamer.push_block(rec.buf[a:b], rec.names)
        else:
            self.streamer.push({n: rec.buf[a:b, j] for j, n in enumerate(rec.names)})
        self.pushed = b

    def step(self, k: int) -> int:
        row = self.recorder.row
        if row - self.pushed >= self.rows:
            self._push(row - self.rows, row)
        return k + self.every

    def finish(self) -> None:
        """The rows not yet pushed (after the last step)."""
        row = self.recorder.row
        if row > self.pushed:
            self._push(self.pushed, row)


class ProgressPart:
    """Calls ``progress(t_s)`` every ``every`` physics steps (a progress bar's hook)."""

    name = "progress"
    needs_truth = False
    follows = ()

    def __init__(self, progress, every: int = 1200):
        self.progress = progress
        self.every = every

    def start(self, ctx: FlightContext) -> int:
        self.rate_hz = ctx.rate_hz
        return self.every

    def step(self, k: int) -> int:
        self.progress(k / self.rate_hz)
        return k + self.every
