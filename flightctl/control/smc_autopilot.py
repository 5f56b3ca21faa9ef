"""The SMC/SMDO autopilot: the seed chapter's multiple-loop design (eqs. 8.44-8.62) on the HL-20.

Pure computation (no jsbsim, no I/O); plain floats per step.

Outer loop (eqs. 8.49-8.55), channels Nz and phi
------------------------------------------------
We track the normal load factor Nz itself (Nz = -Az/g, positive up; the state's
``nz_g``), not Az: same loop, sign flipped, units of g. The quasi-cascade model
(8.44) for this vehicle is

    d/dt [Nz ]   [ b_p  b_q        ] [p]   [f_Nz ]
         [phi] = [ 1    tan(th)s(ph)] [q] + [f_phi]

The phi row is the kinematics of eq. 8.40 (the r cos(phi) tan(theta) term goes
into f_phi). The Nz row, garbled in the chapter, is derived for the HL-20 in
docs/smc_autopilot.md: Nz = qbar S C_N / W, and to first order only alpha moves
C_N on the control time scale, so dNz/dt = (qbar S C_Nalpha / W) alpha_dot; with
alpha_dot = q - tan(beta)(p cos(alpha) + r sin(alpha)) + (terms free of p, q),

    b_q = qbar S C_Nalpha / W              [g per rad/s per s]
    b_p = -b_q tan(beta) cos(alpha)

C_Nalpha comes from the onboard effectiveness tables (flightctl.control.effectiveness),
never from JSBSim. With sigma_i = e_i = command - output (8.50),
sigma_dot = d - lambda, lambda = B [p, q] (8.51), d = command rate - f, and the
virtual controls are  [p_c, q_c] = B^-1 (d_hat + K sigma)  (8.49).

Inner loop (eqs. 8.56-8.62), channels p, q, r
---------------------------------------------
sigma_L = p_c - p, sigma_M = q_c - q, sigma_N = r_c + r_cSAS - r with the
turn-coordination SAS r_cSAS = (g/U) sin(phi) (8.57, 8.58). Euler's equations
without products of inertia give the known coupling terms:
    p_dot = (Iyy-Izz)/Ixx q r + L + f_L,  q_dot = (Izz-Ixx)/Iyy p r + M + f_M,
    r_dot = (Ixx-Iyy)/Izz p q + N + f_N,
so the angular-acceleration commands are (8.59)
    L_c = f~_L - (Iyy-Izz)/Ixx q r + K_L sigma_L   (likewise M_c, N_c),
f~ being the SMDO estimate of the lumped disturbance (command rate minus every
unmodelled moment: the bare airframe's aerodynamics beyond the onboard pitching moment and
rolling moment of sideslip, which are known terms, the actuators' lag beyond their model, gusts).

Observers (8.52-8.55, 8.60-8.62): one super-twisting SMDO per channel
(flightctl.control.smc.SuperTwistingSMDO, implicit discretization), s = sigma + z,
z_dot = lambda - v; the known rate of sigma is -lambda, where for the inner loop
lambda is the coupling plus the angular acceleration the allocated (clamped)
virtual deflections produce by the onboard model (so saturation does not wind
the estimate up). The estimate used in the control laws is the injection v
through a first-order filter of time constant tau_i: condition (c) of sec. 8.3.3
is about these filters.

B_A (8.47): L_c, M_c, N_c -> virtual deflections through the onboard model's
3x3 inverse (flightctl.control.effectiveness.EffectivenessModel.virtual_commands, central-difference
slopes). NASA's flap tables kink at the base deflections, so this inverse can miss the
commanded acceleration by up to 45 % (Mach 0.9, trailing edge down, docs/effectiveness.md);
the one-sided inverse is exact on the grid but switches slope when a command crosses zero,
which made the pitch command jump around trim in our tests. We keep the continuous central
inverse and leave the gain error to the observers, which is what they are for.

Parameter conditions of sec. 8.3.3, checked at construction:
  (a) K_i > 0 for every channel;
  (b) K_i > K_j for every inner i in (L, M, N) and outer j in (Nz, phi);
  (c) 1/tau_i > K_j for every observer i and outer gain j.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from flightctl.control.effectiveness import EffectivenessModel, solve3
from flightctl.control.smc import SuperTwistingSMDO
from flightctl.core.state import GuidanceCommand, VehicleState
from flightctl.control.base import VirtualCommand

G0_FPS2 = 32.174049
DEG = math.pi / 180.0
VIRTUAL_LIMIT_DEG = 30.0
KNOWN_SIDESLIP = ("off", "roll", "roll+yaw")  # SmcConfig.known_sideslip


class SmcConfigError(ValueError):
    """A configuration that violates one of the seed's parameter conditions (a)-(c)."""


@dataclass(frozen=True)
class SmcConfig:
    # sliding-surface gains, 1/s (8.49, 8.59); K_Nz and K_M at qbar_ref_psf (see the gain scale)
    k_nz: float = 1.3
    k_phi: float = 1.4
    k_p: float = 3.0
    k_q: float = 2.5
    k_r: float = 2.0
    # bounds on the derivative of each lumped disturbance (super-twisting gains 1.5 sqrt(L), 1.1 L)
    l_nz: float = 2.0  # g/s^2
    l_phi: float = 0.5  # rad/s^2
    l_p: float = 3.0  # rad/s^3
    l_q: float = 3.0
    l_r: float = 1.0
    # time constants of the estimate filters, s (condition (c))
    tau_nz: float = 0.4
    tau_phi: float = 0.4
    tau_p: float = 0.3
    tau_q: float = 0.25
    tau_r: float = 0.3
    # virtual rate command limits
    p_c_max_dps: float = 20.0
    q_c_max_dps: float = 15.0
    # known dynamics (extensions of the seed's known rates 8.51/8.60; docs/smc_autopilot.md):
    # the flight-path curvature term of alpha-dot in the Nz channel, the onboard bare-airframe
    # pitching moment in the q channel, and the command rates in every channel's known rate
    known_kinematics: bool = True
    known_airframe: bool = True
    # the elevator's direct lift (the modelled pitch deflection's rate times dNz/d(pitch)) in the
    # Nz channel's known rate: without it the Nz observer takes the surfaces' own lift for a
    # disturbance and closes a fast loop through it (the lifting body's elevons sit aft of the CG)
    known_direct_lift: bool = True
    # the bare airframe's sideslip moments (onboard Cl_beta, Cn_beta about the CG, scheduled with the
    # rest) as known dynamics, as the pitching moment is in the q channel: "roll" the rolling moment
    # in the p channel, so that a gust's sideslip rolls the vehicle through a known term instead of
    # one the p observer must first estimate (moderate turbulence below 100 ft: the dihedral effect
    # of the gusts' sideslip takes over half of the roll control a quarter of the time);
    # "roll+yaw" the yawing moment in the r channel as well (which then cancels the airframe's
    # weathervane stability at once, and the sideslip grows); "off" neither (docs/smc_autopilot.md)
    known_sideslip: str = "roll"
    # the share of those moments taken as known; the rest is left to the observers. With all of it
    # (1.0, flightctl 0.9.0) the sideslip-to-roll path's gain closed a roll-yaw oscillation in the
    # flare with a body flap jammed and the constrained allocator (jam campaign 33 -> 19 of 60 inside
    # every limit); half of it keeps the gain in turbulence (docs/smc_autopilot.md)
    known_sideslip_fraction: float = 0.5
    # the outer channels' known rate from the *commanded* body rates [p_c, q_c] (so that the outer
    # observers also estimate, and the outer loop corrects, the inner loop's tracking error), back to
    # the measured rates while a rate command or a virtual surface saturates (anti-windup). Off: it
    # made the 0.3 g Nz steps 20-30 % overshoot at three of the four maneuver conditions (the outer
    # observer then carries the inner loop's lag); docs/smc_autopilot.md
    outer_known_from_commands: bool = False
    # turn coordination: the seed's r_SAS = (g/U) sin(phi) (8.57), plus the bank command's rate
    # (the command model's) times tan(alpha) with stability_axis_roll, so that a commanded roll
    # turns about the velocity vector rather than the body axis (at the flare's 15-20 deg of alpha
    # a body-axis roll trades bank for sideslip); the command's rate, not the measured or the
    # virtual roll rate: what turbulence does to the roll is not coordinated, it is corrected
    stability_axis_roll: bool = True
    # time constant of the command-rate feed-forward in the inner control laws (0: none)
    ff_tau_s: float = 0.15
    # the estimate filters of condition (c), per channel: "first", 1/(tau s + 1) on the injection, or
    # "ramp", (1 + 2 tau s)/(1 + tau s)^2, which follows a ramp of the disturbance without lag;
    # one letter per channel in the order Nz, phi, p, q, r ("f" or "r")
    estimate_filters: str = "fffrf"
    # command models of the outer channels (second order, natural frequency rad/s and damping;
    # wn 0: the raw command): the sliding variables track the model, whose rate is fed forward
    nz_ref_wn: float = 5.0
    nz_ref_zeta: float = 0.9
    phi_ref_wn: float = 3.0
    phi_ref_zeta: float = 0.9
    # the pitch channels' gains (K_Nz, K_M), their estimate filters' bandwidths (1/tau_Nz, 1/tau_M)
    # and the Nz command model's frequency scale with sqrt(qbar / qbar_ref) (the short-period
    # frequency's scaling), clamped to [gain_scale_min, gain_scale_max]; qbar_ref_psf 0: constant
    qbar_ref_psf: float = 300.0
    # K_L scales the same way (scaled_roll): at low dynamic pressure the same roll-acceleration demand
    # takes more deflection, and a fixed K_L drove the rate-limited body flaps into a roll limit
    # cycle in moderate turbulence in the flare (docs/smc_autopilot.md)
    scaled_roll: bool = True
    gain_scale_min: float = 0.6
    gain_scale_max: float = 1.2
    # angle-of-attack protection on the pitch-rate command (not in the seed): below alpha_min or
    # above alpha_max the virtual pitch-rate command may only move alpha back, at k_alpha per s
    alpha_min_deg: float = -1.0
    alpha_max_deg: float = 30.0  # above NASA's 26 deg subsonic limiter: never acts in a normal flare (15-22 deg)
    k_alpha: float = 3.0  # 1/s; 1.0 let the seed-gust push-over reach alpha -15 deg at the 40-nmi interface's 185 s
    alpha_lead_s: float = 1.0  # protection acts on alpha predicted this far ahead (alpha + lead * q)
    rate_hz: float = 60.0
    # the onboard model (effectiveness per unit qbar, C_Nalpha, B_A's inverse) is looked up at
    # this rate and scaled by the current dynamic pressure every step
    schedule_hz: float = 10.0
    # onboard actuator model of eq. 8.43 (first-order lag tau, plus the rate limit), used for
    # the angular acceleration the surfaces actually deliver in the observers' known rate
    actuator_tau_s: float = 0.05
    actuator_rate_dps: float = 30.0
    # vehicle (reference README): weight and inertias
    weight_lb: float = 19100.0
    ixx: float = 7512.0
    iyy: float = 33594.0
    izz: float = 35644.0
    area_ft2: float = 286.45

    def gains_at(self, scale: float) -> dict[str, float]:
        """The sliding-surface gains at a gain scale (K_Nz and K_M scale with sqrt(qbar / qbar_ref)
        between gain_scale_min and gain_scale_max; the others are constant)."""
        return {"K_Nz": self.k_nz * scale, "K_phi": self.k_phi, "K_L": self.k_p * (scale if self.scaled_roll else 1.0),
                "K_M": self.k_q * scale, "K_N": self.k_r}

    def check(self) -> None:
        """Conditions (a)-(c) of sec. 8.3.3 at every flight condition of the gain schedule (the
        gains are linear in the scale, so its two ends suffice): (a) every K > 0; (b) every inner K
        exceeds every outer K at the same condition; (c) every 1/tau exceeds every outer K."""
        if not (self.qbar_ref_psf >= 0.0 and 0.0 < self.gain_scale_min <= 1.0 <= self.gain_scale_max <= 3.0):
            raise SmcConfigError(f"SMC/SMDO: qbar_ref_psf = {self.qbar_ref_psf} must be >= 0 and the gain scale bounds "
                                 f"[{self.gain_scale_min}, {self.gain_scale_max}] must hold 1 inside (0, 3]")
        scales = (self.gain_scale_min, self.gain_scale_max) if self.qbar_ref_psf > 0.0 else (1.0,)
        at = ""
        outer_max = {"K_Nz": 0.0, "K_phi": 0.0}
        for g in scales:
            k = self.gains_at(g)
            at = f" at gain scale {g}" if len(scales) > 1 else ""
            for name, v in k.items():
                if not v > 0.0:
                    raise SmcConfigError(f"SMC/SMDO condition (a) violated: {name} = {v:.4g}{at} must be > 0")
            for ni in ("K_L", "K_M", "K_N"):
                for no in ("K_Nz", "K_phi"):
                    if not k[ni] > k[no]:
                        raise SmcConfigError(f"SMC/SMDO condition (b) violated: inner {ni} = {k[ni]:.4g} must exceed outer "
                                             f"{no} = {k[no]:.4g}{at}")
            for no in outer_max:
                outer_max[no] = max(outer_max[no], k[no])
        outer = outer_max
        taus = {"tau_Nz": self.tau_nz, "tau_phi": self.tau_phi, "tau_L": self.tau_p, "tau_M": self.tau_q, "tau_N": self.tau_r}
        for nt, tau in taus.items():
            if not tau >= 0.0:
                raise SmcConfigError(f"SMC/SMDO: {nt} = {tau} must be >= 0 (0: the injection unfiltered)")
            for no, ohi in outer.items():
                if tau > 0.0 and not 1.0 / tau > ohi:
                    raise SmcConfigError(f"SMC/SMDO condition (c) violated: 1/{nt} = {1.0 / tau:.3g} must exceed {no} = "
                                         f"{ohi:.4g}" + (" (its largest scheduled value)" if len(scales) > 1 else ""))
        for name in ("l_nz", "l_phi", "l_p", "l_q", "l_r", "p_c_max_dps", "q_c_max_dps", "rate_hz"):
            if not getattr(self, name) > 0.0:
                raise SmcConfigError(f"SMC/SMDO: {name} = {getattr(self, name)} must be > 0")
        if len(self.estimate_filters) != 5 or set(self.estimate_filters) - {"f", "r"}:
            raise SmcConfigError(f"SMC/SMDO: estimate_filters = {self.estimate_filters!r}: five letters f (first order) "
                                 "or r (ramp), for Nz, phi, p, q, r")
        if self.known_sideslip not in KNOWN_SIDESLIP:
            raise SmcConfigError(f"SMC/SMDO: known_sideslip = {self.known_sideslip!r}: one of "
                                 f"{', '.join(KNOWN_SIDESLIP)}")
        if not 0.0 < self.known_sideslip_fraction <= 1.0:
            raise SmcConfigError(f"SMC/SMDO: known_sideslip_fraction = {self.known_sideslip_fraction} is out of "
                                 "range (0, 1]")
        if not self.ff_tau_s >= 0.0:
            raise SmcConfigError(f"SMC/SMDO: ff_tau_s = {self.ff_tau_s} must be >= 0 (0: no feed-forward)")
        for name in ("nz_ref_wn", "phi_ref_wn"):
            if not 0.0 <= getattr(self, name) <= 50.0:
                raise SmcConfigError(f"SMC/SMDO: {name} = {getattr(self, name)} is out of range [0, 50] rad/s (0: no model)")
        for name in ("nz_ref_zeta", "phi_ref_zeta"):
            if not 0.3 <= getattr(self, name) <= 3.0:
                raise SmcConfigError(f"SMC/SMDO: {name} = {getattr(self, name)} is out of range [0.3, 3]")


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def _oscillator_transition(wn: float, zeta: float, t: float) -> tuple[float, float, float, float]:
    """exp(A t) of A = [[0, 1], [-wn^2, -2 zeta wn]], row major (closed form)."""
    e = math.exp(-zeta * wn * t)
    if abs(zeta - 1.0) < 1e-9:
        return e * (1.0 + wn * t), e * t, -e * wn * wn * t, e * (1.0 - wn * t)
    if zeta < 1.0:
        wd = wn * math.sqrt(1.0 - zeta * zeta)
        c, sn = math.cos(wd * t), math.sin(wd * t)
    else:
        wd = wn * math.sqrt(zeta * zeta - 1.0)
        c, sn = math.cosh(wd * t), math.sinh(wd * t)
    k = zeta * wn / wd
    return e * (c + k * sn), e * sn / wd, -e * wn * wn / wd * sn, e * (c - k * sn)


class _Reference:
    """Second-order command model x'' = wn^2 (c - x) - 2 zeta wn x', the command held over each step
    (exact zero-order-hold discretisation, recomputed when the step or wn changes). wn = 0: x
    follows c at once."""

    __slots__ = ("wn", "zeta", "x", "v", "_key", "_phi")

    def __init__(self, wn: float, zeta: float):
        self.wn, self.zeta = float(wn), float(zeta)
        self.x = self.v = 0.0
        self._key = None
        self._phi = (1.0, 0.0, 0.0, 1.0)

    def reset(self, x0: float) -> None:
        self.x, self.v = x0, 0.0

    def step(self, c: float, dt: float, scale: float = 1.0) -> float:
        wn = self.wn * scale
        if wn <= 0.0:
            self.x, self.v = c, 0.0
            return c
        if self._key != (dt, wn):
            self._phi = _oscillator_transition(wn, self.zeta, dt)
            self._key = (dt, wn)
        a, b, cc, d = self._phi
        e = self.x - c
        e, self.v = a * e + b * self.v, cc * e + d * self.v
        self.x = c + e
        return self.x


class _Channel:
    """One SMC/SMDO channel: sliding variable, observer, filtered estimate."""

    __slots__ = ("obs", "tau", "ramp", "sigma", "d_f", "d_1", "d_2", "lam", "_dt")

    def __init__(self, L: float, tau: float, ramp: bool = False):
        self.obs = SuperTwistingSMDO(L)
        self.tau = tau
        self.ramp = ramp
        self.sigma = 0.0
        self.d_f = self.d_1 = self.d_2 = 0.0
        self.lam = 0.0  # the known part lambda held over the coming interval
        self._dt = None  # a sample time at which the observer's step may skip its checks

    def reset(self, sigma: float, d0: float) -> None:
        self.obs.reset(sigma, d0)
        self.sigma = sigma
        self.d_f = self.d_1 = self.d_2 = d0
        self.lam = 0.0

    def update(self, sigma: float, known_rate: float, dt: float, scale: float = 1.0) -> float:
        """The estimate at this sample; ``known_rate``: the known rate of sigma over the elapsed
        interval (-lambda, plus the command's own rate); ``scale``: the filter's bandwidth factor
        (its time constant is tau / scale)."""
        self.sigma = sigma
        obs = self.obs
        if dt == self._dt:  # obs.step without its checks, which passed at this dt
            v = obs.step_implicit(sigma, known_rate, dt)
        else:
            v = obs.step(sigma, known_rate, dt)
            if obs.takes_step_implicit(dt) and type(dt) is float:
                self._dt = dt
        tau = self.tau / scale
        if tau <= 0.0:
            self.d_f = v
        elif self.ramp:
            # (1 + 2 tau s)/(1 + tau s)^2 = 2/(1 + tau s) - 1/(1 + tau s)^2
            a = dt / (tau + dt)
            self.d_1 += a * (v - self.d_1)
            self.d_2 += a * (self.d_1 - self.d_2)
            self.d_f = 2.0 * self.d_1 - self.d_2
        else:
            self.d_f += dt / (tau + dt) * (v - self.d_f)
        return self.d_f


class SmcAutopilot:
    """Cascaded SMC/SMDO (seed sec. 8.3.3) with the onboard effectiveness model."""

    name = "smc"
    telemetry_names = (
        "sigma_nz", "sigma_phi", "s_nz", "s_phi", "dhat_nz", "dhat_phi",
        "p_c_dps", "q_c_dps", "r_c_total_dps",
        "sigma_p", "sigma_q", "sigma_r", "s_p", "s_q", "s_r", "dhat_p", "dhat_q", "dhat_r",
        "L_c_rps2", "M_c_rps2", "N_c_rps2", "b_q_nz", "r_sas_dps",
    )

    def __init__(self, config: SmcConfig | None = None, model: EffectivenessModel | None = None):
        self.cfg = config or SmcConfig()
        self.cfg.check()
        self.rate_hz = self.cfg.rate_hz
        self.model = model or EffectivenessModel()
        c = self.cfg
        ramp = [f == "r" for f in c.estimate_filters]
        self.ch_nz = _Channel(c.l_nz, c.tau_nz, ramp[0])
        self.ch_phi = _Channel(c.l_phi, c.tau_phi, ramp[1])
        self.ch_p = _Channel(c.l_p, c.tau_p, ramp[2])
        self.ch_q = _Channel(c.l_q, c.tau_q, ramp[3])
        self.ch_r = _Channel(c.l_r, c.tau_r, ramp[4])
        self.ref_nz = _Reference(c.nz_ref_wn, c.nz_ref_zeta)
        self.ref_phi = _Reference(c.phi_ref_wn, c.phi_ref_zeta)
        self.out = VirtualCommand()
        self.p_c = self.q_c = self.r_tot = 0.0
        self.L_c = self.M_c = self.N_c = 0.0
        self.b_q = 0.0
        self.r_sas = 0.0
        self.act = [0.0, 0.0, 0.0]  # modelled virtual deflections (pitch, roll, yaw), deg
        self._a_ff_dt = self._a_ff_v = None  # the feed-forward's smoothing factor, for the last dt
        self._sched_every = max(1, int(round(self.cfg.rate_hz / self.cfg.schedule_hz)))
        self._sched_left = None
        # constants of the step, from the frozen configuration (the same products as written in step)
        self._k_cp = (c.iyy - c.izz) / c.ixx
        self._k_cq = (c.izz - c.ixx) / c.iyy
        self._k_cr = (c.ixx - c.iyy) / c.izz
        self._pmax = c.p_c_max_dps * DEG
        self._qmax = c.q_c_max_dps * DEG
        self._k_cm = c.area_ft2 * self.model.cbar_ft / c.iyy  # pitch acceleration per unit qbar and Cm
        self._k_lb = self._k_nb = 0.0  # roll and yaw acceleration per unit qbar and deg of beta

    # ------------------------------------------------------------- helpers
    def _schedule(self, s: VehicleState, sb_deg: float) -> None:
        """Look the onboard model up at the current condition (per unit qbar)."""
        m = self.model
        # cn_alpha and B per unit qbar (rows pdot,qdot,rdot; cols roll,pitch,yaw), the elevator's
        # direct lift and the bare airframe's Cm at this alpha, from one look-up
        self._cna, b1, cnp, cm_here = self.model.schedule_terms(s.mach, s.alpha_deg, sb_deg, 1.0)
        self._b1 = b1
        # B_A per unit qbar: the columns of the (regularised, still linear) inverse; rows roll,pitch,yaw
        c0, c1, c2 = solve3(b1, 1.0, 0.0, 0.0), solve3(b1, 0.0, 1.0, 0.0), solve3(b1, 0.0, 0.0, 1.0)
        self._binv1 = ((c0[0], c1[0], c2[0]), (c0[1], c1[1], c2[1]), (c0[2], c1[2], c2[2]))
        self._cnd = cnp if self.cfg.known_direct_lift else 0.0
        c = self.cfg
        if c.qbar_ref_psf > 0.0:
            g = math.sqrt(max(s.qbar_psf, 1.0) / c.qbar_ref_psf)
            self._gs = c.gain_scale_min if g < c.gain_scale_min else c.gain_scale_max if g > c.gain_scale_max else g
        else:
            self._gs = 1.0
        if self.cfg.known_airframe:
            # bare-airframe pitching moment about the CG, linear in alpha about the scheduling point
            a0 = s.alpha_deg
            cm0 = cm_here
            self._cm_a0, self._cm0, self._cm_alpha = a0, cm0, m.cm_cg(s.mach, a0 + 1.0, sb_deg) - cm0
        if c.known_sideslip != "off":
            clb, cnb = m.beta_derivatives_per_deg(s.mach, s.alpha_deg, sb_deg)
            f = c.known_sideslip_fraction
            self._k_lb = f * (c.area_ft2 * m.b_ft * clb / c.ixx)
            self._k_nb = f * (c.area_ft2 * m.b_ft * cnb / c.izz) if c.known_sideslip == "roll+yaw" else 0.0
        self._sched_left = self._sched_every

    def _outer_matrix(self, s: VehicleState, sb_deg: float) -> tuple[float, float, float, float]:
        c = self.cfg
        cna = self._cna if self._sched_left is not None else self.model.cn_alpha_per_rad(s.mach, s.alpha_deg, sb_deg)
        b_q = max(s.qbar_psf, 1.0) * c.area_ft2 * cna / c.weight_lb
        b_p = -b_q * math.tan(s.beta_deg * DEG) * math.cos(s.alpha_deg * DEG)
        th, ph = s.theta_deg * DEG, s.phi_deg * DEG
        return b_p, b_q, 1.0, math.tan(th) * math.sin(ph)

    def _known_outer(self, s: VehicleState, b_q: float) -> tuple[float, float]:
        """Known parts of Nz-dot and phi-dot free of p and q: the flight-path curvature term of
        alpha-dot, -b_q (g/V)(Nz - cos(gamma) cos(phi)), and the kinematic tan(theta) cos(phi) r."""
        if not self.cfg.known_kinematics:
            return 0.0, 0.0
        v = max(s.vtas_fps, 50.0)
        ph = s.phi_deg * DEG
        f_nz = -b_q * G0_FPS2 / v * (s.nz_g - math.cos(s.gamma_deg * DEG) * math.cos(ph))
        return f_nz, math.tan(s.theta_deg * DEG) * math.cos(ph) * s.r_rps

    def _airframe_qdot(self, s: VehicleState, qbar: float) -> float:
        """Pitch acceleration of the bare airframe (surfaces at their speedbrake base), rad/s^2."""
        if not self.cfg.known_airframe:
            return 0.0
        cm = self._cm0 + self._cm_alpha * (s.alpha_deg - self._cm_a0)
        return qbar * self._k_cm * cm

    def reset(self, s: VehicleState, cmd: GuidanceCommand) -> None:
        """Bumpless start: sigma from the current state; every estimate is initialised
        so that the first command reproduces the current virtual deflection (zero here:
        the loop's allocator starts from its own trim), i.e. the observers absorb trim."""
        sb = cmd.speedbrake_cmd_deg
        self._schedule(s, sb)
        b_p, b_q, c21, c22 = self._outer_matrix(s, sb)
        self.b_q = b_q
        f_nz, f_phi = self._known_outer(s, b_q)
        # outer: choose d0 so that the first [p_c, q_c] equals the current [p, q]
        lam_nz = b_p * s.p_rps + b_q * s.q_rps + f_nz
        lam_phi = c21 * s.p_rps + c22 * s.q_rps + f_phi
        self.ref_nz.reset(cmd.nz_cmd_g)
        self.ref_phi.reset(cmd.phi_cmd_deg * DEG)
        sig_nz = cmd.nz_cmd_g - s.nz_g
        sig_phi = (cmd.phi_cmd_deg - s.phi_deg) * DEG
        self.ch_nz.reset(sig_nz, lam_nz - self._gs * self.cfg.k_nz * sig_nz)
        self.ch_phi.reset(sig_phi, lam_phi - self.cfg.k_phi * sig_phi)
        self.ch_nz.lam, self.ch_phi.lam = lam_nz, lam_phi
        # inner: d0 reproduces the current (trim) deflections, which the caller gives via
        # trim_virtual_deg (default zero), with zero sliding variables
        self._trim = self.trim_virtual_deg
        qbar = max(s.qbar_psf, 1.0)
        b = self.model.virtual_b(s.mach, s.alpha_deg, sb, qbar)
        roll0, pitch0, yaw0 = self._trim[1], self._trim[0], self._trim[2]
        acc = [b[i][0] * roll0 + b[i][1] * pitch0 + b[i][2] * yaw0 for i in range(3)]
        c = self.cfg
        cp = self._k_cp * s.q_rps * s.r_rps
        cq = self._k_cq * s.p_rps * s.r_rps
        cr = self._k_cr * s.p_rps * s.q_rps
        m_air = self._airframe_qdot(s, qbar)
        l_air = qbar * self._k_lb * s.beta_deg
        n_air = qbar * self._k_nb * s.beta_deg
        self.ch_p.reset(0.0, acc[0] + cp + l_air)
        self.ch_q.reset(0.0, acc[1] + cq + m_air)
        self.ch_r.reset(0.0, acc[2] + cr + n_air)
        self.ch_p.lam, self.ch_q.lam, self.ch_r.lam = acc[0] + cp + l_air, acc[1] + cq + m_air, acc[2] + cr + n_air
        self.p_c, self.q_c = s.p_rps, s.q_rps
        self._saturated = False
        self.r_sas = G0_FPS2 / max(s.vtas_fps, 50.0) * math.sin(s.phi_deg * DEG)
        if self.cfg.stability_axis_roll:
            self.r_sas += s.p_rps * math.tan(min(max(s.alpha_deg, 0.0), 25.0) * DEG)
        self.r_tot = cmd.r_cmd_dps * DEG + self.r_sas
        self.act = [pitch0, roll0, yaw0]
        # previous commands (their rates over each interval are known) and the feed-forwards
        self._prev = [cmd.nz_cmd_g, cmd.phi_cmd_deg * DEG, self.p_c, self.q_c, self.r_tot]
        self._ff = [0.0, 0.0, 0.0, 0.0, 0.0]

    trim_virtual_deg = (0.0, 0.0, 0.0)  # (pitch, roll, yaw) at reset; set by the loop if known

    def step(self, s: VehicleState, cmd: GuidanceCommand, dt_s: float) -> VirtualCommand:
        # (the hot path: clamps and _outer_matrix written out, configuration constants bound once)
        c = self.cfg
        sb = cmd.speedbrake_cmd_deg
        self._sched_left -= 1
        if self._sched_left <= 0:
            self._schedule(s, sb)
        prev, ff = self._prev, self._ff
        if dt_s != self._a_ff_dt:
            self._a_ff_dt, self._a_ff_v = dt_s, self._a_ff(dt_s)
        a_ff = self._a_ff_v
        # ---------------------------------------------------------- outer loop
        # _outer_matrix(s, sb)
        # max(qbar, 1) and max(V, 50) once (written as max's own rule: the first unless the second is larger)
        qbar = s.qbar_psf
        qbar = 1.0 if 1.0 > qbar else qbar
        u = s.vtas_fps
        u = 50.0 if 50.0 > u else u
        b_q = qbar * c.area_ft2 * self._cna / c.weight_lb
        b_p = -b_q * math.tan(s.beta_deg * DEG) * math.cos(s.alpha_deg * DEG)
        c21, c22 = 1.0, math.tan(s.theta_deg * DEG) * math.sin(s.phi_deg * DEG)
        self.b_q = b_q
        # the commands through their models (the raw commands when the models are off)
        gs = self._gs
        nz_c = self.ref_nz.step(cmd.nz_cmd_g, dt_s, gs)
        phi_c = self.ref_phi.step(cmd.phi_cmd_deg * DEG, dt_s)
        sig_nz = nz_c - s.nz_g
        sig_phi = phi_c - s.phi_deg * DEG
        # the commands' rates over the elapsed interval are known (a command step is no disturbance)
        rn, rp = (nz_c - prev[0]) / dt_s, (phi_c - prev[1]) / dt_s
        prev[0], prev[1] = nz_c, phi_c
        d_nz = self.ch_nz.update(sig_nz, rn - self.ch_nz.lam, dt_s, gs)
        d_phi = self.ch_phi.update(sig_phi, rp - self.ch_phi.lam, dt_s)
        # feed-forward of the commands' rates: the models' own rates, or the raw rates smoothed
        ff[0] = self.ref_nz.v if c.nz_ref_wn > 0.0 else ff[0] + a_ff * (rn - ff[0])
        ff[1] = self.ref_phi.v if c.phi_ref_wn > 0.0 else ff[1] + a_ff * (rp - ff[1])
        f_nz, f_phi = self._known_outer(s, b_q)
        a1 = ff[0] - f_nz + d_nz + gs * c.k_nz * sig_nz
        a2 = ff[1] - f_phi + d_phi + c.k_phi * sig_phi
        det = b_p * c22 - b_q * c21
        if abs(det) < 1e-6:
            det = -1e-6
        p_c = (c22 * a1 - b_q * a2) / det
        q_c = (-c21 * a1 + b_p * a2) / det
        pmax, qmax = self._pmax, self._qmax
        p_c = -pmax if p_c < -pmax else pmax if p_c > pmax else p_c
        q_c = -qmax if q_c < -qmax else qmax if q_c > qmax else q_c
        # alpha protection: alpha_dot ~ q, so bound q_c by the rate that returns alpha inside
        p_rps, q_rps, r_rps = s.p_rps, s.q_rps, s.r_rps
        alpha_pred = s.alpha_deg + c.alpha_lead_s * q_rps / DEG
        limited = self._saturated
        if alpha_pred < c.alpha_min_deg:
            q_c = max(q_c, c.k_alpha * (c.alpha_min_deg - alpha_pred) * DEG)
            limited = True
        elif alpha_pred > c.alpha_max_deg:
            q_c = min(q_c, -c.k_alpha * (alpha_pred - c.alpha_max_deg) * DEG)
            limited = True
        self.p_c, self.q_c = p_c, q_c
        # known parts held over the next interval (8.51, with the known kinematics): from the rate
        # commands unless one is limited or a virtual surface sat at its stop last step
        if c.outer_known_from_commands and not limited and -pmax < p_c < pmax and -qmax < q_c < qmax:
            pk, qk = p_c, q_c
        else:
            pk, qk = p_rps, q_rps
        self.ch_nz.lam = b_p * pk + b_q * qk + f_nz
        self.ch_phi.lam = c21 * pk + c22 * qk + f_phi
        # ---------------------------------------------------------- inner loop
        self.r_sas = G0_FPS2 / u * math.sin(s.phi_deg * DEG)
        if c.stability_axis_roll:
            a = s.alpha_deg
            self.r_sas += ff[1] * math.tan((0.0 if a < 0.0 else 25.0 if a > 25.0 else a) * DEG)
        r_tot = cmd.r_cmd_dps * DEG + self.r_sas
        self.r_tot = r_tot
        sp = p_c - p_rps
        sq = q_c - q_rps
        sr = r_tot - r_rps
        rpc, rqc, rrc = (p_c - prev[2]) / dt_s, (q_c - prev[3]) / dt_s, (r_tot - prev[4]) / dt_s
        prev[2], prev[3], prev[4] = p_c, q_c, r_tot
        dp = self.ch_p.update(sp, rpc - self.ch_p.lam, dt_s)
        dq = self.ch_q.update(sq, rqc - self.ch_q.lam, dt_s, gs)
        dr = self.ch_r.update(sr, rrc - self.ch_r.lam, dt_s)
        ff[2] += a_ff * (rpc - ff[2])
        ff[3] += a_ff * (rqc - ff[3])
        ff[4] += a_ff * (rrc - ff[4])
        cp = self._k_cp * q_rps * r_rps
        cq = self._k_cq * p_rps * r_rps
        cr = self._k_cr * p_rps * q_rps
        m_air = self._airframe_qdot(s, qbar)
        # the bare airframe's sideslip moments (known_sideslip: the rolling one with "roll", both with
        # "roll+yaw"; zero otherwise)
        l_air = qbar * self._k_lb * s.beta_deg
        n_air = qbar * self._k_nb * s.beta_deg
        L_c = ff[2] + dp - cp - l_air + (gs if c.scaled_roll else 1.0) * c.k_p * sp
        M_c = ff[3] + dq - cq - m_air + gs * c.k_q * sq
        N_c = ff[4] + dr - cr - n_air + c.k_r * sr
        self.L_c, self.M_c, self.N_c = L_c, M_c, N_c
        # ---------------------------------------------------------- B_A (8.47)
        (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = self._binv1
        roll = (b00 * L_c + b01 * M_c + b02 * N_c) / qbar
        pitch = (b10 * L_c + b11 * M_c + b12 * N_c) / qbar
        yaw = (b20 * L_c + b21 * M_c + b22 * N_c) / qbar
        lim = VIRTUAL_LIMIT_DEG
        self._saturated = not (-lim < pitch < lim and -lim < roll < lim)
        pitch = -lim if pitch < -lim else lim if pitch > lim else pitch
        roll = -lim if roll < -lim else lim if roll > lim else roll
        yaw = -lim if yaw < -lim else lim if yaw > lim else yaw
        # angular accelerations the surfaces deliver over the next interval, by the onboard
        # model of the actuators (eq. 8.43 lag plus the rate limit) and of the effectiveness:
        # the inner observers' known rate, so neither the actuators' lag nor a saturation is
        # mistaken for a disturbance and wound into the estimates
        act = self.act
        rmax = c.actuator_rate_dps * dt_s
        a = dt_s / (c.actuator_tau_s + dt_s)
        d = a * (pitch - act[0])
        d = -rmax if d < -rmax else rmax if d > rmax else d
        pa = act[0] = act[0] + d
        # the Nz channel's known rate over the coming interval gains the elevator's direct lift
        self.ch_nz.lam += qbar * c.area_ft2 / c.weight_lb * self._cnd * d / dt_s
        d = a * (roll - act[1])
        ra = act[1] = act[1] + (-rmax if d < -rmax else rmax if d > rmax else d)
        d = a * (yaw - act[2])
        ya = act[2] = act[2] + (-rmax if d < -rmax else rmax if d > rmax else d)
        (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = self._b1
        self.ch_p.lam = cp + l_air + qbar * (b00 * ra + b01 * pa + b02 * ya)
        self.ch_q.lam = cq + m_air + qbar * (b10 * ra + b11 * pa + b12 * ya)
        self.ch_r.lam = cr + n_air + qbar * (b20 * ra + b21 * pa + b22 * ya)
        o = self.out
        o.pitch_deg, o.roll_deg, o.yaw_deg, o.speedbrake_deg = pitch, roll, yaw, sb
        return o

    def _a_ff(self, dt_s: float) -> float:
        """Smoothing factor of the command-rate feed-forward for this step (0: none)."""
        tau = self.cfg.ff_tau_s
        return 0.0 if tau <= 0.0 else dt_s / (tau + dt_s)

    def telemetry(self, out: list[float]) -> None:
        R = 180.0 / math.pi
        n, ph, p, q, r = self.ch_nz, self.ch_phi, self.ch_p, self.ch_q, self.ch_r
        out[0] = n.sigma
        out[1] = ph.sigma * R
        out[2] = n.obs.s
        out[3] = ph.obs.s * R
        out[4] = n.d_f
        out[5] = ph.d_f * R
        out[6] = self.p_c * R
        out[7] = self.q_c * R
        out[8] = self.r_tot * R
        out[9] = p.sigma * R
        out[10] = q.sigma * R
        out[11] = r.sigma * R
        out[12] = p.obs.s * R
        out[13] = q.obs.s * R
        out[14] = r.obs.s * R
        out[15] = p.d_f
        out[16] = q.d_f
        out[17] = r.d_f
        out[18] = self.L_c
        out[19] = self.M_c
        out[20] = self.N_c
        out[21] = self.b_q
        out[22] = self.r_sas * R
