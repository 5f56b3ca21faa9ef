"""The flight loop shared by every autopilot: a short schedule of parts.

One flight is a function of (scenario, autopilot, seed): nothing global, so many can run in
parallel processes.

The parts (:mod:`flightctl.flight.parts`), in the order they run within a physics step k (rate
``scenario.sim.rate_hz``, default 120 Hz), each only at the steps it is due:

  faults       the scenario's actuator faults and their detection, at their times (if any);
  (delays)     the command and measurement delay lines, if the scenario's sensors have delays;
  sensors      the measurement, at the steps guidance or the autopilot runs (truth by default);
  guidance     TAEM 2 Hz, approach/landing 10 Hz (zero-order hold between), the gear command;
  autopilot    every ``ap_every`` steps: the physics rate's nearest whole divisor to its rate
               (60 Hz at 120 Hz for both autopilots);
  allocator    with the autopilot: surface commands to JSBSim, which holds them in between;
  environment  the shear, gusts and imposed angle of attack, each written when it changes;
  recorder     one row every ``record_every`` steps (default: every autopilot step);
  streamer     the new rows to a live viewer (optional);
  progress     a progress callback (optional);

then JSBSim's step k, then the state: the whole state (``Simulation.read_state``) if a part that
reads it (sensors, recorder) is due at the next step, otherwise nothing, and the monitor
(touchdown, crash and divergence at their exact physics step; the end of the flight). So a command
computed at step k reaches JSBSim in step k, and guidance and autopilots see the same states at the
same steps whatever the recording rate. The run stops at touchdown plus ``rollout_s``, on crash or
divergence, or at ``t_max_s``.

A part declares its rate through the step it returns (the next step at which it is due) or the
parts it ``follows``; adding one means writing it and adding it to :func:`schedule`.
"""

from __future__ import annotations

import math
import platform
import time
from dataclasses import dataclass
from operator import itemgetter

import numpy as np

from flightctl import __version__
from flightctl.control.allocation import make_allocator
from flightctl.flight.events import TIMEOUT
from flightctl.flight.initial import apply_dispersions, check_initial_condition, initial_condition
from flightctl.flight.parts.autopilot import AllocatorPart, AutopilotPart
from flightctl.flight.parts.base import FlightContext
from flightctl.flight.parts.environment import EnvironmentPart
from flightctl.flight.parts.faults import FaultsPart
from flightctl.flight.parts.guidance import GuidancePart
from flightctl.flight.parts.monitor import MonitorPart
from flightctl.flight.parts.recorder import ProgressPart, RecorderPart, StreamerPart
from flightctl.flight.parts.sensors import sensor_parts
from flightctl.flight.results import RunResult
from flightctl.vehicle.sim import Simulation


@dataclass
class FlightConfig:
    autopilot_rate_hz: float | None = None  # None: the autopilot's own rate_hz
    record_every: int | None = None  # one row every N physics steps; None: every autopilot step
    allocator: str = "nasa"  # "nasa": TM-107580 mixer; "constrained": bounded least squares


def schedule(scenario, sim, autopilot, guidance, cfg: FlightConfig, ap_every: int, rec_every: int,
             streamer=None, stream_every: int = 240, progress=None) -> list:
    """The parts of one flight, in the order they run within a physics step."""
    from flightctl.guidance import PHASE_NAMES

    recorder = RecorderPart(autopilot, rec_every)
    parts = [
        *([FaultsPart(scenario.faults)] if scenario.faults else []),
        *sensor_parts(scenario, sim.rate_hz, ap_every),
        GuidancePart(guidance, PHASE_NAMES),
        AutopilotPart(autopilot, ap_every),
        AllocatorPart(make_allocator(cfg.allocator), ap_every),
        EnvironmentPart(scenario, sim),
        recorder,
    ]
    if streamer is not None:
        parts.append(StreamerPart(streamer, recorder, max(1, stream_every // rec_every)))
    if progress is not None:
        parts.append(ProgressPart(progress))
    return parts


def fly(scenario, autopilot, guidance=None, config: FlightConfig | None = None, streamer=None, progress=None,
        stream_every: int = 240) -> RunResult:
    """Fly ``scenario`` with ``autopilot``; returns the run result (never raises on a
    crash or divergence: the status says what happened and the data are kept). Its metrics are
    the analysis layer's (:func:`flightctl.analysis.metrics.attach_metrics`).
    ``stream_every``: physics steps between two pushes to ``streamer``."""
    from flightctl.guidance import PHASE_NAMES, Guidance
    from flightctl.guidance.autoland import PH_OGS

    cfg = config or FlightConfig()
    rec_cfg = cfg.record_every
    if rec_cfg is not None and (isinstance(rec_cfg, bool) or not isinstance(rec_cfg, int) or rec_cfg < 1):
        raise ValueError(f"FlightConfig.record_every = {rec_cfg!r} is out of range: a whole number >= 1, "
                         "or None for the autopilot's step")
    wall0 = time.perf_counter()
    sim = Simulation(runway=scenario.runway.id, rate_hz=scenario.sim.rate_hz)
    apply_dispersions(sim, scenario)  # the vehicle the scenario flies, before its trim
    ic = initial_condition(sim, scenario)
    truth = sim.initialize(ic)
    check_initial_condition(sim, scenario, ic, truth)  # an impossible start is refused, not flown
    rate = sim.rate_hz
    # The autopilot runs every ap_every physics steps: its actual rate is rate / ap_every
    # (the nearest whole divisor of the physics rate to the requested one; recorded).
    ap_every = max(1, int(round(rate / (cfg.autopilot_rate_hz or autopilot.rate_hz))))
    rec_every = ap_every if rec_cfg is None else rec_cfg
    k_last = int(math.ceil(scenario.sim.t_max_s * rate))  # the last step the loop reaches (timeout)
    guid = guidance if guidance is not None else Guidance()
    parts = schedule(scenario, sim, autopilot, guid, cfg, ap_every, rec_every, streamer, stream_every, progress)
    env = next(p for p in parts if p.name == "environment")
    recorder = next(p for p in parts if p.name == "recorder")
    env.prepare(truth.h_rwy_ft)  # the atmosphere before JSBSim's initial condition
    sim.run_ic()
    sim.read_state(truth)

    ctx = FlightContext(sim, scenario, truth, ic, k_last)
    monitor = MonitorPart()
    n = len(parts)
    index = {p.name: i for i, p in enumerate(parts)}
    nxt = [p.start(ctx) for p in parts]
    monitor.start(ctx)
    # followers are due with their leaders; itemgetter picks the leaders' (and the state readers')
    # next steps in one C call (this runs at every due step: keep it cheap)
    follow = [(i, itemgetter(*(index[f] for f in p.follows), index[p.follows[0]])) for i, p in enumerate(parts) if p.follows]
    truth_users = [i for i, p in enumerate(parts) if p.needs_truth]
    truth_next = itemgetter(*truth_users, truth_users[0])
    steps = [p.step for p in parts]

    def reschedule() -> tuple[int, int]:
        for i, leaders in follow:
            nxt[i] = min(leaders(nxt))
        return min(nxt), min(truth_next(nxt))

    k_next, k_truth = reschedule()
    sim_step, read_state, monitor_step = sim.step, sim.read_state, monitor.step
    k = 0
    while True:
        if k >= k_next:
            for i in range(n):
                if nxt[i] <= k:
                    nxt[i] = steps[i](k)
            k_next, k_truth = reschedule()
        if k >= k_last:
            timed_out = True
            break
        sim_step()
        k += 1
        fresh = k >= k_truth
        if fresh:
            read_state(truth)
        if monitor_step(k, fresh):
            timed_out = False
            break
    # t_max_s reached (also during a rollout: the flight did not finish)
    status = TIMEOUT if timed_out else monitor.status
    columns = recorder.columns()
    mon = monitor.monitor
    ctx.event(float(k / rate), "status", f"{status}{': ' + mon.reason if mon.reason else ''}")
    summary = {
        "status": status,
        "reason": mon.reason,
        "scenario": scenario.name,
        "controller": autopilot.name,
        "seed": scenario.seed,
        "touchdown": None,
        "events": ctx.events,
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
    if mon.touchdown is not None:
        summary["touchdown"] = mon.touchdown.as_dict()
    taem = getattr(guid, "taem", None)
    if taem is not None and getattr(taem, "side", 0):
        summary["hac"] = {"x_exit_ft": float(taem.x_exit), "rf_ft": float(taem.rf), "k_ftpdeg2": float(taem.k),
                          "side": int(taem.side)}
    al = getattr(guid, "al", None)
    if al is not None and getattr(guid, "phase", 0) >= PH_OGS:  # the approach the guidance flew
        summary["approach"] = {"gamma_ogs_deg": float(al.geom.gamma_ogs_deg),
                               "x_aim_ogs_ft": float(al.geom.x_aim_ogs_ft + al.dx_aim_ft),
                               "x_aim_igs_ft": float(al.geom.x_aim_igs_ft + al.dx_aim_ft),
                               "dx_aim_ft": float(al.dx_aim_ft), "dv_kt": float(al.dv_kt),
                               "energy_track_kept_ft": float(getattr(taem, "drtg_ft", 0.0) + getattr(taem, "drtg_e_ft", 0.0))}
    result = RunResult(columns=columns, summary=summary, phase_names=list(PHASE_NAMES))
    for p in parts:
        if hasattr(p, "finish"):
            p.finish()
    return result
