"""Formation controllers of the seed chapter, sec. 8.4.2, on the project's SMC library
(:mod:`flightctl.control.smc`), one channel per axis.

Sliding variables with an integral term (8.68-8.69), e = reference - follower:

    sigma_i = e_i' + 1.8 e_i + 1.0 int e_i dtau        => e'' + 1.8 e' + e = 0 on sigma = 0

i.e. eq. 8.5 for the error chain (int e, e, e') with c = (1.0, 1.8): natural frequency 1 rad/tau,
damping 0.9. With E = I in (8.63), sigma_dot = psi - u where psi lumps the reference, the Hill terms,
the c-terms and the disturbance.

* :class:`SmdoFormationControl` - the SMC/SMDO law (8.70), ``u = 10 sigma + v_eq`` with the
  relay SMDO ``s = sigma + int(u - 2 sign s)``, ``0.05 v_eq' = -v_eq + 2 sign s``
  (:class:`~flightctl.control.smc.RelaySMDO`, rho = 2, tau = 0.05), or with the super-twisting
  injection of sec. 8.2.2 (:class:`~flightctl.control.smc.SuperTwistingSMDO`) as the variant;
  the law is :class:`~flightctl.control.smc.AsymptoticSMC` with K = 10 and the whole psi left to the
  observer (``c_terms_known=False``), exactly the form of 8.70.
* :class:`ConventionalSMC` - the comparison: discontinuous SMC with a dead band, full thrust
  ``a_max sign(sigma)`` while ``|sigma| > dead band``, nothing inside it.

Both are sampled controllers: ``step(tau, state, dt_tau)`` is called at each board-computer sample
with the measured relative state and the time since the last call, and returns the command
(km/tau^2 per axis) to hold until the next sample. The integral of e is a trapezoid over the samples.
"""

from __future__ import annotations

import math

from flightctl.control.smc import AsymptoticSMC, RelaySMDO, SuperTwistingSMDO, sliding_variable
from flightctl.formation.reference import REFERENCE, Ellipse

__all__ = ["C_SLIDING", "K_SMDO", "SmdoFormationControl", "ConventionalSMC", "natural_frequency_damping"]

C_SLIDING = (1.0, 1.8)  # (c_{-1}, c_0) of 8.68-8.69: sigma = e' + 1.8 e + 1.0 int e
K_SMDO = 10.0  # 8.70
RHO_SMDO = 2.0  # 8.70: the relay's gain, 2 sign(s)
TAU_SMDO = 0.05  # 8.70: the lag filter's time constant (tau)


def natural_frequency_damping(c=C_SLIDING) -> tuple[float, float]:
    """``(omega_n, zeta)`` of the sliding-mode error dynamics e'' + c_0 e' + c_{-1} e = 0 (8.69)."""
    c_int, c_prop = c
    wn = math.sqrt(c_int)
    return wn, c_prop / (2.0 * wn)


class _Errors:
    """e, e' and the trapezoidal integral of e per axis, against ``reference``."""

    def __init__(self, reference: Ellipse) -> None:
        self.reference = reference
        self.e = [0.0, 0.0, 0.0]
        self.edot = [0.0, 0.0, 0.0]
        self.ie = [0.0, 0.0, 0.0]
        self.k = 0

    def update(self, tau: float, state, dt_tau: float) -> None:
        ref = self.reference.state(tau)
        e = self.e
        ie = self.ie
        first = self.k == 0
        for i in range(3):
            ei = ref[i] - state[i]
            if not first:
                ie[i] += 0.5 * dt_tau * (e[i] + ei)
            e[i] = ei
            self.edot[i] = ref[i + 3] - state[i + 3]
        self.k += 1


class SmdoFormationControl:
    """SMC/SMDO (8.70) per axis; ``observer`` is ``"relay"`` (8.70 as printed) or ``"super-twisting"``
    (8.29 in place of the relay and its filter, ``L`` bounding |d psi/d tau|).

    Visible state per axis: ``sigma``, ``d_hat`` (the observer's estimate of psi), ``u``.
    """

    def __init__(self, observer: str = "relay", *, K: float = K_SMDO, c=C_SLIDING, rho: float = RHO_SMDO,
                 tau_filter: float = TAU_SMDO, L: float = 2.0, substeps: int = 10,
                 reference: Ellipse = REFERENCE) -> None:
        if observer == "relay":
            make = lambda: RelaySMDO(rho, tau_filter, substeps=substeps)  # noqa: E731
        elif observer == "super-twisting":
            make = lambda: SuperTwistingSMDO(L, substeps=substeps)  # noqa: E731
        else:
            raise ValueError(f"observer must be 'relay' or 'super-twisting', got {observer!r}")
        self.observer = observer
        self.laws = [AsymptoticSMC(K, c, observer=make(), c_terms_known=False) for _ in range(3)]
        self.errors = _Errors(reference)
        self.sigma = [0.0, 0.0, 0.0]
        self.d_hat = [0.0, 0.0, 0.0]
        self.u = [0.0, 0.0, 0.0]

    def step(self, tau: float, state, dt_tau: float) -> list[float]:
        err = self.errors
        err.update(tau, state, dt_tau)
        for i, law in enumerate(self.laws):
            # known part of e'' is left to the observer (psi0 = 0 in 8.70)
            self.u[i] = law.step((err.ie[i], err.e[i], err.edot[i]), 0.0, dt_tau)
            self.sigma[i] = law.sigma
            self.d_hat[i] = law.dpsi_est
        return self.u


class ConventionalSMC:
    """Discontinuous SMC with a dead band on the same sliding variables: ``u_i = a_max sign(sigma_i)``
    when ``|sigma_i| > dead_band`` (km/tau), else 0."""

    def __init__(self, a_max_km_tau2: float, dead_band_km_tau: float, *, c=C_SLIDING,
                 reference: Ellipse = REFERENCE) -> None:
        self.a_max = float(a_max_km_tau2)
        self.dead_band = float(dead_band_km_tau)
        if not (self.a_max > 0.0 and self.dead_band >= 0.0):
            raise ValueError("a_max must be > 0 and the dead band >= 0")
        self.c = tuple(c)
        self.errors = _Errors(reference)
        self.sigma = [0.0, 0.0, 0.0]
        self.d_hat = [math.nan, math.nan, math.nan]
        self.u = [0.0, 0.0, 0.0]

    def step(self, tau: float, state, dt_tau: float) -> list[float]:
        err = self.errors
        err.update(tau, state, dt_tau)
        a, db = self.a_max, self.dead_band
        for i in range(3):
            s = sliding_variable((err.ie[i], err.e[i], err.edot[i]), self.c)
            self.sigma[i] = s
            self.u[i] = a if s > db else (-a if s < -db else 0.0)
        return self.u
