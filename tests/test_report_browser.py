"""The campaign report and the comparison report as a person sees them: each ``report.html``
opened in headless Chromium (Debian's package; tests/browser.py). Asserted: every figure loaded
(decoded, with a size), the page's tables are there, and the console has no error. A screenshot of
each page is saved; ``FLIGHTCTL_SCREENSHOTS`` keeps them in that directory, and
``FLIGHTCTL_CAMPAIGN_DIR`` (a campaign directory) replaces the synthetic campaign dataset.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import browser
from test_campaign import synthetic_outcomes

WHY_NOT = browser.unavailable_reason()
if WHY_NOT and os.environ.get("CI"):
    raise RuntimeError(f"the browser test cannot run in CI: {WHY_NOT}")  # .ci/run installs chromium
pytestmark = pytest.mark.skipif(WHY_NOT is not None, reason=WHY_NOT or "")

FIGURES = """() => Array.from(document.images).map(i => ({alt: i.alt, ok: i.complete && i.naturalWidth > 0,
                                                     w: i.naturalWidth, h: i.naturalHeight}))"""


def look(html: Path, shot: Path) -> list[dict]:
    """Open the page, wait for it, screenshot it whole; its figures and the console's errors."""
    with browser.open_page(width=1280, height=900) as page:
        page.goto(html.resolve().as_uri())
        page.wait_for_load_state("load")
        figures = page.evaluate(FIGURES)
        page.screenshot(path=str(shot), full_page=True)
        assert page.console.errors() == []
        assert page.locator("table").count() >= 1
    assert shot.stat().st_size > 10_000
    return figures


def _shots(tmp_path) -> Path:
    d = Path(os.environ.get("FLIGHTCTL_SCREENSHOTS") or tmp_path)
    d.mkdir(parents=True, exist_ok=True)
    return d


def test_campaign_report_in_a_browser(tmp_path):
    from flightctl.analysis.campaign_report import write_campaign_report

    d = Path(os.environ["FLIGHTCTL_CAMPAIGN_DIR"]) if os.environ.get("FLIGHTCTL_CAMPAIGN_DIR") else tmp_path / "campaign"
    if not os.environ.get("FLIGHTCTL_CAMPAIGN_DIR"):
        synthetic_outcomes(d, 100)
    summary, paths = write_campaign_report(d)
    figures = look(paths["html"], _shots(tmp_path) / "campaign-report.png")
    assert len(figures) == 2 * len(summary["groups"])  # touchdown scatter and drivers per pair
    assert all(f["ok"] and f["w"] > 300 and f["h"] > 200 for f in figures), figures


def test_comparison_report_in_a_browser(tmp_path):
    from flightctl.analysis.compare import compare

    _, paths = compare(["nominal"], ["pid"], tmp_path / "cmp", ["sim.t_max_s=5"], show_progress=False)
    figures = look(paths.html, _shots(tmp_path) / "comparison-report.png")
    assert len(figures) == len(paths.figures) and len(figures) >= 3
    assert all(f["ok"] and f["w"] > 300 for f in figures), figures
