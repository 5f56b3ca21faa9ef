"""Monte Carlo over turbulence seeds: the same scenarios and controllers flown with many seeds.

``flightctl sweep [SCENARIO ...] --seeds 1-20 [--controllers smc,pid] [--jobs N] [--out DIR] [--set K=V]``

One flight in turbulence is one sample: a touchdown 0.2 ft/s either side of a limit says little
about a controller. A sweep is the seeds-only special case of a dispersion campaign
(:mod:`flightctl.analysis.campaign`): it flies every (scenario, controller, seed) - the seed is the
scenario's ``seed`` key, which drives JSBSim's turbulence - on a local Dask cluster of ``--jobs``
worker processes that exit with it, keeps the campaign's rows in ``DIR/outcomes/`` (a kill loses
only the flights in the air; the same command flies the rest), and from them one compact outcome per
flight (status, touchdown conditions, which limits pass, RMS tracking errors from
:mod:`flightctl.analysis.metrics`; the time series are not kept) and summarises each (scenario, controller):
how many flights landed inside every limit, how often each limit failed, and the spread
(minimum, median, maximum) of the touchdown sink rate, KEAS and distance.

Writes ``DIR/sweep.csv`` (one row per flight), ``DIR/sweep.json`` (rows and summary) and
``DIR/sweep.md`` (the summary table), atomically; prints the table.
"""

from __future__ import annotations

import csv
import io
import json
import os
import statistics
from pathlib import Path
from typing import Sequence

from flightctl.flight.results import write_text_atomic

MAX_SEEDS = 10000
TD_KEYS = ("sink_rate_fps", "keas_kt", "x_rwy_ft", "y_rwy_ft", "phi_deg", "beta_deg", "theta_deg")


def parse_seeds(text: str) -> list[int]:
    """``"1-20"``, ``"1,4,9"`` or ``"1-5,10"`` -> sorted distinct seeds (each 0..2**31-1, at most
    MAX_SEEDS listed; the bounds and the count are checked before a range is expanded)."""
    spans: list[tuple[int, int]] = []
    try:
        for part in str(text).split(","):
            part = part.strip()
            if not part:
                continue
            a, dash, b = part.partition("-")
            lo, hi = int(a), int(b if dash else a)
            if hi < lo:
                raise ValueError
            spans.append((lo, hi))
    except ValueError:
        raise ValueError(f"--seeds = {str(text)[:80]!r}: give seeds as 1-20, 1,4,9 or 1-5,10") from None
    if not spans:
        raise ValueError(f"--seeds = {str(text)[:80]!r}: no seed given (e.g. 1-20)")
    if min(lo for lo, _ in spans) < 0 or max(hi for _, hi in spans) > 2**31 - 1 \
            or sum(hi - lo + 1 for lo, hi in spans) > MAX_SEEDS:
        raise ValueError(f"--seeds = {str(text)[:80]!r}: each seed in [0, 2147483647], at most {MAX_SEEDS} of them")
    seeds = {s for lo, hi in spans for s in range(lo, hi + 1)}
    return sorted(seeds)


def sweep_campaign(scenarios: Sequence[str], controllers: Sequence[str], seeds: Sequence[int],
                   overrides: Sequence[str] = ()):
    """The sweep as a campaign (:mod:`flightctl.analysis.campaign`): the scenarios with the
    overrides, the controllers, and one dispersion, ``seed``, that gives flight i the i-th seed.
    Every scenario, controller and start is checked here, before anything flies."""
    from flightctl.analysis.campaign import Campaign, Dispersion
    from flightctl.flight.scenario import load_scenarios as load_matrix_scenarios
    from flightctl.control import make_autopilot
    from flightctl.flight.initial import preflight

    scs = load_matrix_scenarios(scenarios, overrides)
    for c in controllers:
        make_autopilot(c)
    for sc in scs:  # the seed drives the turbulence only: one check of the start per scenario
        preflight(sc)
    seeds = tuple(int(s) for s in seeds)
    return Campaign(name="sweep", scenarios=tuple(scs), controllers=tuple(controllers), flights=len(seeds), seed=0,
                    dispersions=(Dispersion("seed", "sequence", values=seeds, integer=True),), source="flightctl sweep")


def sweep_row(row: dict) -> dict:
    """A campaign row as the sweep's compact, JSON-friendly row."""
    from flightctl.analysis.metrics import TOUCHDOWN_LIMITS

    out = {"scenario": row["scenario"], "controller": row["controller"], "seed": row["seed"], "status": row["status"],
           "reason": row["reason"] or "", "all_limits_pass": bool(row["all_limits_pass"]),
           "failed_limits": [lim.key for lim in TOUCHDOWN_LIMITS if row.get(f"pass_{lim.key}") is not True]}
    for k in TD_KEYS:
        out[k] = row.get(f"td_{k}")
    for ch, unit in (("nz", "g"), ("phi", "deg"), ("r", "dps")):
        out[f"rms_{ch}"] = row.get(f"rms_{ch}_{unit}")
    return out


def sweep_flight(scenario_name: str, overrides: Sequence[str], controller: str, seed: int) -> dict:
    """Fly one (scenario, controller, seed) here, as a sweep's worker flies it; its sweep row
    (never raises for a flight that crashes or diverges)."""
    from flightctl.analysis.campaign import fly_task

    c = sweep_campaign([scenario_name], [controller], [seed], overrides)
    return sweep_row(fly_task(c.task(c.scenarios[0].name, controller, 0)))


def _spread(values: list) -> dict:
    v = [float(x) for x in values if x is not None]
    if not v:
        return {"min": None, "median": None, "max": None}
    return {"min": min(v), "median": statistics.median(v), "max": max(v)}


def summarise(rows: list[dict]) -> list[dict]:
    """Per (scenario, controller), in the order first met: counts and spreads."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["scenario"], r["controller"]), []).append(r)
    out = []
    for (sc, ctl), rs in groups.items():
        fails: dict[str, int] = {}
        for r in rs:
            for k in r["failed_limits"]:
                fails[k] = fails.get(k, 0) + 1
        out.append({"scenario": sc, "controller": ctl, "flights": len(rs),
                    "landed": sum(r["status"] == "landed" for r in rs),
                    "all_limits_pass": sum(r["all_limits_pass"] for r in rs),
                    "statuses": {s: sum(r["status"] == s for r in rs) for s in sorted({r["status"] for r in rs})},
                    "limit_failures": dict(sorted(fails.items())),
                    **{k: _spread([r[k] for r in rs]) for k in ("sink_rate_fps", "keas_kt", "x_rwy_ft")},
                    **{f"rms_{ch}": _spread([r[f"rms_{ch}"] for r in rs]) for ch in ("nz", "phi", "r")}})
    return out


def _fmt(s: dict, nd: int) -> str:
    if s["median"] is None:
        return "-"
    return f"{s['median']:.{nd}f} ({s['min']:.{nd}f}-{s['max']:.{nd}f})"


def format_summary(summary: list[dict], seeds: Sequence[int]) -> str:
    lines = [f"Sweep over {len(seeds)} turbulence seeds ({seeds[0]}..{seeds[-1]}); spreads: median (min-max) of the flights that touched down",
             "",
             "| scenario | controller | inside every limit | landed | limit failures | sink ft/s | KEAS | x ft | RMS Nz g | RMS roll deg |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        fails = ", ".join(f"{k} {n}" for k, n in s["limit_failures"].items()) or "-"
        lines.append(f"| {s['scenario']} | {s['controller']} | {s['all_limits_pass']}/{s['flights']} | {s['landed']}/{s['flights']} "
                     f"| {fails} | {_fmt(s['sink_rate_fps'], 2)} | {_fmt(s['keas_kt'], 1)} | {_fmt(s['x_rwy_ft'], 0)} "
                     f"| {_fmt(s['rms_nz'], 3)} | {_fmt(s['rms_phi'], 2)} |")
    return "\n".join(lines)


def run_sweep(scenarios: Sequence[str], controllers: Sequence[str], seeds: Sequence[int],
              out_dir: str | os.PathLike | None = None, overrides: Sequence[str] = (), jobs: int = 1,
              show_progress: bool = True) -> dict:
    """Fly the sweep on ``jobs`` Dask workers (:func:`flightctl.analysis.campaign.run_campaign`);
    returns ``{"seeds", "rows", "summary"}`` and writes the files if ``out_dir``. The outcome rows
    are kept in ``out_dir/outcomes/`` (a scratch directory without ``out_dir``): the same sweep
    again flies only what is missing, another sweep refuses ``out_dir``."""
    import tempfile

    from flightctl.analysis.campaign import read_outcomes, run_campaign
    from flightctl.analysis.workers import check_jobs
    from flightctl.flight.results import prepare_output_dir

    check_jobs(jobs)
    campaign = sweep_campaign(scenarios, controllers, seeds, overrides)
    if out_dir is not None:
        prepare_output_dir(out_dir)
    with tempfile.TemporaryDirectory(prefix="flightctl-sweep-") as scratch:
        d = Path(out_dir) if out_dir is not None else Path(scratch)
        run = run_campaign(campaign, d, workers=min(jobs, len(seeds) * len(campaign.scenarios) * len(controllers)),
                           show_progress=show_progress)
        if run.interrupted:
            raise KeyboardInterrupt
        rows = [sweep_row(r) for r in read_outcomes(d).to_pylist()]
    order = {sc.name: i for i, sc in enumerate(campaign.scenarios)}
    rows.sort(key=lambda r: (order[r["scenario"]], list(controllers).index(r["controller"]), r["seed"]))
    out = {"seeds": list(seeds), "rows": rows, "summary": summarise(rows)}
    if out_dir is not None:
        from flightctl.flight.results import clean_stale_temporaries

        d = Path(out_dir)
        clean_stale_temporaries(d)
        buf = io.StringIO()
        fields = [k for k in rows[0] if k != "failed_limits"] + ["failed_limits"]
        w = csv.DictWriter(buf, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({**r, "failed_limits": ";".join(r["failed_limits"])})
        write_text_atomic(d / "sweep.csv", buf.getvalue())
        write_text_atomic(d / "sweep.json", json.dumps(out, indent=2) + "\n")
        write_text_atomic(d / "sweep.md", format_summary(out["summary"], seeds) + "\n")
    return out
