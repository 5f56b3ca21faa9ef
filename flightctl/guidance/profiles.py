"""HL-20 guidance constants and reference profiles (energy and altitude versus range-to-go).

Every number here is derived in docs/guidance.md; the tables in the GENERATED block are written by
``python tools/derive_guidance.py derive`` from the committed trimmed polar
(flightctl/vehicle/data/hl20_trim_polar.json).  Units are in every name; range-to-go (rtg) is the predicted
ground-track length to the runway threshold (straight leg + spiral arc + final).
"""

from __future__ import annotations

import bisect
import math

# ------------------------------------------------------------------------- vehicle facts
WEIGHT_LB = 19100.0
S_REF_FT2 = 286.45
H_CG_TOUCHDOWN_FT = 6.7  # CG height with the main gear on the runway: aircraft/hl20 gear legs 78 in below the CG line, 24 in aft, at ~10 deg pitch

# ------------------------------------------------------------------ approach and landing
X_AIM_OGS_FT = -6500.0  # OGS aim point (before the threshold)
KEAS_OGS_KT = 307.0
SB_NOM_OGS_DEG = 20.0
R_PREFLARE_FT = 26000.0  # circular pull-up, ~0.3 g incremental at 300 KEAS: starts near 1,650 ft (the Shuttle closed the loop from 1,700 ft)
GAMMA_IGS_DEG = 1.5
X_AIM_IGS_FT = 1000.0
H_FLARE_FT = 40.0
SINK_TD_FPS = 1.5
KEAS_FLARE_FLOAT_KT = 195.0  # below this EAS the flare accepts more sink (touchdown target 195 KEAS)
K_SINK_SLOW_FPS_PER_KT = 0.07  # ft/s of extra reference sink per kt below it
SINK_SLOW_MAX_FPS = 1.5  # at most (reference 3.0 ft/s: the Shuttle's flare target)
V_FLARE_FPS = 370.0  # design ground speed in the flare (about 219 KEAS)
H_GEAR_FT = 300.0
SB_MAX_LANDING_DEG = 30.0  # wing-flap trim limit at alpha 12-18 deg (docs 2.3)
SB_MAX_FLARE_DEG = 15.0
SB_RATE_DPS = 10.0

# wind-aware approach (the Shuttle moved its aim point for headwinds): the whole A/L geometry moves
# K_AIM_FT_PER_KT along the runway per kt of estimated headwind (a tailwind moves it back), and the
# speed targets from the OGS on gain K_V_HEADWIND kt per kt of headwind, up to DV_HEADWIND_MAX_KT
# (a headwind that dies toward the ground takes that much airspeed with it, and flying the same
# ground path in a steady headwind is a shallower glide through the air: both cost speed at the
# touchdown); a tailwind beyond TAILWIND_DEADBAND_KT lowers them K_V_TAILWIND kt per kt of the rest,
# at most DV_TAILWIND_MAX_KT (the same ground path in a tailwind is a steeper glide through the air,
# and in 10-25 kt of it the vehicle touched down 2-6 kt faster than in calm air, docs/landing.md
# 0.11.0; the deadband keeps calm air and turbulence alone, whose estimate wanders by a few kt, on
# the nominal targets); all are frozen below H_AIM_FREEZE_FT, above the preflare
K_AIM_FT_PER_KT = 15.0
DX_AIM_MAX_FT = 1500.0
K_V_HEADWIND = 1.0
DV_HEADWIND_MAX_KT = 25.0
K_V_TAILWIND = 1.0
DV_TAILWIND_MAX_KT = 6.0
TAILWIND_DEADBAND_KT = 5.0
H_AIM_FREEZE_FT = 1500.0
WIND_TAU_S = 5.0
# ... and a headwind steepens the outer glideslope over the ground (chosen at the A/L handover, same aim
# point): with the speedbrake shut the vehicle's steady glide through the air is about 20 deg, so a
# 20-deg line over the ground is flown below the OGS speed in a headwind (36 kt: 310-318 KEAS against
# the 332 asked, docs/landing.md); the line is steepened to keep GAMMA_OGS_DEG through the air for the
# headwind beyond GAMMA_OGS_HW_MIN_KT (twice the nominal's steady wind: its 3.2-kt headwind component and
# light turbulence read up to about 5 kt at the handover), at most GAMMA_OGS_WIND_MAX_DEG
GAMMA_OGS_HW_MIN_KT = 10.0
GAMMA_OGS_WIND_MAX_DEG = 24.0

# wind-aware TAEM energy reference (docs/guidance.md 5.1): E_ref(rtg) = E_nom(rtg) + dE_track + dE_speed.
# dE_track is the extra energy the remaining ground track costs in the estimated wind: along it
# dE/ds = (D/W) V/V_g, so each interval of E_nom's slope is scaled by V/V_g - 1 (V the profile's true
# airspeed sqrt(2g(E_nom - h_ref)), V_g the ground speed along the predicted track's heading: final,
# spiral, straight leg); dE_speed the kinetic energy of the A/L speed allowance, at SIGMA_ALLOWANCE.
# The sum is bounded by +/-DE_WIND_MAX_FT.
WIND_ENERGY_STEPS = 16
SIGMA_ALLOWANCE = 0.862  # air-density ratio at 5,000 ft (the middle of the outer glideslope)
DE_WIND_MAX_FT = 6000.0

# A/L interface: TAEM prefinal hands over below H_AL_MAX_FT inside the windows, always below H_AL_FORCE_FT
H_AL_MAX_FT = 12000.0
H_AL_FORCE_FT = 5000.0
Y_AL_WINDOW_FT = 1000.0
H_AL_WINDOW_FT = 1000.0
GAMMA_AL_WINDOW_DEG = 4.0

# vertical law on the glideslopes (per Shuttle autoland structure, re-tuned)
K_HDOT_AL = 0.024  # g per ft/s of sink-rate error
K_H_AL = 0.0048  # g per ft of height error
KI_H_AL = 0.0002  # g per ft*s
H_INT_MAX_FT_S = 1000.0
K_HDOT_FLARE = 0.05
KI_HDOT_FLARE = 0.05  # g per ft (integral of the flare sink-rate error)
HDOT_INT_MAX_FT = 6.0
DNZ_MAX_FLARE_DOWN_G = 0.05  # largest push-over in the flare while descending
DNZ_MAX_FLARE_BALLOON_G = 0.15  # largest push-over in the flare while climbing (a balloon)
NZ_FLARE_HOLD_G = 1.0  # the hold's load factor: 1 g (constant flight path), neither a pull nor a push
H_FLARE_HOLD_FT = 8.0  # below this height above touchdown (CG 14.7 ft, in ground effect) the flare holds NZ_FLARE_HOLD_G
K_HDOT_HOLD = 0.1  # g per ft/s of sink-rate error against the flare reference, added during the hold
DNZ_HOLD_MAX_G = 0.1  # cap of that correction upward (sinking faster than the reference)
DNZ_HOLD_PUSH_G = 0.05  # cap of the downward correction during the hold, which acts only in a float:
HDOT_HOLD_FLOAT_FPS = -0.5  # hdot above this (sinking slower than 0.5 ft/s, or climbing) in the hold
HDOT_HOLD_RELEASE_FPS = 1.0  # the hold ends for good if the vehicle climbs faster than this
FF_LEAD_S = 1.5  # lead of the A/L curvature feed-forward (preflare): the autopilot's load-factor lag, s
DNZ_MAX_AL_G = 1.0
DNZ_RATE_AL_GPS = 0.5
NZ_MIN_G = 0.0
NZ_MAX_G = 2.5

# lateral law in A/L
K_Y_AL = 0.07  # deg per ft of (y + T_Y ydot)
T_Y_AL_S = 10.0
# plus the bank that turns the crab angle as the vehicle slows in a crosswind (autoland._lateral,
# docs/guidance.md 3.3): tan(phi) = vxdot wy / (g V), the ground speed's rate filtered with TAU_DECEL_S
TAU_DECEL_S = 1.0
PHI_CRAB_FF_MAX_DEG = 3.0
PHI_MAX_AL_HIGH_DEG = 45.0
PHI_MAX_AL_DEG = 20.0
PHI_MAX_FLARE_DEG = 5.0  # at the flare height, tapered linearly to PHI_MAX_HOLD_DEG at the hold height
PHI_MAX_HOLD_DEG = 0.0  # wings level in the flare hold (the last H_FLARE_HOLD_FT above touchdown)
H_PHI_LIMIT_FT = 7500.0

# speedbrake law in A/L
K_SB_KEAS = 1.5  # deg per kt of EAS error on the OGS
KI_SB_KEAS = 0.1  # deg per kt*s
K_SB_KEAS_FINAL = 1.0

# ------------------------------------------------------------------------------- TAEM
X_HAC_EXIT_FT = -38000.0
X_HAC_EXIT_MEP_FT = -28000.0  # minimum entry point: HAC exit moved 10,000 ft closer when energy is low
E_MEP_FT = 6000.0  # energy deficit (below E_nom) in acquisition that selects the minimum entry point
E_MEP_FLOOR_FT = 1000.0  # ... or this deficit with the speedbrake at its drag floor
# (the track the move saves is kept in the energy reference, E_nom(rtg + saved): energy in hand for the
# approach instead of a surplus the speedbrake would spend before the HAC - windshear, seed 13: +1,500 ft
# after the move, spent with the speedbrake at 17-23 deg, -1,800 ft again at the handover)
SB_DRAG_FLOOR_DEG = 15.0  # trimmed drag at 250-300 KEAS is the same within 1-3 % from 0 to 15 deg (docs/guidance.md 5.1)
HAC_CAPTURE_FACTOR = 1.1
PREFINAL_TURN_DEG = 5.0

K_HDOT_TAEM = 0.01  # g per ft/s
K_H_TAEM = 0.001  # g per ft
H_ERR_MAX_TAEM_FT = 2000.0  # bound of the altitude error in the TAEM vertical law
DNZ_MAX_TAEM_G = 0.5
DNZ_RATE_TAEM_GPS = 0.1
QBAR_MIN_PSF = 150.0
QBAR_MAX_PSF = 340.0
K_QBAR_LIM = 0.01  # g per psf beyond the qbar limits
K_QBAR_RATE = 0.02  # g per psf/s of qbar rate in the lower limit (anticipates the floor)
KEAS_MIN_AL_KT = 240.0  # A/L above the preflare: pull-up authority fades below this EAS
K_KEAS_MIN_AL = 0.02  # g per kt

K_PHI_ACQ = 2.5
PHI_MAX_ACQ_DEG = 50.0
PHI_MAX_STURN_DEG = 50.0
PHI_MAX_HAC_DEG = 60.0
PHI_MAX_PF_DEG = 30.0
PHI_MAX_SUPERSONIC_DEG = 30.0
PHI_RATE_MAX_DPS = 10.0
K_PHI_HAC_R = 0.005
K_PHI_HAC_RDOT = 0.2
K_PHI_PF_Y = 0.04
K_PHI_PF_YDOT = 0.4

SB_NOM_TAEM_DEG = 20.0
NZ_TRIM_CAP_MARGIN_G = 0.0  # > 0: cap the supersonic command this far below the trim limit (0: no cap)
MACH_SB_CLOSED = 1.05  # speedbrake closed above: through the mixer it costs pitch trim (alpha max 5 -> 3 deg at Mach 2, SB 15)
SB_MAX_DEG = 60.0
K_SB_E = 0.002  # deg per ft of energy error
KI_SB_E = 0.00002  # deg per ft*s
K_SB_QBAR = 0.5  # deg per psf above QBAR_MAX_PSF

# fault-aware guidance (docs/faults.md): a detected body flap held at JAM_STEEP_DEG or more from
# flush costs more drag than the speedbrake's margin; detected before the heading alignment, the
# TAEM moves the HAC exit closer and keeps the longer track's references, and the approach
# flies the GAMMA_OGS_JAM_DEG glideslope through the same aim point (26 deg: the steepest the
# preflare allows with R_PREFLARE_FT, where the jammed vehicle's glide holds the OGS speed)
JAM_STEEP_DEG = 25.0
GAMMA_OGS_JAM_DEG = 26.0
DX_EXIT_FAULT_FT = 20000.0  # the HAC exit's move toward the runway in the fault mode (nominal exit -> X_HAC_EXIT_FAULT_MIN_FT)
X_HAC_EXIT_FAULT_MIN_FT = -18000.0  # ... never closer than this (the 26-deg line 5,600 ft above it)

STURN_MIN_RTG_FT = 120000.0
HAC_SIDE_DEFICIT_WEIGHT = 2.0  # HAC side choice: an energy deficit counts twice an excess (excess can be dissipated)
STURN_EXIT_FRACTION = 0.3
STURN_MAX_HEADING_DEG = 80.0

# Nominal TAEM interface (docs/guidance.md section 6): Mach 2.5 at 85,000 ft, 40 nmi from the threshold,
# bearing 80 deg left of the approach axis (measured from the approach axis -x toward +y), heading
# 94.3 deg from the runway direction (toward a point 60,000 ft before the threshold): a ~115 deg left
# turn on the HAC.  Predicted ground track 286,000 ft (47 nmi).
NOMINAL_TAEM_INTERFACE = dict(range_nmi=40.0, bearing_deg=-80.0, x_rwy_ft=-42204.0, y_rwy_ft=-239352.0,
                              h_rwy_ft=85000.0, psi_rwy_deg=94.3, mach=2.5, gamma_deg=-6.0)

# BEGIN GENERATED (tools/derive_guidance.py derive) -------------------------------------
MACH_CN_MAX = (1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.8, 2.0, 2.2, 2.5, 3.0)
CN_MAX_TRIM = (0.8126, 0.5534, 0.5313, 0.3782, 0.2874, 0.202, 0.1271, 0.1159, 0.1003, 0.1148, 0.1491, 0.2593)
GAMMA_OGS_DEG = 20.0
HAC_RF_FT = 13500.0
HAC_K_FTPDEG2 = 0.072
RTG_FT = (0.0, 10000.0, 20000.0, 30000.0, 38000.0, 60000.0, 90000.0, 120000.0, 150000.0, 180000.0, 210000.0, 240000.0, 270000.0, 300000.0, 330000.0, 360000.0, 390000.0, 420000.0, 450000.0, 480000.0)
E_NOM_FT = (3984, 5410, 9525, 13710, 17115, 24231, 34300, 44933, 55635, 85523, 119817, 148799, 172513, 192049, 208688, 223673, 231416, 231416, 231416, 231416)
E_STURN_DELTA_FT = (0, 0, 0, 0, 0, 17646, 27728, 53006, 74949, 74949, 74949, 74949, 74949, 74949, 74949, 74949, 74949, 74949, 74949, 74949)
H_REF_FT = (0, 1274, 4914, 8553, 11465, 18993, 27489, 35531, 43786, 49635, 60012, 69018, 76812, 83423, 88872, 93158, 95000, 95000, 95000, 95000)
SB_FINAL_DEG = 15.0
KEAS_REF_H_FT = (5.0, 10.0, 20.0, 40.0, 80.0, 150.0, 300.0, 600.0, 1000.0, 1500.0, 2000.0, 2500.0)
KEAS_REF_KT = (196.6, 209.2, 223.1, 235.9, 255.4, 272.8, 286.8, 298.5, 304.9, 306.7, 307.1, 307.1)
# END GENERATED ----------------------------------------------------------------------


def _interp(xs, ys, x):
    if x <= xs[0]:
        return ys[0], (ys[1] - ys[0]) / (xs[1] - xs[0])
    if x >= xs[-1]:
        return ys[-1], (ys[-1] - ys[-2]) / (xs[-1] - xs[-2])
    i = bisect.bisect_right(xs, x) - 1
    sl = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])
    return ys[i] + sl * (x - xs[i]), sl


def nz_max_trim_g(mach: float, qbar_psf: float) -> float:
    """Largest normal load factor the HL-20 can trim at this Mach and dynamic pressure (speedbrake
    closed, 1 deg alpha margin); only binding supersonic (alpha limited to 5-8 deg)."""
    if mach <= MACH_CN_MAX[0]:
        return 99.0
    return qbar_psf * S_REF_FT2 * _interp(MACH_CN_MAX, CN_MAX_TRIM, mach)[0] / WEIGHT_LB


def energy_nominal_ft(rtg_ft: float) -> float:
    """Nominal energy per weight E/W = h + V^2/(2g) (ft) at range-to-go rtg_ft."""
    return _interp(RTG_FT, E_NOM_FT, rtg_ft)[0]


def energy_nominal_slope(rtg_ft: float) -> tuple[float, float]:
    """(E_nom ft, dE_nom/drtg) at range-to-go rtg_ft."""
    return _interp(RTG_FT, E_NOM_FT, rtg_ft)


def headwind_speed_allowance_kt(headwind_kt: float) -> float:
    """The A/L speed targets' allowance for an estimated headwind (kt, negative: a tailwind): up to
    DV_HEADWIND_MAX_KT for a headwind, down to -DV_TAILWIND_MAX_KT for a tailwind beyond
    TAILWIND_DEADBAND_KT, 0 in between."""
    if headwind_kt < -TAILWIND_DEADBAND_KT:
        return max(K_V_TAILWIND * (headwind_kt + TAILWIND_DEADBAND_KT), -DV_TAILWIND_MAX_KT)
    dv = K_V_HEADWIND * headwind_kt
    return 0.0 if dv < 0.0 else min(dv, DV_HEADWIND_MAX_KT)


def ogs_gamma_for_headwind_deg(headwind_kt: float) -> float:
    """The outer glideslope over the ground for an estimated headwind (kt): GAMMA_OGS_DEG up to
    GAMMA_OGS_HW_MIN_KT of headwind (and in a tailwind), beyond it the angle whose glide through the
    air is GAMMA_OGS_DEG for the rest, tan(g) = tan(GAMMA_OGS_DEG) V / (V - (hw - GAMMA_OGS_HW_MIN_KT))
    with V the OGS speed's true airspeed at SIGMA_ALLOWANCE; at most GAMMA_OGS_WIND_MAX_DEG."""
    dw = headwind_kt - GAMMA_OGS_HW_MIN_KT
    if dw <= 0.0:
        return GAMMA_OGS_DEG
    va = KEAS_OGS_KT / math.sqrt(SIGMA_ALLOWANCE)
    t = math.tan(math.radians(GAMMA_OGS_DEG)) * va / max(va - dw, 0.5 * va)
    return min(math.degrees(math.atan(t)), GAMMA_OGS_WIND_MAX_DEG)


def energy_sturn_delta_ft(rtg_ft: float) -> float:
    """Energy above nominal beyond which the S-turn is flown (the full-speedbrake line)."""
    return _interp(RTG_FT, E_STURN_DELTA_FT, rtg_ft)[0]


def altitude_reference(rtg_ft: float) -> tuple[float, float]:
    """(h_ref ft, dh_ref/drtg) at range-to-go rtg_ft."""
    return _interp(RTG_FT, H_REF_FT, rtg_ft)


def keas_reference_kt(h_ft: float) -> float:
    """Nominal KEAS from the preflare to touchdown versus height (the deceleration profile)."""
    return _interp(KEAS_REF_H_FT, KEAS_REF_KT, h_ft)[0]
