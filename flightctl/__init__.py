"""flightctl: HL-20 lifting-body flight-control testbed on JSBSim.

Pure-computation layers (guidance, autopilots, observers, allocation) live in
modules that import neither ``jsbsim`` nor ``rerun`` and do no file I/O; the
JSBSim edge is :mod:`flightctl.sim`.
"""

from pathlib import Path

__version__ = "0.1.0"

PROJECT_ROOT = Path(__file__).resolve().parent.parent
AIRCRAFT_DIR = PROJECT_ROOT / "aircraft"
SCENARIO_DIR = PROJECT_ROOT / "scenarios"
