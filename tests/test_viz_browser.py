"""The Rerun replay as a person sees it: ``flightctl replay --web`` serves two overlaid runs to
Rerun's web viewer, headless Chromium (Debian's package, WebGL on SwiftShader; tests/browser.py)
opens the printed address, waits for the data, moves the time cursor into the flight, opens every
tab of the blueprint by clicking its title and saves a screenshot of each. Asserted: a WebGL
renderer, the tabs of ``flightctl.viz.rerun.blueprint`` in order, both runs' colours drawn on every
tab that plots them, and no crash in the console.

``FLIGHTCTL_REPLAY_RUNS`` (run directories, ':'-separated) replaces the two short synthetic runs
and ``FLIGHTCTL_SCREENSHOTS`` keeps the screenshots in that directory: docs/rerun_replay.md shows
the seed-gust case made that way.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import browser
from test_viz_rerun import synthetic_run
from flightctl.viz import rerun as vz

WHY_NOT = browser.unavailable_reason()
if WHY_NOT and os.environ.get("CI"):
    raise RuntimeError(f"the browser test cannot run in CI: {WHY_NOT}")  # .ci/run installs chromium
pytestmark = pytest.mark.skipif(WHY_NOT is not None, reason=WHY_NOT or "")
FLIGHTCTL = Path(sys.executable).with_name("flightctl")
VIEWPORT = (1600, 1000) if os.environ.get("FLIGHTCTL_SCREENSHOTS") else (1280, 800)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def run_dirs(tmp_path):
    env = os.environ.get("FLIGHTCTL_REPLAY_RUNS")
    if env:
        return [Path(p) for p in env.split(":")]
    smc, pid = synthetic_run(controller="smc", seed=1), synthetic_run(n=2500, controller="pid", seed=2)
    for k in [c for c in pid.columns if c.startswith("ctl_")]:  # the PID run: no SMC internals
        del pid.columns[k]
    return [smc.save(tmp_path / "smc"), pid.save(tmp_path / "pid")]


def _tab_names(dirs) -> list[str]:
    from flightctl.flight.results import RunResult

    names = [vz.sanitize_name(d.resolve().name) for d in dirs]
    cols = {n: list(RunResult.load(d).columns) for n, d in zip(names, dirs)}
    internals = list(dict.fromkeys(t for t, _, _ in vz.timeseries_views(names, cols) if t.startswith("Internals")))
    return ["Flight", "Tracking", "Surfaces", "Air data and energy", *internals, "Events"]


def test_replay_in_the_web_viewer(run_dirs, tmp_path):
    shots = Path(os.environ.get("FLIGHTCTL_SCREENSHOTS") or tmp_path / "shots")
    shots.mkdir(parents=True, exist_ok=True)
    tabs = _tab_names(run_dirs)
    web, grpc = _free_port(), _free_port()
    # Ctrl-C (SIGINT) stops the server; a test run started in the background inherits SIGINT ignored,
    # so the server gets the default disposition back, as in a terminal
    server = subprocess.Popen([str(FLIGHTCTL), "replay", *map(str, run_dirs), "--web", "--web-port", str(web), "--grpc-port", str(grpc)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        line = server.stdout.readline()
        m = re.search(r"open (http://127\.0\.0\.1:\d+/\?url=\S+)", line)
        assert m, line + server.stderr.read() if server.poll() is not None else line
        t0 = time.monotonic()
        lap = lambda what: print(f"{time.monotonic() - t0:6.1f} s  {what}")  # noqa: E731 (the time each step took, with -s)
        with browser.open_page(*VIEWPORT) as page:
            page.goto(m.group(1))
            assert browser.webgl_renderer(page), "no WebGL in this Chromium"
            browser.rerun_wait_for_data(page)
            lap("data shown")
            browser.rerun_set_time(page, 0.55)
            png = browser.wait_until_still(page)
            centres = browser.rerun_tab_centres(page)
            assert len(centres) == len(tabs), (centres, tabs)
            run_colours = [tuple(vz._color(i)[:3]) for i in range(len(run_dirs))]
            for i, (name, (x, y)) in enumerate(zip(tabs, centres)):
                page.mouse.click(x, y)
                before, png = png, browser.wait_until_still(page, changed_from=png if i else None)
                assert i == 0 or browser.changed_px(png, before) > 5000, f"clicking the {name} tab changed nothing"
                lap(f"tab {name}")
                if name in ("Flight", "Tracking", "Surfaces", "Air data and energy"):
                    for rgb in run_colours:  # every run is drawn (trails, markers, curves in its colour)
                        n, t_draw = browser.colour_pixels(png, rgb), time.monotonic() + 40.0
                        while n <= 200 and time.monotonic() < t_draw:
                            # on a loaded machine the tab may still be drawing when the wait above
                            # times out (10 s): look again until that run's colour shows, for up to 40 s
                            png = browser.wait_until_still(page)
                            n = browser.colour_pixels(png, rgb)
                        assert n > 200, (name, rgb, n)
                (shots / f"{i}_{re.sub(r'[^a-z0-9]+', '_', name.lower()).strip('_')}.png").write_bytes(png)
            crashes = page.console.crashes() + [m for m in page.console.messages if browser.VIEWER_CRASH.search(m)]
            assert not crashes, crashes[:5]
    finally:
        server.send_signal(signal.SIGINT)
        out, _ = server.communicate(timeout=30)
    assert server.returncode == 0 and "stopped serving" in out
    assert len(list(shots.glob("*.png"))) >= len(tabs)
