"""Trim: a steady wings-level glide of the HL-20.

Given the airspeed (KEAS or Mach), the height above the runway, the speedbrake
setting and the gear position, solve the angle of attack alpha, the flight-path
angle gamma and the (symmetric) wing-flap deflection so that, with zero body
rates and zero sideslip,

    lift  - W cos(gamma) = 0       (wind axes, gamma < 0 descending)
    drag  + W sin(gamma) = 0
    pitching moment about the CG = 0

with lift, drag and the CG moment taken from JSBSim itself (NASA's build-up
transferred to the CG by JSBSim) and W = m g at the local gravity.
The speedbrake opens the body flaps as NASA's TM-107580 mixer does
(:func:`flightctl.control.allocation.mixer.speedbrake_flaps`). Where no trim exists (for
example when the wing flaps run out of pitch authority) :class:`TrimError`
says so.

With body flaps held (``held_deg``: a flap jammed, hard over or floating, at its position) the
glide is trimmed in all three axes: the two wing flaps move separately and the rudder joins them,
so that the rolling and yawing moments about the CG vanish as well as lift, drag and pitching
moment (five unknowns: alpha, gamma, left and right wing flap, rudder; the free body flaps where
the speedbrake puts them). The flight is wings level at zero sideslip; the side force that leaves
is not balanced (a few degrees of bank or sideslip would balance it) and is reported.

With ``free_flaps``, every surface but the held ones (if any) is free (both wing flaps, the body
flaps within their own travel, the rudder): the same five equations then leave a family of glides,
and the trim is the flattest of them (the largest gamma, so the best L/D at that speed), found by
sequential least squares (SLSQP) with the five balances as equality constraints. It says what the
best allocation of the remaining surfaces could make of the glide, whatever allocator flies it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares, minimize

from flightctl.control.allocation.mixer import NasaMixer, speedbrake_flaps
from flightctl.vehicle.surfaces import LIMITS_DEG, SURFACE_GROUPS, SURFACE_ORDER
from flightctl.vehicle.sim import InitialCondition, Simulation

WING_FLAP_LIMIT_DEG = 30.0


class TrimError(ValueError):
    """No steady glide exists for the requested condition."""


@dataclass(frozen=True)
class TrimResult:
    alpha_deg: float
    gamma_deg: float
    theta_deg: float
    wing_flap_deg: float
    speedbrake_deg: float
    gear_down: bool
    keas_kt: float
    mach: float
    qbar_psf: float
    lift_to_drag: float
    residual: float  # largest normalised residual

    pitch_effector: str = "wing_flaps"
    # a trim with surfaces held (all three axes): the wing flaps' half difference (left minus
    # right, over two; wing_flap_deg is then their mean), the rudder, every surface's position and
    # the side force left unbalanced, in g
    wing_flap_diff_deg: float = 0.0
    rudder_deg: float = 0.0
    surfaces: tuple[tuple[str, float], ...] = ()
    side_force_g: float = 0.0

    def surfaces_deg(self) -> dict[str, float]:
        if self.surfaces:
            return dict(self.surfaces)
        if self.pitch_effector == "mixer":
            return dict(zip(SURFACE_ORDER, NasaMixer().allocate(self.wing_flap_deg, 0.0, 0.0, self.speedbrake_deg).commands_deg))
        upper, lower = speedbrake_flaps(self.speedbrake_deg)
        return {
            "left_wing_flap": self.wing_flap_deg,
            "right_wing_flap": self.wing_flap_deg,
            "left_upper_body_flap": upper,
            "right_upper_body_flap": upper,
            "left_lower_body_flap": lower,
            "right_lower_body_flap": lower,
            "rudder": 0.0,
        }


def trim_glide(
    sim: Simulation,
    h_rwy_ft: float,
    keas_kt: float | None = None,
    mach: float | None = None,
    speedbrake_deg: float = 0.0,
    gear_down: bool = False,
    x_rwy_ft: float = -20000.0,
    y_rwy_ft: float = 0.0,
    psi_rwy_deg: float = 0.0,
    pitch_effector: str = "wing_flaps",
    held_deg: dict[str, float] | None = None,
    free_flaps: bool = False,
) -> TrimResult:
    """Solve the steady glide; leaves ``sim`` initialised at the trimmed state.

    pitch_effector "wing_flaps" trims on the wing flaps alone (the classical trim,
    subsonic); "mixer" trims on the virtual elevator of NASA's mixer, which adds the
    body flaps beyond 15 deg of elevator (needed supersonic, where the wing flaps alone
    cannot hold the nose up). ``wing_flap_deg`` then reports the virtual elevator.
    ``held_deg``: body flaps held at a position (a failed surface; the speedbrake sets the
    others), the glide then trimmed in all three axes on the wing flaps and the rudder (module
    docstring). ``free_flaps``: every surface not in ``held_deg`` (which may be empty) is free, the
    body flaps too, and the trim is the flattest glide they can balance (module docstring).
    """
    if pitch_effector not in ("wing_flaps", "mixer"):
        raise ValueError(f"trim: pitch_effector = {pitch_effector!r}; allowed: 'wing_flaps', 'mixer'")
    mixer = NasaMixer()
    if (keas_kt is None) == (mach is None):
        raise ValueError("trim: give exactly one of keas_kt or mach")
    if not 0.0 <= speedbrake_deg <= 60.0:
        raise ValueError(f"trim: speedbrake_deg = {speedbrake_deg} is out of range [0, 60]")
    if free_flaps and speedbrake_deg != 0.0:
        raise ValueError(f"trim: speedbrake_deg = {speedbrake_deg} with free_flaps; allowed: 0 (the trim places every free body flap)")
    if held_deg or free_flaps:
        return _trim_held(sim, h_rwy_ft, keas_kt, mach, speedbrake_deg, gear_down, x_rwy_ft, y_rwy_ft,
                          psi_rwy_deg, pitch_effector, dict(held_deg), free_flaps)
    upper, lower = speedbrake_flaps(speedbrake_deg)

    def setup(x: np.ndarray) -> None:
        alpha, gamma, de = (float(v) for v in x)
        if pitch_effector == "mixer":
            surfaces = dict(zip(SURFACE_ORDER, mixer.allocate(de, 0.0, 0.0, speedbrake_deg).commands_deg))
        else:
            surfaces = {
                "left_wing_flap": de,
                "right_wing_flap": de,
                "left_upper_body_flap": upper,
                "right_upper_body_flap": upper,
                "left_lower_body_flap": lower,
                "right_lower_body_flap": lower,
            }
        ic = InitialCondition(
            x_rwy_ft=x_rwy_ft,
            y_rwy_ft=y_rwy_ft,
            h_rwy_ft=h_rwy_ft,
            psi_rwy_deg=psi_rwy_deg,
            gamma_deg=gamma,
            keas_kt=keas_kt,
            mach=mach,
            alpha_deg=alpha,
            surfaces_deg=surfaces,
            gear_down=gear_down,
        )
        sim.initialize(ic)

    def residuals(x: np.ndarray) -> np.ndarray:
        setup(x)
        return _balance(sim, float(x[1]))

    lim = WING_FLAP_LIMIT_DEG
    best = None
    for alpha0, de0 in ((10.0, 0.0), (16.0, -10.0), (6.0, 10.0)):
        sol = least_squares(
            residuals,
            x0=np.array([alpha0, -15.0, de0]),
            bounds=([-2.0, -80.0, -lim], [30.0, 20.0, lim]),
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
            max_nfev=200,
        )
        if best is None or np.max(np.abs(sol.fun)) < np.max(np.abs(best.fun)):
            best = sol
        if np.max(np.abs(sol.fun)) < 1e-7:
            break
    alpha, gamma, de = (float(v) for v in best.x)
    worst = float(np.max(np.abs(best.fun)))
    speed = f"{keas_kt} KEAS" if keas_kt is not None else f"Mach {mach}"
    where = f"{speed} at {h_rwy_ft:.0f} ft, speedbrake {speedbrake_deg} deg, gear {'down' if gear_down else 'up'}"
    if worst > 1e-6:
        if abs(abs(de) - lim) < 1e-3:
            raise TrimError(
                f"no trimmed glide at {where}: the {'virtual elevator' if pitch_effector == 'mixer' else 'wing flaps'} would need more than their "
                f"{lim:.0f} deg of authority (stopped at {de:+.1f} deg, pitching-moment residual {best.fun[2]:.3g})"
            )
        raise TrimError(f"no trimmed glide at {where} (largest residual {worst:.3g} at alpha {alpha:.2f} deg)")
    setup(best.x)
    return _result(sim, alpha, gamma, de, speedbrake_deg, gear_down, worst, pitch_effector)


def _balance(sim: Simulation, gamma_deg: float, lateral: bool = False) -> np.ndarray:
    """The steady glide's residuals at the state ``sim`` holds: lift and drag against the weight (in
    units of the weight), the pitching moment about the CG (per qSc) and, if ``lateral``, the rolling
    and yawing moments about the CG (per qSb)."""
    gamma = math.radians(gamma_deg)
    weight = sim.get("mass") * sim.get("gravity")
    qs = sim.get("qbar_area")
    lift, drag = sim.get("CL") * qs, sim.get("CD") * qs
    cm_cg = sim.get("m_aero") / (qs * sim["metrics/cbarw-ft"])
    forces = [(lift - weight * math.cos(gamma)) / weight, (drag + weight * math.sin(gamma)) / weight, cm_cg]
    if lateral:
        qsb = qs * sim["metrics/bw-ft"]
        forces += [sim.get("l_aero") / qsb, sim.get("n_aero") / qsb]
    return np.array(forces)


def _result(sim: Simulation, alpha, gamma, wing_flap, speedbrake_deg, gear_down, worst, pitch_effector, **lateral) -> TrimResult:
    """The trim's result at the trimmed state ``sim`` holds."""
    return TrimResult(
        alpha_deg=alpha,
        gamma_deg=gamma,
        theta_deg=sim.get("theta"),
        wing_flap_deg=wing_flap,
        speedbrake_deg=speedbrake_deg,
        gear_down=gear_down,
        keas_kt=sim.get("ve"),
        mach=sim.get("mach"),
        qbar_psf=sim.get("qbar"),
        lift_to_drag=sim.get("CL") / sim.get("CD"),
        residual=worst,
        pitch_effector=pitch_effector,
        **lateral,
    )


def _trim_held(sim, h_rwy_ft, keas_kt, mach, speedbrake_deg, gear_down, x_rwy_ft, y_rwy_ft, psi_rwy_deg,
               pitch_effector, held, free_flaps=False) -> TrimResult:
    """The three-axis trim with body flaps held (:func:`trim_glide`'s ``held_deg``)."""
    if pitch_effector != "wing_flaps":
        raise ValueError("trim: held_deg trims on the wing flaps and the rudder: pitch_effector must be 'wing_flaps'")
    for name, value in held.items():
        if name not in SURFACE_GROUPS["body_flaps"]:
            raise ValueError(f"trim: held_deg key {name!r} is not a body flap; allowed: {', '.join(SURFACE_GROUPS['body_flaps'])}")
        lo, hi = LIMITS_DEG[SURFACE_ORDER.index(name)]
        if not lo <= value <= hi:
            raise ValueError(f"trim: held_deg[{name!r}] = {value} is out of range [{lo:g}, {hi:g}]")
    if free_flaps:
        return _trim_held_free(sim, h_rwy_ft, keas_kt, mach, speedbrake_deg, gear_down, x_rwy_ft, y_rwy_ft,
                               psi_rwy_deg, held)
    upper, lower = speedbrake_flaps(speedbrake_deg)
    body = {"left_upper_body_flap": upper, "right_upper_body_flap": upper,
            "left_lower_body_flap": lower, "right_lower_body_flap": lower, **held}

    def surfaces_of(x: np.ndarray) -> dict[str, float]:
        return {"left_wing_flap": float(x[2]), "right_wing_flap": float(x[3]), **body, "rudder": float(x[4])}

    def setup(x: np.ndarray) -> None:
        sim.initialize(InitialCondition(
            x_rwy_ft=x_rwy_ft, y_rwy_ft=y_rwy_ft, h_rwy_ft=h_rwy_ft, psi_rwy_deg=psi_rwy_deg, gamma_deg=float(x[1]),
            keas_kt=keas_kt, mach=mach, alpha_deg=float(x[0]), surfaces_deg=surfaces_of(x), gear_down=gear_down))

    def residuals(x: np.ndarray) -> np.ndarray:
        setup(x)
        return _balance(sim, float(x[1]), lateral=True)

    wf, rud = WING_FLAP_LIMIT_DEG, LIMITS_DEG[SURFACE_ORDER.index("rudder")]
    best = None
    for alpha0, de0 in ((10.0, 0.0), (16.0, -10.0), (6.0, 10.0)):
        # dogbox: the trust-region reflective method can stall at the kink of NASA's rudder terms in |rudder|
        sol = least_squares(residuals, x0=np.array([alpha0, -15.0, de0, de0, 0.0]), method="dogbox",
                            bounds=([-2.0, -80.0, -wf, -wf, rud[0]], [30.0, 20.0, wf, wf, rud[1]]),
                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=400)
        if best is None or np.max(np.abs(sol.fun)) < np.max(np.abs(best.fun)):
            best = sol
        if np.max(np.abs(sol.fun)) < 1e-7:
            break
    x = best.x
    worst = float(np.max(np.abs(best.fun)))
    speed = f"{keas_kt} KEAS" if keas_kt is not None else f"Mach {mach}"
    what = ", ".join(f"{k} {v:+g} deg" for k, v in held.items())
    where = f"{speed} at {h_rwy_ft:.0f} ft with {what}, speedbrake {speedbrake_deg} deg, gear {'down' if gear_down else 'up'}"
    if worst > 1e-6:
        stops = [n for n, v, lim in (("left wing flap", x[2], wf), ("right wing flap", x[3], wf), ("rudder", x[4], rud[1]))
                 if abs(abs(v) - lim) < 1e-3]
        why = f": the {', '.join(stops)} at the stop" if stops else ""
        raise TrimError(f"no trimmed glide at {where}{why} (largest residual {worst:.3g})")
    setup(x)
    return _result_held(sim, float(x[0]), float(x[1]), surfaces_of(x), speedbrake_deg, gear_down, worst)


def _result_held(sim: Simulation, alpha, gamma, surfaces: dict[str, float], speedbrake_deg, gear_down, worst) -> TrimResult:
    """The result of a three-axis trim (surfaces held) at the trimmed state ``sim`` holds: the wing
    flaps' mean and half difference, the rudder, every surface and the side force left, in g."""
    left, right = surfaces["left_wing_flap"], surfaces["right_wing_flap"]
    return _result(
        sim, alpha, gamma, 0.5 * (left + right), speedbrake_deg, gear_down, worst, "wing_flaps",
        wing_flap_diff_deg=0.5 * (left - right),
        rudder_deg=surfaces["rudder"],
        surfaces=tuple(surfaces.items()),
        side_force_g=sim.get("CY") * sim.get("qbar_area") / (sim.get("mass") * sim.get("gravity")),
    )


def _trim_held_free(sim, h_rwy_ft, keas_kt, mach, speedbrake_deg, gear_down, x_rwy_ft, y_rwy_ft, psi_rwy_deg,
                    held) -> TrimResult:
    """The flattest three-axis glide with body flaps held and every other surface free
    (:func:`trim_glide`'s ``free_flaps``). Unknowns: alpha, gamma and the free surfaces within their
    travel; constraints: the five balances of :func:`_balance` (lateral); objective: the largest
    gamma; from three starts with the free surfaces at 0 and one from the trim with the other body
    flaps flush (where that exists), the flattest kept. A local optimum: the best glide found, not
    a proof that none is flatter. The speedbrake has no part here (every body flap not held is free)."""
    free = [s for s in SURFACE_ORDER if s not in held]
    n0 = 2  # alpha, gamma
    bounds = [(-2.0, 30.0), (-80.0, 20.0)] + [LIMITS_DEG[SURFACE_ORDER.index(s)] for s in free]
    last: dict = {}

    def surfaces_of(x: np.ndarray) -> dict[str, float]:
        out = {s: float(v) for s, v in zip(free, x[n0:])}
        out.update(held)
        return {s: out[s] for s in SURFACE_ORDER}

    def balance(x: np.ndarray) -> np.ndarray:
        key = x.tobytes()
        if last.get("key") != key:  # SLSQP asks for the constraints at the same point more than once
            sim.initialize(InitialCondition(
                x_rwy_ft=x_rwy_ft, y_rwy_ft=y_rwy_ft, h_rwy_ft=h_rwy_ft, psi_rwy_deg=psi_rwy_deg,
                gamma_deg=float(x[1]), keas_kt=keas_kt, mach=mach, alpha_deg=float(x[0]),
                surfaces_deg=surfaces_of(x), gear_down=gear_down))
            last["key"], last["fun"] = key, _balance(sim, float(x[1]), lateral=True)
        return last["fun"]

    starts = [np.array([alpha0, -15.0] + [min(max(0.0, lo), hi) for lo, hi in bounds[n0:]]) for alpha0 in (8.0, 14.0, 20.0)]
    if held:  # and from the trim with the other body flaps flush, where there is one
        try:
            flush = _trim_held(sim, h_rwy_ft, keas_kt, mach, 0.0, gear_down, x_rwy_ft, y_rwy_ft, psi_rwy_deg,
                               "wing_flaps", held)
            at = dict(flush.surfaces)
            starts.append(np.array([flush.alpha_deg, flush.gamma_deg] + [at[s] for s in free]))
        except TrimError:
            pass
    best = None
    for x0 in starts:
        sol = minimize(lambda x: -x[1] / 10.0, x0, method="SLSQP", bounds=bounds,
                       constraints=[{"type": "eq", "fun": balance}], options={"maxiter": 300, "ftol": 1e-12})
        worst = float(np.max(np.abs(balance(sol.x))))
        if worst < 1e-6 and (best is None or sol.x[1] > best[0][1]):
            best = (sol.x.copy(), worst)
    speed = f"{keas_kt} KEAS" if keas_kt is not None else f"Mach {mach}"
    what = ", ".join(f"{k} {v:+g} deg" for k, v in held.items()) or "no surface held"
    if best is None:
        raise TrimError(f"no trimmed glide at {speed} at {h_rwy_ft:.0f} ft with {what}, every other surface free, "
                        f"gear {'down' if gear_down else 'up'}")
    x, worst = best
    balance(x)  # leaves sim at the trimmed state
    return _result_held(sim, float(x[0]), float(x[1]), surfaces_of(x), speedbrake_deg, gear_down, worst)
