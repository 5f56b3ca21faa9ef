"""The force-free relative ellipse of the seed chapter, eqs. 8.64-8.67, in normalised time tau.

    x_c = r sin(tau + theta)                                              (8.64)
    y_c = 2 r cos(tau + theta)                                            (8.65)
    z_c = m r sin(tau + theta) + 2 n r cos(tau + theta)                   (8.66)

r sets the size (km), theta the starting angle on the path, m and n the slopes of the path's plane;
at tau = 0 these and their derivatives are the initial conditions of eq. 8.67. The case study
(sec. 8.5) flies the reference with r = 0.5 km and starts the follower on the same ellipse with
r = 0.6 km, m = sqrt(3), n = 0, theta = pi/2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Ellipse", "REFERENCE", "FOLLOWER_START"]


@dataclass(frozen=True)
class Ellipse:
    r_km: float
    m: float = math.sqrt(3.0)
    n: float = 0.0
    theta_rad: float = math.pi / 2.0

    def state(self, tau: float) -> tuple[float, float, float, float, float, float]:
        """(x, y, z) in km and their tau-derivatives in km/tau at ``tau`` (8.64-8.66)."""
        a = tau + self.theta_rad
        s, c = math.sin(a), math.cos(a)
        r, m, n = self.r_km, self.m, self.n
        return (r * s, 2.0 * r * c, m * r * s + 2.0 * n * r * c,
                r * c, -2.0 * r * s, m * r * c - 2.0 * n * r * s)

    def initial_state(self) -> tuple[float, float, float, float, float, float]:
        """Eq. 8.67: the state at tau = 0."""
        return self.state(0.0)


REFERENCE = Ellipse(0.5)
FOLLOWER_START = Ellipse(0.6)
