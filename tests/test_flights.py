"""Closed-loop flights through the real loop: every shipped scenario, the gust and shear models at
the vehicle, and the bench command's output."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from flightctl.control.pid import PidAutopilot
from flightctl.control.smc_autopilot import SmcAutopilot
from flightctl.flight.loop import FlightConfig, fly
from flightctl.core.runway import RUNWAYS
from flightctl.flight.scenario import apply_overrides, list_scenarios, load_scenario
from flightctl.environment.wind import log_law_wind_fps

SCENARIOS = [name for name, _ in list_scenarios()]
AUTOPILOTS = {"pid": PidAutopilot, "smc": SmcAutopilot}


def _sc(name, *sets):
    return apply_overrides(load_scenario(name, known_runways=RUNWAYS), list(sets), known_runways=RUNWAYS)


@pytest.mark.parametrize("controller", sorted(AUTOPILOTS))
@pytest.mark.parametrize("name", SCENARIOS)
def test_every_shipped_scenario_flies_with_floating_point_errors_raised(name, controller):
    # shortened to 4 s; a timed event is moved to 3.9 s so that it starts inside the short flight
    # (the seed's 25 deg imposed at Mach 2.2 pitches the HL-20 past -15 deg of alpha within 1 s),
    # and so is a later actuator fault (it must occur before sim.t_max_s)
    sets = [f"events.{i}.t_start_s=3.9" for i, ev in enumerate(load_scenario(name).events)
            if getattr(ev, "t_start_s", None) is not None]
    sets += [f"faults.{i}.t_s=3.9" for i, f in enumerate(load_scenario(name).faults) if f.t_s > 3.9]
    with np.errstate(all="raise"):
        r = fly(_sc(name, *sets, "sim.t_max_s=4.0"), AUTOPILOTS[controller]())
    assert r.status == "timeout", (name, controller, r.summary["reason"])
    assert r.summary["metadata"]["record_rate_hz"] == 60.0  # default: one row per autopilot step
    assert len(r) == int(4.0 * 60) + 1
    for col in ("h_rwy_ft", "alpha_deg", "nz_g", "phi_deg", "left_wing_flap_pos_deg"):
        assert np.all(np.isfinite(r[col])), (name, col)
    if name == "seed-gust":  # the imposed angle shows in the time series from the gust's start
        on = r["alpha_imposed_active"] > 0.5
        assert np.all(on[r["t_s"] >= 3.9]) and not np.any(on[r["t_s"] < 3.9 - 1e-9])
        assert np.all(r["alpha_imposed_deg"][on] == 25.0)


def test_cosine_gust_matches_its_closed_form_at_the_vehicle():
    """MIL-F-8785C 1-cosine gust v = vm/2 (1 - cos(pi t / T)), T = dm / V at the trigger: JSBSim's total
    wind at the vehicle (down component, updraft negative) follows it (calm air otherwise)."""
    r = fly(_sc("cosine-vertical", "events.0.t_start_s=1.0", "sim.t_max_s=6.0"), SmcAutopilot(),
            config=FlightConfig(record_every=1))  # every physics step: the gust is driven per step
    t, wd = r["t_s"], r["wind_down_fps"]
    k0 = int(np.argmax(t >= 1.0))
    T = 800.0 / r["vtas_fps"][k0 - 1]
    tau = t - 1.0
    up = (tau > 0) & (tau < T)
    closed = 15.0 * (1.0 - np.cos(np.pi * tau[up] / T))
    # the loop writes the gust before JSBSim's step: the wind JSBSim reports after step k is v(t_k)
    assert np.max(np.abs(-wd[up][1:] - closed[:-1])) < 0.05
    assert -wd.min() == pytest.approx(30.0, abs=0.3)  # the peak vm (sampled at 120 Hz; T is short supersonic)
    assert np.all(np.abs(wd[tau > 2 * T + 0.05]) < 1e-9)
    kinds = [e["kind"] for e in r.events]
    assert "gust_start" in kinds and "gust_end" in kinds


def test_log_law_shear_at_the_vehicle():
    """Terminal-phase log law u(h) = W20 ln(h/z0)/ln(20/z0), z0 = 0.15 ft, driven each step."""
    sets = ["initial.x_rwy_ft=-9000.0", "initial.y_rwy_ft=0.0", "initial.h_rwy_ft=1000.0", "initial.psi_rwy_deg=0.0",
            "initial.keas_kt=250.0", "initial.gamma_deg=-8.0", "sim.t_max_s=4.0", 'wind.turbulence="none"']
    r = fly(_sc("windshear", *sets), SmcAutopilot(), config=FlightConfig(record_every=1))
    speed = np.hypot(r["wind_north_fps"], r["wind_east_fps"])
    w20 = 20.0 * 6076.11548556 / 3600.0
    h_prev = np.concatenate([[r["h_rwy_ft"][0]], r["h_rwy_ft"][:-1]])
    expected = np.array([log_law_wind_fps(h, w20, 0.15) for h in np.minimum(h_prev, 1000.0)])
    assert np.max(np.abs(speed[1:] - expected[1:])) < 0.05
    assert r["h_rwy_ft"][-1] < 1000.0 - 50  # it did descend through the shear


def test_bench_command_prints_its_fields():
    proc = subprocess.run([sys.executable, "-m", "flightctl", "bench", "--seconds", "1.0", "--repeat", "1", "--json"],
                          capture_output=True, text=True, check=True)
    b = json.loads(proc.stdout)
    assert list(b["cases"]) == ["engine", "floor", "pid", "smc", "smc+rrd"]
    for kind, c in b["cases"].items():
        assert {"us_per_step", "real_time_factor", "peak_rss_mb", "ratio_to_floor", "ratio_to_engine", "steps",
                "us_per_step_runs", "cpu_us_per_step", "cpu_ratio_to_floor", "cpu_ratio_to_engine",
                "cpu_us_per_step_runs"} <= set(c), kind
        assert c["steps"] == 120 and c["us_per_step"] > 0 and c["cpu_us_per_step"] > 0 and c["peak_rss_mb"] > 0
        assert len(c["us_per_step_runs"]) == 1 and c["us_per_step_runs"][0] == pytest.approx(c["us_per_step"])
        # one repetition: the paired ratios are the ratios of the two runs
        for ref in ("floor", "engine"):
            assert c[f"ratio_to_{ref}"] == pytest.approx(c["us_per_step"] / b["cases"][ref]["us_per_step"])
            assert c[f"cpu_ratio_to_{ref}"] == pytest.approx(c["cpu_us_per_step"] / b["cases"][ref]["cpu_us_per_step"])
        assert c["real_time_factor"] == pytest.approx(1e6 / 120.0 / c["us_per_step"], rel=1e-6)
    assert b["cases"]["floor"]["ratio_to_floor"] == b["cases"]["engine"]["ratio_to_engine"] == 1.0
    assert "rerun_overhead" in b and "rerun_overhead_cpu" in b
    assert b["targets"] == {"floor_to_engine_max": 1.6, "pid_to_engine_max": 2.0, "smc_to_engine_max": 2.4,
                            "rerun_overhead_max": 0.10, "peak_rss_mb_max": 300.0}  # issue 17's targets
    assert b["rerun_overhead"] == pytest.approx(b["cases"]["smc+rrd"]["us_per_step"] / b["cases"]["smc"]["us_per_step"] - 1)
    assert len(b["loadavg"]["before"]) == len(b["loadavg"]["after"]) == 3
    # progress on stderr, one line per case and repetition
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("bench ")]
    assert [ln.split(":")[0] for ln in lines] == [f"bench {i}/5" for i in range(1, 6)]


def test_engine_aircraft_keeps_the_vehicle_and_drops_the_aerodynamics(tmp_path):
    import xml.etree.ElementTree as ET

    from flightctl.analysis.bench import engine_aircraft
    from flightctl.core.resources import aircraft_dir

    ours = ET.parse(aircraft_dir() / "hl20" / "hl20.xml").getroot()
    eng = ET.parse(engine_aircraft(tmp_path) / "hl20" / "hl20.xml").getroot()
    for part in ("metrics", "mass_balance", "ground_reactions", "flight_control"):
        assert ET.tostring(eng.find(part)) == ET.tostring(ours.find(part)), part
    fns = eng.findall("aerodynamics//function")
    assert len(fns) == 1 and float(fns[0].find("value").text) == float(ours.find("mass_balance/emptywt").text)


def _dies(kind, queue):  # a bench child that exits without a result
    import os

    os._exit(3)


def test_bench_reports_a_child_that_dies_instead_of_waiting_for_it():
    import multiprocessing as mp

    from flightctl.analysis.bench import _run_child

    out = _run_child(mp.get_context("spawn"), "floor", (), poll_s=0.2, target=_dies)
    assert out["kind"] == "floor" and "exit code 3" in out["error"]
