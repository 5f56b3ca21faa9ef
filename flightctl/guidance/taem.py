"""TAEM guidance for the HL-20: S-turn, acquisition, heading alignment (spiral HAC), prefinal.

Pure computation.  Called by flightctl.guidance.Guidance at TAEM_RATE_HZ; every rate limit uses
dt = difference of successive state.t_s.

Vertical channel (all phases): normal-load-factor increment about the 1-g equilibrium
cos(gamma)/cos(phi), from the altitude reference h_ref(rtg) along the predicted ground track:
  dnz = K_HDOT (hdot_ref - hdot) + K_H (h_ref - h),  hdot_ref = -dh_ref/drtg * V_ground
bounded by +/-DNZ_MAX, by the dynamic-pressure limits (below QBAR_MIN the upper bound becomes
negative: dive; above QBAR_MAX the lower bound becomes positive: pull up) and rate limited.
Speedbrake: SB_NOM + K_SB_E (E - E_ref(rtg)) + integral; full open in the S-turn.  The energy
reference E_ref = E_nom(rtg) + wind_energy_ft(): in a headwind the same ground track costs more
energy (dE/ds = (D/W) V/V_ground) and the approach flies faster (the A/L speed allowance); with a
WindEstimator the reference carries both, so the speedbrake closes (and the minimum entry point is
chosen) while there is still energy to keep.  Without one (wind=None) E_ref = E_nom.
Lateral: acquisition 2.5 deg/deg of heading error to the HAC tangent (limit 50 deg); heading
alignment: feed-forward atan(V^2/(g R)) + 0.005 deg/ft radial error + 0.2 deg/(ft/s) radial-rate
error (limit 60 deg); prefinal 0.04 deg/ft + 0.4 deg/(ft/s) of lateral offset (limit 30 deg).
"""

from __future__ import annotations

import math

from flightctl.guidance import geometry as geo
from flightctl.guidance import profiles as pr

G = 32.174
R2D = 180.0 / math.pi
D2R = math.pi / 180.0
_FPS_PER_KT = 6076.11548556 / 3600.0
_V_MIN_FPS = 200.0  # floor of the profile airspeed in wind_energy_ft (the tables' V is 500-2,400 ft/s)

PH_STURN, PH_ACQ, PH_HAC, PH_PREFINAL = 0, 1, 2, 3


def _clamp(v, lo, hi):
    return lo if v < lo else hi if v > hi else v


class TaemGuidance:
    def __init__(self, x_hac_exit_ft: float | None = None, rf_ft: float | None = None,
                 k_ftpdeg2: float | None = None, side: int | None = None, wind=None):
        self.x_exit_nom = pr.X_HAC_EXIT_FT if x_hac_exit_ft is None else x_hac_exit_ft
        self.x_exit = self.x_exit_nom
        self.rf = pr.HAC_RF_FT if rf_ft is None else rf_ft
        self.k = pr.HAC_K_FTPDEG2 if k_ftpdeg2 is None else k_ftpdeg2
        self.forced_side = side
        self.wind = wind  # a WindEstimator (flightctl.guidance.wind_estimate) or None: no wind allowance
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        self.x_exit = self.x_exit_nom
        self.mep = False
        self.drtg_ft = 0.0  # fault mode: the predicted track its HAC move saved, kept in the references
        self.drtg_e_ft = 0.0  # minimum entry point: the predicted track its move saved, kept in the energy reference
        self.gamma_final_deg = None  # fault mode: the final's steeper glideslope (None: the profile's)
        self.side = self.forced_side or 0
        self.phase = PH_ACQ
        self.turn_deg = 0.0
        self.rtg_ft = 0.0
        self.dnz = 0.0
        self.phi_cmd = 0.0
        self.sb_int = 0.0
        self.sb_cmd = pr.SB_NOM_TAEM_DEG
        self.sturn_dir = 0
        self.e_err_ft = 0.0
        self.e_ref_ft = math.nan  # E_ref = E_nom(rtg) + de_wind_ft of the last update (telemetry)
        self.de_wind_ft = 0.0
        self.h_ref_ft = 0.0
        self.t_prev = None
        self.q_prev = None
        self._xy = None  # the last step's position (x_rwy_ft, y_rwy_ft), for fault_mode

    @property
    def center(self) -> tuple[float, float]:
        return self.x_exit, self.side * self.rf

    def fault_mode(self, gamma_final_deg: float) -> bool:
        """A detected fault that costs glide (a body flap held far out): the HAC exit moves
        DX_EXIT_FAULT_FT toward the runway (never closer than X_HAC_EXIT_FAULT_MIN_FT), and the
        references keep the longer track, E_nom(rtg + drtg) and h_ref(rtg + drtg) with drtg the
        predicted ground track the move saved from where the vehicle is (energy in hand, not a
        reason to open the speedbrake; the references are continuous at the move), the final's
        altitude reference no higher than the glideslope of ``gamma_final_deg`` through the same
        aim point. Only in the acquisition or the S-turn (the HAC cannot move under the vehicle),
        once, and only if the move saves track; returns whether it was taken."""
        x_new = min(self.x_exit + pr.DX_EXIT_FAULT_FT, pr.X_HAC_EXIT_FAULT_MIN_FT)
        if (self.phase not in (PH_ACQ, PH_STURN) or self.gamma_final_deg is not None or not x_new > self.x_exit
                or self._xy is None or self.side == 0):
            return False
        x, y = self._xy
        rtg_old = self.predicted_rtg(x, y, self.side)[0]
        x_old, self.x_exit = self.x_exit, x_new
        saved = rtg_old - self.predicted_rtg(x, y, self.side)[0]
        if not saved > 0.0:
            self.x_exit = x_old
            return False
        self.mep = True
        self.drtg_ft = saved
        self.gamma_final_deg = float(gamma_final_deg)
        return True

    def energy_reference_nominal_ft(self, rtg_ft: float) -> float:
        """E_nom of the energy reference at range-to-go rtg_ft: at rtg plus the track the HAC moves
        saved and the references keep (the fault mode's drtg_ft, the minimum entry point's drtg_e_ft)."""
        return pr.energy_nominal_ft(rtg_ft + self.drtg_ft + self.drtg_e_ft)

    def predicted_rtg(self, x: float, y: float, side: int) -> tuple[float, geo.HacTangent]:
        t = geo.hac_tangent(x, y, self.x_exit, side * self.rf, side, self.rf, self.k)
        return t.leg_ft + geo.hac_arc_ft(t.turn_deg, self.rf, self.k) - self.x_exit, t

    def wind_energy_ft(self, rtg_ft: float, turn_deg: float, psi_leg_deg: float) -> float:
        """Energy beyond E_nom(rtg_ft) the predicted ground track needs in the estimated wind (ft).

        The track from the threshold back: the final (heading 0) to the HAC exit, the spiral (turn
        remaining 0..turn_deg, heading -side*theta, theta taken linear in arc length), then the
        straight leg (psi_leg_deg).  Over WIND_ENERGY_STEPS intervals of E_nom's slope each is scaled by
        V/V_g - 1, V = sqrt(2g(E_nom - h_ref)) the profile's true airspeed and
        V_g = sqrt(V^2 - w_cross^2) - w_head the ground speed along that heading; plus the kinetic
        energy of the A/L speed allowance (negative in a tailwind).  0 without a wind estimator."""
        w = self.wind
        if w is None:
            return 0.0
        wx, wy = w.wx_fps, w.wy_fps
        v0 = pr.KEAS_OGS_KT * _FPS_PER_KT
        dv = pr.headwind_speed_allowance_kt(w.headwind_kt) * _FPS_PER_KT
        de = ((v0 + dv) ** 2 - v0 * v0) / (2.0 * G * pr.SIGMA_ALLOWANCE)
        l_final = max(-self.x_exit, 0.0)
        l_arc = geo.hac_arc_ft(turn_deg, self.rf, self.k)
        n = pr.WIND_ENERGY_STEPS
        dr = max(rtg_ft, 0.0) / n
        side = self.side
        c_leg, s_leg = math.cos(psi_leg_deg * D2R), math.sin(psi_leg_deg * D2R)
        for i in range(n):
            r = (i + 0.5) * dr
            if r <= l_final:
                c, sn = 1.0, 0.0
            elif r <= l_final + l_arc:  # here l_arc > 0
                psi = -side * turn_deg * (r - l_final) / l_arc * D2R
                c, sn = math.cos(psi), math.sin(psi)
            else:
                c, sn = c_leg, s_leg
            e, slope = pr.energy_nominal_slope(r)
            v2 = max(2.0 * G * (e - pr.altitude_reference(r)[0]), _V_MIN_FPS ** 2)
            v = math.sqrt(v2)
            w_head = -(wx * c + wy * sn)
            w_cross = -wx * sn + wy * c
            vg = math.sqrt(max(v2 - w_cross * w_cross, 0.25 * v2)) - w_head
            vg = max(vg, 0.5 * v)
            de += slope * (v / vg - 1.0) * dr
        return _clamp(de, -pr.DE_WIND_MAX_FT, pr.DE_WIND_MAX_FT)

    def choose_side(self, s) -> int:
        """HAC side from geometry and energy: the side whose predicted ground track needs the
        energy closest to the vehicle's (a deficit weighted 3x: excess can be dissipated)."""
        e = s.h_rwy_ft + s.vtas_fps ** 2 / (2 * G)
        best, best_cost = 1, None
        for side in (1, -1):
            rtg, _ = self.predicted_rtg(s.x_rwy_ft, s.y_rwy_ft, side)
            de = e - pr.energy_nominal_ft(rtg)
            cost = de if de > 0 else -pr.HAC_SIDE_DEFICIT_WEIGHT * de
            if best_cost is None or cost < best_cost:
                best, best_cost = side, cost
        return best

    # ------------------------------------------------------------------- step
    def step(self, s) -> tuple[float, float, float, int]:
        """Returns (nz_cmd_g, phi_cmd_deg, speedbrake_cmd_deg, phase)."""
        dt = 0.0 if self.t_prev is None else max(s.t_s - self.t_prev, 0.0)
        self.t_prev = s.t_s
        if self.side == 0:
            self.side = self.choose_side(s)
        x, y = s.x_rwy_ft, s.y_rwy_ft
        self._xy = (x, y)
        vx, vy = s.vx_rwy_fps, s.vy_rwy_fps
        vg = max(math.hypot(vx, vy), 1.0)
        track = math.degrees(math.atan2(vy, vx))
        xc, yc = self.center
        side = self.side
        energy = s.h_rwy_ft + s.vtas_fps ** 2 / (2 * G)

        # ---------------------------------------------------------- lateral + phase
        if self.phase in (PH_ACQ, PH_STURN):
            rtg, tan = self.predicted_rtg(x, y, side)
            self.rtg_ft = rtg
            self.turn_deg = tan.turn_deg
            self.de_wind_ft = self.wind_energy_ft(rtg, tan.turn_deg, tan.psi_t_deg)
            de = energy - self.energy_reference_nominal_ft(rtg) - self.de_wind_ft
            if (self.phase == PH_ACQ and not self.mep and s.mach < pr.MACH_SB_CLOSED
                    and (de < -pr.E_MEP_FT or (de < -pr.E_MEP_FLOOR_FT and self.sb_cmd <= pr.SB_DRAG_FLOOR_DEG))
                    and pr.X_HAC_EXIT_MEP_FT > self.x_exit):
                # low energy (judged subsonic, after the uncontrollable supersonic dive): minimum entry
                # point - the HAC moves toward the runway, shortening the track; a smaller deficit
                # does it too once the speedbrake is at its drag floor (nothing left to close)
                self.mep = True
                self.x_exit = pr.X_HAC_EXIT_MEP_FT
                xc, yc = self.center
                rtg_old = rtg
                rtg, tan = self.predicted_rtg(x, y, side)
                # the track saved stays in the energy reference (not in the altitude reference:
                # the vehicle flies the shorter track's profile with the energy in hand as speed)
                self.drtg_e_ft = max(rtg_old - rtg, 0.0)
                self.rtg_ft = rtg
                self.turn_deg = tan.turn_deg
                self.de_wind_ft = self.wind_energy_ft(rtg, tan.turn_deg, tan.psi_t_deg)
                de = energy - self.energy_reference_nominal_ft(rtg) - self.de_wind_ft
            herr = geo.wrap180(tan.psi_t_deg - track)
            d_c = math.hypot(x - xc, y - yc)
            if self.phase == PH_ACQ:
                if de > pr.energy_sturn_delta_ft(rtg + self.drtg_ft) and rtg > pr.STURN_MIN_RTG_FT and tan.turn_deg < 300.0:
                    self.phase = PH_STURN
                    self.sturn_dir = -1 if herr > 0 else 1
                    if abs(herr) < 5.0:
                        self.sturn_dir = -side
            elif de < pr.STURN_EXIT_FRACTION * pr.energy_sturn_delta_ft(rtg + self.drtg_ft) or rtg < pr.STURN_MIN_RTG_FT:
                self.phase = PH_ACQ
            if self.phase == PH_STURN:
                phi = self.sturn_dir * pr.PHI_MAX_STURN_DEG
                if abs(herr) > pr.STURN_MAX_HEADING_DEG:
                    phi = 0.0
            else:
                phi = _clamp(pr.K_PHI_ACQ * herr, -pr.PHI_MAX_ACQ_DEG, pr.PHI_MAX_ACQ_DEG)
            if self.phase == PH_ACQ and (d_c < pr.HAC_CAPTURE_FACTOR * tan.radius_ft or tan.inside):
                self.phase = PH_HAC
                psi_c = geo.hac_tangent_heading_deg(x, y, xc, yc, side)
                self.turn_deg = tan.turn_deg if not tan.inside else geo.turn_remaining_deg(psi_c, side)
        if self.phase == PH_HAC:
            psi_c = geo.hac_tangent_heading_deg(x, y, xc, yc, side)
            raw = geo.turn_remaining_deg(psi_c, side)
            # unwrap: the turn remaining changes continuously
            d = geo.wrap180(raw - self.turn_deg)
            self.turn_deg = max(self.turn_deg + d, 0.0)
            th = self.turn_deg
            r_ref = geo.hac_radius_ft(th, self.rf, self.k)
            r = max(math.hypot(x - xc, y - yc), 1.0)
            rdot = ((x - xc) * vx + (y - yc) * vy) / r
            rdot_ref = -2.0 * self.k * th * vg / r_ref * R2D
            ff = math.degrees(math.atan(vg * vg / (G * r_ref)))
            phi = side * (ff + pr.K_PHI_HAC_R * (r - r_ref) + pr.K_PHI_HAC_RDOT * (rdot - rdot_ref))
            phi = _clamp(phi, -pr.PHI_MAX_HAC_DEG, pr.PHI_MAX_HAC_DEG)
            self.rtg_ft = geo.hac_arc_ft(th, self.rf, self.k) - self.x_exit
            self.de_wind_ft = self.wind_energy_ft(self.rtg_ft, th, 0.0)
            if th < pr.PREFINAL_TURN_DEG:
                self.phase = PH_PREFINAL
        if self.phase == PH_PREFINAL:
            phi = -(pr.K_PHI_PF_Y * y + pr.K_PHI_PF_YDOT * vy)
            phi = _clamp(phi, -pr.PHI_MAX_PF_DEG, pr.PHI_MAX_PF_DEG)
            self.rtg_ft = max(-x, 0.0)
            self.de_wind_ft = self.wind_energy_ft(self.rtg_ft, 0.0, 0.0)
        if s.mach > 1.0:
            phi = _clamp(phi, -pr.PHI_MAX_SUPERSONIC_DEG, pr.PHI_MAX_SUPERSONIC_DEG)
        # bank rate limit
        if dt > 0.0:
            lim = pr.PHI_RATE_MAX_DPS * dt
            phi = _clamp(phi, self.phi_cmd - lim, self.phi_cmd + lim)
        self.phi_cmd = phi

        # ---------------------------------------------------------------- vertical
        rtg = self.rtg_ft
        h_ref, dhdr = pr.altitude_reference(rtg + self.drtg_ft)
        if self.gamma_final_deg is not None:
            t = math.tan(math.radians(self.gamma_final_deg))
            h_gs = (rtg + pr.X_AIM_OGS_FT) * t  # the steeper glideslope through the aim point
            if h_gs < h_ref:
                h_ref, dhdr = h_gs, t
        self.h_ref_ft = h_ref
        hdot_ref = -dhdr * vg
        # the altitude error is bounded: a vehicle far above the profile (high energy close in) comes
        # down at a bounded rate while the speedbrake takes the energy, instead of diving the excess
        # into speed (glider: 28,000 ft of excess at the HAC turned into 370 psf and an undershoot)
        herr = _clamp(h_ref - s.h_rwy_ft, -pr.H_ERR_MAX_TAEM_FT, pr.H_ERR_MAX_TAEM_FT)
        dnz = pr.K_HDOT_TAEM * (hdot_ref - s.hdot_fps) + pr.K_H_TAEM * herr
        q = s.qbar_psf
        qdot = (q - self.q_prev) / dt if (dt > 0.0 and self.q_prev is not None) else 0.0
        self.q_prev = q
        gam = math.radians(s.gamma_deg)
        cphi = max(math.cos(math.radians(s.phi_deg)), 0.3)
        nz_eq = math.cos(gam) / cphi
        upper = min(pr.DNZ_MAX_TAEM_G, pr.K_QBAR_LIM * (q - pr.QBAR_MIN_PSF) + pr.K_QBAR_RATE * min(qdot, 0.0))
        lower = max(-pr.DNZ_MAX_TAEM_G, pr.K_QBAR_LIM * (q - pr.QBAR_MAX_PSF))
        # Supersonic the trimmable alpha (5-8 deg) caps the load factor the vehicle can pull
        # (profiles.nz_max_trim_g).  The command is deliberately NOT capped there: measured in JSBSim,
        # a command just inside the cap makes the SMC pitch loop limit-cycle (elevator +/-30 deg,
        # alpha -5..+16 deg) at 450-510 psf, while a command beyond it parks the elevator at its
        # nose-up stop and the vehicle flies a steady maximum-alpha dive.
        if pr.NZ_TRIM_CAP_MARGIN_G > 0.0:
            upper = min(upper, pr.nz_max_trim_g(s.mach, q) - pr.NZ_TRIM_CAP_MARGIN_G - nz_eq)
        if lower > upper:
            lower = upper
        dnz = _clamp(dnz, lower, upper)
        if dt > 0.0:
            lim = pr.DNZ_RATE_TAEM_GPS * dt
            dnz = _clamp(dnz, self.dnz - lim, self.dnz + lim)
        else:
            dnz = 0.0
        self.dnz = dnz
        nz = _clamp(nz_eq + dnz, pr.NZ_MIN_G, pr.NZ_MAX_G)

        # -------------------------------------------------------------- speedbrake
        e_nom = self.energy_reference_nominal_ft(rtg)
        self.e_ref_ft = e_nom + self.de_wind_ft
        de = energy - e_nom - self.de_wind_ft
        self.e_err_ft = de
        if s.mach > pr.MACH_SB_CLOSED:
            sb = 0.0  # supersonic: the speedbrake would cost the pitch trim the dive needs
        elif self.phase == PH_STURN:
            sb = pr.SB_MAX_DEG
        else:
            sb_p = pr.SB_NOM_TAEM_DEG + pr.K_SB_E * de
            if self.sb_int * de < 0.0:
                # the energy error changed sign: drop the integral at once (wound up in a long excess it
                # kept the speedbrake open while the vehicle went low - glider, 30 nmi interface)
                self.sb_int = 0.0
            if 0.0 < sb_p + self.sb_int < pr.SB_MAX_DEG or (sb_p + self.sb_int) * de < 0.0:
                self.sb_int = _clamp(self.sb_int + pr.KI_SB_E * de * dt, -pr.SB_MAX_DEG, pr.SB_MAX_DEG)
            sb = sb_p + self.sb_int
            if q > pr.QBAR_MAX_PSF:
                sb += pr.K_SB_QBAR * (q - pr.QBAR_MAX_PSF)
        sb = _clamp(sb, 0.0, pr.SB_MAX_DEG)
        if s.mach <= pr.MACH_SB_CLOSED:
            self.sb_cmd = sb
        return nz, phi, sb, self.phase
