"""The flight loop shared by every autopilot.

One flight is a function of (scenario, autopilot, seed): nothing global, so many
can run in parallel processes.

Per physics step k (rate ``scenario.sim.rate_hz``, default 120 Hz), in order:
  1. sensors: the vehicle state after step k-1 (truth by default; :class:`Sensors`
     is the place where noise and faults can be added), measured at the steps where
     guidance or the autopilot runs;
  2. guidance, at the steps it is due at its own rate (TAEM 2 Hz, approach/landing
     10 Hz; zero-order hold in between);
  3. autopilot, every ``ap_every`` steps (the physics rate's nearest whole divisor to
     its rate: 60 Hz at 120 Hz for both autopilots), then the allocator; the surface
     commands are written to JSBSim then, and held by it in between;
  4. gear command written when it changes; steady wind once, log-law shear when the
     height changes it, 1-cosine gusts every step while they can act, the imposed
     angle of attack at its start and end;
  5. the recorder: one row every ``record_every`` physics steps (default: every
     autopilot step), the state and commands of step k;
  6. JSBSim step k, then the state: the full state (``Simulation.read_state``) only at
     the steps that need it (autopilot, guidance or recording step next), otherwise
     just the height above the runway; and the events monitor at those steps and at
     every step at which ground contact is possible (the CG lower than the farthest
     contact point reaches, plus a margin), so touchdown and crash are found at their
     exact physics step; divergence at the full-state steps.
So a command computed at step k reaches JSBSim in step k, and guidance and autopilots see
the same states at the same steps whatever the recording rate. The run stops at
touchdown plus ``rollout_s``, on crash or divergence, or at ``t_max_s``.
"""

from __future__ import annotations

import math
import platform
import struct
import time
from dataclasses import dataclass

import numpy as np

from . import __version__
from .allocation import SURFACE_ORDER, NasaMixer
from .events import CRASHED, DIVERGED, GROUND_PROXIMITY_FT, LANDED, RUNNING, TIMEOUT, EventMonitor
from .results import RunResult
from .sim import InitialCondition, Simulation
from .state import GuidanceCommand, VehicleState

RAD2DEG = 180.0 / math.pi
CONTACT_MARGIN_FT = 5.0  # contact flags read below (farthest contact point from the CG + this)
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
    record_every: int | None = None  # one row every N physics steps; None: every autopilot step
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


def _next_due_step(needs_update, k0: int, dt_s: float, k_max: int) -> int:
    """The first physics step after ``k0`` at which ``needs_update(k dt_s)`` holds (``k_max + 1``
    if none up to ``k_max``). Between two guidance updates ``needs_update`` is monotone in time
    (a command is due once 1/rate has passed), so a doubling then a bisection finds the step in
    a few calls instead of one call per physics step. ``k dt_s`` is the simulation's own clock
    (:attr:`Simulation.t_s`), so the guidance sees the times it would have seen."""
    lo, span = k0, 1
    while True:
        hi = k0 + span
        if hi > k_max:
            hi = k_max + 1
            break
        if needs_update(hi * dt_s):
            break
        lo, span = hi, 2 * span
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if needs_update(mid * dt_s):
            hi = mid
        else:
            lo = mid
    return hi


def fly(scenario, autopilot, guidance=None, config: FlightConfig | None = None, streamer=None, progress=None,
        stream_every: int = 240) -> RunResult:
    """Fly ``scenario`` with ``autopilot``; returns the run result (never raises on a
    crash or divergence: the status says what happened and the data are kept).
    ``stream_every``: physics steps between two pushes to ``streamer``."""
    from .guidance import PHASE_NAMES, Guidance
    from .wind import WindField

    cfg = config or FlightConfig()
    ap_rate_req = cfg.autopilot_rate_hz or autopilot.rate_hz
    rec_cfg = cfg.record_every
    if rec_cfg is not None and (isinstance(rec_cfg, bool) or not isinstance(rec_cfg, int) or rec_cfg < 1):
        raise ValueError(f"FlightConfig.record_every = {rec_cfg!r} is out of range: a whole number >= 1, "
                         "or None for the autopilot's step")
    wall0 = time.perf_counter()
    sim = Simulation(runway=scenario.runway.id, rate_hz=scenario.sim.rate_hz)
    rwy_hdg = sim.runway.heading_true_deg
    ic = initial_condition(sim, scenario)
    truth = sim.initialize(ic)
    # Atmosphere: steady wind (+ shear) written when it changes, turbulence set once, seeded.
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
    dt_s = sim.dt_s
    # The autopilot runs every ap_every physics steps: its actual rate is rate / ap_every
    # (the nearest whole divisor of the physics rate to the requested one; recorded).
    ap_every = max(1, int(round(rate / ap_rate_req)))
    ap_dt = ap_every / rate
    rec_every = ap_every if rec_cfg is None else rec_cfg
    vcmd = autopilot.step(meas, gcmd, ap_dt)
    if conditioned:
        mixer.reset(list(ic.surfaces_deg.get(s, 0.0) for s in SURFACE_ORDER))
        mixer.set_dt(ap_dt)
        mixer.set_condition(meas.mach, meas.alpha_deg, meas.qbar_psf)
    alloc = mixer.allocate(vcmd.pitch_deg, vcmd.roll_deg, vcmd.yaw_deg, vcmd.speedbrake_deg)

    n_max = int(math.ceil(scenario.sim.t_max_s * rate)) + 1
    k_last = n_max - 1  # the last step the loop reaches (timeout)
    ctl_names = tuple(f"ctl_{n}" for n in autopilot.telemetry_names)
    names = STATE_COLUMNS + SURFACE_COLUMNS + ctl_names
    ncol = len(names)
    # The recorder: rows packed as doubles straight into an uninitialised buffer (pages become
    # resident only as rows are written), one row every rec_every physics steps.
    buf = np.empty((k_last // rec_every + 2, ncol))
    pack_row = struct.Struct(f"{ncol}d").pack_into
    buf_bytes = memoryview(buf).cast("B")
    row_bytes = 8 * ncol
    stream_rows = max(1, stream_every // rec_every)

    def push_rows(a: int, b: int) -> None:
        """Rows a..b-1 to the streamer: one 2-D block if it takes one, else a dict of columns."""
        if hasattr(streamer, "push_block"):
            streamer.push_block(buf[a:b], names)
        else:
            streamer.push({n: buf[a:b, j] for j, n in enumerate(names)})
    ctl_vals = [0.0] * len(ctl_names)
    events: list[dict] = []
    monitor = EventMonitor()
    phase_name = PHASE_NAMES
    last_phase = gcmd.phase
    events.append({"t_s": 0.0, "kind": "phase", "text": f"phase {phase_name[last_phase]}"})
    # Guidance is called at the steps it is due (zero-order hold in between).
    needs_update = getattr(guid, "needs_update", None)

    def next_guidance_step(k0: int) -> int:
        return k0 + 1 if needs_update is None else _next_due_step(needs_update, k0, dt_s, k_last)

    k_guid = 0 if needs_update is None else next_guidance_step(0)
    gear_down = gcmd.gear_down
    sim.set_gear(gear_down)
    shear = wind.shear is not None
    wind_ne = None  # written at step 0, then when it changes (log-law shear: with the height)
    if not shear:
        sim.set("wind_north", wn)
        sim.set("wind_east", we)
    live_gusts = list(gusts)
    gust_active_prev = {id(g): False for g in gusts}
    gust_written = None
    alpha_active = False
    alpha_imposed = 0.0
    # Ground contact can only happen with the CG within reach of a contact point; below this
    # height every physics step reads the contact flags (5 ft above the reach covers the one
    # step between JSBSim's ground reactions and its integration at any plausible sink rate).
    h_contact_ft = max(sim.contact_reach_ft + CONTACT_MARGIN_FT, GROUND_PROXIMITY_FT)
    no_contact = (False, False, False)
    # Between full reads the contact gate uses the geodetic height above the runway's elevation
    # (a plain read; JSBSim's height above the terrain queries the terrain, 5 times the cost):
    # it differs from h_agl by < 0.5 ft anywhere on the approach, 1e-4 ft near the runway, so 1 ft
    # of slack keeps the gate conservative.
    h_gate_sl_ft = h_contact_ft + 1.0 + sim.runway.elevation_ft
    # hot-path bindings
    sim_step, read_state, get_h, get_vt, contacts = sim.step, sim.read_state, sim.get_h_agl, sim.get_vt, sim.contacts
    get_h_sl = sim.get_h_sl
    update = monitor.update
    set_cmds = sim.set_surface_commands
    pos0, pos1, pos2, pos3, pos4, pos5, pos6 = sim.surface_position_getters
    wind_n, wind_e, wind_d = sim.total_wind_getters
    ap_step_fn, telemetry, allocate = autopilot.step, autopilot.telemetry, mixer.allocate
    measure = sensors.measure
    rollout_s = scenario.sim.rollout_s
    t_touchdown = None
    row = 0
    k = 0
    status = RUNNING
    cmds = alloc.commands_deg
    h = truth.h_rwy_ft
    vt = truth.vtas_fps
    tel_stale = True
    ap_now = rec_now = True  # step 0 is an autopilot and a recording step
    while True:
        t = k / rate
        if ap_now or k == k_guid:
            meas = measure(truth)
            # 1-2. guidance, when due (it holds its command in between)
            if k == k_guid:
                gcmd = guid.step(meas)
                k_guid = next_guidance_step(k)
                if gcmd.phase != last_phase:
                    events.append({"t_s": t, "kind": "phase", "text": f"phase {phase_name[gcmd.phase]}"})
                    last_phase = gcmd.phase
                if gcmd.gear_down != gear_down:
                    gear_down = gcmd.gear_down
                    sim.set_gear(gear_down)
            # 3. autopilot and allocator at their rate; the surface commands written then
            if ap_now:
                vcmd = ap_step_fn(meas, gcmd, ap_dt)
                if conditioned:
                    mixer.set_condition(meas.mach, meas.alpha_deg, meas.qbar_psf)
                alloc = allocate(vcmd.pitch_deg, vcmd.roll_deg, vcmd.yaw_deg, vcmd.speedbrake_deg)
                cmds = alloc.commands_deg
                set_cmds(cmds)
                tel_stale = True
        # 4. atmosphere to JSBSim, each value when it changes
        if shear:
            w = wind.wind_ned_fps(h)
            if w != wind_ne:
                wind_ne = w
                sim.set("wind_north", w[0])
                sim.set("wind_east", w[1])
        if live_gusts:
            gn = ge = gd = 0.0
            for g in live_gusts:
                a, b, c = g.step(t, h, vt)
                gn += a
                ge += b
                gd += c
                active = g.value_fps != 0.0
                if active != gust_active_prev[id(g)]:
                    events.append({"t_s": t, "kind": "gust_start" if active else "gust_end", "text": f"1-cosine gust {'start' if active else 'end'}"})
                    gust_active_prev[id(g)] = active
            gust = (gn, ge, gd)
            if gust != gust_written:
                gust_written = gust
                sim.set("gust_north", gn)
                sim.set("gust_east", ge)
                sim.set("gust_down", gd)
            # a gust over (triggered, past its duration) stays zero: no more steps for it
            live_gusts = [g for g in live_gusts if g.t_trigger_s is None or t - g.t_trigger_s <= g.duration_s]
        if alpha_events:
            now_active = False
            now_alpha = 0.0
            for ev in alpha_events:
                if ev.active(t):
                    now_active, now_alpha = True, ev.alpha_deg
            if now_active != alpha_active:
                alpha_active, alpha_imposed = now_active, now_alpha
                sim.set("alpha_imposed", alpha_imposed)
                sim.set("alpha_imposed_active", 1.0 if alpha_active else 0.0)
                events.append({"t_s": t, "kind": "gust_start" if alpha_active else "gust_end",
                               "text": f"imposed angle of attack {alpha_imposed:.0f} deg {'on' if alpha_active else 'off'}"})
        # 5. record (the state and commands of step k), physics, events
        if rec_now:
            if tel_stale:
                telemetry(ctl_vals)  # internals change only when the autopilot steps
                tel_stale = False
            s = truth
            cm = cmds
            pack_row(
                buf_bytes, row * row_bytes,
                t, gcmd.phase, s.x_rwy_ft, s.y_rwy_ft, s.h_rwy_ft, s.vx_rwy_fps, s.vy_rwy_fps,
                s.hdot_fps, s.keas_kt, s.vtas_fps, s.mach, s.qbar_psf, s.alpha_deg,
                s.beta_deg, s.phi_deg, s.theta_deg, s.psi_deg, s.psi_rwy_deg, s.gamma_deg,
                s.p_rps * RAD2DEG, s.q_rps * RAD2DEG, s.r_rps * RAD2DEG, s.nz_g, s.ny_g,
                gcmd.nz_cmd_g, gcmd.phi_cmd_deg, gcmd.r_cmd_dps, gcmd.speedbrake_cmd_deg,
                1.0 if gcmd.gear_down else 0.0, s.gear_pos_norm,
                vcmd.pitch_deg, vcmd.roll_deg, vcmd.yaw_deg, vcmd.speedbrake_deg,
                wind_n(), wind_e(), wind_d(), 1.0 if alpha_active else 0.0, alpha_imposed,
                cm[0], cm[1], cm[2], cm[3], cm[4], cm[5], cm[6], pos0(), pos1(), pos2(), pos3(), pos4(), pos5(), pos6(),
                *ctl_vals,
            )
            row += 1
            if streamer is not None and row % stream_rows == 0:
                push_rows(row - stream_rows, row)
        if k >= k_last:
            status = TIMEOUT
            break
        sim_step()
        k += 1
        # The full state when a consumer needs it at this step (autopilot, guidance, recorder);
        # otherwise only the height, and the contact flags once the CG is within their reach.
        ap_now = k % ap_every == 0
        rec_now = k % rec_every == 0
        if ap_now or rec_now or k == k_guid:
            read_state(truth)
            h = truth.h_rwy_ft
            vt = truth.vtas_fps
            status = update(truth, *(contacts() if h < h_contact_ft else no_contact))
        else:
            if shear or live_gusts:  # they are driven by the height (and the gusts' start by the airspeed)
                h = get_h()
                vt = get_vt()
            if get_h_sl() < h_gate_sl_ft:
                h = get_h()
                if h < h_contact_ft:
                    c = contacts()
                    if c[0] or c[1] or c[2] or h < GROUND_PROXIMITY_FT:
                        read_state(truth)
                        status = update(truth, *c)
        if progress is not None and k % 1200 == 0:
            progress(k / rate)
        if status != RUNNING:
            if status == LANDED and t_touchdown is None:
                t_touchdown = monitor.touchdown.t_s
                td = monitor.touchdown
                events.append({"t_s": t_touchdown, "kind": "touchdown",
                               "text": f"touchdown {td.sink_rate_fps:.2f} ft/s, {td.keas_kt:.1f} KEAS, x {td.x_rwy_ft:.0f} ft, y {td.y_rwy_ft:.1f} ft"})
            if status in (CRASHED, DIVERGED):
                break
            if t_touchdown is not None and sim.t_s - t_touchdown >= rollout_s:
                break
    if status == RUNNING:
        status = TIMEOUT
    # the final state
    del buf_bytes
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
            "record_rate_hz": rate / rec_every,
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
        tail = row % stream_rows
        if tail:
            push_rows(row - tail, row)
    return result
