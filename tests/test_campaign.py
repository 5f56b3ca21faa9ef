"""Dispersion campaigns (flightctl/analysis/campaign.py, campaign_report.py): the sampler, the
campaign file, the runner on a local Dask cluster, the Parquet dataset and its resume, error rows,
the statistics."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from flightctl.analysis.campaign import (CampaignError, build_campaign, fly_task, load_campaign, outcome,
                                        read_outcomes, run_campaign)

ROOT = Path(__file__).resolve().parent.parent

# the shipped `approach` scenario (10,000 ft on the outer glideslope): a landing in ~80 s of flight
SHORT = "approach"

DISPERSIONS = {
    "initial.h_rwy_ft": {"dist": "normal", "mean": 10000.0, "sigma": 300.0, "low": 9100.0, "high": 10900.0},
    "wind.steady_kt": {"dist": "uniform", "low": 0.0, "high": 10.0},
    "wind.steady_from_rwy_deg": {"dist": "uniform", "low": 0.0, "high": 360.0},
    "wind.turbulence": {"dist": "choice", "values": ["none", "light"]},
    "seed": {"dist": "uniform", "low": 0, "high": 1000},
    "vehicle.mass_scale": {"dist": "normal", "mean": 1.0, "sigma": 0.01, "low": 0.97, "high": 1.03},
    "aero.Cm_bias": {"dist": "uniform", "low": -0.003, "high": 0.003},
}


def spec(**kw):
    d = {"name": "t", "scenarios": ["nominal"], "controllers": ["smc"], "flights": 10, "seed": 42,
         "dispersions": dict(DISPERSIONS)}
    d.update(kw)
    return d


def write_campaign(tmp_path, name="c.toml", **kw) -> Path:
    d = spec(scenarios=[SHORT], **kw)
    lines = [f"{k} = {json.dumps(v)}" for k, v in d.items() if k != "dispersions"]
    lines.append("[dispersions]")
    for k, v in d["dispersions"].items():
        lines.append(f'"{k}" = {{ ' + ", ".join(f"{a} = {json.dumps(b)}" for a, b in v.items()) + " }")
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


# ----------------------------------------------------------------------------- the sampler


def test_draws_are_reproducible_and_a_prefix_of_a_longer_campaign():
    a = build_campaign(spec(flights=10), "a.toml")
    again = build_campaign(spec(flights=10), "a.toml")
    longer = build_campaign(spec(flights=50), "a.toml")
    assert [a.draws(i) for i in range(10)] == [again.draws(i) for i in range(10)]
    assert [a.draws(i) for i in range(10)] == [longer.draws(i) for i in range(10)]  # growing keeps the first
    assert a.fingerprint() == longer.fingerprint()  # the same campaign, continued
    assert len({a.draws(i)["initial.h_rwy_ft"] for i in range(10)}) == 10
    other_seed = build_campaign(spec(seed=43), "a.toml")
    assert other_seed.draws(0)["initial.h_rwy_ft"] != a.draws(0)["initial.h_rwy_ft"]
    assert other_seed.fingerprint() != a.fingerprint()


def test_a_key_draws_from_its_own_stream():
    """Adding a dispersion leaves every other key's draws as they were."""
    a = build_campaign(spec(), "a.toml")
    more = dict(DISPERSIONS, **{"initial.gamma_deg": {"dist": "uniform", "low": -20.0, "high": -16.0}})
    b = build_campaign(spec(dispersions=more), "a.toml")
    for i in range(10):
        da, db = a.draws(i), b.draws(i)
        assert {k: db[k] for k in da} == da and -20.0 <= db["initial.gamma_deg"] < -16.0


def test_distributions_against_their_closed_forms():
    n = 4000
    d = {"initial.h_rwy_ft": {"dist": "normal", "mean": 10000.0, "sigma": 300.0, "low": 9700.0, "high": 10300.0},
         "initial.gamma_deg": {"dist": "normal", "mean": -18.0, "sigma": 0.5, "low": -30.0, "high": -6.0},
         "wind.steady_kt": {"dist": "uniform", "low": 2.0, "high": 6.0},
         "seed": {"dist": "uniform", "low": 3, "high": 5},
         "wind.turbulence": {"dist": "choice", "values": ["none", "light", "light", "moderate"]}}
    c = build_campaign(spec(flights=n, dispersions=d), "a.toml")
    draws = [c.draws(i) for i in range(n)]
    h = np.array([x["initial.h_rwy_ft"] for x in draws])
    # a normal cut at +/-1 sigma: sd = sigma sqrt(1 - 2 phi(1) / (2 Phi(1) - 1)) = 0.53956 sigma
    assert h.min() >= 9700.0 and h.max() <= 10300.0
    assert abs(h.mean() - 10000.0) < 4 * 0.53956 * 300.0 / math.sqrt(n)
    assert h.std() == pytest.approx(0.53956 * 300.0, rel=0.04)
    g = np.array([x["initial.gamma_deg"] for x in draws])  # cut at 24 sigma: the plain normal
    assert g.std() == pytest.approx(0.5, rel=0.04) and abs(g.mean() + 18.0) < 4 * 0.5 / math.sqrt(n)
    w = np.array([x["wind.steady_kt"] for x in draws])  # uniform: mean 4, sd 4/sqrt(12)
    assert w.min() >= 2.0 and w.max() < 6.0 and w.std() == pytest.approx(4 / math.sqrt(12), rel=0.04)
    seeds = [x["seed"] for x in draws]  # an integer key: whole numbers, both ends included
    assert set(seeds) == {3, 4, 5} and all(isinstance(s, int) for s in seeds)
    turb = [x["wind.turbulence"] for x in draws]  # a value listed twice is drawn twice as often
    assert turb.count("light") / n == pytest.approx(0.5, abs=4 * math.sqrt(0.25 / n))


@pytest.mark.parametrize("disp, words", [
    ({"initial.h_rwy_ft": {"dist": "gauss", "mean": 1.0, "sigma": 1.0}}, "dist = 'gauss' is not one of normal"),
    ({"initial.h_rwy_ft": {"dist": "normal", "mean": 10000.0, "sigma": 300.0}}, "give low and high inside it"),
    ({"initial.h_rwy_ft": {"dist": "uniform", "low": 500.0, "high": 2000.0}}, "initial.h_rwy_ft = 500.0 is out of range [1000"),
    ({"initial.h_rwy_ftt": {"dist": "uniform", "low": 5000.0, "high": 6000.0}}, "initial.h_rwy_ftt is not a known key"),
    ({"wind.steady_kt": {"dist": "uniform", "low": 6.0, "high": 2.0}}, "low = 6.0 must be below high = 2.0"),
    ({"wind.turbulence": {"dist": "choice", "values": ["light", "stormy"]}}, 'wind.turbulence = "stormy" is not one of'),
    ({"seed": {"dist": "uniform", "low": 0.5, "high": 9}}, "seed is an integer"),
    ({"wind.steady_kt": {"dist": "normal", "mean": 5.0}}, "sigma is required"),
    ({"aero.CL_scale": {"dist": "uniform", "low": 0.2, "high": 1.0}}, "aero.CL_scale = 0.2 is out of range [0.5, 2.0]"),
    ({"vehicle.mass_scale": {"dist": "normal", "mean": 1.0, "sigma": 0.1}}, "allows [0.5, 2.0]: give low and high"),
])
def test_bad_dispersions_are_one_line_naming_the_file_and_key(disp, words):
    with pytest.raises(CampaignError) as e:
        build_campaign(spec(dispersions=disp), "campaigns/x.toml")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("campaigns/x.toml: ") and words in msg, msg
    assert "dispersions." in msg


@pytest.mark.parametrize("kw, words", [
    ({"flights": 0}, "flights = 0 is out of range"),
    ({"controllers": ["lqr"]}, "controllers:"),
    ({"scenarios": ["nominal", "nominal"]}, "listed twice"),
    ({"scenarios": ["no-such"]}, "no such scenario file"),
    ({"extra": 1}, "extra is not a known key"),
])
def test_bad_campaign_keys_are_one_line(kw, words):
    with pytest.raises(CampaignError, match=words):
        build_campaign(spec(**kw), "x.toml")


def test_the_shipped_campaign_loads_and_fits_the_nominal_envelope():
    c = load_campaign("dispersed-landing")
    assert c.flights * len(c.controllers) * len(c.scenarios) == 1000
    keys = {d.key for d in c.dispersions}
    assert {"initial.x_rwy_ft", "initial.h_rwy_ft", "initial.mach", "wind.steady_kt", "wind.turbulence", "seed",
            "aero.CL_scale", "aero.CD_scale", "aero.Cm_bias", "vehicle.mass_scale", "vehicle.cg_x_shift_in",
            "vehicle.inertia_scale", "aero.wing_flaps_effectiveness_scale"} <= keys
    text = (ROOT / "campaigns" / "dispersed-landing.toml").read_text()
    for d in c.dispersions:  # each dispersion says where it comes from
        line = next(l for l in text.splitlines() if l.startswith(f'"{d.key}"'))
        above = text[:text.index(line)].rsplit("\n\n", 1)[-1]
        assert "#" in line or "#" in above, d.key
    for i in range(50):  # every draw makes a valid scenario
        c.task("nominal", "smc", i)


# ----------------------------------------------------------------------------- the runner


def fly_or_raise(task):
    """A flight function for the runner whose second flight raises (importable on the workers)."""
    if task.index == 1:
        raise RuntimeError(f"planted fault in flight {task.index}")
    return fly_task(task)


def fly_or_die(task):
    """A flight function whose first flight kills its worker process (as a crash of the simulator would)."""
    if task.index == 0:
        os._exit(3)
    return fly_task(task)


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0") as lc:
        yield lc.scheduler_address


def test_campaign_rows_resume_and_equal_the_flight_flown_directly(tmp_path, cluster):
    from flightctl.analysis.metrics import attach_metrics
    from flightctl.control import make_autopilot
    from flightctl.flight.loop import fly

    c = load_campaign(write_campaign(tmp_path, flights=2, controllers=["smc", "pid"]))
    out = tmp_path / "out"
    run = run_campaign(c, out, scheduler=cluster, show_progress=False)
    assert (run.total, run.already, run.flown, run.errors) == (4, 0, 4, 0)
    t = read_outcomes(out)
    rows = t.to_pylist()
    assert [(r["index"], r["controller"]) for r in rows] == [(0, "pid"), (0, "smc"), (1, "pid"), (1, "smc")]
    for r in rows:
        assert r["campaign"] == "t" and r["scenario"] == SHORT and r["status"] in ("landed", "crashed")
        assert {k: r[f"disp_{k}"] for k in DISPERSIONS} == c.draws(r["index"])
        assert r["seed"] == r["disp_seed"] and r["flightctl_version"]
    # determinism: a campaign row is the flight flown here from the same scenario and overrides
    r = rows[3]
    task = c.task(SHORT, "smc", 1)
    direct = outcome(attach_metrics(fly(task.scenario, make_autopilot("smc"))))
    assert {k: v for k, v in direct.items() if k not in ("wall_time_s", "host")} == \
        {k: r[k] for k in direct if k not in ("wall_time_s", "host")}
    # and what flightctl fly flies with the draws as --set
    from flightctl.cli import main

    argv = ["fly", SHORT, "--controller", "smc", "--out", str(tmp_path / "fly")]
    assert main(argv + [a for o in c.overrides(1) for a in ("--set", o)]) == 0
    td = json.loads((tmp_path / "fly" / "summary.json").read_text())["touchdown"]
    assert {k: td[k] for k in td} == {k: r[f"td_{k}"] for k in td}
    # the same command again flies nothing; more flights fly only the new ones
    assert run_campaign(c, out, scheduler=cluster, show_progress=False).flown == 0
    import dataclasses

    grown = run_campaign(dataclasses.replace(c, flights=3), out, scheduler=cluster, show_progress=False)
    assert (grown.already, grown.flown) == (4, 2)
    t2 = read_outcomes(out).to_pylist()
    assert len(t2) == 6 and t2[:4] == rows
    # another campaign refuses the directory
    other = load_campaign(write_campaign(tmp_path, name="d.toml", flights=2, seed=43))
    with pytest.raises(CampaignError, match="holds another campaign"):
        run_campaign(other, out, scheduler=cluster, show_progress=False)


def test_a_flight_that_raises_is_an_error_row_and_the_others_fly(tmp_path, cluster):
    c = load_campaign(write_campaign(tmp_path, flights=3, controllers=["pid"]))
    run = run_campaign(c, tmp_path / "out", scheduler=cluster, show_progress=False, flight=fly_or_raise, retries=1)
    assert (run.flown, run.errors) == (3, 1)
    rows = {r["index"]: r for r in read_outcomes(tmp_path / "out").to_pylist()}
    assert rows[1]["status"] == "error" and rows[1]["reason"] == "RuntimeError: planted fault in flight 1"
    assert rows[1]["all_limits_pass"] is False and rows[1]["td_sink_rate_fps"] is None
    assert rows[1]["disp_initial.h_rwy_ft"] == c.draws(1)["initial.h_rwy_ft"]
    assert rows[0]["status"] != "error" and rows[2]["status"] != "error"


def test_a_flight_that_kills_its_worker_is_an_error_row(tmp_path):
    """Dask retries a task whose worker died on another worker; past the scheduler's allowed
    failures (0 here, 3 by default) it is an error row, and the other flights fly."""
    import dask
    from distributed import LocalCluster

    c = load_campaign(write_campaign(tmp_path, flights=2, controllers=["pid"]))
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0") as lc:
        # one flight submitted at a time: no second one sits on the worker to die with the first
        run = run_campaign(c, tmp_path / "out", scheduler=lc.scheduler_address, show_progress=False, flight=fly_or_die,
                           window=1)
    rows = {r["index"]: r for r in read_outcomes(tmp_path / "out").to_pylist()}
    assert (run.flown, run.errors) == (2, 1)
    assert rows[0]["status"] == "error" and rows[0]["reason"].startswith("KilledWorker:")
    assert rows[1]["status"] in ("landed", "crashed")


def test_kill_9_loses_only_flights_in_the_air_and_the_same_command_flies_the_rest(tmp_path):
    """The real command line: killed with SIGKILL once rows are on disk, its workers exit with it;
    run again, it flies exactly the missing flights (none lost, none twice)."""
    import psutil

    path = write_campaign(tmp_path, flights=6, controllers=["pid"])
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "flightctl", "campaign", str(path), "--out", str(out), "--workers", "1", "--no-progress"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 240
        while not list((out / "outcomes").glob("part-*.parquet")) and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.2)
        children = psutil.Process(p.pid).children(recursive=True)
        assert p.poll() is None and children, "the campaign ended before it could be killed"
        os.kill(p.pid, signal.SIGKILL)
        p.wait()
    finally:
        if p.poll() is None:
            p.kill()
    gone, alive = psutil.wait_procs(children, timeout=60)
    assert not alive, f"workers outlived their parent: {alive}"
    before = read_outcomes(out).num_rows
    assert 1 <= before < 6
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{6 - before} flights flown" in again.stdout and f"{before} were already" in again.stdout
    rows = read_outcomes(out).to_pylist()
    assert sorted(r["index"] for r in rows) == list(range(6))
    import pyarrow.parquet as pq

    raw = sum(pq.read_metadata(f).num_rows for f in (out / "outcomes").glob("*.parquet"))
    assert raw == 6  # no row written twice
    summary = json.loads((out / "summary.json").read_text())
    assert summary["flights"] == 6 and (out / "report.html").is_file()


def test_campaign_command_bad_input_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('scenarios = ["nominal"]\ncontrollers = ["pid"]\nflights = 3\nseed = 1\n[dispersions]\n'
                   '"initial.mach" = { dist = "normal", mean = 2.5, sigma = 0.1 }\n')
    p = subprocess.run([sys.executable, "-m", "flightctl", "campaign", str(bad), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.count("\n") == 1
    assert f"{bad}: dispersions.initial.mach" in p.stderr and not (tmp_path / "o").exists()
    p = subprocess.run([sys.executable, "-m", "flightctl", "campaign-report", str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 2 and "holds no outcome rows" in p.stderr
    good = write_campaign(tmp_path, flights=1)
    p = subprocess.run([sys.executable, "-m", "flightctl", "campaign", str(good), "--out", str(tmp_path / "new"), "--resume"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--resume, but the directory holds no campaign" in p.stderr
    assert not (tmp_path / "new" / "outcomes").exists()


# ----------------------------------------------------------------------------- statistics


def synthetic_outcomes(tmp_path, n=100):
    """n rows of one pair: x = 0..n-1 dispersed, passing exactly when x < n/2 (a known driver),
    touchdown sink 1..n ft/s; the dataset written as the runner writes it."""
    from flightctl.analysis.campaign import _write_batch, row_schema

    c = build_campaign(spec(dispersions={"wind.steady_kt": {"dist": "uniform", "low": 0.0, "high": 80.0},
                                         "wind.turbulence": {"dist": "choice", "values": ["none", "light"]}}), "s.toml")
    rows = []
    for i in range(n):
        ok = i < n // 2
        rows.append({"campaign": "t", "scenario": "nominal", "controller": "smc", "index": i, "seed": 1,
                     "disp_wind.steady_kt": float(i), "disp_wind.turbulence": "none" if i % 2 else "light",
                     "status": "landed" if i < n - 3 else "crashed", "reason": "",
                     "td_sink_rate_fps": float(i + 1) if i < n - 3 else None, "td_keas_kt": 190.0,
                     "td_x_rwy_ft": 2000.0, "td_y_rwy_ft": 0.0, "all_limits_pass": ok,
                     **{f"pass_{k}": (i < n - 3) and (ok or k != "sink_rate_fps")
                        for k in ("x_rwy_ft", "y_rwy_ft", "sink_rate_fps", "keas_kt", "phi_deg", "beta_deg")}})
    (tmp_path / "outcomes").mkdir(parents=True)
    _write_batch(tmp_path, rows[:40], row_schema(c), "part-a.parquet")
    _write_batch(tmp_path, rows[40:], row_schema(c), "part-b.parquet")
    return rows


def test_summary_counts_rates_percentiles_and_drivers(tmp_path):
    from flightctl.analysis.campaign_report import write_campaign_report

    synthetic_outcomes(tmp_path, 100)
    summary, paths = write_campaign_report(tmp_path)
    (g,) = summary["groups"]
    assert (g["flights"], g["all_limits_pass"], g["pass_rate"]) == (100, 50, 0.5)
    assert g["statuses"] == {"crashed": 3, "landed": 97} and g["no_touchdown"] == 3
    assert g["limit_failures"]["sink_rate_fps"] == 47 and g["limit_failures"]["keas_kt"] == 0
    # Wilson 95 % of 50/100 by hand: centre 0.5, half = 1.96 sqrt(0.0025 + 1.96^2/40000) / (1 + 1.96^2/100)
    z = 1.959963984540054
    half = z * math.sqrt(0.25 / 100 + z * z / 40000) / (1 + z * z / 100)
    assert (g["wilson95_low"], g["wilson95_high"]) == pytest.approx((0.5 - half, 0.5 + half), abs=1e-12)
    assert g["wilson95_low"] == pytest.approx(0.4038, abs=1e-4)
    # sink 1..97 ft/s: numpy's linear percentile, p50 = 49, p1 = 1 + 0.01 * 96
    assert g["percentiles"]["sink_rate_fps"]["p50"] == 49.0
    assert g["percentiles"]["sink_rate_fps"]["p1"] == pytest.approx(1.96)
    top = g["drivers"][0]
    assert top["input"] == "wind.steady_kt" and top["spread"] == 1.0
    assert [b["pass"] for b in top["bins"]] == [20, 20, 10, 0, 0]
    assert top["logistic_coef_per_sigma"] > 2.0  # more wind, more failures
    turb = next(d for d in g["drivers"] if d["input"] == "wind.turbulence")
    assert [(b["value"], b["n"], b["pass"]) for b in turb["bins"]] == [("light", 50, 25), ("none", 50, 25)]
    vs = turb["logistic_coef_vs"]  # a choice enters the fit as indicators against its best value
    assert vs["reference"] == "light" and set(vs["coef"]) == {"none"} and abs(vs["coef"]["none"]) < 1.0
    assert json.loads(paths["json"].read_text())["groups"][0]["flights"] == 100
    page = paths["html"].read_text()
    assert page.count("<img ") == 2 and "50.0 %" in page


def test_logistic_fit_recovers_known_coefficients():
    """Outcomes drawn from a known logistic model: the fit returns its coefficients."""
    from flightctl.analysis.campaign_report import logistic_fit

    rng = np.random.default_rng(5)
    X = rng.standard_normal((20000, 2))
    p = 1.0 / (1.0 + np.exp(-(-1.0 + 1.5 * X[:, 0] + 0.0 * X[:, 1])))
    fail = rng.random(20000) < p
    b = logistic_fit(X, fail, ridge=0.0)
    assert b == pytest.approx([-1.0, 1.5, 0.0], abs=0.06)


def test_one_command_at_a_time_flies_into_a_directory(tmp_path):
    from flightctl.analysis.campaign import prepare_dir

    c = build_campaign(spec(flights=2), "a.toml", preflight=False)
    done, lock = prepare_dir(c, tmp_path / "out")  # as a running command holds it
    try:
        with pytest.raises(CampaignError, match="another flightctl command is flying into it"):
            run_campaign(c, tmp_path / "out", workers=1, show_progress=False)
    finally:
        os.close(lock)
    assert done == set() and json.loads((tmp_path / "out" / "campaign.json").read_text())["fingerprint"] == c.fingerprint()
