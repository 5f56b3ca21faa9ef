"""Monte Carlo over turbulence seeds: the same scenarios and controllers flown with many seeds.

``flightctl sweep [SCENARIO ...] --seeds 1-20 [--controllers smc,pid] [--jobs N] [--out DIR] [--set K=V]``

One flight in turbulence is one sample: a touchdown 0.2 ft/s either side of a limit says little
about a controller. A sweep flies every (scenario, controller, seed) - the seed is the scenario's
``seed`` key, which drives JSBSim's turbulence - in worker processes, keeps one compact outcome per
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

MAX_SEEDS = 10000
TD_KEYS = ("sink_rate_fps", "keas_kt", "x_rwy_ft", "y_rwy_ft", "phi_deg", "beta_deg")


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


def sweep_flight(scenario_name: str, overrides: Sequence[str], controller: str, seed: int) -> dict:
    """Fly one (scenario, controller, seed); a compact, JSON-friendly outcome. Top level, so that
    worker processes can import it; it never raises for a flight that crashes or diverges."""
    from flightctl.flight import loop
    from flightctl.control import make_autopilot
    from flightctl.analysis.compare import load_matrix_scenarios

    (sc,) = load_matrix_scenarios([scenario_name], list(overrides) + [f"seed={seed}"])
    from flightctl.analysis.metrics import attach_metrics

    res = attach_metrics(loop.fly(sc, make_autopilot(controller)))
    m = res.summary.get("metrics", {})
    td = res.summary.get("touchdown") or {}
    checks = (m.get("touchdown") or {}).get("checks", {})
    row = {"scenario": sc.name, "controller": controller, "seed": seed, "status": res.status,
           "reason": res.summary.get("reason", ""),
           "all_limits_pass": bool(checks) and all(c.get("pass") for c in checks.values()),
           "failed_limits": [k for k, c in checks.items() if not c.get("pass")]}
    for k in TD_KEYS:
        row[k] = td.get(k)
    for ch in ("nz", "phi", "r"):
        row[f"rms_{ch}"] = ((m.get("tracking") or {}).get(ch) or {}).get("rms")
    return row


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


def _write_text(path: Path, text: str) -> None:
    """Atomically, as run results are written (flightctl.flight.results)."""
    from flightctl.flight.results import _atomic_write

    _atomic_write(path, lambda p: Path(p).write_text(text))


def run_sweep(scenarios: Sequence[str], controllers: Sequence[str], seeds: Sequence[int],
              out_dir: str | os.PathLike | None = None, overrides: Sequence[str] = (), jobs: int = 1,
              show_progress: bool = True) -> dict:
    """Fly the sweep; returns ``{"seeds", "rows", "summary"}`` and writes the files if ``out_dir``."""
    from tqdm import tqdm

    from flightctl.analysis.compare import load_matrix_scenarios
    from flightctl.analysis.workers import check_jobs, worker_pool
    from flightctl.control import make_autopilot
    from flightctl.flight.initial import preflight
    from flightctl.flight.results import clean_stale_temporaries, prepare_output_dir

    check_jobs(jobs)
    scs = load_matrix_scenarios(scenarios, overrides)  # validates every scenario before anything flies
    for c in controllers:
        make_autopilot(c)
    for sc in scs:  # the seed drives the turbulence only: one check of the start per scenario
        preflight(sc)
    if out_dir is not None:
        prepare_output_dir(out_dir)
    jobs_list = [(sc_name, c, s) for sc_name in scenarios for c in controllers for s in seeds]
    rows: list[dict] = []
    with tqdm(total=len(jobs_list), desc="sweep", unit="flight", disable=not show_progress) as bar:
        if jobs == 1:
            for sc_name, c, s in jobs_list:
                rows.append(sweep_flight(sc_name, overrides, c, s))
                bar.update(1)
        else:
            with worker_pool(min(jobs, len(jobs_list))) as pool:
                futs = [pool.submit(sweep_flight, sc_name, list(overrides), c, s) for sc_name, c, s in jobs_list]
                for f in futs:  # in submission order: the rows do not depend on the number of workers
                    rows.append(f.result())
                    bar.update(1)
    order = {sc.name: i for i, sc in enumerate(scs)}
    rows.sort(key=lambda r: (order[r["scenario"]], list(controllers).index(r["controller"]), r["seed"]))
    out = {"seeds": list(seeds), "rows": rows, "summary": summarise(rows)}
    if out_dir is not None:
        d = Path(out_dir)
        clean_stale_temporaries(d)
        buf = io.StringIO()
        fields = [k for k in rows[0] if k != "failed_limits"] + ["failed_limits"]
        w = csv.DictWriter(buf, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({**r, "failed_limits": ";".join(r["failed_limits"])})
        _write_text(d / "sweep.csv", buf.getvalue())
        _write_text(d / "sweep.json", json.dumps(out, indent=2) + "\n")
        _write_text(d / "sweep.md", format_summary(out["summary"], seeds) + "\n")
    return out
