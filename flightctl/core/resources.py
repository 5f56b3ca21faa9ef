"""The data the package carries: the JSBSim aircraft folder, the shipped scenarios and campaigns.

In the repository they stay at the top level (``aircraft/``, ``scenarios/``, ``campaigns/``); the
build maps them into the package as ``flightctl.aircraft``, ``flightctl.scenarios`` and
``flightctl.campaigns`` (``pyproject.toml``,
``[tool.setuptools.package-dir]``), so a wheel carries them and an editable install sees the
checkout's folders. All are found through :mod:`importlib.resources`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def _package_dir(package: str) -> Path:
    try:
        root = resources.files(package)
    except ModuleNotFoundError as exc:
        raise FileNotFoundError(f"package data {package} is missing from this installation ({exc})") from None
    path = Path(str(root))
    if not path.is_dir():
        raise FileNotFoundError(f"package data {package} is not a directory on disk: {root}")
    return path


def aircraft_dir() -> Path:
    """The folder that holds ``hl20/hl20.xml`` (JSBSim's aircraft path)."""
    return _package_dir("flightctl.aircraft")


def scenario_dir() -> Path:
    """The folder of the shipped ``*.toml`` scenarios."""
    return _package_dir("flightctl.scenarios")


def campaign_dir() -> Path:
    """The folder of the shipped ``*.toml`` dispersion campaigns."""
    return _package_dir("flightctl.campaigns")
