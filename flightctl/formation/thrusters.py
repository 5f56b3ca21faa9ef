"""On-off jet thrusters and the pulse-width modulator with a dead band that drives them (seed sec. 8.5,
Fig. 8.12).

Each axis has a pair of thrusters of specific force ``a_max`` (one per direction). The modulator cycles
at 10 Hz: in every period ``T`` it fires one pulse, centred in the period, in the command's direction
and ``T |u| / a_max`` long, rounded to the driver's time quantum ``quantum_s``; a command at or above
``a_max`` keeps the thruster on for the whole period, and a command below the dead band ``dead_band``
fires nothing. Over one period the thrust then averages to the command within half a quantum's worth
of thrust, ``a_max quantum_s / (2 T)`` (the modulator's resolution), outside the dead band and below
saturation.

Quantities: commands and levels in km/tau^2 (the normalised specific force of eq. 8.63); the
constructor takes the physical values in m/s^2 and seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flightctl.formation.hill import KM_PER_TAU2_IN_MPS2

__all__ = ["PwmThrusters", "pulse_train"]


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


@dataclass(frozen=True)
class PwmThrusters:
    a_max_mps2: float = 5.0e-3
    period_s: float = 0.1
    quantum_s: float = 1.0e-3
    dead_band_mps2: float = 5.0e-5

    def __post_init__(self) -> None:
        _positive("a_max_mps2", self.a_max_mps2)
        _positive("period_s", self.period_s)
        _positive("quantum_s", self.quantum_s)
        if not (math.isfinite(self.dead_band_mps2) and 0.0 <= self.dead_band_mps2 < self.a_max_mps2):
            raise ValueError(f"dead_band_mps2 must lie in [0, a_max_mps2 = {self.a_max_mps2}), got {self.dead_band_mps2!r}")
        n = self.period_s / self.quantum_s
        if abs(n - round(n)) > 1e-9 * n:
            raise ValueError(f"quantum_s = {self.quantum_s} must divide period_s = {self.period_s}")
        object.__setattr__(self, "_ticks", int(round(n)))
        object.__setattr__(self, "_a", self.a_max_mps2 / KM_PER_TAU2_IN_MPS2)
        object.__setattr__(self, "_db", self.dead_band_mps2 / KM_PER_TAU2_IN_MPS2)

    @property
    def a_max_km_tau2(self) -> float:
        return self._a

    @property
    def dead_band_km_tau2(self) -> float:
        return self._db

    @property
    def resolution_km_tau2(self) -> float:
        """Largest difference between a period's mean thrust and the command it modulates."""
        return 0.5 * self._a / self._ticks

    def modulate(self, u: float) -> tuple[float, float]:
        """``(level, on_fraction)`` for the command ``u`` (km/tau^2): the thruster level fired
        (``+-a_max`` or 0) and the pulse's share of the period (a whole number of quanta)."""
        au = abs(u)
        if au < self._db or u != u:
            return 0.0, 0.0
        ticks = self._ticks
        n = min(ticks, int(au / self._a * ticks + 0.5))
        if n == 0:
            return 0.0, 0.0
        return (self._a if u > 0.0 else -self._a), n / ticks


def pulse_train(t_s, level, on_fraction, step_s: float, pulses_per_step: int) -> tuple[np.ndarray, np.ndarray]:
    """The pulses fired from samples ``t_s`` (each held ``step_s``: ``pulses_per_step`` pulses of
    ``level`` and share ``on_fraction`` of their period, centred in it) as (time, level) points that
    draw the train as a line: four per pulse, the edges 1 us wide."""
    T = step_s / pulses_per_step
    ts, ys = [], []
    for tk, lv, fr in zip(t_s, level, on_fraction):
        if fr <= 0.0 or lv == 0.0:
            continue
        for j in range(pulses_per_step):
            c = tk + (j + 0.5) * T
            a, b = c - 0.5 * fr * T, c + 0.5 * fr * T
            ts += [a - 1e-6, a, b, b + 1e-6]
            ys += [0.0, lv, lv, 0.0]
    return np.asarray(ts, dtype=np.float64), np.asarray(ys, dtype=np.float64)
