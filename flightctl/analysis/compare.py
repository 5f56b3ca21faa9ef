"""Run a matrix of scenarios x controllers, save every run, then write the comparison report.

``flightctl compare [SCENARIO ...] [--controllers smc,pid] [--out DIR] [--set KEY=VALUE ...] [--jobs N]``

Each flight is a pure function of (scenario file, overrides, controller name): the seed is part of
the scenario, nothing is shared between flights, so with ``--jobs N`` they run in N worker
processes (``concurrent.futures.ProcessPoolExecutor``) with the same results as in one. Each run is
saved as ``flightctl fly`` saves it, in ``DIR/runs/<scenario>-<controller>/``; the report
(:mod:`flightctl.analysis.report`) then reads those run directories back - it never flies.
A flight that raises is reported as an error for its pair; the others still run.

Before anything flies, every scenario is loaded and validated, its initial condition is checked
(:func:`flightctl.flight.initial.preflight`) and the output directory is created and probed for
writing. The matrix resumes: a pair whose run directory is complete (it loads) and was flown from
the same resolved scenario, controller, allocator, recording rate and flightctl version is reused,
not flown again (``force=True``, ``--force``, re-flies it); ``MatrixResult.reused`` lists them.
Worker processes die with the command (:mod:`flightctl.analysis.workers`).
"""

from __future__ import annotations

import json
import os
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from flightctl.control import DEFAULT_CONTROLLERS
from flightctl.flight.scenario import load_scenarios as load_matrix_scenarios

DEFAULT_SCENARIOS = ("nominal", "seed-gust")


@dataclass
class MatrixResult:
    run_dirs: dict[tuple[str, str], Path] = field(default_factory=dict)  # (scenario, controller) -> dir
    statuses: dict[tuple[str, str], str] = field(default_factory=dict)
    errors: dict[tuple[str, str], str] = field(default_factory=dict)
    reused: set[tuple[str, str]] = field(default_factory=set)  # complete runs kept, not flown again

    @property
    def all_landed(self) -> bool:
        return not self.errors and all(s == "landed" for s in self.statuses.values())


def reusable_run(run_dir: str | os.PathLike, scenario, controller: str):
    """The run in ``run_dir`` if it is complete and was flown as this matrix would fly it (same
    resolved scenario, controller, default allocator and recording rate, same flightctl version),
    else None."""
    from flightctl import __version__
    from flightctl.flight.results import RunDirError, RunResult, _jsonable

    try:
        run = RunResult.load(run_dir)
    except RunDirError:
        return None
    meta = run.summary.get("metadata") or {}
    same = (meta.get("scenario") == json.loads(json.dumps(_jsonable(scenario.to_dict())))
            and meta.get("controller") == controller and meta.get("flightctl") == __version__
            and meta.get("allocator") == "nasa" and meta.get("record_rate_hz") == meta.get("autopilot_rate_hz"))
    return run if same else None


def run_case(scenario_name: str, overrides: Sequence[str], controller: str, run_dir: str,
             progress: Callable[[float], None] | None = None) -> tuple[str, str, str, str]:
    """Fly one pair and save it; returns (scenario, controller, run_dir, status). Top level, so
    that worker processes can import it."""
    from flightctl.flight import loop
    from flightctl.control import make_autopilot

    (scenario,) = load_matrix_scenarios([scenario_name], overrides)
    autopilot = make_autopilot(controller)
    from flightctl.analysis.metrics import attach_metrics

    result = attach_metrics(loop.fly(scenario, autopilot, progress=progress))
    result.save(run_dir)
    return scenario.name, controller, run_dir, result.status


def run_matrix(scenarios: Sequence[str], controllers: Sequence[str], out_dir: str | os.PathLike,
               overrides: Sequence[str] = (), jobs: int = 1, show_progress: bool = True,
               force: bool = False) -> MatrixResult:
    """Fly every (scenario, controller) pair into ``out_dir/runs/<scenario>-<controller>/``
    (reusing complete matching runs unless ``force``)."""
    from tqdm import tqdm

    from flightctl.analysis.workers import check_jobs, worker_pool
    from flightctl.control import make_autopilot
    from flightctl.flight.initial import preflight
    from flightctl.flight.results import prepare_output_dir

    check_jobs(jobs)
    scs = load_matrix_scenarios(scenarios, overrides)
    for c in controllers:  # fail before flying if a controller is not available
        try:
            make_autopilot(c)
        except ValueError:
            raise
        except Exception as exc:
            raise ValueError(f"--controllers {c}: the autopilot cannot be built ({type(exc).__name__}: {exc})") from None
    for sc in scs:
        preflight(sc)
    prepare_output_dir(out_dir)
    runs = prepare_output_dir(Path(out_dir) / "runs")
    res = MatrixResult()
    todo = []
    for i, sc in enumerate(scs):
        for c in controllers:
            run_dir = runs / f"{sc.name}-{c}"
            kept = None if force else reusable_run(run_dir, sc, c)
            if kept is None:
                todo.append((i, sc, c, run_dir))
            else:
                res.run_dirs[(sc.name, c)] = run_dir
                res.statuses[(sc.name, c)] = kept.status
                res.reused.add((sc.name, c))
    bar = tqdm(total=len(todo), desc="flights", unit="flight", disable=not show_progress)

    def done(sc_name, ctl, run_dir, status):
        res.run_dirs[(sc_name, ctl)] = Path(run_dir)
        res.statuses[(sc_name, ctl)] = status
        bar.set_postfix_str(f"{sc_name}-{ctl}: {status}")
        bar.update(1)

    try:
        if jobs == 1 or len(todo) <= 1:
            for i, sc, c, run_dir in todo:
                bar.set_postfix_str(f"{sc.name}-{c}")

                def prog(t_s, _n=f"{sc.name}-{c}"):
                    bar.set_postfix_str(f"{_n} t = {t_s:.0f} s", refresh=True)

                try:
                    done(*run_case(scenarios[i], list(overrides), c, str(run_dir), prog))
                except Exception as exc:  # one failed flight must not lose the others
                    res.errors[(sc.name, c)] = f"{type(exc).__name__}: {exc}".splitlines()[0]
                    bar.update(1)
        else:
            with worker_pool(min(jobs, len(todo))) as pool:
                futs = {pool.submit(run_case, scenarios[i], list(overrides), c, str(run_dir)): (sc.name, c)
                        for i, sc, c, run_dir in todo}
                for fut in as_completed(futs):
                    try:
                        done(*fut.result())
                    except Exception as exc:
                        res.errors[futs[fut]] = f"{type(exc).__name__}: {exc}".splitlines()[0]
                        bar.update(1)
    finally:
        bar.close()
    return res


DEFAULT_SEEDS = tuple(range(101, 111))
"""The report's outcomes over turbulence seeds: ten seeds that no tuning used (docs/tuning.md)."""


def compare(scenarios: Sequence[str] | None = None, controllers: Sequence[str] | None = None,
            out_dir: str | os.PathLike = "runs/compare", overrides: Sequence[str] = (), jobs: int = 1,
            show_progress: bool = True, force: bool = False, seeds: Sequence[int] = DEFAULT_SEEDS,
            maneuvers: bool = True):
    """Fly the matrix, then write the report from the saved runs. Returns (MatrixResult, ReportPaths).

    Beside the single flights the report shows every scenario's outcomes over ``seeds`` (a sweep:
    pass rates with Wilson intervals, the touchdown scatter; none if empty) and, with ``maneuvers``,
    the handling maneuvers flown with identical commands by every controller."""
    from flightctl.analysis.report import Extras, load_runs, write_report

    scenarios = list(scenarios or DEFAULT_SCENARIOS)
    controllers = list(controllers or DEFAULT_CONTROLLERS)
    mres = run_matrix(scenarios, controllers, out_dir, overrides, jobs, show_progress, force)
    keys = [k for k in ((s.name, c) for s in load_matrix_scenarios(scenarios, overrides) for c in controllers)
            if k in mres.run_dirs]
    runs = load_runs([mres.run_dirs[k] for k in keys])
    extras = Extras(seeds=list(seeds), controllers=list(controllers))
    if seeds:
        from flightctl.analysis.sweep import run_sweep

        extras.sweep_rows = run_sweep(scenarios, controllers, list(seeds), Path(out_dir) / "sweep", overrides, jobs,
                                      show_progress)["rows"]
    if maneuvers:
        from flightctl.analysis.maneuvers import run_maneuvers

        extras.maneuvers = run_maneuvers(controllers)
    paths = write_report(runs, out_dir, controllers=controllers, errors=mres.errors,
                         run_dirs={k: str(mres.run_dirs[k]) for k in keys}, extras=extras)
    return mres, paths
