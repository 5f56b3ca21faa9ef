"""Handling maneuvers: the same command history for every autopilot, from the same trimmed glides.

Guidance closes the loop in a flight, so two autopilots fly two command histories; here the commands
are a script of time alone (:class:`flightctl.guidance.scripted.ScriptedGuidance`), so the autopilots
are compared on identical inputs, in calm air and in light Dryden turbulence (the same seed).

Conditions: a steady wings-level glide trimmed by :func:`flightctl.flight.trim.trim_glide` (speedbrake
closed) gives the flight-path angle; the flight loop starts there pitch-trimmed and the autopilot
holds the glide for ``SETTLE_S``, then the maneuver starts at ``t0``:

  nz_step_up / nz_step_down  Nz command stepped by +/-0.3 g from cos(gamma_trim);
  bank_step                  bank command stepped from 0 to 20 deg;
  bank_reversal              20 deg held, then reversed to -20 deg (the reversal is measured);
  yaw_rate                   yaw-rate command stepped from 0 to 0.5 deg/s wings level.

Step metrics on the response y (nz_g; phi_deg; r_dps minus the coordinated-turn rate of the flown
bank, as :func:`flightctl.analysis.metrics.command_series`) against the stepped command c, with
y0 the mean of y over the 0.5 s before the step and A = c - y0:
  rise_s         first time y reaches y0 + 0.9 A minus the first time it reaches y0 + 0.1 A;
  overshoot_pct  the largest excursion of y beyond c, in % of |A| (0 if none);
  settling_s     from the step to the last time |y - c| > 2 % of |A| (None: never inside);
  steady_error   the mean of c - y over the last 2 s, in y's unit;
  surface_rate_rms_dps   RMS over the seven surfaces of their position rates, step to end;
  settled_surface_rate_rms_dps  the same from settling (or from t0 + 5 s if it never settles) to
                 the end: a limit cycle shows there, in calm air.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flightctl.vehicle.surfaces import SURFACE_ORDER

SETTLE_S = 6.0
PRE_S = 0.5
STEADY_S = 2.0
G0_FPS2 = 32.174049


@dataclass(frozen=True)
class Condition:
    name: str
    h_rwy_ft: float
    keas_kt: float | None = None
    mach: float | None = None
    gear_down: bool = False


CONDITIONS = (
    Condition("M0.9/30kft", 30000.0, mach=0.9),
    Condition("300KEAS/10kft", 10000.0, keas_kt=300.0),
    Condition("250KEAS/5kft", 5000.0, keas_kt=250.0),
    Condition("200KEAS/3.5kft/gear", 3500.0, keas_kt=200.0, gear_down=True),
)


@dataclass(frozen=True)
class Maneuver:
    name: str
    channel: str  # nz, phi, r
    steps: tuple[tuple[float, str, float], ...]  # relative to t0
    t_step_s: float  # the measured step, relative to t0
    duration_s: float  # the window after the measured step


MANEUVERS = (
    Maneuver("nz_step_up", "nz", ((0.0, "nz_g", 0.3),), 0.0, 6.0),
    Maneuver("nz_step_down", "nz", ((0.0, "nz_g", -0.3),), 0.0, 6.0),
    Maneuver("bank_step", "phi", ((0.0, "phi_deg", 20.0),), 0.0, 8.0),
    Maneuver("bank_reversal", "phi", ((0.0, "phi_deg", 20.0), (8.0, "phi_deg", -20.0)), 8.0, 8.0),
    Maneuver("yaw_rate", "r", ((0.0, "r_dps", 0.5),), 0.0, 6.0),
)
TURBULENCE = {"calm": "none", "light": "light"}


def trimmed_gamma_deg(cond: Condition) -> float:
    """The flight-path angle of the steady wings-level glide at the condition (speedbrake closed)."""
    from flightctl.flight.trim import trim_glide
    from flightctl.vehicle.sim import Simulation

    sim = Simulation()
    return trim_glide(sim, h_rwy_ft=cond.h_rwy_ft, keas_kt=cond.keas_kt, mach=cond.mach, gear_down=cond.gear_down,
                      pitch_effector="mixer" if (cond.mach or 0.0) > 1.0 else "wing_flaps").gamma_deg


def scenario_for(cond: Condition, gamma_deg: float, turbulence: str, duration_s: float, seed: int = 1):
    from flightctl.flight.scenario import InitialState, Scenario, SimSpec, WindSpec

    return Scenario(
        name=f"maneuver {cond.name}", description=f"handling maneuver at {cond.name}",
        verifies="step responses of the autopilot on a scripted command", seed=seed,
        initial=InitialState(x_rwy_ft=-300000.0, y_rwy_ft=0.0, h_rwy_ft=cond.h_rwy_ft, psi_rwy_deg=0.0,
                             gamma_deg=gamma_deg, mach=cond.mach, keas_kt=cond.keas_kt, gear_down=cond.gear_down),
        sim=SimSpec(t_max_s=duration_s), wind=WindSpec(turbulence=TURBULENCE[turbulence]))


def fly_maneuver(controller: str, cond: Condition, man: Maneuver, turbulence: str = "calm", gamma_deg: float | None = None,
                 seed: int = 1, autopilot=None):
    """Fly one maneuver; returns the run result (scripted guidance, the loop's recorder at 60 Hz).
    ``autopilot``: an autopilot instance to fly instead of a new one of the registry's ``controller``."""
    from flightctl.control import make_autopilot
    from flightctl.flight.loop import fly
    from flightctl.guidance.scripted import ScriptedGuidance

    gam = trimmed_gamma_deg(cond) if gamma_deg is None else gamma_deg
    t0 = SETTLE_S
    steps = tuple((t0 + t, ch, v) for t, ch, v in man.steps)
    guid = ScriptedGuidance(steps, nz_base_g=math.cos(math.radians(gam)), gear_down=cond.gear_down)
    end = t0 + man.t_step_s + man.duration_s
    ap = autopilot if autopilot is not None else make_autopilot(controller)
    return fly(scenario_for(cond, gam, turbulence, end, seed), ap, guidance=guid)


def _response(result, channel: str) -> tuple[np.ndarray, np.ndarray]:
    if channel == "nz":
        return np.asarray(result["nz_g"]), np.asarray(result["nz_cmd_g"])
    if channel == "phi":
        return np.asarray(result["phi_deg"]), np.asarray(result["phi_cmd_deg"])
    phi = np.radians(result["phi_deg"])
    coord = np.degrees(G0_FPS2 * np.sin(phi) * np.cos(np.radians(result["theta_deg"])) / np.maximum(result["vtas_fps"], 50.0))
    return np.asarray(result["r_dps"]) - coord, np.asarray(result["r_cmd_dps"])


def step_metrics(t: np.ndarray, y: np.ndarray, c: np.ndarray, t_step: float, t_end: float,
                 rates: np.ndarray | None = None) -> dict:
    """The step metrics of the module docstring for the step at t_step (c is the command series)."""
    pre = (t >= t_step - PRE_S) & (t < t_step)
    win = (t >= t_step) & (t <= t_end + 1e-9)
    y0 = float(np.mean(y[pre]))
    c1 = float(c[win][-1])
    amp = c1 - y0
    tw, yw = t[win], y[win]
    frac = (yw - y0) / amp
    i10 = np.flatnonzero(frac >= 0.1)
    i90 = np.flatnonzero(frac >= 0.9)
    rise = float(tw[i90[0]] - tw[i10[0]]) if len(i10) and len(i90) else None
    over = float(max(0.0, np.max(frac) - 1.0) * 100.0)
    outside = np.flatnonzero(np.abs(yw - c1) > 0.02 * abs(amp))
    if len(outside) == 0:
        settle = 0.0
    elif outside[-1] == len(yw) - 1:
        settle = None
    else:
        settle = float(tw[outside[-1] + 1] - t_step)
    steady = (tw >= t_end - STEADY_S)
    out = {"rise_s": rise, "overshoot_pct": over, "settling_s": settle,
           "steady_error": float(np.mean(c1 - yw[steady])), "amplitude": amp}
    if rates is not None:
        rw = rates[win[1:]] if len(rates) == len(t) - 1 else rates[win]
        out["surface_rate_rms_dps"] = float(np.sqrt(np.mean(rw ** 2)))
        t_settled = t_step + (settle if settle is not None else 5.0)
        sel = win & (t >= t_settled)
        rs = rates[sel[1:]] if len(rates) == len(t) - 1 else rates[sel]
        out["settled_surface_rate_rms_dps"] = float(np.sqrt(np.mean(rs ** 2))) if len(rs) else None
    return out


def surface_rates_dps(result) -> np.ndarray:
    """Per interval, the RMS over the seven surfaces of their position rates (deg/s)."""
    t = np.asarray(result["t_s"])
    dt = np.diff(t)
    sq = np.zeros(len(dt))
    for s in SURFACE_ORDER:
        sq += (np.diff(np.asarray(result[f"{s}_pos_deg"])) / dt) ** 2
    return np.sqrt(sq / len(SURFACE_ORDER))


def maneuver_record(controller: str, cond: Condition, man: Maneuver, turbulence: str, result) -> dict:
    t = np.asarray(result["t_s"])
    y, c = _response(result, man.channel)
    t_step = SETTLE_S + man.t_step_s
    rec = {"controller": controller, "condition": cond.name, "maneuver": man.name, "turbulence": turbulence,
           "status": result.status}
    if result.status not in ("timeout", "landed"):
        rec.update({k: None for k in ("rise_s", "overshoot_pct", "settling_s", "steady_error", "surface_rate_rms_dps",
                                      "settled_surface_rate_rms_dps")})
        return rec
    m = step_metrics(t, y, c, t_step, t_step + man.duration_s, surface_rates_dps(result))
    rec.update({k: m[k] for k in ("rise_s", "overshoot_pct", "settling_s", "steady_error", "surface_rate_rms_dps",
                                  "settled_surface_rate_rms_dps")})
    return rec


def run_maneuvers(controllers=("smc", "pid"), conditions=CONDITIONS, maneuvers=MANEUVERS, turbulence=("calm", "light"),
                  seed: int = 1, progress=None, factories=None) -> list[dict]:
    """Every (controller, condition, maneuver, turbulence): one record each (field list: the module
    docstring), in that nesting order. ``factories``: {controller: callable returning an autopilot},
    for configurations other than the registry's (the tuning tool)."""
    gammas = {c.name: trimmed_gamma_deg(c) for c in conditions}
    out = []
    for ctl in controllers:
        for cond in conditions:
            for man in maneuvers:
                for turb in turbulence:
                    ap = factories[ctl]() if factories and ctl in factories else None
                    r = fly_maneuver(ctl, cond, man, turb, gammas[cond.name], seed, autopilot=ap)
                    out.append(maneuver_record(ctl, cond, man, turb, r))
                    if progress is not None:
                        progress(out[-1])
    return out


def _fmt(v, nd=2) -> str:
    return "-" if v is None else f"{v:.{nd}f}"


TABLE_HEAD = ["controller", "condition", "maneuver", "turbulence", "rise s", "overshoot %", "settling s", "steady error",
              "surface rate RMS deg/s", "settled rate RMS deg/s"]


def table_rows(records: list[dict]) -> tuple[list[str], list[list[str]]]:
    """(head, rows) of the records' table."""
    return TABLE_HEAD, [[r["controller"], r["condition"], r["maneuver"], r["turbulence"], _fmt(r["rise_s"]),
                         _fmt(r["overshoot_pct"], 1), _fmt(r["settling_s"]), _fmt(r["steady_error"], 3),
                         _fmt(r["surface_rate_rms_dps"]), _fmt(r.get("settled_surface_rate_rms_dps"))] for r in records]


def format_table(records: list[dict]) -> str:
    """A markdown table of the records."""
    head, rows = table_rows(records)
    return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in rows])
