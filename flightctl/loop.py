"""The flight loop shared by every autopilot.

One flight is a function of (scenario, autopilot, seed): nothing global, so many
can run in parallel processes.

Per physics step k (rate ``scenario.sim.rate_hz``, default 120 Hz), in order:
  1. sensors: the vehicle state after step k-1 (truth by default; :class:`Sensors`
     is the place where noise and faults can be added);
  2. guidance, when due at its own rate (TAEM 2 Hz, approach/landing 10 Hz;
     zero-order hold in between);
  3. autopilot, when due at its rate (50 Hz), then the allocator;
  4. surface and gear commands written to JSBSim, winds and gusts driven;
  5. JSBSim step k; the events monitor; the recorder (one row per physics step).
So a command computed at step k reaches JSBSim in step k. The run stops at
touchdown plus ``rollout_s``, on crash or divergence, or at ``t_max_s``.
"""

from __future__ import annotations

import math
import platform
import time
from dataclasses import dataclass

import numpy as np

from . import __version__
from .allocation import SURFACE_ORDER, NasaMixer
from .events import CRASHED, DIVERGED, LANDED, RUNNING, TIMEOUT, EventMonitor
from .results import RunResult
from .sim import InitialCondition, Simulation
from .state import GuidanceCommand, VehicleState

RAD2DEG = 180.0 / math.pi
BODY_FLAP_PITCH_GAIN = 1.0  # NASA TM-107580 as transcribed (see flightctl.allocation.NasaMixer)

STATE_COLUMNS = (
    "t_s", "phase", "x_rwy_ft", "y_rwy_ft", "h_rwy_ft", "vx_rwy_fps", "vy_rwy_fps", "hdot_fps",
    "keas_kt", "vtas_fps", "mach", "qbar_psf", "alpha_deg", "beta_deg", "phi_deg", "theta_deg",
    "psi_deg", "psi_rwy_deg", "gamma_deg", "p_dps", "q_dps", "r_dps", "nz_g", "ny_g",
    "nz_cmd_g", "phi_cmd_deg", "r_cmd_dps", "speedbrake_cmd_deg", "gear_cmd_norm", "gear_pos_norm",
    "v_pitch_deg", "v_roll_deg", "v_yaw_deg", "v_speedbrake_deg",
    "wind_north_fps", "wind_east_fps", "wind_down_fps", "alpha_imposed_active", "alpha_imposed_deg",
)
SURFACE_COLUMNS = tuple(f"{s}_cmd_deg" for s in SURFACE_ORDER) + tuple(f"{s}_pos_deg" for s in SURFACE_ORDER)


class Sensors:
    """Truth sensors: the measured state is the true state itself (no copy; guidance and
    autopilots treat it as read-only). A noisy or faulty sensor model subclasses this and
    returns its own VehicleState from ``measure``."""

    def measure(self, truth: VehicleState) -> VehicleState:
        return truth


@dataclass
class FlightConfig:
    autopilot_rate_hz: float | None = None  # None: the autopilot's own rate_hz
    record_every: int = 1  # record one row every N physics steps
    allocator: str = "nasa"  # "nasa": TM-107580 mixer; "constrained": bounded least squares


def make_allocator(name: str):
    if name == "nasa":
        return NasaMixer(BODY_FLAP_PITCH_GAIN)
    if name == "constrained":
        from .allocation_ls import ConstrainedAllocator

        return ConstrainedAllocator()
    raise ValueError(f"allocator = {name!r}; allowed: nasa, constrained")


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


def fly(scenario, autopilot, guidance=None, config: FlightConfig | None = None, streamer=None, progress=None,
        stream_every: int = 240) -> RunResult:
    """Fly ``scenario`` with ``autopilot``; returns the run result (never raises on a
    crash or divergence: the status says what happened and the data are kept)."""
    from .guidance import PHASE_NAMES, Guidance
    from .wind import WindField

    cfg = config or FlightConfig()
    ap_rate_req = cfg.autopilot_rate_hz or autopilot.rate_hz
    wall0 = time.perf_counter()
    sim = Simulation(runway=scenario.runway.id, rate_hz=scenario.sim.rate_hz)
    rwy_hdg = sim.runway.heading_true_deg
    ic = initial_condition(sim, scenario)
    truth = sim.initialize(ic)
    # Atmosphere: steady wind (+ shear) each step, turbulence set once, seeded.
    wind = WindField.from_spec(scenario.wind, rwy_hdg)
    for prop, value in scenario.wind.turbulence_properties().items():
        sim[prop] = value
    sim.set("randomseed", float(scenario.seed))
    gusts = [ev.make_gust(rwy_hdg) for ev in scenario.events if ev.kind == "cosine"]
    alpha_events = [ev for ev in scenario.events if ev.kind == "alpha_imposed"]
    wn, we = wind.wind_ned_fps(truth.h_rwy_ft)
    sim.set("wind_north", wn)
    sim.set("wind_east", we)
    sim.run_ic()
    sim.read_state(truth)

    sensors = Sensors()
    guid = guidance if guidance is not None else Guidance()
    meas = sensors.measure(truth)
    guid.reset(meas)
    gcmd: GuidanceCommand = guid.step(meas)
    # Bumpless start: the autopilot learns the trim deflections the flight starts with.
    if hasattr(autopilot, "trim_virtual_deg"):
        autopilot.trim_virtual_deg = ic.trim_virtual_deg
    autopilot.reset(meas, gcmd)
    mixer = make_allocator(cfg.allocator)
    conditioned = hasattr(mixer, "set_condition")
    rate = sim.rate_hz
    # The autopilot runs every ap_every physics steps: its actual rate is rate / ap_every
    # (the nearest whole divisor of the physics rate to the requested one; recorded).
    ap_every = max(1, int(round(rate / ap_rate_req)))
    ap_dt = ap_every / rate
    vcmd = autopilot.step(meas, gcmd, ap_dt)
    if conditioned:
        mixer.reset(list(ic.surfaces_deg.get(s, 0.0) for s in SURFACE_ORDER))
        mixer.set_dt(ap_dt)
        mixer.set_condition(meas.mach, meas.alpha_deg, meas.qbar_psf)
    alloc = mixer.allocate(vcmd.pitch_deg, vcmd.roll_deg, vcmd.yaw_deg, vcmd.speedbrake_deg)

    n_max = int(math.ceil(scenario.sim.t_max_s * rate)) + 1
    ctl_names = tuple(f"ctl_{n}" for n in autopilot.telemetry_names)
    names = STATE_COLUMNS + SURFACE_COLUMNS + ctl_names
    n_rows = n_max // cfg.record_every + 2
    buf = np.full((n_rows, len(names)), np.nan)
    ctl_vals = [0.0] * len(ctl_names)
    events: list[dict] = []
    monitor = EventMonitor()
    last_phase = -1
    alpha_active_prev = False
    gust_active_prev = [False] * len(gusts)
    t_touchdown = None
    row = 0
    k = 0
    status = RUNNING
    cmds = alloc.commands_deg
    while True:
        t = k / rate
        # 1-2. sensors and guidance (the guidance holds its command between its updates)
        meas = sensors.measure(truth)
        gcmd = guid.step(meas)
        if gcmd.phase != last_phase:
            events.append({"t_s": t, "kind": "phase", "text": f"phase {PHASE_NAMES[gcmd.phase]}"})
            last_phase = gcmd.phase
        # 3. autopilot and allocator at their rate
        if k % ap_every == 0:
            vcmd = autopilot.step(meas, gcmd, ap_dt)
            if conditioned:
                mixer.set_condition(meas.mach, meas.alpha_deg, meas.qbar_psf)
            alloc = mixer.allocate(vcmd.pitch_deg, vcmd.roll_deg, vcmd.yaw_deg, vcmd.speedbrake_deg)
            cmds = alloc.commands_deg
            autopilot.telemetry(ctl_vals)  # internals change only when the autopilot steps
        # 4. commands and atmosphere to JSBSim
        sim.set_surface_commands(cmds)
        sim.set_gear(gcmd.gear_down)
        wn, we = wind.wind_ned_fps(truth.h_rwy_ft)
        sim.set("wind_north", wn)
        sim.set("wind_east", we)
        gn = ge = gd = 0.0
        for i, g in enumerate(gusts):
            a, b, c = g.step(t, truth.h_rwy_ft, truth.vtas_fps)
            gn += a
            ge += b
            gd += c
            active = g.value_fps != 0.0
            if active != gust_active_prev[i]:
                events.append({"t_s": t, "kind": "gust_start" if active else "gust_end", "text": f"1-cosine gust {'start' if active else 'end'}"})
                gust_active_prev[i] = active
        if gusts:
            sim.set("gust_north", gn)
            sim.set("gust_east", ge)
            sim.set("gust_down", gd)
        alpha_active = False
        alpha_imposed = 0.0
        for ev in alpha_events:
            if ev.active(t):
                alpha_active, alpha_imposed = True, ev.alpha_deg
        if alpha_active != alpha_active_prev:
            sim.set("alpha_imposed", alpha_imposed)
            sim.set("alpha_imposed_active", 1.0 if alpha_active else 0.0)
            events.append({"t_s": t, "kind": "gust_start" if alpha_active else "gust_end",
                           "text": f"imposed angle of attack {alpha_imposed:.0f} deg {'on' if alpha_active else 'off'}"})
            alpha_active_prev = alpha_active
        # 5. physics, events, record
        if k % cfg.record_every == 0:
            pos = sim.surface_positions()
            buf[row] = (
                t, gcmd.phase, truth.x_rwy_ft, truth.y_rwy_ft, truth.h_rwy_ft, truth.vx_rwy_fps, truth.vy_rwy_fps,
                truth.hdot_fps, truth.keas_kt, truth.vtas_fps, truth.mach, truth.qbar_psf, truth.alpha_deg,
                truth.beta_deg, truth.phi_deg, truth.theta_deg, truth.psi_deg, truth.psi_rwy_deg, truth.gamma_deg,
                truth.p_rps * RAD2DEG, truth.q_rps * RAD2DEG, truth.r_rps * RAD2DEG, truth.nz_g, truth.ny_g,
                gcmd.nz_cmd_g, gcmd.phi_cmd_deg, gcmd.r_cmd_dps, gcmd.speedbrake_cmd_deg,
                1.0 if gcmd.gear_down else 0.0, truth.gear_pos_norm,
                vcmd.pitch_deg, vcmd.roll_deg, vcmd.yaw_deg, vcmd.speedbrake_deg,
                sim.get("total_wind_north"), sim.get("total_wind_east"), sim.get("total_wind_down"),
                1.0 if alpha_active else 0.0, alpha_imposed, *cmds, *pos, *ctl_vals,
            )
            row += 1
            if streamer is not None and row % stream_every == 0:
                streamer.push({n: buf[row - stream_every:row, j] for j, n in enumerate(names)})
        if k >= n_max - 1:
            status = TIMEOUT
            break
        sim.step()
        k += 1
        sim.read_state(truth)
        status = monitor.update(truth, *sim.contacts())
        if progress is not None and k % 1200 == 0:
            progress(k / rate)
        if status == LANDED and t_touchdown is None:
            t_touchdown = truth.t_s
            td = monitor.touchdown
            events.append({"t_s": t_touchdown, "kind": "touchdown",
                           "text": f"touchdown {td.sink_rate_fps:.2f} ft/s, {td.keas_kt:.1f} KEAS, x {td.x_rwy_ft:.0f} ft, y {td.y_rwy_ft:.1f} ft"})
        if status in (CRASHED, DIVERGED):
            break
        if t_touchdown is not None and truth.t_s - t_touchdown >= scenario.sim.rollout_s:
            break
    if status == RUNNING:
        status = TIMEOUT
    # the final state
    buf = buf[:row]
    columns = {n: buf[:, j].copy() for j, n in enumerate(names)}
    events.append({"t_s": float(k / rate), "kind": "status", "text": f"{status}{': ' + monitor.reason if monitor.reason else ''}"})
    from .metrics import run_metrics

    summary = {
        "status": status,
        "reason": monitor.reason,
        "scenario": scenario.name,
        "controller": autopilot.name,
        "seed": scenario.seed,
        "touchdown": None,
        "events": events,
        "metadata": {
            "scenario": scenario.to_dict(),
            "controller": autopilot.name,
            "seed": scenario.seed,
            "physics_rate_hz": rate,
            "autopilot_rate_hz": rate / ap_every,
            "allocator": cfg.allocator,
            "guidance_rates_hz": {"taem": getattr(guid, "taem_rate_hz", None), "approach_landing": getattr(guid, "al_rate_hz", None)},
            "flightctl": __version__,
            "jsbsim": sim.fdm.get_version(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "wall_time_s": time.perf_counter() - wall0,
            "physics_steps": k,
        },
    }
    if monitor.touchdown is not None:
        summary["touchdown"] = monitor.touchdown.as_dict()
    taem = getattr(guid, "taem", None)
    if taem is not None and getattr(taem, "side", 0):
        summary["hac"] = {"x_exit_ft": float(taem.x_exit), "rf_ft": float(taem.rf), "k_ftpdeg2": float(taem.k),
                          "side": int(taem.side)}
    result = RunResult(columns=columns, summary=summary, phase_names=list(PHASE_NAMES))
    try:
        summary["metrics"] = run_metrics(result)
    except Exception as exc:  # metrics must never lose a flight
        summary["metrics"] = {"error": str(exc)}
    if streamer is not None:
        tail = row % stream_every
        if tail:
            streamer.push({n: buf[row - tail:row, j] for j, n in enumerate(names)})
    return result
