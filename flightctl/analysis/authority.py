"""How much of the roll control a gust's sideslip takes (pure computation on a recorded flight).

At each sampled row of a flight, from NASA's DAVE-ML build-up (:mod:`flightctl.vehicle.daveml`) at
the row's Mach, angle of attack, true airspeed, height above the runway and gear position, body
rates zero, and the surfaces where NASA's mixer puts the row's virtual pitch and speedbrake
commands with zero roll and yaw (:class:`flightctl.control.allocation.mixer.NasaMixer`):

  sideslip moment   dCl_beta = Cl(beta) - Cl(0), the bare airframe's rolling moment at the row's
                    sideslip (the dihedral effect: a lateral gust's sideslip rolls the vehicle);
  roll authority    dCl_max = min(|Cl(+A) - Cl(0)|, |Cl(-A) - Cl(0)|), the rolling moment of full
                    virtual aileron A (30 deg, the mixer's virtual limit) either way, through the
                    mixer's clamps: with the speedbrake nearly shut the upper and lower body flaps
                    sit near their 0-deg stops, and a large aileron command moves only one flap of
                    each pair;
  demand            |dCl_beta| / dCl_max: 1 means the sideslip alone takes every degree of roll
                    control the mixer can give, before any of it reaches the bank error.

Rolling moment about the body x axis (NASA's CR), the same about the moment reference point and the
CG. The authority is the position limit only: the 30 deg/s actuators need a second to reach it from
neutral, so a demand near 1 is already beyond what the surfaces deliver against a gust.
"""

from __future__ import annotations

import numpy as np

from flightctl.control.allocation.mixer import VIRTUAL_LIMIT_DEG, NasaMixer

# DAVE-ML inputs of the seven surfaces, in SURFACE_ORDER (flightctl.vehicle.surfaces)
SURFACE_INPUTS = ("DWFL", "DWFR", "DBFUL", "DBFUR", "DBFLL", "DBFLR", "DRUD")
GEAR_DOWN_DEG = 90.0  # DLG, landing gear fully extended
H_BAND_FT = (8.0, 100.0)  # default band of heights above the runway (CG): the last 100 ft before contact


def _inputs(mach: float, alpha_deg: float, vtas_fps: float, h_ft: float, gear_norm: float,
            surfaces_deg) -> dict[str, float]:
    d = dict(ALP_UNLIM=alpha_deg, BETA=0.0, XMACH=mach, PB=0.0, QB=0.0, RB=0.0, VRW=max(vtas_fps, 1.0),
             H_rwy=h_ft, DLG=GEAR_DOWN_DEG * min(max(gear_norm, 0.0), 1.0))
    d.update(zip(SURFACE_INPUTS, surfaces_deg))
    return d


def roll_authority(model, mach: float, alpha_deg: float, vtas_fps: float, h_ft: float, gear_norm: float,
                   pitch_deg: float, speedbrake_deg: float, aileron_deg: float = VIRTUAL_LIMIT_DEG,
                   mixer: NasaMixer | None = None) -> tuple[float, float, float, dict[str, float]]:
    """(Cl(+A) - Cl(0), Cl(-A) - Cl(0), Cl(0), the base inputs) of NASA's model ``model`` (a
    :class:`flightctl.vehicle.daveml.DaveModel`) through NASA's mixer, beta 0."""
    mx = mixer or NasaMixer()
    base = _inputs(mach, alpha_deg, vtas_fps, h_ft, gear_norm,
                   list(mx.allocate(pitch_deg, 0.0, 0.0, speedbrake_deg).commands_deg))
    cl0 = model.evaluate(base)["CR"]
    out = []
    for a in (aileron_deg, -aileron_deg):
        ins = dict(base)
        ins.update(zip(SURFACE_INPUTS, mx.allocate(pitch_deg, a, 0.0, speedbrake_deg).commands_deg))
        out.append(model.evaluate(ins)["CR"] - cl0)
    return out[0], out[1], cl0, base


def sideslip_demand(model, columns, h_band_ft: tuple[float, float] = H_BAND_FT, every: int = 6) -> np.ndarray:
    """The demand |dCl_beta| / dCl_max at every ``every``-th recorded row whose height above the
    runway lies inside ``h_band_ft`` with the gear down and locked (see the module docstring)."""
    if every < 1:
        raise ValueError(f"every = {every} is out of range: a whole number >= 1")
    h = np.asarray(columns["h_rwy_ft"], dtype=float)
    gear = np.asarray(columns["gear_pos_norm"], dtype=float)
    rows = np.flatnonzero((h > h_band_ft[0]) & (h < h_band_ft[1]) & (gear > 0.99))[::every]
    mx = NasaMixer()
    out = np.empty(len(rows))
    for n, i in enumerate(rows):
        up, dn, cl0, base = roll_authority(model, float(columns["mach"][i]), float(columns["alpha_deg"][i]),
                                      float(columns["vtas_fps"][i]), float(h[i]), float(gear[i]),
                                      float(columns["v_pitch_deg"][i]), float(columns["v_speedbrake_deg"][i]),
                                      mixer=mx)
        ins = dict(base)
        ins["BETA"] = float(columns["beta_deg"][i])
        d_beta = model.evaluate(ins)["CR"] - cl0
        out[n] = abs(d_beta) / min(abs(up), abs(dn))
    return out


def demand_summary(demand: np.ndarray) -> dict[str, float | int | None]:
    """Median, 90th percentile and the shares of samples over one half and over one."""
    d = np.asarray(demand, dtype=float)
    if d.size == 0:
        return {"n": 0, "median": None, "p90": None, "over_half": None, "over_one": None}
    return {"n": int(d.size), "median": float(np.median(d)), "p90": float(np.percentile(d, 90)),
            "over_half": float(np.mean(d > 0.5)), "over_one": float(np.mean(d > 1.0))}
