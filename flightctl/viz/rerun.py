"""Rerun visualisation of flights: whole-run logging, live streaming while flying, replay.

Reads results, never drives a simulation (a visualizer reads what ran). Everything is
logged in columns (``send_columns`` on the ``flight_time`` timeline, a duration in
seconds equal to ``t_s``); only static geometry and blueprints use ``log``.

World frame (3D views)
----------------------
Runway-fixed, feet, right-handed **x forward / y left / z up** (``rr.ViewCoordinates.FLU``
logged static on ``/``):  world = (x_rwy_ft, -y_rwy_ft, h_rwy_ft).  The runway frame of
:mod:`flightctl.core.state` (x along the runway, y right, h up) is left-handed, so its y is negated.
The vehicle mesh is modelled in body axes x forward / y left / z up (the NASA body frame
x fwd / y right / z down turned 180 deg about x); its rotation world <- mesh is
``Rz(-psi_rwy) Ry(-theta) Rx(phi)``.  Wind (NED, direction the air moves to) is turned
into runway axes with the runway's true heading (meridian convergence neglected).

Entity paths (``<name>`` is the run name, e.g. ``smc``; the full table: docs/rerun.md)
-------------------------------------------------------------------------------------
  /                                   ViewCoordinates FLU (static); /key the plot tabs' key
  /scene/runway/{surface,markings,edges,centreline}, /scene/approach/{ogs,igs,aim_points,hac_right,hac_left}
  /scene/labels                       Points3D labels of the overview (static)
  /limits/<key>                       Scalars (lower, upper): surface, speedbrake and virtual limits
  /runs/<name>/vehicle                Transform3D columns (translation); /attitude (quaternion xyzw)
  /runs/<name>/vehicle/attitude/body  Mesh3D (static), true scale; /marker, MARKER_SCALE times (overview)
  /runs/<name>/vehicle/wind           Arrows3D columns (decimated, default 5 Hz); /tag the overview's name
  /runs/<name>/trail                  LineStrips3D (static, whole path, decimated)
  /runs/<name>/touchdown              pin and label at the touchdown, logged at its time
  /runs/<name>/ts/<group>             Scalars columns, one entity per group of RunResult columns,
                                      one instance per column (order: ``group_columns``)
  /runs/<name>/derived/energy         Scalars (energy_ft, energy_ref_ft), 4 Hz
  /runs/<name>/events                 TextLog columns (phase, gust, touchdown, status)
``timeseries_entity(name, column)`` gives the entity of a column's group and
``timeseries_instance(name, column, columns)`` (entity, instance index); groups in ``column_group``.
"""

from __future__ import annotations

import functools
import math
import os
import re
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterable, Mapping, Sequence
from urllib.parse import quote, urlparse

import numpy as np

from flightctl.guidance import profiles as _pr
from flightctl.flight.results import RunResult
from flightctl.core.runway import RUNWAYS, Runway

if TYPE_CHECKING:  # rerun is imported lazily (0.5 s): the CLI builds its parser without it
    import rerun as rr

TIMELINE = "flight_time"
TIMELINE_TOUCHDOWN = "time_to_touchdown"  # t_s - t_touchdown (replay --align touchdown)
APPLICATION_ID = "flightctl"
from flightctl.viz import DEFAULT_CONNECT_URL  # noqa: E402
SINKS = ("spawn", "connect", "save", "serve")

from flightctl.vehicle.surfaces import SURFACE_ORDER as SURFACES  # noqa: E402  (the seven surfaces, defined once)
from flightctl.vehicle.surfaces import LIMITS_DEG as _NASA_LIMITS  # noqa: E402
from flightctl.control.smc_autopilot import VIRTUAL_LIMIT_DEG  # noqa: E402  (both autopilots' +/-30 deg)

_SURF_LIMITS = dict(zip(SURFACES, _NASA_LIMITS))

def _surface_pairs() -> dict[str, tuple[str, ...]]:
    """``surfaces/<group>`` -> its surfaces: the left and right flaps of a kind together, the rudder alone."""
    out: dict[str, list[str]] = {}
    for s in SURFACES:
        out.setdefault(f"surfaces/{s.removeprefix('left_').removeprefix('right_')}s" if s != "rudder" else "surfaces/rudder",
                       []).append(s)
    return {g: tuple(m) for g, m in out.items()}


SURFACE_GROUPS = _surface_pairs()
"""``surfaces/wing_flaps``, ``surfaces/upper_body_flaps``, ``surfaces/lower_body_flaps``, ``surfaces/rudder``."""

# group -> columns, in plotting order (commanded first). Columns not listed: see column_group().
# One unit per group: a group is what one plot of the blueprint draws for one run.
_GROUPS: dict[str, tuple[str, ...]] = {
    "nz": ("nz_cmd_g", "nz_g"),
    "roll": ("phi_cmd_deg", "phi_deg"),
    "yaw_rate": ("r_cmd_dps", "r_dps"),
    "aero_angles": ("alpha_deg", "beta_deg"),
    "keas": ("keas_kt",),
    "qbar": ("qbar_psf",),
    "mach": ("mach",),
    "height": ("h_rwy_ft",),
    "speedbrake": ("speedbrake_cmd_deg", "v_speedbrake_deg"),
    "virtual": ("v_pitch_deg", "v_roll_deg", "v_yaw_deg"),
    **{g: tuple(f"{s}_{k}_deg" for s in members for k in ("cmd", "pos")) for g, members in SURFACE_GROUPS.items()},
    "attitude": ("theta_deg", "psi_rwy_deg", "psi_deg"),
    "body_rates": ("p_dps", "q_dps"),
    "position": ("x_rwy_ft", "y_rwy_ft"),
    "wind": ("wind_north_fps", "wind_east_fps", "wind_down_fps", "alpha_imposed_active"),
    "gear": ("gear_cmd_norm", "gear_pos_norm"),
    "phase": ("phase",),
    "energy_guidance": ("energy_ref_ft", "energy_err_ft"),  # the TAEM's flown reference (NaN after)
    # SMC/SMDO internals (flightctl.control.smc_autopilot telemetry): the seed's Figs. 8.8-8.10 by channel
    **{f"ctl/{q}_{ch}": tuple(f"ctl_{q}_{c}" for c in cs)
       for q in ("sigma", "s", "dhat") for ch, cs in (("nz", ("nz",)), ("phi", ("phi",)), ("pqr", ("p", "q", "r")))},
    "ctl/rate_cmd": ("ctl_p_c_dps", "ctl_q_c_dps", "ctl_r_c_total_dps", "ctl_r_sas_dps"),
    "ctl/accel_cmd": ("ctl_L_c_rps2", "ctl_M_c_rps2", "ctl_N_c_rps2"),
    "ctl/b_q": ("ctl_b_q_nz",),
    # PID internals (flightctl.control.pid telemetry)
    "ctl/ref_nz": ("ctl_nz_cmd_f_g",),
    "ctl/ref_phi": ("ctl_phi_cmd_f_deg",),
    "ctl/ref_r": ("ctl_r_ref_dps",),
    "ctl/integrators": ("ctl_i_pitch_deg", "ctl_i_roll_deg", "ctl_i_yaw_deg"),
    "ctl/outputs": ("ctl_u_pitch_deg", "ctl_u_roll_deg", "ctl_u_yaw_deg"),
    "ctl/gains_pitch": ("ctl_kq", "ctl_kn", "ctl_ki"),
    "ctl/gains_roll": ("ctl_kphi", "ctl_kp"),
    "ctl/gains_yaw": ("ctl_kr", "ctl_kb"),
    "ctl/sat": ("ctl_sat",),
}
_COLUMN_TO_GROUP = {c: g for g, cols in _GROUPS.items() for c in cols}

# Derived series (computed here from the recorded columns, not RunResult columns): entity
# /runs/<name>/derived/energy, instances (energy_ft, energy_ref_ft), at ENERGY_RATE_HZ.
ENERGY_RATE_HZ = 4.0
G0_FPS2 = 32.174  # the guidance's g in E = h + V^2 / (2 g) (flightctl.guidance.taem)

# Position limits drawn in the surface plots: /limits/<key> Scalars (lower, upper), NASA's limits
# (flightctl.vehicle.surfaces), the speedbrake's range and the autopilots' virtual-command limit.
LIMITS_DEG: dict[str, tuple[float, float]] = {
    **{g.split("/", 1)[1]: (min(_SURF_LIMITS[s][0] for s in m), max(_SURF_LIMITS[s][1] for s in m)) for g, m in SURFACE_GROUPS.items()},
    "speedbrake": (0.0, _pr.SB_MAX_DEG),
    "virtual": (-VIRTUAL_LIMIT_DEG, VIRTUAL_LIMIT_DEG),
}


@dataclass(frozen=True)
class PlotSpec:
    """One time-series plot: its title (quantity and unit: Rerun plots have no axis title, so the
    view's title carries the unit), the groups it overlays for every run, the limits it draws."""

    title: str
    groups: tuple[str, ...]
    limits: str | None = None
    derived: bool = False  # the groups are /runs/<name>/derived/<group>, not ts/<group>


# Tabs of the blueprint: (tab, plots), every plot overlaying all runs; the Internals tabs are per run.
TRACKING = (
    PlotSpec("Nz: command and response (g)", ("nz",)),
    PlotSpec("Roll angle phi: command and response (deg)", ("roll",)),
    PlotSpec("Yaw rate r: command and response (deg/s)", ("yaw_rate",)),
)
SURFACE_PLOTS = (
    PlotSpec("Wing flaps, left and right: command and position (deg)", ("surfaces/wing_flaps",), "wing_flaps"),
    PlotSpec("Upper body flaps, left and right: command and position (deg)", ("surfaces/upper_body_flaps",), "upper_body_flaps"),
    PlotSpec("Lower body flaps, left and right: command and position (deg)", ("surfaces/lower_body_flaps",), "lower_body_flaps"),
    PlotSpec("Rudder: command and position (deg)", ("surfaces/rudder",), "rudder"),
    PlotSpec("Virtual pitch, roll, yaw commands (deg)", ("virtual",), "virtual"),
    PlotSpec("Speedbrake: guidance command and virtual (deg)", ("speedbrake",), "speedbrake"),
)
AIR_DATA = (
    PlotSpec("Angle of attack alpha, sideslip beta (deg)", ("aero_angles",)),
    PlotSpec("Equivalent airspeed (KEAS, kt)", ("keas",)),
    PlotSpec("Dynamic pressure qbar (psf)", ("qbar",)),
    PlotSpec("Mach number (-)", ("mach",)),
    PlotSpec("Height above the runway (ft)", ("height",)),
    PlotSpec("Energy height h + V^2/2g and the guidance's reference E_nom(range to go) (ft)", ("energy",), derived=True),
)
INTERNALS = (
    # SMC/SMDO: rows Nz, roll, inner p/q/r; columns Figs. 8.8 (SMC sliding variables), 8.9 (SMDO
    # sliding variables), 8.10 (SMDO disturbance estimates)
    PlotSpec("SMC sliding variable sigma, Nz (g) [Fig. 8.8]", ("ctl/sigma_nz",)),
    PlotSpec("SMDO sliding variable s, Nz (g) [Fig. 8.9]", ("ctl/s_nz",)),
    PlotSpec("SMDO estimate d_hat, Nz (g/s) [Fig. 8.10]", ("ctl/dhat_nz",)),
    PlotSpec("SMC sliding variable sigma, roll (deg) [Fig. 8.8]", ("ctl/sigma_phi",)),
    PlotSpec("SMDO sliding variable s, roll (deg) [Fig. 8.9]", ("ctl/s_phi",)),
    PlotSpec("SMDO estimate d_hat, roll (deg/s) [Fig. 8.10]", ("ctl/dhat_phi",)),
    PlotSpec("SMC sliding variables sigma, p q r (deg/s) [Fig. 8.8]", ("ctl/sigma_pqr",)),
    PlotSpec("SMDO sliding variables s, p q r (deg/s) [Fig. 8.9]", ("ctl/s_pqr",)),
    PlotSpec("SMDO estimates d_hat, p q r (rad/s^2) [Fig. 8.10]", ("ctl/dhat_pqr",)),
    PlotSpec("Rate commands p_c, q_c, r_c + SAS, r_SAS (deg/s)", ("ctl/rate_cmd",)),
    PlotSpec("Angular-acceleration commands L_c, M_c, N_c (rad/s^2)", ("ctl/accel_cmd",)),
    PlotSpec("Nz effectiveness b_q (g/rad)", ("ctl/b_q",)),
    # PID
    PlotSpec("Gains, pitch: Kq (deg/(rad/s)), Kn (deg/g), Ki (deg/(g s))", ("ctl/gains_pitch",)),
    PlotSpec("Gains, roll: Kphi (deg/rad), Kp (deg/(rad/s))", ("ctl/gains_roll",)),
    PlotSpec("Gains, yaw: Kr (deg/(rad/s)), Kbeta (deg/rad)", ("ctl/gains_yaw",)),
    PlotSpec("Shaped Nz command (g)", ("ctl/ref_nz",)),
    PlotSpec("Shaped roll command (deg)", ("ctl/ref_phi",)),
    PlotSpec("Yaw-rate reference with turn coordination (deg/s)", ("ctl/ref_r",)),
    PlotSpec("Integrators, pitch roll yaw (deg)", ("ctl/integrators",)),
    PlotSpec("Outputs before the allocator, pitch roll yaw (deg)", ("ctl/outputs",)),
    PlotSpec("Saturation flag (-)", ("ctl/sat",)),
)
# scene style: the overview's vehicle marker is MARKER_SCALE times the true size; wind arrows
# WIND_SCALE_FT_PER_FPS ft per ft/s of wind (20 ft/s: 40 ft, 1.4 vehicle lengths), drawn from a point
# WIND_ORIGIN_FT above the CG; the chase eye starts CHASE_EYE_OFFSET_FT from the vehicle (behind, left, above)
MARKER_SCALE = 150.0
WIND_SCALE_FT_PER_FPS = 2.0
WIND_ORIGIN_FT = (0.0, 0.0, 12.0)
CHASE_EYE_OFFSET_FT = (-160.0, 70.0, 45.0)
FPS_TO_KT = 3600.0 / 6076.115
OGS_COLOR, IGS_COLOR, HAC_COLOR, LIMIT_COLOR = [255, 200, 0], [0, 220, 255], [200, 200, 200], [150, 150, 150, 200]
WIND_COLOR = [120, 200, 255]
CHASE_LINE_RADIUS_FT, OVERVIEW_LINE_POINTS = 0.3, 1.2  # scene lines: world radius in the chase view, screen width in the overview
_TD_FIELDS = (("sink_rate_fps", ".2f", "ft/s sink"), ("keas_kt", ".1f", "KEAS"), ("x_rwy_ft", ".0f", "ft x"),
              ("y_rwy_ft", ".1f", "ft y"), ("phi_deg", ".2f", "deg phi"), ("theta_deg", ".2f", "deg theta"),
              ("beta_deg", ".2f", "deg beta"), ("heading_error_deg", ".2f", "deg heading error"))

_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
_PALETTE = ((230, 90, 40), (40, 140, 230), (60, 180, 90), (200, 60, 200), (230, 190, 40), (40, 200, 200))
_D2R = math.pi / 180.0


# ----------------------------------------------------------------------------- naming
def column_group(column: str) -> str:
    """Group (entity sub-path under ``ts/``) of a RunResult column.

    Listed columns go to their group (``nz``, ``surfaces/wing_flaps``, ``ctl/sigma_nz``, ...; the
    table ``_GROUPS``, one unit per group); any other ``ctl_<kind>_...`` to ``ctl/<kind>``
    (an autopilot's telemetry not listed); anything else to ``misc``.
    """
    if column in _COLUMN_TO_GROUP:
        return _COLUMN_TO_GROUP[column]
    if column.startswith("ctl_"):
        rest = column[4:]
        kind = rest.split("_", 1)[0] if "_" in rest else "misc"
        return f"ctl/{kind or 'misc'}"
    return "misc"


def _check_name(name: str) -> str:
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ValueError(f"run name {name!r}: must be non-empty and use only letters, digits, '_', '-', '.'")
    return name


def sanitize_name(text: str) -> str:
    """A valid run name from any text (directory names in replay)."""
    s = re.sub(r"[^A-Za-z0-9_.\-]+", "_", text).strip("_")
    return s or "run"


def run_root(name: str) -> str:
    return f"runs/{_check_name(name)}"


def timeseries_entity(name: str, column: str) -> str:
    """Entity path holding a RunResult column: its group's ``runs/<name>/ts/<group>``."""
    return f"{run_root(name)}/ts/{column_group(column)}"


def _column_sort_key(column: str) -> tuple:
    """Fixed instance order inside a group: listed groups in their ``_GROUPS`` order, anything
    else (``ctl/<kind>``, ``misc``) by name."""
    members = _GROUPS.get(column_group(column))
    return (members.index(column), column) if members is not None else (0, column)


@functools.lru_cache(maxsize=64)
def _group_columns(columns: tuple[str, ...]) -> tuple[tuple[str, tuple[str, ...]], ...]:
    groups: dict[str, list[str]] = {}
    for c in columns:
        if c != "t_s":
            groups.setdefault(column_group(c), []).append(c)
    return tuple((g, tuple(sorted(cs, key=_column_sort_key))) for g, cs in groups.items())


def group_columns(columns: Iterable[str]) -> dict[str, tuple[str, ...]]:
    """Group -> its columns among ``columns`` (``t_s`` excluded) in instance order: the order of
    the ``Scalars`` instances of the group's entity (see ``_column_sort_key``; docs/rerun.md)."""
    return dict(_group_columns(tuple(dict.fromkeys(columns))))


def timeseries_instance(name: str, column: str, columns: Iterable[str]) -> tuple[str, int]:
    """(entity path, instance index) of a RunResult column in a run recorded with ``columns``."""
    members = group_columns(columns).get(column_group(column), ())
    if column not in members:
        raise ValueError(f"timeseries_instance: column {column!r} is not among the run's columns")
    return timeseries_entity(name, column), members.index(column)


# ----------------------------------------------------------------------------- geometry
@dataclass(frozen=True)
class ApproachGeometry:
    """Reference geometry drawn in the 3D view (runway frame, ft and deg).

    Defaults are the guidance's (flightctl.guidance.profiles): OGS aim point -6500 ft at
    20 deg, IGS aim point +1000 ft at 1.5 deg, spiral HAC R = Rf + k theta^2 with
    Rf = 13500 ft, k = 0.072 ft/deg^2, exit (tangent to the centreline) at x = -38000 ft.
    ``hac_side``: +1 centre right of the centreline, -1 left, 0 both, None = infer from
    the run (sign of y in the HEADING_ALIGNMENT phase; both sides when not inferable).
    ``hac_center_ft`` (x, y) and ``hac_radius_ft`` override the spiral with a circle.
    """

    x_aim_ogs_ft: float = _pr.X_AIM_OGS_FT
    gamma_ogs_deg: float = _pr.GAMMA_OGS_DEG
    ogs_top_h_ft: float = _pr.H_AL_MAX_FT
    x_aim_igs_ft: float = _pr.X_AIM_IGS_FT
    gamma_igs_deg: float = _pr.GAMMA_IGS_DEG
    igs_top_h_ft: float = 500.0
    hac_x_exit_ft: float = _pr.X_HAC_EXIT_FT
    hac_rf_ft: float = _pr.HAC_RF_FT
    hac_k_ftpdeg2: float = _pr.HAC_K_FTPDEG2
    hac_turn_max_deg: float = 360.0
    hac_side: int | None = None
    hac_center_ft: tuple[float, float] | None = None
    hac_radius_ft: float | None = None
    centreline_back_ft: float = 60000.0

    def __post_init__(self):
        for key in ("gamma_ogs_deg", "gamma_igs_deg"):
            v = getattr(self, key)
            if not 0.0 < v < 89.0:
                raise ValueError(f"ApproachGeometry.{key} = {v} is out of range (0, 89)")
        if self.hac_side not in (None, -1, 0, 1):
            raise ValueError(f"ApproachGeometry.hac_side = {self.hac_side!r}: allowed None, -1, 0, +1")
        if self.hac_radius_ft is not None and not self.hac_radius_ft > 0.0:
            raise ValueError(f"ApproachGeometry.hac_radius_ft = {self.hac_radius_ft} must be positive")


def to_world(x_rwy_ft, y_rwy_ft, h_rwy_ft) -> np.ndarray:
    """Runway frame (x fwd, y right, h up) -> world FLU (x, -y, h); arrays broadcast, shape (N, 3)."""
    x = np.asarray(x_rwy_ft, dtype=np.float64)
    return np.stack(np.broadcast_arrays(x, -np.asarray(y_rwy_ft, dtype=np.float64), np.asarray(h_rwy_ft, dtype=np.float64)), axis=-1)


def attitude_quaternions_xyzw(phi_deg, theta_deg, psi_rwy_deg) -> np.ndarray:
    """Quaternions (x, y, z, w), shape (N, 4), of world(FLU) <- mesh(FLU body) for 3-2-1 Euler
    angles relative to the runway frame: R = Rz(-psi) Ry(-theta) Rx(phi)."""
    r = 0.5 * _D2R * np.asarray(phi_deg, dtype=np.float64)
    p = -0.5 * _D2R * np.asarray(theta_deg, dtype=np.float64)
    y = -0.5 * _D2R * np.asarray(psi_rwy_deg, dtype=np.float64)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack(
        (
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ),
        axis=-1,
    )


def wind_world(wind_north_fps, wind_east_fps, wind_down_fps, runway_heading_deg: float) -> np.ndarray:
    """Wind (NED, fps) -> world FLU axes of the runway frame, shape (N, 3)."""
    h = runway_heading_deg * _D2R
    n, e, d = (np.asarray(a, dtype=np.float64) for a in (wind_north_fps, wind_east_fps, wind_down_fps))
    x = n * math.cos(h) + e * math.sin(h)
    y = -n * math.sin(h) + e * math.cos(h)
    return to_world(x, y, -d)


def lifting_body_mesh(scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A procedural HL-20-like lifting body (vertices ft, FLU body axes, origin near the CG):
    29.5 ft long, blunt nose, flat-ish bottom, rounded top, two canted tip fins and a centre
    fin. Returns (vertex_positions (V,3), triangle_indices (T,3), vertex_normals (V,3))."""
    n_st, n_ring = 16, 20
    s = np.linspace(0.0, 1.0, n_st) ** 1.5  # nose-to-tail fraction, dense at the nose
    x_nose, length = 13.0, 29.5
    xs = x_nose - length * s
    half_w = 7.0 * np.sqrt(s)
    h_up = 4.2 * s ** 0.6 * (1.0 - 0.25 * s)
    h_lo = 1.3 * np.sqrt(s)
    a = np.linspace(0.0, 2.0 * np.pi, n_ring, endpoint=False)
    ca, sa = np.cos(a), np.sin(a)
    verts = [[x_nose, 0.0, 0.0]]
    for i in range(1, n_st):
        zz = np.where(sa > 0.0, h_up[i] * sa, h_lo[i] * sa)
        for j in range(n_ring):
            verts.append([xs[i], half_w[i] * ca[j], zz[j]])
    tail_c = len(verts)
    verts.append([xs[-1], 0.0, 0.5 * (h_up[-1] - h_lo[-1])])
    tris = []
    ring = lambda i, j: 1 + (i - 1) * n_ring + (j % n_ring)  # noqa: E731
    for j in range(n_ring):
        tris.append([0, ring(1, j + 1), ring(1, j)])
    for i in range(1, n_st - 1):
        for j in range(n_ring):
            a0, a1, b0, b1 = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            tris += [[a0, a1, b1], [a0, b1, b0]]
    for j in range(n_ring):
        tris.append([tail_c, ring(n_st - 1, j), ring(n_st - 1, j + 1)])
    # fins: quads (root fore, root aft, tip aft, tip fore), both windings
    xt = xs[-1]
    w_t, hu_t = half_w[-1], h_up[-1]
    fins = [
        [[xt + 7.0, w_t, 0.3], [xt, w_t, 0.3], [xt, w_t + 2.8, 4.0], [xt + 2.5, w_t + 2.8, 4.0]],
        [[xt + 7.0, -w_t, 0.3], [xt, -w_t, 0.3], [xt, -w_t - 2.8, 4.0], [xt + 2.5, -w_t - 2.8, 4.0]],
        [[xt + 6.0, 0.0, hu_t - 0.2], [xt, 0.0, hu_t - 0.2], [xt, 0.0, hu_t + 3.5], [xt + 2.0, 0.0, hu_t + 3.5]],
    ]
    for quad in fins:
        k = len(verts)
        verts += quad
        tris += [[k, k + 1, k + 2], [k, k + 2, k + 3], [k, k + 2, k + 1], [k, k + 3, k + 2]]
    v = np.asarray(verts, dtype=np.float64) * scale
    t = np.asarray(tris, dtype=np.uint32)
    fn = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    vn = np.zeros_like(v)
    for c in range(3):
        np.add.at(vn, t[:, c], fn)
    vn /= np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-12)
    return v.astype(np.float32), t, vn.astype(np.float32)


def hac_ground_track(geom: ApproachGeometry, side: int, n: int = 181) -> np.ndarray:
    """HAC ground track in the runway frame (x, y), shape (n, 2): spiral R = Rf + k theta^2
    around C = (x_exit, side Rf), theta the turn remaining 0..hac_turn_max_deg (exit at
    (x_exit, 0) heading 0); or a circle if hac_center_ft / hac_radius_ft are given."""
    if side not in (-1, 1):
        raise ValueError(f"hac side = {side!r}: allowed -1, +1")
    if geom.hac_center_ft is not None or geom.hac_radius_ft is not None:
        xc, yc = geom.hac_center_ft if geom.hac_center_ft is not None else (geom.hac_x_exit_ft, side * geom.hac_rf_ft)
        r = geom.hac_radius_ft if geom.hac_radius_ft is not None else geom.hac_rf_ft
        b = np.linspace(0.0, 2.0 * np.pi, n)
        return np.stack((xc + r * np.cos(b), yc + r * np.sin(b)), axis=-1)
    th = np.linspace(0.0, geom.hac_turn_max_deg, n)
    r = geom.hac_rf_ft + geom.hac_k_ftpdeg2 * th * th
    beta = math.atan2(-side, 0.0) - side * th * _D2R
    return np.stack((geom.hac_x_exit_ft + r * np.cos(beta), side * geom.hac_rf_ft + r * np.sin(beta)), axis=-1)


def infer_hac_side(columns: Mapping[str, np.ndarray], phase_names: Sequence[str]) -> int | None:
    """+1/-1 from the sign of the median y in the HEADING_ALIGNMENT phase; None if absent."""
    if "HEADING_ALIGNMENT" not in phase_names or "phase" not in columns or "y_rwy_ft" not in columns:
        return None
    mask = np.asarray(columns["phase"]).astype(int) == list(phase_names).index("HEADING_ALIGNMENT")
    if not mask.any():
        return None
    med = float(np.median(np.asarray(columns["y_rwy_ft"])[mask]))
    return 1 if med >= 0.0 else -1


def _color(index: int, shade: float = 1.0) -> list[int]:
    r, g, b = _PALETTE[index % len(_PALETTE)]
    if shade >= 1.0:
        return [r, g, b, 255]
    return [int(255 - (255 - c) * shade) for c in (r, g, b)] + [255]


# ----------------------------------------------------------------------------- scene
def _quads(rects: Sequence[tuple[float, float, float, float]], h_ft: float) -> tuple[np.ndarray, np.ndarray]:
    """Flat rectangles (x0, x1, y0, y1) in the runway frame at height h_ft -> (world vertices, triangles)."""
    v, t = [], []
    for k, (x0, x1, y0, y1) in enumerate(rects):
        v.append(to_world([x0, x1, x1, x0], [y0, y0, y1, y1], [h_ft] * 4))
        t += [[4 * k, 4 * k + 1, 4 * k + 2], [4 * k, 4 * k + 2, 4 * k + 3]]
    return np.vstack(v), np.asarray(t, dtype=np.uint32)


def runway_markings(runway: Runway) -> list[tuple[float, float, float, float]]:
    """Painted markings as rectangles (x0, x1, y0, y1) in the runway frame, ft, after the FAA's
    precision-runway pattern (AC 150/5340-1): threshold bars, centreline stripes (120 ft, 80 ft gaps),
    aiming-point markings at 1,000 ft and touchdown-zone bars at 500-3,000 ft, at both ends."""
    L, hw = runway.length_ft, 0.5 * runway.width_ft
    one_end: list[tuple[float, float, float, float]] = []
    n_bars = 8  # per side of the centreline
    bar_w, gap = (hw - 10.0) / n_bars * 0.6, (hw - 10.0) / n_bars * 0.4
    for side in (-1.0, 1.0):
        for k in range(n_bars):
            y0 = 10.0 + k * (bar_w + gap)
            one_end.append((20.0, 170.0, *sorted((side * y0, side * (y0 + bar_w)))))
        one_end.append((1000.0, 1150.0, *sorted((side * 35.0, side * 65.0))))  # aiming point
        for x_tdz, n in ((500.0, 3), (1500.0, 3), (2000.0, 2), (2500.0, 2), (3000.0, 1)):
            for j in range(n):
                y0 = 35.0 + j * 10.0
                one_end.append((x_tdz, x_tdz + 75.0, *sorted((side * y0, side * (y0 + 6.0)))))
    rects = list(one_end) + [(L - x1, L - x0, -y1, -y0) for x0, x1, y0, y1 in one_end]  # the far end, turned round
    x = 400.0
    while x + 120.0 <= L - 400.0:
        rects.append((x, x + 120.0, -1.5, 1.5))
        x += 200.0
    return rects


def log_scene(rec: "rr.RecordingStream", runway: Runway, geometry: ApproachGeometry | None = None) -> None:
    """Static runway-fixed scene shared by all runs: view coordinates, the runway with its markings,
    the extended centreline, the glideslopes and aim points, and their labels (``/scene/labels``,
    one label per object, placed apart: the glideslopes at their upper ends, the runway at its
    threshold)."""
    import rerun as rr

    g = geometry or ApproachGeometry()
    rec.log("/", rr.ViewCoordinates.FLU, static=True)
    L, hw = runway.length_ft, 0.5 * runway.width_ft
    corners = to_world([0.0, L, L, 0.0], [-hw, -hw, hw, hw], [0.0, 0.0, 0.0, 0.0])
    double = rr.components.MeshFaceRendering.DoubleSided
    rec.log("scene/runway/surface", rr.Mesh3D(vertex_positions=corners, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                                              albedo_factor=[60, 62, 66, 255], face_rendering=double), static=True)
    mv, mt = _quads(runway_markings(runway), 0.3)
    rec.log("scene/runway/markings", rr.Mesh3D(vertex_positions=mv, triangle_indices=mt, albedo_factor=[235, 235, 235, 255],
                                               face_rendering=double), static=True)
    rec.log("scene/runway/edges", rr.LineStrips3D([np.vstack((corners, corners[:1]))], colors=[[200, 200, 200]]), static=True)
    rec.log("scene/runway/centreline", rr.LineStrips3D([to_world([-g.centreline_back_ft, 0.0], [0.0, 0.0], [0.3, 0.3])],
                                                       colors=[[255, 255, 255, 110]]), static=True)
    to, ti = math.tan(g.gamma_ogs_deg * _D2R), math.tan(g.gamma_igs_deg * _D2R)
    x_o0 = g.x_aim_ogs_ft - g.ogs_top_h_ft / to
    x_i0 = g.x_aim_igs_ft - g.igs_top_h_ft / ti
    rec.log("scene/approach/ogs", rr.LineStrips3D([to_world([x_o0, g.x_aim_ogs_ft], [0.0, 0.0], [g.ogs_top_h_ft, 0.0])],
                                                  colors=[OGS_COLOR]), static=True)
    rec.log("scene/approach/igs", rr.LineStrips3D([to_world([x_i0, g.x_aim_igs_ft], [0.0, 0.0], [g.igs_top_h_ft, 0.0])],
                                                  colors=[IGS_COLOR]), static=True)
    rec.log("scene/approach/aim_points", rr.Points3D(to_world([g.x_aim_ogs_ft, g.x_aim_igs_ft], [0.0, 0.0], [1.0, 1.0]),
                                                     colors=[OGS_COLOR, IGS_COLOR], radii=rr.Radius.ui_points(5.0)), static=True)
    rec.log("scene/labels", rr.Points3D(
        to_world([x_o0, x_i0, 0.0], [0.0, 0.0, 0.0], [g.ogs_top_h_ft, g.igs_top_h_ft, 0.0]),
        colors=[OGS_COLOR, IGS_COLOR, [235, 235, 235]], radii=rr.Radius.ui_points(2.0),
        labels=[f"OGS {g.gamma_ogs_deg:g} deg, aim {g.x_aim_ogs_ft:+,.0f} ft", f"IGS {g.gamma_igs_deg:g} deg, aim {g.x_aim_igs_ft:+,.0f} ft",
                f"RWY {runway.id.removeprefix('KSC')} threshold"]), static=True)


def _flown_geometry(geom: ApproachGeometry, hac: Mapping | None, approach: Mapping | None = None) -> ApproachGeometry:
    """The geometry with the HAC the guidance flew (``summary["hac"]``: exit, Rf, k, side) and, given
    ``summary["approach"]``, its outer glideslope (angle, and aim point with the wind shift)."""
    from dataclasses import replace

    if approach:
        gam, aim, aim_i = (approach.get(k) for k in ("gamma_ogs_deg", "x_aim_ogs_ft", "x_aim_igs_ft"))
        if (isinstance(gam, (int, float)) and 0.0 < gam < 89.0
                and all(isinstance(a, (int, float)) and math.isfinite(a) for a in (aim, aim_i))):
            geom = replace(geom, gamma_ogs_deg=float(gam), x_aim_ogs_ft=float(aim), x_aim_igs_ft=float(aim_i))
    if not hac:
        return geom
    return replace(geom, hac_x_exit_ft=float(hac.get("x_exit_ft", geom.hac_x_exit_ft)), hac_rf_ft=float(hac.get("rf_ft", geom.hac_rf_ft)),
                   hac_k_ftpdeg2=float(hac.get("k_ftpdeg2", geom.hac_k_ftpdeg2)),
                   hac_side=int(hac["side"]) if hac.get("side") in (-1, 1) else geom.hac_side)


def _log_hac(rec, geom: ApproachGeometry, side: int | None) -> None:
    """The HAC spiral on the ground (``/scene/approach/hac_right`` or ``hac_left``; both when the side
    is unknown) and its label, outside the spiral opposite its exit."""
    import rerun as rr

    for s in ([side] if side in (-1, 1) else [-1, 1]):
        tr = hac_ground_track(geom, s)
        path = f"scene/approach/hac_{'right' if s > 0 else 'left'}"
        rec.log(path, rr.LineStrips3D([to_world(tr[:, 0], tr[:, 1], np.zeros(len(tr)))], colors=[HAC_COLOR]), static=True)
        centre = np.array([geom.hac_x_exit_ft, s * geom.hac_rf_ft])
        far = tr[len(tr) // 2]  # half the drawn turn before the exit
        far = far + 3000.0 * (far - centre) / max(float(np.hypot(*(far - centre))), 1.0)
        rec.log(f"{path}/label", rr.Points3D(to_world([far[0]], [far[1]], [0.0]), colors=[HAC_COLOR],
                                             radii=rr.Radius.ui_points(2.0), labels=[f"HAC {'right' if s > 0 else 'left'}"]),
                static=True)


def _log_run_static(rec, name: str, columns: Iterable[str], color_index: int, marker_scale: float) -> None:
    """The vehicle at true scale (``vehicle/attitude/body``, the chase view's) and as a marker
    ``marker_scale`` times larger (``vehicle/attitude/marker``, the overview's), its name tag for the
    overview, and the series styles: per group entity one ``SeriesLines`` with a name, colour and
    width per instance (column), in the group's instance order."""
    import rerun as rr

    root = run_root(name)
    double = rr.components.MeshFaceRendering.DoubleSided
    for part, scale in (("body", 1.0), ("marker", marker_scale)):
        v, t, vn = lifting_body_mesh(scale)
        rec.log(f"{root}/vehicle/attitude/{part}", rr.Mesh3D(vertex_positions=v, triangle_indices=t, vertex_normals=vn,
                                                             albedo_factor=_color(color_index), face_rendering=double), static=True)
    rec.log(f"{root}/vehicle/wind", rr.Arrows3D.from_fields(colors=[WIND_COLOR], radii=[0.6]), static=True)
    rec.log(f"{root}/vehicle/tag", rr.Points3D([[0.0, 0.0, 60.0 * marker_scale * (1 + color_index % 3)]], colors=[_color(color_index)],
                                               radii=rr.Radius.ui_points(1.0), labels=[name]), static=True)
    for group, members in group_columns(columns).items():
        rec.log(f"{root}/ts/{group}", _series_style(name, members, _GROUPS.get(group) or members, color_index), static=True)
    rec.log(f"{root}/derived/energy", rr.SeriesLines(names=[f"{name}: energy_ft", f"{name}: energy_ref_ft"],
                                                     colors=[_color(color_index), _color(color_index, 0.45)], widths=[1.5, 1.0]),
            static=True)


def _series_style(name: str, members: Sequence[str], listed: Sequence[str], color_index: int):
    """One colour per run; a command lighter and thinner than its response; further members of a
    group (right of left, beta after alpha) in lighter shades of the run's colour."""
    import rerun as rr

    names, colors, widths = [], [], []
    for col in members:
        k = listed.index(col)
        is_cmd = "_cmd" in col
        pair = k // 2 if any("_cmd" in c for c in listed) else k  # surfaces: (cmd, pos) per surface
        names.append(f"{name}: {col}")
        colors.append(_color(color_index, 0.45 if is_cmd else max(0.4, 1.0 - 0.35 * pair)))
        widths.append(1.0 if is_cmd else 1.5)
    return rr.SeriesLines(names=names, colors=colors, widths=widths)


def _log_limits(rec, timelines: "Timelines", t_s: np.ndarray) -> None:
    """Position limits (``/limits/<key>``, two instances: lower, upper) as flat lines over ``t_s``."""
    import rerun as rr

    for key, (lo, hi) in LIMITS_DEG.items():
        path = f"limits/{key}"
        rec.send_columns(path, indexes=timelines.columns(t_s),
                         columns=rr.Scalars.columns(scalars=np.tile([lo, hi], (len(t_s), 1))))


def _log_limit_styles(rec) -> None:
    import rerun as rr

    for key, (lo, hi) in LIMITS_DEG.items():
        rec.log(f"limits/{key}", rr.SeriesLines(names=[f"limit {lo:+g} deg", f"limit {hi:+g} deg"], colors=[LIMIT_COLOR] * 2,
                                                widths=[1.0, 1.0]), static=True)


# ----------------------------------------------------------------------------- time
@dataclass(frozen=True)
class Timelines:
    """The timelines a run is logged on: ``flight_time`` (t_s) always and, when ``t_align_s`` is
    given, ``time_to_touchdown`` = t_s - t_align_s (negative before touchdown)."""

    t_align_s: float | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return (TIMELINE,) if self.t_align_s is None else (TIMELINE, TIMELINE_TOUCHDOWN)

    def columns(self, t_s: np.ndarray) -> list:
        import rerun as rr

        t = np.asarray(t_s, dtype=np.float64)
        cols = [rr.TimeColumn(TIMELINE, duration=t)]
        if self.t_align_s is not None:
            cols.append(rr.TimeColumn(TIMELINE_TOUCHDOWN, duration=t - self.t_align_s))
        return cols

    def set(self, rec, t_s: float) -> None:
        rec.set_time(TIMELINE, duration=t_s)
        if self.t_align_s is not None:
            rec.set_time(TIMELINE_TOUCHDOWN, duration=t_s - self.t_align_s)


# ----------------------------------------------------------------------------- logging
@functools.lru_cache(maxsize=1)
def _scalar_descriptor():
    """The component descriptor ``rr.Scalars.columns`` gives a scalar column (archetype
    rerun.archetypes.Scalars, component Scalars:scalars, type rerun.components.Scalar)."""
    import rerun as rr

    return list(rr.Scalars.columns(scalars=np.zeros(1)))[0].component_descriptor()


@functools.lru_cache(maxsize=4096)
def _scalar_field(path: str):
    """The Arrow field (list<double>) of a ``Scalars`` entity, with Rerun's ``rerun:*`` metadata
    (entity path and the descriptor of ``rr.Scalars.columns``), so one record batch carries every
    group to its own entity."""
    import pyarrow as pa

    d = _scalar_descriptor()
    return pa.field(f"{path}:{d.component}", pa.list_(pa.float64()), metadata={
        b"rerun:kind": b"data", b"rerun:entity_path": path.encode(), b"rerun:archetype": d.archetype.encode(),
        b"rerun:component": d.component.encode(), b"rerun:component_type": d.component_type.encode()})


@functools.lru_cache(maxsize=64)
def _offsets(n: int, k: int):
    """Arrow list offsets of n rows of k instances each."""
    import pyarrow as pa

    return pa.array(np.arange(0, (n + 1) * k, k, dtype=np.int32))


def _scalar_batch(entities: Sequence[tuple[str, np.ndarray]], timelines: Timelines, t: np.ndarray):
    """One record batch: the time columns, then one list<double> field per entity whose row i holds
    the entity's k values at row i (``flat`` of length n * k, row-major)."""
    import pyarrow as pa

    fields, arrays = [], []
    for timeline, tc in zip(timelines.names, timelines.columns(t)):
        a = tc.as_arrow_array()
        fields.append(pa.field(timeline, a.type))
        arrays.append(a)
    n = len(t)
    for path, flat in entities:
        fields.append(_scalar_field(path))
        arrays.append(pa.ListArray.from_arrays(_offsets(n, len(flat) // n), pa.array(flat)))
    return pa.RecordBatch.from_arrays(arrays, schema=pa.schema(fields))


@dataclass
class EnergyReference:
    """The guidance's nominal energy E_nom(range to go) (flightctl.guidance.profiles) along a run.

    Range to go as the TAEM guidance reckons it, from the recorded position and phase and the HAC it
    flew: before the HAC the predicted one (tangent leg + spiral arc + exit to threshold,
    ``TaemGuidance.predicted_rtg``), on the HAC the arc left, then -x to the threshold."""

    side: int
    x_exit_ft: float = _pr.X_HAC_EXIT_FT
    rf_ft: float = _pr.HAC_RF_FT
    k_ftpdeg2: float = _pr.HAC_K_FTPDEG2
    phase_names: Sequence[str] = ()

    def range_to_go_ft(self, x: np.ndarray, y: np.ndarray, phase: np.ndarray) -> np.ndarray:
        from flightctl.guidance import geometry as geo
        from flightctl.guidance.taem import TaemGuidance

        names = list(self.phase_names)
        code = {nm: names.index(nm) if nm in names else -1 for nm in ("S_TURN", "ACQUISITION", "HEADING_ALIGNMENT")}
        taem = TaemGuidance(x_hac_exit_ft=self.x_exit_ft, rf_ft=self.rf_ft, k_ftpdeg2=self.k_ftpdeg2, side=self.side)
        taem.side = self.side
        xc, yc = taem.center
        out = np.maximum(-np.asarray(x, dtype=np.float64), 0.0)
        for i, (xi, yi, ph) in enumerate(zip(x, y, np.asarray(phase).astype(int))):
            if ph in (code["S_TURN"], code["ACQUISITION"]):
                out[i] = taem.predicted_rtg(float(xi), float(yi), self.side)[0]
            elif ph == code["HEADING_ALIGNMENT"]:
                th = geo.turn_remaining_deg(geo.hac_tangent_heading_deg(float(xi), float(yi), xc, yc, self.side), self.side)
                out[i] = geo.hac_arc_ft(0.0 if th > 340.0 else th, self.rf_ft, self.k_ftpdeg2) - self.x_exit_ft
        return out

    def energy_ref_ft(self, x, y, phase) -> np.ndarray:
        return np.array([_pr.energy_nominal_ft(float(r)) for r in self.range_to_go_ft(x, y, phase)])


def energy_ft(h_rwy_ft, vtas_fps) -> np.ndarray:
    """Energy per weight (energy height) E/W = h + V^2 / (2 g), ft (the guidance's)."""
    v = np.asarray(vtas_fps, dtype=np.float64)
    return np.asarray(h_rwy_ft, dtype=np.float64) + v * v / (2.0 * G0_FPS2)


def _send_rows(rec, name: str, cols: Mapping[str, np.ndarray], runway: Runway, *, timelines: Timelines,
               wind_mask: np.ndarray | None, wind_scale_ft_per_fps: float, energy_mask: np.ndarray | None = None,
               energy: EnergyReference | None = None) -> None:
    """Send rows (all columns of equal length) in columns: scalars, derived energy, vehicle pose, wind.

    The scalar columns go out as one Arrow record batch (``send_record_batch``), one list<double>
    field per group entity whose row i holds the group's columns at row i (one instance per
    column, in ``group_columns`` order; NaN kept): the SDK makes one chunk per entity, and its
    cost grows with the number of entities far more than with the number of values."""
    import rerun as rr

    t = np.asarray(cols["t_s"], dtype=np.float64)
    if len(t) == 0:
        return
    root = run_root(name)
    entities = []
    for group, members in _group_columns(tuple(cols)):
        if len(members) == 1:
            flat = np.asarray(cols[members[0]], dtype=np.float64)
        else:
            flat = np.stack([cols[c] for c in members], axis=1).astype(np.float64, copy=False).ravel()
        entities.append((f"/{root}/ts/{group}", flat))
    if entities:
        rec.send_record_batch(_scalar_batch(entities, timelines, t), index=list(timelines.names))
    if energy_mask is not None and energy_mask.any() and all(k in cols for k in ("h_rwy_ft", "vtas_fps")):
        m = energy_mask
        e = energy_ft(cols["h_rwy_ft"][m], cols["vtas_fps"][m])
        # the reference the guidance flew (recorded from 0.4.0 on, NaN after the TAEM); where there is
        # none, the still-air line reconstructed from the position
        ref = (np.array(cols["energy_ref_ft"], dtype=np.float64)[m] if "energy_ref_ft" in cols
               else np.full(len(e), np.nan))
        need = ~np.isfinite(ref)
        if need.any() and energy is not None and all(k in cols for k in ("x_rwy_ft", "y_rwy_ft", "phase")):
            ref[need] = energy.energy_ref_ft(cols["x_rwy_ft"][m][need], cols["y_rwy_ft"][m][need], cols["phase"][m][need])
        rec.send_record_batch(_scalar_batch([(f"/{root}/derived/energy", np.stack((e, ref), axis=1).ravel())], timelines, t[m]),
                              index=list(timelines.names))
    if all(k in cols for k in ("x_rwy_ft", "y_rwy_ft", "h_rwy_ft")):
        tc = timelines.columns(t)
        rec.send_columns(f"{root}/vehicle", indexes=tc,
                         columns=rr.Transform3D.columns(translation=to_world(cols["x_rwy_ft"], cols["y_rwy_ft"], cols["h_rwy_ft"])))
        if all(k in cols for k in ("phi_deg", "theta_deg", "psi_rwy_deg")):
            rec.send_columns(f"{root}/vehicle/attitude", indexes=tc, columns=rr.Transform3D.columns(
                quaternion=attitude_quaternions_xyzw(cols["phi_deg"], cols["theta_deg"], cols["psi_rwy_deg"])))
        if wind_mask is not None and wind_mask.any() and all(k in cols for k in ("wind_north_fps", "wind_east_fps", "wind_down_fps")):
            w = wind_world(cols["wind_north_fps"][wind_mask], cols["wind_east_fps"][wind_mask], cols["wind_down_fps"][wind_mask],
                           runway.heading_true_deg)
            kt = np.linalg.norm(w, axis=1) * FPS_TO_KT
            rec.send_columns(f"{root}/vehicle/wind", indexes=timelines.columns(t[wind_mask]),
                             columns=rr.Arrows3D.columns(vectors=w * wind_scale_ft_per_fps, origins=np.tile(WIND_ORIGIN_FT, (len(w), 1)),
                                                         labels=[f"wind {v:.0f} kt" for v in kt]))


def decimation_mask(t_s: np.ndarray, rate_hz: float, t_last_s: float | None = None) -> np.ndarray:
    """Rows where floor(t * rate) changes (first sample of each 1/rate bin), after t_last_s."""
    t = np.asarray(t_s, dtype=np.float64)
    if rate_hz <= 0.0 or len(t) == 0:
        return np.zeros(len(t), dtype=bool)
    b = np.floor(t * rate_hz + 1e-9)
    prev = np.concatenate(([math.floor(t_last_s * rate_hz + 1e-9) if t_last_s is not None else -np.inf], b[:-1]))
    return b != prev


def _trail_points(cols: Mapping[str, np.ndarray], max_points: int) -> np.ndarray:
    n = len(cols["t_s"])
    stride = max(1, math.ceil(n / max(2, max_points)))
    idx = np.arange(0, n, stride)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return to_world(cols["x_rwy_ft"][idx], cols["y_rwy_ft"][idx], cols["h_rwy_ft"][idx])


def _touchdown_text(name: str, summary: Mapping) -> str | None:
    td = summary.get("touchdown") or {}
    parts = [f"{td[k]:{fmt}} {unit}" for k, fmt, unit in _TD_FIELDS if isinstance(td.get(k), (int, float))]
    if parts:
        return f"{name} touchdown: " + ", ".join(parts)
    status = str(summary.get("status", ""))
    if status and not status.startswith("landed"):
        return f"{name} {status}" + (f": {summary['reason']}" if summary.get("reason") else "")
    return None


def _log_touchdown(rec, name: str, summary: Mapping, cols: Mapping[str, np.ndarray], timelines: Timelines, color_index: int) -> None:
    """A marker at the touchdown point (or where a flight that did not land ended), logged at that
    time: a pin from the ground, a cross on it, and a label with the touchdown conditions; pins of
    successive runs are of different heights so that their labels stand apart."""
    import rerun as rr

    text = _touchdown_text(name, summary)
    td = summary.get("touchdown") or {}
    if text is None or not len(cols.get("t_s", ())):
        return
    if isinstance(td.get("x_rwy_ft"), (int, float)):
        x, y, t = float(td["x_rwy_ft"]), float(td.get("y_rwy_ft", 0.0)), float(td.get("t_s", cols["t_s"][-1]))
    else:
        x, y, t = float(cols["x_rwy_ft"][-1]), float(cols["y_rwy_ft"][-1]), float(cols["t_s"][-1])
    h_pin = 30.0 * (1 + color_index % 4)
    p0 = to_world([x], [y], [0.5])[0]
    timelines.set(rec, t)
    root = run_root(name)
    c = _color(color_index)
    rec.log(f"{root}/touchdown", rr.LineStrips3D([[p0, p0 + [0, 0, h_pin]], [p0 - [25, 0, 0], p0 + [25, 0, 0]], [p0 - [0, 25, 0], p0 + [0, 25, 0]]],
                                                 colors=[c], radii=rr.Radius.ui_points(2.0)))
    rec.log(f"{root}/touchdown/label", rr.Points3D([p0 + [0, 0, h_pin]], colors=[c], radii=rr.Radius.ui_points(4.0), labels=[text]))
    rec.reset_time()


def _event_text(ev: Mapping, summary: Mapping) -> tuple[str, str]:
    kind, text = str(ev.get("kind", "event")), str(ev.get("text", ""))
    level = "INFO"
    if kind == "touchdown":
        td = summary.get("touchdown") or {}
        parts = [f"{td[k]:{fmt}} {unit}" for k, fmt, unit in _TD_FIELDS if isinstance(td.get(k), (int, float))]
        if parts:
            text = (text + ": " if text else "") + ", ".join(parts)
    elif kind == "status":
        level = "INFO" if str(summary.get("status", text)).startswith("landed") or text.startswith("landed") else "WARN"
    elif kind in ("gust_start", "gust_end"):
        level = "DEBUG"
    return f"[{kind}] {text}", level


def _events_with_status(summary: Mapping, t_end_s: float) -> list[dict]:
    events = [dict(e) for e in summary.get("events", []) if isinstance(e, Mapping)]
    if "status" in summary and not any(e.get("kind") == "status" for e in events):
        events.append({"t_s": t_end_s, "kind": "status", "text": str(summary["status"])})
    return sorted(events, key=lambda e: float(e.get("t_s", 0.0)))


def _send_events(rec, name: str, events: Sequence[Mapping], summary: Mapping, timelines: Timelines = Timelines()) -> int:
    import rerun as rr

    if not events:
        return 0
    t = np.array([float(e.get("t_s", 0.0)) for e in events])
    texts, levels = zip(*(_event_text(e, summary) for e in events))
    rec.send_columns(f"{run_root(name)}/events", indexes=timelines.columns(t),
                     columns=rr.TextLog.columns(text=[f"{name} {s}" for s in texts], level=list(levels)))
    return len(events)


def log_run(
    rec: "rr.RecordingStream",
    result: RunResult,
    runway: Runway | None = None,
    name: str = "run",
    *,
    geometry: ApproachGeometry | None = None,
    color_index: int = 0,
    marker_scale: float = MARKER_SCALE,
    wind_rate_hz: float = 5.0,
    wind_scale_ft_per_fps: float = WIND_SCALE_FT_PER_FPS,
    trail_max_points: int = 20000,
    scene: bool = True,
    t_align_s: float | None = None,
) -> None:
    """Log a whole run in columns under ``runs/<name>/`` (see the module docstring for paths).

    ``marker_scale`` enlarges the overview's marker of the 29.5 ft vehicle (the chase view shows
    it at true scale); wind arrows are decimated to ``wind_rate_hz`` and drawn
    ``wind_scale_ft_per_fps`` ft per fps; the trail keeps at most ``trail_max_points`` points.
    ``scene=False`` skips the shared static scene (runway, glideslopes, limits), e.g. when it was
    logged already. ``t_align_s`` also logs the run on ``time_to_touchdown`` = t_s - t_align_s.
    """
    import rerun as rr

    _check_name(name)
    rw = runway or RUNWAYS["KSC15"]
    cols = result.columns
    if "t_s" not in cols:
        raise ValueError(f"run {name!r}: RunResult has no 't_s' column")
    n = len(cols["t_s"])
    bad = [k for k, v in cols.items() if len(v) != n]
    if bad:
        raise ValueError(f"run {name!r}: columns {bad} do not have the length of t_s ({n})")
    g = _flown_geometry(geometry or ApproachGeometry(), result.summary.get("hac"), result.summary.get("approach"))
    tl = Timelines(t_align_s)
    if scene:
        log_scene(rec, rw, g)
        _log_limit_styles(rec)
    if n:
        _log_limits(rec, tl, np.array([cols["t_s"][0], cols["t_s"][-1]]))
    _log_run_static(rec, name, list(cols), color_index, marker_scale)
    side = g.hac_side if g.hac_side is not None else infer_hac_side(cols, result.phase_names)
    _log_hac(rec, g, side)
    energy = EnergyReference(side, g.hac_x_exit_ft, g.hac_rf_ft, g.hac_k_ftpdeg2, result.phase_names) if side in (-1, 1) else None
    _send_rows(rec, name, cols, rw, timelines=tl, wind_mask=decimation_mask(cols["t_s"], wind_rate_hz),
               wind_scale_ft_per_fps=wind_scale_ft_per_fps, energy_mask=decimation_mask(cols["t_s"], ENERGY_RATE_HZ), energy=energy)
    if n and all(k in cols for k in ("x_rwy_ft", "y_rwy_ft", "h_rwy_ft")):
        rec.log(f"{run_root(name)}/trail", rr.LineStrips3D([_trail_points(cols, trail_max_points)], colors=[_color(color_index, 0.8)]),
                static=True)
        _log_touchdown(rec, name, result.summary, cols, tl, color_index)
    t_end = float(cols["t_s"][-1]) if n else 0.0
    _send_events(rec, name, _events_with_status(result.summary, t_end), result.summary, tl)


# ----------------------------------------------------------------------------- blueprint
def _runs_columns(run_names: Sequence[str], columns) -> dict[str, tuple[str, ...]]:
    names = [_check_name(n) for n in run_names]
    if isinstance(columns, Mapping) and columns and set(columns) <= set(names):  # run -> its columns
        return {n: tuple(columns.get(n, ())) for n in names}
    cols = tuple(columns)
    return {n: cols for n in names}


def _plot_paths(spec: PlotSpec, runs: Mapping[str, Sequence[str]], only: str | None = None) -> list[str]:
    paths = []
    for n, cols in runs.items():
        if only is not None and n != only:
            continue
        groups = set(group_columns(cols)) if cols else None
        for g in spec.groups:
            if spec.derived:
                paths.append(f"/runs/{n}/derived/{g}")
            elif groups is None or g in groups:
                paths.append(f"/runs/{n}/ts/{g}")
    return paths


def timeseries_views(run_names: Sequence[str], columns=()) -> list[tuple[str, str, list[str]]]:
    """(tab, title, entity paths) of every time-series plot of the blueprint: the Tracking, Surfaces
    and Air data tabs overlay all runs; one Internals tab per run with autopilot telemetry holds the
    plots of the groups that run has (listed ``INTERNALS``, then one per unlisted ``ctl/<kind>``).
    ``columns``: the RunResult columns, the same for every run or a mapping run -> columns (without
    columns, every fixed plot is listed for every run)."""
    runs = _runs_columns(run_names, columns)
    out: list[tuple[str, str, list[str]]] = []
    for tab, specs in (("Tracking", TRACKING), ("Surfaces", SURFACE_PLOTS), ("Air data and energy", AIR_DATA)):
        for spec in specs:
            paths = _plot_paths(spec, runs)
            if paths:
                out.append((tab, spec.title, paths + ([f"/limits/{spec.limits}"] if spec.limits else [])))
    for n, cols in runs.items():
        present = [g for g in group_columns(cols) if g.startswith("ctl/")]
        listed = {g for s in INTERNALS for g in s.groups}
        specs = [s for s in INTERNALS if any(g in present for g in s.groups)]
        specs += [PlotSpec(f"Autopilot {g[4:]}", (g,)) for g in present if g not in listed]
        out += [(f"Internals: {n}", s.title, _plot_paths(s, {n: cols})) for s in specs]
    return out


def _ts_view(title: str, paths: Sequence[str]):
    """A plot without a legend (a legend of 4-10 series covers the curves): the tab's key view
    names the colours, and hovering a curve names its series."""
    import rerun.blueprint as rrb

    return rrb.TimeSeriesView(origin="/", contents=[f"+ {p}" for p in paths], name=title,
                              plot_legend=rrb.PlotLegend(visible=False))


_COLOR_NAMES = ("orange", "blue", "green", "magenta", "yellow", "cyan")


def key_text(run_names: Sequence[str]) -> str:
    """The key of every plot tab (Markdown, logged at ``/key``): which colour is which run, and how
    commands, responses and limits are drawn."""
    rows = "\n".join(f"- **{n}**: {_COLOR_NAMES[i % len(_COLOR_NAMES)]}" for i, n in enumerate(run_names))
    return (f"**Runs**\n\n{rows}\n\n**Lines**\n\n- command: light, thin\n- response / position: the run's colour, thick\n"
            "- a second member of a group (right flap, beta, q): a lighter shade\n- grey: position limits\n\n"
            "Hover a curve for its series; drag to zoom, double-click to reset.")


def log_key(rec, run_names: Sequence[str]) -> None:
    import rerun as rr

    rec.log("key", rr.TextDocument(key_text(run_names), media_type=rr.MediaType.MARKDOWN), static=True)


def _with_key(container, name: str):
    import rerun.blueprint as rrb

    return rrb.Horizontal(container, rrb.TextDocumentView(origin="/key", name="Key"), column_shares=[7, 1], name=name)


def _grid(views: Sequence, columns: int, name: str):
    """Views in rows of ``columns`` (a Vertical of Horizontals: every plot of equal size)."""
    import rerun.blueprint as rrb

    rows = [rrb.Horizontal(*views[i:i + columns]) for i in range(0, len(views), columns)]
    return rrb.Horizontal(*views, name=name) if len(rows) == 1 else rrb.Vertical(*rows, name=name)


def overview_eye(points_world: np.ndarray, focus_world: Sequence[float] = (-20000.0, 0.0, 0.0),
                 distance_ft: float = 95000.0) -> tuple[list[float], list[float]]:
    """(eye position, look target) of the overview: the eye ``distance_ft`` from ``focus_world`` (the
    approach: HAC, glideslopes, runway), on the far side of it from where the flights come from and
    above, looking back up their path: the approach fills the foreground, the TAEM leg recedes."""
    p = np.asarray(points_world, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(focus_world, dtype=np.float64)
    start = p[0] if len(p) else f + [-1.0, 0.0, 0.0]
    u = (start - f)[:2]
    u = u / max(float(np.hypot(*u)), 1.0)
    eye = f + distance_ft * np.array([-0.8 * u[0], -0.8 * u[1], 0.6])
    return eye.tolist(), f.tolist()


def flight_views(run_names: Sequence[str], overview: tuple[Sequence[float], Sequence[float]] | None = None) -> list:
    """The Flight tab's 3-D views: one chase view per run (true-scale vehicle, the eye tracking the
    run's body ``CHASE_EYE_OFFSET_FT`` away, wind arrows and touchdown labels) and one overview of
    the approach (scaled markers, name tags, trails, HAC and glideslopes; ``overview``: its eye
    position and look target, see ``overview_eye``)."""
    import rerun as rr
    import rerun.blueprint as rrb

    names = [_check_name(n) for n in run_names]
    chase = []
    for n in names:
        contents = ["+ /scene/**"] + [f"+ /runs/{m}/**" for m in names]
        contents += [f"- /runs/{m}/vehicle/attitude/marker" for m in names] + [f"- /runs/{m}/vehicle/tag" for m in names]
        contents += ["- /scene/labels", "- /scene/approach/hac_right/label", "- /scene/approach/hac_left/label"]  # the overview's
        chase.append(rrb.Spatial3DView(
            origin="/", contents=contents, name=f"Chase: {n} (true scale, ft)",
            eye_controls=rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, tracking_entity=f"/runs/{n}/vehicle/attitude/body",
                                           position=list(CHASE_EYE_OFFSET_FT), look_target=[0.0, 0.0, 0.0], eye_up=[0.0, 0.0, 1.0]),
            line_grid=rrb.LineGrid3D(visible=False), background=[20, 24, 32],
            defaults=[rr.LineStrips3D.from_fields(radii=[CHASE_LINE_RADIUS_FT])]))
    contents = ["+ /scene/**"] + [f"+ /runs/{m}/**" for m in names]
    contents += [f"- /runs/{m}/vehicle/attitude/body" for m in names] + [f"- /runs/{m}/vehicle/wind" for m in names]
    contents += [f"- /runs/{m}/touchdown/**" for m in names]
    eye = (rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=list(overview[0]), look_target=list(overview[1]), eye_up=[0.0, 0.0, 1.0])
           if overview is not None else None)
    return chase + [rrb.Spatial3DView(origin="/", contents=contents, name=f"Approach overview (vehicle x{MARKER_SCALE:g}, ft)",
                                      line_grid=rrb.LineGrid3D(visible=False), eye_controls=eye, background=[20, 24, 32],
                                      defaults=[rr.LineStrips3D.from_fields(radii=rr.Radius.ui_points(OVERVIEW_LINE_POINTS))])]


def blueprint(run_names: Sequence[str], columns=(), *, timeline: str = TIMELINE, active_tab: int | str | None = None,
              overview: tuple[Sequence[float], Sequence[float]] | None = None):
    """The replay's layout, organised by question in tabs (one Internals tab per run with autopilot
    telemetry): Flight (chase views and the overview), Tracking, Surfaces, Air data
    and energy, Internals, Events. Every plot overlays all runs (``timeseries_views``);
    ``timeline`` is the one the time panel shows (``flight_time`` or ``time_to_touchdown``)."""
    import rerun.blueprint as rrb

    names = [_check_name(n) for n in run_names]
    views = timeseries_views(names, columns)
    by_tab: dict[str, list] = {}
    for tab, title, paths in views:
        by_tab.setdefault(tab, []).append(_ts_view(title, paths))
    f3d = flight_views(names, overview)
    flight = rrb.Horizontal(rrb.Vertical(*f3d[:-1]) if len(f3d) > 2 else f3d[0], f3d[-1], column_shares=[1, 1], name="Flight")
    tabs = [flight]
    for tab, cols in (("Tracking", 1), ("Surfaces", 2), ("Air data and energy", 2)):
        if tab in by_tab:
            tabs.append(_with_key(_grid(by_tab[tab], cols, tab) if cols > 1 else rrb.Vertical(*by_tab[tab]), tab))
    for tab, vs in by_tab.items():
        if tab.startswith("Internals"):
            tabs.append(_with_key(_grid(vs, 3, tab), tab))
    tabs.append(rrb.TextLogView(origin="/", contents=[f"+ /runs/{n}/events/**" for n in names], name="Events"))
    return rrb.Blueprint(rrb.Tabs(*tabs, active_tab=active_tab), rrb.TimePanel(timeline=timeline, state="collapsed"),
                         collapse_panels=True)


# ----------------------------------------------------------------------------- live streaming
def _default_warn(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


class LiveStreamer:
    """Stream a flight to Rerun while it flies.

    ``sink``: "spawn" (start a native viewer), "connect" (``target`` = gRPC URL, default
    rerun+http://127.0.0.1:9876/proxy), "save" (``target`` = FILE.rrd), "serve" (an in-process
    gRPC server; ``target`` = port or None). The loop calls ``push(columns_slice)`` every ~N
    steps with the new rows (dict of equal-length arrays holding at least ``t_s``) or, cheaper,
    ``push_block(rows, names)`` (a 2-D array, one column per name), optionally
    ``event(t_s, kind, text)``, and ``close(result)`` at the end.

    Any error (viewer missing, no display, connection refused or severed, file unwritable)
    becomes one warning line; the streamer then disables itself (``enabled`` False, ``error``
    holds the reason) and every later call is a no-op, so the flight and its results go on.

    Cost: ``push`` copies the rows into a queue (one 2-D block per push); queued rows go out as
    one record batch (one entity per group) at the first push (the view appears at once), then when
    ``send_interval_s`` (default 1 s) of wall time has passed or ``max_buffer_rows`` rows are
    queued; a network sink is then flushed (so a dead sink is detected within one send). A
    file sink is not batched longer: the SDK encodes and writes each batch in its own threads
    while the flight goes on, so longer intervals only move that work after the flight. Each
    send costs a fixed overhead per entity (about 35 for the SMC: the groups, pose, wind) plus a
    little per row;
    ``push_wall_s`` accumulates the wall time spent in push, ``sends`` counts the batches,
    ``rows_pushed`` the rows sent. Measured numbers: docs/rerun.md.
    """

    def __init__(
        self,
        sink: str,
        target: str | os.PathLike | int | None = None,
        *,
        name: str = "flight",
        runway: Runway | None = None,
        geometry: ApproachGeometry | None = None,
        phase_names: Sequence[str] = (),
        color_index: int = 0,
        marker_scale: float = MARKER_SCALE,
        wind_rate_hz: float = 5.0,
        wind_scale_ft_per_fps: float = WIND_SCALE_FT_PER_FPS,
        trail_rate_hz: float = 1.0,
        trail_every_s: float = 2.0,
        flush_timeout_s: float = 2.0,
        send_interval_s: float = 1.0,
        max_buffer_rows: int = 20000,
        warn: Callable[[str], None] | None = None,
        application_id: str = APPLICATION_ID,
    ):
        if sink not in SINKS:
            raise ValueError(f"LiveStreamer sink = {sink!r}: allowed {', '.join(SINKS)}")
        self.sink, self.target, self.name = sink, target, _check_name(name)
        self.runway = runway or RUNWAYS["KSC15"]
        self.geometry = geometry or ApproachGeometry()
        self.phase_names = list(phase_names)
        self.color_index, self.marker_scale = color_index, marker_scale
        self.wind_rate_hz, self.wind_scale_ft_per_fps = wind_rate_hz, wind_scale_ft_per_fps
        self.trail_rate_hz, self.trail_every_s = trail_rate_hz, trail_every_s
        self.flush_timeout_s = flush_timeout_s
        if not send_interval_s >= 0.0 or max_buffer_rows < 1:
            raise ValueError(f"LiveStreamer: send_interval_s = {send_interval_s} must be >= 0 and max_buffer_rows = {max_buffer_rows} >= 1")
        self.send_interval_s, self.max_buffer_rows = send_interval_s, max_buffer_rows
        self._warn = warn or _default_warn
        self.enabled, self.error, self.url = True, None, None
        self.rows_pushed, self.pushes, self.push_wall_s = 0, 0, 0.0
        self._t_last: float | None = None
        self._t_trail_logged = -math.inf
        self._trail: list[np.ndarray] = []
        self._buffer: list[np.ndarray] = []  # 2-D blocks, one row per column of self._columns (column-major)
        self._buffered_rows = 0
        self._static_sent = False
        self._t_sent_wall = -math.inf
        self.sends = 0
        self._last_pos: np.ndarray | None = None
        self._columns: list[str] | None = None
        self._hac_side = self.geometry.hac_side
        self._energy: EnergyReference | None = None
        self._side_known = self._hac_side is not None
        self._logged_events: set[tuple] = set()
        self._rec = None
        try:
            import rerun as rr

            self._rec = rr.RecordingStream(application_id, recording_id=None)
            self._open_sink(rr)
            log_scene(self._rec, self.runway, self.geometry)
            _log_limit_styles(self._rec)
            _log_hac(self._rec, self.geometry, self._hac_side)
            log_key(self._rec, [self.name])
            if self.sink != "save":
                # a viewer shows the layout at once, and a dead sink is found now; a file gets
                # its blueprint (with the columns' views) at the first send, or at close
                self._rec.send_blueprint(blueprint([self.name]))
                self._rec.flush(timeout_sec=self.flush_timeout_s)
        except Exception as exc:  # noqa: BLE001 - any failure disables streaming, never the flight
            self._disable(exc)

    # -- sink
    def _open_sink(self, rr) -> None:
        rec = self._rec
        if self.sink == "save":
            if self.target is None:
                raise ValueError("save sink needs a file path (FILE.rrd)")
            rec.save(os.fspath(self.target))
        elif self.sink == "connect":
            url = str(self.target) if self.target else DEFAULT_CONNECT_URL
            _probe_grpc(url)
            rec.connect_grpc(url)
            self.url = url
        elif self.sink == "spawn":
            _check_display("use --rerun-save FILE.rrd or --rerun-serve")
            rec.spawn(connect=True, hide_welcome_screen=True)
        elif self.sink == "serve":
            port = int(self.target) if self.target not in (None, "") else None
            self.url = rec.serve_grpc(grpc_port=port)
            self._warn(f"flightctl: rerun: serving the flight at {self.url} (view it with: rerun --connect {self.url})")

    def _disable(self, exc: BaseException | str) -> None:
        if not self.enabled:
            return
        self.enabled = False
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        self.error = reason
        self._rec = None  # drop the stream; no disconnect (a dead gRPC sink would block ~5 s)
        self._warn(f"flightctl: warning: rerun streaming ({self.sink}) disabled: {reason}; the flight continues and its results are kept")

    # -- data
    def push(self, columns_slice: Mapping[str, np.ndarray]) -> None:
        """Queue new rows (equal-length arrays; ``t_s`` required; copied, so the loop may reuse
        its buffers). Queued rows are sent in one batch per group at the first push, then when
        ``send_interval_s`` of wall time has passed since the last send or ``max_buffer_rows``
        are queued. No-op when disabled."""
        if not self.enabled:
            return
        t0 = time.perf_counter()
        try:
            cols = {k: np.asarray(v, dtype=np.float64) for k, v in columns_slice.items()}
            if "t_s" not in cols:
                raise ValueError("push: the slice has no 't_s' column")
            n = len(cols["t_s"])
            if n == 0:
                return
            if any(v.ndim != 1 or len(v) != n for v in cols.values()):
                raise ValueError("push: columns must be 1-D arrays of the length of t_s")
            self._check_columns(cols)
            self._queue(np.stack([cols[c] for c in self._columns]), t0)  # a copy, column-major
        except Exception as exc:  # noqa: BLE001
            self._disable(exc)
        finally:
            self.push_wall_s += time.perf_counter() - t0

    def push_block(self, rows: np.ndarray, names: Sequence[str]) -> None:
        """Queue new rows given as one 2-D array (rows x columns, column j named ``names[j]``;
        ``t_s`` among them; copied). The same as ``push`` of its columns, without building and
        checking one array per column: the flight loop's way."""
        if not self.enabled:
            return
        t0 = time.perf_counter()
        try:
            rows = np.asarray(rows, dtype=np.float64)
            if rows.ndim != 2 or rows.shape[1] != len(names):
                raise ValueError(f"push_block: rows of shape {rows.shape} for {len(names)} names")
            if "t_s" not in names:
                raise ValueError("push_block: no 't_s' among the names")
            if len(rows) == 0:
                return
            if self._columns is None or list(names) != self._columns:
                self._check_columns(names)
                if list(names) != self._columns:  # the same set in another order
                    rows = rows[:, [list(names).index(c) for c in self._columns]]
            # transposed while the block is small (cache-friendly): the send then slices columns
            self._queue(np.array(rows.T, order="C"), t0)
        except Exception as exc:  # noqa: BLE001
            self._disable(exc)
        finally:
            self.push_wall_s += time.perf_counter() - t0

    def _check_columns(self, names) -> None:
        if self._columns is None:
            self._columns = list(names)
        elif set(names) != set(self._columns):
            diff = sorted(set(names) ^ set(self._columns))
            raise ValueError(f"push: the column set changed between pushes ({', '.join(diff[:5])})")

    def _queue(self, block: np.ndarray, t0: float) -> None:
        self._buffer.append(block)
        self._buffered_rows += block.shape[1]
        self.pushes += 1
        if self._buffered_rows >= self.max_buffer_rows or t0 - self._t_sent_wall >= self.send_interval_s:
            self._send_buffer()

    def _send_buffer(self) -> None:
        if not self._buffer:
            return
        by_column = self._buffer[0] if len(self._buffer) == 1 else np.concatenate(self._buffer, axis=1)
        self._buffer.clear()
        self._buffered_rows = 0
        cols = {k: by_column[j] for j, k in enumerate(self._columns)}  # contiguous rows
        t = cols["t_s"]
        rec = self._rec
        if not self._static_sent:
            _log_run_static(rec, self.name, self._columns, self.color_index, self.marker_scale)
            rec.send_blueprint(blueprint([self.name], self._columns))
            self._static_sent = True
            self._set_side(self._hac_side or _initial_hac_side(cols, self.geometry), redraw=False)
        if self.phase_names and not self._side_known:
            side = infer_hac_side(cols, self.phase_names)
            if side is not None:
                self._side_known = True
                self._set_side(side, redraw=True)
        tl = Timelines()
        _log_limits(rec, tl, t[[0, -1]])
        _send_rows(rec, self.name, cols, self.runway, timelines=tl, wind_mask=decimation_mask(t, self.wind_rate_hz, self._t_last),
                   wind_scale_ft_per_fps=self.wind_scale_ft_per_fps,
                   energy_mask=decimation_mask(t, ENERGY_RATE_HZ, self._t_last), energy=self._energy)
        if all(k in cols for k in ("x_rwy_ft", "y_rwy_ft", "h_rwy_ft")):
            m = decimation_mask(t, self.trail_rate_hz, self._t_last)
            if m.any():
                self._trail.append(to_world(cols["x_rwy_ft"][m], cols["y_rwy_ft"][m], cols["h_rwy_ft"][m]))
            self._last_pos = to_world(cols["x_rwy_ft"][-1:], cols["y_rwy_ft"][-1:], cols["h_rwy_ft"][-1:])
            if t[-1] - self._t_trail_logged >= self.trail_every_s:
                self._log_trail(static=False, t_s=float(t[-1]))
                self._t_trail_logged = float(t[-1])
        self._t_last = float(t[-1])
        self.rows_pushed += len(t)
        self.sends += 1
        if self.sink != "save":
            # a network sink is flushed so that a dead viewer is detected now; a file sink is
            # left to the SDK's background batcher and flushed once, in close()
            rec.flush(timeout_sec=self.flush_timeout_s)
        self._t_sent_wall = time.perf_counter()

    def _set_side(self, side: int | None, redraw: bool) -> None:
        """The HAC side: the energy reference follows it; ``redraw`` draws that side's HAC alone."""
        g = self.geometry
        self._hac_side = side
        self._energy = EnergyReference(side, g.hac_x_exit_ft, g.hac_rf_ft, g.hac_k_ftpdeg2, self.phase_names) if side in (-1, 1) else None
        if redraw and side in (-1, 1):
            import rerun as rr

            self._rec.log(f"scene/approach/hac_{'left' if side > 0 else 'right'}", rr.Clear(recursive=True), static=True)
            _log_hac(self._rec, g, side)

    def _log_trail(self, static: bool, t_s: float | None = None) -> None:
        import rerun as rr

        if not self._trail:
            return
        pts = np.vstack(self._trail + ([self._last_pos] if self._last_pos is not None else []))
        strip = rr.LineStrips3D([pts], colors=[_color(self.color_index, 0.8)])
        if static:
            self._rec.log(f"{run_root(self.name)}/trail", strip, static=True)
        else:
            self._rec.set_time(TIMELINE, duration=t_s)
            self._rec.log(f"{run_root(self.name)}/trail", strip)

    def event(self, t_s: float, kind: str, text: str, summary: Mapping | None = None) -> None:
        """Log one event (phase, gust_start, gust_end, touchdown, status) as a TextLog."""
        self.events([{"t_s": t_s, "kind": kind, "text": text}], summary)

    def events(self, events: Sequence[Mapping], summary: Mapping | None = None) -> None:
        if not self.enabled:
            return
        try:
            new = [e for e in events if _event_key(e) not in self._logged_events]
            _send_events(self._rec, self.name, new, summary or {})
            self._logged_events.update(_event_key(e) for e in new)
        except Exception as exc:  # noqa: BLE001
            self._disable(exc)

    def close(self, result: RunResult | None = None) -> None:
        """Log the result's events not yet sent (with touchdown conditions and the final
        status), the final static trail, then flush and release the sink."""
        if not self.enabled:
            return
        try:
            self._send_buffer()
            if not self._static_sent and self.sink == "save":
                self._rec.send_blueprint(blueprint([self.name]))  # no rows were pushed
            if result is not None:
                t_end = float(result.columns["t_s"][-1]) if len(result) else (self._t_last or 0.0)
                self.events(_events_with_status(result.summary, t_end), result.summary)
                hac = result.summary.get("hac")
                if self.enabled and hac and hac.get("side") in (-1, 1):  # the HAC the guidance flew
                    self.geometry = _flown_geometry(self.geometry, hac)
                    self._set_side(int(hac["side"]), redraw=True)
                if self.enabled and len(result):
                    _log_touchdown(self._rec, self.name, result.summary, result.columns, Timelines(), self.color_index)
            if self.enabled:
                self._log_trail(static=True)
                self._rec.flush(timeout_sec=self.flush_timeout_s)
                if self.sink != "serve":
                    self._rec.disconnect()
        except Exception as exc:  # noqa: BLE001
            self._disable(exc)

    def __enter__(self) -> "LiveStreamer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _initial_hac_side(cols: Mapping[str, np.ndarray], geometry: ApproachGeometry) -> int | None:
    """The side the TAEM guidance chooses at its reset from the first recorded state
    (``TaemGuidance.choose_side``; a scenario may force the other, found later from the HAC phase)."""
    from types import SimpleNamespace

    from flightctl.guidance.taem import TaemGuidance

    if not all(k in cols and len(cols[k]) for k in ("x_rwy_ft", "y_rwy_ft", "h_rwy_ft", "vtas_fps")):
        return None
    s = SimpleNamespace(**{k: float(cols[k][0]) for k in ("x_rwy_ft", "y_rwy_ft", "h_rwy_ft", "vtas_fps")})
    return TaemGuidance(x_hac_exit_ft=geometry.hac_x_exit_ft, rf_ft=geometry.hac_rf_ft, k_ftpdeg2=geometry.hac_k_ftpdeg2).choose_side(s)


def _event_key(e: Mapping) -> tuple:
    return (round(float(e.get("t_s", 0.0)), 6), str(e.get("kind", "")), str(e.get("text", "")))


def _check_display(hint: str) -> None:
    """A native viewer needs a display; without one the SDK would wait ~10 s for it to fail."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RuntimeError(f"no display (DISPLAY and WAYLAND_DISPLAY unset) to spawn a Rerun viewer; {hint}")


def _probe_grpc(url: str, timeout_s: float = 1.0) -> None:
    """Fail fast (instead of the SDK's 5 s retry) when nothing listens at the URL."""
    u = urlparse(url)
    host, port = u.hostname, u.port
    if not host or not port:
        raise ValueError(f"rerun URL {url!r}: expected rerun+http://HOST:PORT/proxy")
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as exc:
        raise RuntimeError(f"no Rerun viewer/server at {url} ({exc.strerror or exc}); start one with `rerun` or use --rerun-save FILE.rrd") from None


def load_sdk():
    """Import the Rerun SDK (about 0.5 s the first time); returns the module."""
    import rerun as rr

    return rr


# ----------------------------------------------------------------------------- replay
def _runway_of(summary: Mapping) -> Runway:
    for cand in (summary.get("runway"), (summary.get("scenario") or {}).get("runway") if isinstance(summary.get("scenario"), Mapping) else None):
        rid = cand.get("id") if isinstance(cand, Mapping) else cand
        if isinstance(rid, str) and rid in RUNWAYS:
            return RUNWAYS[rid]
    return RUNWAYS["KSC15"]


ALIGNS = ("flight", "touchdown")


def _approach_focus(results: Sequence[RunResult], geometry: ApproachGeometry | None) -> list[float]:
    """World point midway between the first run's HAC centre and the runway threshold."""
    g = _flown_geometry(geometry or ApproachGeometry(), results[0].summary.get("hac") if results else None)
    side = g.hac_side if g.hac_side in (-1, 1) else 0
    return to_world(0.5 * g.hac_x_exit_ft, 0.5 * side * g.hac_rf_ft, 0.0).tolist()


def touchdown_time_s(result: RunResult, where: str = "run") -> float:
    """The time a run is aligned on with ``--align touchdown``: its touchdown (main-gear contact), or
    for a flight that crashed, the crash (its last row: the monitor ends it at that step)."""
    td = result.summary.get("touchdown") or {}
    if isinstance(td.get("t_s"), (int, float)):
        return float(td["t_s"])
    status = str(result.summary.get("status", ""))
    if status.startswith("crashed") and len(result):
        return float(result.columns["t_s"][-1])
    raise ValueError(f"{where}: no touchdown to align on (status {status or 'unknown'}); "
                     "--align allows flight (any run) or touchdown (runs that touched down or crashed)")


@dataclass
class Replay:
    """What ``replay`` built: the recording stream, the run names, and the web viewer's address
    (``web=True``: open ``web_url`` in a browser; the data are served from ``grpc_url``)."""

    recording: "rr.RecordingStream"
    run_names: list[str]
    web_url: str | None = None
    grpc_url: str | None = None

    @property
    def recording_id(self) -> str:
        return str(self.recording.get_recording_id())


def replay(
    run_dirs: Sequence[str | os.PathLike],
    save: str | os.PathLike | None = None,
    spawn: bool = False,
    *,
    names: Sequence[str] | None = None,
    geometry: ApproachGeometry | None = None,
    recording: "rr.RecordingStream | None" = None,
    align: str = "flight",
    web: bool = False,
    web_port: int = 9090,
    grpc_port: int = 9876,
) -> Replay:
    """Build one recording from saved run directories (``RunResult.load``), runs overlaid as
    ``runs/<name>`` (name: the directory name, sanitised and made unique, or ``names``) and in sync
    on ``flight_time``; ``align="touchdown"`` also puts each on ``time_to_touchdown`` (t - its
    touchdown time, ``touchdown_time_s``), the timeline the viewer then shows.
    ``save`` writes FILE.rrd (with the blueprint); ``spawn`` opens a native viewer; ``web`` serves the
    recording over gRPC (``grpc_port``) and Rerun's web viewer over HTTP (``web_port``), both on this
    machine, for as long as the process lives (``Replay.web_url`` is the address to open)."""
    import rerun as rr

    dirs = [Path(d) for d in run_dirs]
    if align not in ALIGNS:
        raise ValueError(f"replay: --align {align!r}: allowed {', '.join(ALIGNS)}")
    if web and (spawn or save is not None):
        raise ValueError("replay: --web serves the recording; it does not combine with --save or --spawn")
    if spawn:
        _check_display("use --save FILE.rrd and open it elsewhere with: rerun FILE.rrd, or --web")
    if not dirs:
        raise ValueError("replay: run_dirs is empty; give at least one run directory")
    if names is not None and len(names) != len(dirs):
        raise ValueError(f"replay: {len(names)} names for {len(dirs)} run directories")
    results = [RunResult.load(d) for d in dirs]
    offsets = [touchdown_time_s(r, f"replay --align touchdown: run {d}") if align == "touchdown" else None
               for r, d in zip(results, dirs)]
    run_names: list[str] = []
    for i, d in enumerate(dirs):
        base = _check_name(names[i]) if names is not None else sanitize_name(d.resolve().name)
        nm, k = base, 2
        while nm in run_names:
            nm, k = f"{base}_{k}", k + 1
        run_names.append(nm)
    tracks = [to_world(r["x_rwy_ft"], r["y_rwy_ft"], r["h_rwy_ft"]) for r in results
              if len(r) and all(k in r.columns for k in ("x_rwy_ft", "y_rwy_ft", "h_rwy_ft"))]
    bp = blueprint(run_names, {nm: list(r.columns) for nm, r in zip(run_names, results)},
                   timeline=TIMELINE_TOUCHDOWN if align == "touchdown" else TIMELINE,
                   overview=overview_eye(np.vstack(tracks), _approach_focus(results, geometry)) if tracks else None)
    rec = recording or rr.RecordingStream(APPLICATION_ID)
    out = Replay(rec, run_names)
    if web:
        out.grpc_url = rec.serve_grpc(grpc_port=grpc_port, default_blueprint=bp)
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=out.grpc_url)
        out.web_url = f"http://127.0.0.1:{web_port}/?url={quote(out.grpc_url, safe='')}"
    elif save is not None and spawn:
        rr.spawn(connect=False, recording=rec)
        rec.set_sinks(rr.GrpcSink(), rr.FileSink(os.fspath(save)), default_blueprint=bp)
    elif save is not None:
        rec.save(os.fspath(save), default_blueprint=bp)
    elif spawn:
        rec.spawn(connect=True, default_blueprint=bp)
    else:
        rec.send_blueprint(bp)
    log_key(rec, run_names)
    for i, (res, nm, t0) in enumerate(zip(results, run_names, offsets)):
        log_run(rec, res, _runway_of(res.summary), nm, geometry=geometry, color_index=i, scene=(i == 0), t_align_s=t0)
    rec.flush()
    if save is not None:
        rec.disconnect()
    return out


__all__ = [
    "ApproachGeometry",
    "LiveStreamer",
    "Replay",
    "TIMELINE",
    "TIMELINE_TOUCHDOWN",
    "attitude_quaternions_xyzw",
    "blueprint",
    "column_group",
    "group_columns",
    "hac_ground_track",
    "lifting_body_mesh",
    "load_sdk",
    "log_run",
    "log_scene",
    "replay",
    "timeseries_entity",
    "timeseries_instance",
    "timeseries_views",
    "touchdown_time_s",
    "to_world",
    "wind_world",
]
