"""Outcomes over turbulence seeds for the comparison report: per scenario and controller the share of
flights inside every touchdown limit with its Wilson 95 % interval, how the flights that did not land
ended, the limits the landed ones missed, the medians of the touchdown conditions, and the touchdown
scatter against the limit box.

It reads the rows of a sweep (flightctl.analysis.sweep.run_sweep: one per flight) and draws with
matplotlib (Agg), like the rest of the report; it never flies."""

from __future__ import annotations

import statistics
from typing import Mapping, Sequence

from flightctl.analysis.metrics import TOUCHDOWN_LIMITS
from flightctl.analysis.stats import wilson_interval

LIMITS = {lim.key: lim for lim in TOUCHDOWN_LIMITS}


def outcome_rows(rows: Sequence[Mapping], controllers: Sequence[str]) -> list[dict]:
    """One summary per (scenario, controller), scenarios in the order met, controllers as given."""
    scenarios: list[str] = []
    for r in rows:
        if r["scenario"] not in scenarios:
            scenarios.append(r["scenario"])
    out = []
    for sc in scenarios:
        for ctl in controllers:
            rs = [r for r in rows if r["scenario"] == sc and r["controller"] == ctl]
            if not rs:
                continue
            k = sum(bool(r["all_limits_pass"]) for r in rs)
            lo, hi = wilson_interval(k, len(rs))
            fails: dict[str, int] = {}  # limits missed by the flights that landed
            statuses: dict[str, int] = {}  # how the others ended (they miss every limit)
            for r in rs:
                if r["status"] != "landed":
                    statuses[r["status"]] = statuses.get(r["status"], 0) + 1
                    continue
                for f in r.get("failed_limits", []):
                    fails[f] = fails.get(f, 0) + 1

            def med(key):
                v = [r[key] for r in rs if r.get(key) is not None]
                return statistics.median(v) if v else None

            out.append({"scenario": sc, "controller": ctl, "flights": len(rs), "inside": k, "rate": k / len(rs),
                        "wilson95_low": lo, "wilson95_high": hi, "failures": dict(sorted(fails.items())),
                        "statuses": dict(sorted(statuses.items())),
                        "seeds": sorted(r["seed"] for r in rs),
                        **{f"median_{key}": med(key) for key in ("sink_rate_fps", "keas_kt", "x_rwy_ft", "theta_deg")}})
    return out


def table(summary: Sequence[Mapping]) -> tuple[list[str], list[list[str]]]:
    head = ["scenario", "controller", "inside every limit", "Wilson 95 %", "not landed", "limits missed (landed)",
            "median sink ft/s", "median KEAS", "median x ft", "median theta deg"]

    def f(v, nd):
        return "-" if v is None else f"{v:.{nd}f}"

    rows = [[s["scenario"], s["controller"], f"{s['inside']}/{s['flights']} ({100 * s['rate']:.0f} %)",
             f"{100 * s['wilson95_low']:.0f}-{100 * s['wilson95_high']:.0f} %",
             ", ".join(f"{k} {n}" for k, n in s["statuses"].items()) or "-",
             ", ".join(f"{k} {n}" for k, n in s["failures"].items()) or "-",
             f(s["median_sink_rate_fps"], 2), f(s["median_keas_kt"], 1), f(s["median_x_rwy_ft"], 0),
             f(s["median_theta_deg"], 1)] for s in summary]
    return head, rows


def scatter_png(rows: Sequence[Mapping], scenario: str, colors: Mapping[str, str]) -> bytes:
    """Touchdown x-y and sink-KEAS of every flight of the scenario against the limit box."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    xl, yl, sl, vl = LIMITS["x_rwy_ft"], LIMITS["y_rwy_ft"], LIMITS["sink_rate_fps"], LIMITS["keas_kt"]
    a.add_patch(Rectangle((xl.lo, -yl.hi), xl.hi - xl.lo, 2 * yl.hi, fill=False, ec="0.3", ls="--", lw=1))
    b.add_patch(Rectangle((vl.lo, 0.0), vl.hi - vl.lo, sl.hi, fill=False, ec="0.3", ls="--", lw=1))
    for ctl, col in colors.items():
        rs = [r for r in rows if r["scenario"] == scenario and r["controller"] == ctl and r.get("x_rwy_ft") is not None]
        if not rs:
            continue
        ok = [r for r in rs if r["all_limits_pass"]]
        bad = [r for r in rs if not r["all_limits_pass"]]
        for group, marker in ((ok, "o"), (bad, "x")):
            if group:
                a.scatter([r["x_rwy_ft"] for r in group], [r["y_rwy_ft"] for r in group], c=col, marker=marker, s=22,
                          label=f"{ctl} {'inside' if marker == 'o' else 'outside'}")
                b.scatter([r["keas_kt"] for r in group], [r["sink_rate_fps"] for r in group], c=col, marker=marker, s=22)
    a.set_xlabel("touchdown x past the threshold, ft")
    a.set_ylabel("y right of the centreline, ft")
    b.set_xlabel("touchdown KEAS, kt")
    b.set_ylabel("sink rate, ft/s")
    a.set_title("where (box: 500-4,000 ft, |y| <= 30 ft)", fontsize=9)
    b.set_title("how hard and how fast (box: <= 5 ft/s, 170-215 KEAS)", fontsize=9)
    if a.collections:
        a.legend(fontsize=7, loc="best")
    else:  # every flight of the scenario crashed or diverged before the runway
        for ax in (a, b):
            ax.text(0.5, 0.5, "no flight touched down", transform=ax.transAxes, ha="center", va="center")
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()
