"""Campaign throughput: flights per second with N Dask workers against one process.

    python tools/campaign_throughput.py [--workers 2] [--flights 8] [--campaign FILE]

One process flies flights 0..K-1 of the campaign one after the other (``fly_task``, no Dask); then
``run_campaign`` flies flights 0..N*K-1 on a LocalCluster of N single-threaded workers (started
before the clock) into a scratch directory. Printed: flights per second and physics steps per
second of each (steps normalise for flights of different lengths), the ratio N workers / (N x one
process) on both (the target: >= 0.9), the CPU time per flight in one process and on the
workers and their ratio per physics step (what the machinery costs, whatever else the machine
runs), the load average before and after. The default campaign is the shipped `approach` scenario
(10,000 ft on the outer glideslope) with dispersed wind, turbulence and seed, so a measurement takes
a minute; ``--campaign dispersed-landing``
measures full TAEM flights.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import tempfile
import time
from pathlib import Path

def short_campaign(tmp: Path):
    """The shipped `approach` scenario (10,000 ft on the outer glideslope) with dispersed winds."""
    from flightctl.analysis.campaign import build_campaign

    disp = {"wind.steady_kt": {"dist": "uniform", "low": 0.0, "high": 15.0},
            "wind.steady_from_rwy_deg": {"dist": "uniform", "low": 0.0, "high": 360.0},
            "wind.turbulence": {"dist": "choice", "values": ["none", "light", "light", "moderate"]},
            "seed": {"dist": "uniform", "low": 0, "high": 2147483647}}
    return build_campaign({"name": "throughput", "scenarios": ["approach"], "controllers": ["smc"],
                           "flights": 1, "seed": 1, "dispersions": disp}, "throughput", tmp)


def _cpu_s() -> float:
    """This process's CPU time (run on every worker)."""
    import resource

    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main(argv=None) -> int:
    from distributed import Client, LocalCluster

    from flightctl.analysis.campaign import fly_task, load_campaign, read_outcomes, run_campaign

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--flights", type=int, default=8, help="flights of the one-process run (N times as many on Dask)")
    ap.add_argument("--campaign", default=None, help="a campaign file or shipped name (default: a short approach)")
    args = ap.parse_args(argv)
    n, k = args.workers, args.flights
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        c = load_campaign(args.campaign) if args.campaign else short_campaign(tmp)
        c = dataclasses.replace(c, scenarios=c.scenarios[:1], controllers=c.controllers[:1])
        sc, ctl = c.scenarios[0].name, c.controllers[0]
        load0 = os.getloadavg()
        t0, c0 = time.perf_counter(), time.process_time()
        steps1 = sum(fly_task(c.task(sc, ctl, i))["physics_steps"] for i in range(k))
        one_s, one_cpu = time.perf_counter() - t0, time.process_time() - c0
        marks = []
        with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=":0") as lc, Client(lc) as client:
            cpu0 = sum(client.run(_cpu_s).values())
            t1 = time.perf_counter()
            run = run_campaign(dataclasses.replace(c, flights=n * k), tmp / "out", scheduler=lc.scheduler_address,
                               show_progress=False, on_batch=lambda done: marks.append((time.perf_counter(), done)))
            total_s = time.perf_counter() - t1
            workers_cpu = sum(client.run(_cpu_s).values()) - cpu0
        stepsn = sum(read_outcomes(tmp / "out").column("physics_steps").to_pylist())
        load1 = os.getloadavg()
    # the Dask rate from the first row to the last (the cluster's start-up and the first flights'
    # warm-up are outside it): rows after the first batch over the time since it
    (ta, da), (tb, db) = marks[0], marks[-1]
    rate_n = (db - da) / (tb - ta) if tb > ta else float("nan")
    rate_1 = k / one_s
    steps_rate_1 = steps1 / one_s
    steps_rate_n = stepsn / run.wall_s
    print(f"campaign {c.name}: {sc} / {ctl}; machine: {os.cpu_count()} cores, load average before "
          f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, after {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")
    print(f"one process : {k} flights in {one_s:.1f} s = {rate_1:.3f} flights/s, {steps_rate_1:.0f} physics steps/s; "
          f"CPU {one_cpu / k:.3f} s per flight")
    print(f"{n} workers   : {n * k} flights in {run.wall_s:.1f} s ({total_s:.1f} s with the directory's set-up): "
          f"{n * k / run.wall_s:.3f} flights/s, {steps_rate_n:.0f} physics steps/s; first to last row "
          f"{rate_n:.3f} flights/s; workers' CPU {workers_cpu / (n * k):.3f} s per flight")
    print(f"CPU per physics step on a worker / in one process: {workers_cpu / stepsn / (one_cpu / steps1):.3f} "
          "(what the machinery costs; the wall-clock ratios below also carry the machine's other load)")
    print(f"ratio N workers / (N x one process): flights/s {rate_n / (n * rate_1):.2f} (first-to-last row), "
          f"{n * k / run.wall_s / (n * rate_1):.2f} (whole run); physics steps/s {steps_rate_n / (n * steps_rate_1):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
