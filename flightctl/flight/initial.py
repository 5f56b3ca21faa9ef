"""The scenario's initial state at the TAEM interface, pitch-trimmed, as a JSBSim initial condition,
and the physical checks that refuse an impossible one before it flies."""

from __future__ import annotations

import math

from flightctl.control.allocation import BODY_FLAP_PITCH_GAIN
from flightctl.control.allocation.mixer import NasaMixer
from flightctl.vehicle.sim import InitialCondition, Simulation
from flightctl.vehicle.surfaces import SURFACE_ORDER


def apply_dispersions(sim: Simulation, scenario) -> None:
    """The scenario's [vehicle] and [aero] dispersions written into JSBSim (before the trim, so the
    flight starts trimmed on the dispersed vehicle); neutral values leave the vehicle as loaded."""
    v, a = scenario.vehicle, scenario.aero
    sim.set_mass_dispersion(v.mass_scale, v.cg_x_shift_in, v.cg_z_shift_in, v.inertia_scale)
    sim.set_aero_uncertainty(a.scale, a.bias, a.effectiveness_scale)


def initial_condition(sim: Simulation, scenario) -> InitialCondition:
    """The scenario's initial state, pitch-trimmed: alpha and the virtual elevator with zero
    pitching moment about the CG that come closest to the 1-g-equivalent lift (W cos gamma).
    The moment residual is weighted 1000 times the lift's, so where the surfaces cannot hold
    that lift (supersonic at the TAEM interface: about 6 deg of alpha at Mach 2.2 with the
    elevator at -30 deg) the flight starts pitch-trimmed and short of lift, instead of at an
    alpha it cannot hold."""
    from scipy.optimize import least_squares

    ini = scenario.initial
    mixer = NasaMixer(BODY_FLAP_PITCH_GAIN)

    def make(alpha: float, de: float) -> InitialCondition:
        return InitialCondition(
            x_rwy_ft=ini.x_rwy_ft, y_rwy_ft=ini.y_rwy_ft, h_rwy_ft=ini.h_rwy_ft, psi_rwy_deg=ini.psi_rwy_deg,
            gamma_deg=ini.gamma_deg, mach=ini.mach, keas_kt=ini.keas_kt, alpha_deg=alpha, phi_deg=ini.phi_deg,
            surfaces_deg=dict(zip(SURFACE_ORDER, mixer.allocate(de, 0.0, 0.0, 0.0).commands_deg)),
        )

    def res(x):
        sim.initialize(make(float(x[0]), float(x[1])))
        w = sim.get("mass") * sim.get("gravity")
        qs = sim.get("qbar_area")
        return [(sim.get("CL") * qs - w * math.cos(math.radians(ini.gamma_deg))) / w,
                1000.0 * sim.get("m_aero") / (qs * sim["metrics/cbarw-ft"])]

    sol = least_squares(res, x0=[8.0, 0.0], bounds=([-2.0, -30.0], [25.0, 30.0]), xtol=1e-10, ftol=1e-10)
    ic = make(float(sol.x[0]), float(sol.x[1]))
    ic.trim_virtual_deg = (float(sol.x[1]), 0.0, 0.0)  # (pitch, roll, yaw) virtual deflections
    return ic


# The physical checks of an initial condition (docs/scenarios.md, "Initial condition"): NASA's
# aerodynamic data (TM-107580) cover Mach 0.3 to 4.0 (and alpha -2 to 30 deg, inside which the trim
# above searches); a scenario starts between 150 and 450 KEAS (the schema's keas_kt range) whichever
# of Mach or KEAS it gives; JSBSim must start from the state asked for; the trim must zero the
# pitching moment; and the state must be inside the events monitor's envelope at t = 0.
MACH_RANGE = (0.3, 4.0)
REALISED_TOL_DEG = 0.5  # alpha, gamma, phi as JSBSim starts them versus as asked for
REALISED_TOL_SPEED = 0.005  # relative, the speed given (Mach or KEAS)
CM_TRIM_TOL = 1e-3  # pitching moment about the CG / (qbar S cbar) left by the trim


class InitialConditionError(ValueError):
    """The scenario's initial condition is impossible for this vehicle; one line with the reason."""


def check_initial_condition(sim: Simulation, scenario, ic: InitialCondition, state) -> None:
    """Refuse (:class:`InitialConditionError`) an initial condition that is outside NASA's data,
    outside the scenario speeds, not what JSBSim starts from, not pitch-trimmed or outside the
    events monitor's envelope. ``state`` is the vehicle state :meth:`Simulation.initialize` returned
    for ``ic``; nothing of the simulation is changed (flights stay as they were)."""
    from flightctl.flight.events import RUNNING, EventMonitor
    from flightctl.flight.scenario import INITIAL_SCHEMA

    ini = scenario.initial
    label = f"{scenario.source or scenario.name}{' --set' if scenario.overrides else ''}"
    given = f"initial.mach = {ini.mach!r}" if ini.mach is not None else f"initial.keas_kt = {ini.keas_kt!r}"
    at = f"{given} at initial.h_rwy_ft = {ini.h_rwy_ft!r}"

    def refuse(text: str):
        raise InitialConditionError(f"{label}: {text}")

    speed_ok = (abs(state.mach - ini.mach) <= REALISED_TOL_SPEED * ini.mach if ini.mach is not None
                else abs(state.keas_kt - ini.keas_kt) <= REALISED_TOL_SPEED * ini.keas_kt)
    off = [(name, got, want) for name, got, want in (("gamma", state.gamma_deg, ini.gamma_deg),
                                                     ("phi", state.phi_deg, ini.phi_deg),
                                                     ("alpha", state.alpha_deg, ic.alpha_deg))
           if not abs(got - want) <= REALISED_TOL_DEG]
    if off or not speed_ok:
        what = ", ".join(f"{n} {g:.1f} deg instead of {w:.1f}" for n, g, w in off)
        if not speed_ok:
            what = ", ".join(filter(None, [what, f"Mach {state.mach:.2f} ({state.keas_kt:.0f} KEAS) for {given}"]))
        refuse(f"initial.phi_deg = {ini.phi_deg!r} with initial.gamma_deg = {ini.gamma_deg!r}: JSBSim cannot start "
               f"from this state ({what}; the trimmed alpha is {ic.alpha_deg:.1f} deg); near 90 deg of bank the "
               "attitude that gives this flight path is singular")
    lo, hi = MACH_RANGE
    if not lo * (1 - 1e-9) <= state.mach <= hi * (1 + 1e-9):
        refuse(f"{at} is Mach {state.mach:.2f}, outside NASA's aerodynamic data (Mach {lo} to {hi})")
    k = INITIAL_SCHEMA["keas_kt"]
    if not k.lo * (1 - 1e-9) <= state.keas_kt <= k.hi * (1 + 1e-9):
        refuse(f"{at} is {state.keas_kt:.0f} KEAS, outside the speeds a scenario starts at "
               f"({k.lo:g} to {k.hi:g} KEAS)")
    cm = sim.get("m_aero") / (sim.get("qbar_area") * sim["metrics/cbarw-ft"])
    if not abs(cm) <= CM_TRIM_TOL:
        refuse(f"{at}: the surfaces cannot trim the pitching moment (Cm about the CG {cm:+.4f} left by the trim)")
    monitor = EventMonitor()
    status = monitor.update(state, *sim.contacts())
    if status != RUNNING:
        refuse(f"{at}: the flight would end at t = 0 ({status}: {monitor.reason})")


def preflight(scenario) -> None:
    """The initial condition of ``scenario`` set up and checked (:func:`check_initial_condition`) in
    a simulation of its own, before anything flies; raises :class:`InitialConditionError`."""
    from flightctl.vehicle.sim import SimulationError

    sim = Simulation(runway=scenario.runway.id, rate_hz=scenario.sim.rate_hz)
    try:
        ic = initial_condition(sim, scenario)
        state = sim.initialize(ic)
    except SimulationError as exc:
        raise InitialConditionError(f"{scenario.source or scenario.name}: initial condition: {exc}") from None
    check_initial_condition(sim, scenario, ic, state)
