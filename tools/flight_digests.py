#!/usr/bin/env python3
"""Fly every shipped scenario with every autopilot and print (or, with --write, store) each flight's
digest (:meth:`flightctl.flight.results.RunResult.digest`) in tests/data/flight_digests.json, which
tests/test_flight_digests.py compares against. Write it only in a commit that changes the flights on
purpose, and say so in its message.

Usage:  python tools/flight_digests.py [--write]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flightctl.control import autopilot_names, make_autopilot
from flightctl.flight.loop import fly
from flightctl.flight.results import platform_fingerprint
from flightctl.flight.scenario import list_scenarios, load_scenario

OUT = Path(__file__).resolve().parent.parent / "tests" / "data" / "flight_digests.json"


def digests() -> dict[str, dict]:
    out = {}
    for name, _ in list_scenarios():
        for ctl in autopilot_names():
            r = fly(load_scenario(name), make_autopilot(ctl))
            out[f"{name}/{ctl}"] = {"digest": r.digest(), "status": r.status,
                                    "physics_steps": r.summary["metadata"]["physics_steps"]}
            print(f"{name:16s} {ctl:4s} {r.status:8s} {out[f'{name}/{ctl}']['digest'][:16]}", file=sys.stderr)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"store them in {OUT.relative_to(OUT.parents[2])}")
    args = ap.parse_args(argv)
    d = digests()
    d["_platform"] = platform_fingerprint()  # digests are bit-reproducible on the platform that wrote them
    text = json.dumps(d, indent=1, sort_keys=True) + "\n"
    if args.write:
        OUT.write_text(text)
        print(f"wrote {OUT}")
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
