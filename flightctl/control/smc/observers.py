"""Sliding-mode disturbance observers (SMDO), seed chapter section 8.2.

Notation follows the seed (eqs. 8.13-8.31).  A scalar channel

    sigma_dot = psi0(.) + Delta_psi(.) - v                          (8.13)

has a known rate ``psi0 - v`` (known drift minus the applied control) and an
unknown bounded term ``Delta_psi``.  The observer introduces the auxiliary
sliding variable

    s = sigma + z                                                   (8.17)
    z_dot = -psi0 + v - omega = -(known rate) - omega               (8.18)
    => s_dot = Delta_psi - omega                                    (8.19)

so the injection ``omega`` that keeps ``s`` at zero *is* the disturbance
(equivalent injection, 8.24).  For a plant written as
``x_dot = f(x, t) + b*u + d(t)`` put ``sigma = x``, ``known rate = f + b*u``,
``Delta_psi = d``; then ``-z`` is the observer's copy of ``x`` (the brief's
``z_hat = x - s``).

Timing convention (both classes): ``step(x_meas, known_rate, dt)`` is called
at sample ``t_k`` with the measurement ``x(t_k)``, the known rate that acted
over the elapsed interval ``[t_k - dt, t_k)`` (zero-order held, e.g. ``f+b*u``
evaluated at the previous sample with the control then applied) and
``dt = t_k - t_{k-1}``.  It returns the disturbance estimate at ``t_k``.
``reset(x0)`` consumes the first sample.

Pure computation: plain floats, no numpy, no I/O.
"""

from __future__ import annotations

import math

__all__ = ["SuperTwistingSMDO", "RelaySMDO", "super_twisting_gains"]

_METHODS = ("implicit", "euler")


def check_substeps(substeps) -> int:
    """The number of integration sub-steps per sample: a whole number >= 1."""
    if int(substeps) != substeps or substeps < 1:
        raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
    return int(substeps)


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be a finite number > 0 (seconds), got {dt!r}")
    return dt


def _sign(x: float) -> float:
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0)


def _implicit_substep(x_j: float, z: float, eta: float, known: float, h: float, l0: float,
                      l1: float) -> tuple[float, float, float, float]:
    """One implicit sub-step of the super-twisting observer: s_{j+1} = s_tilde - h*(l0*|s|^.5*sgn(s)
    + h*l1*Sgn(s)), solved exactly; returns the new (z, eta, s, omega)."""
    s_t = x_j + z - h * (known + eta)
    a = abs(s_t)
    h2l1 = h * h * l1
    if a <= h2l1:
        eta += s_t / h  # = h*l1*(s_t/(h^2*l1)), Sgn value inside [-1, 1]
        s = 0.0
        omega = eta
    else:
        sg = 1.0 if s_t > 0.0 else -1.0
        hl0 = h * l0
        w = 0.5 * (-hl0 + math.sqrt(hl0 * hl0 + 4.0 * (a - h2l1)))
        s = sg * w * w
        eta += h * l1 * sg
        omega = l0 * w * sg + eta
    return z + h * (-known - omega), eta, s, omega


def super_twisting_gains(L: float) -> tuple[float, float]:
    """Seed gains for the super-twisting injection, text after eq. 8.31 / 8.54.

    ``lambda0 = 1.5*sqrt(L)``, ``lambda1 = 1.1*L`` where ``L`` bounds
    ``|d Delta_psi / dt|`` (these are Levant's 1998/2003 first-order
    differentiator gains 1.5 and 1.1).
    """
    L = _check_positive("L", L)
    return 1.5 * math.sqrt(L), 1.1 * L


class SuperTwistingSMDO:
    """Super-twisting sliding-mode disturbance observer, eqs. 8.17-8.19, 8.29-8.30.

        omega   = lambda0*|s|^(1/2)*sign(s) + eta                   (8.29)
        eta_dot = lambda1*sign(s)
        Delta_psi_est = omega                                       (8.30)

    with ``lambda0 = 1.5*sqrt(L)``, ``lambda1 = 1.1*L`` (8.31, 8.54) unless
    given.  ``L`` bounds the derivative of the disturbance, |d Delta_psi/dt|.
    In continuous time ``s`` and ``s_dot`` reach zero in finite time and
    ``omega`` equals ``Delta_psi`` exactly thereafter (8.30).

    Discretization (``method``):

    * ``"implicit"`` (default): backward (implicit) Euler of the injection,
      both the ``|s|^(1/2)`` and the sign terms evaluated at the end of the
      step and the set-valued sign solved in closed form (Acary & Brogliato,
      Syst. Control Lett. 59, 2010; Brogliato, Polyakov & Efimov, "The
      implicit discretization of the super-twisting sliding-mode control
      algorithm", IEEE TAC 2020).  The known rate is integrated explicitly
      (zero-order hold).  Once in the discrete sliding mode ``s_k == 0``
      exactly and ``eta`` is updated by ``(mean of Delta_psi over the step) -
      eta``: no numerical chattering, estimate error <= L*dt/2 plus the
      known-rate quadrature error.
    * ``"euler"``: explicit Euler (the textbook form).  ``|s| = O(dt^2)``,
      estimate error O(dt) but ``eta`` zig-zags by ``lambda1*dt`` each step.

    ``substeps`` > 1 integrates each interval in that many sub-steps with the
    measurement linearly interpolated between samples (first-order hold).

    Visible state: ``z`` (8.17-8.18, seed sign: ``-z`` is the copy of
    ``sigma``), ``eta`` (integral of the sign term), ``s``, ``omega`` and
    ``d_hat`` (= ``omega``, 8.30).
    """

    def __init__(
        self,
        L: float,
        *,
        lambda0: float | None = None,
        lambda1: float | None = None,
        method: str = "implicit",
        substeps: int = 1,
    ) -> None:
        self.L = _check_positive("L", L)
        l0, l1 = super_twisting_gains(self.L)
        self.lambda0 = l0 if lambda0 is None else _check_positive("lambda0", lambda0)
        self.lambda1 = l1 if lambda1 is None else _check_positive("lambda1", lambda1)
        if method not in _METHODS:
            raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
        self.method = method
        self.substeps = check_substeps(substeps)
        self.z = 0.0
        self.eta = 0.0
        self.s = 0.0
        self.omega = 0.0
        self.d_hat = 0.0
        self.x_prev = 0.0
        self.initialized = False
        self._dt_checked = None
        self._one_implicit_step = method == "implicit" and self.substeps == 1

    def reset(self, x0: float, d_hat0: float = 0.0) -> None:
        """Start at sample ``x0`` with ``s = 0`` and estimate ``d_hat0``."""
        self.x_prev = float(x0)
        self.z = -self.x_prev
        self.s = 0.0
        self.eta = float(d_hat0)
        self.omega = self.eta
        self.d_hat = self.eta
        self.initialized = True

    def step_implicit(self, x_j: float, known: float, h: float) -> float:
        """One implicit sub-step over the whole interval: :meth:`step` for an implicit observer with
        one sub-step, once it is initialized and ``h`` is a sample time it has checked
        (:meth:`takes_step_implicit`), without those checks (a caller's hot path)."""
        z, eta, s, omega = _implicit_substep(x_j, self.z, self.eta, known, h, self.lambda0, self.lambda1)
        self.z = z
        self.eta = eta
        self.s = s
        self.omega = omega
        self.d_hat = omega
        self.x_prev = x_j
        return omega

    def takes_step_implicit(self, dt: float) -> bool:
        """Whether :meth:`step` over ``dt`` is :meth:`step_implicit`: implicit, one sub-step,
        initialized, and ``dt`` the sample time last checked."""
        return self._one_implicit_step and self.initialized and dt == self._dt_checked

    def step(self, x_meas: float, f_plus_bu: float, dt: float) -> float:
        """Advance over the elapsed ``dt`` and return ``d_hat`` at this sample.

        ``x_meas`` is sigma (the seed) or x (plant form) sampled now;
        ``f_plus_bu`` is the known rate (``psi0 - v`` in 8.13) held over the
        elapsed interval.  The first call without ``reset`` resets to ``x_meas``.
        """
        x_meas = float(x_meas)
        if not self.initialized:
            self.reset(x_meas)
            return self.d_hat
        if dt != self._dt_checked:  # the sample time is checked when it changes, not every step
            dt = self._dt_checked = _check_dt(dt)
        if self._one_implicit_step:
            return self.step_implicit(x_meas, float(f_plus_bu), dt)
        n = self.substeps
        h = dt / n
        known = float(f_plus_bu)
        l0 = self.lambda0
        l1 = self.lambda1
        z = self.z
        eta = self.eta
        s = self.s
        omega = self.omega
        x0 = self.x_prev
        dx = x_meas - x0
        implicit = self.method == "implicit"
        for j in range(1, n + 1):
            x_j = x_meas if j == n else x0 + dx * (j / n)
            if implicit:
                z, eta, s, omega = _implicit_substep(x_j, z, eta, known, h, l0, l1)
            else:
                sg = _sign(s)
                z += h * (-known - omega)
                eta += h * l1 * sg
                s = x_j + z
                omega = l0 * math.sqrt(abs(s)) * _sign(s) + eta
        self.z = z
        self.eta = eta
        self.s = s
        self.omega = omega
        self.d_hat = omega
        self.x_prev = x_meas
        return omega


class RelaySMDO:
    """SMDO based on conventional (first-order) SMC, eqs. 8.23-8.28.

        omega = rho*sign(s),  rho = L + eps                            (8.23)
        tau*d(omega_bar)/dt = -omega_bar + omega                       (8.25)
        Delta_psi_est = omega_bar                                      (8.27)

    Here ``L`` bounds ``|Delta_psi|`` itself (not its derivative), so pass
    ``rho > sup|Delta_psi|``.  The estimation error is O(tau) (8.26, 8.28)
    as long as ``tau`` stays well above the step: the discrete relay
    switches about every step, leaving a ripple of roughly ``rho*h/tau``
    after the filter.

    Discretization: explicit Euler for ``z`` (8.18) with the relay held over
    each sub-step, and the exact zero-order-hold solution of the lag (8.25),
    ``omega_bar += (1 - exp(-h/tau))*(omega - omega_bar)``.  ``substeps``
    and the timing convention are as for :class:`SuperTwistingSMDO`.

    Visible state: ``z``, ``s``, ``omega`` (relay), ``omega_bar`` (= ``d_hat``).
    """

    def __init__(self, rho: float, tau: float, *, substeps: int = 1) -> None:
        self.rho = _check_positive("rho", rho)
        self.tau = _check_positive("tau", tau)
        self.substeps = check_substeps(substeps)
        self.z = 0.0
        self.s = 0.0
        self.omega = 0.0
        self.omega_bar = 0.0
        self.d_hat = 0.0
        self.x_prev = 0.0
        self.initialized = False
        self._h = -1.0
        self._a = 0.0

    def reset(self, x0: float, d_hat0: float = 0.0) -> None:
        self.x_prev = float(x0)
        self.z = -self.x_prev
        self.s = 0.0
        self.omega = 0.0
        self.omega_bar = float(d_hat0)
        self.d_hat = self.omega_bar
        self.initialized = True

    def step(self, x_meas: float, f_plus_bu: float, dt: float) -> float:
        x_meas = float(x_meas)
        if not self.initialized:
            self.reset(x_meas)
            return self.d_hat
        dt = _check_dt(dt)
        n = self.substeps
        h = dt / n
        if h != self._h:
            self._h = h
            self._a = -math.expm1(-h / self.tau)
        a = self._a
        known = float(f_plus_bu)
        rho = self.rho
        z = self.z
        omega = self.omega
        wbar = self.omega_bar
        s = self.s
        x0 = self.x_prev
        dx = x_meas - x0
        for j in range(1, n + 1):
            x_j = x_meas if j == n else x0 + dx * (j / n)
            z += h * (-known - omega)
            wbar += a * (omega - wbar)
            s = x_j + z
            omega = rho if s > 0.0 else (-rho if s < 0.0 else 0.0)  # rho*sign(s), inlined
        self.z = z
        self.s = s
        self.omega = omega
        self.omega_bar = wbar
        self.d_hat = wbar
        self.x_prev = x_meas
        return wbar
