#!/usr/bin/env python3
"""Generate the JSBSim HL-20 definition, aircraft/hl20/hl20.xml, from NASA's data.

Sources (read at generation time only; the generated file is committed):
  aircraft/hl20/source/HL20_aero.dml   NASA TM-107580 aerodynamic model (DAVE-ML, NASA Open Source
                                       Agreement 1.3: aircraft/hl20/source/NOTICE.md), every table,
                                       polynomial and constant;
  MASS_PROPERTIES below                weight, inertias and CG (TM-107580).

Tables become JSBSim tables and MathML becomes JSBSim function algebra, in dependency order so
that each function is computed after what it reads within a frame. A DAVE-ML variable is a named
function ``aero/hl20/dml/<varID>`` only where it must be a property (a table input) or is read
more than once; every other table and calculation is inlined where it is read (fewer functions to
evaluate and cache per step, no property that only relays a value; docs/performance.md). Negations
are carried into table data and constants where that is exact. Each surface's increments are
scaled by its effectiveness and each total by its uncertainty scale and bias, the actuators carry
fault switches and the mass balance dispersion point masses, all neutral by default
(aircraft/hl20/README.md).
The six totals are published as ``aero/hl20/{CL,CD,CY,Cl,Cm,Cn}`` about NASA's
moment reference point, which is the JSBSim AERORP; JSBSim transfers the moments
to the CG. Forces are applied in JSBSim's stability frame (X = drag positive aft,
Y = side force positive right = body Y, Z = lift positive up), moments in body axes.

The parts NASA's file does not cover (landing gear, actuators, gear kinematics)
are stated below as documented assumptions.

Usage:  python tools/gen_hl20.py [--dml PATH] [--out PATH] [--check]
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from xml.sax.saxutils import escape

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from flightctl.vehicle import daveml  # noqa: E402
from flightctl.vehicle.surfaces import (  # noqa: E402
    COEFFICIENTS, GROUP_OF_SURFACE, LIMITS_DEG, SURFACE_GROUPS, SURFACE_ORDER, SURFACE_RATE_LIMIT_DPS)

DEFAULT_DML = ROOT / "aircraft" / "hl20" / "source" / "HL20_aero.dml"
DEFAULT_OUT = ROOT / "aircraft" / "hl20" / "hl20.xml"

PREFIX = "aero/hl20/dml/"
OUTPUT_NAMES = {"CL": "CL", "CD": "CD", "CY": "CY", "CR": "Cl", "CM": "Cm", "CN": "Cn"}

# The DAVE-ML inputs and the JSBSim properties that feed them (JSBSim units noted).
INPUT_PROPERTIES = {
    "ALP_UNLIM": "aero/hl20/alpha-unlim-deg",  # flow angle, or the imposed one (see below)
    "BETA": "aero/beta-deg",
    "XMACH": "velocities/mach",
    "PB": "velocities/p-aero-rad_sec",  # body rates relative to the air mass
    "QB": "velocities/q-aero-rad_sec",
    "RB": "velocities/r-aero-rad_sec",
    "VRW": "velocities/vt-fps",
    "H_rwy": "position/h-agl-ft",  # CG height above the terrain (= runway surface)
    "DBFUL": "fcs/left-upper-body-flap-pos-deg",
    "DBFUR": "fcs/right-upper-body-flap-pos-deg",
    "DBFLL": "fcs/left-lower-body-flap-pos-deg",
    "DBFLR": "fcs/right-lower-body-flap-pos-deg",
    "DWFL": "fcs/left-wing-flap-pos-deg",
    "DWFR": "fcs/right-wing-flap-pos-deg",
    "DRUD": "fcs/rudder-pos-deg",
    "DLG": "aero/hl20/gear-extension-deg",  # 90 * gear/gear-pos-norm
}

# ---------------------------------------------------------------- assumptions
# Surface actuators: NASA's position limits (TM-107580; flightctl.vehicle.surfaces).
# Dynamics: second order (the seed chapter's Remark 8.5), built as two cascaded JSBSim
# actuator lags of 40 rad/s: 1600/(s+40)^2, critically damped, wn = 40 rad/s, whose
# low-frequency phase lag equals that of NASA's 0.05 s first-order lag (2/40 s); then a
# rate limit, then the position limit. JSBSim actuators pass their input straight
# through on their first run, so after run_ic() on a fresh instance every position
# equals its command (actuators start settled). Rate limits: 30 deg/s for
# every surface, the seed's Remark 8.5 value for its elevons and rudders (NASA's real-time
# simulation is transcribed with 20 deg/s, not cross-checked).
ACTUATOR_LAG_RPS = 40.0
# (property stem, DAVE-ML symbol, min deg, max deg, rate limit deg/s): the limits are the project's
# one definition in flightctl.control.allocation.mixer (NASA's position limits; the rate limit above).
_DML_SYMBOL = {"left_wing_flap": "DWFL", "right_wing_flap": "DWFR", "left_upper_body_flap": "DBFUL",
               "right_upper_body_flap": "DBFUR", "left_lower_body_flap": "DBFLL",
               "right_lower_body_flap": "DBFLR", "rudder": "DRUD"}
SURFACES = [
    (name.replace("_", "-"), _DML_SYMBOL[name], lo, hi, SURFACE_RATE_LIMIT_DPS)
    for name, (lo, hi) in zip(SURFACE_ORDER, LIMITS_DEG)
]
GEAR_TRANSIT_S = 4.0  # retracted to down and locked

# Landing gear (assumed; NASA's model gives only the aerodynamic increments).
# Structural frame: x aft from the nose, y right, z up, inches; the CG is on the
# reference line (z = 0). Mains 24 in aft of the CG so the vehicle sits on its
# mains at touchdown attitude; gear legs 78 in below the reference line so that
# the tail reaches the runway only above 21 deg of pitch on the mains.
GEAR = [
    # name, x, y, z, spring lb/ft, damping lb/(ft/s), rebound damping, static mu, dynamic mu, rolling mu, brake group
    ("NOSE_GEAR", 70.0, 0.0, -78.0, 10000.0, 2000.0, 4000.0, 0.8, 0.5, 0.02, "NONE"),
    ("LEFT_MAIN_GEAR", 212.0, -55.0, -78.0, 24000.0, 4000.0, 8000.0, 0.8, 0.5, 0.02, "LEFT"),
    ("RIGHT_MAIN_GEAR", 212.0, 55.0, -78.0, 24000.0, 4000.0, 8000.0, 0.8, 0.5, 0.02, "RIGHT"),
]
# Hard points that must never touch the runway: any contact is a crash.
STRUCTURE = [
    ("NOSE_TIP", 0.0, 0.0, -6.0),
    ("BODY_BOTTOM", 188.0, 0.0, -40.0),
    ("TAIL_LEFT", 320.0, -60.0, -36.0),
    ("TAIL_RIGHT", 320.0, 60.0, -36.0),
    ("FIN_TIP_LEFT", 300.0, -138.0, 60.0),
    ("FIN_TIP_RIGHT", 300.0, 138.0, 60.0),
]


# Mass properties of NASA TM-107580 (Jackson, Cruz, Ragsdale 1992), as transcribed in secondary
# sources (not cross-checked): weight, principal inertias (no products of inertia) and the CG as a
# fraction of the body length aft of the nose, on the reference line.
MASS_PROPERTIES = {"weight_lb": 19100.0, "ixx": 7512.0, "iyy": 33594.0, "izz": 35644.0, "cg_frac": 0.555}


# ---------------------------------------------------------------- uncertainty and fault properties
# The six totals are published dispersed: C = C-scale * (NASA's build-up) + C-bias (neutral 1 and 0).
assert tuple(OUTPUT_NAMES.values()) == COEFFICIENTS
# Each surface's aerodynamic increments (all six coefficients) are scaled by its group's effectiveness
# scale (uncertainty) times its own effectiveness (loss-of-effectiveness fault); both neutral at 1.
SURFACE_OF_SUFFIX = {"WFL": "left_wing_flap", "WFR": "right_wing_flap", "BFUL": "left_upper_body_flap",
                     "BFUR": "right_upper_body_flap", "BFLL": "left_lower_body_flap",
                     "BFLR": "right_lower_body_flap", "RUD": "rudder"}
INCREMENT = re.compile(r"s?C[LDMYRN](" + "|".join(SURFACE_OF_SUFFIX) + ")")


def stem(name: str) -> str:
    return name.replace("_", "-")


def effectiveness_total(surface: str) -> str:
    return f"aero/hl20/{stem(surface)}-effectiveness-total"


# Mass dispersion through JSBSim point masses (their weights and locations are the mass properties
# JSBSim lets a run change; aircraft/hl20/README.md): one removes the base vehicle's weight at its CG,
# one puts the dispersed weight at the shifted CG, and three pairs at +/- INERTIA_ARM_IN along the body
# axes about the shifted CG add the inertia; all weigh 0 (neutral) until a dispersion is set.
INERTIA_ARM_IN = 120.0
POINT_MASSES = ("DISPERSION_BASE_REMOVAL", "DISPERSION_CG",
                "DISPERSION_INERTIA_X_FWD", "DISPERSION_INERTIA_X_AFT", "DISPERSION_INERTIA_Y_RIGHT",
                "DISPERSION_INERTIA_Y_LEFT", "DISPERSION_INERTIA_Z_UP", "DISPERSION_INERTIA_Z_DOWN")
POINT_MASS_OFFSETS_IN = ((0, 0, 0), (0, 0, 0), (-1, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))


# ---------------------------------------------------------------- conversion
def fmt(x: float) -> str:
    return repr(float(x))


# Expressions are small trees: ("p", property), ("c", value), ("t", table varID, sign),
# ("op", jsbsim_operation, [args]), ("neg", x), ("if", (relation, a, b), then, else).
def from_mathml(el) -> tuple:
    tag = el.tag.replace(daveml.MML, "")
    if tag == "ci":
        return ("v", el.text.strip())
    if tag == "cn":
        return ("c", float(el.text))
    op, *args = list(el)
    name = op.tag.replace(daveml.MML, "")
    if name == "piecewise":
        return _pieces(list(op))
    if name == "minus" and len(args) == 1:
        return ("neg", from_mathml(args[0]))
    jsb = {"plus": "sum", "times": "product", "minus": "difference", "divide": "quotient", "abs": "abs"}[name]
    return ("op", jsb, [from_mathml(a) for a in args])


def _pieces(pieces) -> tuple:
    first, rest = pieces[0], pieces[1:]
    if first.tag.replace(daveml.MML, "") == "otherwise":
        return from_mathml(list(first)[0])
    value_el, cond_el = list(first)
    rel, a, b = list(cond_el)
    rel_name = {"lt": "lt", "gt": "gt", "leq": "le", "geq": "ge"}[rel.tag.replace(daveml.MML, "")]
    return ("if", (rel_name, from_mathml(a), from_mathml(b)), from_mathml(value_el), _pieces(rest))


def negate(x: tuple) -> tuple:
    """-x, pushed into the tables and constants where that is exact in IEEE arithmetic (negation
    commutes with rounding: -(a + b) = (-a) + (-b), -(a b) = (-a) b, and a table of negated data
    interpolates to the negated value), so no multiplication by -1 is left to evaluate."""
    kind = x[0]
    if kind == "t":
        return ("t", x[1], -x[2])
    if kind == "c":
        return ("c", -x[1])
    if kind == "neg":
        return x[1]
    if kind == "if":
        return ("if", x[1], negate(x[2]), negate(x[3]))
    if kind == "op" and x[1] == "sum":
        return ("op", "sum", [negate(a) for a in x[2]])
    if kind == "op" and x[1] in ("product", "quotient", "difference"):
        args = list(x[2])
        if x[1] == "difference":
            return ("op", "difference", [negate(a) for a in args])
        for i, a in enumerate(args):  # the first factor that takes the sign without a multiplication
            if a[0] in ("t", "c", "neg", "if") or (a[0] == "op" and a[1] in ("sum", "product", "difference")):
                args[i] = negate(a)
                return ("op", x[1], args)
    return ("neg", x)


class Emitter:
    def __init__(self, model: daveml.DaveModel):
        self.model = model
        self.lines: list[str] = []
        self.zero_tables = sorted(v for v, fn in model.functions.items() if not any(fn.table.data))
        # A variable stays a named JSBSim function if it is an output, a table input or read more
        # than once; every other table and calculation is inlined where it is read.
        uses: dict[str, int] = {}
        for var in model.variables.values():
            if var.calculation is not None:
                for ci in var.calculation.iter(daveml.MML + "ci"):
                    uses[ci.text.strip()] = uses.get(ci.text.strip(), 0) + 1
        table_inputs = {name for fn in model.functions.values() for name, _, _ in fn.inputs}
        self.named = [v for v in model.order
                      if not model.variables[v].is_input and not self.is_constant(v)
                      and (v in OUTPUT_NAMES or v in table_inputs or uses.get(v, 0) > 1)]
        self.clamped_inputs: dict[tuple[str, float | None, float | None], str] = {}
        for fn in model.functions.values():
            for (in_id, lo, hi), bp_id in zip(fn.inputs, fn.table.bp_ids):
                self.table_input(in_id, lo, hi, model.breakpoints[bp_id])

    def w(self, text: str, indent: int) -> None:
        self.lines.append("  " * indent + text)

    def prop(self, var_id: str) -> str:
        var = self.model.variables[var_id]
        if var.is_input:
            return INPUT_PROPERTIES[var_id]
        if var_id in OUTPUT_NAMES:
            return "aero/hl20/" + OUTPUT_NAMES[var_id]
        return PREFIX + var_id

    def is_constant(self, var_id: str) -> bool:
        var = self.model.variables[var_id]
        return (
            not var.is_input
            and var.calculation is None
            and var_id not in self.model.functions
            and var.initial_value is not None
        )

    # ------------------------------------------------------------ expression trees
    def definition(self, var_id: str) -> tuple:
        """The variable's own expression, its references resolved (inlined or named)."""
        var = self.model.variables[var_id]
        if var_id in self.model.functions:
            x = ("t", var_id, 1)
        else:
            x = self.resolve(from_mathml(var.calculation))
        if var.max_value is not None:
            x = ("op", "min", [("c", var.max_value), x])
        if var.min_value is not None:
            x = ("op", "max", [("c", var.min_value), x])
        return x

    def resolve(self, x: tuple) -> tuple:
        kind = x[0]
        if kind == "v":
            var_id = x[1]
            var = self.model.variables[var_id]
            if self.is_constant(var_id):
                return ("c", var.initial_value)
            if var.is_input:
                p = ("p", INPUT_PROPERTIES[var_id])
                if var.min_value is not None:  # DAVE-ML clamps inputs too (VRW >= 0.5 ft/s)
                    p = ("op", "max", [("c", var.min_value), p])
                if var.max_value is not None:
                    p = ("op", "min", [("c", var.max_value), p])
                return p
            if var_id in self.named:
                return ("p", self.prop(var_id))
            return self.definition(var_id)
        if kind == "neg":
            return negate(self.resolve(x[1]))
        if kind == "op":
            return ("op", x[1], [self.resolve(a) for a in x[2]])
        if kind == "if":
            rel, a, b = x[1]
            return ("if", (rel, self.resolve(a), self.resolve(b)), self.resolve(x[2]), self.resolve(x[3]))
        return x

    def total(self, var_id: str) -> tuple:
        """An output: each surface increment scaled by that surface's effectiveness, then the
        coefficient's scale and bias."""
        var = self.model.variables[var_id]
        tree = from_mathml(var.calculation)
        assert tree[0] == "op" and tree[1] == "sum", var_id
        terms = []
        for term in tree[2]:
            m = INCREMENT.fullmatch(term[1]) if term[0] == "v" else None
            r = self.resolve(term)
            if m:
                r = ("op", "product", [("p", effectiveness_total(SURFACE_OF_SUFFIX[m.group(1)])), r])
            terms.append(r)
        c = OUTPUT_NAMES[var_id]
        return ("op", "sum", [("op", "product", [("p", f"aero/hl20/{c}-scale"), ("op", "sum", terms)]),
                              ("p", f"aero/hl20/{c}-bias")])

    def emit(self, x: tuple, indent: int) -> None:
        kind = x[0]
        if kind == "p":
            self.w(f"<property>{x[1]}</property>", indent)
        elif kind == "c":
            self.w(f"<value>{fmt(x[1])}</value>", indent)
        elif kind == "t":
            if x[1] in self.zero_tables:  # identically zero: dropped (none in NASA's file)
                self.w("<value>0.0</value>", indent)
            else:
                self.table(x[1], x[2], indent)
        elif kind == "neg":
            self.w("<product>", indent)
            self.w("<value>-1.0</value>", indent + 1)
            self.emit(x[1], indent + 1)
            self.w("</product>", indent)
        elif kind == "op":
            self.w(f"<{x[1]}>", indent)
            for a in x[2]:
                self.emit(a, indent + 1)
            self.w(f"</{x[1]}>", indent)
        elif kind == "if":
            rel, a, b = x[1]
            self.w("<ifthen>", indent)
            self.w(f"<{rel}>", indent + 1)
            self.emit(a, indent + 2)
            self.emit(b, indent + 2)
            self.w(f"</{rel}>", indent + 1)
            self.emit(x[2], indent + 1)
            self.emit(x[3], indent + 1)
            self.w("</ifthen>", indent)
        else:
            raise AssertionError(x)

    # ------------------------------------------------------------------ tables
    def table_input(self, in_id: str, lo: float | None, hi: float | None, bp: list[float]) -> str:
        prop = self.prop(in_id)
        # JSBSim tables hold their end values outside the breakpoints, which is DAVE-ML's
        # extrapolate="neither". A declared range narrower than the breakpoints needs an explicit
        # clamp first (one function per clamped input, shared by the tables that read it).
        if (lo is not None and lo > bp[0]) or (hi is not None and hi < bp[-1]):
            return self.clamped_inputs.setdefault((in_id, lo, hi), f"{PREFIX}{in_id}-clamped-{fmt(lo)}-{fmt(hi)}")
        return prop

    def table(self, var_id: str, sign: int, indent: int) -> None:
        fn = self.model.functions[var_id]
        bps = [self.model.breakpoints[b] for b in fn.table.bp_ids]
        in_props = [self.table_input(i, lo, hi, bp) for (i, lo, hi), bp in zip(fn.inputs, bps)]
        data = [sign * v for v in fn.table.data]
        # no name attribute: a named table would be bound as a property of its own
        self.w(f"<!-- {'minus ' if sign < 0 else ''}{var_id}: DAVE-ML {fn.name}, table {fn.table.gt_id} -->", indent)
        self.w("<table>", indent)
        if len(bps) == 1:
            self.w(f'<independentVar lookup="row">{in_props[0]}</independentVar>', indent + 1)
            self.w("<tableData>", indent + 1)
            for x, y in zip(bps[0], data):
                self.w(f"{fmt(x)} {fmt(y)}", indent + 2)
        elif len(bps) == 2:
            self.w(f'<independentVar lookup="row">{in_props[0]}</independentVar>', indent + 1)
            self.w(f'<independentVar lookup="column">{in_props[1]}</independentVar>', indent + 1)
            self.w("<tableData>", indent + 1)
            ncol = len(bps[1])
            self.w("       " + " ".join(fmt(c) for c in bps[1]), indent + 2)
            for i, r in enumerate(bps[0]):
                row = data[i * ncol : (i + 1) * ncol]
                self.w(fmt(r) + " " + " ".join(fmt(v) for v in row), indent + 2)
        else:
            raise SystemExit(f"error: table {fn.table.gt_id} has {len(bps)} dimensions; only 1-D and 2-D are generated")
        self.w("</tableData>", indent + 1)
        self.w("</table>", indent)

    def function(self, name: str, desc: str, x: tuple, indent: int) -> None:
        self.w(f'<function name="{name}">', indent)
        self.w(f"<description>{escape(desc)}</description>", indent + 1)
        self.emit(x, indent + 1)
        self.w("</function>", indent)

    def aerodynamics(self, indent: int) -> None:
        """NASA's build-up: the named variables in dependency order, everything else inlined."""
        body = []
        for var_id in self.named:
            var = self.model.variables[var_id]
            desc = var.description or var.name
            if var_id in self.model.functions:
                fn = self.model.functions[var_id]
                desc = f"{desc} (DAVE-ML {fn.name}, table {fn.table.gt_id})"
            x = self.total(var_id) if var_id in OUTPUT_NAMES else self.definition(var_id)
            body.append((self.prop(var_id), desc, x))
        for (in_id, lo, hi), name in self.clamped_inputs.items():
            clamp = ("p", self.prop(in_id))
            if lo is not None:
                clamp = ("op", "max", [("c", lo), clamp])
            if hi is not None:
                clamp = ("op", "min", [("c", hi), clamp])
            self.function(name, f"{in_id} clamped to [{fmt(lo)}, {fmt(hi)}] for the tables that read it", clamp, indent)
        for name, desc, x in body:
            self.function(name, desc, x, indent)


def generate(dml_path: Path) -> str:
    model = daveml.load(dml_path)
    mass = MASS_PROPERTIES
    consts = {k: model.variables[k].initial_value for k in ("CBAR", "BSPAN", "SWING", "XRP")}
    cbar_ft, span_ft, area_ft2, xrp = consts["CBAR"], consts["BSPAN"], consts["SWING"], consts["XRP"]
    body_in = cbar_ft * 12.0
    mrp_x_in = xrp * body_in
    cg_x_in = mass["cg_frac"] * body_in

    e = Emitter(model)
    w = e.w
    w('<?xml version="1.0"?>', 0)
    w("<!-- GENERATED by tools/gen_hl20.py from NASA's aircraft/hl20/source/HL20_aero.dml (TM-107580,", 0)
    w("     model 2.0; NASA Open Source Agreement 1.3, see aircraft/hl20/source/NOTICE.md) and TM-107580's", 0)
    w("     mass properties. Do not edit: change the tool and regenerate. -->", 0)
    w('<fdm_config name="HL-20" version="2.0" release="BETA">', 0)
    w("<fileheader>", 1)
    w("<author>flightctl tools/gen_hl20.py</author>", 2)
    w("<description>NASA Langley HL-20 lifting body, aerodynamics from NASA TM-107580 (DAVE-ML Mod L, 2011-03-07)</description>", 2)
    w("<reference refID=\"TM-107580\" author=\"Jackson, Cruz, Ragsdale\" title=\"Real-Time Simulation Model of the HL-20 Lifting Body\" date=\"1992\"/>", 2)
    w("</fileheader>", 1)

    w("<metrics>", 1)
    w(f'<wingarea unit="FT2">{fmt(area_ft2)}</wingarea>', 2)
    w(f'<wingspan unit="FT">{fmt(span_ft)}</wingspan>', 2)
    w(f'<chord unit="FT">{fmt(cbar_ft)}</chord>', 2)
    w(f'<location name="AERORP" unit="IN"><x>{fmt(mrp_x_in)}</x><y>0.0</y><z>0.0</z></location>', 2)
    w('<location name="EYEPOINT" unit="IN"><x>60.0</x><y>0.0</y><z>20.0</z></location>', 2)
    w(f'<location name="VRP" unit="IN"><x>{fmt(cg_x_in)}</x><y>0.0</y><z>0.0</z></location>', 2)
    w("</metrics>", 1)

    w("<mass_balance>", 1)
    w(f'<ixx unit="SLUG*FT2">{fmt(mass["ixx"])}</ixx>', 2)
    w(f'<iyy unit="SLUG*FT2">{fmt(mass["iyy"])}</iyy>', 2)
    w(f'<izz unit="SLUG*FT2">{fmt(mass["izz"])}</izz>', 2)
    w('<ixy unit="SLUG*FT2">0.0</ixy>', 2)
    w('<ixz unit="SLUG*FT2">0.0</ixz>', 2)
    w('<iyz unit="SLUG*FT2">0.0</iyz>', 2)
    w(f'<emptywt unit="LBS">{fmt(mass["weight_lb"])}</emptywt>', 2)
    w(f'<location name="CG" unit="IN"><x>{fmt(cg_x_in)}</x><y>0.0</y><z>0.0</z></location>', 2)
    for name, (dx, dy, dz) in zip(POINT_MASSES, POINT_MASS_OFFSETS_IN):
        a = INERTIA_ARM_IN
        w(f'<pointmass name="{name}">', 2)
        w('<weight unit="LBS">0.0</weight>', 3)
        w(f'<location unit="IN"><x>{fmt(cg_x_in + a * dx)}</x><y>{fmt(a * dy)}</y><z>{fmt(a * dz)}</z></location>', 3)
        w("</pointmass>", 2)
    w("</mass_balance>", 1)

    w("<ground_reactions>", 1)
    for name, x, y, z, k, c, crb, mus, mud, mur, brake in GEAR:
        w(f'<contact type="BOGEY" name="{name}">', 2)
        w(f'<location unit="IN"><x>{fmt(x)}</x><y>{fmt(y)}</y><z>{fmt(z)}</z></location>', 3)
        w(f"<static_friction>{fmt(mus)}</static_friction>", 3)
        w(f"<dynamic_friction>{fmt(mud)}</dynamic_friction>", 3)
        w(f"<rolling_friction>{fmt(mur)}</rolling_friction>", 3)
        w(f'<spring_coeff unit="LBS/FT">{fmt(k)}</spring_coeff>', 3)
        w(f'<damping_coeff unit="LBS/FT/SEC">{fmt(c)}</damping_coeff>', 3)
        w(f'<damping_coeff_rebound unit="LBS/FT/SEC">{fmt(crb)}</damping_coeff_rebound>', 3)
        w('<max_steer unit="DEG">0.0</max_steer>', 3)
        w(f"<brake_group>{brake}</brake_group>", 3)
        w("<retractable>1</retractable>", 3)
        w("</contact>", 2)
    for name, x, y, z in STRUCTURE:
        w(f'<contact type="STRUCTURE" name="{name}">', 2)
        w(f'<location unit="IN"><x>{fmt(x)}</x><y>{fmt(y)}</y><z>{fmt(z)}</z></location>', 3)
        w("<static_friction>0.8</static_friction>", 3)
        w("<dynamic_friction>0.5</dynamic_friction>", 3)
        w('<spring_coeff unit="LBS/FT">200000.0</spring_coeff>', 3)
        w('<damping_coeff unit="LBS/FT/SEC">20000.0</damping_coeff>', 3)
        w("</contact>", 2)
    w("</ground_reactions>", 1)

    w('<flight_control name="HL-20 surface actuators, actuator faults and gear">', 1)
    for st, _, lo, hi, rate in SURFACES:
        w(f'<property value="0.0">fcs/{st}-cmd-deg</property>', 2)
        w(f'<property value="0.0">fcs/{st}-jam-active</property>', 2)
        w(f'<property value="0.0">fcs/{st}-jam-deg</property>', 2)
        w(f'<property value="0.0">fcs/{st}-hardover</property>', 2)
        w(f'<property value="0.0">fcs/{st}-float-active</property>', 2)
        w(f'<property value="{fmt(rate)}">fcs/{st}-rate-limit-dps</property>', 2)
    for st, sym, lo, hi, rate in SURFACES:
        w(f'<channel name="{st}">', 2)
        w(f'<switch name="fcs/{st}-actuator-cmd-deg">', 3)
        w(f"<description>{sym}: the command, or the stop while a hardover is set, or 0 while it floats</description>", 4)
        w(f'<default value="fcs/{st}-cmd-deg"/>', 4)
        w(f'<test value="{fmt(hi)}">fcs/{st}-hardover GT 0.5</test>', 4)
        w(f'<test value="{fmt(lo)}">fcs/{st}-hardover LT -0.5</test>', 4)
        w(f'<test value="0.0">fcs/{st}-float-active GT 0.5</test>', 4)
        w("</switch>", 3)
        w(f'<actuator name="fcs/{st}-stage1-deg">', 3)
        w(f"<description>{sym}: first of two {fmt(ACTUATOR_LAG_RPS)} rad/s lags (second order, critically damped)</description>", 4)
        w(f"<input>fcs/{st}-actuator-cmd-deg</input>", 4)
        w(f"<lag>{fmt(ACTUATOR_LAG_RPS)}</lag>", 4)
        w("</actuator>", 3)
        w(f'<actuator name="fcs/{st}-actuator-deg">', 3)
        w(f"<description>{sym}: second lag, rate limit fcs/{st}-rate-limit-dps ({fmt(rate)} deg/s), "
          f"position limits [{fmt(lo)}, {fmt(hi)}] deg</description>", 4)
        w(f"<input>fcs/{st}-stage1-deg</input>", 4)
        w(f"<lag>{fmt(ACTUATOR_LAG_RPS)}</lag>", 4)
        w(f"<rate_limit>fcs/{st}-rate-limit-dps</rate_limit>", 4)
        w(f"<clipto><min>{fmt(lo)}</min><max>{fmt(hi)}</max></clipto>", 4)
        w("</actuator>", 3)
        w(f'<switch name="fcs/{st}-pos-deg">', 3)
        w(f"<description>{sym}: the actuator's position, or fcs/{st}-jam-deg while jammed</description>", 4)
        w(f'<default value="fcs/{st}-actuator-deg"/>', 4)
        w(f'<test value="fcs/{st}-jam-deg">fcs/{st}-jam-active GT 0.5</test>', 4)
        w(f"<clipto><min>{fmt(lo)}</min><max>{fmt(hi)}</max></clipto>", 4)
        w("</switch>", 3)
        w("</channel>", 2)
    w('<channel name="landing gear">', 2)
    w('<actuator name="fcs/gear-actuator">', 3)
    w(f"<description>gear extension, {fmt(GEAR_TRANSIT_S)} s from retracted to down</description>", 4)
    w("<input>gear/gear-cmd-norm</input>", 4)
    w(f"<rate_limit>{fmt(1.0 / GEAR_TRANSIT_S)}</rate_limit>", 4)
    w("<clipto><min>0.0</min><max>1.0</max></clipto>", 4)
    w("<output>gear/gear-pos-norm</output>", 4)
    w("</actuator>", 3)
    w("</channel>", 2)
    w("</flight_control>", 1)

    w('<aerodynamics>', 1)
    w('<property value="0.0">aero/alpha-imposed-deg</property>', 2)
    w('<property value="0.0">aero/alpha-imposed-active</property>', 2)
    for c in COEFFICIENTS:
        w(f'<property value="1.0">aero/hl20/{c}-scale</property>', 2)
        w(f'<property value="0.0">aero/hl20/{c}-bias</property>', 2)
    for group in SURFACE_GROUPS:
        w(f'<property value="1.0">aero/hl20/{stem(group)}-effectiveness-scale</property>', 2)
    for s in SURFACE_ORDER:
        w(f'<property value="1.0">aero/hl20/{stem(s)}-effectiveness</property>', 2)
    w('<function name="aero/hl20/alpha-unlim-deg">', 2)
    w("<description>Angle of attack seen by NASA's build-up: the flow angle, or aero/alpha-imposed-deg while aero/alpha-imposed-active is 1</description>", 3)
    w("<ifthen>", 3)
    w("<gt><property>aero/alpha-imposed-active</property><value>0.5</value></gt>", 4)
    w("<property>aero/alpha-imposed-deg</property>", 4)
    w("<property>aero/alpha-deg</property>", 4)
    w("</ifthen>", 3)
    w("</function>", 2)
    w('<function name="aero/hl20/gear-extension-deg">', 2)
    w("<description>Landing-gear extension angle, 0 retracted to 90 down</description>", 3)
    w("<product><value>90.0</value><property>gear/gear-pos-norm</property></product>", 3)
    w("</function>", 2)
    for s in SURFACE_ORDER:
        e.function(effectiveness_total(s), f"{s.replace('_', ' ')}: group effectiveness scale x its own effectiveness",
                   ("op", "product", [("p", f"aero/hl20/{stem(GROUP_OF_SURFACE[s])}-effectiveness-scale"),
                                      ("p", f"aero/hl20/{stem(s)}-effectiveness")]), 2)
    e.aerodynamics(2)

    def axis(name: str, frame: str, coef: str, length_ft: float | None) -> None:
        # qbar S [b or c] C with the reference geometry as values (JSBSim's metrics/* hold the same numbers)
        w(f'<axis name="{name}" frame="{frame}">', 2)
        w(f'<function name="aero/hl20/{name.lower()}-{frame.lower()}">', 3)
        w("<product>", 4)
        w("<property>aero/qbar-psf</property>", 5)
        w(f"<value>{fmt(area_ft2)}</value>", 5)
        if length_ft:
            w(f"<value>{fmt(length_ft)}</value>", 5)
        w(f"<property>aero/hl20/{coef}</property>", 5)
        w("</product>", 4)
        w("</function>", 3)
        w("</axis>", 2)

    axis("X", "STABILITY", "CD", None)  # positive drag, aft
    axis("Y", "STABILITY", "CY", None)  # side force, body Y
    axis("Z", "STABILITY", "CL", None)  # positive lift, up
    axis("ROLL", "BODY", "Cl", span_ft)
    axis("PITCH", "BODY", "Cm", cbar_ft)
    axis("YAW", "BODY", "Cn", span_ft)
    w("</aerodynamics>", 1)
    w("</fdm_config>", 0)
    return "\n".join(e.lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--dml", type=Path, default=DEFAULT_DML)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--check", action="store_true", help="compare with the committed file instead of writing")
    args = ap.parse_args(argv)
    try:
        text = generate(args.dml)
    except daveml.DaveMLError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.check:
        same = args.out.is_file() and args.out.read_text() == text
        print(f"{args.out}: {'up to date' if same else 'DIFFERS from the generator output'}")
        return 0 if same else 1
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(f"wrote {args.out} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
