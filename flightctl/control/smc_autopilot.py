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
unmodelled moment: the whole bare-airframe aerodynamics, actuator lag, gusts).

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


class SmcConfigError(ValueError):
    """A configuration that violates one of the seed's parameter conditions (a)-(c)."""


@dataclass(frozen=True)
class SmcConfig:
    # sliding-surface gains, 1/s (8.49, 8.59)
    k_nz: float = 0.7
    k_phi: float = 0.7
    k_p: float = 2.5
    k_q: float = 2.0
    k_r: float = 1.5
    # bounds on the derivative of each lumped disturbance (super-twisting gains 1.5 sqrt(L), 1.1 L)
    l_nz: float = 5.0  # g/s^2
    l_phi: float = 1.0  # rad/s^2
    l_p: float = 5.0  # rad/s^3
    l_q: float = 10.0
    l_r: float = 2.0
    # time constants of the estimate filters, s (condition (c))
    tau_nz: float = 1.0
    tau_phi: float = 1.0
    tau_p: float = 0.4
    tau_q: float = 0.4
    tau_r: float = 0.4
    # virtual rate command limits
    p_c_max_dps: float = 20.0
    q_c_max_dps: float = 15.0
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

    def check(self) -> None:
        outer = {"K_Nz": self.k_nz, "K_phi": self.k_phi}
        inner = {"K_L": self.k_p, "K_M": self.k_q, "K_N": self.k_r}
        for name, k in {**outer, **inner}.items():
            if not k > 0.0:
                raise SmcConfigError(f"SMC/SMDO condition (a) violated: {name} = {k} must be > 0")
        for ni, ki in inner.items():
            for no, ko in outer.items():
                if not ki > ko:
                    raise SmcConfigError(f"SMC/SMDO condition (b) violated: inner {ni} = {ki} must exceed outer {no} = {ko}")
        taus = {"tau_Nz": self.tau_nz, "tau_phi": self.tau_phi, "tau_L": self.tau_p, "tau_M": self.tau_q, "tau_N": self.tau_r}
        for nt, tau in taus.items():
            if not tau > 0.0:
                raise SmcConfigError(f"SMC/SMDO: {nt} = {tau} must be > 0")
            for no, ko in outer.items():
                if not 1.0 / tau > ko:
                    raise SmcConfigError(f"SMC/SMDO condition (c) violated: 1/{nt} = {1.0 / tau:.3g} must exceed {no} = {ko}")
        for name in ("l_nz", "l_phi", "l_p", "l_q", "l_r", "p_c_max_dps", "q_c_max_dps", "rate_hz"):
            if not getattr(self, name) > 0.0:
                raise SmcConfigError(f"SMC/SMDO: {name} = {getattr(self, name)} must be > 0")


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


class _Channel:
    """One SMC/SMDO channel: sliding variable, observer, filtered estimate."""

    __slots__ = ("obs", "tau", "sigma", "d_f", "lam")

    def __init__(self, L: float, tau: float):
        self.obs = SuperTwistingSMDO(L)
        self.tau = tau
        self.sigma = 0.0
        self.d_f = 0.0
        self.lam = 0.0  # the known part lambda held over the coming interval

    def reset(self, sigma: float, d0: float) -> None:
        self.obs.reset(sigma, d0)
        self.sigma = sigma
        self.d_f = d0
        self.lam = 0.0

    def update(self, sigma: float, dt: float) -> float:
        self.sigma = sigma
        v = self.obs.step(sigma, -self.lam, dt)
        a = dt / (self.tau + dt)
        self.d_f += a * (v - self.d_f)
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
        self.ch_nz = _Channel(c.l_nz, c.tau_nz)
        self.ch_phi = _Channel(c.l_phi, c.tau_phi)
        self.ch_p = _Channel(c.l_p, c.tau_p)
        self.ch_q = _Channel(c.l_q, c.tau_q)
        self.ch_r = _Channel(c.l_r, c.tau_r)
        self.out = VirtualCommand()
        self.p_c = self.q_c = self.r_tot = 0.0
        self.L_c = self.M_c = self.N_c = 0.0
        self.b_q = 0.0
        self.r_sas = 0.0
        self.act = [0.0, 0.0, 0.0]  # modelled virtual deflections (pitch, roll, yaw), deg
        self._sched_every = max(1, int(round(self.cfg.rate_hz / self.cfg.schedule_hz)))
        self._sched_left = None
        # constants of the step, from the frozen configuration (the same products as written in step)
        self._k_cp = (c.iyy - c.izz) / c.ixx
        self._k_cq = (c.izz - c.ixx) / c.iyy
        self._k_cr = (c.ixx - c.iyy) / c.izz
        self._pmax = c.p_c_max_dps * DEG
        self._qmax = c.q_c_max_dps * DEG

    # ------------------------------------------------------------- helpers
    def _schedule(self, s: VehicleState, sb_deg: float) -> None:
        """Look the onboard model up at the current condition (per unit qbar)."""
        # cn_alpha and B per unit qbar (rows pdot,qdot,rdot; cols roll,pitch,yaw) from one look-up
        self._cna, b1 = self.model.schedule(s.mach, s.alpha_deg, sb_deg, 1.0)
        self._b1 = b1
        # B_A per unit qbar: the columns of the (regularised, still linear) inverse; rows roll,pitch,yaw
        c0, c1, c2 = solve3(b1, 1.0, 0.0, 0.0), solve3(b1, 0.0, 1.0, 0.0), solve3(b1, 0.0, 0.0, 1.0)
        self._binv1 = ((c0[0], c1[0], c2[0]), (c0[1], c1[1], c2[1]), (c0[2], c1[2], c2[2]))
        self._sched_left = self._sched_every

    def _outer_matrix(self, s: VehicleState, sb_deg: float) -> tuple[float, float, float, float]:
        c = self.cfg
        cna = self._cna if self._sched_left is not None else self.model.cn_alpha_per_rad(s.mach, s.alpha_deg, sb_deg)
        b_q = max(s.qbar_psf, 1.0) * c.area_ft2 * cna / c.weight_lb
        b_p = -b_q * math.tan(s.beta_deg * DEG) * math.cos(s.alpha_deg * DEG)
        th, ph = s.theta_deg * DEG, s.phi_deg * DEG
        return b_p, b_q, 1.0, math.tan(th) * math.sin(ph)

    def reset(self, s: VehicleState, cmd: GuidanceCommand) -> None:
        """Bumpless start: sigma from the current state; every estimate is initialised
        so that the first command reproduces the current virtual deflection (zero here:
        the loop's allocator starts from its own trim), i.e. the observers absorb trim."""
        sb = cmd.speedbrake_cmd_deg
        self._schedule(s, sb)
        b_p, b_q, c21, c22 = self._outer_matrix(s, sb)
        self.b_q = b_q
        # outer: choose d0 so that the first [p_c, q_c] equals the current [p, q]
        lam_nz = b_p * s.p_rps + b_q * s.q_rps
        lam_phi = c21 * s.p_rps + c22 * s.q_rps
        sig_nz = cmd.nz_cmd_g - s.nz_g
        sig_phi = (cmd.phi_cmd_deg - s.phi_deg) * DEG
        self.ch_nz.reset(sig_nz, lam_nz - self.cfg.k_nz * sig_nz)
        self.ch_phi.reset(sig_phi, lam_phi - self.cfg.k_phi * sig_phi)
        # inner: d0 reproduces the current (trim) deflections, which the caller gives via
        # trim_virtual_deg (default zero), with zero sliding variables
        self.ch_p.reset(0.0, 0.0)
        self.ch_q.reset(0.0, 0.0)
        self.ch_r.reset(0.0, 0.0)
        self._trim = self.trim_virtual_deg
        b = self.model.virtual_b(s.mach, s.alpha_deg, sb, max(s.qbar_psf, 1.0))
        roll0, pitch0, yaw0 = self._trim[1], self._trim[0], self._trim[2]
        acc = [b[i][0] * roll0 + b[i][1] * pitch0 + b[i][2] * yaw0 for i in range(3)]
        c = self.cfg
        cp = (c.iyy - c.izz) / c.ixx * s.q_rps * s.r_rps
        cq = (c.izz - c.ixx) / c.iyy * s.p_rps * s.r_rps
        cr = (c.ixx - c.iyy) / c.izz * s.p_rps * s.q_rps
        self.ch_p.reset(0.0, acc[0] + cp)
        self.ch_q.reset(0.0, acc[1] + cq)
        self.ch_r.reset(0.0, acc[2] + cr)
        self.p_c, self.q_c = s.p_rps, s.q_rps
        self.act = [pitch0, roll0, yaw0]

    trim_virtual_deg = (0.0, 0.0, 0.0)  # (pitch, roll, yaw) at reset; set by the loop if known

    def step(self, s: VehicleState, cmd: GuidanceCommand, dt_s: float) -> VirtualCommand:
        # (the hot path: clamps and _outer_matrix written out, configuration constants bound once;
        # the arithmetic is the same, operation for operation)
        c = self.cfg
        sb = cmd.speedbrake_cmd_deg
        self._sched_left -= 1
        if self._sched_left <= 0:
            self._schedule(s, sb)
        # ---------------------------------------------------------- outer loop
        # _outer_matrix(s, sb)
        b_q = max(s.qbar_psf, 1.0) * c.area_ft2 * self._cna / c.weight_lb
        b_p = -b_q * math.tan(s.beta_deg * DEG) * math.cos(s.alpha_deg * DEG)
        c21, c22 = 1.0, math.tan(s.theta_deg * DEG) * math.sin(s.phi_deg * DEG)
        self.b_q = b_q
        sig_nz = cmd.nz_cmd_g - s.nz_g
        sig_phi = (cmd.phi_cmd_deg - s.phi_deg) * DEG
        d_nz = self.ch_nz.update(sig_nz, dt_s)
        d_phi = self.ch_phi.update(sig_phi, dt_s)
        a1 = d_nz + c.k_nz * sig_nz
        a2 = d_phi + c.k_phi * sig_phi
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
        if alpha_pred < c.alpha_min_deg:
            q_c = max(q_c, c.k_alpha * (c.alpha_min_deg - alpha_pred) * DEG)
        elif alpha_pred > c.alpha_max_deg:
            q_c = min(q_c, -c.k_alpha * (alpha_pred - c.alpha_max_deg) * DEG)
        self.p_c, self.q_c = p_c, q_c
        # known parts held over the next interval (8.51)
        self.ch_nz.lam = b_p * p_rps + b_q * q_rps
        self.ch_phi.lam = c21 * p_rps + c22 * q_rps
        # ---------------------------------------------------------- inner loop
        u = max(s.vtas_fps, 50.0)
        self.r_sas = G0_FPS2 / u * math.sin(s.phi_deg * DEG)
        r_tot = cmd.r_cmd_dps * DEG + self.r_sas
        self.r_tot = r_tot
        sp = p_c - p_rps
        sq = q_c - q_rps
        sr = r_tot - r_rps
        dp = self.ch_p.update(sp, dt_s)
        dq = self.ch_q.update(sq, dt_s)
        dr = self.ch_r.update(sr, dt_s)
        cp = self._k_cp * q_rps * r_rps
        cq = self._k_cq * p_rps * r_rps
        cr = self._k_cr * p_rps * q_rps
        L_c = dp - cp + c.k_p * sp
        M_c = dq - cq + c.k_q * sq
        N_c = dr - cr + c.k_r * sr
        self.L_c, self.M_c, self.N_c = L_c, M_c, N_c
        # ---------------------------------------------------------- B_A (8.47)
        qbar = max(s.qbar_psf, 1.0)
        (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = self._binv1
        roll = (b00 * L_c + b01 * M_c + b02 * N_c) / qbar
        pitch = (b10 * L_c + b11 * M_c + b12 * N_c) / qbar
        yaw = (b20 * L_c + b21 * M_c + b22 * N_c) / qbar
        lim = VIRTUAL_LIMIT_DEG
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
        pa = act[0] = act[0] + (-rmax if d < -rmax else rmax if d > rmax else d)
        d = a * (roll - act[1])
        ra = act[1] = act[1] + (-rmax if d < -rmax else rmax if d > rmax else d)
        d = a * (yaw - act[2])
        ya = act[2] = act[2] + (-rmax if d < -rmax else rmax if d > rmax else d)
        (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = self._b1
        self.ch_p.lam = cp + qbar * (b00 * ra + b01 * pa + b02 * ya)
        self.ch_q.lam = cq + qbar * (b10 * ra + b11 * pa + b12 * ya)
        self.ch_r.lam = cr + qbar * (b20 * ra + b21 * pa + b22 * ya)
        o = self.out
        o.pitch_deg, o.roll_deg, o.yaw_deg, o.speedbrake_deg = pitch, roll, yaw, sb
        return o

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
