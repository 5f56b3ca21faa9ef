"""The ``flightctl`` command line.

  flightctl glide [--keas KT | --mach M] [--alt FT] [--speedbrake DEG] [--gear] [--seconds S]
      trim a wings-level glide and fly it open loop, printing the state;
  flightctl scenarios
      list the shipped scenarios with their descriptions;
  flightctl fly SCENARIO --controller pid|smc --out DIR [--set key=value ...] [--record-every N]
      one closed-loop flight (rows every autopilot step, or every N physics steps);
  flightctl compare [SCENARIO ...] [--controllers smc,pid] [--out DIR] [--set k=v ...] [--jobs N]
      fly every scenario x controller pair and write DIR/report.html, report.md, metrics.csv/json;
  flightctl report RUN_DIR ... --out DIR
      rebuild that report from saved run directories (no flying).

Bad input gets one line on stderr naming what is wrong, and exit code 2.
"""

from __future__ import annotations

import argparse
import sys


def _error(msg: str) -> int:
    print(f"flightctl: error: {msg}", file=sys.stderr)
    return 2


def cmd_glide(args) -> int:
    from .sim import Simulation, SimulationError
    from .state import VehicleState
    from .trim import TrimError, trim_glide

    if (args.keas is None) == (args.mach is None):
        args.keas = 300.0 if args.mach is None else None
    try:
        sim = Simulation(rate_hz=args.rate)
        trim = trim_glide(
            sim,
            h_rwy_ft=args.alt,
            keas_kt=args.keas,
            mach=args.mach,
            speedbrake_deg=args.speedbrake,
            gear_down=args.gear,
            pitch_effector="mixer" if args.mach and args.mach > 1.0 else "wing_flaps",
        )
    except (TrimError, SimulationError, ValueError) as exc:
        return _error(str(exc))
    print(
        f"trimmed glide: alpha {trim.alpha_deg:.3f} deg, gamma {trim.gamma_deg:.3f} deg, theta {trim.theta_deg:.3f} deg, "
        f"{'elevator' if trim.pitch_effector == 'mixer' else 'wing flaps'} {trim.wing_flap_deg:+.3f} deg, "
        f"L/D {trim.lift_to_drag:.3f}, {trim.keas_kt:.1f} KEAS, Mach {trim.mach:.3f}, qbar {trim.qbar_psf:.1f} psf"
    )
    st = VehicleState()
    header = f"{'t_s':>6} {'x_rwy_ft':>10} {'h_rwy_ft':>9} {'keas_kt':>8} {'mach':>6} {'alpha_deg':>9} {'theta_deg':>9} {'gamma_deg':>9} {'q_dps':>7} {'nz_g':>6}"
    print(header)
    steps_per_print = int(round(sim.rate_hz * args.every))
    n = int(round(args.seconds * sim.rate_hz))
    for k in range(n + 1):
        if k:
            sim.step()
        if k % steps_per_print == 0:
            sim.read_state(st)
            print(
                f"{st.t_s:6.1f} {st.x_rwy_ft:10.0f} {st.h_rwy_ft:9.1f} {st.keas_kt:8.2f} {st.mach:6.3f} {st.alpha_deg:9.3f} "
                f"{st.theta_deg:9.3f} {st.gamma_deg:9.3f} {st.q_rps * 57.29577951308232:7.3f} {st.nz_g:6.3f}"
            )
    return 0


def cmd_scenarios(args) -> int:
    from .scenario import ScenarioError, list_scenarios

    try:
        rows = list_scenarios()
    except ScenarioError as exc:
        return _error(str(exc))
    width = max(len(name) for name, _ in rows)
    for name, desc in rows:
        print(f"{name:<{width}}  {desc}")
    return 0


def make_autopilot(name: str):
    """The autopilot registry: 'pid' (gain-scheduled baseline), 'smc' (SMC/SMDO)."""
    if name == "pid":
        try:
            from .autopilot.pid import PidAutopilot
        except ImportError as exc:
            raise ValueError(f"--controller pid: the PID baseline is not available ({exc})") from None
        return PidAutopilot()
    if name == "smc":
        try:
            from .autopilot.smc import SmcAutopilot
        except ImportError as exc:
            raise ValueError(f"--controller smc: the SMC/SMDO autopilot is not available yet ({exc})") from None
        return SmcAutopilot()
    raise ValueError(f"--controller = {name!r}; allowed: pid, smc")


def parse_record_every(text: str | None) -> int | None:
    """``--record-every N``: a whole number >= 1 of physics steps per recorded row (None: the
    default, one row per autopilot step)."""
    if text is None:
        return None
    try:
        n = int(text)
    except ValueError:
        n = None
    if n is None or n < 1:
        raise ValueError(f"--record-every = {text!r} is out of range: a whole number of physics steps >= 1 "
                         "(1: every physics step; default: every autopilot step)")
    return n


def cmd_fly(args) -> int:
    from pathlib import Path

    from .loop import fly
    from .runway import RUNWAYS
    from .scenario import ScenarioError, apply_overrides, load_scenario

    try:
        record_every = parse_record_every(args.record_every)
        scenario = load_scenario(args.scenario, known_runways=RUNWAYS)
        if args.set:
            scenario = apply_overrides(scenario, args.set, known_runways=RUNWAYS)
        autopilot = make_autopilot(args.controller)
    except (ScenarioError, ValueError) as exc:
        return _error(str(exc))
    out = Path(args.out) if args.out else Path("runs") / f"{scenario.name}-{args.controller}"
    if out.exists() and not out.is_dir():
        return _error(f"--out {out}: exists and is not a directory")
    from . import viz_rerun
    from .guidance import PHASE_NAMES
    from .runway import get_runway

    try:
        stream = viz_rerun.open_stream(args, name=args.controller, phase_names=PHASE_NAMES,
                                       runway=get_runway(scenario.runway.id))
    except ValueError as exc:
        return _error(str(exc))
    from .loop import FlightConfig

    result = fly(scenario, autopilot, config=FlightConfig(allocator=args.allocator, record_every=record_every),
                 streamer=stream, stream_every=getattr(args, "rerun_every", 240))
    result.save(out)
    if stream is not None:
        stream.close(result)
    s = result.summary
    print(f"{scenario.name} / {autopilot.name}: {s['status']}{' (' + s['reason'] + ')' if s.get('reason') else ''}, "
          f"{result['t_s'][-1]:.1f} s flown, results in {out}")
    td = s.get("touchdown")
    if td:
        print("touchdown: " + ", ".join(f"{k} {td[k]:.2f}" for k in ("sink_rate_fps", "keas_kt", "x_rwy_ft", "y_rwy_ft", "phi_deg", "theta_deg", "beta_deg", "heading_error_deg")))
    return 0 if s["status"] == "landed" else 1


# ----------------------------------------------------------------------------- compare / report
# (flightctl.compare, flightctl.report; owned by the comparison-report session)


def cmd_compare(args) -> int:
    from .compare import DEFAULT_SCENARIOS, compare, parse_controllers
    from .scenario import ScenarioError

    try:
        controllers = parse_controllers(args.controllers)
        mres, paths = compare(args.scenarios or list(DEFAULT_SCENARIOS), controllers, args.out, args.set,
                              args.jobs, show_progress=not args.no_progress)
    except (ScenarioError, ValueError) as exc:
        return _error(str(exc))
    for (sc, ctl), status in sorted(mres.statuses.items()):
        print(f"{sc} / {ctl}: {status}, run in {mres.run_dirs[(sc, ctl)]}")
    for (sc, ctl), msg in sorted(mres.errors.items()):
        print(f"{sc} / {ctl}: error: {msg}")
    print(f"report: {paths.html} ({paths.markdown}, {paths.csv}, {paths.json})")
    if args.rerun or args.rerun_save:
        # the gust cases of the matrix, both controllers overlaid, from the runs just flown
        from .results import RunResult
        from .viz_rerun import replay

        gust = [d for d in mres.run_dirs.values()
                if any(e.get("kind") == "gust_start" for e in RunResult.load(d).events)]
        if not gust:
            print("rerun: no gust case in this matrix")
        else:
            try:
                replay(sorted(gust), save=args.rerun_save, spawn=args.rerun and not args.rerun_save)
                print(f"rerun: {len(gust)} gust runs {'saved to ' + args.rerun_save if args.rerun_save else 'sent to a viewer'}")
            except Exception as exc:  # the report and the runs are already written
                print(f"flightctl: warning: rerun: {exc}; the report and the runs are kept", file=sys.stderr)
    return 0 if mres.all_landed else 1


def cmd_report(args) -> int:
    from .report import report_from_dirs

    try:
        paths = report_from_dirs(args.run_dirs, args.out)
    except ValueError as exc:
        return _error(str(exc))
    print(f"report: {paths.html} ({paths.markdown}, {paths.csv}, {paths.json})")
    return 0


def _add_report_parsers(sub) -> None:
    c = sub.add_parser("compare", help="fly scenarios x controllers and write the comparison report")
    c.add_argument("scenarios", nargs="*", help="scenario names or files (default: nominal seed-gust)")
    c.add_argument("--controllers", default="smc,pid", help="comma separated (default smc,pid)")
    c.add_argument("--out", default="runs/compare", help="report directory (default runs/compare)")
    c.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override in every scenario")
    c.add_argument("--jobs", type=int, default=1, help="parallel flight processes (default 1)")
    c.add_argument("--no-progress", action="store_true", help="no progress bar")
    c.add_argument("--rerun", action="store_true", help="show the gust cases in a Rerun viewer after flying")
    c.add_argument("--rerun-save", metavar="FILE.rrd", default=None, help="write the gust cases to a Rerun recording")
    c.set_defaults(func=cmd_compare)
    r = sub.add_parser("report", help="rebuild the comparison report from saved run directories (no flying)")
    r.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    r.add_argument("--out", required=True, help="report directory")
    r.set_defaults(func=cmd_report)


# ----------------------------------------------------------------------------- end compare / report


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="flightctl", description="HL-20 flight-control testbed on JSBSim")
    sub = ap.add_subparsers(dest="command", required=True)

    g = sub.add_parser("glide", help="trim a wings-level glide and fly it open loop, printing the state")
    g.add_argument("--keas", type=float, help="equivalent airspeed, kt (default 300)")
    g.add_argument("--mach", type=float, help="Mach number (instead of --keas)")
    g.add_argument("--alt", type=float, default=10000.0, help="height above the runway, ft (default 10000)")
    g.add_argument("--speedbrake", type=float, default=0.0, help="speedbrake, deg 0-60 (default 0)")
    g.add_argument("--gear", action="store_true", help="gear down")
    g.add_argument("--seconds", type=float, default=10.0, help="open-loop flight time, s (default 10)")
    g.add_argument("--every", type=float, default=1.0, help="print interval, s (default 1)")
    g.add_argument("--rate", type=float, default=120.0, help="physics rate, Hz (default 120)")
    g.set_defaults(func=cmd_glide)

    s = sub.add_parser("scenarios", help="list the shipped scenarios")
    s.set_defaults(func=cmd_scenarios)

    f = sub.add_parser("fly", help="fly one scenario closed loop")
    f.add_argument("scenario")
    f.add_argument("--controller", choices=("pid", "smc"), default="pid")
    f.add_argument("--out", default=None)
    f.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    f.add_argument("--allocator", choices=("nasa", "constrained"), default="nasa",
                   help="NASA TM-107580 mixer (default) or the constrained least-squares allocator")
    f.add_argument("--record-every", metavar="N", default=None,
                   help="record one row every N physics steps (1: every step; default: every autopilot step, 60 Hz)")
    f.set_defaults(func=cmd_fly)
    from . import viz_rerun

    viz_rerun.add_rerun_args(f)
    rep = sub.add_parser("replay", help="build a Rerun recording from saved runs (several overlay)")
    viz_rerun.add_replay_args(rep)
    rep.set_defaults(func=viz_rerun.cmd_replay)
    from .bench import add_bench_parser

    add_bench_parser(sub)
    _add_report_parsers(sub)  # compare, report
    from .sweep import add_sweep_parser

    add_sweep_parser(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if getattr(args, "seconds", 1.0) is not None and getattr(args, "seconds", 1.0) <= 0:
        return _error(f"--seconds = {args.seconds} must be positive")
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
