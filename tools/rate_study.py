#!/usr/bin/env python3
"""Integration-rate study: the same flights and trims at several JSBSim physics rates (default 60,
120 and 240 Hz; the autopilot stays at 60 Hz and guidance at its own rates), printed as the
markdown tables of docs/performance.md.

  touchdown  calm nominal (turbulence off: a Dryden sequence is drawn per physics step, so its
             realisation changes with the rate) and the calm cosine-vertical gust, both autopilots:
             sink rate, KEAS and distance at touchdown, and the wall time of the flight; beside
             them the same flight at the reference rate started 1 ft farther out, the closed
             loop's own sensitivity against which the rate's effect is judged;
  gust       the cosine-vertical gust's response: peak normal load factor and peak angle of attack
             in the 10 s from the trigger;
  trim       trimmed glides (the reference's 300 KEAS / 10,000 ft and two more) flown open loop for
             10 s: the trim itself (static, run_ic) and the drift of alpha, KEAS and pitch rate.

Usage:  python tools/rate_study.py [--rates 60,120,240]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from flightctl.control import make_autopilot
from flightctl.core.state import VehicleState
from flightctl.flight.loop import fly
from flightctl.flight.scenario import apply_overrides, load_scenario
from flightctl.flight.trim import trim_glide
from flightctl.vehicle.sim import Simulation

FLIGHTS = (("nominal (calm)", "nominal", ["wind.turbulence=none"]), ("cosine-vertical", "cosine-vertical", []))
TRIMS = (("300 KEAS, 10,000 ft", dict(h_rwy_ft=10000.0, keas_kt=300.0)),
         ("250 KEAS, 3,000 ft, gear down", dict(h_rwy_ft=3000.0, keas_kt=250.0, gear_down=True)),
         ("Mach 0.8, 30,000 ft", dict(h_rwy_ft=30000.0, mach=0.8)))


def touchdown_rows(rates, reference_hz: float = 120.0):
    rows = []
    for label, name, sets in FLIGHTS:
        for ctl in ("smc", "pid"):
            for rate in [*rates, "moved"]:
                extra = [f"sim.rate_hz={rate}"]
                if rate == "moved":  # the sensitivity baseline: 1 ft farther out at the reference rate
                    x0 = load_scenario(name).initial.x_rwy_ft
                    rate, extra = reference_hz, [f"sim.rate_hz={reference_hz}", f"initial.x_rwy_ft={x0 - 1.0}"]
                sc = apply_overrides(load_scenario(name), [*sets, *extra])
                t0 = time.perf_counter()
                r = fly(sc, make_autopilot(ctl))
                wall = time.perf_counter() - t0
                td = r.summary["touchdown"] or {}
                gust = None
                if name == "cosine-vertical":
                    t = r["t_s"]
                    start = next(e["t_s"] for e in r.events if e["kind"] == "gust_start")
                    win = (t >= start) & (t <= start + 10.0)
                    gust = (float(np.max(r["nz_g"][win])), float(np.max(r["alpha_deg"][win])))
                rows.append((label, ctl, f"{rate:.0f}" + (" (1 ft out)" if len(extra) > 1 else ""), r.status, td.get("sink_rate_fps"), td.get("keas_kt"),
                             td.get("x_rwy_ft"), gust, wall))
    return rows


def trim_rows(rates):
    rows = []
    for label, kw in TRIMS:
        for rate in rates:
            sim = Simulation(rate_hz=rate)
            tr = trim_glide(sim, **kw)
            st = VehicleState()
            sim.read_state(st)
            a0, v0 = st.alpha_deg, st.keas_kt
            for _ in range(int(round(10.0 * rate))):
                sim.step()
            sim.read_state(st)
            rows.append((label, rate, tr.alpha_deg, tr.gamma_deg, st.alpha_deg - a0, st.keas_kt - v0,
                         np.degrees(st.q_rps)))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rates", default="60,120,240")
    args = ap.parse_args(argv)
    rates = [float(r) for r in args.rates.split(",")]
    print("| flight | autopilot | rate Hz | status | sink ft/s | KEAS | x ft | gust peak nz g | gust peak alpha deg | wall s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for label, ctl, rate, status, sink, keas, x, gust, wall in touchdown_rows(rates):
        g = (f"{gust[0]:.4f} | {gust[1]:.4f}" if gust else "- | -")
        print(f"| {label} | {ctl} | {rate} | {status} | {sink:.3f} | {keas:.2f} | {x:.1f} | {g} | {wall:.1f} |")
    print()
    print("| trim | rate Hz | alpha deg | gamma deg | alpha drift 10 s, deg | KEAS drift 10 s, kt | q after 10 s, deg/s |")
    print("|---|---|---|---|---|---|---|")
    for label, rate, alpha, gamma, da, dv, q in trim_rows(rates):
        print(f"| {label} | {rate:.0f} | {alpha:.6f} | {gamma:.6f} | {da:+.5f} | {dv:+.4f} | {q:+.5f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
