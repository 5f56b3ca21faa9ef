"""Approach and landing guidance for the HL-20: outer glideslope, preflare, inner glideslope,
final flare, rollout.

Pure computation, called by flightctl.guidance.Guidance at AL_RATE_HZ; rate limits use the
difference of successive state.t_s.

Vertical: the height reference h_ref(x) of flightctl.guidance.geometry.ApproachGeometry (value and
slope continuous from the OGS through the preflare circle to the IGS) is tracked with
  dnz = vx^2 h''(x)/g + K_HDOT (dh/dx vx - hdot) + K_H (h_ref - h) + K_I int(h_ref - h)
about the equilibrium cos(gamma)/cos(phi), limited to +/-DNZ_MAX_AL_G and rate limited.  Below the
flare height the sink law hdot_ref = -(s_td + (h - h_td)/tau) takes over (its time derivative is the
feed-forward) with proportional + integral feedback on the sink-rate error (the integral removes the
steady load-factor shortfall an autopilot shows while the vehicle decelerates in the flare).  Speedbrake: on the OGS it holds KEAS_OGS (proportional + integral on the EAS
error); from the preflare on it follows the nominal deceleration keas_ref(h) about SB_FINAL_DEG,
capped at SB_MAX_LANDING_DEG (trim limit at high alpha).  Gear down below H_GEAR_FT.
Lateral: phi = -K_Y (y + T_Y ydot) + atan(vxdot wy / (g V)), the second term the bank that turns the
crab angle asin(-wy/V) as the vehicle slows in a crosswind wy (without it the law banks by standing
off downwind); limited to PHI_MAX_AL_DEG, in the flare to PHI_MAX_FLARE_DEG tapered to PHI_MAX_HOLD_DEG
(wings level) at the hold height.
"""

from __future__ import annotations

import math

from flightctl.guidance import profiles as pr
from flightctl.guidance.geometry import ApproachGeometry

G = 32.174
PH_OGS, PH_PREFLARE, PH_IGS, PH_FLARE, PH_ROLLOUT = 4, 5, 6, 7, 8


def _clamp(v, lo, hi):
    return lo if v < lo else hi if v > hi else v


def default_geometry() -> ApproachGeometry:
    return ApproachGeometry(
        gamma_ogs_deg=pr.GAMMA_OGS_DEG, x_aim_ogs_ft=pr.X_AIM_OGS_FT,
        gamma_igs_deg=pr.GAMMA_IGS_DEG, x_aim_igs_ft=pr.X_AIM_IGS_FT,
        r_preflare_ft=pr.R_PREFLARE_FT, h_flare_ft=pr.H_FLARE_FT, sink_td_fps=pr.SINK_TD_FPS,
        v_flare_fps=pr.V_FLARE_FPS, h_td_ft=pr.H_CG_TOUCHDOWN_FT)


class AutolandGuidance:
    def __init__(self, geometry: ApproachGeometry | None = None, wind=None):
        self.geom = geometry or default_geometry()
        self.wind = wind  # a WindEstimator (flightctl.guidance.wind_estimate), or None: no wind allowance
        self.reset()

    def reset(self) -> None:
        self.phase = PH_OGS
        self.t_prev = None
        self.dnz = 0.0
        self.h_int = 0.0
        self.hd_int = 0.0
        self.sb_int = 0.0
        self.sb_cmd = pr.SB_NOM_OGS_DEG
        self.gear_down = False
        self.nz_hold = None
        self.holding = False
        self.hold_done = False
        self.h_ref_ft = 0.0
        self.hdot_ref_fps = 0.0
        self.dx_aim_ft = 0.0  # the geometry's shift along the runway for the wind (+ toward the runway end)
        self.dv_kt = 0.0  # the speed targets' wind allowance (negative: a tailwind)
        self.wind_frozen = False
        self.vx_prev = None
        self.vxdot_fps2 = 0.0  # the ground speed's rate along the runway, filtered (TAU_DECEL_S)

    def wind_allowance(self, h_ft: float) -> None:
        """Aim-point shift and speed allowance from the current wind estimate (frozen low down)."""
        if self.wind is None or self.wind_frozen:
            return
        hw = self.wind.headwind_kt
        self.dx_aim_ft = _clamp(pr.K_AIM_FT_PER_KT * hw, -pr.DX_AIM_MAX_FT, pr.DX_AIM_MAX_FT)
        self.dv_kt = pr.headwind_speed_allowance_kt(hw)
        if h_ft < pr.H_AIM_FREEZE_FT:
            self.wind_frozen = True

    def step(self, s) -> tuple[float, float, float, bool, int]:
        """Returns (nz_cmd_g, phi_cmd_deg, speedbrake_cmd_deg, gear_down, phase)."""
        g = self.geom
        dt = 0.0 if self.t_prev is None else max(s.t_s - self.t_prev, 0.0)
        self.t_prev = s.t_s
        h = s.h_rwy_ft
        self.wind_allowance(h)
        x = s.x_rwy_ft - self.dx_aim_ft  # along the (wind-shifted) geometry
        vx = max(s.vx_rwy_fps, 1.0)
        if s.wow or h <= g.h_td_ft:
            self.phase = PH_ROLLOUT
        # phase from the geometry (never goes back)
        if self.phase != PH_ROLLOUT:
            seg = g.segment(x)
            ph = PH_OGS + min(seg, 2)
            if h <= g.h_flare_ft or seg == 3:
                ph = PH_FLARE
            self.phase = max(self.phase, ph)
        if h < pr.H_GEAR_FT:
            self.gear_down = True
        if self.vx_prev is not None and dt > 0.0:
            k = dt / (pr.TAU_DECEL_S + dt)
            self.vxdot_fps2 += k * ((s.vx_rwy_fps - self.vx_prev) / dt - self.vxdot_fps2)
        self.vx_prev = s.vx_rwy_fps

        # ---------------------------------------------------------------- vertical
        h_ref, dhdx, d2hdx2 = g.reference(x)
        if self.phase == PH_ROLLOUT:
            self.dnz = 0.0
            return 1.0, 0.0, 0.0, self.gear_down, self.phase
        if self.holding and (s.hdot_fps > pr.HDOT_HOLD_RELEASE_FPS or h - g.h_td_ft > pr.H_FLARE_HOLD_FT + 5.0):
            self.holding = False  # a balloon (or a hold entered in a pull-out): back to the sink law
            self.hold_done = True
        if (self.phase == PH_FLARE and not self.hold_done and self.nz_hold is not None
                and (self.holding or (h - g.h_td_ft < pr.H_FLARE_HOLD_FT and s.hdot_fps < 0.0))):
            # last feet (ground effect): hold NZ_FLARE_HOLD_G; no feedback
            # on the gear-height motion; released for good if the vehicle climbs
            if not self.holding:
                self.holding = True
                # 1 g, never the last command: a held 0.95 g push-over (entered from a float) built
                # 5-6 ft/s of sink, and a held pull floats
                self.nz_hold = pr.NZ_FLARE_HOLD_G
            self.h_ref_ft, self.hdot_ref_fps = h, g.flare_hdot_ref_fps(h) - self._slow_sink_fps(s)
            # the load factor of level flight at this attitude: nz is body-axis, and at the flare's
            # 14-20 deg of pitch 1 g of nz lifts only cos(theta) g (the body-x specific force, lift's
            # forward tilt less drag, is near zero there): a 1 g hold sank 1-2 ft/s^2
            nz_level = self.nz_hold / max(math.cos(math.radians(s.theta_deg)) * math.cos(math.radians(s.phi_deg)), 0.8)
            # a gentle sink-rate correction on top of the held load factor, capped: upward, so that a
            # downdraft in the last feet does not turn into a hard touchdown; downward only in a float
            # (sink arrested above the runway: held at level flight's load factor the vehicle would
            # stay there, bleeding 5 kt/s, and touch down long and slow)
            dn = pr.K_HDOT_HOLD * (self.hdot_ref_fps - s.hdot_fps)
            push = pr.DNZ_HOLD_PUSH_G if s.hdot_fps > pr.HDOT_HOLD_FLOAT_FPS else 0.0
            nz = nz_level + _clamp(dn, -push, pr.DNZ_HOLD_MAX_G)
            return nz, self._lateral(s, h), self._speedbrake(s, h, dt), self.gear_down, self.phase
        if self.phase == PH_FLARE:
            hdot_ref = g.flare_hdot_ref_fps(h) - self._slow_sink_fps(s)
            h_ref = h
            ff = -s.hdot_fps / g.tau_flare_s / G
            e_hd = hdot_ref - s.hdot_fps
            if dt > 0.0:
                # one-sided: the integral makes up a load-factor shortfall (sinking faster than the
                # reference); a float above the reference must not wind it down, or the push-over it
                # stores cancels the pull-up when the sink comes back (PID, light turbulence: 10 ft/s)
                self.hd_int = _clamp(self.hd_int + e_hd * dt, 0.0, pr.HDOT_INT_MAX_FT)
            dnz = ff + pr.K_HDOT_FLARE * e_hd + pr.KI_HDOT_FLARE * self.hd_int
        else:
            hdot_ref = dhdx * vx
            # curvature feed-forward taken FF_LEAD_S ahead: the autopilot's load-factor lag
            ff = vx * vx * g.reference(x + vx * pr.FF_LEAD_S)[2] / G
            herr = h_ref - h
            if dt > 0.0:
                self.h_int = _clamp(self.h_int + herr * dt, -pr.H_INT_MAX_FT_S, pr.H_INT_MAX_FT_S)
            dnz = ff + pr.K_HDOT_AL * (hdot_ref - s.hdot_fps) + pr.K_H_AL * herr + pr.KI_H_AL * self.h_int
        self.h_ref_ft, self.hdot_ref_fps = h_ref, hdot_ref
        upper = pr.DNZ_MAX_AL_G
        if self.phase == PH_OGS:  # airspeed protection on the steep glideslope
            upper = min(upper, max(pr.K_KEAS_MIN_AL * (s.keas_kt - pr.KEAS_MIN_AL_KT), -0.5))
        lower = -pr.DNZ_MAX_AL_G
        if self.phase == PH_FLARE:
            # a float (sinking slower than the reference) is ridden out with at most a gentle push-over;
            # a balloon (climbing) is pushed back harder, or it costs the speed the touchdown needs
            lower = -(pr.DNZ_MAX_FLARE_BALLOON_G if s.hdot_fps > 0.0 else pr.DNZ_MAX_FLARE_DOWN_G)
        dnz = _clamp(dnz, lower, upper)
        if dt > 0.0:
            lim = pr.DNZ_RATE_AL_GPS * dt
            dnz = _clamp(dnz, self.dnz - lim, self.dnz + lim)
        self.dnz = dnz
        gam = math.radians(s.gamma_deg)
        cphi = max(math.cos(math.radians(s.phi_deg)), 0.5)
        nz = _clamp(math.cos(gam) / cphi + dnz, pr.NZ_MIN_G, pr.NZ_MAX_G)
        self.nz_hold = nz
        return nz, self._lateral(s, h), self._speedbrake(s, h, dt), self.gear_down, self.phase

    @staticmethod
    def _slow_sink_fps(s) -> float:
        """Extra sink accepted in the flare when slow: below KEAS_FLARE_FLOAT_KT the reference sink grows
        by K_SINK_SLOW per kt (capped), trading float for speed so that a vehicle that tracks the flare
        closely does not float down to the stall-side speed limit."""
        dk = pr.KEAS_FLARE_FLOAT_KT - s.keas_kt
        return 0.0 if dk <= 0.0 else min(pr.K_SINK_SLOW_FPS_PER_KT * dk, pr.SINK_SLOW_MAX_FPS)

    def _lateral(self, s, h):
        phi = -pr.K_Y_AL * (s.y_rwy_ft + pr.T_Y_AL_S * s.vy_rwy_fps)
        if self.wind is not None:
            # holding the track, V sin(psi) = -wy: as V falls the crab angle psi grows, psi' = -V' tan(psi)/V,
            # and a coordinated turn psi' = g tan(phi)/V asks for tan(phi) = -V' tan(psi)/g = vxdot wy/(g V)
            # exactly: with the wind steady the ground speed vx = V cos(psi) + wx changes at
            # vxdot = V' cos(psi) - V sin(psi) psi' = V' / cos(psi), so -V' tan(psi) = -vxdot sin(psi)
            ff = math.degrees(math.atan(self.vxdot_fps2 * self.wind.wy_fps / (G * max(s.vtas_fps, 100.0))))
            phi += _clamp(ff, -pr.PHI_CRAB_FF_MAX_DEG, pr.PHI_CRAB_FF_MAX_DEG)
        if self.phase == PH_FLARE:
            g = self.geom
            h_hold = g.h_td_ft + pr.H_FLARE_HOLD_FT
            f = _clamp((h - h_hold) / (g.h_flare_ft - h_hold), 0.0, 1.0)
            lim = pr.PHI_MAX_HOLD_DEG + (pr.PHI_MAX_FLARE_DEG - pr.PHI_MAX_HOLD_DEG) * f
        else:
            lim = pr.PHI_MAX_AL_HIGH_DEG if h > pr.H_PHI_LIMIT_FT else pr.PHI_MAX_AL_DEG
        return _clamp(phi, -lim, lim)

    def _speedbrake(self, s, h, dt):
        if self.phase == PH_OGS:
            err = s.keas_kt - (pr.KEAS_OGS_KT + self.dv_kt)
            target_base = pr.SB_NOM_OGS_DEG
            kp, ki, sb_max = pr.K_SB_KEAS, pr.KI_SB_KEAS, pr.SB_MAX_DEG
        else:
            err = s.keas_kt - (pr.keas_reference_kt(h) + self.dv_kt)
            target_base = pr.SB_FINAL_DEG
            kp, ki, sb_max = pr.K_SB_KEAS_FINAL, 0.0, pr.SB_MAX_LANDING_DEG
            if self.phase == PH_FLARE:
                sb_max = pr.SB_MAX_FLARE_DEG
        sb_p = target_base + kp * err
        if dt > 0.0 and ki > 0.0:
            trial = sb_p + self.sb_int
            if 0.0 < trial < sb_max or trial * err < 0.0:
                self.sb_int = _clamp(self.sb_int + ki * err * dt, -sb_max, sb_max)
        sb = _clamp(sb_p + (self.sb_int if self.phase == PH_OGS else 0.0), 0.0, sb_max)
        if dt > 0.0:
            lim = pr.SB_RATE_DPS * dt
            sb = _clamp(sb, self.sb_cmd - lim, self.sb_cmd + lim)
        self.sb_cmd = sb
        return sb
