#!/usr/bin/env python3
"""Two checkouts' `flightctl bench` in one run: the repetitions interleaved (before, after, before,
after, ...), so a shared machine's drift cancels in the ratios. Each side runs in its own Python
(a virtual environment with that checkout installed); the `engine` case comes from the after side
and both sides' ratios to it are the medians of the per-repetition ratios (the engine is JSBSim's own
cost for the vehicle's mass, gear and flight controls: the same for both when they share them).

Usage:  python tools/bench_compare.py --before OTHER/.venv/bin/python [--after PYTHON] [--repeat 3]
                                      [--seconds S] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

CASES = ("engine", "floor", "pid", "smc", "smc+rrd")


def bench(python: str, cases: list[str], seconds: float | None) -> dict:
    cmd = [python, "-m", "flightctl", "bench", "--repeat", "1", "--json", "--cases", ",".join(cases)]
    if seconds:
        cmd += ["--seconds", str(seconds)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    return json.loads(out)["cases"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="the other checkout's Python")
    ap.add_argument("--after", default=sys.executable, help="this checkout's Python (default: this one)")
    ap.add_argument("--before-cases", default="floor,pid,smc,smc+rrd",
                    help="the cases the other checkout's bench knows (default: without engine)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    before_cases = args.before_cases.split(",")
    runs = {"before": [], "after": []}
    for rep in range(args.repeat):
        for side, py, cases in (("before", args.before, before_cases), ("after", args.after, list(CASES))):
            runs[side].append(bench(py, cases, args.seconds))
            print(f"bench_compare {rep + 1}/{args.repeat} {side} done", file=sys.stderr, flush=True)
    engine = [r["engine"] for r in runs["after"]]
    table = {}
    for side in ("before", "after"):
        table[side] = {}
        for kind in CASES:
            reps = [r[kind] for r in runs[side] if kind in r]
            if not reps:
                continue
            table[side][kind] = {
                "us_per_step": statistics.median(c["us_per_step"] for c in reps),
                "cpu_us_per_step": statistics.median(c["cpu_us_per_step"] for c in reps),
                "ratio_to_engine": statistics.median(c["us_per_step"] / e["us_per_step"] for c, e in zip(reps, engine)),
                "cpu_ratio_to_engine": statistics.median(c["cpu_us_per_step"] / e["cpu_us_per_step"]
                                                         for c, e in zip(reps, engine)),
                "ratio_to_floor": statistics.median(c["us_per_step"] / r["floor"]["us_per_step"]
                                                    for c, r in zip(reps, runs[side])),
                "peak_rss_mb": max(c["peak_rss_mb"] for c in reps),
                "us_per_step_runs": [c["us_per_step"] for c in reps],
            }
        rrd, smc = table[side].get("smc+rrd"), table[side].get("smc")
        if rrd and smc:
            table[side]["rerun_overhead"] = statistics.median(
                a["smc+rrd"]["us_per_step"] / a["smc"]["us_per_step"] - 1.0 for a in runs[side])
    if args.json:
        print(json.dumps(table, indent=2))
        return 0
    print(f"median of {args.repeat} interleaved repetitions (wall us per physics step; ratios: medians of the "
          "per-repetition ratios; engine from the after side)")
    print("| case | before us/step | before x engine | before cpu x engine | after us/step | after x engine "
          "| after cpu x engine | after x floor |")
    print("|---|---|---|---|---|---|---|---|")
    for kind in CASES:
        b, a = table["before"].get(kind), table["after"].get(kind)
        bs = f"{b['us_per_step']:.1f} | {b['ratio_to_engine']:.2f} | {b['cpu_ratio_to_engine']:.2f}" if b else "- | - | -"
        print(f"| {kind} | {bs} | {a['us_per_step']:.1f} | {a['ratio_to_engine']:.2f} | "
              f"{a['cpu_ratio_to_engine']:.2f} | {a['ratio_to_floor']:.2f} |")
    for side in ("before", "after"):
        if "rerun_overhead" in table[side]:
            print(f"Rerun file sink, {side}: +{100 * table[side]['rerun_overhead']:.1f} % to the SMC/SMDO flight")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
