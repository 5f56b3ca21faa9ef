"""The formation run (seed sec. 8.5): fly :func:`flightctl.formation.simulate`, summarise it and write
the run directory (docs/formation.md).

``DIR/timeseries.parquet``  one row every ``record_every_s`` (default 60 s): time, follower and
                            reference positions, errors, sliding variables, commanded and applied
                            specific force, the disturbance and its estimate, the cumulative delta-V;
``DIR/pulses.parquet``      every board-computer sample of a 5-s window in the steady state (6 h in): the
                            command, the thruster level fired and its share of each PWM period;
``DIR/summary.json``        the summary (:func:`summarise`) and the run's settings;
``DIR/control.png``, ``DIR/pwm.png``, ``DIR/trajectory.png``, ``DIR/errors.png``
                            figures like the seed's Figs. 8.13, 8.14, 8.15 and the errors.

Everything is written atomically after the run; bad settings raise ValueError before anything is
flown or written.
"""

from __future__ import annotations

import dataclasses
import io
import math
import time
from pathlib import Path

import numpy as np

from flightctl import __version__
from flightctl.flight.results import RunResult, _atomic_write
from flightctl.formation import TAU_S, FormationConfig, FormationRun, simulate
from flightctl.formation.loop import AXES, WEEK_S
from flightctl.formation.thrusters import pulse_train

PULSES_FILE = "pulses.parquet"
FIGURES = ("control.png", "pwm.png", "trajectory.png", "errors.png")
JSON_FIELDS = ("controller", "pwm", "ss_error_km", "dv_week_mps", "duty_cycle")


def summarise(run: FormationRun, wall_s: float | None = None) -> dict:
    """The summary: the fields ``--json`` prints first (``JSON_FIELDS``), then per-axis detail and settings.

    ``ss_error_km``: per axis the largest |reference - follower| over every sample after the
    transient; ``dv_week_mps``: delta-V of all six thrusters over the run, scaled to one week
    (the run's own number when it lasts 7 days); ``duty_cycle``: the mean over the three axes of
    the time-average of |applied force| / a_max, i.e. the share of time a thruster fires (for the
    continuous law without PWM: its mean throttle).
    """
    cfg = run.config
    run_s = run.steps * cfg.step_s
    week = WEEK_S / run_s
    dv_axis = {a: run.dv_mps[a] * week for a in AXES}
    summary = {
        "controller": cfg.controller,
        "pwm": bool(cfg.pwm),
        "ss_error_km": dict(run.ss_error_km),
        "dv_week_mps": sum(dv_axis.values()),
        "duty_cycle": sum(run.duty_cycle.values()) / 3.0,
        "dv_week_axis_mps": dv_axis,
        "dv_run_axis_mps": dict(run.dv_mps),
        "duty_cycle_axis": dict(run.duty_cycle),
        "firings_per_hour_axis": {a: run.firings[a] * 3600.0 / run_s for a in AXES},
        "days": cfg.days,
        "step_s": cfg.step_s,
        "steps": run.steps,
        "transient_tau": cfg.transient_tau,
        "transient_s": cfg.transient_tau * TAU_S,
        "tau_s": TAU_S,
        "thrusters": dataclasses.asdict(cfg.thrusters),
        "observer_substeps": cfg.observer_substeps,
        "metadata": {"flightctl": __version__, "case": "seed sec. 8.5 satellite formation"},
    }
    if cfg.controller == "conventional":
        summary["conventional_dead_band_km_tau"] = cfg.conventional_dead_band()
    if cfg.controller == "super-twisting":
        summary["super_twisting_L"] = cfg.super_twisting_L
    if wall_s is not None:
        summary["metadata"]["wall_s"] = round(wall_s, 2)
    return summary


def json_summary(summary: dict) -> dict:
    """The fields ``flightctl formation --json`` prints."""
    return {k: summary[k] for k in JSON_FIELDS}


def run_formation(cfg: FormationConfig, out: str | Path | None) -> tuple[FormationRun, dict]:
    """Fly ``cfg``; write the run directory ``out`` (if given). Returns the run and its summary."""
    cfg.validate()
    t0 = time.perf_counter()
    run = simulate(cfg)
    summary = summarise(run, time.perf_counter() - t0)
    if out is not None:
        write_run(run, summary, Path(out))
    return run, summary


def write_run(run: FormationRun, summary: dict, out: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    figs = {name: draw(run) for name, draw in zip(FIGURES, (fig_control, fig_pwm, fig_trajectory, fig_errors))}
    result = RunResult(columns=run.columns, summary=summary)
    result.save(out)
    window = pa.table({k: pa.array(v) for k, v in run.window.items()})
    _atomic_write(out / PULSES_FILE, lambda p: pq.write_table(window, p))
    for name, png in figs.items():
        _atomic_write(out / name, lambda p, png=png: Path(p).write_bytes(png))


# ----------------------------------------------------------------------------- figures
def _png(fig) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _title(run: FormationRun) -> str:
    cfg = run.config
    name = {"smdo": "SMC/SMDO", "super-twisting": "SMC/super-twisting SMDO", "conventional": "conventional SMC"}[cfg.controller]
    return f"{name}{' with PWM' if cfg.pwm else ''}, board step {cfg.step_s:g} s"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig_control(run: FormationRun) -> bytes:
    """Like Fig. 8.13: the commanded specific force per axis (km/s^2) against time."""
    plt = _pyplot()
    c = run.columns
    t_h = c["t_s"] / 3600.0
    fig, axes = plt.subplots(3, 1, figsize=(9, 6.5), sharex=True)
    for ax, a in zip(axes, AXES):
        ax.plot(t_h, c[f"u_cmd_{a}_mps2"] / 1000.0, lw=0.8, label=f"u_{a} command")
        ax.plot(t_h, -c[f"d_{a}_mps2"] / 1000.0, lw=0.6, ls="--", color="0.5", label=f"-d_{a}")
        ax.set_ylabel(f"u_{a} (km/s$^2$)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("t (h)")
    fig.suptitle(f"Control, {_title(run)} (one sample a minute)")
    return _png(fig)


def fig_pwm(run: FormationRun) -> bytes:
    """Like Fig. 8.14: the thruster pulses (or the applied force) over the window, in original time."""
    plt = _pyplot()
    w = run.window
    cfg = run.config
    fig, axes = plt.subplots(3, 1, figsize=(9, 6.5), sharex=True)
    if len(w.get("t_s", ())) == 0:
        for ax in axes:
            ax.text(0.5, 0.5, "the run ended before the pulse window", ha="center", transform=ax.transAxes)
        return _png(fig)
    t0 = float(w["t_s"][0])
    t = w["t_s"] - t0
    for ax, a in zip(axes, AXES):
        ts, ys = pulse_train(t, w[f"level_{a}_mps2"], w[f"on_{a}"], cfg.step_s, cfg.pulses_per_step)
        ts, ys = np.concatenate(([t[0]], ts, [t[-1] + cfg.step_s])), np.concatenate(([0.0], ys, [0.0]))
        ax.plot(ts, ys / 1000.0, lw=0.7, label="thruster")
        u = w[f"u_cmd_{a}_mps2"] / 1000.0
        ax.step(np.append(t, t[-1] + cfg.step_s), np.append(u, u[-1]), where="post", lw=1.2, color="tab:red",
                label="command (held over the board step)")
        ax.set_ylabel(f"u_{a} (km/s$^2$)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel(f"t - {t0:.0f} s (s)")
    fig.suptitle(f"Thrusters, {_title(run)}")
    return _png(fig)


def fig_trajectory(run: FormationRun) -> bytes:
    """Like Fig. 8.15: the follower's path about the leader and the reference ellipse (km)."""
    plt = _pyplot()
    c = run.columns
    fig = plt.figure(figsize=(7, 6.5))
    ax = fig.add_subplot(projection="3d")
    tau = np.linspace(0.0, 2.0 * math.pi, 361)
    ref = np.array([run.config.reference.state(x)[:3] for x in tau])
    ax.plot(c["x_km"], c["y_km"], c["z_km"], lw=0.6, label="follower")
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "--", lw=1.2, color="tab:red", label="reference ellipse")
    ax.scatter([0.0], [0.0], [0.0], color="k", s=12, label="leader")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.set_zlabel("z (km)")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title(f"Relative orbit, {_title(run)}", fontsize=9)
    return _png(fig)


def fig_errors(run: FormationRun) -> bytes:
    """|e| per axis (log scale), with the transient's end and the steady-state bounds."""
    plt = _pyplot()
    c = run.columns
    t_h = c["t_s"] / 3600.0
    fig, ax = plt.subplots(figsize=(9, 4))
    for a in AXES:
        ax.semilogy(t_h, np.maximum(np.abs(c[f"e_{a}_km"]), 1e-12), lw=0.7, label=f"|e_{a}|")
        ax.axhline(run.ss_error_km[a], lw=0.6, ls=":", color="0.3")
    ax.axvline(run.config.transient_tau * TAU_S / 3600.0, color="0.5", lw=0.8, ls="--", label="end of transient")
    ax.set_ylim(bottom=1e-2 * min(run.ss_error_km.values()))
    ax.set_xlabel("t (h)")
    ax.set_ylabel("|reference - follower| (km)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="upper right", fontsize=7, ncol=4)
    ax.set_title(f"Tracking error, {_title(run)}", fontsize=9)
    return _png(fig)
