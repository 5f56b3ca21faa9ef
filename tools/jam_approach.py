#!/usr/bin/env python3
"""What the approach alone can make of a jammed body flap: the landing with the energy there.

    python tools/jam_approach.py [--angles 20,24,26] [--seeds 1001-1003] [--jobs 2]

The fault campaign's large jams arrive at the outer glideslope short of energy (docs/faults.md). This
takes that away: each flight starts on the outer glideslope at 10,000 ft and 300 KEAS, the `approach`
scenario's start (the jam-lower-body-flap scenario with its initial state moved there, so its light
steady wind and light turbulence), with one body flap jammed from t = 1 s and detected 0.5 s later,
the constrained allocator reallocating. The glideslope angle is the counterfactual: the guidance's
approach geometry with another outer glideslope angle (same aim point, preflare radius, flare; the
flight starts on that line), not a shipped design. Per autopilot, angle and jam it prints the
flights inside every touchdown limit and each flight's touchdown speed and sink (or its status), as
the markdown table of docs/faults.md ("What the approach could do with the energy").
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from flightctl.analysis.workers import check_jobs, worker_pool  # noqa: E402
from flightctl.analysis.sweep import parse_seeds  # noqa: E402

JAMS = (("left_lower_body_flap", 35.0), ("left_lower_body_flap", 45.0), ("left_lower_body_flap", 55.0),
        ("left_upper_body_flap", -25.0), ("left_upper_body_flap", -35.0), ("left_upper_body_flap", -45.0))
CONTROLLERS = ("smc", "pid")
H_START_FT, KEAS_START_KT = 10000.0, 300.0


def fly_one(ctl: str, angle_deg: float, flap: str, deg: float, seed: int) -> tuple:
    """(status, inside every limit, touchdown KEAS, sink ft/s, limits missed) of one flight."""
    from flightctl.analysis.metrics import touchdown_check
    from flightctl.control import make_autopilot
    from flightctl.flight.loop import FlightConfig, fly
    from flightctl.flight.scenario import apply_overrides, load_scenario
    from flightctl.guidance import Guidance, profiles

    x0 = profiles.X_AIM_OGS_FT - H_START_FT / math.tan(math.radians(angle_deg))  # on that glideslope
    sc = apply_overrides(load_scenario("jam-lower-body-flap"), [
        f"seed={seed}", f"initial.x_rwy_ft={x0}", "initial.y_rwy_ft=0.0", f"initial.h_rwy_ft={H_START_FT}",
        "initial.psi_rwy_deg=0.0", f"initial.keas_kt={KEAS_START_KT}", f"initial.gamma_deg={-angle_deg}",
        f"faults.0.surface={flap}", f"faults.0.position_deg={deg}", "faults.0.t_s=1.0"])
    guidance = Guidance()
    guidance.al.geom = replace(guidance.al.geom, gamma_ogs_deg=angle_deg)
    r = fly(sc, make_autopilot(ctl), guidance=guidance, config=FlightConfig(allocator="constrained"))
    td = r.summary["touchdown"]
    if not td:
        return r.summary["status"], False, None, None, ()
    chk = touchdown_check(td)
    missed = tuple(k for k, v in chk["checks"].items() if not v["pass"])
    return r.summary["status"], bool(chk["all_pass"]), td["keas_kt"], td["sink_rate_fps"], missed


def cell(results: list[tuple]) -> str:
    inside = sum(1 for r in results if r[1])
    each = ", ".join(f"{r[2]:.0f}/{r[3]:.1f}" if r[2] is not None else r[0] for r in results)
    return f"{inside}/{len(results)}: {each}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--angles", default="20,24,26", help="outer glideslope angles, deg, comma-separated (default 20,24,26)")
    ap.add_argument("--seeds", default="1001-1003", help="turbulence seeds (default 1001-1003)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    args = ap.parse_args(argv)
    try:
        angles = [float(a) for a in args.angles.split(",")]
        if not all(15.0 <= a <= 26.0 for a in angles):
            raise ValueError(f"--angles {args.angles}: each in [15, 26] deg (steeper, the preflare ends below the flare height)")
        seeds = parse_seeds(args.seeds)
        check_jobs(args.jobs)
    except ValueError as exc:
        ap.error(str(exc))
    keys = [(c, a, f, d, s) for c in CONTROLLERS for a in angles for f, d in JAMS for s in seeds]
    with worker_pool(args.jobs) as pool:
        out = dict(zip(keys, pool.map(fly_one, *zip(*keys))))
    print("| jam | " + " | ".join(f"{'SMC/SMDO' if c == 'smc' else 'PID'} {a:g} deg" for c in CONTROLLERS for a in angles) + " |")
    print("|---|" + "---|" * (len(CONTROLLERS) * len(angles)))
    for f, d in JAMS:
        cells = [cell([out[(c, a, f, d, s)] for s in seeds]) for c in CONTROLLERS for a in angles]
        print(f"| {f.replace('_', ' ')} {d:+.0f} deg | " + " | ".join(cells) + " |")
    print(f"\n(each cell: flights inside every touchdown limit, then each flight's touchdown KEAS/sink ft/s or its "
          f"status; seeds {args.seeds})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
