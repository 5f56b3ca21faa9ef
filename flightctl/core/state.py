"""Vehicle state and guidance command records shared across module boundaries.

Frames and sign conventions
---------------------------
Runway frame (origin at the runway threshold, on the runway surface):
  x_rwy_ft  along the runway centreline, positive in the landing direction
            (the approach is flown at negative x, touchdown at positive x);
  y_rwy_ft  to the right of the centreline, seen in the landing direction;
  h_rwy_ft  height of the centre of gravity above the runway surface.
  vx_rwy_fps, vy_rwy_fps   ground-relative velocity along x and y;
  hdot_fps  rate of climb (positive up; sink rate is -hdot_fps).
  psi_rwy_deg  true heading minus the runway's true heading, wrapped to
            (-180, 180]: 0 flying along the runway, positive to the right.

Body frame: x forward, y right, z down (NASA and JSBSim convention).
  p_rps, q_rps, r_rps  body angular rates as gyros measure them (relative to the
            Earth; its 0.004 deg/s rotation neglected), rad/s, right-hand rule about x, y, z.
            (NASA's aerodynamics use the air-relative rates, which in turbulence include
            the gust rotation field; see flightctl.vehicle.sim.PROPERTY_CATALOG.)
  phi_deg, theta_deg, psi_deg   3-2-1 Euler angles from the local NED frame;
            psi_deg is the true heading.
  alpha_deg, beta_deg   aerodynamic angles (beta positive with wind from the right).
  nz_g      normal load factor, positive up: -(body-z specific force)/g, so 1.0
            in steady level flight and cos(gamma) in a steady glide.
  ny_g      lateral load factor, body-y specific force / g (positive right).
  gamma_deg flight-path angle relative to the ground (negative descending).
"""

from __future__ import annotations

import math

from dataclasses import dataclass


@dataclass(slots=True)
class VehicleState:
    t_s: float = 0.0
    x_rwy_ft: float = 0.0
    y_rwy_ft: float = 0.0
    h_rwy_ft: float = 0.0
    vx_rwy_fps: float = 0.0
    vy_rwy_fps: float = 0.0
    hdot_fps: float = 0.0
    psi_rwy_deg: float = 0.0
    vtas_fps: float = 0.0
    vground_fps: float = 0.0
    keas_kt: float = 0.0
    mach: float = 0.0
    qbar_psf: float = 0.0
    alpha_deg: float = 0.0
    beta_deg: float = 0.0
    phi_deg: float = 0.0
    theta_deg: float = 0.0
    psi_deg: float = 0.0
    gamma_deg: float = 0.0
    p_rps: float = 0.0
    q_rps: float = 0.0
    r_rps: float = 0.0
    nz_g: float = 1.0
    ny_g: float = 0.0
    gear_pos_norm: float = 0.0
    wow: bool = False


@dataclass(slots=True)
class GuidanceCommand:
    """What guidance asks of the autopilot each guidance cycle.

    nz_cmd_g: total normal load factor (1.0 in level flight), positive up.
    phi_cmd_deg: bank angle, positive right wing down.
    r_cmd_dps: body yaw rate (zero in flight: turn coordination is the autopilot's).
    speedbrake_cmd_deg: virtual speedbrake, 0 closed to 60 fully open (lower body flaps).
    gear_down: request the landing gear.
    phase: an integer phase code; names in ``flightctl.guidance.PHASE_NAMES``.
    energy_ref_ft: the TAEM energy reference E_ref = h + V^2/2g the speedbrake law works on (the
        still-air line plus the estimated wind's cost, docs/guidance.md 5.1); NaN outside the TAEM.
    energy_err_ft: the energy guidance sees (h + V_tas^2/2g, measured) minus energy_ref_ft; NaN outside
        the TAEM.
    """

    nz_cmd_g: float = 1.0
    phi_cmd_deg: float = 0.0
    r_cmd_dps: float = 0.0
    speedbrake_cmd_deg: float = 0.0
    gear_down: bool = False
    phase: int = 0
    energy_ref_ft: float = math.nan
    energy_err_ft: float = math.nan
