"""Point-mass (3-DOF) glider model of the HL-20 over a flat Earth, in the runway frame.

Inputs (each cycle): total normal load factor command nz_cmd_g, bank command phi_cmd_deg,
speedbrake command speedbrake_cmd_deg (0..60), gear_down.  The vehicle follows them through
first-order lags (nz tau 0.6 s, bank tau 0.7 s with a 20 deg/s rate limit), the speedbrake through
a 10 deg/s rate limit and the gear extends in 5 s.

Angle of attack is solved each step from the lagged load factor through the trimmed polar
(flightctl/vehicle/data/hl20_trim_polar.json, generated from NASA's HL-20 DAVE-ML model by
tools/derive_guidance.py): the normal-force coefficient C_N = CL cos(a) + CD sin(a) must equal
nz W / (qbar S).  Lift and drag then come from the same polar, trimmed as the vehicle is flown:
surfaces through NASA's mixer (speedbrake = lower body flaps open, upper body flaps raised; pitch
trim = virtual elevator incl. the body flaps), with the ground-effect table below h/b = 2.5.
Alpha is capped at the largest trimmable alpha (5-8 deg supersonic with the speedbrake closed), so
the glider cannot pull more load factor than the real vehicle can trim.

Equations (wind axes, air-relative; a constant wind may be added to the ground track):
  dV/dt     = -D/m - g sin(gamma)
  dgamma/dt = (g/V) (n_L cos(phi) - cos(gamma)),  n_L = L/W
  dchi/dt   = (g/V) n_L sin(phi) / cos(gamma)
  dx/dt = V cos(gamma) cos(chi) + wind_x,  dy/dt = V cos(gamma) sin(chi) + wind_y,  dh/dt = V sin(gamma)
integrated with explicit Euler at a fixed step (default 0.05 s).  Standard atmosphere from
flightctl.core.atmosphere.  Runway elevation is taken as sea level.
"""

from __future__ import annotations

import bisect
import json
import math
import os
from dataclasses import dataclass

from flightctl.core import atmosphere as atm
from flightctl.core.state import GuidanceCommand, VehicleState

G_FPS2 = 32.174
WEIGHT_LB = 19100.0
S_FT2 = 286.45
POLAR_PATH = os.path.join(os.path.dirname(__file__), "data", "hl20_trim_polar.json")


def _bracket(axis: list[float], v: float) -> tuple[int, float]:
    """Index i and fraction f with v = axis[i] + f (axis[i+1]-axis[i]); clamped to the axis."""
    if v <= axis[0]:
        return 0, 0.0
    if v >= axis[-1]:
        return len(axis) - 2, 1.0
    i = bisect.bisect_right(axis, v) - 1
    return i, (v - axis[i]) / (axis[i + 1] - axis[i])


class TrimPolar:
    """Trimmed CL, CD of the HL-20 versus alpha, Mach, speedbrake, gear and height (ground effect)."""

    def __init__(self, path: str = POLAR_PATH):
        with open(path) as fh:
            d = json.load(fh)
        self.alpha_deg = d["alpha_deg"]
        self.mach = d["mach"]
        self.sb = d["speedbrake_deg"]
        self.cl = d["CL"]
        self.cd = d["CD"]
        self.de_trim = d["de_trim_deg"]
        self.trimmed = d["trimmed"]
        self.cm_nose_up = d["cm_cg_full_nose_up"]
        ge = d["ground_effect"]
        self.hob = ge["hob"]
        self.bspan_ft = ge["bspan_ft"]
        self.ge_cl = ge["CL"]
        self.ge_cd = ge["CD"]
        self.alpha_min_deg = self.alpha_deg[0]
        self.alpha_max_deg = self.alpha_deg[-1]

    def coefficients(self, alpha_deg: float, mach: float, speedbrake_deg: float,
                     gear_norm: float, h_rwy_ft: float) -> tuple[float, float]:
        """(CL, CD) trimmed; inputs clamped to the table ranges (as the DAVE-ML model does): linear
        in alpha, Mach, speedbrake and gear; below h/b = 2.5 plus the ground-effect increment
        relative to the table's top (its gear-down data scaled by the gear)."""
        return self._at(mach, speedbrake_deg, gear_norm, h_rwy_ft)(alpha_deg)

    def alpha_max_trim_deg(self, mach: float, speedbrake_deg: float, gear_norm: float) -> float:
        """Largest alpha the +/-30 deg virtual elevator can trim (full nose up: Cm about the CG = 0).

        The pitching moment at full nose-up elevator is interpolated in Mach, speedbrake and gear
        (the DAVE-ML tables are linear between their breakpoints) and its first zero crossing in
        alpha is returned; the tabulated alpha maximum if it never crosses.  Supersonic (Mach
        1.6-2.5) this is 5-8 deg with the speedbrake closed and less with it open."""
        im, fm = _bracket(self.mach, mach)
        isb, fsb = _bracket(self.sb, speedbrake_deg)
        g = min(max(gear_norm, 0.0), 1.0)
        tab = self.cm_nose_up
        al = self.alpha_deg
        prev = None
        for ia in range(len(al)):
            def corner(ig):
                a0 = tab[ig][isb][im][ia] + fm * (tab[ig][isb][im + 1][ia] - tab[ig][isb][im][ia])
                a1 = tab[ig][isb + 1][im][ia] + fm * (tab[ig][isb + 1][im + 1][ia] - tab[ig][isb + 1][im][ia])
                return a0 + fsb * (a1 - a0)
            c = corner(0)
            if g > 0.0:
                c += g * (corner(1) - c)
            if c < 0.0:
                if prev is None:
                    return al[0]
                return al[ia - 1] + prev / (prev - c) * (al[ia] - al[ia - 1])
            prev = c
        return al[-1]

    def alpha_for_cn(self, cn_req: float, mach: float, speedbrake_deg: float,
                     gear_norm: float, h_rwy_ft: float) -> tuple[float, float, float]:
        """Alpha (deg) giving the normal-force coefficient cn_req; clamped to the alpha range.

        Returns (alpha_deg, CL, CD).  Bisection on the tabulated alpha range (C_N increases
        with alpha over the HL-20 data, -2..26 deg), capped at the largest trimmable alpha
        (alpha_max_trim_deg): a load factor beyond it is not attainable.
        """
        lo = self.alpha_min_deg
        hi = max(min(self.alpha_max_deg, self.alpha_max_trim_deg(mach, speedbrake_deg, gear_norm)), lo + 0.5)
        coef = self._at(mach, speedbrake_deg, gear_norm, h_rwy_ft)

        def cn(a):
            cl, cd = coef(a)
            ar = math.radians(a)
            return cl * math.cos(ar) + cd * math.sin(ar), cl, cd

        c_lo, cl_lo, cd_lo = cn(lo)
        if cn_req <= c_lo:
            return lo, cl_lo, cd_lo
        c_hi, cl_hi, cd_hi = cn(hi)
        if cn_req >= c_hi:
            return hi, cl_hi, cd_hi
        for _ in range(12):
            mid = 0.5 * (lo + hi)
            c_m = cn(mid)[0]
            if c_m < cn_req:
                lo, c_lo = mid, c_m
            else:
                hi, c_hi = mid, c_m
        a = lo + (cn_req - c_lo) / (c_hi - c_lo) * (hi - lo) if c_hi > c_lo else lo
        cl, cd = coef(a)
        return a, cl, cd

    def _at(self, mach: float, speedbrake_deg: float, gear_norm: float, h_rwy_ft: float):
        """``coefficients`` at fixed Mach, speedbrake, gear and height, as a function of alpha alone:
        the brackets and table rows of those four are looked up once (the bisection above evaluates
        14 alphas), the arithmetic is that of ``coefficients``, operation for operation."""
        im, fm = _bracket(self.mach, mach)
        isb, fsb = _bracket(self.sb, speedbrake_deg)
        g = min(max(gear_norm, 0.0), 1.0)
        cl0_rows, cl1_rows, cd0_rows, cd1_rows = (
            (t[ig][isb][im], t[ig][isb][im + 1], t[ig][isb + 1][im], t[ig][isb + 1][im + 1])
            for t in (self.cl, self.cd) for ig in (0, 1))  # gear up and down
        hob = h_rwy_ft / self.bspan_ft
        ge_rows = None
        if hob < self.hob[-1]:
            ih, fh = _bracket(self.hob, hob)
            top = len(self.hob) - 1
            ge_rows = [((t[isb][i], t[isb][i + 1], t[isb + 1][i], t[isb + 1][i + 1]), f)
                       for t in (self.ge_cl, self.ge_cd) for i, f in ((ih, fh), (top - 1, 1.0))]
        axis = self.alpha_deg

        def bilinear(rows, fm_, ia, fa):
            r00, r01, r10, r11 = rows
            a00 = r00[ia] + fa * (r00[ia + 1] - r00[ia])
            a = a00 + fm_ * ((r01[ia] + fa * (r01[ia + 1] - r01[ia])) - a00)
            b00 = r10[ia] + fa * (r10[ia + 1] - r10[ia])
            b = b00 + fm_ * ((r11[ia] + fa * (r11[ia + 1] - r11[ia])) - b00)
            return a + fsb * (b - a)

        def coef(alpha_deg):
            ia, fa = _bracket(axis, alpha_deg)
            cl0 = bilinear(cl0_rows, fm, ia, fa)
            cd0 = bilinear(cd0_rows, fm, ia, fa)
            cl = cl0 + g * (bilinear(cl1_rows, fm, ia, fa) - cl0)
            cd = cd0 + g * (bilinear(cd1_rows, fm, ia, fa) - cd0)
            if ge_rows is not None:
                (ra, fa_), (rb, fb_), (rc, fc_), (rd, fd_) = ge_rows
                cl += bilinear(ra, fa_, ia, fa) - bilinear(rb, fb_, ia, fa)
                cd += bilinear(rc, fc_, ia, fa) - bilinear(rd, fd_, ia, fa)
            return cl, cd

        return coef


@dataclass(slots=True)
class GliderParams:
    tau_nz_s: float = 0.6
    tau_phi_s: float = 0.7
    phi_rate_max_dps: float = 20.0
    sb_rate_max_dps: float = 10.0
    gear_time_s: float = 5.0
    dt_s: float = 0.05
    wind_x_fps: float = 0.0
    wind_y_fps: float = 0.0
    h_cg_on_gear_ft: float = 5.0


class Glider:
    """HL-20 point-mass glider.  reset(...) sets the initial state; step(cmd) advances dt_s."""

    def __init__(self, params: GliderParams | None = None, polar: TrimPolar | None = None):
        self.p = params or GliderParams()
        self.polar = polar or TrimPolar()
        self.state = VehicleState()
        self.reset()

    def reset(self, x_rwy_ft: float = -300000.0, y_rwy_ft: float = 0.0, h_rwy_ft: float = 80000.0,
              psi_rwy_deg: float = 0.0, mach: float = 2.2, gamma_deg: float = -6.0, t_s: float = 0.0,
              phi_deg: float = 0.0) -> VehicleState:
        if not (1000.0 <= h_rwy_ft <= 100000.0):
            raise ValueError(f"Glider.reset: h_rwy_ft={h_rwy_ft} outside [1000, 100000]")
        if not (0.2 <= mach <= 3.0):
            raise ValueError(f"Glider.reset: mach={mach} outside [0.2, 3.0]")
        self.t = t_s
        self.x, self.y, self.h = x_rwy_ft, y_rwy_ft, h_rwy_ft
        self.v = mach * atm.sound_speed_fps(h_rwy_ft)
        self.gam = math.radians(gamma_deg)
        self.chi = math.radians(psi_rwy_deg)
        self.phi = math.radians(phi_deg)
        self.nz = math.cos(self.gam)
        self.sb = 0.0
        self.gear = 0.0
        self.alpha = 0.0
        self.touched_down = False
        self._derivs_and_state(self.nz)
        return self.state

    def _inputs(self, nz) -> tuple:
        return (nz, self.v, self.gam, self.chi, self.phi, self.sb, self.gear, self.h, self.x, self.y, self.t,
                self.touched_down, self.p.wind_x_fps, self.p.wind_y_fps)

    def _derivs_and_state(self, nz):
        self._last_inputs = self._inputs(nz)
        self._last_derivs = self._derivs(nz)
        return self._last_derivs

    def _derivs(self, nz):
        p = self.polar
        h = max(self.h, 0.0)
        rho = atm.density_slugft3(h)
        a_snd = atm.sound_speed_fps(h)
        mach = self.v / a_snd
        qbar = 0.5 * rho * self.v * self.v
        cn_req = nz * WEIGHT_LB / (qbar * S_FT2)
        alpha, cl, cd = p.alpha_for_cn(cn_req, mach, self.sb, self.gear, h)
        self.alpha = alpha
        lift = qbar * S_FT2 * cl
        drag = qbar * S_FT2 * cd
        ar = math.radians(alpha)
        nz_act = (lift * math.cos(ar) + drag * math.sin(ar)) / WEIGHT_LB
        n_l = lift / WEIGHT_LB
        g = G_FPS2
        m = WEIGHT_LB / g
        vdot = -drag / m - g * math.sin(self.gam)
        gdot = g / self.v * (n_l * math.cos(self.phi) - math.cos(self.gam))
        cdot = g / self.v * n_l * math.sin(self.phi) / math.cos(self.gam)
        vx = self.v * math.cos(self.gam) * math.cos(self.chi) + self.p.wind_x_fps
        vy = self.v * math.cos(self.gam) * math.sin(self.chi) + self.p.wind_y_fps
        hdot = self.v * math.sin(self.gam)
        s = self.state
        s.t_s = self.t
        s.x_rwy_ft, s.y_rwy_ft, s.h_rwy_ft = self.x, self.y, self.h
        s.vx_rwy_fps, s.vy_rwy_fps, s.hdot_fps = vx, vy, hdot
        psi = math.degrees(self.chi)
        s.psi_rwy_deg = (psi + 180.0) % 360.0 - 180.0
        s.vtas_fps = self.v
        s.vground_fps = math.hypot(vx, vy)
        s.keas_kt = self.v * math.sqrt(rho / atm.RHO0_SLUGFT3) / atm.KT_FPS
        s.mach = mach
        s.qbar_psf = qbar
        s.alpha_deg = alpha
        s.phi_deg = math.degrees(self.phi)
        s.gamma_deg = math.degrees(math.atan2(hdot, s.vground_fps))
        s.theta_deg = alpha * math.cos(self.phi) + math.degrees(self.gam)
        s.psi_deg = s.psi_rwy_deg
        s.r_rps = cdot * math.cos(self.phi)
        s.q_rps = cdot * math.sin(self.phi) + gdot * math.cos(self.phi)
        s.nz_g = nz_act
        s.gear_pos_norm = self.gear
        s.wow = self.touched_down
        return vdot, gdot, cdot, vx, vy, hdot

    def step(self, cmd: GuidanceCommand) -> VehicleState:
        """Advance one step of dt_s with the given command; returns the (shared) state record."""
        pr = self.p
        dt = pr.dt_s
        # the derivatives at the start of the step are those computed at the end of the last one
        # (or by reset), unless something changed the glider in between
        if self._inputs(self.nz) == self._last_inputs:
            vdot, gdot, cdot, vx, vy, hdot = self._last_derivs
        else:
            vdot, gdot, cdot, vx, vy, hdot = self._derivs_and_state(self.nz)
        self.v += vdot * dt
        self.gam += gdot * dt
        self.chi += cdot * dt
        self.x += vx * dt
        self.y += vy * dt
        self.h += hdot * dt
        self.t += dt
        # command lags
        self.nz += (cmd.nz_cmd_g - self.nz) * dt / pr.tau_nz_s
        dphi = (math.radians(cmd.phi_cmd_deg) - self.phi) * dt / pr.tau_phi_s
        lim = math.radians(pr.phi_rate_max_dps) * dt
        self.phi += min(max(dphi, -lim), lim)
        sb_c = min(max(cmd.speedbrake_cmd_deg, 0.0), 60.0)
        dsb = sb_c - self.sb
        lim = pr.sb_rate_max_dps * dt
        self.sb += min(max(dsb, -lim), lim)
        if cmd.gear_down:
            self.gear = min(1.0, self.gear + dt / pr.gear_time_s)
        if self.h <= pr.h_cg_on_gear_ft:
            self.touched_down = True
        self._derivs_and_state(self.nz)
        return self.state


@dataclass(slots=True)
class GuidedRun:
    """Summary of a guided glider flight (see run_guided)."""

    touchdown: bool = False
    t_td_s: float = 0.0
    x_td_ft: float = 0.0
    y_td_ft: float = 0.0
    sink_td_fps: float = 0.0
    keas_td_kt: float = 0.0
    phi_td_deg: float = 0.0
    gate_reached: bool = False  # passed x = gate_x_ft
    gate_dh_ft: float = 0.0  # height minus the approach reference at the gate
    gate_y_ft: float = 0.0
    gate_keas_kt: float = 0.0
    hac_side: int = 0
    max_turn_deg: float = 0.0
    sturn_s: float = 0.0
    t_al_s: float = -1.0  # time of the TAEM -> approach/landing handover
    phase_times_s: dict | None = None
    trace: list | None = None


def run_guided(glider: "Glider", guidance, x_rwy_ft: float, y_rwy_ft: float, h_rwy_ft: float,
               psi_rwy_deg: float, mach: float, gamma_deg: float, gate_x_ft: float = -12152.0,
               t_max_s: float = 900.0, record: bool = False) -> GuidedRun:
    """Fly the glider with a flightctl.guidance.Guidance from a TAEM interface state to touchdown.

    guidance.step is called every glider step (it holds its command between its own updates).
    gate_x_ft: the check gate (default 2 nmi before the threshold).
    """
    st = glider.reset(x_rwy_ft=x_rwy_ft, y_rwy_ft=y_rwy_ft, h_rwy_ft=h_rwy_ft,
                      psi_rwy_deg=psi_rwy_deg, mach=mach, gamma_deg=gamma_deg)
    guidance.reset(st)
    out = GuidedRun(hac_side=guidance.hac_side, phase_times_s={})
    trace = [] if record else None
    dt = glider.p.dt_s
    while st.t_s < t_max_s:
        cmd = guidance.step(st)
        ph = cmd.phase
        if ph not in out.phase_times_s:
            out.phase_times_s[ph] = st.t_s
        if ph == 0:
            out.sturn_s += dt
        if ph >= 4 and out.t_al_s < 0.0:
            out.t_al_s = st.t_s
        if ph == 2:
            out.max_turn_deg = max(out.max_turn_deg, guidance.taem.turn_deg)
        if not out.gate_reached and ph >= 3 and st.x_rwy_ft >= gate_x_ft:
            out.gate_reached = True
            out.gate_dh_ft = st.h_rwy_ft - guidance.al.geom.reference(st.x_rwy_ft)[0]
            out.gate_y_ft = st.y_rwy_ft
            out.gate_keas_kt = st.keas_kt
        if record:
            trace.append((st.t_s, st.x_rwy_ft, st.y_rwy_ft, st.h_rwy_ft, st.keas_kt, st.mach, st.qbar_psf,
                          st.alpha_deg, st.phi_deg, cmd.nz_cmd_g, cmd.phi_cmd_deg, cmd.speedbrake_cmd_deg, ph))
        st = glider.step(cmd)
        if st.wow:
            out.touchdown = True
            break
        if st.h_rwy_ft < 0.0:
            break
    out.t_td_s, out.x_td_ft, out.y_td_ft = st.t_s, st.x_rwy_ft, st.y_rwy_ft
    out.sink_td_fps, out.keas_td_kt, out.phi_td_deg = -st.hdot_fps, st.keas_kt, st.phi_deg
    out.trace = trace
    return out
