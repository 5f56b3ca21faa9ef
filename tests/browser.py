"""Headless Chromium for the tests that look at what a person sees (Rerun's web viewer, reports).

Debian's chromium (``/usr/bin/chromium``; ``.ci/run`` installs it with apt-get when it is missing)
driven by Playwright with ``executable_path`` (Playwright's own browser download is never used).
WebGL runs on SwiftShader's software Vulkan through ANGLE (``--use-angle=swiftshader
--enable-unsafe-swiftshader``); ``--disable-gpu`` would leave no WebGL at all. The machine's network
is closed: every background service that would reach out is off, and each browser gets a fresh
profile directory.

    with open_page(width=1600, height=1000) as page:
        page.goto(url)
        page.wait_for_timeout(...)
        page.screenshot(path=...)
        assert not page.crashes()     # console errors that mean the page broke
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

CHROMIUM = os.environ.get("FLIGHTCTL_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--no-sandbox",  # as root, in a container
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",  # WebGL in software
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--disable-quic",
    "--no-first-run", "--no-default-browser-check", "--disable-default-apps", "--disable-extensions",
    "--metrics-recording-only", "--mute-audio",
)
# console lines that mean the page (or its WebAssembly) broke, not a warning it survives
CRASH_PATTERNS = re.compile(r"panicked at|RuntimeError|unreachable|out of memory|Aborted|CONTEXT_LOST|WebGL.*lost|"
                            r"Uncaught|crash", re.IGNORECASE)


def unavailable_reason() -> str | None:
    """Why the browser tests cannot run here (None: they can)."""
    if not Path(CHROMIUM).exists():
        return f"{CHROMIUM} is missing (apt-get install chromium)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "the playwright package is missing (pip install -e '.[test]')"
    return None


@dataclass
class Console:
    """Everything the page said: console messages ("type: text") and uncaught page errors."""

    messages: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)

    def errors(self) -> list[str]:
        """Page errors and every console error (for pages that should say nothing wrong at all)."""
        return [f"pageerror: {e}" for e in self.page_errors] + [m for m in self.messages if m.startswith("error:")]

    def crashes(self) -> list[str]:
        """Page errors, and console errors or warnings that match ``CRASH_PATTERNS``."""
        bad = [f"pageerror: {e}" for e in self.page_errors]
        return bad + [m for m in self.messages if m.split(":", 1)[0] in ("error", "warning") and CRASH_PATTERNS.search(m)]


@contextlib.contextmanager
def open_page(width: int = 1600, height: int = 1000):
    """A page of a fresh headless Chromium, with ``page.console`` (a :class:`Console`)."""
    from playwright.sync_api import sync_playwright

    profile = tempfile.mkdtemp(prefix="flightctl-chromium-")
    try:
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True, args=list(CHROMIUM_ARGS),
                                                       viewport={"width": width, "height": height})
            try:
                page = ctx.pages[0] if ctx.pages else ctx.new_page()
                console = Console()
                page.on("console", lambda m: console.messages.append(f"{m.type}: {m.text}"))
                page.on("pageerror", lambda e: console.page_errors.append(str(e)))
                page.console = console
                yield page
            finally:
                ctx.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def webgl_renderer(page) -> str:
    """The WebGL renderer the page gets ('' if none): SwiftShader here."""
    return page.evaluate("""() => {
        const gl = document.createElement('canvas').getContext('webgl2') || document.createElement('canvas').getContext('webgl');
        if (!gl) return '';
        const info = gl.getExtension('WEBGL_debug_renderer_info');
        return String(info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
    }""")


# ----------------------------------------------------------------------------- Rerun's web viewer
# The viewer draws everything (egui) into one canvas: there is no DOM to query, so it is driven as
# a person would, by clicking what the screenshot shows. On a crash it logs "Rerun has crashed" and
# replaces the canvas with a message.
HEADER_PX = 36  # the viewer's header bar
VIEWER_CRASH = re.compile(r"Rerun has crashed|panicked at", re.IGNORECASE)


def _image(page):
    import io

    from PIL import Image

    return Image.open(io.BytesIO(page.screenshot())).convert("L")


def _runs(mask: list[bool], min_gap: int) -> list[tuple[int, int]]:
    """(first, last) index of the runs of True in ``mask``, runs closer than ``min_gap`` merged."""
    out: list[list[int]] = []
    for i, on in enumerate(mask):
        if on:
            if out and i - out[-1][1] <= min_gap:
                out[-1][1] = i
            else:
                out.append([i, i])
    return [(a, b) for a, b in out]


def rerun_tab_centres(page, y_range=(40, 60), min_gap_px: int = 11) -> list[tuple[int, int]]:
    """Screen centres of the tab titles of the viewer's top container (the row of text, icon first,
    just below the header bar, in light theme), left to right."""
    img = _image(page)
    w = img.width
    px = img.load()
    rows = range(*y_range)
    dark_cols = [any(px[x, y] < 200 for y in rows) for x in range(w)]
    dark_rows = [y for y in rows if sum(px[x, y] < 200 for x in range(0, w, 2)) > 3]
    y_mid = (dark_rows[0] + dark_rows[-1]) // 2 if dark_rows else sum(y_range) // 2
    return [((a + b) // 2, y_mid) for a, b in _runs(dark_cols, min_gap_px) if b - a > 8]


def rerun_time_bar(page) -> tuple[int, int, int] | None:
    """(x_start, x_end, y) of the collapsed time panel's bar (the long dark line in its bottom
    strip, shown once the recording has data), or None."""
    img = _image(page)
    px = img.load()
    best = None
    for y in range(img.height - 24, img.height):
        for a, b in _runs([px[x, y] < 100 for x in range(img.width)], 3):
            if img.width // 3 < b - a < img.width - 40 and (best is None or b - a > best[1] - best[0]):
                best = (a, b, y)
    return best


def rerun_wait_for_data(page, timeout_s: float = 90.0) -> tuple[int, int, int]:
    """Wait until the viewer shows the recording's time bar (its data arrived); its place."""
    import time

    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        bar = rerun_time_bar(page)
        if bar is not None:
            return bar
        page.wait_for_timeout(1000)
    raise TimeoutError(f"the viewer showed no data within {timeout_s:.0f} s")


def rerun_set_time(page, fraction: float) -> None:
    """Move the time cursor to ``fraction`` (0..1) of the timeline's range by clicking its bar."""
    x0, x1, y = rerun_wait_for_data(page)
    page.mouse.click(x0 + fraction * (x1 - x0), y)


def _grey(png: bytes):
    import io

    import numpy as np
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=np.int16)


def changed_px(a: bytes, b: bytes) -> int:
    """Pixels that differ between two screenshots below the header bar (its latency readout ticks)."""
    return int((abs(_grey(a)[HEADER_PX:] - _grey(b)[HEADER_PX:]) > 24).sum())


def wait_until_still(page, interval_ms: int = 1000, timeout_s: float = 10.0, max_changed_px: int = 1000,
                     changed_from: bytes | None = None) -> bytes:
    """Screenshots every ``interval_ms`` until two in a row differ in at most ``max_changed_px``
    pixels below the header bar (the page finished drawing), or ``timeout_s``; the last one (PNG
    bytes). ``changed_from``: first wait until the page differs from that screenshot (a click took
    effect)."""
    import time

    t_end = time.monotonic() + timeout_s
    last = page.screenshot()
    while changed_from is not None and changed_px(last, changed_from) <= max_changed_px and time.monotonic() < t_end:
        page.wait_for_timeout(interval_ms // 2)
        last = page.screenshot()
    while time.monotonic() < t_end:
        page.wait_for_timeout(interval_ms)
        shot = page.screenshot()
        if changed_px(shot, last) <= max_changed_px:
            return shot
        last = shot
    return last


def colour_pixels(png: bytes, rgb: tuple[int, int, int], tol: int = 40) -> int:
    """How many pixels of the PNG are within ``tol`` of the colour in every channel."""
    import io

    import numpy as np
    from PIL import Image

    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    return int(np.all(np.abs(a - np.asarray(rgb, dtype=np.int16)) <= tol, axis=-1).sum())
