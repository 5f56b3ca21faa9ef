#!/usr/bin/env python3
"""How much of the roll control the gusts' sideslip takes in the last 100 ft, over turbulence seeds.

    python tools/roll_authority.py [--scenarios dryden-moderate,dryden-light] [--controllers smc,pid]
                                   [--seeds 1001-1020] [--jobs 2] [--json FILE]

Flies each (scenario, controller, seed) and, at 10 Hz between 8 and 100 ft above the runway with the
gear down, compares the bare airframe's rolling moment at the measured sideslip with the rolling
moment of full virtual aileron through NASA's mixer, both from NASA's DAVE-ML build-up
(flightctl.analysis.authority). Prints per scenario and autopilot the pooled demand (its median,
90th percentile, and the shares of samples over one half and over one), the touchdown bank RMS and
how many flights missed the 5-deg bank limit, and the mean share over one half in the flights
that missed it against those that did not.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from flightctl.analysis.workers import check_jobs, worker_pool  # noqa: E402

BANK_LIMIT_DEG = 5.0  # flightctl.analysis.metrics.TOUCHDOWN_LIMITS


@functools.lru_cache(maxsize=1)
def nasa_model():
    """NASA's DAVE-ML model, read once per worker process."""
    from flightctl.core.resources import aircraft_dir
    from flightctl.vehicle import daveml

    return daveml.load(aircraft_dir() / "hl20" / "source" / "HL20_aero.dml")


def fly_one(job) -> dict:
    scenario, controller, seed = job
    from flightctl.analysis.authority import demand_summary, sideslip_demand
    from flightctl.control import make_autopilot
    from flightctl.flight.loop import fly
    from flightctl.flight.scenario import apply_overrides, load_scenario

    model = nasa_model()
    r = fly(apply_overrides(load_scenario(scenario), [f"seed={seed}"]), make_autopilot(controller))
    d = sideslip_demand(model, r.columns)
    td = r.summary.get("touchdown") or {}
    return {"scenario": scenario, "controller": controller, "seed": seed, "status": r.status,
            "touchdown_phi_deg": td.get("phi_deg"), "demand": d.tolist(), **demand_summary(d)}


def table(rows: list[dict]) -> list[dict]:
    from flightctl.analysis.authority import demand_summary

    out = []
    for key in dict.fromkeys((r["scenario"], r["controller"]) for r in rows):
        sel = [r for r in rows if (r["scenario"], r["controller"]) == key]
        pooled = np.concatenate([np.asarray(r["demand"]) for r in sel]) if sel else np.empty(0)
        phis = [r["touchdown_phi_deg"] for r in sel if r["touchdown_phi_deg"] is not None]
        miss = [r for r in sel if r["touchdown_phi_deg"] is not None and abs(r["touchdown_phi_deg"]) > BANK_LIMIT_DEG]
        ok = [r for r in sel if r["touchdown_phi_deg"] is not None and abs(r["touchdown_phi_deg"]) <= BANK_LIMIT_DEG]
        mean = lambda rs: float(np.mean([r["over_half"] for r in rs if r["over_half"] is not None])) if rs else None  # noqa: E731
        out.append({"scenario": key[0], "controller": key[1], "flights": len(sel), **demand_summary(pooled),
                    "touchdown_phi_rms_deg": float(np.sqrt(np.mean(np.square(phis)))) if phis else None,
                    "bank_misses": len(miss), "over_half_bank_miss": mean(miss), "over_half_bank_ok": mean(ok)})
    return out


def markdown(tab: list[dict], seeds: list[int]) -> str:
    f = lambda v, fmt: "-" if v is None else format(v, fmt)  # noqa: E731
    lines = [f"| scenario ({seeds[0]}-{seeds[-1]}) | autopilot | samples | demand median | p90 | share > 0.5 | share > 1 "
             "| touchdown bank RMS, deg | bank misses | share > 0.5: misses / others |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for e in tab:
        lines.append(f"| {e['scenario']} | {e['controller']} | {e['n']} | {f(e['median'], '.2f')} | {f(e['p90'], '.2f')} "
                     f"| {f(e['over_half'], '.1%')} | {f(e['over_one'], '.1%')} | {f(e['touchdown_phi_rms_deg'], '.2f')} "
                     f"| {e['bank_misses']}/{e['flights']} | {f(e['over_half_bank_miss'], '.1%')} / "
                     f"{f(e['over_half_bank_ok'], '.1%')} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="dryden-moderate,dryden-light")
    ap.add_argument("--controllers", default="smc,pid")
    ap.add_argument("--seeds", default="1001-1020", help="1-20, 1,4,9 or 1-5,10 (default 1001-1020)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None, help="also write the rows and the table to this file")
    args = ap.parse_args(argv)
    from flightctl.analysis.sweep import parse_seeds
    from flightctl.control import autopilot_names, parse_controllers
    from flightctl.flight.scenario import load_scenarios

    try:
        seeds = parse_seeds(args.seeds)
        check_jobs(args.jobs)
        controllers = parse_controllers(args.controllers)
        unknown = [c for c in controllers if c not in autopilot_names()]
        if unknown:
            raise ValueError(f"--controllers: unknown {', '.join(unknown)}; allowed: {', '.join(autopilot_names())}")
        scenarios = [s.strip() for s in args.scenarios.split(",") if s.strip()]
        load_scenarios(scenarios)  # a bad name is refused before anything is flown
    except ValueError as exc:
        raise SystemExit(f"roll_authority: {exc}") from None
    jobs = [(sc, c, s) for sc in scenarios for c in controllers for s in seeds]
    with worker_pool(args.jobs) as pool:
        rows = list(pool.map(fly_one, jobs))
    tab = table(rows)
    print(markdown(tab, seeds))
    if args.json:
        Path(args.json).write_text(json.dumps({"seeds": seeds, "rows": rows, "table": tab}) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
