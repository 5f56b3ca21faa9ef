"""Rerun visualisation (flightctl.viz.rerun): recordings written, verified and read back.

References: the recording must pass the Rerun CLI's own check (``rerun rrd verify``, rerun-sdk
0.41) and the values read back with the SDK's recording reader (``rerun.chunk.RrdReader``) must
equal the RunResult's columns, sample for sample, each column at the entity and instance index
documented in docs/rerun.md (one entity per group, one instance per column; NaN kept); the attitude quaternion must rotate the nose
to the closed-form direction (cos theta cos psi, -cos theta sin psi, sin theta) in the world
frame documented in the module (x fwd, y left, z up).
"""

from __future__ import annotations

import math
import subprocess
import sys
from argparse import ArgumentParser
from pathlib import Path

import numpy as np
import pytest

from flightctl.viz import rerun as vz
from flightctl.guidance import PHASE_NAMES
from flightctl.flight.results import RunResult
from flightctl.core.runway import RUNWAYS

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

RERUN_CLI = Path(sys.executable).with_name("rerun")
KSC15 = RUNWAYS["KSC15"]
N_NAN = 25


def synthetic_run(n: int = 3000, rate_hz: float = 50.0, seed: int = 0, controller: str = "smc") -> RunResult:
    """A plausible straight-in final: outer glideslope (20.5 deg to -6500 ft), pull-up onto the
    1.5 deg inner glideslope (aim +1000 ft), flare, touchdown near x = 1500 ft, at 450 ft/s."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate_hz
    v_fps = 450.0
    x = -24000.0 + v_fps * t * (27000.0 / (v_fps * t[-1]))  # ends at +3000 ft
    h_ogs = math.tan(math.radians(20.5)) * (-6500.0 - x)
    h_igs = math.tan(math.radians(1.5)) * (1000.0 - x)
    h = np.maximum(np.maximum(h_ogs, h_igs), 5.0)
    y = 40.0 * np.exp(-t / 20.0) * np.cos(0.3 * t)
    phase = np.where(x < -9000, 4, np.where(x < -4000, 5, np.where(h > 60, 6, np.where(h > 5.01, 7, 8)))).astype(np.float64)
    c = {
        "t_s": t, "phase": phase, "x_rwy_ft": x, "y_rwy_ft": y, "h_rwy_ft": h,
        "keas_kt": 300.0 - 100.0 * (t / t[-1]) ** 2, "mach": 0.45 - 0.15 * t / t[-1],
        "qbar_psf": 300.0 - 150.0 * (t / t[-1]) ** 2, "alpha_deg": 4.0 + 8.0 * t / t[-1],
        "beta_deg": 0.3 * np.sin(0.7 * t), "phi_deg": 5.0 * np.sin(0.2 * t),
        "theta_deg": -16.0 + 26.0 * t / t[-1], "psi_deg": 144.0 + 2.0 * np.sin(0.1 * t),
        "psi_rwy_deg": 2.0 * np.sin(0.1 * t), "p_dps": np.cos(0.2 * t), "q_dps": 0.4 * np.sin(0.5 * t),
        "r_dps": 0.2 * np.cos(0.1 * t), "nz_g": 0.94 + 0.05 * rng.standard_normal(n), "nz_cmd_g": np.full(n, 0.94),
        "phi_cmd_deg": 5.0 * np.sin(0.2 * t - 0.1), "r_cmd_dps": np.zeros(n), "speedbrake_cmd_deg": 20.0 - 5.0 * t / t[-1],
        "gear_pos_norm": np.clip((t - 45.0) / 5.0, 0.0, 1.0),
        "wind_north_fps": -10.0 + np.sin(t), "wind_east_fps": 5.0 + 0.0 * t, "wind_down_fps": np.where((t > 10) & (t < 14), 15.0, 0.0),
        "alpha_imposed_active": ((t > 10) & (t < 14)).astype(np.float64),
    }
    for k, s in enumerate(vz.SURFACES):
        c[f"{s}_cmd_deg"] = 3.0 * np.sin(0.3 * t + k)
        c[f"{s}_pos_deg"] = 3.0 * np.sin(0.3 * t + k - 0.05)
    for ax in ("p", "q", "r"):
        c[f"ctl_sigma_{ax}"] = 0.1 * rng.standard_normal(n)
        c[f"ctl_dhat_{ax}"] = 0.01 * np.cumsum(rng.standard_normal(n)) / math.sqrt(n)
    c["ctl_dhat_q"][:N_NAN] = np.nan  # an estimate not yet defined: the middle instance of ctl/dhat is NaN
    i_td = int(np.argmax(phase == 8))
    events = [{"t_s": float(t[0]), "kind": "phase", "text": "OUTER_GLIDESLOPE"}]
    for k in range(1, n):
        if phase[k] != phase[k - 1]:
            events.append({"t_s": float(t[k]), "kind": "phase", "text": PHASE_NAMES[int(phase[k])]})
    events += [
        {"t_s": 10.0, "kind": "gust_start", "text": "alpha-imposed gust 4 s"},
        {"t_s": 14.0, "kind": "gust_end", "text": "gust over"},
        {"t_s": float(t[i_td]), "kind": "touchdown", "text": "main gear contact"},
        {"t_s": float(t[-1]), "kind": "status", "text": "landed"},
    ]
    summary = {
        "scenario": "synthetic_final", "controller": controller, "status": "landed",
        "touchdown": {"t_s": float(t[i_td]), "sink_rate_fps": 2.4, "keas_kt": 196.0, "x_rwy_ft": float(x[i_td]),
                      "y_rwy_ft": float(y[i_td]), "phi_deg": 0.3, "theta_deg": 9.8, "beta_deg": 0.1, "heading_error_deg": 0.4},
        "events": sorted(events, key=lambda e: e["t_s"]),
    }
    return RunResult(columns=c, summary=summary, phase_names=list(PHASE_NAMES))


def read_recording(path: Path) -> dict[str, dict]:
    """Entity path -> {"t_s": array, component name: list of per-row values} (temporal), and
    "static:<path>" -> {component: values} for static chunks, via rerun.chunk.RrdReader."""
    out: dict[str, dict] = {}
    for chunk in RrdReader(path).stream():
        rb = chunk.to_record_batch()
        key = ("static:" if chunk.is_static else "") + chunk.entity_path
        d = out.setdefault(key, {})
        for fname in rb.schema.names:
            if fname.startswith("rerun.controls"):
                continue
            col = rb.column(fname)
            if fname == vz.TIMELINE:
                vals = col.cast("int64").to_numpy() * 1e-9
                d["t_s"] = np.concatenate((d.get("t_s", np.empty(0)), vals))
            elif fname == "log_time":
                continue
            else:
                d.setdefault(fname, []).extend(col.to_pylist())
    return out


def series(data: dict, name: str, column: str, columns) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, values) of one RunResult column read back from its group entity and instance index;
    every row of the entity must hold exactly one instance per column of the group."""
    ent, i = vz.timeseries_instance(name, column, columns)
    got = data["/" + ent]
    k = len(vz.group_columns(columns)[vz.column_group(column)])
    rows = got["Scalars:scalars"]
    assert all(len(v) == k for v in rows), f"{ent}: rows without {k} instances"
    return got["t_s"], np.array([v[i] for v in rows], dtype=np.float64)


def check_every_column(data: dict, name: str, result: RunResult, atol_t: float = 1e-9) -> None:
    """Every column of the run (but t_s) reads back sample for sample at its documented place, and
    the run's time-series entities are exactly its groups."""
    cols = list(result.columns)
    expected = {f"/runs/{name}/ts/{g}" for g in vz.group_columns(cols)}
    present = {k for k in data if k.startswith(f"/runs/{name}/ts/")}
    assert present == expected, sorted(present ^ expected)
    for col, values in result.columns.items():
        if col == "t_s":
            continue
        t, v = series(data, name, col, cols)
        assert len(t) == len(result), col
        np.testing.assert_allclose(t, result["t_s"], atol=atol_t, rtol=0, err_msg=col)
        np.testing.assert_array_equal(v, values, err_msg=col)


def rrd_verify(path: Path) -> subprocess.CompletedProcess:
    if not RERUN_CLI.exists():
        pytest.skip(f"rerun CLI not found beside {sys.executable}")
    return subprocess.run([str(RERUN_CLI), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def run_smc():
    return synthetic_run(controller="smc")


@pytest.fixture(scope="module")
def saved_single(tmp_path_factory, run_smc):
    path = tmp_path_factory.mktemp("rrd") / "smc.rrd"
    rec = rr.RecordingStream(vz.APPLICATION_ID)
    rec.save(str(path), default_blueprint=vz.blueprint(["smc"], run_smc.columns))
    vz.log_run(rec, run_smc, KSC15, "smc")
    rec.flush()
    rec.disconnect()
    return path, read_recording(path)


def test_saved_recording_passes_rerun_verify(saved_single):
    path, _ = saved_single
    proc = rrd_verify(path)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_every_column_reads_back_sample_for_sample(saved_single, run_smc):
    _, data = saved_single
    check_every_column(data, "smc", run_smc)  # ns-resolution timeline
    # the NaN rows of the middle instance survive, and its neighbours stay aligned
    _, dq = series(data, "smc", "ctl_dhat_q", run_smc.columns)
    assert np.isnan(dq[:N_NAN]).all() and not np.isnan(dq[N_NAN:]).any()
    _, dr = series(data, "smc", "ctl_dhat_r", run_smc.columns)
    np.testing.assert_array_equal(dr[:N_NAN], run_smc["ctl_dhat_r"][:N_NAN])


def test_series_styles_per_instance(saved_single, run_smc):
    """Static SeriesLines of a group entity: one name, colour and width per instance, in the
    instance order (commands lighter and thinner)."""
    _, data = saved_single
    for group, members in vz.group_columns(run_smc.columns).items():
        style = data[f"static:/runs/smc/ts/{group}"]
        assert style["SeriesLines:names"][0] == [f"smc: {c}" for c in members], group
        assert style["SeriesLines:widths"][0] == [1.0 if "_cmd" in c else 1.5 for c in members], group
        assert len(style["SeriesLines:colors"][0]) == len(members)
    colors = data["static:/runs/smc/ts/nz"]["SeriesLines:colors"][0]
    assert colors[0] != colors[1]  # command and response drawn apart


def test_scalar_entities_carry_the_scalars_descriptor(saved_single):
    """Every time-series entity holds one Scalars:scalars component typed rerun.components.Scalar
    of archetype rerun.archetypes.Scalars, as rr.Scalars.columns makes it (what the viewer plots)."""
    path, _ = saved_single
    seen = set()
    for chunk in RrdReader(path).stream():
        if chunk.is_static or "/ts/" not in chunk.entity_path:
            continue
        field = chunk.to_record_batch().schema.field("Scalars:scalars")
        meta = field.metadata
        assert meta[b"rerun:component_type"] == b"rerun.components.Scalar", chunk.entity_path
        assert meta[b"rerun:archetype"] == b"rerun.archetypes.Scalars", chunk.entity_path
        assert str(field.type) == "list<item: double>"
        seen.add(chunk.entity_path)
    assert seen == {f"/runs/smc/ts/{g}" for g in vz.group_columns(synthetic_run().columns)}


def test_documented_entity_paths(saved_single, run_smc):
    _, data = saved_single
    cols = run_smc.columns
    assert vz.timeseries_entity("smc", "nz_cmd_g") == "runs/smc/ts/nz"
    # the instance order of docs/rerun.md: commands first, then responses; ctl groups by name
    for col, place in (("nz_cmd_g", ("runs/smc/ts/nz", 0)), ("nz_g", ("runs/smc/ts/nz", 1)),
                       ("phi_cmd_deg", ("runs/smc/ts/roll", 0)), ("phi_deg", ("runs/smc/ts/roll", 1)),
                       ("r_dps", ("runs/smc/ts/yaw_rate", 1)), ("beta_deg", ("runs/smc/ts/aero_angles", 1)),
                       ("qbar_psf", ("runs/smc/ts/qbar", 0)), ("psi_deg", ("runs/smc/ts/attitude", 2)),
                       ("alpha_imposed_active", ("runs/smc/ts/wind", 3)),
                       ("left_wing_flap_cmd_deg", ("runs/smc/ts/surfaces/wing_flaps", 0)),
                       ("left_wing_flap_pos_deg", ("runs/smc/ts/surfaces/wing_flaps", 1)),
                       ("right_wing_flap_pos_deg", ("runs/smc/ts/surfaces/wing_flaps", 3)),
                       ("rudder_pos_deg", ("runs/smc/ts/surfaces/rudder", 1)),
                       ("ctl_sigma_q", ("runs/smc/ts/ctl/sigma_pqr", 1)), ("ctl_dhat_r", ("runs/smc/ts/ctl/dhat_pqr", 2))):
        assert vz.timeseries_instance("smc", col, cols) == place, col
    with pytest.raises(ValueError, match="'ctl_s_q'"):
        vz.timeseries_instance("smc", "ctl_s_q", cols)
    for static in ("/", "/scene/runway/surface", "/scene/runway/markings", "/scene/runway/centreline", "/scene/approach/ogs",
                   "/scene/approach/igs", "/scene/approach/aim_points", "/scene/labels", "/scene/approach/hac_left",
                   "/scene/approach/hac_right", "/runs/smc/vehicle/attitude/body", "/runs/smc/vehicle/attitude/marker",
                   "/runs/smc/vehicle/tag", "/runs/smc/trail"):
        assert "static:" + static in data, static
    n = len(run_smc)
    veh = data["/runs/smc/vehicle"]
    assert len(veh["t_s"]) == n
    pos = np.array([v[0] for v in veh["Transform3D:translation"]])
    np.testing.assert_allclose(pos, np.stack((run_smc["x_rwy_ft"], -run_smc["y_rwy_ft"], run_smc["h_rwy_ft"]), axis=1), rtol=1e-6, atol=1e-3)
    quat = np.array([v[0] for v in data["/runs/smc/vehicle/attitude"]["Transform3D:quaternion"]])
    np.testing.assert_allclose(quat, vz.attitude_quaternions_xyzw(run_smc["phi_deg"], run_smc["theta_deg"], run_smc["psi_rwy_deg"]),
                               atol=1e-6)
    # the chase view's body is the true 29.5 ft, the overview's marker MARKER_SCALE times that
    for part, scale in (("body", 1.0), ("marker", vz.MARKER_SCALE)):
        v = np.array(data[f"static:/runs/smc/vehicle/attitude/{part}"]["Mesh3D:vertex_positions"][0])
        assert v[:, 0].max() - v[:, 0].min() == pytest.approx(29.5 * scale, rel=1e-5), part
    # wind decimated to 5 Hz: one arrow per 0.2 s bin, at the vehicle, labelled with its speed
    wind = data["/runs/smc/vehicle/wind"]
    assert len(wind["t_s"]) == math.floor(run_smc["t_s"][-1] * 5.0) + 1
    w0 = vz.wind_world(run_smc["wind_north_fps"][:1], run_smc["wind_east_fps"][:1], run_smc["wind_down_fps"][:1], KSC15.heading_true_deg)[0]
    np.testing.assert_allclose(wind["Arrows3D:vectors"][0][0], w0 * vz.WIND_SCALE_FT_PER_FPS, rtol=1e-5)
    assert wind["Arrows3D:labels"][0] == [f"wind {np.linalg.norm(w0) * 3600 / 6076.115:.0f} kt"]
    # runway rectangle: KSC15 is 15000 ft x 300 ft
    corners = np.array(data["static:/scene/runway/surface"]["Mesh3D:vertex_positions"][0])
    assert corners[:, 0].max() - corners[:, 0].min() == pytest.approx(15000.0)
    assert corners[:, 1].max() - corners[:, 1].min() == pytest.approx(300.0)


def test_events_text_log(saved_single, run_smc):
    _, data = saved_single
    ev = data["/runs/smc/events"]
    expected = run_smc.summary["events"]
    assert len(ev["t_s"]) == len(expected)
    np.testing.assert_allclose(ev["t_s"], [e["t_s"] for e in expected], atol=1e-9)
    texts = [v[0] for v in ev["TextLog:text"]]
    td = next(s for s in texts if s.startswith("smc [touchdown]"))
    assert "2.40 ft/s sink" in td and "196.0 KEAS" in td
    assert "smc [status] landed" in texts
    assert sum(s.startswith("smc [phase]") for s in texts) == 5


def test_two_runs_overlay_distinguishable_by_name(tmp_path):
    runs = [synthetic_run(controller="smc", seed=1), synthetic_run(n=2000, controller="pid", seed=2)]
    for k in [c for c in runs[1].columns if c.startswith("ctl_")]:  # the PID has no SMC internals
        del runs[1].columns[k]
    dirs = []
    for r, nm in zip(runs, ("smc", "pid")):
        dirs.append(r.save(tmp_path / nm))
    path = tmp_path / "both.rrd"
    vz.replay(dirs, save=path, spawn=False)
    assert rrd_verify(path).returncode == 0
    data = read_recording(path)
    for r, nm in zip(runs, ("smc", "pid")):
        # every column at its place, sample counts per run (3000 / 2000), phase surviving the
        # parquet round trip (stored as names, read back as codes), only the SMC with ctl groups
        check_every_column(data, nm, r)
        assert "static:/runs/" + nm + "/vehicle/attitude/body" in data
        assert data[f"static:/runs/{nm}/ts/nz"]["SeriesLines:names"][0] == [f"{nm}: nz_cmd_g", f"{nm}: nz_g"]
    assert "/runs/smc/ts/ctl/dhat_pqr" in data and not any(k.startswith("/runs/pid/ts/ctl") for k in data)
    _, h_smc = series(data, "smc", "h_rwy_ft", runs[0].columns)
    _, h_pid = series(data, "pid", "h_rwy_ft", runs[1].columns)
    assert len(h_smc) == 3000 and len(h_pid) == 2000
    assert len(RrdReader(path).blueprints()) == 1


def test_replay_same_directory_names_made_unique(tmp_path):
    r = synthetic_run(n=200)
    a, b = r.save(tmp_path / "a" / "run"), r.save(tmp_path / "b" / "run")
    path = tmp_path / "dup.rrd"
    vz.replay([a, b], save=path)
    data = read_recording(path)
    assert "/runs/run/ts/nz" in data and "/runs/run_2/ts/nz" in data


def test_unwritable_save_path_warns_once_and_flight_continues(tmp_path, run_smc):
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("")
    warnings: list[str] = []
    s = vz.LiveStreamer("save", blocker / "x.rrd", name="smc", warn=warnings.append)
    assert not s.enabled
    for k in range(0, 1000, 100):  # the loop keeps pushing: silently ignored
        s.push({c: v[k:k + 100] for c, v in run_smc.columns.items()})
    s.close(run_smc)
    assert len(warnings) == 1 and "rerun streaming (save) disabled" in warnings[0] and "\n" not in warnings[0]
    assert s.rows_pushed == 0


def test_connect_to_nothing_warns_fast(run_smc):
    import socket

    with socket.socket() as sock:  # a port with no listener
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    warnings: list[str] = []
    s = vz.LiveStreamer("connect", f"rerun+http://127.0.0.1:{port}/proxy", warn=warnings.append)
    s.push({c: v[:10] for c, v in run_smc.columns.items()})
    assert not s.enabled and len(warnings) == 1 and "no Rerun viewer/server" in warnings[0]


def test_spawn_without_display_warns(monkeypatch):
    if not sys.platform.startswith("linux"):
        pytest.skip("display check is Linux-only")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    warnings: list[str] = []
    s = vz.LiveStreamer("spawn", warn=warnings.append)
    assert not s.enabled and "no display" in warnings[0]


@pytest.mark.parametrize("send_interval_s", [0.0, 60.0])  # a send per push / everything batched until close
def test_live_stream_to_file_matches_run(tmp_path, run_smc, send_interval_s):
    path = tmp_path / "live.rrd"
    warnings: list[str] = []
    s = vz.LiveStreamer("save", path, name="live", phase_names=run_smc.phase_names, warn=warnings.append,
                        send_interval_s=send_interval_s)
    n, step = len(run_smc), 50
    for k in range(0, n, step):
        s.push({c: v[k:k + step] for c, v in run_smc.columns.items()})
    s.close(run_smc)
    assert s.enabled and not warnings and s.rows_pushed == n
    assert rrd_verify(path).returncode == 0
    data = read_recording(path)
    check_every_column(data, "live", run_smc)
    assert len(data["/runs/live/vehicle"]["t_s"]) == n
    # the same 5 Hz wind decimation as log_run, across push boundaries
    assert len(data["/runs/live/vehicle/wind"]["t_s"]) == math.floor(run_smc["t_s"][-1] * 5.0) + 1
    assert len(data["/runs/live/events"]["t_s"]) == len(run_smc.summary["events"])
    assert "static:/runs/live/trail" in data
    assert s.sends == (len(range(0, n, step)) if send_interval_s == 0.0 else 2)  # first push sends at once


def test_attitude_quaternion_nose_direction():
    """World <- body rotation: the nose (1, 0, 0) goes to (cos th cos psi, -cos th sin psi, sin th)."""
    phi, th, psi = np.array([30.0, -10.0, 70.0]), np.array([10.0, -20.0, 5.0]), np.array([45.0, -120.0, 170.0])
    q = vz.attitude_quaternions_xyzw(phi, th, psi)
    x, y, z, w = q.T
    nose = np.stack((1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)), axis=1)
    tr, pr = np.radians(th), np.radians(psi)
    np.testing.assert_allclose(nose, np.stack((np.cos(tr) * np.cos(pr), -np.cos(tr) * np.sin(pr), np.sin(tr)), axis=1), atol=1e-12)
    # right wing (0, -1, 0 in FLU) goes down for a positive bank at zero pitch and heading
    q = vz.attitude_quaternions_xyzw(np.array([30.0]), np.array([0.0]), np.array([0.0]))
    x, y, z, w = q[0]
    right_wing_z = -(2 * (y * z + w * x))
    assert right_wing_z == pytest.approx(-math.sin(math.radians(30.0)))


def test_wind_world_axes():
    """A wind blowing along the runway heading (144 deg true) is +x; blowing 90 deg right of it is
    -y in the world (y left); a downdraft is -z."""
    h = math.radians(KSC15.heading_true_deg)
    w = vz.wind_world([10 * math.cos(h), 10 * math.cos(h + math.pi / 2)], [10 * math.sin(h), 10 * math.sin(h + math.pi / 2)], [0.0, 3.0],
                      KSC15.heading_true_deg)
    np.testing.assert_allclose(w, [[10.0, 0.0, 0.0], [0.0, -10.0, -3.0]], atol=1e-12)


def test_hac_spiral_exit_and_radius():
    """Spiral HAC (guidance geometry): exit on the centreline at x_exit, R(theta) = Rf + k theta^2."""
    g = vz.ApproachGeometry()
    for side in (-1, 1):
        tr = vz.hac_ground_track(g, side, n=5)  # theta = 0, 90, ..., 360
        np.testing.assert_allclose(tr[0], [g.hac_x_exit_ft, 0.0], atol=1e-9)
        r = np.hypot(tr[:, 0] - g.hac_x_exit_ft, tr[:, 1] - side * g.hac_rf_ft)
        np.testing.assert_allclose(r, g.hac_rf_ft + g.hac_k_ftpdeg2 * np.array([0, 90, 180, 270, 360.0]) ** 2)
        # a quarter turn before the exit the vehicle is abeam the centre, upstream (x < x_exit)
        assert tr[1, 0] < g.hac_x_exit_ft and tr[1, 1] == pytest.approx(side * g.hac_rf_ft)


def test_scene_draws_the_approach_the_guidance_flew():
    """summary["approach"] (the flown OGS angle and the wind-shifted aim points) replaces the profile's
    glideslope in the drawn geometry; a summary without it, or with a bad value, leaves the profile's."""
    g = vz.ApproachGeometry()
    hac = {"x_exit_ft": -28000.0, "rf_ft": g.hac_rf_ft, "k_ftpdeg2": g.hac_k_ftpdeg2, "side": -1}
    flown = vz._flown_geometry(g, hac, {"gamma_ogs_deg": 21.9, "x_aim_ogs_ft": -5960.0, "x_aim_igs_ft": 1540.0})
    assert (flown.gamma_ogs_deg, flown.x_aim_ogs_ft, flown.x_aim_igs_ft) == (21.9, -5960.0, 1540.0)
    assert (flown.hac_x_exit_ft, flown.hac_side) == (-28000.0, -1)
    for approach in (None, {}, {"gamma_ogs_deg": 95.0, "x_aim_ogs_ft": 0.0, "x_aim_igs_ft": 0.0},
                     {"gamma_ogs_deg": 21.9, "x_aim_ogs_ft": float("nan"), "x_aim_igs_ft": 0.0}):
        same = vz._flown_geometry(g, None, approach)
        assert (same.gamma_ogs_deg, same.x_aim_ogs_ft, same.x_aim_igs_ft) == (g.gamma_ogs_deg, g.x_aim_ogs_ft, g.x_aim_igs_ft)


def test_bad_input_one_line_errors(run_smc):
    with pytest.raises(ValueError, match="run name 'a/b'"):
        vz.log_run(rr.RecordingStream("x"), run_smc, KSC15, "a/b")
    with pytest.raises(ValueError, match="sink = 'tcp'"):
        vz.LiveStreamer("tcp")
    with pytest.raises(ValueError, match="hac_side"):
        vz.ApproachGeometry(hac_side=2)


def test_cli_hooks_choose_the_sink(tmp_path):
    from flightctl.cli import commands

    p = ArgumentParser()
    commands.add_rerun_args(p)
    assert commands.open_stream(p.parse_args([])) is None
    warnings: list[str] = []
    s = commands.open_stream(p.parse_args(["--rerun-save", str(tmp_path / "f.rrd")]), name="smc", warn=warnings.append)
    assert s.sink == "save" and s.enabled and not warnings
    s.close()
    assert p.parse_args(["--rerun-connect"]).rerun_connect == vz.DEFAULT_CONNECT_URL
    assert p.parse_args(["--rerun-serve"]).rerun_serve == 9876 and p.parse_args(["--rerun-serve", "9100"]).rerun_serve == 9100
    with pytest.raises(SystemExit):
        p.parse_args(["--rerun-serve", "abc"])
    with pytest.raises(SystemExit):
        p.parse_args(["--rerun", "--rerun-save", "x.rrd"])
    from flightctl.cli.main import build_parser

    a = build_parser().parse_args(["replay", "r1", "r2", "--save", "o.rrd"])
    assert a.run_dirs == ["r1", "r2"] and a.save == "o.rrd"


def _free_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_stream_over_grpc_then_server_dies_warns_once(run_smc):
    """A live gRPC stream to a server process; when the server goes away mid-flight the streamer
    warns once and disables itself, and later pushes are ignored (the flight goes on)."""
    port = _free_port()
    code = (
        "import sys, time, rerun as rr\n"
        f"r = rr.RecordingStream('srv'); print(r.serve_grpc(grpc_port={port}), flush=True)\n"
        "sys.stdin.read()\n"
    )
    srv = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    try:
        url = srv.stdout.readline().strip()
        assert url.endswith(f":{port}/proxy"), url
        warnings: list[str] = []
        s = vz.LiveStreamer("connect", url, name="smc", warn=warnings.append, send_interval_s=0.0)
        for k in range(0, 1000, 100):
            s.push({c: v[k:k + 100] for c, v in run_smc.columns.items()})
        assert s.enabled and s.rows_pushed == 1000 and not warnings
        srv.stdin.close()  # the server exits
        srv.wait(timeout=30)
        for k in range(1000, 3000, 100):
            s.push({c: v[k:k + 100] for c, v in run_smc.columns.items()})
        assert not s.enabled and len(warnings) == 1 and "rerun streaming (connect) disabled" in warnings[0]
        assert s.rows_pushed < 3000
        s.close(run_smc)
        assert len(warnings) == 1
    finally:
        if srv.poll() is None:
            srv.kill()
            srv.wait(timeout=10)
        srv.stdout.close()


def test_serve_sink_reports_its_url(run_smc):
    port = _free_port()
    lines: list[str] = []
    s = vz.LiveStreamer("serve", port, name="smc", warn=lines.append)
    s.push({c: v[:500] for c, v in run_smc.columns.items()})
    assert s.enabled and s.url.endswith(f":{port}/proxy")
    assert len(lines) == 1 and f"rerun --connect {s.url}" in lines[0]
    s.close(run_smc)
    assert s.enabled and s.rows_pushed == 500


def test_replay_cli_errors_are_one_line(tmp_path, capsys, monkeypatch):
    from flightctl.cli import main

    assert main(["replay", str(tmp_path / "missing"), "--save", str(tmp_path / "o.rrd")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a run directory" in err
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if sys.platform.startswith("linux"):
        assert main(["replay", str(tmp_path)]) == 2  # no --save: would spawn a viewer
        assert "no display" in capsys.readouterr().err


def test_push_block_matches_push_of_columns(tmp_path, run_smc):
    """push_block(rows, names) records exactly what push({name: column}) records: every column
    sample for sample, also when a block names the columns in another order."""
    path = tmp_path / "block.rrd"
    s = vz.LiveStreamer("save", path, name="blk", phase_names=run_smc.phase_names, send_interval_s=0.0)
    names = list(run_smc.columns)
    table = np.stack([run_smc[c] for c in names], axis=1)
    n, step = len(run_smc), 400
    for i, k in enumerate(range(0, n, step)):
        if i % 2:
            s.push_block(table[k:k + step], names)
        else:  # reversed column order
            s.push_block(table[k:k + step, ::-1], names[::-1])
    s.close(run_smc)
    assert s.enabled and s.rows_pushed == n
    data = read_recording(path)
    check_every_column(data, "blk", run_smc)
    bad = vz.LiveStreamer("save", tmp_path / "bad.rrd", name="bad", warn=lambda m: None)
    bad.push_block(table[:10, :3], names)  # 3 columns for all the names: disabled, no exception
    assert not bad.enabled and "push_block" in bad.error


def test_flight_streamed_to_a_file_reads_back_equal_to_its_time_series(tmp_path):
    """A real flight streamed to a file through the loop (push_block at the recording rate, one
    row per autopilot step): every recorded column reads back equal to the flight's time series,
    and every row made it into the file."""
    from flightctl.control.pid import PidAutopilot
    from flightctl.flight.loop import fly
    from flightctl.flight.scenario import apply_overrides, load_scenario

    sc = apply_overrides(load_scenario("nominal"), ["sim.t_max_s=5.0"])
    path = tmp_path / "flight.rrd"
    s = vz.LiveStreamer("save", path, name="pid", phase_names=PHASE_NAMES, runway=KSC15)
    r = fly(sc, PidAutopilot(), streamer=s)
    s.close(r)
    assert s.enabled and s.rows_pushed == len(r) == 5 * 60 + 1 and s.sends >= 1
    data = read_recording(path)
    check_every_column(data, "pid", r)
    assert len(data["/runs/pid/vehicle"]["t_s"]) == len(r)
    assert len(RrdReader(path).blueprints()) == 1  # with the views of the flight's columns


def test_file_without_rows_still_has_its_blueprint(tmp_path):
    """A file streamer closed before any push: the scene and one blueprint are in the file."""
    path = tmp_path / "empty.rrd"
    s = vz.LiveStreamer("save", path, name="smc")
    s.close()
    assert s.enabled and rrd_verify(path).returncode == 0
    assert len(RrdReader(path).blueprints()) == 1
    assert "static:/scene/runway/surface" in read_recording(path)


# the quantities the issue asks to see (command and response where there is one)
REQUIRED = ("nz_cmd_g", "nz_g", "phi_cmd_deg", "phi_deg", "r_cmd_dps", "r_dps", "alpha_deg", "beta_deg", "keas_kt", "qbar_psf",
            "h_rwy_ft", "speedbrake_cmd_deg", *(f"{s}_{k}_deg" for s in vz.SURFACES for k in ("cmd", "pos")))


@pytest.fixture(scope="module")
def seed_gust_recording(tmp_path_factory):
    """The seed chapter's gust case (25 deg alpha imposed for 3 s at 185 s) flown by the SMC/SMDO
    through the loop, streamed to a file; cut at 190 s, just after the gust."""
    from flightctl.control.smc_autopilot import SmcAutopilot
    from flightctl.flight.loop import fly
    from flightctl.flight.scenario import apply_overrides, load_scenario

    sc = apply_overrides(load_scenario("seed-gust"), ["sim.t_max_s=190.0"])
    path = tmp_path_factory.mktemp("gust") / "seed-gust.rrd"
    s = vz.LiveStreamer("save", path, name="smc", phase_names=PHASE_NAMES, runway=KSC15)
    r = fly(sc, SmcAutopilot(), streamer=s)
    s.close(r)
    assert s.enabled and s.rows_pushed == len(r)
    return path, r, read_recording(path)


def test_seed_gust_recording_reads_back_column_for_column(seed_gust_recording):
    path, r, data = seed_gust_recording
    assert rrd_verify(path).returncode == 0
    check_every_column(data, "smc", r)
    cols = list(r.columns)
    sliding = [c for c in cols if c.startswith("ctl_sigma_")]
    estimates = [c for c in cols if c.startswith("ctl_dhat_")]
    assert sliding and estimates  # the SMC's sliding variables and disturbance estimates
    for col in (*REQUIRED, *sliding, *estimates):
        t, v = series(data, "smc", col, cols)
        assert len(t) == len(r) == 190 * 60 + 1, col
        np.testing.assert_array_equal(v, r[col], err_msg=col)
    # it is the gust case: the imposed-alpha flag is on for 3 s (one row per 1/60 s) in the file
    t, on = series(data, "smc", "alpha_imposed_active", cols)
    assert t[on > 0.5].min() == pytest.approx(185.0, abs=0.02) and np.sum(on > 0.5) == pytest.approx(3 * 60, abs=2)
    assert len(RrdReader(path).blueprints()) == 1


def test_blueprint_views_reference_the_recorded_entities(seed_gust_recording):
    """Every time-series view of the blueprint names entities of the recording, and every
    required quantity (and each ctl group) is shown by some view."""
    _, r, data = seed_gust_recording
    views = vz.timeseries_views(["smc"], r.columns)
    shown = {p for _, _, paths in views for p in paths}
    assert shown <= {k for k in data if k.startswith(("/runs/", "/limits/"))}, sorted(shown - set(data))
    for col in REQUIRED:
        assert "/" + vz.timeseries_entity("smc", col) in shown, col
    for g in vz.group_columns(r.columns):
        if g.startswith("ctl/"):
            assert f"/runs/smc/ts/{g}" in shown, g
    tabs = {tab for tab, _, _ in views}
    assert tabs == {"Tracking", "Surfaces", "Air data and energy", "Internals: smc"}
    titles = [t for _, t, _ in views]
    assert titles[:3] == [s.title for s in vz.TRACKING]
    # the seed's Figs. 8.8-8.10: sliding variables and estimates by channel, each in its unit
    for fig in ("[Fig. 8.8]", "[Fig. 8.9]", "[Fig. 8.10]"):
        assert sum(t.endswith(fig) for t in titles) == 3, fig
    assert not any(t.startswith("Autopilot ") for t in titles)  # every SMC telemetry column has its plot


def test_energy_reference_is_the_guidances_range_to_go():
    """E = h + V^2/(2g); its reference E_nom(rtg) with the TAEM guidance's range to go: on the final
    -x, on the HAC the spiral arc left plus the exit's distance, pi/180 (Rf th + k th^3/3) - x_exit
    (flightctl.guidance.geometry), before it TaemGuidance.predicted_rtg."""
    from flightctl.guidance import PHASE_NAMES, profiles as pr
    from flightctl.guidance.taem import TaemGuidance

    assert vz.energy_ft([1000.0], [322.0])[0] == pytest.approx(1000.0 + 322.0 ** 2 / (2 * 32.174))
    ref = vz.EnergyReference(side=-1, phase_names=PHASE_NAMES)
    ph = {n: float(PHASE_NAMES.index(n)) for n in ("ACQUISITION", "HEADING_ALIGNMENT", "OUTER_GLIDESLOPE")}
    # a point on the left spiral with 90 deg of turn left: a quarter turn before the exit, abeam the centre
    th = 90.0
    r = pr.HAC_RF_FT + pr.HAC_K_FTPDEG2 * th * th
    x_hac, y_hac = pr.X_HAC_EXIT_FT - r, -pr.HAC_RF_FT
    arc = math.pi / 180.0 * (pr.HAC_RF_FT * th + pr.HAC_K_FTPDEG2 * th ** 3 / 3.0)
    taem = TaemGuidance(side=-1)
    rtg = ref.range_to_go_ft(np.array([-20000.0, x_hac, -150000.0]), np.array([3.0, y_hac, 90000.0]),
                             np.array([ph["OUTER_GLIDESLOPE"], ph["HEADING_ALIGNMENT"], ph["ACQUISITION"]]))
    np.testing.assert_allclose(rtg, [20000.0, arc - pr.X_HAC_EXIT_FT, taem.predicted_rtg(-150000.0, 90000.0, -1)[0]], rtol=1e-9)
    np.testing.assert_allclose(ref.energy_ref_ft(np.array([-20000.0]), np.array([0.0]), np.array([ph["OUTER_GLIDESLOPE"]])),
                               [pr.energy_nominal_ft(20000.0)])


def test_runway_markings_lie_on_the_runway():
    """FAA precision markings: every rectangle inside the 15,000 x 300 ft runway, centreline stripes of
    120 ft every 200 ft from 400 ft to 400 ft before the end, aiming points 1,000 ft from each end."""
    rects = vz.runway_markings(KSC15)
    L, hw = KSC15.length_ft, KSC15.width_ft / 2
    assert all(0 <= x0 < x1 <= L and -hw <= y0 < y1 <= hw for x0, x1, y0, y1 in rects)
    stripes = [r for r in rects if r[2] == -1.5 and r[3] == 1.5]
    assert len(stripes) == int((L - 800 - 120) // 200) + 1 and all(r[1] - r[0] == 120.0 for r in stripes)
    aims = sorted({(r[0], r[1]) for r in rects if r[1] - r[0] == 150.0 and abs(r[2]) >= 35.0 and 500 < r[0] < L - 500})
    assert aims == [(1000.0, 1150.0), (L - 1150.0, L - 1000.0)]


def test_limits_and_touchdown_marker(saved_single, run_smc):
    """Surface plots draw NASA's position limits (flightctl.vehicle.surfaces) over the run; the
    touchdown marker stands at the touchdown point, appears at the touchdown time and carries its
    numbers."""
    from flightctl.vehicle.surfaces import LIMITS_DEG, SURFACE_ORDER

    _, data = saved_single
    nasa = dict(zip(SURFACE_ORDER, LIMITS_DEG))
    for key, surface in (("wing_flaps", "left_wing_flap"), ("upper_body_flaps", "left_upper_body_flap"),
                         ("lower_body_flaps", "right_lower_body_flap"), ("rudder", "rudder")):
        lim = data[f"/limits/{key}"]
        assert lim["Scalars:scalars"][0] == list(nasa[surface]) and lim["t_s"][-1] == pytest.approx(run_smc["t_s"][-1])
    td = run_smc.summary["touchdown"]
    label = data["/runs/smc/touchdown/label"]
    assert label["t_s"][0] == pytest.approx(td["t_s"])
    assert label["Points3D:labels"][0][0].startswith("smc touchdown: 2.40 ft/s sink, 196.0 KEAS")
    pin = np.array(label["Points3D:positions"][0][0])
    assert pin[0] == pytest.approx(td["x_rwy_ft"], abs=1e-3) and pin[1] == pytest.approx(-td["y_rwy_ft"], abs=1e-3)


def test_replay_align_touchdown(tmp_path):
    """--align touchdown: every run also on time_to_touchdown = t - t_touchdown (0 at each run's
    touchdown), the time panel on that timeline; a run that neither touched down nor crashed is bad
    input (one line naming the run)."""
    a, b = synthetic_run(controller="smc", seed=1), synthetic_run(n=2500, controller="pid", seed=2)
    dirs = [a.save(tmp_path / "smc"), b.save(tmp_path / "pid")]
    path = tmp_path / "td.rrd"
    out = vz.replay(dirs, save=path, align="touchdown")
    assert out.run_names == ["smc", "pid"]
    for chunk in RrdReader(path).stream():
        if chunk.entity_path in ("/runs/smc/ts/height", "/runs/pid/ts/height") and not chunk.is_static:
            rb = chunk.to_record_batch()
            run = a if "smc" in chunk.entity_path else b
            t = rb.column(vz.TIMELINE).cast("int64").to_numpy() * 1e-9
            ttd = rb.column(vz.TIMELINE_TOUCHDOWN).cast("int64").to_numpy() * 1e-9
            np.testing.assert_allclose(ttd, t - run.summary["touchdown"]["t_s"], atol=1e-9)
    bp = RrdReader(path).blueprints()
    assert len(bp) == 1
    b.summary.pop("touchdown")
    b.summary["status"] = "timeout"
    with pytest.raises(ValueError, match=r"run .*pid2: no touchdown to align on \(status timeout\)"):
        vz.replay([dirs[0], b.save(tmp_path / "pid2")], save=tmp_path / "x.rrd", align="touchdown")


def test_replay_cli_web_and_align_options(tmp_path, capsys):
    from flightctl.cli import main
    from flightctl.cli.main import build_parser

    a = build_parser().parse_args(["replay", "r1", "--web", "--web-port", "9100", "--grpc-port", "9101", "--align", "touchdown"])
    assert a.web and a.web_port == 9100 and a.grpc_port == 9101 and a.align == "touchdown"
    d = synthetic_run(n=200).save(tmp_path / "run")
    assert main(["replay", str(d), "--web", "--save", str(tmp_path / "o.rrd")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--web" in err and not (tmp_path / "o.rrd").exists()
    assert main(["replay", str(d), "--web", "--web-port", "70000"]) == 2
    assert "--web-port = 70000 is out of range" in capsys.readouterr().err
