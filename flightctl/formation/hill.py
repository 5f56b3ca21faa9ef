"""The normalised Hill (Clohessy-Wiltshire) equations of the seed chapter, eq. 8.63, and their exact
discrete-time solution.

Time is tau = n t, n the leader's mean motion; lengths are km, rates km per unit tau, specific
forces km per unit tau squared (force per unit mass divided by n^2, "a length dimension").
x is radial (out from the Earth), y along the track, z normal to the orbit plane:

    x'' - 2 y' - 3 x = u_x + d_x
    y'' + 2 x'       = u_y + d_y                                          (8.63)
    z''      +   z   = u_z + d_z

The chapter prints the third line as ``z'' + z'``; the force-free ellipse (8.66) solves it only with
``+ z`` (the out-of-plane harmonic motion of Hill's equations), which is what is integrated here.

:class:`HillPlant` advances the state over one step ``h`` exactly for a control held constant and the
chapter's sine disturbance (one matrix exponential of the augmented system at construction; plain
floats in ``step``), and it applies a train of thruster pulses exactly to third order in the pulse
width (see :meth:`HillPlant.pulse_matrices`).
"""

from __future__ import annotations

import math

import numpy as np

ORBIT_PERIOD_S = 100.7 * 60.0  # the leader's orbit, seed sec. 8.5
MEAN_MOTION_RPS = 2.0 * math.pi / ORBIT_PERIOD_S  # n, rad/s
TAU_S = 1.0 / MEAN_MOTION_RPS  # seconds per unit of tau: 961.6 s (seed sec. 8.5)
KM_PER_TAU2_IN_MPS2 = 1000.0 * MEAN_MOTION_RPS**2  # 1 km/tau^2 of specific force in m/s^2
KM_PER_TAU_IN_MPS = 1000.0 * MEAN_MOTION_RPS  # 1 km/tau of velocity in m/s

# state order: x, y, z (km), x', y', z' (km/tau)
A_HILL = np.array([
    [0, 0, 0, 1, 0, 0],
    [0, 0, 0, 0, 1, 0],
    [0, 0, 0, 0, 0, 1],
    [3, 0, 0, 0, 2, 0],
    [0, 0, 0, -2, 0, 0],
    [0, 0, -1, 0, 0, 0],
], dtype=float)
B_HILL = np.vstack([np.zeros((3, 3)), np.eye(3)])


def hill_rhs(state, u, d) -> list[float]:
    """Right-hand side of (8.63): the state's derivative for specific forces ``u`` and ``d``."""
    x, _y, z, vx, vy, vz = state
    return [vx, vy, vz, 2.0 * vy + 3.0 * x + u[0] + d[0], -2.0 * vx + u[1] + d[1], -z + u[2] + d[2]]


class HillPlant:
    """Exact step of (8.63) over ``h_tau`` with a held control and the disturbance
    ``d_i(tau) = amp_i sin(omega tau + phase)``.

    ``step(state, tau, u)`` returns the state at ``tau + h_tau`` for ``u`` (km/tau^2) held over the
    step; ``step_pulses(state, tau, a, w)`` for ``N`` equal pulses of level ``a`` and width ``w`` (tau)
    centred in the ``N`` equal periods that make up the step (see :meth:`pulse_matrices`).
    """

    def __init__(self, h_tau: float, dist_amp_km=(0.5, 0.5, 0.5), dist_omega=0.6, dist_phase=0.0,
                 pulses_per_step: int = 1) -> None:
        h = float(h_tau)
        if not (math.isfinite(h) and h > 0.0):
            raise ValueError(f"h_tau must be a finite number > 0, got {h_tau!r}")
        self.h_tau = h
        self.dist_amp_km = tuple(float(a) for a in dist_amp_km)
        self.dist_omega = float(dist_omega)
        self.dist_phase = float(dist_phase)
        self.pulses_per_step = int(pulses_per_step)
        from scipy.linalg import expm

        # augmented system [state(6), s, c, u(3)]: s' = omega c, c' = -omega s, u' = 0; the
        # disturbance is amp*s with s = sin(omega tau + phase), c = cos(...)
        w = self.dist_omega
        M = np.zeros((11, 11))
        M[:6, :6] = A_HILL
        M[3:6, 6] = self.dist_amp_km
        M[6, 7] = w
        M[7, 6] = -w
        M[:6, 8:] = B_HILL
        E = expm(M * h)
        self.phi = E[:6, :6]
        self.gamma = E[:6, 8:]  # held control
        self.dist_s = E[:6, 6]  # disturbance response to s_k and c_k
        self.dist_c = E[:6, 7]
        g1, g3 = self.pulse_matrices(h, self.pulses_per_step)
        self._rows = [(tuple(self.phi[i]), tuple(self.gamma[i]), tuple(g1[i]), tuple(g3[i]),
                       float(self.dist_s[i]), float(self.dist_c[i])) for i in range(6)]

    @staticmethod
    def pulse_matrices(h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``(G1, G3)`` such that ``n`` pulses of level ``a`` (km/tau^2 per axis) and width ``w``, each
        centred in one of the ``n`` periods ``T = h/n`` of the step, move the state by
        ``G1 (a w) + G3 (a w^3)``.

        A pulse centred at ``c`` contributes ``Phi(h - c) (w I + A^2 w^3/24 + O(w^5)) B a`` (the odd
        moments vanish about the centre); with ``|A| w <= 3 T`` and ``T`` a tenth of a second
        (1e-4 tau) the neglected term is ~1e-17 of the kept one.
        """
        from scipy.linalg import expm

        T = h / n
        g1 = np.zeros((6, 3))
        for j in range(n):
            g1 += expm(A_HILL * (h - (j + 0.5) * T)) @ B_HILL
        g3 = sum(expm(A_HILL * (h - (j + 0.5) * T)) for j in range(n)) @ (A_HILL @ A_HILL @ B_HILL) / 24.0
        return g1, g3

    def disturbance(self, tau: float) -> tuple[float, float, float]:
        s = math.sin(self.dist_omega * tau + self.dist_phase)
        a = self.dist_amp_km
        return a[0] * s, a[1] * s, a[2] * s

    def _advance(self, state, tau: float, j: int, u0: float, u1: float, u2: float) -> list[float]:
        arg = self.dist_omega * tau + self.dist_phase
        s = math.sin(arg)
        c = math.cos(arg)
        x0, x1, x2, x3, x4, x5 = state
        out = []
        for row in self._rows:
            p, g = row[0], row[j]
            out.append(p[0] * x0 + p[1] * x1 + p[2] * x2 + p[3] * x3 + p[4] * x4 + p[5] * x5
                       + g[0] * u0 + g[1] * u1 + g[2] * u2 + row[4] * s + row[5] * c)
        return out

    def step(self, state, tau: float, u) -> list[float]:
        """The state at ``tau + h`` from ``state`` at ``tau`` with ``u`` held (zero-order hold)."""
        return self._advance(state, tau, 1, u[0], u[1], u[2])

    def step_pulses(self, state, tau: float, a, w) -> list[float]:
        """The state at ``tau + h`` with ``pulses_per_step`` centred pulses per axis of level ``a[i]``
        and width ``w[i]`` (tau) each."""
        out = self._advance(state, tau, 2, a[0] * w[0], a[1] * w[1], a[2] * w[2])
        w0, w1, w2 = w
        c0, c1, c2 = a[0] * w0 * w0 * w0, a[1] * w1 * w1 * w1, a[2] * w2 * w2 * w2
        if c0 or c1 or c2:
            for i, row in enumerate(self._rows):
                g = row[3]
                out[i] += g[0] * c0 + g[1] * c1 + g[2] * c2
        return out
