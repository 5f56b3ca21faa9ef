"""SMC laws driven by a sliding-mode disturbance observer (SMC/SMDO), seed 8.1 and 8.2.3.

Error convention of the seed: ``e = y_c - y`` (8.4), relative degree ``r``,
error dynamics

    e^(r) = psi_bar0(.) + Delta_psi_bar(.) - v                       (8.14-8.16)

with ``v = E(x,t) u`` (8.10), ``psi_bar0`` the known part
(``y_c^(r) - L_f^r h`` for the nominal model) and ``Delta_psi_bar`` the
unknown bounded part.  Both laws return ``v``; the control is
``u = E^-1 v`` (8.34, 8.36), i.e. ``u = v / b`` for a scalar channel
``y^(r) = f + b*u + d`` (then ``psi_bar0 = y_c^(r) - f`` and
``Delta_psi_bar = -d``).

Asymptotic SMC/SMDO (8.5, 8.32-8.34):

    sigma = e^(r-1) + c_{r-2} e^(r-2) + ... + c_0 e                  (8.5)
    sigma_dot = psi0 + Delta_psi - v,
        psi0 = psi_bar0 + c_{r-2} e^(r-1) + ... + c_0 e'             (8.13)
    v = psi0 + Delta_psi_est + K*sigma     =>  sigma_dot = -K*sigma  (8.32, 8.33)

Finite-convergence-time SMC/SMDO (8.7, 8.8, 8.35):

    v = psi_bar0 + Delta_psi_bar_est + sum_j k_j |e^(j-1)|^alpha_j sign(e^(j-1))   (8.35)
    =>  e^(r) + k_r |e^(r-1)|^alpha_r sign(.) + ... + k_1 |e|^alpha_1 sign(e) = 0  (8.7)

with ``alpha_{r+1} = 1``, ``alpha_r = alpha`` and
``alpha_{j-1} = alpha_j alpha_{j+1} / (2 alpha_{j+1} - alpha_j)`` (8.8).

Disturbance estimate: pass an observer (:class:`~flightctl.control.smc.observers.SuperTwistingSMDO`
or :class:`~flightctl.control.smc.observers.RelaySMDO`) and the law wires it as in
8.17-8.22: measured variable ``sigma`` (asymptotic law) or ``e^(r-1)``
(finite-time law, 8.20), known rate ``psi0 - v`` of the previous interval.
Without an observer the caller passes ``dpsi_est`` (default 0).

Timing: ``step(e_derivs, psi_bar0, dt)`` at sample ``t_k`` with
``e_derivs = (e, e', ..., e^(r-1))`` measured or estimated (HOSM
differentiator 8.9) now, ``dt`` the time since the previous call; it returns
``v_k``, to be held until the next call.  Plain floats in ``step``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "AsymptoticSMC",
    "FiniteTimeSMC",
    "finite_time_exponents",
    "hurwitz_gains",
    "sliding_variable",
]


def _check_finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value


def _is_hurwitz(coeffs_high_to_low) -> bool:
    """True if the monic polynomial with these coefficients (leading 1 first) is Hurwitz."""
    if len(coeffs_high_to_low) <= 1:
        return True
    roots = np.roots(np.asarray(coeffs_high_to_low, dtype=float))
    return bool(np.all(roots.real < 0.0))


def finite_time_exponents(r: int, alpha: float) -> tuple[float, ...]:
    """Exponents ``(alpha_1, ..., alpha_r)`` of eq. 8.7 from the recursion 8.8.

    ``alpha_{r+1} = 1``, ``alpha_r = alpha`` and for ``j = r, ..., 2``:
    ``alpha_{j-1} = alpha_j*alpha_{j+1} / (2*alpha_{j+1} - alpha_j)``.
    Equivalently ``1/alpha_{j-1} = 2/alpha_j - 1/alpha_{j+1}``: the
    reciprocals are in arithmetic progression, closed form
    ``alpha_j = alpha / (alpha + (r + 1 - j)*(1 - alpha))``
    (Bhat & Bernstein, "Geometric homogeneity with applications to
    finite-time stability", MCSS 17, 2005).
    """
    if int(r) != r or r < 1:
        raise ValueError(f"r (relative degree) must be an integer >= 1, got {r!r}")
    r = int(r)
    alpha = float(alpha)
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must lie in the open interval (0, 1), got {alpha!r}")
    a = [0.0] * (r + 2)  # a[j] = alpha_j, j = 1..r+1
    a[r + 1] = 1.0
    a[r] = alpha
    for j in range(r, 1, -1):
        a[j - 1] = a[j] * a[j + 1] / (2.0 * a[j + 1] - a[j])
    return tuple(a[1 : r + 1])


def hurwitz_gains(r: int, pole: float) -> tuple[float, ...]:
    """Gains ``(k_1, ..., k_r)`` with ``P(lambda) = lambda^r + k_r lambda^(r-1) + ... + k_1 = (lambda + pole)^r``.

    A convenient Hurwitz choice for eq. 8.7 (or, with ``r-1``, for the
    ``c_j`` of eq. 8.6: ``c_j = k_{j+1}``).
    """
    if int(r) != r or r < 1:
        raise ValueError(f"r must be an integer >= 1, got {r!r}")
    pole = float(pole)
    if not (math.isfinite(pole) and pole > 0.0):
        raise ValueError(f"pole must be a finite number > 0, got {pole!r}")
    r = int(r)
    # coefficient of lambda^(j-1) in (lambda + p)^r is C(r, j-1) p^(r-j+1)
    return tuple(math.comb(r, j - 1) * pole ** (r - j + 1) for j in range(1, r + 1))


def sliding_variable(e_derivs, c) -> float:
    """Eq. 8.5: ``sigma = e^(r-1) + c_{r-2} e^(r-2) + ... + c_0 e`` with ``c = (c_0, ..., c_{r-2})``."""
    r = len(c) + 1
    if len(e_derivs) < r:
        raise ValueError(f"e_derivs needs r={r} values (e, ..., e^(r-1)), got {len(e_derivs)}")
    sigma = float(e_derivs[r - 1])
    for j in range(r - 1):
        sigma += c[j] * e_derivs[j]
    return sigma


def _sig(x: float, a: float) -> float:
    """|x|^a * sign(x)."""
    if x > 0.0:
        return x**a
    if x < 0.0:
        return -((-x) ** a)
    return 0.0


class _SMDOLaw:
    """Shared observer wiring (8.17-8.22)."""

    def _init_common(self, observer) -> None:
        if observer is not None and not (hasattr(observer, "step") and hasattr(observer, "reset")):
            raise ValueError("observer must provide reset(x0) and step(x_meas, known_rate, dt)")
        self.observer = observer
        self.sigma = 0.0
        self.dpsi_est = 0.0
        self.psi0 = 0.0
        self.v = 0.0
        self.k = 0  # calls since reset
        self._known_prev = 0.0

    def _estimate(self, meas: float, dt: float, dpsi_est) -> float:
        obs = self.observer
        if obs is None:
            return 0.0 if dpsi_est is None else _check_finite("dpsi_est", dpsi_est)
        if dpsi_est is not None:
            raise ValueError("dpsi_est must be None when an observer is attached")
        if self.k == 0:
            obs.reset(meas)
            return obs.d_hat
        return obs.step(meas, self._known_prev, dt)

    def reset(self) -> None:
        """Forget the past; the attached observer is re-initialised on the next step."""
        self.sigma = 0.0
        self.dpsi_est = 0.0
        self.psi0 = 0.0
        self.v = 0.0
        self.k = 0
        self._known_prev = 0.0


class AsymptoticSMC(_SMDOLaw):
    """Asymptotic SMC/SMDO law, eqs. 8.5, 8.32-8.34.

    Parameters: ``K > 0`` (8.32-8.33), ``c = (c_0, ..., c_{r-2})`` of the
    sliding variable 8.5 (empty for relative degree 1; the polynomial of
    8.6 must be Hurwitz), optional ``observer`` estimating ``Delta_psi``.

    With ``c_terms_known=False`` the ``c_j e^(j+1)`` terms of ``sigma_dot`` are left to the
    observer with the rest of the drift (``psi0 = psi_bar0``): the lumped form of the satellite
    formation law 8.70, ``u = K sigma + Delta_psi_est``.

    Visible state: ``sigma``, ``psi0`` (8.13), ``dpsi_est``, ``v``, ``k``.
    """

    def __init__(self, K: float, c=(), *, observer=None, c_terms_known: bool = True) -> None:
        K = float(K)
        if not (math.isfinite(K) and K > 0.0):
            raise ValueError(f"K must be a finite number > 0, got {K!r}")
        self.K = K
        self.c = tuple(float(x) for x in c)
        self.r = len(self.c) + 1
        self.c_terms_known = bool(c_terms_known)
        if self.r > 1 and not _is_hurwitz((1.0,) + tuple(reversed(self.c))):
            raise ValueError(f"c={self.c!r}: the polynomial of eq. 8.6 must be Hurwitz")
        self._init_common(observer)

    def step(self, e_derivs, psi_bar0: float, dt: float, dpsi_est: float | None = None) -> float:
        """Return ``v`` (8.32); ``e_derivs = (e, ..., e^(r-1))``, ``psi_bar0`` the known part of ``e^(r)``."""
        c = self.c
        r = self.r
        sigma = sliding_variable(e_derivs, c)
        psi0 = float(psi_bar0)
        if self.c_terms_known:
            for j in range(r - 1):
                psi0 += c[j] * e_derivs[j + 1]
        est = self._estimate(sigma, dt, dpsi_est)
        v = psi0 + est + self.K * sigma
        self.sigma = sigma
        self.psi0 = psi0
        self.dpsi_est = est
        self.v = v
        self._known_prev = psi0 - v
        self.k += 1
        return v


class FiniteTimeSMC(_SMDOLaw):
    """Finite-convergence-time SMC/SMDO law, eqs. 8.7, 8.8, 8.35-8.36.

    Parameters: ``k = (k_1, ..., k_r)`` (``P(lambda) = lambda^r + k_r
    lambda^(r-1) + ... + k_1`` must be Hurwitz, 8.7), ``alpha`` in (0, 1)
    (``alpha_r``; the others follow from 8.8, see
    :func:`finite_time_exponents`; for ``r >= 3`` finite-time stability of
    8.7 holds for ``alpha`` close enough to 1), optional ``observer``
    estimating ``Delta_psi_bar`` on ``e^(r-1)`` (8.20-8.22, Remark 8.3:
    use the finite-time super-twisting SMDO, 8.31).

    Visible state: ``sigma`` (= ``e^(r-1)``, the observer's measured
    variable), ``psi0`` (= ``psi_bar0``), ``dpsi_est``, ``v``, ``k``.
    """

    def __init__(self, k, alpha: float, *, observer=None) -> None:
        self.gains = tuple(float(x) for x in k)
        self.r = len(self.gains)
        if self.r < 1 or any(not (math.isfinite(x) and x > 0.0) for x in self.gains):
            raise ValueError(f"k must hold r >= 1 finite gains > 0, got {k!r}")
        if not _is_hurwitz((1.0,) + tuple(reversed(self.gains))):
            raise ValueError(f"k={self.gains!r}: P(lambda) of eq. 8.7 must be Hurwitz")
        self.alpha = float(alpha)
        self.exponents = finite_time_exponents(self.r, self.alpha)
        self._init_common(observer)

    def step(self, e_derivs, psi_bar0: float, dt: float, dpsi_est: float | None = None) -> float:
        """Return ``v`` (8.35); ``e_derivs = (e, ..., e^(r-1))``, ``psi_bar0`` the known part of ``e^(r)``."""
        r = self.r
        if len(e_derivs) < r:
            raise ValueError(f"e_derivs needs r={r} values (e, ..., e^(r-1)), got {len(e_derivs)}")
        g = self.gains
        a = self.exponents
        fb = 0.0
        for j in range(r):
            fb += g[j] * _sig(float(e_derivs[j]), a[j])
        meas = float(e_derivs[r - 1])
        psi0 = float(psi_bar0)
        est = self._estimate(meas, dt, dpsi_est)
        v = psi0 + est + fb
        self.sigma = meas
        self.psi0 = psi0
        self.dpsi_est = est
        self.v = v
        self._known_prev = psi0 - v
        self.k += 1
        return v
