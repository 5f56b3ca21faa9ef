"""The tables of docs/formation.md: the comparison with the seed's Tables 8.1-8.2, the convergence of
the results in the board computer's step and the observer's sub-steps, and the PWM dead band.

    python tools/formation_study.py [--jobs 2] [--only comparison,step,substeps,deadband]

Prints Markdown tables (one run per row; every run is deterministic).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from concurrent.futures import ProcessPoolExecutor

from flightctl.analysis.formation import summarise
from flightctl.formation import FormationConfig, PwmThrusters, simulate

NAMES = {"conventional": "conventional SMC", "smdo": "SMC/SMDO (8.70)", "super-twisting": "super-twisting SMDO"}


def _run(cfg: FormationConfig) -> tuple[FormationConfig, dict, float]:
    t0 = time.perf_counter()
    s = summarise(simulate(cfg))
    return cfg, s, time.perf_counter() - t0


def _label(cfg: FormationConfig) -> str:
    return NAMES[cfg.controller] + (" + PWM" if cfg.pwm else "")


def _row(cfg: FormationConfig, s: dict, wall: float, extra: str) -> str:
    e = s["ss_error_km"]
    dv = s["dv_week_axis_mps"]
    return (f"| {_label(cfg)} | {extra} | {e['x']:.2e} | {e['y']:.2e} | {e['z']:.2e} | {dv['x']:.1f} | {dv['y']:.1f} | "
            f"{dv['z']:.1f} | {s['duty_cycle']:.4f} | {sum(s['firings_per_hour_axis'].values()) / 3:.0f} | {wall:.0f} |")


HEADER = ("| controller | {} | e_x (km) | e_y (km) | e_z (km) | dV_x (m/s/week) | dV_y | dV_z | duty cycle | "
          "firings/h/axis | wall (s) |\n|---|---|---|---|---|---|---|---|---|---|---|")


def cases(only: set[str]) -> list[tuple[str, str, FormationConfig]]:
    out = []
    laws = [("conventional", False), ("smdo", False), ("smdo", True), ("super-twisting", False), ("super-twisting", True)]
    if "comparison" in only:
        for step, days in ((1.0, 7.0), (0.1, 1.0)):
            for c, pwm in laws:
                out.append(("comparison", f"{step:g} s, {days:g} d", FormationConfig(c, pwm, days, step)))
    if "step" in only:
        for c, pwm in (("conventional", False), ("smdo", True), ("super-twisting", True)):
            for step in (10.0, 4.0, 2.0, 1.0, 0.5, 0.2, 0.1):
                out.append(("step", f"{step:g} s", FormationConfig(c, pwm, 1.0, step)))
    if "substeps" in only:
        for c in ("smdo", "super-twisting"):
            for n in (1, 3, 10, 30):
                out.append(("substeps", f"{n}", FormationConfig(c, True, 1.0, 1.0, observer_substeps=n)))
    if "deadband" in only:
        for db in (0.0, 5e-5, 2.5e-4, 5e-4, 1e-3):
            thr = dataclasses.replace(PwmThrusters(), dead_band_mps2=db)
            for c in ("smdo", "super-twisting"):
                out.append(("deadband", f"{db * 1000:g} mm/s^2", FormationConfig(c, True, 1.0, 1.0, thrusters=thr)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", default="comparison,step,substeps,deadband")
    args = ap.parse_args()
    todo = cases(set(args.only.split(",")))
    with ProcessPoolExecutor(args.jobs) as pool:
        results = []
        for i, r in enumerate(pool.map(_run, [c for _, _, c in todo])):
            results.append(r)
            print(f"<!-- {i + 1}/{len(todo)} {todo[i][0]} {todo[i][1]}: {_row(*r, todo[i][1])} -->", flush=True)
    titles = {"comparison": "board step, run", "step": "board step", "substeps": "observer sub-steps",
              "deadband": "PWM dead band"}
    for study in dict.fromkeys(s for s, _, _ in todo):
        print(f"\n### {study}\n")
        print(HEADER.format(titles[study]))
        for (s, extra, _), (cfg, summ, wall) in zip(todo, results):
            if s == study:
                print(_row(cfg, summ, wall, extra))


if __name__ == "__main__":
    main()
