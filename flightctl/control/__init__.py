"""The flight software's control layer (pure computation: no jsbsim, no rerun, no I/O but loading
its own data tables at construction).

  base           the interface every autopilot implements (:class:`Autopilot`, :class:`VirtualCommand`)
  pid            the gain-scheduled PID baseline
  smc_autopilot  the SMC/SMDO autopilot of the seed chapter's sec. 8.3
  smc            the sliding-mode library (observers, laws, differentiator)
  allocation     virtual commands to the seven surfaces: NASA's mixer, the constrained allocator
  effectiveness  the onboard control-effectiveness model (B_A)

The autopilot registry below is how every caller (command line, comparison, sweeps, benchmark)
builds an autopilot by name; only the autopilot differs between the runs of a comparison.
"""

from __future__ import annotations

from typing import Callable, Sequence

from flightctl.control.base import Autopilot


def _pid() -> Autopilot:
    from flightctl.control.pid import PidAutopilot

    return PidAutopilot()


def _smc() -> Autopilot:
    from flightctl.control.smc_autopilot import SmcAutopilot

    return SmcAutopilot()


AUTOPILOTS: dict[str, tuple[Callable[[], Autopilot], str]] = {
    "smc": (_smc, "cascaded SMC/SMDO (Shtessel et al., sec. 8.3)"),
    "pid": (_pid, "gain-scheduled PID baseline"),
}
"""name -> (factory, one-line description); the order is the default order of a comparison."""

DEFAULT_CONTROLLERS = tuple(AUTOPILOTS)


def autopilot_names() -> tuple[str, ...]:
    return tuple(AUTOPILOTS)


def make_autopilot(name: str) -> Autopilot:
    """A fresh autopilot by its registry name; ValueError naming the allowed names otherwise."""
    entry = AUTOPILOTS.get(name)
    if entry is None:
        raise ValueError(f"controller = {name!r} is not known; allowed: {', '.join(AUTOPILOTS)}")
    return entry[0]()


def parse_controllers(text: str | Sequence[str] | None) -> list[str]:
    if text is None:
        return list(DEFAULT_CONTROLLERS)
    items = text.split(",") if isinstance(text, str) else list(text)
    names = [s.strip() for s in items if s.strip()]
    if not names:
        raise ValueError(f"--controllers = {text!r}: give one or more of smc, pid (comma separated)")
    if len(set(names)) != len(names):
        raise ValueError(f"--controllers = {text!r}: a controller is listed twice")
    return names
