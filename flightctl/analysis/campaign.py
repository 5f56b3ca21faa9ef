"""Dispersion campaigns: Monte Carlo over everything uncertain, flown on Dask.

``flightctl campaign FILE --out DIR [--workers N | --scheduler ADDRESS] [--resume]``

A campaign file (``campaigns/*.toml``, :func:`load_campaign`) names scenarios, controllers, the
number of flights per (scenario, controller), a campaign seed and a ``[dispersions]`` table that
maps any scenario key to a distribution (and, optionally, ``allocator = "constrained"``: the control
allocator every flight flies, default NASA's mixer)::

    "initial.h_rwy_ft" = { dist = "normal", mean = 85000.0, sigma = 1000.0, low = 82000.0, high = 88000.0 }
    "wind.steady_kt"   = { dist = "uniform", low = 0.0, high = 15.0 }
    "wind.turbulence"  = { dist = "choice", values = ["light", "moderate"] }

A dispersion is an override ``key=value`` applied to the resolved scenario by
:func:`flightctl.flight.scenario.apply_overrides`, which validates it, so every key the scenario
schema knows can be dispersed. Flight i's draw of key K comes from the stream
``SeedSequence(seed, spawn_key=(i, crc32(K)))`` alone: growing ``flights`` keeps the first flights,
adding or removing a dispersion keeps the other keys' draws, and every (scenario, controller) pair
flies the same dispersed cases (common random numbers: controllers are compared on the same draws).

The runner (:func:`run_campaign`) starts a ``LocalCluster`` of N single-threaded worker processes
(they exit with the parent) or connects to a scheduler, and submits one task per flight carrying
the resolved, picklable scenario. A task is retried (``retries``, for a worker that died); a
flight that still raises becomes a row with status ``error`` and its message. Rows are appended
in batches (whatever has finished when the writer looks) as Parquet files in ``DIR/outcomes/``,
each written atomically, so a kill -9 loses only the flights in the air. Run again on the same
DIR, the campaign flies only the flights whose rows are missing; a different campaign refuses the
DIR (``DIR/campaign.json`` holds its fingerprint).
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
import tomllib
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

MAX_FLIGHTS = 10_000_000
OUTCOMES_DIR = "outcomes"
CAMPAIGN_JSON = "campaign.json"
CAMPAIGN_TOML = "campaign.toml"
TD_FIELDS = ("t_s", "sink_rate_fps", "keas_kt", "x_rwy_ft", "y_rwy_ft", "phi_deg", "theta_deg", "alpha_deg",
             "beta_deg", "heading_error_deg", "vground_fps")
"""The touchdown record's fields (flightctl.flight.events), as columns ``td_<field>``."""
TRACKING_COLUMNS = (("nz", "g"), ("phi", "deg"), ("r", "dps"))
"""Tracking metrics as ``rms_<channel>_<unit>`` and ``max_abs_<channel>_<unit>``."""
DISTS = ("normal", "uniform", "choice")


class CampaignError(ValueError):
    """A campaign file, its output directory or an argument is invalid: one line, file and key."""


# ============================================================================ distributions


@dataclass(frozen=True)
class Dispersion:
    """One dispersed scenario key and its distribution (``kind`` normal, uniform, choice or
    ``sequence``: flight i takes ``values[i]``, used by the seed sweep)."""

    key: str
    kind: str
    mean: float | None = None
    sigma: float | None = None
    low: float | None = None
    high: float | None = None
    values: tuple = ()
    integer: bool = False  # the scenario key is an integer (seed, turb_severity): draws are whole numbers

    def draw(self, seed: int, index: int) -> Any:
        if self.kind == "sequence":
            return self.values[index]
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, zlib.crc32(self.key.encode()))))
        if self.kind == "choice":
            return self.values[int(rng.integers(len(self.values)))]
        if self.kind == "uniform":
            if self.integer:
                return int(rng.integers(int(self.low), int(self.high), endpoint=True))
            return float(self.low + (self.high - self.low) * rng.random())
        # normal, truncated to [low, high] by inverting the CDF on the kept interval
        from scipy.special import ndtr, ndtri

        a = 0.0 if self.low is None else float(ndtr((self.low - self.mean) / self.sigma))
        b = 1.0 if self.high is None else float(ndtr((self.high - self.mean) / self.sigma))
        u = a + (b - a) * rng.random()
        x = self.mean + self.sigma * float(ndtri(u)) if 0.0 < u < 1.0 else self.mean
        x = min(max(x, -math.inf if self.low is None else self.low), math.inf if self.high is None else self.high)
        return int(round(x)) if self.integer else float(x)

    def describe(self) -> str:
        if self.kind == "normal":
            cut = "" if self.low is None and self.high is None else f" in [{self.low}, {self.high}]"
            return f"normal({self.mean}, {self.sigma}){cut}"
        if self.kind == "uniform":
            return f"uniform[{self.low}, {self.high}]"
        if self.kind == "sequence":
            return f"one value per flight ({len(self.values)})"
        return "one of " + ", ".join(str(v) for v in self.values)

    def to_dict(self) -> dict:
        d = {"dist": self.kind}
        if self.kind == "normal":
            d |= {"mean": self.mean, "sigma": self.sigma}
        if self.low is not None:
            d["low"] = self.low
        if self.high is not None:
            d["high"] = self.high
        if self.values:
            d["values"] = list(self.values)
        return d


def toml_literal(value: Any) -> str:
    """The TOML scalar of a drawn value for ``KEY=VALUE`` (floats by repr: they read back exactly)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return json.dumps(str(value))


# ============================================================================ campaign files


@dataclass(frozen=True)
class FlightTask:
    """What a worker needs to fly one flight: the resolved scenario (dispersions applied), the
    controller's and allocator's names, and the row's identity."""

    campaign: str
    scenario: Any  # flightctl.flight.scenario.Scenario
    controller: str
    index: int
    draws: tuple[tuple[str, Any], ...]
    allocator: str = "nasa"  # flightctl.control.allocation.ALLOCATORS


@dataclass(frozen=True)
class Campaign:
    name: str
    scenarios: tuple  # resolved Scenario records (names unique)
    controllers: tuple[str, ...]
    flights: int
    seed: int
    dispersions: tuple[Dispersion, ...]
    description: str = ""
    source: str = ""  # the file it came from (messages)
    text: str = field(default="", compare=False)  # the file's text (kept beside the outcomes)
    allocator: str = "nasa"  # the control allocator of every flight (flightctl.control.allocation.ALLOCATORS)

    def draws(self, index: int) -> dict[str, Any]:
        """Flight ``index``'s sampled values, key -> value, in the file's order."""
        return {d.key: d.draw(self.seed, index) for d in self.dispersions}

    def overrides(self, index: int) -> list[str]:
        return [f"{k}={toml_literal(v)}" for k, v in self.draws(index).items()]

    def keys(self) -> Iterator[tuple[str, str, int]]:
        """(scenario, controller, index) of every flight, index first: a campaign stopped early
        has flown every pair about equally often."""
        for i in range(self.flights):
            for sc in self.scenarios:
                for c in self.controllers:
                    yield sc.name, c, i

    def task(self, scenario_name: str, controller: str, index: int) -> FlightTask:
        """The flight's task; raises ScenarioError if its draws make an invalid scenario."""
        from flightctl.core.runway import RUNWAYS
        from flightctl.flight.scenario import apply_overrides

        sc = next(s for s in self.scenarios if s.name == scenario_name)
        draws = self.draws(index)
        flown = apply_overrides(sc, [f"{k}={toml_literal(v)}" for k, v in draws.items()], known_runways=RUNWAYS)
        return FlightTask(self.name, flown, controller, index, tuple(draws.items()), self.allocator)

    def fingerprint(self) -> str:
        """What makes two runs the same campaign: name, resolved scenarios, controllers, seed and
        dispersions, and the allocator when it is not the default (not ``flights``: growing it
        continues the campaign)."""
        import hashlib

        spec = {"name": self.name, "scenarios": [s.to_dict() for s in self.scenarios],
                "controllers": list(self.controllers), "seed": self.seed,
                "dispersions": {d.key: d.to_dict() for d in self.dispersions}}
        if self.allocator != "nasa":  # a campaign of NASA's mixer keeps the fingerprint it had before the key existed
            spec["allocator"] = self.allocator
        return hashlib.sha256(json.dumps(spec, sort_keys=True, default=str).encode()).hexdigest()


def _flatten(table: dict, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """``[dispersions]`` leaves: a table with ``dist`` is a distribution; dotted keys written
    bare (``initial.h_rwy_ft = {...}``) arrive nested and are joined again."""
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and "dist" not in v:
            yield from _flatten(v, key)
        else:
            yield key, v


def _number(label: str, where: str, v: Any, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise CampaignError(f"{label}: {where} = {v!r} must be a finite number")
    if positive and v <= 0:
        raise CampaignError(f"{label}: {where} = {v!r} is out of range (0, inf)")
    return float(v)


def _dispersion(label: str, key: str, spec: Any) -> Dispersion:
    from flightctl.flight.scenario import field_spec

    where = f"dispersions.{key}"
    if not isinstance(spec, dict):
        raise CampaignError(f"{label}: {where} must be a table {{ dist = ..., ... }} (dist one of {', '.join(DISTS)})")
    kind = spec.get("dist")
    if kind not in DISTS:
        raise CampaignError(f"{label}: {where}.dist = {kind!r} is not one of {', '.join(DISTS)}")
    allowed = {"normal": ("dist", "mean", "sigma", "low", "high"), "uniform": ("dist", "low", "high"),
               "choice": ("dist", "values")}[kind]
    for k in spec:
        if k not in allowed:
            raise CampaignError(f"{label}: {where}.{k} is not a key of a {kind} dispersion (allowed: {', '.join(allowed)})")
    for k in allowed[1:]:
        if k not in spec and not (kind == "normal" and k in ("low", "high")):
            raise CampaignError(f"{label}: {where}.{k} is required for a {kind} dispersion")
    fs = field_spec(key)
    integer = fs is not None and fs.kind == "int"
    if kind == "choice":
        values = spec["values"]
        if not isinstance(values, list) or not values or any(isinstance(v, (dict, list)) for v in values):
            raise CampaignError(f"{label}: {where}.values must be a non-empty array of scalars")
        types = {type(v) for v in values}
        if len(types) > 1 and not types <= {int, float}:
            raise CampaignError(f"{label}: {where}.values mixes types; give all numbers or all strings")
        return Dispersion(key, kind, values=tuple(values), integer=integer)
    low = _number(label, f"{where}.low", spec["low"]) if "low" in spec else None
    high = _number(label, f"{where}.high", spec["high"]) if "high" in spec else None
    if low is not None and high is not None and not low < high:
        raise CampaignError(f"{label}: {where}: low = {low!r} must be below high = {high!r}")
    if kind == "uniform":
        if integer and (low != int(low) or high != int(high)):
            raise CampaignError(f"{label}: {where}: {key} is an integer; give whole numbers for low and high")
        return Dispersion(key, kind, low=low, high=high, integer=integer)
    mean = _number(label, f"{where}.mean", spec["mean"])
    sigma = _number(label, f"{where}.sigma", spec["sigma"], positive=True)
    if (low is not None and mean < low) or (high is not None and mean > high):
        raise CampaignError(f"{label}: {where}: mean = {mean!r} is outside [low, high]")
    if fs is not None and fs.kind in ("float", "int") and (fs.lo is not None or fs.hi is not None) \
            and ((fs.lo is not None and low is None) or (fs.hi is not None and high is None)):
        raise CampaignError(f"{label}: {where}: a normal without low and high can draw any value, and {key} "
                            f"allows {fs.range_text()}: give low and high inside it")
    return Dispersion(key, kind, mean=mean, sigma=sigma, low=low, high=high, integer=integer)


def _probe_values(d: Dispersion) -> list:
    """Values that show whether a dispersion fits every scenario: its ends, or every choice."""
    if d.kind == "choice":
        return list(d.values)
    if d.integer:
        return [int(v) for v in (d.low, d.high) if v is not None] or [int(round(d.mean))]
    if d.kind == "uniform":  # draws in [low, high)
        return [d.low, math.nextafter(d.high, d.low)]
    return [v for v in (d.low, d.high) if v is not None] or [d.mean]


def build_campaign(data: dict, label: str, base_dir: Path | None = None, default_name: str = "campaign",
                   text: str = "", preflight: bool = True) -> Campaign:
    """A validated :class:`Campaign` from the parsed TOML of a campaign file (``label`` names it in
    messages; scenario paths are relative to ``base_dir``). ``preflight``: also set up each
    scenario's initial condition in JSBSim and refuse an impossible one
    (:func:`flightctl.flight.initial.preflight`)."""
    from flightctl.control import make_autopilot, parse_controllers
    from flightctl.control.allocation import ALLOCATORS
    from flightctl.core.runway import RUNWAYS
    from flightctl.flight.scenario import ScenarioError, apply_overrides, load_scenario, scenario_path

    allowed = ("name", "description", "scenarios", "controllers", "flights", "seed", "allocator", "dispersions")
    for k in data:
        if k not in allowed:
            raise CampaignError(f"{label}: {k} is not a known key (allowed: {', '.join(allowed)})")
    for k in ("scenarios", "controllers", "flights", "seed"):
        if k not in data:
            raise CampaignError(f"{label}: {k} is required")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\0") or name.startswith("."):
        raise CampaignError(f"{label}: name = {name!r} must be a non-empty string without path separators")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise CampaignError(f"{label}: description must be a string")
    flights, seed = data["flights"], data["seed"]
    if isinstance(flights, bool) or not isinstance(flights, int) or not 1 <= flights <= MAX_FLIGHTS:
        raise CampaignError(f"{label}: flights = {flights!r} is out of range: an integer in [1, {MAX_FLIGHTS}]")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= 2**63 - 1:
        raise CampaignError(f"{label}: seed = {seed!r} is out of range: an integer in [0, 2**63 - 1]")
    allocator = data.get("allocator", "nasa")
    if allocator not in ALLOCATORS:
        raise CampaignError(f"{label}: allocator = {allocator!r} is not one of {', '.join(ALLOCATORS)}")
    names = data["scenarios"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
        raise CampaignError(f"{label}: scenarios must be a non-empty array of scenario names or files")
    ctl = data["controllers"]
    if not isinstance(ctl, list) or not all(isinstance(c, str) for c in ctl):
        raise CampaignError(f"{label}: controllers must be an array of controller names")
    try:
        controllers = parse_controllers(ctl)
        for c in controllers:
            make_autopilot(c)
    except ValueError as exc:
        raise CampaignError(f"{label}: controllers: {exc}") from None
    scs = []
    for n in names:
        p = scenario_path(n)
        ref = (base_dir / p) if (base_dir is not None and p.suffix == ".toml" and not p.is_absolute()) else n
        try:
            scs.append(load_scenario(ref, known_runways=RUNWAYS))
        except ScenarioError as exc:
            raise CampaignError(f"{label}: scenarios: {exc}") from None
    if len({s.name for s in scs}) != len(scs):
        raise CampaignError(f"{label}: scenarios: a scenario is listed twice ({', '.join(s.name for s in scs)})")
    if preflight:
        from flightctl.flight.initial import preflight as check_start

        for sc in scs:  # an impossible start is bad input, found before anything flies
            try:
                check_start(sc)
            except ValueError as exc:
                raise CampaignError(f"{label}: scenarios: {exc}") from None
    disp_raw = data.get("dispersions", {})
    if not isinstance(disp_raw, dict):
        raise CampaignError(f"{label}: dispersions must be a table of KEY = {{ dist = ... }}")
    disps = tuple(_dispersion(label, k, v) for k, v in _flatten(disp_raw))
    for d in disps:
        # a value that fits only with another dispersed key (a fault's surface and its position in
        # that surface's travel) is checked again on top of flight 0's draws of the other keys
        others = [f"{o.key}={toml_literal(o.draw(seed, 0))}" for o in disps if o.key != d.key]
        for sc in scs:
            for v in _probe_values(d):
                probe = f"{d.key}={toml_literal(v)}"
                try:
                    apply_overrides(sc, [probe], known_runways=RUNWAYS)
                except ScenarioError as exc:
                    try:
                        apply_overrides(sc, [*others, probe], known_runways=RUNWAYS)
                    except ScenarioError:
                        detail = str(exc).split(" --set: ", 1)[-1]
                        raise CampaignError(f"{label}: dispersions.{d.key} ({d.describe()}) in scenario {sc.name}: "
                                            f"{detail}") from None
    return Campaign(name=name, scenarios=tuple(scs), controllers=tuple(controllers), flights=flights, seed=seed,
                    dispersions=disps, description=desc, source=label, text=text, allocator=allocator)


def load_campaign(path: str | os.PathLike) -> Campaign:
    """Load and validate a campaign file (a shipped campaign's name or a path)."""
    from flightctl.core.resources import campaign_dir

    p = Path(path)
    label = str(path)
    if not p.suffix and "/" not in str(path) and not p.exists():
        p = campaign_dir() / f"{path}.toml"
        label = f"campaigns/{p.name}"
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        names = ", ".join(sorted(q.stem for q in campaign_dir().glob("*.toml")))
        raise CampaignError(f"{label}: cannot read ({exc.strerror}; shipped campaigns: {names})") from None
    except UnicodeDecodeError:
        raise CampaignError(f"{label}: not UTF-8 text") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"{label}: TOML syntax error: {exc}".replace("\n", " ")) from None
    return build_campaign(data, label, p.parent, p.stem, text)


# ============================================================================ one flight, one row


def row_schema(campaign: Campaign):
    """The Parquet schema of the outcome rows of ``campaign`` (fixed, so every batch matches)."""
    import pyarrow as pa

    from flightctl.analysis.metrics import TOUCHDOWN_LIMITS

    fields = [("campaign", pa.string()), ("scenario", pa.string()), ("controller", pa.string()),
              ("index", pa.int64()), ("seed", pa.int64())]
    for d in campaign.dispersions:
        vals = d.values if d.kind in ("choice", "sequence") else ()
        if d.integer or (vals and all(isinstance(v, int) and not isinstance(v, bool) for v in vals)):
            t = pa.int64()
        elif vals and all(isinstance(v, str) for v in vals):
            t = pa.string()
        elif vals and all(isinstance(v, bool) for v in vals):
            t = pa.bool_()
        else:
            t = pa.float64()
        fields.append((f"disp_{d.key}", t))
    fields += [("status", pa.string()), ("reason", pa.string())]
    fields += [(f"td_{k}", pa.float64()) for k in TD_FIELDS]
    fields += [(f"pass_{lim.key}", pa.bool_()) for lim in TOUCHDOWN_LIMITS]
    fields += [("all_limits_pass", pa.bool_())]
    for ch, unit in TRACKING_COLUMNS:
        fields += [(f"rms_{ch}_{unit}", pa.float64()), (f"max_abs_{ch}_{unit}", pa.float64())]
    fields += [("t_flown_s", pa.float64()), ("physics_steps", pa.int64()), ("wall_time_s", pa.float64()),
               ("flightctl_version", pa.string()), ("jsbsim_version", pa.string()),
               ("python_version", pa.string()), ("numpy_version", pa.string()), ("host", pa.string())]
    return pa.schema(fields)


def outcome(result) -> dict[str, Any]:
    """The outcome columns of one flown (metrics attached) run result: status, touchdown,
    a pass flag per limit, tracking metrics, versions."""
    from flightctl.analysis.metrics import touchdown_check

    s = result.summary
    td = s.get("touchdown") or {}
    checks = touchdown_check(s.get("touchdown"))["checks"]
    md = s.get("metadata", {})
    tracking = (s.get("metrics") or {}).get("tracking") or {}
    row: dict[str, Any] = {"status": s.get("status"), "reason": s.get("reason") or ""}
    row |= {f"td_{k}": td.get(k) for k in TD_FIELDS}
    row |= {f"pass_{k}": c["pass"] for k, c in checks.items()}
    row["all_limits_pass"] = s.get("status") == "landed" and all(c["pass"] for c in checks.values())
    for ch, unit in TRACKING_COLUMNS:
        row[f"rms_{ch}_{unit}"] = (tracking.get(ch) or {}).get("rms")
        row[f"max_abs_{ch}_{unit}"] = (tracking.get(ch) or {}).get("max_abs")
    t = result["t_s"] if len(result) else [math.nan]
    row |= {"t_flown_s": float(t[-1]), "physics_steps": md.get("physics_steps"), "wall_time_s": md.get("wall_time_s"),
            "flightctl_version": md.get("flightctl"), "jsbsim_version": md.get("jsbsim"),
            "python_version": md.get("python"), "numpy_version": md.get("numpy"), "host": platform.node()}
    return row


def _identity(task: FlightTask) -> dict[str, Any]:
    row = {"campaign": task.campaign, "scenario": task.scenario.name, "controller": task.controller,
           "index": task.index, "seed": task.scenario.seed}
    row |= {f"disp_{k}": v for k, v in task.draws}
    return row


def fly_task(task: FlightTask) -> dict[str, Any]:
    """Fly one campaign flight (on a worker) and return its row; raises if the flight raises
    (the runner retries it, then records an ``error`` row)."""
    from flightctl.analysis.metrics import attach_metrics
    from flightctl.control import make_autopilot
    from flightctl.flight.loop import FlightConfig, fly

    result = attach_metrics(fly(task.scenario, make_autopilot(task.controller),
                                config=FlightConfig(allocator=task.allocator)))
    return _identity(task) | outcome(result)


def error_row(task: FlightTask | None, key: tuple[str, str, int], campaign: Campaign, message: str) -> dict[str, Any]:
    """The row of a flight that could not be flown: status ``error`` and the message."""
    if task is not None:
        row = _identity(task)
    else:
        sc, ctl, i = key
        row = {"campaign": campaign.name, "scenario": sc, "controller": ctl, "index": i,
               "seed": next(s.seed for s in campaign.scenarios if s.name == sc)}
        row |= {f"disp_{k}": v for k, v in campaign.draws(i).items()}
    from flightctl import __version__

    return row | {"status": "error", "reason": message, "all_limits_pass": False,
                  "flightctl_version": __version__, "python_version": platform.python_version(),
                  "numpy_version": np.__version__, "host": platform.node()}


def _message(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".strip()


# ============================================================================ the dataset


def outcome_files(out_dir: str | os.PathLike) -> list[Path]:
    d = Path(out_dir) / OUTCOMES_DIR
    return sorted(p for p in d.glob("*.parquet") if not p.name.startswith(".")) if d.is_dir() else []


def read_outcomes(out_dir: str | os.PathLike):
    """The outcome rows of DIR as one pyarrow Table, one row per (scenario, controller, index)
    (a row written twice, by a writer killed while compacting, is kept once), sorted by index,
    scenario, controller. None when there is none."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = outcome_files(out_dir)
    if not files:
        return None
    try:
        table = pa.concat_tables([pq.read_table(f) for f in files], promote_options="permissive")
    except (OSError, pa.ArrowInvalid) as exc:
        raise CampaignError(f"{Path(out_dir) / OUTCOMES_DIR}: cannot read the outcomes ({_message(exc)})") from None
    keys = list(zip(table.column("scenario").to_pylist(), table.column("controller").to_pylist(),
                    table.column("index").to_pylist()))
    first: dict[tuple, int] = {}
    for i, k in enumerate(keys):
        first.setdefault(k, i)
    order = sorted(first.values(), key=lambda i: (keys[i][2], keys[i][0], keys[i][1]))
    return table.take(pa.array(order, type=pa.int64()))


def _write_batch(out_dir: Path, rows: list[dict], schema, name: str) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from flightctl.flight.results import _atomic_write

    table = pa.Table.from_pylist([{f.name: r.get(f.name) for f in schema} for r in rows], schema=schema)
    path = out_dir / OUTCOMES_DIR / name
    _atomic_write(path, lambda p: pq.write_table(table, p))
    return path


def _compact(out_dir: Path, name: str) -> None:
    """Every batch file of DIR (this run's and those of runs killed before) -> one file of the
    rows, each once. The new file is written before the old ones are removed: a kill in between
    leaves duplicates, which :func:`read_outcomes` keeps once."""
    import pyarrow.parquet as pq

    from flightctl.flight.results import _atomic_write

    files = outcome_files(out_dir)
    if len(files) < 2:
        return
    table = read_outcomes(out_dir)
    _atomic_write(out_dir / OUTCOMES_DIR / name, lambda p: pq.write_table(table, p))
    for f in files:
        if f.name != name:
            f.unlink(missing_ok=True)


def _lock(out_dir: Path):
    """An exclusive lock on DIR for this process (released when it ends, however it ends), so
    that two commands never fly into one campaign directory at once."""
    import fcntl

    fd = os.open(out_dir / ".lock", os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise CampaignError(f"--out {out_dir}: another flightctl command is flying into it; wait for it or "
                            "choose another --out") from None
    return fd


def prepare_dir(campaign: Campaign, out_dir: str | os.PathLike, resume_only: bool = False) -> tuple[set, int]:
    """Check that DIR is empty or holds this campaign and that no other command writes into it;
    write ``campaign.json`` and ``campaign.toml``; return the keys (scenario, controller, index)
    of the flights already there and the lock's file descriptor (close it to release DIR)."""
    from flightctl.flight.results import _atomic_write

    from flightctl.flight.results import clean_stale_temporaries, prepare_output_dir

    d = Path(out_dir)
    meta = d / CAMPAIGN_JSON
    if d.exists() and not d.is_dir():
        prepare_output_dir(d)  # raises: one line naming --out
    fp = campaign.fingerprint()
    if meta.is_file():
        try:
            held = json.loads(meta.read_text())
        except (OSError, ValueError) as exc:
            raise CampaignError(f"--out {d}: {CAMPAIGN_JSON} cannot be read ({_message(exc)})") from None
        if held.get("fingerprint") != fp:
            raise CampaignError(f"--out {d}: holds another campaign ({held.get('name')!r} from {held.get('source')}); "
                                f"{campaign.source} differs in its scenarios, controllers, seed or dispersions: "
                                "choose another --out")
    elif resume_only:
        raise CampaignError(f"--out {d}: --resume, but the directory holds no campaign ({CAMPAIGN_JSON} is missing)")
    elif d.is_dir() and any(d.iterdir()):
        raise CampaignError(f"--out {d}: is not empty and holds no campaign ({CAMPAIGN_JSON} is missing)")
    prepare_output_dir(d / OUTCOMES_DIR)
    lock = _lock(d)
    clean_stale_temporaries(d / OUTCOMES_DIR)  # batches of a writer killed while writing them
    info = {"name": campaign.name, "source": campaign.source, "fingerprint": fp, "flights": campaign.flights,
            "scenarios": [s.name for s in campaign.scenarios], "controllers": list(campaign.controllers),
            "seed": campaign.seed, "allocator": campaign.allocator, "dispersions": {x.key: x.to_dict() for x in campaign.dispersions}}
    _atomic_write(meta, lambda p: Path(p).write_text(json.dumps(info, indent=2) + "\n"))
    if campaign.text:
        _atomic_write(d / CAMPAIGN_TOML, lambda p: Path(p).write_text(campaign.text))
    table = read_outcomes(d)
    if table is None:
        return set(), lock
    return set(zip(table.column("scenario").to_pylist(), table.column("controller").to_pylist(),
                   table.column("index").to_pylist())), lock


# ============================================================================ the runner


@dataclass
class CampaignRun:
    out_dir: Path
    total: int  # flights in the campaign
    already: int  # rows there before this run
    flown: int = 0  # rows written by this run
    passed: int = 0  # of those, inside every touchdown limit
    errors: int = 0
    wall_s: float = 0.0
    workers: int = 0
    interrupted: bool = False


def _cluster(workers: int | None, scheduler: str | None):
    """A Dask client: to ``scheduler``, or to a new LocalCluster of ``workers`` single-threaded
    processes (their parent-alive pipe makes them exit when this process dies)."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError) as exc:
            raise CampaignError(f"--scheduler {scheduler}: cannot connect ({_message(exc)})") from None
    # on this machine only; the scheduler's HTTP routes on a free port (not a fixed 8787 that another
    # cluster may hold)
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _check_worker_versions(client) -> None:
    from flightctl import __version__

    def version() -> str:
        import flightctl

        return flightctl.__version__

    found = set(client.run(version).values())
    if found - {__version__}:
        raise CampaignError(f"--scheduler: the workers run flightctl {', '.join(sorted(found))}, this is {__version__}; "
                            "install the same version on every worker")


def run_campaign(campaign: Campaign, out_dir: str | os.PathLike, workers: int | None = None,
                 scheduler: str | None = None, resume_only: bool = False, retries: int = 1,
                 show_progress: bool = True, window: int | None = None,
                 on_batch: Callable[[int], None] | None = None,
                 flight: Callable[[FlightTask], dict] = fly_task) -> CampaignRun:
    """Fly the flights of ``campaign`` that DIR does not hold yet; rows to ``DIR/outcomes/``.

    ``workers``: LocalCluster size (default: the machine's cores); ``scheduler``: the address of a
    running Dask scheduler instead. ``window``: flights submitted ahead of the results (default
    4 per worker thread). ``on_batch(rows_written_so_far)`` is called after every batch written.
    ``flight``: the function a worker calls with each :class:`FlightTask` (top level, importable
    on the workers; :func:`fly_task` flies it).
    """
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers or workers < 1):
        raise CampaignError(f"--workers = {workers!r} is out of range: an integer >= 1")
    if int(retries) != retries or retries < 0:
        raise CampaignError(f"retries = {retries!r} is out of range: an integer >= 0")
    d = Path(out_dir)
    done, lock = prepare_dir(campaign, d, resume_only)
    try:
        return _fly(campaign, d, done, workers, scheduler, retries, show_progress, window, on_batch, flight)
    finally:
        os.close(lock)


def _fly(campaign: Campaign, d: Path, done: set, workers, scheduler, retries, show_progress, window, on_batch,
         flight) -> CampaignRun:
    from tqdm import tqdm

    todo = [k for k in campaign.keys() if k not in done]
    total = campaign.flights * len(campaign.scenarios) * len(campaign.controllers)
    run = CampaignRun(out_dir=d, total=total, already=total - len(todo))
    run_id = f"{int(time.time() * 1000):x}-{os.getpid()}"
    if not todo:
        _compact(d, f"rows-{run_id}.parquet")
        return run
    t0 = time.perf_counter()
    schema = row_schema(campaign)
    pending = iter(todo)
    tasks: dict[str, tuple[tuple, FlightTask]] = {}
    rows: list[dict] = []
    seq = 0
    bar = tqdm(total=total, initial=run.already, desc=campaign.name, unit="flight", disable=not show_progress,
               smoothing=0.05)

    def flush() -> None:
        """Append the finished rows as one batch file."""
        nonlocal seq
        if rows:
            _write_batch(d, rows, schema, f"part-{run_id}-{seq:06d}.parquet")
            seq += 1
            run.flown += len(rows)
            run.errors += sum(r["status"] == "error" for r in rows)
            run.passed += sum(bool(r["all_limits_pass"]) for r in rows)
            bar.set_postfix_str(f"inside every limit {run.passed}/{run.flown}, errors {run.errors}", refresh=False)
            bar.update(len(rows))
            rows.clear()
            if on_batch is not None:
                on_batch(run.flown)

    def submit_next(client, n: int) -> list:
        futs = []
        for key in pending:
            try:
                task = campaign.task(*key)
            except ValueError as exc:  # the draws make an invalid scenario: a row, not a stop
                rows.append(error_row(None, key, campaign, f"invalid dispersed scenario: {str(exc).split(' --set: ', 1)[-1]}"))
                continue
            fut = client.submit(flight, task, key=f"flight-{campaign.name}-{key[0]}-{key[1]}-{key[2]}-{run_id}",
                                retries=retries, pure=False)
            tasks[fut.key] = (key, task)
            futs.append(fut)
            if len(futs) >= n:
                break
        return futs

    client = cluster = None
    try:
        from distributed import as_completed

        client, cluster = _cluster(workers or os.cpu_count() or 1, scheduler)
        if scheduler:
            _check_worker_versions(client)
        run.workers = sum(w.get("nthreads", 1) for w in client.scheduler_info(n_workers=-1)["workers"].values()) or 1
        ac = as_completed(submit_next(client, window or 4 * run.workers), with_results=False)
        flush()  # rows of flights whose draws were invalid
        while not ac.is_empty():
            batch = ac.next_batch(block=True)
            for fut in batch:
                key, task = tasks.pop(fut.key)
                try:
                    rows.append(fut.result())
                except Exception as exc:  # the flight raised (after its retries), or its worker died
                    rows.append(error_row(task, key, campaign, _message(exc)))
                fut.release()
            more = submit_next(client, len(batch))
            if more:
                ac.update(more)
            flush()
        _compact(d, f"rows-{run_id}.parquet")
    except KeyboardInterrupt:  # keep what has finished; the same command flies the rest
        run.interrupted = True
        flush()
    finally:
        bar.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    run.wall_s = time.perf_counter() - t0
    return run
