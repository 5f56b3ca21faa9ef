#!/usr/bin/env python3
"""Re-measure the seed chapter's claims (sec. 8.3.4) over turbulence seeds, both autopilots.

    python tools/seed_claims.py [--seeds 1001-1020] [--jobs 2] [--json FILE]

The chapter compares the SMC/SMDO with a gain-scheduled PID baseline in two cases, nominal wind and
a severe head-wind gust (25 deg of angle of attack imposed for 3 s at 185 s), and claims:
  1. Nz and roll tracking "far better" with the SMC/SMDO, roll followed almost perfectly;
  2. the yaw-rate command followed very closely by the SMC/SMDO, not by the baseline;
  3. SMC surface commands more aggressive: larger transient deflections, similar averages;
  4. in the gust, the SMC/SMDO keeps roll and yaw errors as in the nominal case, while the baseline
     rolls through 360 deg with yaw rates up to 50 deg/s.
For the shipped `nominal` and `seed-gust` scenarios over the seeds, this prints per controller the
median (and range) of each measure and, for each, in how many seeds the SMC/SMDO's value is the
smaller: flightctl.analysis.metrics (time-weighted RMS; each autopilot against the guidance's command;
the yaw-rate reference includes the coordinated-turn rate). One flight per (scenario, controller, seed).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from flightctl.analysis.workers import check_jobs, worker_pool  # noqa: E402

CONTROLLERS = ("smc", "pid")
MEASURES = (
    # key, scenario, label
    ("nz_rms", "nominal", "Nz RMS error, whole flight (g)"),
    ("nz_rms_sub", "nominal", "Nz RMS error, subsonic (g)"),
    ("phi_rms", "nominal", "roll RMS error (deg)"),
    ("r_rms", "nominal", "yaw-rate RMS error (deg/s)"),
    ("rate_mean", "nominal", "surfaces' mean |rate| (deg/s)"),
    ("rate_peak", "nominal", "surfaces' largest |rate| (deg/s)"),
    ("gust_nz_max", "seed-gust", "gust window: largest Nz error (g)"),
    ("gust_phi_max", "seed-gust", "gust window: largest |roll| unwrapped (deg)"),
    ("gust_r_max", "seed-gust", "gust window: largest |yaw rate| (deg/s)"),
    ("gust_phi_rms", "seed-gust", "gust window: roll RMS error (deg)"),
)


def seeds_of(text: str) -> list[int]:
    a, _, b = text.partition("-")
    lo, hi = int(a), int(b or a)
    if not 0 <= lo <= hi <= 2**31 - 1 or hi - lo > 1000:
        raise SystemExit(f"seed_claims: --seeds {text!r}: give A-B with 0 <= A <= B, at most 1,001 seeds")
    return list(range(lo, hi + 1))


def fly_one(job) -> dict:
    scenario, controller, seed = job
    from flightctl.analysis.metrics import run_metrics, surface_activity, tracking_errors
    from flightctl.control import make_autopilot
    from flightctl.flight.loop import fly
    from flightctl.flight.scenario import apply_overrides, load_scenario

    r = fly(apply_overrides(load_scenario(scenario), [f"seed={seed}"]), make_autopilot(controller))
    m = run_metrics(r)
    out = {"scenario": scenario, "controller": controller, "seed": seed, "status": r.status}
    if scenario == "nominal":
        t, mach = np.asarray(r["t_s"]), np.asarray(r["mach"])
        sub = np.flatnonzero(mach < 1.0)
        t_sub = float(t[sub[0]]) if len(sub) else None
        out["nz_rms"] = m["tracking"]["nz"]["rms"]
        out["nz_rms_sub"] = tracking_errors(r, t0_s=t_sub)["nz"]["rms"] if t_sub is not None else None
        out["phi_rms"] = m["tracking"]["phi"]["rms"]
        out["r_rms"] = m["tracking"]["r"]["rms"]
        act = surface_activity(r)
        out["rate_mean"] = float(np.mean([s["mean_abs_rate_dps"] for s in act.values()]))
        out["rate_peak"] = float(max(s["max_abs_rate_dps"] for s in act.values()))
    else:
        g = m["gust_window"] or {}
        tr, ex = g.get("tracking", {}), g.get("excursions", {})
        out["gust_nz_max"] = tr.get("nz", {}).get("max_abs")
        out["gust_phi_rms"] = tr.get("phi", {}).get("rms")
        out["gust_phi_max"] = ex.get("phi_unwrapped_max_abs_deg")
        out["gust_r_max"] = ex.get("r_max_abs_dps")
    return out


def summarise(rows: list[dict], seeds: list[int]) -> list[dict]:
    table = []
    for key, scenario, label in MEASURES:
        by = {c: {r["seed"]: r.get(key) for r in rows if r["scenario"] == scenario and r["controller"] == c}
              for c in CONTROLLERS}
        entry = {"measure": key, "scenario": scenario, "label": label}
        for c in CONTROLLERS:
            vals = [v for v in by[c].values() if v is not None]
            entry[c] = {"median": statistics.median(vals) if vals else None,
                        "min": min(vals) if vals else None, "max": max(vals) if vals else None, "n": len(vals)}
        both = [s for s in seeds if by["smc"].get(s) is not None and by["pid"].get(s) is not None]
        entry["smc_smaller"] = sum(by["smc"][s] < by["pid"][s] for s in both)
        entry["pairs"] = len(both)
        table.append(entry)
    return table


def markdown(table: list[dict], seeds: list[int]) -> str:
    head = f"| measure ({seeds[0]}-{seeds[-1]}) | SMC/SMDO median [range] | PID median [range] | SMC smaller in |"
    lines = [head, "|---|---|---|---|"]
    fmt = lambda e: "-" if e["median"] is None else f"{e['median']:.3g} [{e['min']:.3g}, {e['max']:.3g}]"  # noqa: E731
    for e in table:
        lines.append(f"| {e['scenario']}: {e['label']} | {fmt(e['smc'])} | {fmt(e['pid'])} | "
                     f"{e['smc_smaller']} of {e['pairs']} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1001-1020")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None, help="also write the rows and the table to this file")
    args = ap.parse_args(argv)
    seeds = seeds_of(args.seeds)
    try:
        check_jobs(args.jobs)
    except ValueError as exc:
        raise SystemExit(f"seed_claims: {exc}") from None
    jobs = [(sc, c, s) for sc in ("nominal", "seed-gust") for c in CONTROLLERS for s in seeds]
    with worker_pool(args.jobs) as pool:
        rows = list(pool.map(fly_one, jobs))
    table = summarise(rows, seeds)
    statuses = {(sc, c): sum(r["status"] == "landed" for r in rows if r["scenario"] == sc and r["controller"] == c)
                for sc in ("nominal", "seed-gust") for c in CONTROLLERS}
    print(markdown(table, seeds))
    print("landed: " + ", ".join(f"{sc} {c} {n}/{len(seeds)}" for (sc, c), n in statuses.items()))
    if args.json:
        Path(args.json).write_text(json.dumps({"seeds": seeds, "rows": rows, "table": table}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
