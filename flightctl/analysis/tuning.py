"""One tuning protocol for every autopilot: free parameters, one cost, training and held-out seeds.

Each autopilot declares its free parameters (:data:`SPACES`: name, bounds, default; ``log`` ones are
searched in log space) and how a parameter vector becomes an autopilot (:func:`make`). The cost of a
parameter vector is the mean over the training flights (every training scenario x every training
seed, started on the outer glideslope at 10,000 ft: the approach and landing, where the autopilots
decide the touchdown, at a fifth of a full flight's cost) of

  * touchdown-limit margins: for each limit of flightctl.analysis.metrics.TOUCHDOWN_LIMITS the margin
    m = (distance to the nearer bound) / (half the allowed range; for one-sided limits the bound
    itself), penalised by W_MARGIN (M_WANT - m)^2 below M_WANT, plus W_FAIL if any limit fails, and
    W_CRASH (instead of all else) if the flight does not land;
  * tracking: W_NZ x RMS Nz error (g) + W_PHI x RMS roll error (deg), the whole flight
    (flightctl.analysis.metrics.tracking_errors: each autopilot against the command it is given);
  * surface activity: W_RATE x the seven surfaces' mean |rate| (deg/s).

The search is Nelder-Mead (scipy.optimize.minimize) on the parameters normalised to [0, 1] (log
space where marked), from the defaults, with a fixed evaluation budget; outside the bounds, or where
the autopilot refuses the configuration (the SMC's conditions (a)-(c)), the cost is W_REFUSED. The
chosen parameters are then flown on held-out seeds (never used in the search) and reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

from flightctl.control import pid as P
from flightctl.control.smc_autopilot import SmcAutopilot, SmcConfig

APPROACH_START = ("initial.x_rwy_ft=-33975.0", "initial.y_rwy_ft=0.0", "initial.h_rwy_ft=10000.0",
                  "initial.psi_rwy_deg=0.0", "initial.keas_kt=300.0", "initial.gamma_deg=-20.0", "initial.phi_deg=0.0")
"""The shipped ``approach`` scenario's start (on the 20 deg outer glideslope at 10,000 ft)."""

W_MARGIN, M_WANT, W_FAIL, W_CRASH, W_REFUSED = 10.0, 0.3, 10.0, 30.0, 100.0
W_NZ, W_PHI, W_RATE = 5.0, 0.2, 0.1


@dataclass(frozen=True)
class Param:
    name: str
    lo: float
    hi: float
    default: float
    log: bool = True

    def to_unit(self, v: float) -> float:
        if self.log:
            return (math.log(v) - math.log(self.lo)) / (math.log(self.hi) - math.log(self.lo))
        return (v - self.lo) / (self.hi - self.lo)

    def from_unit(self, u: float) -> float:
        if self.log:
            return math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        return self.lo + u * (self.hi - self.lo)


def _spaces() -> dict[str, tuple[Param, ...]]:
    """The search spaces, each starting from the shipped autopilot's values (one definition: the
    SMC/SMDO's SmcConfig defaults, the PID's TUNED_* factors)."""
    smc, low = SmcConfig(), P.TUNED_LOW_SPEED_GAIN_SCALES
    return {
        # SMC/SMDO: the outer and inner sliding-surface gains of the pitch and roll channels, the pitch
        # estimate filters, the command models' frequencies (flightctl.control.smc_autopilot.SmcConfig)
        "smc": (
            Param("k_nz", 0.7, 2.2, smc.k_nz), Param("k_q", 1.8, 4.5, smc.k_q), Param("tau_q", 0.1, 0.45, smc.tau_q),
            Param("k_phi", 0.7, 2.2, smc.k_phi), Param("k_p", 2.0, 5.0, smc.k_p),
            Param("nz_ref_wn", 2.5, 8.0, smc.nz_ref_wn), Param("phi_ref_wn", 1.5, 6.0, smc.phi_ref_wn),
        ),
        # PID: factors on the designed gain schedule (flightctl/control/data/pid_gains.json) and the
        # command prefilter (flightctl.control.pid.PidAutopilot); *_low: further factors at the
        # schedule's low-speed end (the flare), fading out by 280 KEAS
        "pid": (
            Param("kn", 0.5, 2.5, P.TUNED_GAIN_SCALES["kn"]), Param("kn_low", 0.5, 3.0, low["kn"]),
            Param("ki_low", 0.5, 3.0, low["ki"]), Param("kq_low", 0.6, 2.0, low["kq"]),
            Param("kphi", 0.5, 2.0, P.TUNED_GAIN_SCALES["kphi"]), Param("kp", 0.5, 2.0, P.TUNED_GAIN_SCALES["kp"]),
            Param("nz_rate_gps", 0.5, 4.0, P.TUNED_NZ_RATE_GPS),
        ),
    }


SPACES: dict[str, tuple[Param, ...]] = _spaces()
PID_GAIN_NAMES = ("kn", "ki", "kq", "kphi", "kp")


def make(controller: str, values: dict[str, float]):
    """An autopilot with the given free parameters (the others at their defaults)."""
    if controller == "smc":
        return SmcAutopilot(SmcConfig(**values))
    if controller == "pid":
        full = {p.name: p.default for p in SPACES["pid"]} | dict(values)  # unnamed: the shipped values
        gains = {k: v for k, v in full.items() if k in PID_GAIN_NAMES}
        low = {k[:-4]: v for k, v in full.items() if k.endswith("_low") and k[:-4] in PID_GAIN_NAMES}
        other = {k: v for k, v in full.items() if k not in PID_GAIN_NAMES and not k.endswith("_low")}
        return P.PidAutopilot(gain_scales=gains, low_speed_gain_scales=low, **other)
    raise ValueError(f"tuning: controller {controller!r} has no parameter space; allowed: {', '.join(SPACES)}")


def margin_cost(touchdown: dict | None) -> tuple[float, bool]:
    """(the touchdown-margin part of the cost, inside every limit)."""
    from flightctl.analysis.metrics import TOUCHDOWN_LIMITS, touchdown_check

    chk = touchdown_check(touchdown)
    cost = 0.0
    for lim in TOUCHDOWN_LIMITS:
        v = chk["checks"][lim.key]["value"]
        if v is None:
            return W_CRASH, False
        x = abs(v) if lim.absolute else v
        if lim.lo is not None and lim.hi is not None:
            half = 0.5 * (lim.hi - lim.lo)
            m = min(x - lim.lo, lim.hi - x) / half
        else:
            m = (lim.hi - x) / lim.hi
        if m < M_WANT:
            cost += W_MARGIN * (M_WANT - m) ** 2
    if not chk["all_pass"]:
        cost += W_FAIL
    return cost, chk["all_pass"]


def flight_cost(result) -> tuple[float, bool]:
    """The cost of one flight and whether it landed inside every limit."""
    from flightctl.analysis.metrics import surface_activity, tracking_errors

    if result.status != "landed":
        return W_CRASH, False
    cost, ok = margin_cost(result.summary.get("touchdown"))
    tr = tracking_errors(result)
    cost += W_NZ * (tr.get("nz", {}).get("rms") or 0.0) + W_PHI * (tr.get("phi", {}).get("rms") or 0.0)
    rates = [s["mean_abs_rate_dps"] for s in surface_activity(result).values()
             if s["mean_abs_rate_dps"] is not None and math.isfinite(s["mean_abs_rate_dps"])]
    cost += W_RATE * (sum(rates) / len(rates) if rates else 0.0)
    return cost, ok


def fly_training(job) -> tuple[float, bool]:
    """One training flight: (controller, values, scenario, seed, extra overrides). Top level, so that
    worker processes can import it."""
    from flightctl.flight.loop import fly
    from flightctl.flight.scenario import apply_overrides, load_scenario

    controller, values, scenario, seed, extra = job
    sc = apply_overrides(load_scenario(scenario), [*APPROACH_START, *extra, f"seed={seed}"])
    return flight_cost(fly(sc, make(controller, values)))


@dataclass
class Evaluation:
    values: dict[str, float]
    cost: float
    inside: int
    flights: int


def evaluate(controller: str, values: dict[str, float], scenarios: Sequence[str], seeds: Sequence[int],
             mapper: Callable = map, extra: Sequence[str] = ()) -> Evaluation:
    """The mean cost of ``values`` over scenarios x seeds (``mapper``: map, or a pool's map)."""
    try:
        make(controller, values)
    except ValueError:
        return Evaluation(dict(values), W_REFUSED, 0, 0)
    jobs = [(controller, dict(values), sc, s, tuple(extra)) for sc in scenarios for s in seeds]
    out = list(mapper(fly_training, jobs))
    return Evaluation(dict(values), sum(c for c, _ in out) / len(out), sum(ok for _, ok in out), len(out))


def tune(controller: str, scenarios: Sequence[str], seeds: Sequence[int], evaluations: int = 40,
         mapper: Callable = map, progress: Callable | None = None, start: dict[str, float] | None = None,
         extra: Sequence[str] = ()) -> dict:
    """Nelder-Mead over the controller's free parameters; returns the best evaluation and the history
    (``extra``: further scenario overrides of every training flight)."""
    from scipy.optimize import minimize

    space = SPACES.get(controller)
    if space is None:
        raise ValueError(f"tuning: controller {controller!r} has no parameter space; allowed: {', '.join(SPACES)}")
    if evaluations < 1:
        raise ValueError(f"tuning: evaluations = {evaluations} must be >= 1")
    history: list[Evaluation] = []

    start_values = {p.name: float((start or {}).get(p.name, p.default)) for p in space}
    x0 = [p.to_unit(start_values[p.name]) for p in space]

    def values_of(u) -> dict[str, float] | None:
        if any(not 0.0 <= x <= 1.0 for x in u):
            return None
        if list(u) == x0:
            return dict(start_values)  # exactly the start (the unit round trip is not exact)
        return {p.name: p.from_unit(float(x)) for p, x in zip(space, u)}

    def cost(u) -> float:
        vals = values_of(u)
        if vals is None:
            return W_REFUSED
        if len(history) >= evaluations:
            return min(e.cost for e in history)  # budget spent: stop exploring
        ev = evaluate(controller, vals, scenarios, seeds, mapper, extra)
        history.append(ev)
        if progress is not None:
            progress(len(history), ev)
        return ev.cost

    step = 0.25
    simplex = [x0] + [[(x + step if x + step <= 1.0 else x - step) if i == j else x for j, x in enumerate(x0)]
                      for i in range(len(x0))]
    minimize(cost, x0, method="Nelder-Mead",
             options={"initial_simplex": simplex, "maxfev": evaluations + len(x0) + 1, "xatol": 1e-3, "fatol": 1e-4})
    best = min(history, key=lambda e: e.cost)
    default = history[0]
    return {"controller": controller, "scenarios": list(scenarios), "seeds": list(seeds), "best": best,
            "default": default, "history": history}
