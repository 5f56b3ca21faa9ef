"""Comparison report (flightctl.analysis.report, flightctl.analysis.compare) on small synthetic runs: every figure and
table is present, the numbers are flightctl.analysis.metrics' (checked against closed forms), writing is
atomic, and `flightctl report` rebuilds a report from saved runs without flying.
No JSBSim here except the last smoke test (skipped when no controller is available)."""

from __future__ import annotations

import csv
import json
import math
import re

import numpy as np
import pytest

from flightctl.analysis import metrics as M
from flightctl.analysis import report as R
from flightctl.flight.parts.recorder import STATE_COLUMNS, SURFACE_COLUMNS
from flightctl.flight.results import RunResult

DT = 0.1
T_END = 30.0
T_TD = 25.0
GUST_T0, GUST_T1 = 5.0, 8.0
SMC_NZ_ERR = 0.05  # constant error: RMS = max = 0.05 g
PID_NZ_AMP = 0.2  # 0.2 sin(2 pi t / 5): RMS over whole periods = 0.2 / sqrt(2) (trapezoid is exact)
PID_SINK = 7.0  # fails sink_rate_fps <= 5
HAC = {"x_exit_ft": -38000.0, "rf_ft": 13500.0, "k_ftpdeg2": 0.175, "side": -1}


def make_run(scenario: str, controller: str, gust: bool = True) -> RunResult:
    t = np.round(np.arange(0.0, T_END + DT / 2, DT), 10)
    n = len(t)
    cols = {c: np.zeros(n) for c in STATE_COLUMNS + SURFACE_COLUMNS}
    cols["t_s"] = t
    cols["phase"] = np.where(t < 10.0, 4.0, 6.0)
    cols["x_rwy_ft"] = -50000.0 + 2000.0 * t
    cols["y_rwy_ft"] = 100.0 * np.cos(t / 5.0)
    cols["h_rwy_ft"] = np.maximum(5000.0 - 200.0 * t, 5.0)
    cols["keas_kt"] = 300.0 - 4.0 * t
    cols["nz_cmd_g"] = np.ones(n)
    if controller == "smc":
        cols["nz_g"] = np.full(n, 1.0 + SMC_NZ_ERR)
    else:
        cols["nz_g"] = 1.0 + PID_NZ_AMP * np.sin(2.0 * np.pi * t / 5.0)
    cols["phi_cmd_deg"] = 10.0 * np.sin(t / 3.0)
    cols["phi_deg"] = cols["phi_cmd_deg"] + (0.5 if controller == "smc" else 1.0)
    cols["r_cmd_dps"] = np.zeros(n)
    cols["vtas_fps"] = np.full(n, 600.0)
    # the yaw-rate reference is r_cmd plus the coordinated-turn rate at the flown bank (theta 0 here)
    r_turn = np.degrees(32.174 * np.sin(np.radians(cols["phi_deg"])) / 600.0)
    cols["r_dps"] = r_turn + (0.1 if controller == "smc" else 0.3)
    cols["alpha_deg"] = 8.0 + np.where((t >= GUST_T0) & (t <= GUST_T1), 10.0, 0.0) * gust
    cols["wind_down_fps"] = np.where((t >= GUST_T0) & (t <= GUST_T1), -50.0, 0.0) * gust
    for s in M.SURFACES:
        cols[f"{s}_cmd_deg"] = np.zeros(n)
        cols[f"{s}_pos_deg"] = np.zeros(n)
    cols["left_wing_flap_cmd_deg"] = 5.0 * np.sin(t)
    cols["left_wing_flap_pos_deg"] = 5.0 * np.sin(t - 0.05)
    cols["left_upper_body_flap_pos_deg"] = np.full(n, -10.0)
    cols["left_lower_body_flap_pos_deg"] = np.full(n, 10.0)
    if controller == "pid":
        cols["rudder_cmd_deg"] = np.full(n, 35.0)
        cols["rudder_pos_deg"] = np.full(n, 29.8)  # within 0.5 deg of the +30 stop all flight
    if controller == "smc":
        cols["ctl_sigma_pitch"] = np.exp(-t)
        cols["ctl_s_roll"] = 0.1 * np.cos(t)
        cols["ctl_dhat_pitch"] = np.where(t > GUST_T0, 1.0, 0.0)
    events = [{"t_s": 0.0, "kind": "phase", "text": "phase OUTER_GLIDESLOPE"}]
    if gust:
        events += [{"t_s": GUST_T0, "kind": "gust_start", "text": "on"}, {"t_s": GUST_T1, "kind": "gust_end", "text": "off"}]
    td = {"t_s": T_TD, "sink_rate_fps": 2.0 if controller == "smc" else PID_SINK, "keas_kt": 190.0,
          "x_rwy_ft": 2000.0, "y_rwy_ft": 5.0, "phi_deg": 1.0, "theta_deg": 8.0, "alpha_deg": 9.0,
          "beta_deg": 0.5, "heading_error_deg": 0.2, "vground_fps": 320.0}
    events.append({"t_s": T_TD, "kind": "touchdown", "text": "touchdown"})
    summary = {"status": "landed", "reason": "", "scenario": scenario, "controller": controller, "seed": 1,
               "touchdown": td, "events": events, "metadata": {"controller": controller}}
    if controller == "smc":
        summary["hac"] = dict(HAC)
    from flightctl.guidance import PHASE_NAMES

    return RunResult(columns=cols, summary=summary, phase_names=list(PHASE_NAMES))


def small_matrix():
    return [make_run("gusty", "pid"), make_run("gusty", "smc"), make_run("calm", "smc", gust=False),
            make_run("calm", "pid", gust=False)]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    paths = R.write_report(small_matrix(), out)
    return out, paths


EXPECTED_FIGS = {
    "gusty": ["tracking", "surfaces", "internals-smc", "gust", "groundtrack", "profiles"],
    "calm": ["tracking", "surfaces", "internals-smc", "groundtrack", "profiles"],  # no gust window
}


def test_report_contains_every_figure_and_table(built):
    out, paths = built
    html = paths.html.read_text()
    md = paths.markdown.read_text()
    for sc, kinds in EXPECTED_FIGS.items():
        for k in kinds:
            fig_id = f"fig-{sc}-{k}"
            assert f"id='{fig_id}'" in html, fig_id
            png = out / "figures" / f"{sc}-{k}.png"
            assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
            assert f"](figures/{sc}-{k}.png)" in md
        seg_html = html.split(f"id='case-{sc}'")[1].split("id='case-")[0]
        assert len(re.findall(r"src='data:image/png;base64,[A-Za-z0-9+/=]{100,}'", seg_html)) == len(kinds)
        for title, fn in R.TABLES:  # the faults table only where a run has a fault (none here)
            assert seg_html.count(f"<h3>{title}</h3><table>") == (0 if fn is R.table_faults else 1), title
    # self-contained: no file references in the html
    assert "figures/" not in html and "src='http" not in html
    assert len(list((out / "figures").glob("*.png"))) == sum(map(len, EXPECTED_FIGS.values()))
    assert (out / "metrics.csv").is_file() and (out / "metrics.json").is_file()
    # nothing temporary left beside the output
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


def test_numbers_are_the_metrics_modules_closed_forms(built):
    out, _ = built
    data = json.loads((out / "metrics.json").read_text())
    case = next(c for c in data["cases"] if c["scenario"] == "gusty")
    assert case["controllers"] == ["smc", "pid"]  # smc first: ratios are smc / pid
    for run in small_matrix()[:2]:
        ctl = run.summary["controller"]
        assert case["metrics"][ctl] == json.loads(json.dumps(M.run_metrics(run, gust_t0_s=GUST_T0)))
    m = case["metrics"]
    assert m["smc"]["tracking"]["nz"]["rms"] == pytest.approx(SMC_NZ_ERR, rel=1e-12)
    assert m["pid"]["tracking"]["nz"]["rms"] == pytest.approx(PID_NZ_AMP / math.sqrt(2), rel=1e-9)  # [0, 25] s
    assert m["pid"]["gust_window"]["tracking"]["nz"]["rms"] == pytest.approx(PID_NZ_AMP / math.sqrt(2), rel=1e-9)
    assert (m["pid"]["gust_window"]["t0_s"], m["pid"]["gust_window"]["t1_s"]) == (GUST_T0, GUST_T0 + 20.0)
    ratio = SMC_NZ_ERR / (PID_NZ_AMP / math.sqrt(2))  # 0.3536 -> smc better by 2.83x
    nz = case["comparisons"][0]["channels"]["nz"]["whole"]["rms"]
    assert nz["ratio"] == pytest.approx(ratio, rel=1e-9)
    assert any(h.startswith(f"Nz (whole flight): smc better by {1 / ratio:.2f}x") for h in case["headline"])
    assert any(h.startswith("roll angle (whole flight): smc better by 2.00x") for h in case["headline"])
    assert any(h.startswith("yaw rate (gust window): smc better by 3.00x") for h in case["headline"])
    assert "touchdown within all limits: smc yes, pid no (1 of 6 limits failed)" in case["headline"]
    assert not any(h.startswith("caution") for h in case["headline"])  # both landed
    # the CSV holds the same numbers
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    row = next(r for r in rows if (r["scenario"], r["controller"], r["scope"], r["group"], r["item"], r["metric"])
               == ("gusty", "pid", "whole", "tracking", "nz", "rms"))
    assert float(row["value"]) == pytest.approx(PID_NZ_AMP / math.sqrt(2), rel=1e-9)


def test_touchdown_and_surface_tables(built):
    out, paths = built
    cases = {c.scenario: c for c in R.build_cases(small_matrix())}
    head, rows = R.table_touchdown(cases["gusty"])
    assert head == ["limit", "smc value", "pid value", "smc", "pid"]
    sink = next(r for r in rows if "sink_rate_fps" in r[0])
    assert sink == ["sink_rate_fps <= 5 ft/s", "2.00", f"{PID_SINK:.2f}", "pass", "FAIL"]
    assert all(r[3] == "pass" for r in rows)  # smc within every limit
    _, srows = R.table_surfaces(cases["gusty"])
    rud = {r[0]: r for r in srows if r[1] == "rudder"}
    assert rud["pid"][5] == "100.0" and rud["pid"][7] == "100.0" and rud["smc"][5] == "0.0"
    # left wing flap 5 sin(t - 0.05): mean |rate| = travel / time = 5 * mean|cos| -> 2/pi * 5 over whole periods
    lwf = next(r for r in srows if r[:2] == ["smc", "left_wing_flap"])
    assert float(lwf[2]) == pytest.approx(5.0 * 2.0 / math.pi, rel=0.02)
    html = paths.html.read_text()
    assert "<td class=\"fail\">FAIL</td>" in html


def test_atomic_nothing_half_written(tmp_path, monkeypatch):
    out = tmp_path / "rep"

    def boom(*a, **k):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(R, "fig_profiles", boom)
    with pytest.raises(RuntimeError, match="figure failed"):
        R.write_report(small_matrix(), out)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_report_cli_rebuilds_from_saved_runs_without_flying(tmp_path, monkeypatch):
    from flightctl import cli
    from flightctl.flight import loop

    dirs = []
    for run in small_matrix()[:2]:
        d = tmp_path / "runs" / f"{run.summary['scenario']}-{run.summary['controller']}"
        run.save(d)
        dirs.append(str(d))

    def no_flying(*a, **k):
        raise AssertionError("the report must not fly")

    monkeypatch.setattr(loop, "fly", no_flying)
    assert cli.main(["report", *dirs, "--out", str(tmp_path / "rep")]) == 0
    html = (tmp_path / "rep" / "report.html").read_text()
    assert "id='fig-gusty-gust'" in html
    assert cli.main(["report", str(tmp_path / "nope"), "--out", str(tmp_path / "rep2")]) == 2


def test_gust_window_from_loop_events():
    run = make_run("g", "smc")
    assert R.gust_window(run) == (GUST_T0, GUST_T0 + 20.0)
    assert R.gust_spans(run) == [(GUST_T0, GUST_T1)]
    assert R.gust_window(make_run("c", "smc", gust=False)) is None


def test_hac_outline_is_tangent_to_the_guidance_spiral():
    from flightctl.guidance import geometry as geo

    for side in (1, -1):
        hac = dict(HAC, side=side)
        x, y = R.hac_outline(hac, n=37)
        th = np.linspace(0.0, 360.0, 37)
        xc, yc = hac["x_exit_ft"], side * hac["rf_ft"]
        assert (x[0], y[0]) == pytest.approx((hac["x_exit_ft"], 0.0), abs=1e-6)  # exit on the centreline
        for xi, yi, t in zip(x, y, th):
            r = math.hypot(xi - xc, yi - yc)
            assert r == pytest.approx(geo.hac_radius_ft(t, hac["rf_ft"], hac["k_ftpdeg2"]), rel=1e-12)
            psi = geo.hac_tangent_heading_deg(xi, yi, xc, yc, side)
            assert geo.turn_remaining_deg(psi, side) % 360.0 == pytest.approx(t % 360.0, abs=1e-6)


def test_compare_matrix_saves_runs_and_reports(tmp_path, monkeypatch):
    """Orchestration with a stand-in flight (loop.fly replaced): every pair flown once, saved
    under runs/<scenario>-<controller>/, the report read back from those directories."""
    from flightctl import control
    from flightctl.analysis import compare
    from flightctl.flight import loop

    flown = []

    class Stub:
        def __init__(self, name):
            self.name = name

    def fake_fly(scenario, autopilot, progress=None, **k):
        flown.append((scenario.name, autopilot.name, scenario.sim.t_max_s))
        return make_run(scenario.name, autopilot.name, gust=scenario.name == "seed-gust")

    monkeypatch.setattr(loop, "fly", fake_fly)
    monkeypatch.setattr(R, "draw_case", lambda case: [])  # figures are tested above; keep this fast
    monkeypatch.setattr(control, "make_autopilot", lambda n: Stub(n) if n in ("smc", "pid") else (_ for _ in ()).throw(ValueError(n)))
    mres, paths = compare.compare(None, None, tmp_path / "cmp", overrides=["sim.t_max_s=300"], show_progress=False,
                                  seeds=(), maneuvers=False)
    assert sorted(flown) == sorted((s, c, 300.0) for s in ("nominal", "seed-gust") for c in ("smc", "pid"))
    for s in ("nominal", "seed-gust"):
        for c in ("smc", "pid"):
            assert (tmp_path / "cmp" / "runs" / f"{s}-{c}" / "summary.json").is_file()
    html = paths.html.read_text()
    assert "id='case-nominal'" in html and "id='case-seed-gust'" in html
    cases = {c["scenario"]: c for c in json.loads(paths.json.read_text())["cases"]}
    assert cases["seed-gust"]["metrics"]["smc"]["gust_window"]["t0_s"] == GUST_T0
    assert cases["nominal"]["metrics"]["smc"]["gust_window"] is None
    assert cases["nominal"]["runs"]["pid"]["run_dir"] == str(tmp_path / "cmp" / "runs" / "nominal-pid")
    with pytest.raises(ValueError):
        compare.run_matrix(["nominal"], ["smc"], tmp_path / "x", jobs=0)


def test_smoke_compare_flies_jsbsim(tmp_path):
    from flightctl import cli

    ctl = "smc"
    out = tmp_path / "smoke"
    rc = cli.main(["compare", "nominal", "--controllers", ctl, "--set", "sim.t_max_s=5", "--out", str(out),
                   "--no-progress"])
    assert rc == 0  # the flight timed out after 5 s: a result, not a failure of the command
    assert (out / "runs" / f"nominal-{ctl}" / "timeseries.parquet").is_file()
    assert "id='fig-nominal-tracking'" in (out / "report.html").read_text()
