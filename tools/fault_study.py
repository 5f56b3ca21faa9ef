#!/usr/bin/env python3
"""Landing rates under sensor errors and under a jammed body flap (docs/sensors.md, docs/faults.md).

Four studies, each a loop over flights in worker processes (flightctl.analysis.workers),
every flight judged by the touchdown limits of flightctl.analysis.metrics, every rate with its Wilson
95 % interval (flightctl.analysis.stats.wilson_interval):

  sensors  the nominal scenario with [sensors] preset = ideal, nominal, degraded; flight i flies
           turbulence seed i + 1 (the sensor errors are drawn from the same seed in their own
           stream), so the presets and the autopilots are compared on the same turbulence;
  faults   the jam-lower-body-flap scenario with its fault dispersed: flight i draws the jammed
           body flap (one of the four, equally likely), its position (uniform over that flap's
           travel: faults.0.position_frac) and the time (uniform in [0, T_MAX_S] s after the TAEM
           interface: faults.0.t_s) from numpy's SeedSequence(STUDY_SEED, spawn_key=(i,)), and
           turbulence seed i + 1; each cell (autopilot x allocator x detection) flies the same
           draws. Detection: faults.0.detect_delay_s = 0.5 s; without: 3600 s (after the flight);
  scenarios  each shipped fault and sensor scenario once (seed 1), both autopilots, both allocators;
  delays   the measurement delay each autopilot and allocator tolerates: the nominal's first 200 s
           (the supersonic and transonic part, where the loops are fastest) with delays of 0 to 100 ms.

Rows are appended to OUT (JSON lines) as flights finish; a second run with the same OUT flies only
the missing ones. Prints the tables as Markdown.

Usage:  nice python tools/fault_study.py sensors|faults|scenarios|delays [--flights 40] [--jobs 2] [--out FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

STUDY_SEED = 20240616
T_MAX_S = 300.0  # the fault time is drawn in [0, T_MAX_S] s: the nominal touches down at 312-324 s
BODY_FLAPS = ("left_upper_body_flap", "right_upper_body_flap", "left_lower_body_flap", "right_lower_body_flap")
PRESETS = ("ideal", "nominal", "degraded")
SCENARIOS = ("jam-lower-body-flap", "rudder-jam", "wing-flap-loe", "rate-limit-half", "sensors-nominal", "sensors-degraded")
DELAYS_MS = (0.0, 16.7, 25.0, 33.3, 41.7, 58.3, 75.0, 100.0)  # whole physics steps at 120 Hz: 0, 2, 3, 4, 5, 7, 9, 12
PAIRS = (("smc", "nasa"), ("smc", "constrained"), ("pid", "nasa"), ("pid", "constrained"))
FAULT_CELLS = (  # (autopilot, allocator, detection)
    ("smc", "constrained", True), ("smc", "constrained", False), ("pid", "constrained", True),
    ("pid", "constrained", False), ("smc", "nasa", False), ("pid", "nasa", False),
)


def fault_draw(i: int) -> dict:
    rng = np.random.default_rng(np.random.SeedSequence(STUDY_SEED, spawn_key=(i,)))
    return {"surface": BODY_FLAPS[int(rng.integers(len(BODY_FLAPS)))], "position_frac": float(rng.uniform()),
            "t_s": float(rng.uniform(0.0, T_MAX_S))}


def jobs_of(study: str, flights: int) -> list[dict]:
    out = []
    for i in range(flights):
        if study == "scenarios":
            if i == 0:
                out += [{"study": study, "i": 0, "controller": c, "allocator": a, "preset": name, "scenario": name,
                         "overrides": []} for name in SCENARIOS for c, a in PAIRS]
        elif study == "delays":
            if i == 0:
                out += [{"study": study, "i": 0, "controller": c, "allocator": a, "preset": f"{ms:g} ms",
                         "scenario": "nominal", "overrides": [f"sensors.measurement_delay_ms={ms}", "sim.t_max_s=200"]}
                        for ms in DELAYS_MS for c, a in PAIRS]
        elif study == "sensors":
            for preset in PRESETS:
                for ctl in ("smc", "pid"):
                    out.append({"study": study, "i": i, "controller": ctl, "allocator": "nasa", "preset": preset,
                                "scenario": "nominal", "overrides": [f"sensors.preset={preset}", f"seed={i + 1}"]})
        else:
            d = fault_draw(i)
            for ctl, alloc, detect in FAULT_CELLS:
                out.append({"study": study, "i": i, "controller": ctl, "allocator": alloc, "detection": detect, **d,
                            "scenario": "jam-lower-body-flap",
                            "overrides": [f"faults.0.surface={d['surface']}", f"faults.0.position_frac={d['position_frac']!r}",
                                          f"faults.0.t_s={d['t_s']!r}", f"faults.0.detect_delay_s={0.5 if detect else 3600.0}",
                                          f"seed={i + 1}"]})
    return out


def key(job: dict) -> str:
    return json.dumps([job["study"], job["i"], job["controller"], job["allocator"], job.get("preset"),
                       job.get("detection")])


def fly_one(job: dict) -> dict:
    """One flight; a compact row (top level, for the worker processes)."""
    from flightctl.analysis.metrics import attach_metrics
    from flightctl.control import make_autopilot
    from flightctl.flight.loop import FlightConfig, fly
    from flightctl.flight.scenario import apply_overrides, load_scenario

    sc = apply_overrides(load_scenario(job["scenario"]), job["overrides"])
    res = attach_metrics(fly(sc, make_autopilot(job["controller"]), config=FlightConfig(allocator=job["allocator"])))
    checks = (res.summary.get("metrics", {}).get("touchdown") or {}).get("checks", {})
    td = res.summary.get("touchdown") or {}
    return {**job, "status": res.status, "reason": res.summary.get("reason", ""),
            "all_limits_pass": bool(checks) and all(c.get("pass") for c in checks.values()),
            "failed_limits": [k for k, c in checks.items() if not c.get("pass")],
            "sink_rate_fps": td.get("sink_rate_fps"), "keas_kt": td.get("keas_kt"), "x_rwy_ft": td.get("x_rwy_ft"),
            "y_rwy_ft": td.get("y_rwy_ft"), "wall_time_s": res.summary["metadata"]["wall_time_s"],
            "t_end_s": res.summary["metadata"]["physics_steps"] / sc.sim.rate_hz}


def rate_cell(rows: list[dict]) -> str:
    from flightctl.analysis.stats import wilson_interval

    n, k = len(rows), sum(r["all_limits_pass"] for r in rows)
    lo, hi = wilson_interval(k, n)
    return f"{k}/{n} = {100.0 * k / n:.0f} % [{100.0 * lo:.0f}, {100.0 * hi:.0f}]" if n else "-"


def failures(rows: list[dict]) -> str:
    counts: dict[str, int] = {}
    for r in rows:
        if r["status"] != "landed":
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        for f in r["failed_limits"] if r["status"] == "landed" else ():
            counts[f] = counts.get(f, 0) + 1
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) or "-"


def median(rows: list[dict], k: str) -> str:
    v = [r[k] for r in rows if r[k] is not None]
    return f"{float(np.median(v)):.2f}" if v else "-"


def tables(study: str, rows: list[dict]) -> str:
    out = []
    if study == "scenarios":
        out += ["| scenario | autopilot | allocator | status | inside every limit | missed | sink ft/s | KEAS | x ft | y ft |",
                "|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            td = r["sink_rate_fps"] is not None
            out.append(f"| {r['scenario']} | {r['controller']} | {r['allocator']} | {r['status']} "
                       f"| {'yes' if r['all_limits_pass'] else 'no'} | {', '.join(r['failed_limits']) or '-'} | "
                       + (f"{r['sink_rate_fps']:.2f} | {r['keas_kt']:.1f} | {r['x_rwy_ft']:.0f} | {r['y_rwy_ft']:.1f} |"
                          if td else "- | - | - | - |"))
    elif study == "delays":
        out += ["| measurement delay | " + " | ".join(f"{c} + {a}" for c, a in PAIRS) + " |", "|---" * 5 + "|"]
        for ms in DELAYS_MS:
            cells = []
            for c, a in PAIRS:
                r = next((r for r in rows if (r["preset"], r["controller"], r["allocator"]) == (f"{ms:g} ms", c, a)), None)
                cells.append("-" if r is None else "flies" if r["status"] == "timeout" else f"{r['status']} at {r['t_end_s']:.0f} s")
            out.append(f"| {ms:g} ms | " + " | ".join(cells) + " |")
    elif study == "sensors":
        out += ["| sensors | autopilot | inside every limit [Wilson 95 %] | not landed, limits missed | median sink ft/s | median KEAS |",
                "|---|---|---|---|---|---|"]
        for preset in PRESETS:
            for ctl in ("smc", "pid"):
                rs = [r for r in rows if r["preset"] == preset and r["controller"] == ctl]
                out.append(f"| {preset} | {ctl} | {rate_cell(rs)} | {failures(rs)} | {median(rs, 'sink_rate_fps')} "
                           f"| {median(rs, 'keas_kt')} |")
    else:
        out += ["| autopilot | allocator | detection | inside every limit [Wilson 95 %] | not landed, limits missed | median sink ft/s |",
                "|---|---|---|---|---|---|"]
        for ctl, alloc, detect in FAULT_CELLS:
            rs = [r for r in rows if (r["controller"], r["allocator"], r["detection"]) == (ctl, alloc, detect)]
            out.append(f"| {ctl} | {alloc} | {'0.5 s' if detect else 'none'} | {rate_cell(rs)} | {failures(rs)} "
                       f"| {median(rs, 'sink_rate_fps')} |")
        out += ["", "By jammed flap (SMC/SMDO, constrained allocator, detection 0.5 s):", "",
                "| flap | inside every limit |", "|---|---|"]
        for s in BODY_FLAPS:
            rs = [r for r in rows if r["surface"] == s and (r["controller"], r["allocator"], r["detection"]) == ("smc", "constrained", True)]
            out.append(f"| {s} | {rate_cell(rs)} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=("sensors", "faults", "scenarios", "delays"))
    ap.add_argument("--flights", type=int, default=40, help="dispersed flights per cell (default 40)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default=None, help="rows as JSON lines (default: runs/<study>_study.jsonl)")
    args = ap.parse_args(argv)
    out = Path(args.out or f"runs/{args.study}_study.jsonl")
    out.parent.mkdir(parents=True, exist_ok=True)
    done = {}
    if out.is_file():
        for line in out.read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                done[key(r)] = r
    todo = [j for j in jobs_of(args.study, args.flights) if key(j) not in done]
    print(f"{len(done)} rows in {out}, {len(todo)} flights to fly", file=sys.stderr)
    if todo:
        from concurrent.futures import as_completed

        from flightctl.analysis.workers import worker_pool

        with worker_pool(args.jobs) as pool, open(out, "a") as fh:
            futures = [pool.submit(fly_one, j) for j in todo]
            for n, f in enumerate(as_completed(futures), 1):
                r = f.result()
                done[key(r)] = r
                fh.write(json.dumps(r) + "\n")
                fh.flush()
                print(f"{n}/{len(todo)} {r['controller']} {r['allocator']} {r.get('preset') or r.get('surface')} "
                      f"{r['status']} {'pass' if r['all_limits_pass'] else 'FAIL'}", file=sys.stderr)
    order = [key(j) for j in jobs_of(args.study, args.flights)]
    print(tables(args.study, [done[k] for k in order if k in done]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
