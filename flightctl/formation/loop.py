"""The closed loop of the formation case (seed sec. 8.5): a sampled controller on the board computer,
the thrusters (held continuous command, pulse-width modulated pulses, or the conventional SMC's
on-off firing) and the exact discrete solution of Hill's equations between samples.

Integrator: the plant is linear and time invariant and its inputs are known functions of time over
each step (the held command or the pulses, the sine disturbance), so :class:`HillPlant` steps it
exactly; the only discretisation left is the controller's own sampling at ``step_s`` (the board
computer) and its observer's sub-steps (docs/formation.md shows the results converged in both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flightctl.formation.control import ConventionalSMC, SmdoFormationControl
from flightctl.formation.hill import KM_PER_TAU2_IN_MPS2, KM_PER_TAU_IN_MPS, TAU_S, HillPlant
from flightctl.formation.reference import FOLLOWER_START, REFERENCE, Ellipse
from flightctl.formation.thrusters import PwmThrusters

__all__ = ["CONTROLLERS", "FormationConfig", "FormationConfigError", "FormationRun", "simulate", "DAY_S", "WEEK_S"]

CONTROLLERS = ("smdo", "conventional", "super-twisting")
DAY_S = 86400.0
WEEK_S = 7.0 * DAY_S
AXES = ("x", "y", "z")


class FormationConfigError(ValueError):
    """A setting out of its range: ``key`` names it."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message


@dataclass(frozen=True)
class FormationConfig:
    """One formation run. Times in seconds unless named ``_tau``."""

    controller: str = "smdo"
    pwm: bool = False
    days: float = 7.0
    step_s: float = 0.1  # board computer: one sample per PWM period
    thrusters: PwmThrusters = field(default_factory=PwmThrusters)
    conventional_dead_band_km_tau: float | None = None  # default: a_max * step (see ConventionalSMC)
    observer_substeps: int = 10
    super_twisting_L: float = 2.0
    dist_amp_km: float = 0.5  # seed sec. 8.5
    dist_omega_per_tau: float = 0.6
    transient_tau: float = 20.0  # the steady-state bounds are taken after this
    record_every_s: float = 60.0
    window_s: tuple[float, float] = (21600.0, 21605.0)  # every sample of this window is kept (pulses)
    reference: Ellipse = REFERENCE
    start: Ellipse = FOLLOWER_START

    def validate(self) -> None:
        """Raise :class:`FormationConfigError` naming the setting and its allowed range."""
        if self.controller not in CONTROLLERS:
            raise FormationConfigError("controller", f"{self.controller!r} is not one of {', '.join(CONTROLLERS)}")
        if self.pwm and self.controller == "conventional":
            raise FormationConfigError("pwm", "the conventional SMC fires its thrusters on and off itself; "
                                       "PWM modulates the continuous laws (smdo, super-twisting)")
        if not (math.isfinite(self.days) and 0.0 < self.days <= 60.0):
            raise FormationConfigError("days", f"{self.days!r} is out of range (0, 60]")
        if self.days * DAY_S / TAU_S <= self.transient_tau:
            raise FormationConfigError("days", f"{self.days!r} is out of range: the run must outlast the transient, "
                                       f"{self.transient_tau:g} tau = {self.transient_tau * TAU_S / DAY_S:.3f} days")
        if not (math.isfinite(self.step_s) and 0.0 < self.step_s <= 60.0):
            raise FormationConfigError("step_s", f"{self.step_s!r} is out of range (0, 60]")
        if self.pwm:
            n = self.step_s / self.thrusters.period_s
            if n < 1.0 - 1e-9 or abs(n - round(n)) > 1e-9 * n:
                raise FormationConfigError("step_s", f"{self.step_s!r}: with PWM, a whole number of "
                                           f"{self.thrusters.period_s:g} s PWM periods")

    @property
    def pulses_per_step(self) -> int:
        return max(1, int(round(self.step_s / self.thrusters.period_s))) if self.pwm else 1

    def conventional_dead_band(self) -> float:
        """The conventional SMC's dead band on sigma (km/tau): by default the change of sigma over one
        board step at full thrust, ``a_max h``, the narrowest band that one firing step does not cross."""
        if self.conventional_dead_band_km_tau is not None:
            return self.conventional_dead_band_km_tau
        return self.thrusters.a_max_km_tau2 * self.step_s / TAU_S


@dataclass
class FormationRun:
    """What a run produced: recorded columns (every ``record_every_s`` and every sample of the window),
    and the statistics over every sample."""

    config: FormationConfig
    columns: dict[str, np.ndarray]
    window: dict[str, np.ndarray]
    ss_error_km: dict[str, float]
    dv_mps: dict[str, float]
    duty_cycle: dict[str, float]
    firings: dict[str, int]
    steps: int


def _make_controller(cfg: FormationConfig):
    if cfg.controller == "conventional":
        return ConventionalSMC(cfg.thrusters.a_max_km_tau2, cfg.conventional_dead_band(), reference=cfg.reference)
    observer = "relay" if cfg.controller == "smdo" else "super-twisting"
    return SmdoFormationControl(observer, L=cfg.super_twisting_L, substeps=cfg.observer_substeps,
                                reference=cfg.reference)


_COLS = (["t_s", "tau"] + [f"{a}_km" for a in AXES] + [f"{a}_ref_km" for a in AXES]
         + [f"e_{a}_km" for a in AXES] + [f"sigma_{a}_km_per_tau" for a in AXES]
         + [f"u_cmd_{a}_mps2" for a in AXES] + [f"u_{a}_mps2" for a in AXES]
         + [f"d_{a}_mps2" for a in AXES] + [f"d_hat_{a}_mps2" for a in AXES]
         + [f"dv_{a}_mps" for a in AXES])
_WINDOW_COLS = ["t_s"] + [f"u_cmd_{a}_mps2" for a in AXES] + [f"level_{a}_mps2" for a in AXES] + [f"on_{a}" for a in AXES]


def simulate(cfg: FormationConfig) -> FormationRun:
    """Fly the formation for ``cfg.days``."""
    cfg.validate()
    h_s = float(cfg.step_s)
    h = h_s / TAU_S
    n_steps = int(round(cfg.days * DAY_S / h_s))
    thr = cfg.thrusters
    a_max = thr.a_max_km_tau2
    npp = cfg.pulses_per_step
    period_tau = h / npp
    plant = HillPlant(h, (cfg.dist_amp_km,) * 3, cfg.dist_omega_per_tau, pulses_per_step=npp)
    ctl = _make_controller(cfg)
    pwm = cfg.pwm
    modulate = thr.modulate
    state = list(cfg.start.initial_state())
    rec_every = max(1, int(round(cfg.record_every_s / h_s)))
    k_ss = int(math.ceil(cfg.transient_tau / h))
    w0, w1 = (int(round(cfg.window_s[0] / h_s)), int(round(cfg.window_s[1] / h_s)))
    rows: list[list[float]] = []
    wrows: list[list[float]] = []
    to_mps2 = KM_PER_TAU2_IN_MPS2
    dv = [0.0, 0.0, 0.0]  # km/tau
    on = [0.0, 0.0, 0.0]  # tau of full thrust
    emax = [0.0, 0.0, 0.0]
    firings = [0, 0, 0]
    was_on = [False, False, False]
    a_real = [0.0, 0.0, 0.0]
    levels = [0.0, 0.0, 0.0]
    widths = [0.0, 0.0, 0.0]
    fracs = [0.0, 0.0, 0.0]
    e = ctl.errors.e
    for k in range(n_steps + 1):
        tau = k * h
        u = ctl.step(tau, state, h if k else 0.0)
        if k >= k_ss:
            for i in range(3):
                ae = abs(e[i])
                if ae > emax[i]:
                    emax[i] = ae
        if pwm:
            for i in range(3):
                lv, fr = modulate(u[i])
                levels[i] = lv
                fracs[i] = fr
                widths[i] = fr * period_tau
                a_real[i] = lv * fr
        else:
            for i in range(3):
                ui = u[i]
                a_real[i] = a_max if ui > a_max else (-a_max if ui < -a_max else ui)
        if k % rec_every == 0 or w0 <= k < w1:
            d = plant.disturbance(tau)
            dh = ctl.d_hat
            row = [k * h_s, tau, *state[:3], *cfg.reference.state(tau)[:3], *e, *ctl.sigma,
                   *(x * to_mps2 for x in u), *(x * to_mps2 for x in a_real), *(x * to_mps2 for x in d),
                   *(x * to_mps2 for x in dh), *(x * KM_PER_TAU_IN_MPS for x in dv)]
            if k % rec_every == 0:
                rows.append(row)
            if w0 <= k < w1:
                if pwm:
                    wrows.append([k * h_s, *row[14:17], *(x * to_mps2 for x in levels), *fracs])
                else:
                    wrows.append([k * h_s, *row[14:17], *row[17:20],
                                  *(1.0 if a_real[i] else 0.0 for i in range(3))])
        if k == n_steps:
            break
        for i in range(3):
            ai = abs(a_real[i])
            dv[i] += ai * h
            on[i] += ai / a_max * h
            now_on = ai > 0.0
            if pwm:
                if now_on:
                    firings[i] += npp
            elif now_on and not was_on[i]:
                firings[i] += 1
            was_on[i] = now_on
        state = plant.step_pulses(state, tau, levels, widths) if pwm else plant.step(state, tau, a_real)
    t_tau = n_steps * h
    cols = {name: np.array([r[j] for r in rows], dtype=np.float64) for j, name in enumerate(_COLS)}
    win = {name: np.array([r[j] for r in wrows], dtype=np.float64) for j, name in enumerate(_WINDOW_COLS)}
    return FormationRun(
        config=cfg,
        columns=cols,
        window=win,
        ss_error_km=dict(zip(AXES, emax)),
        dv_mps={a: dv[i] * KM_PER_TAU_IN_MPS for i, a in enumerate(AXES)},
        duty_cycle={a: on[i] / t_tau for i, a in enumerate(AXES)},
        firings=dict(zip(AXES, firings)),
        steps=n_steps,
    )
