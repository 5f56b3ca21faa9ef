#!/usr/bin/env python3
"""What a jammed body flap leaves of the HL-20's glide: steady glides trimmed in all three axes with
one body flap held (flightctl.flight.trim.trim_glide's held_deg), printed as the markdown table of
docs/faults.md ("What a jammed body flap leaves of the glide").

Per flap (the left ones; a right flap gives the same glide with the lateral trim mirrored) and jam
position, the other body flaps flush (speedbrake 0, the least drag the healthy flaps can give):
  - the flight-path angle and L/D of the steady glide at the outer glideslope's 307 KEAS, 3,000 ft;
  - the best L/D at 10,000 ft over 180-320 KEAS (every 20 kt) and the speed that gives it (the TAEM
    flies near it: the subsonic part of its nominal energy profile, profiles.E_NOM_FT, costs one foot
    of energy height per 2.4-3.1 ft of ground track);
  - the equilibrium speed on the 20-deg outer glideslope (the KEAS at which the steady glide is 20
    deg; the guidance flies the glideslope and holds the speed with the speedbrake, which cannot
    take drag away);
  - the steady glide at 200 KEAS, 100 ft, gear down (the end of the flare): L/D and the
    deceleration it gives in level flight, g / (L/D), or "no trim" where the wing flaps and rudder
    run out of travel (the free body flaps stay flush in this trim; in flight the allocator may
    use them too).
The trim holds the vehicle wings level at zero sideslip on the wing flaps and rudder; the side
force that leaves (a few degrees of bank would balance it) is printed beside the glide.

With --free-flaps every surface not held is free, the other body flaps included, and each trim is
the flattest glide they can balance (trim_glide's free_flaps): what the best allocation of the
remaining surfaces could make of the glide, whatever the allocator. The healthy row then holds
nothing (all seven surfaces free). Slower: each trim is a constrained optimisation.

Usage:  python tools/jam_glide.py [--step 10] [--free-flaps]
"""

from __future__ import annotations

import argparse
import math
from functools import partial

from scipy.optimize import brentq

from flightctl.flight.trim import TrimError, trim_glide
from flightctl.guidance.profiles import GAMMA_OGS_DEG, KEAS_OGS_KT
from flightctl.vehicle.sim import Simulation


G_FPS2 = 32.174


def ogs_speed_kt(sim, held, trim=trim_glide, lo=200.0, hi=360.0, step=10.0):
    """EAS of the steady glide at the outer glideslope's angle, as text: the root of
    gamma(KEAS) = -GAMMA_OGS_DEG, bracketed by a scan down from ``hi`` in ``step`` kt; where the
    glide stops trimming (or ``lo`` is reached) before the root, the bound found."""
    def f(keas):
        return trim(sim, held_deg=held, h_rwy_ft=3000.0, keas_kt=keas).gamma_deg + GAMMA_OGS_DEG

    try:
        upper, f_upper = hi, f(hi)
    except TrimError:
        return f"no trim at {hi:.0f}"
    if f_upper > 0:
        return f"> {hi:.0f}"
    keas = hi - step
    while keas >= lo - 1e-9:
        try:
            f_k = f(keas)
        except TrimError:
            return f"< {upper:.0f} (no trim at {keas:.0f})"
        if f_k > 0:
            return f"{brentq(f, keas, upper, xtol=0.01):.0f}"
        upper, f_upper, keas = keas, f_k, keas - step
    return f"< {lo:.0f}"


def best_lift_to_drag(sim, held, trim=trim_glide, speeds=range(180, 321, 20)):
    """(L/D, KEAS) of the best steady glide at 10,000 ft over ``speeds``."""
    best = (0.0, 0.0)
    for keas in speeds:
        try:
            best = max(best, (trim(sim, held_deg=held, h_rwy_ft=10000.0, keas_kt=float(keas)).lift_to_drag, float(keas)))
        except TrimError:
            continue
    return best


def row(sim, label, held, trim=trim_glide):
    ogs = trim(sim, held_deg=held, h_rwy_ft=3000.0, keas_kt=KEAS_OGS_KT)
    ld_best, keas_best = best_lift_to_drag(sim, held, trim)
    try:
        end = trim(sim, held_deg=held, h_rwy_ft=100.0, keas_kt=200.0, gear_down=True)
        flare = f"{end.lift_to_drag:.2f} | {G_FPS2 / end.lift_to_drag:.1f}"
    except TrimError:
        flare = "no trim | -"
    lateral = f"{ogs.rudder_deg:+.1f} | {ogs.side_force_g:+.3f}" if held is not None else "0 | 0"
    return (f"| {label} | {ogs.gamma_deg:.1f} | {ogs.lift_to_drag:.2f} | {lateral} | {ld_best:.2f} at {keas_best:.0f} | "
            f"{ogs_speed_kt(sim, held, trim)} | {flare} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--step", type=float, default=10.0, help="jam positions every STEP deg (default 10)")
    ap.add_argument("--free-flaps", action="store_true",
                    help="every surface not held free, the flattest glide they balance (default: the other body flaps flush)")
    args = ap.parse_args(argv)
    if not 1.0 <= args.step <= 60.0:
        ap.error(f"--step {args.step}: allowed 1 to 60 deg")
    trim = partial(trim_glide, free_flaps=True) if args.free_flaps else trim_glide
    sim = Simulation()
    print(f"| body flap held | gamma at {KEAS_OGS_KT:.0f} KEAS, 3,000 ft, deg | L/D | rudder there, deg | side force "
          f"there, g | best L/D at 10,000 ft, at KEAS | KEAS on the {GAMMA_OGS_DEG:.0f}-deg glideslope | L/D at 200 "
          "KEAS, 100 ft, gear down | level deceleration there, ft/s^2 |")
    print("|---|---|---|---|---|---|---|---|---|")
    print(row(sim, "none (healthy)", {} if args.free_flaps else None, trim))
    n = int(round(60.0 / args.step))
    for flap, sign in (("left_lower_body_flap", 1.0), ("left_upper_body_flap", -1.0)):
        for i in range(1, n + 1):
            deg = sign * min(60.0, i * args.step)
            print(row(sim, f"{flap.replace('_', ' ')} {deg:+.0f} deg", {flap: deg}, trim))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
