"""Comparison report: reads saved run results, computes metrics with :mod:`flightctl.analysis.metrics`,
draws figures (matplotlib, Agg) and writes ``report.html`` (self-contained, figures embedded as
base64 PNG), ``report.md`` (figures beside it in ``figures/``), ``metrics.csv`` and
``metrics.json`` into one directory.

The report never flies: it reads :class:`flightctl.flight.results.RunResult` objects (or run
directories). Every number it shows is computed once per run by :func:`flightctl.analysis.metrics.run_metrics`
(and :func:`flightctl.analysis.metrics.compare` for the two-controller ratios); the tables, the headline,
the CSV and the JSON all print that same dict.

A *case* is one scenario; it holds one run per controller. Controllers are ordered as given
(``controllers=``), else SMC first, PID second, others alphabetically; the headline ratio is
``first / other`` (< 1: the first controller has the smaller error).

Gust window: the first ``gust_start`` event of the run (the flight loop's event kind), else the
metrics module's own rule (:func:`flightctl.analysis.metrics.gust_window_start`); the window is
``[t0, t0 + window_s]`` (default 20 s).

Heading-alignment cone on the ground track: drawn when the run summary carries
``summary["hac"]`` (or ``summary["metadata"]["hac"]``) with keys ``x_exit_ft`` (HAC exit point on
the centreline), ``rf_ft``, ``k_ftpdeg2`` and ``side`` (+1 right, -1 left), optionally
``turn_deg`` (spiral extent, default 360); omitted otherwise.

Atomicity: the output directory is created and probed for writing before anything is drawn;
everything is written into a temporary directory inside it (``.report.<pid>.<token>.tmp``,
:func:`flightctl.flight.results.temporary_path`), then moved into place file by file
(``os.replace``), ``report.html`` last; on an error nothing of the new report is left behind, and
a temporary directory left by a killed writer is removed by the next report into that directory.
Files get the normal mode (0644 under the usual umask).
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
import os
import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from flightctl.analysis import metrics as M
from flightctl.flight.events import FAULT, FAULT_EVENT_KINDS
from flightctl.flight.parts.recorder import STATE_COLUMNS, SURFACE_COLUMNS
from flightctl.flight.results import (TIMESERIES_FILE, RunResult, _jsonable, clean_stale_temporaries, make_temporary_dir,
                                      prepare_output_dir)

REPORT_COLUMNS = STATE_COLUMNS + SURFACE_COLUMNS
"""The columns the report reads: every column a flight records."""
RUNWAY_LENGTH_FT = 15000.0
RUNWAY_WIDTH_FT = 300.0
CONTROLLER_ORDER = ("smc", "pid")
CHANNEL_LABELS = {"nz": ("Nz", "nz_g", "nz_cmd_g", "g"),
                  "phi": ("roll angle", "phi_deg", "phi_cmd_deg", "deg"),
                  "r": ("yaw rate", "r_dps", "r_cmd_dps", "deg/s")}
SURFACE_GROUPS = (
    ("wing flaps", ("left_wing_flap", "right_wing_flap")),
    ("body flaps", ("left_upper_body_flap", "right_upper_body_flap", "left_lower_body_flap", "right_lower_body_flap")),
    ("rudder", ("rudder",)),
)
CTL_GROUPS = (("sliding variables sigma", "ctl_sigma_"), ("sliding variables s", "ctl_s_"),
              ("disturbance estimates dhat", "ctl_dhat_"))
GUST_SURFACES = (("left_wing_flap", "-"), ("left_lower_body_flap", "-."), ("rudder", ":"))
FIGURE_KINDS = ("tracking", "surfaces", "internals", "gust", "groundtrack", "profiles")
"""Figure kinds per case, in report order (``internals`` one per controller run with ctl_
columns; ``gust`` only with a gust window; the others always)."""


@dataclass
class Figure:
    kind: str
    title: str
    caption: str
    filename: str  # under figures/
    png: bytes


@dataclass
class Case:
    scenario: str
    runs: dict[str, RunResult]  # controller -> run
    metrics: dict[str, dict]  # controller -> run_metrics(...)
    comparisons: list[dict] = field(default_factory=list)  # metrics.compare(first, other)
    headline: list[str] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    errors: dict[str, str] = field(default_factory=dict)  # controller -> why it has no run


# ----------------------------------------------------------------------------- inputs


def load_runs(run_dirs: Iterable[str | os.PathLike]) -> list[RunResult]:
    """Load run directories (``timeseries.parquet`` + ``summary.json``); a damaged one raises
    :class:`flightctl.flight.results.RunDirError` (a ValueError, one line naming the file)."""
    return [RunResult.load(d) for d in run_dirs]


def run_key(run: RunResult) -> tuple[str, str]:
    s = run.summary or {}
    return str(s.get("scenario", "unknown")), str(s.get("controller", "unknown"))


def gust_window(run: RunResult, window_s: float = M.GUST_WINDOW_S) -> tuple[float, float] | None:
    """[t0, t0 + window_s] from the first gust_start event (else metrics.gust_window_start)."""
    t0 = None
    for ev in run.events:
        if isinstance(ev, Mapping) and ev.get("kind") == "gust_start" and ev.get("t_s") is not None:
            t0 = float(ev["t_s"])
            break
    if t0 is None:
        t0 = M.gust_window_start(run)
    return None if t0 is None else (t0, t0 + window_s)


def gust_spans(run: RunResult) -> list[tuple[float, float]]:
    """(start, end) of each gust_start/gust_end pair (an open gust ends at the last sample)."""
    spans, start = [], None
    t_end = float(run["t_s"][-1]) if len(run) else 0.0
    for ev in run.events:
        if not isinstance(ev, Mapping):
            continue
        if ev.get("kind") == "gust_start" and start is None:
            start = float(ev["t_s"])
        elif ev.get("kind") == "gust_end" and start is not None:
            spans.append((start, float(ev["t_s"])))
            start = None
    if start is not None:
        spans.append((start, t_end))
    return spans


def order_controllers(names: Iterable[str], preferred: Sequence[str] | None = None) -> list[str]:
    pref = list(preferred or CONTROLLER_ORDER)
    names = list(dict.fromkeys(names))
    return sorted(names, key=lambda n: (pref.index(n) if n in pref else len(pref), n))


def build_cases(runs: Iterable[RunResult], controllers: Sequence[str] | None = None,
                errors: Mapping[tuple[str, str], str] | None = None,
                window_s: float = M.GUST_WINDOW_S) -> list[Case]:
    """Group runs by scenario and compute every number once (metrics.run_metrics, metrics.compare)."""
    by_case: dict[str, dict[str, RunResult]] = {}
    for run in runs:
        sc, ctl = run_key(run)
        if ctl in by_case.setdefault(sc, {}):
            raise ValueError(f"two runs for scenario {sc!r} and controller {ctl!r}; give each pair once")
        by_case[sc][ctl] = run
    for (sc, _ctl) in (errors or {}):
        by_case.setdefault(sc, {})
    cases = []
    for sc, runs_sc in by_case.items():
        names = order_controllers(runs_sc, controllers)
        ordered = {c: runs_sc[c] for c in names}
        mets = {}
        for c, run in ordered.items():
            where = f"{Path(run.source) / TIMESERIES_FILE}" if run.source else f"run {sc}/{c}"
            if len(run) == 0:
                raise ValueError(f"{where}: no samples (t_s is empty)")
            missing = [k for k in REPORT_COLUMNS if k not in run.columns]
            if missing:
                raise ValueError(f"{where}: has no column {missing[0]!r} ({len(missing)} missing); a report needs "
                                 "every column a flight records (flightctl.flight.parts.recorder)")
            w = gust_window(run, window_s)
            mets[c] = M.run_metrics(run, gust_t0_s=None if w is None else w[0], window_s=window_s)
        case = Case(scenario=sc, runs=ordered, metrics=mets,
                    errors={c: e for (s, c), e in (errors or {}).items() if s == sc})
        if len(names) >= 2:
            first = names[0]
            for other in names[1:]:
                case.comparisons.append(M.compare(mets[first], mets[other], names=(first, other)))
        case.headline = headline_lines(case)
        cases.append(case)
    return cases


# ----------------------------------------------------------------------------- text


def _num(v, fmt="{:.3g}") -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return fmt.format(v)


ABOUT_EQUAL = 0.05
"""RMS ratios within 1 +- 0.05 are called "about equal" in the headline."""


def headline_lines(case: Case) -> list[str]:
    """One sentence per channel (and scope) of each comparison: who did better, by what ratio
    (RMS of the tracking error; ratio = first / other), with a caution when the two flights did
    not both land (their whole-flight spans then differ)."""
    lines = []
    for cmp_ in case.comparisons:
        a, b = cmp_["names"]
        ma, mb = case.metrics[a], case.metrics[b]
        if ma["status"] != "landed" or mb["status"] != "landed":
            lines.append(f"caution: {a} {ma['status']} at {_num(ma['flight_end_s'], '{:.1f}')} s, {b} {mb['status']} at "
                         f"{_num(mb['flight_end_s'], '{:.1f}')} s: the whole-flight errors cover different spans")
        for ch, entry in cmp_["channels"].items():
            label = CHANNEL_LABELS[ch][0]
            for scope, e in entry.items():
                r = e["rms"]
                ra = r["ratio"]
                where = "whole flight" if scope == "whole" else "gust window"
                if ra is None:
                    lines.append(f"{label} ({where}): no comparison (RMS {a} {_num(r[a])}, {b} {_num(r[b])} {e['unit']})")
                    continue
                if abs(ra - 1.0) <= ABOUT_EQUAL:
                    verdict = f"{a} and {b} about equal (RMS {a}/{b} = {_num(ra, '{:.2f}')})"
                elif ra < 1.0:
                    verdict = f"{a} better by {_num(1 / ra if ra > 0 else math.inf, '{:.2f}')}x (RMS {a}/{b} = {_num(ra, '{:.2f}')})"
                else:
                    verdict = f"{b} better by {_num(ra, '{:.2f}')}x (RMS {a}/{b} = {_num(ra, '{:.2f}')})"
                lines.append(f"{label} ({where}): {verdict}: {_num(r[a])} vs {_num(r[b])} {e['unit']}; "
                             f"max {_num(e['max_abs'][a])} vs {_num(e['max_abs'][b])} {e['unit']}")

        def td_word(m):
            t = m["touchdown"]
            if not t["touched_down"]:
                return "no touchdown"
            return "yes" if t["all_pass"] else f"no ({t['n_fail']} of {len(t['checks'])} limits failed)"

        lines.append(f"touchdown within all limits: {a} {td_word(ma)}, {b} {td_word(mb)}")
    return lines


def table_status(case: Case) -> tuple[list[str], list[list[str]]]:
    head = ["controller", "status", "reason", "flight end (s)", "touchdown (s)", "gust window (s)", "limits passed"]
    rows = []
    for c, run in case.runs.items():
        m = case.metrics[c]
        td = (run.summary or {}).get("touchdown") or {}
        gw = m.get("gust_window")
        chk = m["touchdown"]["checks"]
        rows.append([c, str(m["status"]), str(run.summary.get("reason") or ""), _num(m["flight_end_s"], "{:.1f}"),
                     _num(td.get("t_s"), "{:.1f}"),
                     "-" if not gw else f"{gw['t0_s']:.1f} - {gw['t1_s']:.1f}",
                     f"{sum(x['pass'] for x in chk.values())}/{len(chk)}"])
    for c, e in case.errors.items():
        rows.append([c, "error", e, "-", "-", "-", "-"])
    return head, rows


def table_tracking(case: Case) -> tuple[list[str], list[list[str]]]:
    head = ["controller", "channel", "unit", "RMS whole", "max whole", "RMS gust", "max gust"]
    rows = []
    for c, m in case.metrics.items():
        gw = (m.get("gust_window") or {}).get("tracking", {})
        for ch, e in m["tracking"].items():
            g = gw.get(ch, {})
            rows.append([c, CHANNEL_LABELS[ch][0], e["unit"], _num(e["rms"]), _num(e["max_abs"]),
                         _num(g.get("rms")), _num(g.get("max_abs"))])
    return head, rows


def table_touchdown(case: Case) -> tuple[list[str], list[list[str]]]:
    names = list(case.metrics)
    head = ["limit"] + [f"{c} value" for c in names] + [f"{c}" for c in names]
    rows = []
    keys = list(M.TOUCHDOWN_LIMITS)
    for lim in keys:
        row = [lim.describe()]
        for c in names:
            chk = case.metrics[c]["touchdown"]["checks"][lim.key]
            row.append(_num(chk["value"], "{:.2f}"))
        for c in names:
            chk = case.metrics[c]["touchdown"]["checks"][lim.key]
            row.append("pass" if chk["pass"] else "FAIL")
        rows.append(row)
    return head, rows


def table_surfaces(case: Case) -> tuple[list[str], list[list[str]]]:
    """Whole flight; with a gust window, its mean |rate| and rate-saturated time as two more columns."""
    gust = any(m.get("gust_window") for m in case.metrics.values())
    lims = sorted({e["rate_limit_dps"] for m in case.metrics.values() for e in m["surfaces"].values()})
    lim = "/".join(f"{x:g}" for x in lims) or f"{M.RATE_LIMIT_DPS:g}"
    head = ["controller", "surface", "mean abs rate (deg/s)", "max abs rate (deg/s)",
            f"rate sat (% time at >= {M.RATE_SAT_FRACTION:g} x {lim} deg/s)",
            f"position sat (% time within {M.POS_SAT_MARGIN_DEG:g} deg of a stop)", "at low stop (%)", "at high stop (%)"]
    if gust:
        head += ["gust: mean abs rate (deg/s)", "gust: rate sat (% time)"]
    rows = []

    def pct(v):
        return _num(None if v is None else 100.0 * v, "{:.1f}")

    for c, m in case.metrics.items():
        gw = (m.get("gust_window") or {}).get("surfaces", {})
        for s, e in m["surfaces"].items():
            row = [c, s, _num(e["mean_abs_rate_dps"], "{:.2f}"), _num(e["max_abs_rate_dps"], "{:.1f}"),
                   pct(e["rate_sat_frac"]), pct(e["pos_sat_frac"]), pct(e["pos_sat_lo_frac"]),
                   pct(e["pos_sat_hi_frac"])]
            if gust:
                g = gw.get(s, {})
                row += [_num(g.get("mean_abs_rate_dps"), "{:.2f}"), pct(g.get("rate_sat_frac"))]
            rows.append(row)
    return head, rows


EXCURSION_LABELS = {"phi_max_abs_deg": "max |phi| (deg)", "phi_unwrapped_max_abs_deg": "max |phi| unwrapped (deg)",
                    "p_max_abs_dps": "max |p| (deg/s)", "r_max_abs_dps": "max |r| (deg/s)"}


def table_excursions(case: Case) -> tuple[list[str], list[list[str]]]:
    head = ["controller", "scope"] + list(EXCURSION_LABELS.values())
    rows = []
    for c, m in case.metrics.items():
        scopes = [("whole flight", m["excursions"])]
        if m.get("gust_window"):
            scopes.append(("gust window", m["gust_window"]["excursions"]))
        for scope, e in scopes:
            rows.append([c, scope] + [_num(e.get(k), "{:.1f}") for k in EXCURSION_LABELS])
    return head, rows


def table_faults(case: Case) -> tuple[list[str], list[list[str]]] | None:
    """The actuator faults, their detection and the allocator's answer, by time (None: no fault)."""
    head = ["controller", "t (s)", "event", "what"]
    rows = [[c, f"{float(ev['t_s']):.2f}", str(ev["kind"]), str(ev.get("text", ""))]
            for c, run in case.runs.items() for ev in run.events
            if isinstance(ev, Mapping) and ev.get("kind") in FAULT_EVENT_KINDS and ev.get("t_s") is not None]
    return (head, rows) if rows else None


def fault_times(run: RunResult) -> list[float]:
    return [float(ev["t_s"]) for ev in run.events
            if isinstance(ev, Mapping) and ev.get("kind") == FAULT and ev.get("t_s") is not None]


TABLES = (("Status", table_status), ("Actuator faults (occurrence, detection, reallocation)", table_faults),
          ("Tracking errors (|measured - command|, whole flight and gust window)", table_tracking),
          ("Peak excursions", table_excursions),
          ("Touchdown conditions against the limits", table_touchdown),
          ("Surface activity (whole flight; gust window where there is one)", table_surfaces))


def _md_table(head, rows) -> str:
    esc = lambda s: str(s).replace("|", "\\|")  # noqa: E731
    out = ["| " + " | ".join(esc(h) for h in head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(esc(x) for x in r) + " |" for r in rows]
    return "\n".join(out)


def _html_table(head, rows) -> str:
    h = "".join(f"<th>{html.escape(str(x))}</th>" for x in head)
    body = []
    for r in rows:
        cells = []
        for x in r:
            cls = ' class="fail"' if x in ("FAIL", "error") else (' class="pass"' if x == "pass" else "")
            cells.append(f"<td{cls}>{html.escape(str(x))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{h}</tr></thead><tbody>{''.join(body)}</tbody></table>"


# ----------------------------------------------------------------------------- figures


def _colors(names: Sequence[str]) -> dict[str, str]:
    base = {"smc": "tab:blue", "pid": "tab:orange"}
    extra = iter(["tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:gray"])
    return {n: base.get(n) or next(extra, "black") for n in names}


def _slug(s: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", s).strip("_") or "case"


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buf.getvalue()


def _shade(ax, run: RunResult, color="0.85"):
    for a, b in gust_spans(run):
        ax.axvspan(a, b, color=color, alpha=0.5, lw=0)


def _touchdown_lines(ax, case: "Case", colors):
    for c, run in case.runs.items():
        td = (run.summary or {}).get("touchdown") or {}
        if td.get("t_s") is not None:
            ax.axvline(float(td["t_s"]), color=colors[c], lw=0.8, ls=":")


def _tracking_axes(axes, case: Case, colors, t_range=None):
    for ax, (ch, (label, meas, cmd, unit)) in zip(axes, CHANNEL_LABELS.items()):
        for c, run in case.runs.items():
            t = run["t_s"]
            sel = slice(None)
            if t_range is not None:
                sel = (t >= t_range[0]) & (t <= t_range[1])
            ref = M.command_series(run, ch)
            if ref is not None:
                ax.plot(t[sel], ref[sel], "--", color=colors[c], lw=1.0, label=f"{c} command")
            if meas in run.columns:
                ax.plot(t[sel], run[meas][sel], "-", color=colors[c], lw=1.2, label=f"{c} response")
        ax.set_ylabel(f"{label} ({unit})")
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc="best", fontsize=7, ncol=2)


def fig_tracking(case: Case, colors) -> Figure:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    _tracking_axes(axes, case, colors)
    axes[-1].set_xlabel("t (s)")
    first = next(iter(case.runs.values()))
    for ax in axes:
        _shade(ax, first)
        _touchdown_lines(ax, case, colors)
    fig.suptitle(f"{case.scenario}: guidance command and response")
    return Figure("tracking", "Guidance command against response (Nz, roll angle, yaw rate)",
                  "Dashed: command from the guidance (yaw rate: r_cmd plus the coordinated-turn rate g sin(phi) "
                  "cos(theta)/V at the flown bank); solid: response. Shaded: gust active; dotted vertical: touchdown.",
                  f"{_slug(case.scenario)}-tracking.png", _png(fig))


def fig_surfaces(case: Case, colors) -> Figure:
    import matplotlib.pyplot as plt

    names = list(case.runs)
    fig, axes = plt.subplots(3, len(names), figsize=(5.0 * len(names) + 1, 7.5), sharex="col", squeeze=False)
    styles = ["-", "-.", ":", (0, (5, 1))]
    for j, c in enumerate(names):
        run = case.runs[c]
        t = run["t_s"]
        for i, (group, surfaces) in enumerate(SURFACE_GROUPS):
            ax = axes[i][j]
            for k, s in enumerate(surfaces):
                col = f"C{k}"
                if f"{s}_cmd_deg" in run.columns:
                    ax.plot(t, run[f"{s}_cmd_deg"], "--", color=col, lw=0.8, label=f"{s} cmd")
                if f"{s}_pos_deg" in run.columns:
                    ax.plot(t, run[f"{s}_pos_deg"], linestyle=styles[0], color=col, lw=1.1, label=f"{s} pos")
            for t_f in fault_times(run):
                ax.axvline(t_f, color="r", lw=0.8, ls=":")
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"{group} (deg)")
            if i == 0:
                ax.set_title(c, color=colors[c])
            ax.legend(loc="best", fontsize=6)
        axes[-1][j].set_xlabel("t (s)")
    fig.suptitle(f"{case.scenario}: surface deflections, command (dashed) and position (solid)")
    return Figure("surfaces", "Surface deflections: wing flaps, body flaps, rudder (command and position)",
                  "One column per controller; dashed: allocator command, solid: actuator position; red dotted "
                  "vertical: an actuator fault occurs.",
                  f"{_slug(case.scenario)}-surfaces.png", _png(fig))


def _ctl_groups(run: RunResult) -> list[tuple[str, list[str]]]:
    cols = [n for n in run.columns if n.startswith("ctl_")]
    groups, used = [], set()
    for label, prefix in CTL_GROUPS:
        g = [n for n in cols if n.startswith(prefix)]
        if g:
            groups.append((label, g))
            used.update(g)
    rest = [n for n in cols if n not in used]
    if rest:
        groups.append(("other controller telemetry", rest))
    return groups


def fig_internals(case: Case, controller: str) -> Figure | None:
    import matplotlib.pyplot as plt

    run = case.runs[controller]
    groups = _ctl_groups(run)
    if not groups:
        return None
    fig, axes = plt.subplots(len(groups), 1, figsize=(9, 2.4 * len(groups) + 0.8), sharex=True, squeeze=False)
    t = run["t_s"]
    for ax, (label, cols) in zip(axes[:, 0], groups):
        for n in cols:
            ax.plot(t, run[n], lw=1.0, label=n[4:])
        _shade(ax, run)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=6, ncol=min(4, len(cols)))
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle(f"{case.scenario}: {controller} internal variables (ctl_*)")
    smc_like = any(label != "other controller telemetry" for label, _ in groups)
    return Figure(f"internals-{controller}",
                  f"{controller}: " + ("sliding variables and disturbance estimates" if smc_like else "controller telemetry (ctl_*)"),
                  f"The {controller} run's ctl_ columns grouped: ctl_sigma_*, ctl_s_* (sliding variables), "
                  "ctl_dhat_* (SMDO disturbance estimates), others.",
                  f"{_slug(case.scenario)}-internals-{_slug(controller)}.png", _png(fig))


def fig_gust(case: Case, colors) -> Figure | None:
    import matplotlib.pyplot as plt

    windows = [m["gust_window"] for m in case.metrics.values() if m.get("gust_window")]
    if not windows:
        return None
    t0 = min(w["t0_s"] for w in windows)
    t1 = max(w["t1_s"] for w in windows)
    fig, axes = plt.subplots(6, 1, figsize=(9, 12), sharex=True)
    _tracking_axes(axes[:3], case, colors, (t0, t1))
    for c, run in case.runs.items():
        t = run["t_s"]
        sel = (t >= t0) & (t <= t1)
        if "alpha_deg" in run.columns:
            axes[3].plot(t[sel], run["alpha_deg"][sel], color=colors[c], lw=1.2, label=c)
        if "wind_down_fps" in run.columns:
            axes[4].plot(t[sel], run["wind_down_fps"][sel], color=colors[c], lw=1.2, label=f"{c} down")
        if "wind_north_fps" in run.columns and "wind_east_fps" in run.columns:
            axes[4].plot(t[sel], np.hypot(run["wind_north_fps"][sel], run["wind_east_fps"][sel]), ":",
                         color=colors[c], lw=1.0, label=f"{c} horizontal")
        for name, ls in GUST_SURFACES:
            if f"{name}_pos_deg" in run.columns:
                axes[5].plot(t[sel], run[f"{name}_pos_deg"][sel], ls, color=colors[c], lw=1.0, label=f"{c} {name}")
    axes[3].set_ylabel("alpha (deg)")
    axes[4].set_ylabel("wind (ft/s)")
    axes[5].set_ylabel("surface position (deg)")
    axes[5].set_xlabel("t (s)")
    axes[5].legend(fontsize=6, ncol=2)
    for ax in axes:
        _shade(ax, next(iter(case.runs.values())))
        _touchdown_lines(ax, case, colors)
        ax.grid(True, alpha=0.3)
        ax.set_xlim(t0, t1)
    axes[3].legend(fontsize=7)
    axes[4].legend(fontsize=7, ncol=2)
    fig.suptitle(f"{case.scenario}: gust window {t0:.1f} - {t1:.1f} s")
    return Figure("gust", f"Gust window zoom [{t0:.1f}, {t1:.1f}] s",
                  "Command (dashed) and response (solid), angle of attack, wind and surface positions "
                  "(left wing flap solid, left lower body flap dash-dot, rudder dotted); shaded: gust active.",
                  f"{_slug(case.scenario)}-gust.png", _png(fig))


def hac_outline(hac: Mapping[str, Any], n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Spiral HAC ground track (x_rwy_ft, y_rwy_ft) from the exit (turn remaining 0) back to
    turn_deg: centre (x_exit, side*Rf), radius R = Rf + k theta^2 at heading psi = -side*theta
    (flightctl.guidance.geometry), point = C + R (side sin psi, -side cos psi)."""
    x_exit = float(hac["x_exit_ft"])
    rf = float(hac["rf_ft"])
    k = float(hac["k_ftpdeg2"])
    side = int(hac["side"])
    if side not in (1, -1):
        raise ValueError(f"summary hac.side = {side!r}; allowed: +1 (right), -1 (left)")
    th = np.linspace(0.0, float(hac.get("turn_deg", 360.0)), n)
    r = rf + k * th * th
    psi = np.radians(-side * th)
    return x_exit + side * r * np.sin(psi), side * rf - side * r * np.cos(psi)


def _hac_of(run: RunResult) -> Mapping | None:
    s = run.summary or {}
    hac = s.get("hac") or (s.get("metadata") or {}).get("hac")
    return hac if isinstance(hac, Mapping) and all(k in hac for k in ("x_exit_ft", "rf_ft", "k_ftpdeg2", "side")) else None


def fig_groundtrack(case: Case, colors) -> Figure:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(8, 8))
    ax.add_patch(Rectangle((-RUNWAY_WIDTH_FT / 2, 0.0), RUNWAY_WIDTH_FT, RUNWAY_LENGTH_FT, color="0.3",
                           label="runway 15,000 x 300 ft"))
    hac_drawn = False
    for c, run in case.runs.items():
        ax.plot(run["y_rwy_ft"], run["x_rwy_ft"], color=colors[c], lw=1.2, label=c)
        ax.plot(run["y_rwy_ft"][:1], run["x_rwy_ft"][:1], "o", color=colors[c], ms=4)
        hac = _hac_of(run)
        if hac is not None and not hac_drawn:
            hx, hy = hac_outline(hac)
            ax.plot(hy, hx, "k:", lw=1.0, label="heading-alignment cone")
            hac_drawn = True
        td = (run.summary or {}).get("touchdown")
        if td and td.get("x_rwy_ft") is not None:
            ax.plot([td["y_rwy_ft"]], [td["x_rwy_ft"]], "x", color=colors[c], ms=8)
    ax.set_xlabel("y_rwy (ft, right of centreline)")
    ax.set_ylabel("x_rwy (ft, from threshold along the landing direction)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"{case.scenario}: ground track (o start, x touchdown)")
    return Figure("groundtrack", "Ground track with the runway" + (" and the heading-alignment cone" if hac_drawn else ""),
                  "Runway frame, landing direction up. " + ("" if hac_drawn else "No HAC geometry in the run summary."),
                  f"{_slug(case.scenario)}-groundtrack.png", _png(fig))


def _references():
    try:
        from flightctl.guidance.profiles import altitude_reference, keas_reference_kt
    except ImportError:
        return None, None
    return altitude_reference, keas_reference_kt


def fig_profiles(case: Case, colors) -> Figure:
    import matplotlib.pyplot as plt

    h_ref_fn, v_ref_fn = _references()
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    xmax = 0.0
    for c, run in case.runs.items():
        rtg = -np.asarray(run["x_rwy_ft"], dtype=float)
        xmax = max(xmax, float(np.nanmax(rtg)) if len(rtg) else 0.0)
        axes[0].plot(rtg, run["h_rwy_ft"], color=colors[c], lw=1.2, label=c)
        axes[1].plot(rtg, run["keas_kt"], color=colors[c], lw=1.2, label=c)
        if v_ref_fn is not None:
            h = np.asarray(run["h_rwy_ft"], dtype=float)
            ok = np.isfinite(h) & (h <= 2500.0)
            if ok.any():
                axes[1].plot(rtg[ok], [v_ref_fn(float(x)) for x in h[ok]], ":", color=colors[c], lw=1.0,
                             label=f"{c} KEAS reference at its height")
    if h_ref_fn is not None and xmax > 0:
        xs = np.linspace(0.0, xmax, 400)
        axes[0].plot(xs, [h_ref_fn(float(x))[0] for x in xs], "k:", lw=1.0, label="altitude reference h(rtg), rtg = -x")
    axes[0].set_ylabel("h_rwy (ft)")
    axes[1].set_ylabel("KEAS (kt)")
    axes[1].set_xlabel("range to go -x_rwy (ft)")
    axes[0].invert_xaxis()  # shared: the runway on the right
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{case.scenario}: altitude and airspeed against range to go")
    return Figure("profiles", "Altitude and airspeed against range to go (-x)",
                  "Dotted: reference profiles from flightctl.guidance.profiles"
                  + (" (altitude reference read at rtg = -x: the along-track distance, not the guidance's "
                     "ground-track rtg during the TAEM turn)" if h_ref_fn is not None else " (not available)") + ".",
                  f"{_slug(case.scenario)}-profiles.png", _png(fig))


def draw_case(case: Case) -> list[Figure]:
    import matplotlib

    matplotlib.use("Agg", force=True)
    colors = _colors(list(case.runs))
    if not case.runs:
        return []
    figs = [fig_tracking(case, colors), fig_surfaces(case, colors)]
    for c in case.runs:
        f = fig_internals(case, c)
        if f is not None:
            figs.append(f)
    g = fig_gust(case, colors)
    if g is not None:
        figs.append(g)
    figs += [fig_groundtrack(case, colors), fig_profiles(case, colors)]
    return figs


# ----------------------------------------------------------------------------- outputs


def metrics_rows(cases: Sequence[Case]) -> list[dict]:
    """Long-format rows (scenario, controller, scope, group, item, metric, value, unit) of every
    run_metrics number: tracking, excursions, surfaces, touchdown checks, for both scopes."""
    rows = []
    for case in cases:
        for c, m in case.metrics.items():
            base = {"scenario": case.scenario, "controller": c}
            rows.append({**base, "scope": "whole", "group": "status", "item": "", "metric": "status",
                         "value": m["status"], "unit": ""})
            scopes = [("whole", m)]
            if m.get("gust_window"):
                scopes.append(("gust_window", m["gust_window"]))
            for scope, d in scopes:
                for ch, e in d["tracking"].items():
                    for k in ("rms", "max_abs"):
                        rows.append({**base, "scope": scope, "group": "tracking", "item": ch, "metric": k,
                                     "value": e[k], "unit": e["unit"]})
                for k, v in d["excursions"].items():
                    rows.append({**base, "scope": scope, "group": "excursions", "item": "", "metric": k,
                                 "value": v, "unit": "deg/s" if k.endswith("_dps") else "deg"})
                for s, e in d["surfaces"].items():
                    for k in ("mean_abs_rate_dps", "max_abs_rate_dps", "rate_sat_frac", "pos_sat_frac",
                              "pos_sat_lo_frac", "pos_sat_hi_frac"):
                        rows.append({**base, "scope": scope, "group": "surfaces", "item": s, "metric": k,
                                     "value": e[k], "unit": "deg/s" if k.endswith("_dps") else "fraction"})
            for key, chk in m["touchdown"]["checks"].items():
                rows.append({**base, "scope": "touchdown", "group": "touchdown", "item": key, "metric": "value",
                             "value": chk["value"], "unit": chk["unit"]})
                rows.append({**base, "scope": "touchdown", "group": "touchdown", "item": key, "metric": "pass",
                             "value": chk["pass"], "unit": chk["limit"]})
    return rows


CSV_FIELDS = ("scenario", "controller", "scope", "group", "item", "metric", "value", "unit")


def _write_csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in CSV_FIELDS})


def report_json(cases: Sequence[Case], run_dirs: Mapping[tuple[str, str], str] | None = None) -> dict:
    return {
        "cases": [{
            "scenario": c.scenario,
            "controllers": list(c.runs),
            "runs": {k: {"status": r.status, "run_dir": (run_dirs or {}).get((c.scenario, k)),
                         "touchdown": (r.summary or {}).get("touchdown")} for k, r in c.runs.items()},
            "errors": c.errors,
            "metrics": c.metrics,
            "comparisons": c.comparisons,
            "headline": c.headline,
            "figures": [f.filename for f in c.figures],
        } for c in cases],
        "metrics_module": "flightctl.analysis.metrics.run_metrics / compare",
    }


CSS = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em;font-size:0.85em}th,td{border:1px solid #bbb;padding:3px 6px;text-align:right}
th{background:#eee}td:first-child,td:nth-child(2){text-align:left}td.fail{color:#b00;font-weight:bold}td.pass{color:#070}
img{max-width:100%;border:1px solid #ddd}figure{margin:1em 0}figcaption{font-size:0.85em;color:#555}
.headline{background:#f4f8ff;border-left:4px solid #48c;padding:0.5em 1em}"""


def _overview(cases: Sequence[Case]) -> tuple[list[str], list[list[str]]]:
    names = order_controllers([c for case in cases for c in list(case.runs) + list(case.errors)])
    head = ["scenario"] + names
    rows = []
    for case in cases:
        row = [case.scenario]
        for c in names:
            if c in case.metrics:
                m = case.metrics[c]
                row.append(f"{m['status']}, limits {'pass' if m['touchdown']['all_pass'] else 'FAIL'}")
            elif c in case.errors:
                row.append("error")
            else:
                row.append("-")
        rows.append(row)
    return head, rows


OUTCOMES_NOTE = ("One flight in turbulence is one sample: the share of flights inside every touchdown limit over "
                 "turbulence seeds, with the Wilson 95 % interval, is the number to compare. Both autopilots' free "
                 "parameters come from the one tuning protocol of docs/tuning.md (tools/tune.py); each is scored "
                 "against the command it is given.")
MANEUVERS_NOTE = ("Identical scripted commands for every autopilot from the same trimmed glides "
                  "(flightctl.analysis.maneuvers): rise 10-90 %, overshoot, 2 % settling, steady error, surface "
                  "rate RMS (after settling in the last column).")


def render_markdown(cases: Sequence[Case], title: str, extras: "Extras | None" = None) -> str:
    out = [f"# {title}", "", "Numbers: flightctl.analysis.metrics (time-weighted, trapezoid; whole flight = start to touchdown; "
           "gust window = [t0, t0 + 20 s] from the first gust_start event). Ratios are first/other controller.", ""]
    out += ["## Overview", "", _md_table(*_overview(cases)), ""]
    if extras is not None and extras.outcomes:
        from flightctl.analysis import outcomes as O

        out += [f"## Outcomes over turbulence seeds ({extras.seeds_text})", "", OUTCOMES_NOTE, "",
                _md_table(*O.table(extras.outcomes)), ""]
        out += [f"![touchdowns {sc}](figures/outcomes-{_slug(sc)}.png)" for sc in extras.scenarios] + [""]
    if extras is not None and extras.maneuvers:
        from flightctl.analysis.maneuvers import format_table

        out += ["## Handling maneuvers", "", MANEUVERS_NOTE, "", format_table(extras.maneuvers), ""]
    for case in cases:
        out += [f"## {case.scenario}", "", "**Headline**", ""]
        out += [f"- {h}" for h in case.headline] or ["- (one controller only: no comparison)"]
        out.append("")
        for name, fn in TABLES:
            table = fn(case)
            if table is not None:
                out += [f"### {name}", "", _md_table(*table), ""]
        for f in case.figures:
            out += [f"### {f.title}", "", f"![{f.title}](figures/{f.filename})", "", f"*{f.caption}*", ""]
    return "\n".join(out) + "\n"


def render_html(cases: Sequence[Case], title: str, extras: "Extras | None" = None) -> str:
    e = html.escape
    out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title><style>{CSS}</style></head><body>",
           f"<h1>{e(title)}</h1>",
           "<p>Numbers: flightctl.analysis.metrics (time-weighted, trapezoid; whole flight = start to touchdown; gust window = "
           "[t0, t0 + 20 s] from the first gust_start event). Ratios are first/other controller.</p>",
           "<h2>Overview</h2>", _html_table(*_overview(cases))]
    if extras is not None and extras.outcomes:
        from flightctl.analysis import outcomes as O

        out += [f"<h2 id='outcomes'>Outcomes over turbulence seeds ({e(extras.seeds_text)})</h2>", f"<p>{e(OUTCOMES_NOTE)}</p>",
                _html_table(*O.table(extras.outcomes))]
        for sc, png in extras.scatter.items():
            b64 = base64.b64encode(png).decode("ascii")
            out.append(f"<figure id='fig-outcomes-{e(_slug(sc))}'><h3>{e(sc)}: touchdowns</h3>"
                       f"<img alt='touchdowns {e(sc)}' src='data:image/png;base64,{b64}'>"
                       "<figcaption>Every flight's touchdown against the limit box (o inside every limit, x outside).</figcaption></figure>")
    if extras is not None and extras.maneuvers:
        from flightctl.analysis.maneuvers import table_rows

        out += ["<h2 id='maneuvers'>Handling maneuvers</h2>", f"<p>{e(MANEUVERS_NOTE)}</p>", _html_table(*table_rows(extras.maneuvers))]
    for case in cases:
        sid = _slug(case.scenario)
        out.append(f"<h2 id='case-{e(sid)}'>{e(case.scenario)}</h2>")
        items = "".join(f"<li>{e(h)}</li>" for h in case.headline) or "<li>(one controller only: no comparison)</li>"
        out.append(f"<div class='headline'><b>Headline</b><ul>{items}</ul></div>")
        for name, fn in TABLES:
            table = fn(case)
            if table is not None:
                out.append(f"<h3>{e(name)}</h3>" + _html_table(*table))
        for f in case.figures:
            b64 = base64.b64encode(f.png).decode("ascii")
            out.append(f"<figure id='fig-{e(sid)}-{e(f.kind)}'><h3>{e(f.title)}</h3>"
                       f"<img alt='{e(f.title)}' src='data:image/png;base64,{b64}'>"
                       f"<figcaption>{e(f.caption)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


@dataclass
class Extras:
    """What the report shows beside the single flights: the sweep's rows (outcomes over seeds) and
    the handling maneuvers' records."""

    sweep_rows: list = field(default_factory=list)
    seeds: list = field(default_factory=list)
    maneuvers: list = field(default_factory=list)
    controllers: list = field(default_factory=list)
    outcomes: list = field(default_factory=list)
    scatter: dict = field(default_factory=dict)
    scenarios: list = field(default_factory=list)

    @property
    def seeds_text(self) -> str:
        s = sorted(self.seeds)
        return f"{len(s)} seeds, {s[0]}-{s[-1]}" if s else "no seeds"

    def prepare(self) -> None:
        from flightctl.analysis import outcomes as O

        if self.sweep_rows:
            self.outcomes = O.outcome_rows(self.sweep_rows, self.controllers)
            self.scenarios = [o["scenario"] for o in self.outcomes if o["controller"] == self.outcomes[0]["controller"]]
            cols = _colors(self.controllers)
            self.scatter = {sc: O.scatter_png(self.sweep_rows, sc, cols) for sc in dict.fromkeys(self.scenarios)}


@dataclass
class ReportPaths:
    out_dir: Path
    html: Path
    markdown: Path
    csv: Path
    json: Path
    figures: list[Path]


def _install(tmp: Path, out: Path, names: Sequence[str]) -> None:
    """Move the finished report from tmp into out (figures/ swapped whole, report.html last)."""
    out.mkdir(parents=True, exist_ok=True)
    fig_new, fig_old = tmp / "figures", out / "figures"
    if fig_new.is_dir():
        trash = None
        if fig_old.exists():
            trash = make_temporary_dir(fig_old)
            os.replace(fig_old, trash / "figures")
        os.replace(fig_new, fig_old)
        if trash is not None:
            shutil.rmtree(trash, ignore_errors=True)
    for n in names:
        os.replace(tmp / n, out / n)


def write_report(runs: Iterable[RunResult], out_dir: str | os.PathLike, *, title: str | None = None,
                 controllers: Sequence[str] | None = None, errors: Mapping[tuple[str, str], str] | None = None,
                 run_dirs: Mapping[tuple[str, str], str] | None = None,
                 window_s: float = M.GUST_WINDOW_S, extras: Extras | None = None) -> ReportPaths:
    """Compute, draw and write the report into ``out_dir`` (created; other content kept).
    ``errors``: (scenario, controller) -> message for pairs that have no run (shown as errors)."""
    runs = list(runs)
    if not runs and not errors:
        raise ValueError("report: no runs given")
    created: list[Path] = []
    out = prepare_output_dir(out_dir, created=created)
    clean_stale_temporaries(out)
    tmp = None
    try:
        cases = build_cases(runs, controllers, errors, window_s)
        title = title or "flightctl comparison: " + ", ".join(c.scenario for c in cases)
        tmp = make_temporary_dir(out / "report")
        (tmp / "figures").mkdir()
        for case in cases:
            case.figures = draw_case(case)
            for f in case.figures:
                (tmp / "figures" / f.filename).write_bytes(f.png)
        _write_csv(tmp / "metrics.csv", metrics_rows(cases))
        doc = report_json(cases, run_dirs)
        if extras is not None:
            extras.controllers = extras.controllers or order_controllers([r for c in cases for r in c.runs], controllers)
            extras.prepare()
            for sc, png in extras.scatter.items():
                (tmp / "figures" / f"outcomes-{_slug(sc)}.png").write_bytes(png)
            doc["outcomes"] = {"seeds": sorted(extras.seeds), "summary": extras.outcomes}
            doc["maneuvers"] = extras.maneuvers
        (tmp / "metrics.json").write_text(json.dumps(_jsonable(doc), indent=2, allow_nan=True, default=str) + "\n")
        (tmp / "report.md").write_text(render_markdown(cases, title, extras))
        (tmp / "report.html").write_text(render_html(cases, title, extras))
        _install(tmp, out, ("metrics.csv", "metrics.json", "report.md", "report.html"))
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if created and not (out / "report.html").exists():
            for d in reversed(created):  # leave no empty directory behind for a report that was not written
                try:
                    d.rmdir()
                except OSError:
                    break
    outcome_figures = [out / "figures" / f"outcomes-{_slug(sc)}.png" for sc in (extras.scatter if extras else {})]
    return ReportPaths(out, out / "report.html", out / "report.md", out / "metrics.csv", out / "metrics.json",
                       outcome_figures + [out / "figures" / f.filename for c in cases for f in c.figures])


def report_from_dirs(run_dirs: Sequence[str | os.PathLike], out_dir: str | os.PathLike, **kw) -> ReportPaths:
    """``flightctl report RUN_DIR... --out DIR``: rebuild a report from saved runs (no flying)."""
    runs = load_runs(run_dirs)
    dirs = {run_key(r): str(d) for r, d in zip(runs, run_dirs)}
    return write_report(runs, out_dir, run_dirs=dirs, **kw)
