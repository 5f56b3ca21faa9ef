"""The wind the vehicle flies in, estimated from navigation and air data (pure computation).

Ground velocity (navigation: vx_rwy_fps, vy_rwy_fps, hdot_fps in the runway frame of
flightctl.core.state) minus air velocity (air data and attitude: true airspeed, alpha, beta, and
the Euler angles phi, theta and the heading relative to the runway psi_rwy_deg) is the wind, in
the runway frame:

    air velocity, body axes     (V cos a cos b, V sin b, V sin a cos b)
    body -> runway frame        the 3-2-1 rotation by (psi_rwy, theta, phi), z down
    wind = ground velocity - air velocity        (runway x, runway y, down)

It is low-pass filtered (time constant ``tau_s``: turbulence averages out, a steady wind or a slow
shear stays) at the guidance's own updates. ``headwind_kt`` is positive against the landing
direction (air moving toward -x), ``crosswind_kt`` positive from the right (air moving toward -y).
"""

from __future__ import annotations

import math

D2R = math.pi / 180.0
KT_PER_FPS = 3600.0 / 6076.11548556


def air_velocity_rwy_fps(s) -> tuple[float, float, float]:
    """The air-relative velocity in the runway frame (x along the runway, y right, z down), ft/s."""
    v = s.vtas_fps
    a, b = s.alpha_deg * D2R, s.beta_deg * D2R
    u, vb, w = v * math.cos(a) * math.cos(b), v * math.sin(b), v * math.sin(a) * math.cos(b)
    ph, th, ps = s.phi_deg * D2R, s.theta_deg * D2R, s.psi_rwy_deg * D2R
    cph, sph, cth, sth, cps, sps = math.cos(ph), math.sin(ph), math.cos(th), math.sin(th), math.cos(ps), math.sin(ps)
    x = cth * cps * u + (sph * sth * cps - cph * sps) * vb + (cph * sth * cps + sph * sps) * w
    y = cth * sps * u + (sph * sth * sps + cph * cps) * vb + (cph * sth * sps - sph * cps) * w
    z = -sth * u + sph * cth * vb + cph * cth * w
    return x, y, z


class WindEstimator:
    def __init__(self, tau_s: float = 5.0):
        if not tau_s > 0.0:
            raise ValueError(f"WindEstimator: tau_s = {tau_s} must be > 0")
        self.tau_s = float(tau_s)
        self.reset()

    def reset(self) -> None:
        self.wx_fps = self.wy_fps = 0.0
        self.t_last: float | None = None

    def update(self, s) -> None:
        ax, ay, _ = air_velocity_rwy_fps(s)
        wx, wy = s.vx_rwy_fps - ax, s.vy_rwy_fps - ay
        if self.t_last is None:
            self.wx_fps, self.wy_fps = wx, wy
        else:
            dt = max(s.t_s - self.t_last, 0.0)
            k = dt / (self.tau_s + dt)
            self.wx_fps += k * (wx - self.wx_fps)
            self.wy_fps += k * (wy - self.wy_fps)
        self.t_last = s.t_s

    @property
    def headwind_kt(self) -> float:
        return -self.wx_fps * KT_PER_FPS

    @property
    def crosswind_kt(self) -> float:
        return -self.wy_fps * KT_PER_FPS
