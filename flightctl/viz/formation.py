"""Rerun recording of a formation run (``flightctl formation --rerun``; rerun-sdk 0.41).

It reads what ran (the run directory's columns and pulse window) and never drives the simulation.
Frame: the leader's Hill frame in km, x radial, y along the track, z normal to the orbit (right
handed, ``ViewCoordinates.RIGHT_HAND_Z_UP``), the leader at the origin. Timeline ``flight_time``
(seconds since the start, as the HL-20 recordings, docs/rerun.md).

| path | content |
|---|---|
| `/formation/leader` | `Points3D` at the origin (static) |
| `/formation/reference` | `LineStrips3D` the reference ellipse, eqs. 8.64-8.66 (static) |
| `/formation/follower` | `Points3D` columns: the follower at every recorded row |
| `/formation/trail` | `LineStrips3D` the whole path (static) |
| `/formation/thrust` | `Arrows3D` columns at the follower: the applied specific force, drawn 1 km per mm/s^2 |
| `/formation/ts/error` | `Scalars` columns: e_x, e_y, e_z (km) |
| `/formation/ts/command` | `Scalars` columns: u_cmd_x, u_cmd_y, u_cmd_z (mm/s^2) |
| `/formation/ts/firings/<axis>` | `Scalars` columns: the thruster level fired in the pulse window (mm/s^2), one row per pulse edge |
"""

from __future__ import annotations

import math
import os
import numpy as np

from flightctl.formation import Ellipse, FormationRun
from flightctl.formation.thrusters import pulse_train
from flightctl.viz.rerun import APPLICATION_ID, TIMELINE, _check_display

AXES = ("x", "y", "z")
ROOT = "/formation"
THRUST_KM_PER_MPS2 = 1000.0  # arrow length: 1 km per mm/s^2


def ellipse_points(ellipse: Ellipse, n: int = 361) -> np.ndarray:
    tau = np.linspace(0.0, 2.0 * math.pi, n)
    return np.array([ellipse.state(t)[:3] for t in tau])


def log_formation(rec, run: FormationRun) -> None:
    """Log one formation run: its recorded columns and its pulse window."""
    import rerun as rr

    columns, window, cfg = run.columns, run.window, run.config
    t = np.asarray(columns["t_s"], dtype=np.float64)
    pos = np.stack([columns[f"{a}_km"] for a in AXES], axis=1)
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log(f"{ROOT}/leader", rr.Points3D([[0.0, 0.0, 0.0]], radii=0.01, colors=[[0, 0, 0]], labels=["leader"]), static=True)
    rec.log(f"{ROOT}/reference", rr.LineStrips3D([ellipse_points(cfg.reference)], colors=[[220, 40, 40]],
                                                 labels=["reference"]), static=True)
    rec.log(f"{ROOT}/trail", rr.LineStrips3D([pos], colors=[[40, 90, 200]], radii=rr.Radius.ui_points(0.8)), static=True)
    tc = [rr.TimeColumn(TIMELINE, duration=t)]
    rec.send_columns(f"{ROOT}/follower", indexes=tc, columns=rr.Points3D.columns(positions=pos, radii=np.full(len(t), 0.008)))
    thrust = np.stack([columns[f"u_{a}_mps2"] for a in AXES], axis=1) * THRUST_KM_PER_MPS2
    rec.send_columns(f"{ROOT}/thrust", indexes=tc, columns=rr.Arrows3D.columns(vectors=thrust, origins=pos))
    err = np.stack([columns[f"e_{a}_km"] for a in AXES], axis=1)
    cmd = np.stack([columns[f"u_cmd_{a}_mps2"] for a in AXES], axis=1) * 1000.0
    for name, values in (("error", err), ("command", cmd)):
        rec.log(f"{ROOT}/ts/{name}", rr.SeriesLines(names=[f"{name} {a}" for a in AXES]), static=True)
        rec.send_columns(f"{ROOT}/ts/{name}", indexes=tc, columns=rr.Scalars.columns(scalars=values))
    if len(window.get("t_s", ())):
        for a in AXES:
            te, ye = pulse_train(window["t_s"], window[f"level_{a}_mps2"], window[f"on_{a}"], cfg.step_s,
                                 cfg.pulses_per_step)
            if len(te):
                rec.log(f"{ROOT}/ts/firings/{a}", rr.SeriesLines(names=[f"thruster {a}"]), static=True)
                rec.send_columns(f"{ROOT}/ts/firings/{a}", indexes=[rr.TimeColumn(TIMELINE, duration=te)],
                                 columns=rr.Scalars.columns(scalars=ye * 1000.0))


def blueprint():
    import rerun.blueprint as rrb

    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(origin=ROOT, name="Relative orbit (km)",
                          contents=[f"+ {ROOT}/leader", f"+ {ROOT}/reference", f"+ {ROOT}/trail",
                                    f"+ {ROOT}/follower", f"+ {ROOT}/thrust"]),
        rrb.Vertical(rrb.TimeSeriesView(origin=f"{ROOT}/ts/error", name="Error (km)"),
                     rrb.TimeSeriesView(origin=f"{ROOT}/ts/command", name="Command (mm/s^2)"),
                     rrb.TimeSeriesView(origin=f"{ROOT}/ts/firings", name="Thruster firings (mm/s^2)")),
        column_shares=[3, 2]), collapse_panels=True)


def record_formation(run: FormationRun, save: str | os.PathLike | None = None):
    """A recording of ``run``: written to ``save`` (FILE.rrd), or sent to a newly spawned viewer."""
    import rerun as rr

    if save is None:
        _check_display("use --rerun-save FILE.rrd and open it elsewhere with: rerun FILE.rrd")
    rec = rr.RecordingStream(APPLICATION_ID)
    bp = blueprint()
    if save is not None:
        rec.save(os.fspath(save), default_blueprint=bp)
    else:
        rec.spawn(connect=True, default_blueprint=bp)
    log_formation(rec, run)
    rec.flush()
    if save is not None:
        rec.disconnect()
    return rec
