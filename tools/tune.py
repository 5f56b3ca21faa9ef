#!/usr/bin/env python3
"""Tune an autopilot's free parameters by the project's one tuning protocol (flightctl.analysis.tuning).

    python tools/tune.py --controller smc|pid [--scenarios nominal,tailwind,...] [--train-seeds 11-14]
                         [--holdout-seeds 101-110] [--evaluations 40] [--jobs 2] [--out FILE.json]

Prints the search's progress, the best parameters, and the default and the best flown on the
held-out seeds (pass counts per scenario, never used by the search); writes everything to --out.
The parameters it chose for the shipped autopilots, and the runs that chose them, are in
docs/tuning.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from flightctl.analysis import tuning as T  # noqa: E402
from flightctl.analysis.stats import wilson_interval  # noqa: E402
from flightctl.analysis.workers import check_jobs, worker_pool  # noqa: E402

DEFAULT_SCENARIOS = "nominal,dryden-moderate,tailwind,windshear,crosswind-20kt"


def seeds_of(text: str) -> list[int]:
    a, _, b = text.partition("-")
    lo, hi = int(a), int(b or a)
    if not 0 <= lo <= hi <= 2**31 - 1 or hi - lo > 1000:
        raise SystemExit(f"tune: seeds {text!r}: give A-B with 0 <= A <= B, at most 1,001 seeds")
    return list(range(lo, hi + 1))


def holdout(controller: str, values: dict, scenarios, seeds, mapper) -> dict:
    """Per scenario: flights inside every limit, with the Wilson 95 % interval."""
    out = {}
    for sc in scenarios:
        ev = T.evaluate(controller, values, [sc], seeds, mapper)
        lo, hi = wilson_interval(ev.inside, ev.flights)
        out[sc] = {"inside": ev.inside, "flights": ev.flights, "cost": ev.cost, "wilson95": [lo, hi]}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", required=True, choices=sorted(T.SPACES))
    ap.add_argument("--scenarios", default=DEFAULT_SCENARIOS)
    ap.add_argument("--train-seeds", default="11-14")
    ap.add_argument("--holdout-seeds", default="101-110")
    ap.add_argument("--evaluations", type=int, default=40)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--start", default=None, help="JSON object of starting values (default: the autopilot's defaults)")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    scenarios = [s for s in args.scenarios.split(",") if s]
    train, held = seeds_of(args.train_seeds), seeds_of(args.holdout_seeds)
    if set(train) & set(held):
        raise SystemExit("tune: the training and held-out seeds overlap")
    start = json.loads(args.start) if args.start else None
    try:
        check_jobs(args.jobs)
    except ValueError as exc:
        raise SystemExit(f"tune: {exc}") from None
    with worker_pool(args.jobs) as pool:
        def progress(i, ev):
            vals = ", ".join(f"{k} {v:.3g}" for k, v in ev.values.items())
            print(f"[{i:3d}] cost {ev.cost:7.3f} inside {ev.inside}/{ev.flights}  {vals}", flush=True)

        res = T.tune(args.controller, scenarios, train, args.evaluations, pool.map, progress, start)
        best, default = res["best"], res["default"]
        print(f"default: cost {default.cost:.3f}, {default.inside}/{default.flights} inside every limit (training)")
        print(f"best:    cost {best.cost:.3f}, {best.inside}/{best.flights}  " + json.dumps(best.values))
        report = {"controller": args.controller, "scenarios": scenarios, "train_seeds": train, "holdout_seeds": held,
                  "evaluations": len(res["history"]),
                  "default": {"values": default.values, "train_cost": default.cost, "train_inside": default.inside,
                              "holdout": holdout(args.controller, default.values, scenarios, held, pool.map)},
                  "best": {"values": best.values, "train_cost": best.cost, "train_inside": best.inside,
                           "holdout": holdout(args.controller, best.values, scenarios, held, pool.map)},
                  "history": [{"values": e.values, "cost": e.cost, "inside": e.inside} for e in res["history"]]}
    for which in ("default", "best"):
        h = report[which]["holdout"]
        print(f"held-out seeds {held[0]}-{held[-1]}, {which}: " + ", ".join(
            f"{sc} {v['inside']}/{v['flights']}" for sc, v in h.items()))
    if args.out:
        Path(args.out).write_text(json.dumps(report, indent=1) + "\n")
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
