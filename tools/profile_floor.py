#!/usr/bin/env python3
"""Step bare JSBSim (the HL-20, or the bench's engine vehicle) from the nominal scenario's trimmed
initial condition with the surfaces held, for profiling JSBSim itself; prints the CPU time per step.

Instruction counts, repeatable on a shared machine (docs/performance.md):
  valgrind --tool=callgrind --toggle-collect='JSBSim::FGFDMExec::Run()' \\
      python tools/profile_floor.py --steps 1200 [--engine]
  callgrind_annotate --inclusive=yes callgrind.out.<pid>

Usage:  python tools/profile_floor.py [--steps N] [--engine]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time

from flightctl.analysis.bench import engine_aircraft
from flightctl.flight.initial import initial_condition
from flightctl.flight.scenario import load_scenario
from flightctl.vehicle.sim import Simulation


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--engine", action="store_true", help="the engine vehicle (one trivial aerodynamic function)")
    args = ap.parse_args(argv)
    sc = load_scenario("nominal")
    sim = Simulation(runway=sc.runway.id, rate_hz=sc.sim.rate_hz)
    ic = initial_condition(sim, sc)
    if args.engine:
        sim = Simulation(runway=sc.runway.id, rate_hz=sc.sim.rate_hz,
                         aircraft_dir=engine_aircraft(tempfile.mkdtemp(prefix="flightctl-engine-")))
    sim.initialize(ic)
    step = sim.step
    c0 = time.process_time()
    for _ in range(args.steps):
        step()
    cpu = time.process_time() - c0
    print(f"{'engine' if args.engine else 'floor'}: {cpu / args.steps * 1e6:.2f} us of CPU per step over "
          f"{args.steps} steps", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
