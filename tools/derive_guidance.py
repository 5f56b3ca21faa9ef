"""Derive the HL-20 guidance constants, reference profiles, tables and plots.

Subcommands
  polar    evaluate NASA's HL-20 DAVE-ML model (via flightctl.daveml) and write the trimmed
           polar flightctl/data/hl20_trim_polar.json (generated; commit it)
  derive   from the committed polar: glide tables, OGS angle, aim points, preflare, inner
           glideslope, flare, HAC spiral coefficient, TAEM energy/altitude reference lines;
           prints every table cited in docs/guidance.md, writes the PNG plots to docs/img/ and
           rewrites the generated block of flightctl/guidance/profiles.py
  all      polar then derive

Usage:  python tools/derive_guidance.py all [--dml PATH]

Trim: wing flaps (DWFL = DWFR) are set so that the pitching moment about the CG is zero.
The model gives CM about the moment reference point (MRP, 0.54 body length aft of the nose);
the CG is 0.555 body length aft of the nose, i.e. the MRP lies dx = 0.015 L *ahead* of the CG.
With body x forward, z down, the aerodynamic force at the MRP has Z = -N (N = normal force,
positive up, C_N = CL cos(alpha) + CD sin(alpha)).  The moment about the CG is
M_cg = M_mrp + (r_mrp - r_cg) x F, whose y component is  -dx * Z = +dx * N  (r_z = 0), so

    Cm_cg = Cm_mrp + (0.555 - 0.54) * C_N       (positive = nose up; cbar = body length)

An upward normal force acting ahead of the CG pitches the nose *up*: the aft CG is destabilising
(it reduces the static margin), it does not add a nose-down moment.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

DML_DEFAULT = os.path.join(os.path.dirname(ROOT), "shared", "reference", "hl20", "HL20_aero.dml")
POLAR_PATH = os.path.join(ROOT, "flightctl", "data", "hl20_trim_polar.json")
PROFILES_PATH = os.path.join(ROOT, "flightctl", "guidance", "profiles.py")
IMG_DIR = os.path.join(ROOT, "docs", "img")

X_CG = 0.555
X_MRP = 0.54
BSPAN_FT = 13.89

ALPHA_DEG = [float(a) for a in range(-2, 27)]
MACH = [0.3, 0.6, 0.8, 0.9, 0.95, 1.1, 1.2, 1.6, 2.0, 2.5, 3.0]
SPEEDBRAKE_DEG = [0.0, 15.0, 30.0, 45.0, 60.0]
GEAR_NORM = [0.0, 1.0]
HOB = [0.2, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 2.5]
FLAP_BP = [-30.0, -15.0, 0.0, 15.0, 30.0]


# ----------------------------------------------------------------------------------- polar
def _trim_point(model, alpha, mach, sb, gear_norm, h_rwy):
    """Trim with the wing flaps. Returns (CL, CD, dwf_deg, trimmed)."""
    vals = []
    for dwf in FLAP_BP:
        o = model.evaluate(dict(
            ALP_UNLIM=alpha, BETA=0.0, XMACH=mach, PB=0.0, QB=0.0, RB=0.0, VRW=500.0,
            H_rwy=h_rwy, DBFUL=0.0, DBFUR=0.0, DBFLL=sb, DBFLR=sb, DWFL=dwf, DWFR=dwf,
            DRUD=0.0, DLG=90.0 * gear_norm))
        a = math.radians(alpha)
        cn = o["CL"] * math.cos(a) + o["CD"] * math.sin(a)
        cm_cg = o["CM"] + (X_CG - X_MRP) * cn
        vals.append((dwf, cm_cg, o["CL"], o["CD"]))
    # CL, CD, CM are piecewise linear in the flap (tables interpolate linearly between the
    # flap breakpoints), so the root of Cm_cg is found exactly on the segments.
    for (d0, m0, l0, c0), (d1, m1, l1, c1) in zip(vals, vals[1:]):
        if (m0 >= 0.0 >= m1) or (m0 <= 0.0 <= m1):
            f = 0.0 if m1 == m0 else m0 / (m0 - m1)
            return l0 + f * (l1 - l0), c0 + f * (c1 - c0), d0 + f * (d1 - d0), True
    # not trimmable: take the flap limit with the smallest |Cm|
    best = min(vals, key=lambda v: abs(v[1]))
    return best[2], best[3], best[0], False


def _r(x, n=5):
    return float(f"{x:.{n}g}")


def build_polar(dml_path: str) -> None:
    from flightctl import daveml

    with open(dml_path, "rb") as fh:
        sha = hashlib.sha256(fh.read()).hexdigest()
    model = daveml.load(dml_path)
    t0 = time.time()
    cl = [[[[0.0] * len(ALPHA_DEG) for _ in MACH] for _ in SPEEDBRAKE_DEG] for _ in GEAR_NORM]
    cd = [[[[0.0] * len(ALPHA_DEG) for _ in MACH] for _ in SPEEDBRAKE_DEG] for _ in GEAR_NORM]
    dwf = [[[[0.0] * len(ALPHA_DEG) for _ in MACH] for _ in SPEEDBRAKE_DEG] for _ in GEAR_NORM]
    ok = [[[[0] * len(ALPHA_DEG) for _ in MACH] for _ in SPEEDBRAKE_DEG] for _ in GEAR_NORM]
    for ig, g in enumerate(GEAR_NORM):
        for isb, sb in enumerate(SPEEDBRAKE_DEG):
            for im, m in enumerate(MACH):
                for ia, a in enumerate(ALPHA_DEG):
                    l, d, f, t = _trim_point(model, a, m, sb, g, 10000.0)
                    cl[ig][isb][im][ia] = _r(l)
                    cd[ig][isb][im][ia] = _r(d)
                    dwf[ig][isb][im][ia] = _r(f, 4)
                    ok[ig][isb][im][ia] = int(t)
    ge_cl = [[[0.0] * len(ALPHA_DEG) for _ in HOB] for _ in SPEEDBRAKE_DEG]
    ge_cd = [[[0.0] * len(ALPHA_DEG) for _ in HOB] for _ in SPEEDBRAKE_DEG]
    ge_dwf = [[[0.0] * len(ALPHA_DEG) for _ in HOB] for _ in SPEEDBRAKE_DEG]
    ge_ok = [[[0] * len(ALPHA_DEG) for _ in HOB] for _ in SPEEDBRAKE_DEG]
    for isb, sb in enumerate(SPEEDBRAKE_DEG):
        for ih, hob in enumerate(HOB):
            for ia, a in enumerate(ALPHA_DEG):
                l, d, f, t = _trim_point(model, a, 0.3, sb, 1.0, hob * BSPAN_FT)
                ge_cl[isb][ih][ia] = _r(l)
                ge_cd[isb][ih][ia] = _r(d)
                ge_dwf[isb][ih][ia] = _r(f, 4)
                ge_ok[isb][ih][ia] = int(t)
    out = {
        "description": (
            "HL-20 trimmed polar: CL, CD with the wing flaps (DWFL=DWFR) set for Cm about the CG = 0 "
            "(CG 0.555 L, MRP 0.54 L: Cm_cg = Cm_mrp + 0.015*(CL cos a + CD sin a)). Speedbrake = both "
            "lower body flaps (DBFLL=DBFLR), upper body flaps 0, rudder 0, beta 0, body rates 0. "
            "Free-air tables at H_rwy 10,000 ft; ground-effect table at Mach 0.3, gear down, vs h/b. "
            "trimmed=0 marks points where the +/-30 deg wing flaps cannot zero Cm (flap at the limit with "
            "the smallest |Cm|). Generated by tools/derive_guidance.py polar; do not edit."),
        "source": {"file": "HL20_aero.dml", "sha256": sha},
        "index_order": "[gear][speedbrake][mach][alpha]; ground_effect: [speedbrake][hob][alpha]",
        "alpha_deg": ALPHA_DEG,
        "mach": MACH,
        "speedbrake_deg": SPEEDBRAKE_DEG,
        "gear_norm": GEAR_NORM,
        "CL": cl, "CD": cd, "dwf_trim_deg": dwf, "trimmed": ok,
        "ground_effect": {
            "mach": 0.3, "gear_norm": 1.0, "bspan_ft": BSPAN_FT, "hob": HOB,
            "CL": ge_cl, "CD": ge_cd, "dwf_trim_deg": ge_dwf, "trimmed": ge_ok,
        },
    }
    os.makedirs(os.path.dirname(POLAR_PATH), exist_ok=True)
    with open(POLAR_PATH, "w") as fh:
        json.dump(out, fh, separators=(",", ":"))
        fh.write("\n")
    print(f"wrote {POLAR_PATH} ({os.path.getsize(POLAR_PATH)} bytes) in {time.time() - t0:.1f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("command", choices=["polar", "derive", "all"])
    ap.add_argument("--dml", default=DML_DEFAULT)
    ap.add_argument("--no-plots", action="store_true")
    args = ap.parse_args(argv)
    if args.command in ("polar", "all"):
        build_polar(args.dml)
    if args.command in ("derive", "all"):
        derive(plots=not args.no_plots)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
