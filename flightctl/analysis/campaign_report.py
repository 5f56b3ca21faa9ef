"""Statistics and report of a dispersion campaign, from its Parquet dataset alone.

``flightctl campaign-report DIR`` (and ``flightctl campaign`` when it has flown) writes
``DIR/summary.json`` and ``DIR/report.html`` (figures inline). Per (scenario, controller):

* ``flights``, ``all_limits_pass`` (landed inside every touchdown limit), ``pass_rate`` and its
  Wilson 95 % interval (``wilson95_low``, ``wilson95_high``; :func:`flightctl.analysis.stats.wilson_interval`);
  an ``error`` row counts as a flight that did not pass;
* ``statuses`` (landed, crashed, diverged, timeout, error), ``no_touchdown`` and ``limit_failures``:
  per limit, the flights that touched down outside it;
* ``percentiles`` 1/5/50/95/99 of the touchdown sink rate, KEAS, x and y (flights that touched down);
* ``drivers``: for each dispersed input, the pass rate in five equally populated bins of the input
  (one bin per value for a choice), with Wilson intervals, and ``spread`` = the best bin's rate
  minus the worst's; and a joint logistic fit of failure on every input: a numeric input
  standardised (``logistic_coef_per_sigma``: the change in log-odds of failing per standard
  deviation, the others held), a choice by one indicator per value against the value that passes
  most often (``logistic_coef_vs``). Inputs are listed by spread, largest first.
"""

from __future__ import annotations

import html
import json
import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from flightctl.analysis.campaign import CAMPAIGN_JSON, CampaignError, read_outcomes
from flightctl.analysis.stats import wilson_interval

PERCENTILES = (1, 5, 50, 95, 99)
PERCENTILE_COLUMNS = {"sink_rate_fps": "td_sink_rate_fps", "keas_kt": "td_keas_kt", "x_rwy_ft": "td_x_rwy_ft",
                      "y_rwy_ft": "td_y_rwy_ft"}
N_BINS = 5


def _rate(passed: int, n: int) -> dict[str, float | int | None]:
    lo, hi = wilson_interval(passed, n)
    return {"n": n, "pass": passed, "rate": passed / n if n else None, "wilson95_low": lo, "wilson95_high": hi}


def binned_pass_rate(values: Sequence, passed: Sequence[bool], bins: int = N_BINS) -> list[dict]:
    """Pass rate per bin of one input: equally populated bins of a numeric input (edges at its
    quantiles, the last bin closed), one bin per value of a string or boolean input."""
    ok = np.asarray(passed, dtype=bool)
    if values and all(isinstance(v, (str, bool)) or v is None for v in values):
        out = []
        for v in sorted({v for v in values if v is not None}, key=str):
            sel = np.array([x == v for x in values])
            out.append({"value": v, **_rate(int(ok[sel].sum()), int(sel.sum()))})
        return out
    x = np.array([np.nan if v is None else float(v) for v in values])
    fin = np.isfinite(x)
    if not fin.any():
        return []
    edges = np.unique(np.quantile(x[fin], np.linspace(0.0, 1.0, bins + 1)))
    if len(edges) < 2:
        return [{"low": float(edges[0]), "high": float(edges[0]), **_rate(int(ok[fin].sum()), int(fin.sum()))}]
    out = []
    for j in range(len(edges) - 1):
        lo, hi = edges[j], edges[j + 1]
        sel = fin & (x >= lo) & ((x <= hi) if j == len(edges) - 2 else (x < hi))
        out.append({"low": float(lo), "high": float(hi), **_rate(int(ok[sel].sum()), int(sel.sum()))})
    return out


def logistic_fit(X: np.ndarray, fail: np.ndarray, ridge: float = 1e-2, iterations: int = 50) -> np.ndarray | None:
    """Coefficients (intercept first) of P(fail) = 1 / (1 + exp(-(b0 + X b))) by Newton's method
    on the log-likelihood with a small ridge penalty on b (it keeps the fit finite when an input
    separates pass from fail). ``X`` is (n, k), already standardised. None if there is nothing to fit."""
    n, k = X.shape
    if n < k + 2 or fail.all() or not fail.any():
        return None
    A = np.hstack([np.ones((n, 1)), X])
    b = np.zeros(k + 1)
    pen = np.full(k + 1, ridge)
    pen[0] = 0.0
    for _ in range(iterations):
        p = 1.0 / (1.0 + np.exp(-np.clip(A @ b, -30.0, 30.0)))
        g = A.T @ (fail - p) - pen * b
        H = (A * (p * (1.0 - p))[:, None]).T @ A + np.diag(pen)
        step = np.linalg.solve(H, g)
        b = b + step
        if np.max(np.abs(step)) < 1e-10:
            break
    return b


def _fit_drivers(drivers: list[dict], values: dict[str, list], passed: list[bool]) -> None:
    """The joint logistic fit of failure on every input that varies: a numeric input standardised
    (``logistic_coef_per_sigma``), a choice as one indicator per value against the value that
    passes most often (``logistic_coef_vs``: ``{"reference": value, "coef": {value: c}}``)."""
    cols, names = [], []
    for d in drivers:
        v = values[d["input"]]
        if not d["bins"]:
            continue
        if "low" in d["bins"][0]:
            x = np.array([np.nan if a is None else float(a) for a in v])
            sd = float(np.nanstd(x))
            if sd > 0:
                cols.append((x - np.nanmean(x)) / sd)
                names.append((d, None))
        elif len(d["bins"]) > 1:
            ref = max(d["bins"], key=lambda b: (b["rate"] or 0.0, b["n"]))["value"]
            d["logistic_coef_vs"] = {"reference": ref, "coef": {}}
            for b in d["bins"]:
                if b["value"] != ref:
                    cols.append(np.array([1.0 if a == b["value"] else 0.0 for a in v]))
                    names.append((d, b["value"]))
    if not cols:
        return
    X = np.column_stack(cols)
    keep = np.isfinite(X).all(axis=1)
    coef = logistic_fit(X[keep], ~np.asarray(passed, dtype=bool)[keep])
    if coef is None:
        return
    for (d, level), c in zip(names, coef[1:]):
        if level is None:
            d["logistic_coef_per_sigma"] = float(c)
        else:
            d["logistic_coef_vs"]["coef"][level] = float(c)


def _group_summary(rows: dict[str, list], idx: np.ndarray, inputs: list[str]) -> dict[str, Any]:
    from flightctl.analysis.metrics import TOUCHDOWN_LIMITS

    col = lambda name: [rows[name][i] for i in idx]  # noqa: E731
    passed = [bool(v) for v in col("all_limits_pass")]
    statuses = col("status")
    n, n_pass = len(idx), sum(passed)
    touched = [v is not None for v in col("td_sink_rate_fps")]
    g: dict[str, Any] = {"flights": n, "all_limits_pass": n_pass}
    r = _rate(n_pass, n)
    g |= {"pass_rate": r["rate"], "wilson95_low": r["wilson95_low"], "wilson95_high": r["wilson95_high"]}
    g["statuses"] = {s: statuses.count(s) for s in sorted(set(statuses))}
    g["no_touchdown"] = n - sum(touched)
    g["limit_failures"] = {lim.key: sum(t and not bool(p) for t, p in zip(touched, col(f"pass_{lim.key}")))
                           for lim in TOUCHDOWN_LIMITS}
    g["percentiles"] = {}
    for name, c in PERCENTILE_COLUMNS.items():
        v = np.array([x for x in col(c) if x is not None], dtype=float)
        g["percentiles"][name] = ({f"p{p}": float(q) for p, q in zip(PERCENTILES, np.percentile(v, PERCENTILES))}
                                  if v.size else {f"p{p}": None for p in PERCENTILES})
    drivers = []
    for key in inputs:
        bins = binned_pass_rate(col(f"disp_{key}"), passed)
        rates = [b["rate"] for b in bins if b["n"] >= max(5, n // (4 * N_BINS))]
        spread = (max(rates) - min(rates)) if len(rates) >= 2 else None
        drivers.append({"input": key, "bins": bins, "spread": spread, "logistic_coef_per_sigma": None,
                        "logistic_coef_vs": None})
    _fit_drivers(drivers, {d["input"]: col(f"disp_{d['input']}") for d in drivers}, passed)
    drivers.sort(key=lambda d: -1.0 if d["spread"] is None else -d["spread"])
    g["drivers"] = drivers
    return g


def summarise_outcomes(table, meta: dict | None = None) -> dict[str, Any]:
    """The campaign's statistics from its outcome table (:func:`flightctl.analysis.campaign.read_outcomes`)."""
    rows = table.to_pydict()
    inputs = [c[len("disp_"):] for c in table.column_names if c.startswith("disp_")]
    keys = list(zip(rows["scenario"], rows["controller"]))
    meta = meta or {}
    planned_pairs = [(s, c) for s in meta.get("scenarios", []) for c in meta.get("controllers", [])]
    order = [k for k in planned_pairs if k in set(keys)] + sorted(set(keys) - set(planned_pairs))
    groups = []
    for sc, ctl in order:
        idx = np.array([i for i, k in enumerate(keys) if k == (sc, ctl)])
        groups.append({"scenario": sc, "controller": ctl, **_group_summary(rows, idx, inputs)})
    planned = meta.get("flights")
    return {"campaign": rows["campaign"][0] if rows["campaign"] else meta.get("name"),
            "flights": len(keys),
            "planned_flights": planned * len(order) if planned else None,
            "allocator": meta.get("allocator", "nasa"), "inputs": inputs, "dispersions": meta.get("dispersions", {}),
            "versions": sorted({f"flightctl {v}" for v in rows["flightctl_version"] if v}),
            "groups": groups}


# ----------------------------------------------------------------------------- figures


def _limits():
    from flightctl.analysis.metrics import TOUCHDOWN_LIMITS

    return {lim.key: lim for lim in TOUCHDOWN_LIMITS}


def _box(ax, xlim, ylim, label="touchdown limits"):
    from matplotlib.patches import Rectangle

    ax.add_patch(Rectangle((xlim[0], ylim[0]), xlim[1] - xlim[0], ylim[1] - ylim[0], fill=False, lw=1.5,
                           ls="--", ec="0.2", label=label))


def fig_touchdowns(table, scenario: str, controller: str):
    """x-y and sink-KEAS scatter of one pair's touchdowns against the limit box (inside every
    limit: green; outside any: red)."""
    import matplotlib.pyplot as plt

    d = table.to_pydict()
    sel = [i for i, (s, c) in enumerate(zip(d["scenario"], d["controller"])) if (s, c) == (scenario, controller)
           and d["td_sink_rate_fps"][i] is not None]
    ok = np.array([bool(d["all_limits_pass"][i]) for i in sel], dtype=bool)
    get = lambda c: np.array([d[c][i] for i in sel], dtype=float)  # noqa: E731
    lim = _limits()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, (xc, yc) in ((a, ("td_x_rwy_ft", "td_y_rwy_ft")), (b, ("td_keas_kt", "td_sink_rate_fps"))):
        x, y = get(xc), get(yc)
        ax.scatter(x[ok], y[ok], s=9, c="tab:green", alpha=0.6, label=f"inside every limit ({ok.sum()})")
        ax.scatter(x[~ok], y[~ok], s=12, c="tab:red", marker="x", alpha=0.8, label=f"outside a limit ({(~ok).sum()})")
    _box(a, (lim["x_rwy_ft"].lo, lim["x_rwy_ft"].hi), (-lim["y_rwy_ft"].hi, lim["y_rwy_ft"].hi))
    _box(b, (lim["keas_kt"].lo, lim["keas_kt"].hi), (0.0, lim["sink_rate_fps"].hi))
    a.set(xlabel="touchdown x from the threshold, ft", ylabel="touchdown y (right +), ft",
          title=f"{scenario} / {controller}: where ({len(sel)} touchdowns)")
    b.set(xlabel="touchdown KEAS, kt", ylabel="sink rate, ft/s", title="how hard and how fast")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig


def fig_drivers(group: dict, top: int = 6):
    """Pass rate against the inputs that move it most (bins with their Wilson intervals)."""
    import matplotlib.pyplot as plt

    drivers = [d for d in group["drivers"] if d["bins"]][:top]
    if not drivers:
        return None
    cols = min(3, len(drivers))
    rows = int(math.ceil(len(drivers) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.0 * cols, 3.0 * rows), squeeze=False)
    for ax in axes.flat[len(drivers):]:
        ax.set_visible(False)
    for ax, d in zip(axes.flat, drivers):
        bins = [b for b in d["bins"] if b["n"]]
        labels = [str(b["value"]) if "value" in b else f"{b['low']:.4g}\n{b['high']:.4g}" for b in bins]
        rate = np.array([b["rate"] for b in bins])
        lo = np.maximum(rate - np.array([b["wilson95_low"] for b in bins]), 0.0)  # >= 0 whatever the rounding
        hi = np.maximum(np.array([b["wilson95_high"] for b in bins]) - rate, 0.0)
        pos = np.arange(len(bins))
        ax.bar(pos, rate, color="tab:blue", alpha=0.6)
        ax.errorbar(pos, rate, yerr=[lo, hi], fmt="none", ecolor="0.2", capsize=3)
        ax.set_xticks(pos, labels, fontsize=6)
        ax.set_ylim(0.0, 1.05)
        coef = d["logistic_coef_per_sigma"]
        ax.set_title(d["input"] + ("" if coef is None else f"  (logit {coef:+.2f}/sigma)"), fontsize=8)
        ax.set_ylabel("pass rate", fontsize=8)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"{group['scenario']} / {group['controller']}: pass rate by dispersed input (95 % Wilson)", fontsize=10)
    fig.tight_layout()
    return fig


# ----------------------------------------------------------------------------- writing


def _pct(v) -> str:
    return "-" if v is None else f"{100 * v:.1f} %"


def _n(v, fmt="{:.2f}") -> str:
    return "-" if v is None else fmt.format(v)


def _coef_text(d: dict) -> str:
    if d["logistic_coef_per_sigma"] is not None:
        return f"{d['logistic_coef_per_sigma']:+.2f} per sigma"
    vs = d.get("logistic_coef_vs")
    if vs and vs["coef"]:
        return ", ".join(f"{k} {c:+.2f}" for k, c in vs["coef"].items()) + f" (against {vs['reference']})"
    return "-"


def render_html(summary: dict, figures: list[tuple[str, str, bytes]]) -> str:
    import base64

    from flightctl.analysis.report import CSS, _html_table

    e = html.escape
    title = f"flightctl campaign: {summary['campaign']}"
    planned = summary.get("planned_flights")
    out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title><style>{CSS}</style></head><body>",
           f"<h1>{e(title)}</h1>",
           f"<p class='headline'>{summary['flights']} flights"
           f"{'' if not planned else f' of {planned} planned'}, allocator {e(summary.get('allocator', 'nasa'))}; "
           f"{', '.join(e(v) for v in summary['versions'])}. "
           "A flight passes when it lands inside every touchdown limit; an error counts as a flight that did not pass.</p>"]
    head = ["scenario", "controller", "flights", "inside every limit", "rate", "Wilson 95 %", "statuses",
            "no touchdown", "limit failures (touched down)"]
    body = []
    for g in summary["groups"]:
        fails = ", ".join(f"{k} {v}" for k, v in g["limit_failures"].items() if v) or "-"
        body.append([g["scenario"], g["controller"], g["flights"], g["all_limits_pass"], _pct(g["pass_rate"]),
                     f"{_pct(g['wilson95_low'])} - {_pct(g['wilson95_high'])}",
                     ", ".join(f"{k} {v}" for k, v in g["statuses"].items()), g["no_touchdown"], fails])
    out.append(_html_table(head, body))
    out.append("<h2>Touchdown percentiles</h2>")
    head = ["scenario", "controller", "quantity"] + [f"p{p}" for p in PERCENTILES]
    body = [[g["scenario"], g["controller"], q] + [_n(v, "{:.1f}" if q != "sink_rate_fps" else "{:.2f}") for v in ps.values()]
            for g in summary["groups"] for q, ps in g["percentiles"].items()]
    out.append(_html_table(head, body))
    if summary["dispersions"]:
        out.append("<h2>Dispersions</h2>")
        out.append(_html_table(["key", "distribution"], [[k, json.dumps(v)] for k, v in summary["dispersions"].items()]))
    figs = {name: (caption, png) for name, caption, png in figures}
    for g in summary["groups"]:
        out.append(f"<h2>{e(g['scenario'])} / {e(g['controller'])}</h2>")
        for kind in ("touchdowns", "drivers"):
            item = figs.get(f"{kind}-{g['scenario']}-{g['controller']}")
            if item:
                b64 = base64.b64encode(item[1]).decode("ascii")
                out.append(f"<figure><img alt='{e(item[0])}' src='data:image/png;base64,{b64}'>"
                           f"<figcaption>{e(item[0])}</figcaption></figure>")
        head = ["input", "spread of the bins' pass rates", "logistic coefficient (log-odds of failing)", "bins: pass/n"]
        body = [[d["input"], _pct(d["spread"]), _coef_text(d),
                 "; ".join(f"{b.get('value', '')}{' ' if 'value' in b else ''}{b['pass']}/{b['n']}" for b in d["bins"])]
                for d in g["drivers"]]
        if body:
            out.append("<p>Which inputs drive the failures (largest spread first):</p>" + _html_table(head, body))
    out.append("</body></html>")
    return "\n".join(out)


def write_campaign_report(out_dir: str | os.PathLike) -> tuple[dict, dict[str, Path]]:
    """Read ``DIR/outcomes/``, write ``DIR/summary.json`` and ``DIR/report.html`` (atomically)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    from flightctl.analysis.report import _png
    from flightctl.flight.results import _atomic_write, _jsonable

    d = Path(out_dir)
    if not d.is_dir():
        raise CampaignError(f"{d}: no such campaign directory")
    table = read_outcomes(d)
    if table is None:
        raise CampaignError(f"{d}: holds no outcome rows (outcomes/*.parquet); run flightctl campaign FILE --out {d}")
    meta = {}
    if (d / CAMPAIGN_JSON).is_file():
        try:
            meta = json.loads((d / CAMPAIGN_JSON).read_text())
        except ValueError:
            meta = {}
    summary = summarise_outcomes(table, meta)
    figures = []
    for g in summary["groups"]:
        sc, ctl = g["scenario"], g["controller"]
        figures.append((f"touchdowns-{sc}-{ctl}", f"{sc} / {ctl}: touchdowns against the limit box",
                        _png(fig_touchdowns(table, sc, ctl))))
        f = fig_drivers(g)
        if f is not None:
            figures.append((f"drivers-{sc}-{ctl}", f"{sc} / {ctl}: pass rate by dispersed input", _png(f)))
    paths = {"json": d / "summary.json", "html": d / "report.html"}
    text = json.dumps(_jsonable(summary), indent=2, allow_nan=False) + "\n"
    _atomic_write(paths["json"], lambda p: Path(p).write_text(text))
    page = render_html(summary, figures)
    _atomic_write(paths["html"], lambda p: Path(p).write_text(page))
    return summary, paths
