"""``flightctl bench``: what a closed-loop flight costs, as ratios to bare JSBSim.

Measured on the same flight (default: the nominal scenario), each case in a fresh
process so that peak memory is per flight and caches do not carry over:

  engine    JSBSim's own cost for this vehicle: the HL-20's mass, gear and flight controls with
            one trivial aerodynamic function (a constant lift equal to the weight, so it stays
            aloft), stepped with the floor's replayed commands; no aircraft file can beat it;
  floor     bare JSBSim stepping of the HL-20 along the flight: the recorded surface and
            gear positions are replayed as commands, no guidance, control or recording;
  pid       the PID flight through the real loop;
  smc       the SMC/SMDO flight through the real loop;
  smc+rrd   the SMC/SMDO flight streaming to a Rerun file sink.

Each case runs ``repeat`` times (default 5), the cases interleaved; medians are quoted. Reported
per case: microseconds per physics step of wall time (and every run's, ``us_per_step_runs``) and of
process CPU time (all threads: the Rerun SDK encodes and writes on its own threads; ``cpu_*``),
real-time factor (simulated seconds per wall second), the ratios of the per-step cost to the floor
and to the engine (``ratio_to_floor``, ``ratio_to_engine``: the medians of the per-repetition ratios;
each repetition flies the cases back to back, so a slow drift of a shared machine cancels in each
pair), and the peak resident memory of the process; with the machine's load average before and
after (``loadavg``: on a shared machine single runs of the same flight differ by 10-20 %).

Every case runs in a child process; the parent waits for its result while checking that the child
is alive (a child that dies is reported as that case's error, never a hang) and prints its progress
on stderr.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue as queue_mod
import resource
import statistics
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

from flightctl.control import make_autopilot


def _scenario(name: str, seconds: float | None, overrides: list[str]):
    from flightctl.core.runway import RUNWAYS
    from flightctl.flight.scenario import apply_overrides, load_scenario

    sc = load_scenario(name, known_runways=RUNWAYS)
    sets = list(overrides)
    if seconds is not None:
        sets.append(f"sim.t_max_s={seconds}")
    return apply_overrides(sc, sets, known_runways=RUNWAYS) if sets else sc


CASES = ("engine", "floor", "pid", "smc", "smc+rrd")
TARGETS = {"floor_to_engine_max": 1.6, "pid_to_engine_max": 2.0, "smc_to_engine_max": 2.4,
           "rerun_overhead_max": 0.10, "peak_rss_mb_max": 300.0}
CHILD_POLL_S = 1.0  # how often the parent checks that a silent child is still alive


def engine_aircraft(out_dir: str | os.PathLike) -> Path:
    """The ``engine`` vehicle: the packaged HL-20 definition (mass, gear, flight controls) with its
    aerodynamics replaced by one trivial function, a constant lift equal to the weight (so the
    replayed flight stays aloft and the ground reactions stay idle, as in the floor's flight).
    Written as ``out_dir/hl20/hl20.xml``; returns ``out_dir`` (an aircraft directory)."""
    from flightctl.core.resources import aircraft_dir

    root = ET.parse(aircraft_dir() / "hl20" / "hl20.xml").getroot()
    weight_lb = root.find("mass_balance/emptywt").text
    aero = root.find("aerodynamics")
    aero.clear()
    axis = ET.SubElement(aero, "axis", name="LIFT")
    fn = ET.SubElement(axis, "function", name="aero/engine/lift-lbs")
    ET.SubElement(fn, "value").text = weight_lb
    out = Path(out_dir)
    (out / "hl20").mkdir(parents=True, exist_ok=True)
    ET.ElementTree(root).write(out / "hl20" / "hl20.xml", xml_declaration=True)
    return out


def _case(kind: str, scenario_name: str, seconds, overrides, controller_for_floor: str, queue) -> None:
    """Runs in a child process; puts a dict on the queue."""
    try:
        import scipy.optimize  # noqa: F401  (one-time imports are not part of a flight's cost)

        from flightctl.flight.loop import FlightConfig, fly

        sc = _scenario(scenario_name, seconds, overrides)
        if kind in ("engine", "floor"):
            import numpy as np

            from flightctl.flight.initial import apply_dispersions, initial_condition
            from flightctl.vehicle.sim import SURFACES, Simulation

            # the reference flight recorded at every physics step, so each step replays its surfaces
            ref = fly(sc, make_autopilot(controller_for_floor), config=FlightConfig(record_every=1))
            pos = np.stack([ref[f"{s}_pos_deg"] for s in SURFACES], axis=1).tolist()
            gear = (ref["gear_cmd_norm"] > 0.5).tolist()
            sim = Simulation(runway=sc.runway.id, rate_hz=sc.sim.rate_hz)
            apply_dispersions(sim, sc)
            ic = initial_condition(sim, sc)  # trimmed on the HL-20's aerodynamics, for both cases
            if kind == "engine":
                sim = Simulation(runway=sc.runway.id, rate_hz=sc.sim.rate_hz,
                                 aircraft_dir=engine_aircraft(tempfile.mkdtemp(prefix="flightctl-engine-")))
                apply_dispersions(sim, sc)
            sim.initialize(ic)
            n = len(pos) - 1
            c0 = time.process_time()
            t0 = time.perf_counter()
            set_cmds, set_gear, step = sim.set_surface_commands, sim.set_gear, sim.step
            for k in range(n):
                set_cmds(pos[k])
                set_gear(gear[k])
                step()
            wall = time.perf_counter() - t0
            cpu = time.process_time() - c0
            steps = n
        else:
            rrd = None
            streamer = None
            if kind == "smc+rrd":
                from flightctl.core.runway import get_runway
                from flightctl.guidance import PHASE_NAMES
                from flightctl.viz import rerun as viz_rerun

                viz_rerun.load_sdk()  # the SDK's one-time import, ~0.5 s, is not streaming cost
                rrd = os.path.join(tempfile.mkdtemp(prefix="flightctl-bench-"), "bench.rrd")
            ap = make_autopilot("pid" if kind == "pid" else "smc")
            c0 = time.process_time()
            t0 = time.perf_counter()
            if rrd is not None:
                streamer = viz_rerun.LiveStreamer("save", rrd, name="smc", phase_names=PHASE_NAMES,
                                                  runway=get_runway(sc.runway.id))
            res = fly(sc, ap, streamer=streamer)
            if streamer is not None:
                streamer.close(res)
            wall = time.perf_counter() - t0
            cpu = time.process_time() - c0  # every thread of the process (the SDK encodes on its own)
            steps = int(res.summary["metadata"]["physics_steps"])
        queue.put({"kind": kind, "wall_s": wall, "cpu_s": cpu, "steps": steps, "rate_hz": sc.sim.rate_hz,
                   "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0})
    except Exception as exc:  # reported, never hidden
        queue.put({"kind": kind, "error": f"{type(exc).__name__}: {exc}"})


def _run_child(ctx, kind: str, args: tuple, poll_s: float = CHILD_POLL_S, target=None) -> dict:
    """One case in a child process: its result, or an error if the child dies without one."""
    q = ctx.Queue()
    p = ctx.Process(target=target or _case, args=(kind, *args, q))
    p.start()
    try:
        while True:
            try:
                out = q.get(timeout=poll_s)
                break
            except queue_mod.Empty:
                if not p.is_alive():
                    try:  # the result may have arrived just before the child exited
                        out = q.get(timeout=poll_s)
                    except queue_mod.Empty:
                        out = {"kind": kind, "error": f"the child process died (exit code {p.exitcode}) without a result"}
                    break
    finally:
        p.join(timeout=30.0)
        if p.is_alive():
            p.kill()
            p.join()
    return out


def run_bench(scenario: str = "nominal", seconds: float | None = None, repeat: int = 5,
              cases=CASES, overrides=(), floor_controller: str = "smc", progress=None) -> dict:
    """``progress``: a callable taking one progress line (default None: print it on stderr; False: none)."""
    if not 1 <= repeat <= 50:
        raise ValueError(f"--repeat = {repeat} is out of range [1, 50]")
    unknown = [c for c in cases if c not in CASES]
    if unknown or not cases:
        raise ValueError(f"--cases = {','.join(cases)}: unknown case {', '.join(unknown) or '(none given)'} "
                         f"(allowed: {', '.join(CASES)})")
    if progress is None:
        def progress(line: str) -> None:
            print(line, file=sys.stderr, flush=True)
    ctx = mp.get_context("spawn")
    load_before = os.getloadavg()
    results: dict[str, list[dict]] = {c: [] for c in cases}
    total, done, t0 = repeat * len(cases), 0, time.perf_counter()
    for rep in range(repeat):
        for kind in cases:  # interleaved so the ratios hold on a noisy machine
            out = _run_child(ctx, kind, (scenario, seconds, list(overrides), floor_controller))
            results[kind].append(out)
            done += 1
            if progress:
                took = time.perf_counter() - t0
                what = (f"error: {out['error']}" if "error" in out
                        else f"{out['wall_s'] / out['steps'] * 1e6:.1f} us/step")
                progress(f"bench {done}/{total}: repetition {rep + 1}/{repeat} {kind}: {what} "
                         f"({took:.0f} s, about {took / done * (total - done):.0f} s left)")
    summary = {"scenario": scenario, "repeat": repeat, "cases": {},
               "loadavg": {"before": list(load_before), "after": list(os.getloadavg())}}
    for kind in cases:
        runs = results[kind]
        errors = [r["error"] for r in runs if "error" in r]
        if errors:
            summary["cases"][kind] = {"error": errors[0]}
            continue
        us_runs = [r["wall_s"] / r["steps"] * 1e6 for r in runs]
        cpu_runs = [r["cpu_s"] / r["steps"] * 1e6 for r in runs]
        summary["cases"][kind] = {
            "us_per_step": statistics.median(us_runs),
            "cpu_us_per_step": statistics.median(cpu_runs),
            "real_time_factor": statistics.median(r["steps"] / r["rate_hz"] / r["wall_s"] for r in runs),
            "peak_rss_mb": max(r["peak_rss_mb"] for r in runs),
            "steps": runs[0]["steps"], "wall_s_median": statistics.median(r["wall_s"] for r in runs),
            "us_per_step_runs": us_runs, "cpu_us_per_step_runs": cpu_runs}

    def paired(num: str, den: str, key: str) -> float | None:
        """Median over the repetitions of the ratio of two cases flown back to back in the same
        repetition: slow drifts of a shared machine cancel in each pair."""
        a, b = summary["cases"].get(num, {}), summary["cases"].get(den, {})
        if key not in a or key not in b:
            return None
        return statistics.median(x / y for x, y in zip(a[key], b[key]))

    for kind, c in summary["cases"].items():
        for ref in ("floor", "engine"):
            if "us_per_step" in c and "us_per_step" in summary["cases"].get(ref, {}):
                c[f"ratio_to_{ref}"] = paired(kind, ref, "us_per_step_runs")
                c[f"cpu_ratio_to_{ref}"] = paired(kind, ref, "cpu_us_per_step_runs")
    wall_ov = paired("smc+rrd", "smc", "us_per_step_runs")
    if wall_ov is not None:
        summary["rerun_overhead"] = wall_ov - 1.0
        summary["rerun_overhead_cpu"] = paired("smc+rrd", "smc", "cpu_us_per_step_runs") - 1.0
    summary["targets"] = dict(TARGETS)
    return summary


def format_bench(summary: dict) -> str:
    lines = [f"flightctl bench: {summary['scenario']}, median of {summary['repeat']} (ratios: median of the "
             "per-repetition ratios; cpu: process CPU time, all threads)",
             f"{'case':<9} {'us/step':>9} {'RT factor':>10} {'x engine':>9} {'x floor':>8} {'cpu us':>8} "
             f"{'cpu x eng':>9} {'peak MB':>8} {'steps':>7}"]

    def r(x) -> str:
        return f"{x:.2f}" if x else "-"

    for kind, c in summary["cases"].items():
        if "error" in c:
            lines.append(f"{kind:<9} error: {c['error']}")
            continue
        lines.append(f"{kind:<9} {c['us_per_step']:9.1f} {c['real_time_factor']:10.0f} "
                     f"{r(c.get('ratio_to_engine')):>9} {r(c.get('ratio_to_floor')):>8} {c['cpu_us_per_step']:8.1f} "
                     f"{r(c.get('cpu_ratio_to_engine')):>9} {c['peak_rss_mb']:8.0f} {c['steps']:7d}")
    if "rerun_overhead" in summary:
        lines.append(f"Rerun file sink adds {100 * summary['rerun_overhead']:.1f} % to the SMC/SMDO flight "
                     f"({100 * summary['rerun_overhead_cpu']:.1f} % in CPU time)")
    la = summary.get("loadavg")
    if la:
        lines.append(f"load average (1 min) {la['before'][0]:.2f} before, {la['after'][0]:.2f} after, {os.cpu_count()} cores "
                     "(the bench itself adds about 1)")
    t = summary["targets"]
    lines.append(f"targets: floor <= {t['floor_to_engine_max']}, pid <= {t['pid_to_engine_max']}, "
                 f"smc <= {t['smc_to_engine_max']} x engine, Rerun <= {100 * t['rerun_overhead_max']:.0f} %, "
                 f"peak <= {t['peak_rss_mb_max']:.0f} MB")
    return "\n".join(lines)
