"""The summary of a sweep: pass rates, metric quantiles, the worst scenarios, what drives them.

Pass rate of a criterion: over the scenarios it applies to (``swing`` only with swing
control on). Sensitivity: Spearman's rank correlation with the scenario's score (largest
worst-value / limit; > 1 fails) of each parameter's value, and of its distance from the
middle of its samples (a mismatch that hurts both ways, such as friction +-30 % against the
controller's nominal value, correlates with the distance, not the value); the stronger of the
two ranks the parameter, with the failure rate in the lower and upper half of that form.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..acceptance import PAPER_CRITERIA
from .runner import METRICS

__all__ = ["summarize", "summary_markdown", "QUANTILES"]

#: Quantiles of each metric in the summary.
QUANTILES = (0.0, 0.05, 0.5, 0.95, 0.99, 1.0)


def _numeric(values: list[Any]) -> np.ndarray:
    return np.array([float(v) for v in values], dtype=float)


def summarize(cols: dict[str, list[Any]], parameters: list[str], worst: int = 5) -> dict[str, Any]:
    """Summarize a sweep's rows (the columns of :func:`~.runner.run_chunk`, all chunks).

    Returns
    -------
    dict
        ``scenarios``, ``pass_rates`` (criterion -> {rate, passed, of}), ``quantiles``
        (metric -> {q: value}), ``worst`` (the ``worst`` highest scores: index, score,
        failed criteria, parameters), ``sensitivity`` (ranked list), ``drivers`` (criterion
        -> the two parameters most correlated with its worst value / limit), ``status``
        counts.
    """
    from scipy.stats import spearmanr

    n = len(cols["index"])
    rates: dict[str, Any] = {}
    for name in [c.name for c in PAPER_CRITERIA] + ["all"]:
        flags = [v for v in cols[f"pass_{name}"] if v is not None]
        rates[name] = {"rate": (sum(flags) / len(flags)) if flags else None,
                       "passed": int(sum(flags)), "of": len(flags)}
    quantiles = {}
    for m in METRICS:
        v = _numeric(cols[m])
        v = v[np.isfinite(v)]
        quantiles[m] = {str(q): (float(np.quantile(v, q)) if v.size else None)
                        for q in QUANTILES}
    score = _numeric(cols["score"])
    order = np.argsort(-np.where(np.isfinite(score), score, np.inf), kind="stable")
    worst_rows = []
    for i in order[:worst]:
        failed = [c.name for c in PAPER_CRITERIA if cols[f"pass_{c.name}"][i] is False]
        if cols["faults"][i]:
            failed.append(f"controller fault (bits {cols['faults'][i]})")
        worst_rows.append({"index": int(cols["index"][i]), "score": float(score[i]),
                           "status": cols["status"][i], "failed": failed,
                           "parameters": {p: _plain(cols[p][i]) for p in parameters}})
    fails = ~np.array(cols["pass_all"], dtype=bool)
    capped = np.where(np.isfinite(score), score, np.nanmax(score[np.isfinite(score)],
                                                           initial=1.0) * 10)
    def rho_of(x: np.ndarray) -> float:
        if n < 3 or np.ptp(x) == 0:
            return 0.0
        rho = float(spearmanr(x, capped).statistic)
        return 0.0 if math.isnan(rho) else rho

    sens = []
    for p in parameters:
        x = _numeric(cols[p])
        distance = np.abs(x - np.median(x))
        by_value, by_distance = rho_of(x), rho_of(distance)
        form, z = ("value", x) if abs(by_value) >= abs(by_distance) else ("distance", distance)
        mid = np.median(z)
        low, high = z <= mid, z > mid
        sens.append({"parameter": p, "spearman_rho": by_value if form == "value" else by_distance,
                     "form": form, "rho_value": by_value, "rho_distance": by_distance,
                     "fail_rate_low_half": float(fails[low].mean()) if low.any() else None,
                     "fail_rate_high_half": float(fails[high].mean()) if high.any() else None})
    sens.sort(key=lambda s: -abs(s["spearman_rho"]))
    # which parameter drives each criterion's failures: the strongest rank correlation with
    # that criterion's worst value / limit (value or distance from the middle)
    drivers: dict[str, list[dict[str, Any]]] = {}
    for c in PAPER_CRITERIA:
        applies = np.array([v is not None for v in cols[f"pass_{c.name}"]])
        ratio = np.max([_numeric(cols[m]) for m in c.metrics], axis=0) / c.limit
        keep = applies & np.isfinite(ratio)
        if keep.sum() < 3 or np.ptp(ratio[keep]) == 0:
            continue
        ranked = []
        for p in parameters:
            x = _numeric(cols[p])[keep]
            d = np.abs(x - np.median(x))
            options = [(0.0 if np.ptp(z) == 0 else float(spearmanr(z, ratio[keep]).statistic),
                        form) for z, form in ((x, "value"), (d, "distance"))]
            rho, form = max(options, key=lambda o: abs(0.0 if math.isnan(o[0]) else o[0]))
            ranked.append({"parameter": p, "spearman_rho": 0.0 if math.isnan(rho) else rho,
                           "form": form})
        ranked.sort(key=lambda r: -abs(r["spearman_rho"]))
        drivers[c.name] = ranked[:2]
    status: dict[str, int] = {}
    for s in cols["status"]:
        status[s] = status.get(s, 0) + 1
    return {"scenarios": n, "pass_rates": rates, "quantiles": quantiles, "worst": worst_rows,
            "sensitivity": sens, "drivers": drivers, "status": status}


def _plain(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


def summary_markdown(summary: dict[str, Any], title: str) -> str:
    """The summary as a short Markdown report (the tables the README quotes)."""
    lines = [f"# Sweep {title}: {summary['scenarios']} scenarios", "",
             "| criterion | pass rate | passed / of |", "|---|---|---|"]
    for name, r in summary["pass_rates"].items():
        rate = "n/a" if r["rate"] is None else f"{100 * r['rate']:.1f} %"
        lines.append(f"| {name} | {rate} | {r['passed']} / {r['of']} |")
    lines += ["", "| metric | 5 % | median | 95 % | 99 % | max |", "|---|---|---|---|---|---|"]
    for m, q in summary["quantiles"].items():
        cells = ["n/a" if q[str(k)] is None else f"{q[str(k)]:.4g}"
                 for k in (0.05, 0.5, 0.95, 0.99, 1.0)]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    lines += ["", "Worst scenarios (score = largest worst / limit; > 1 fails):", "",
              "| index | score | failed | parameters |", "|---|---|---|---|"]
    for w in summary["worst"]:
        params = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                           for k, v in w["parameters"].items())
        lines.append(f"| {w['index']} | {w['score']:.3g} | {', '.join(w['failed']) or '-'} | "
                     f"{params} |")
    lines += ["", "Sensitivity (Spearman rho with the score of the parameter's value or of its "
              "distance from the middle, whichever is stronger; failure rate in the lower / "
              "upper half of that):", "",
              "| parameter | rho | of | fail low half | fail high half |",
              "|---|---|---|---|---|"]
    for s in summary["sensitivity"]:
        lo, hi = s["fail_rate_low_half"], s["fail_rate_high_half"]
        lines.append(f"| {s['parameter']} | {s['spearman_rho']:+.3f} | {s['form']} | "
                     f"{'n/a' if lo is None else f'{100 * lo:.1f} %'} | "
                     f"{'n/a' if hi is None else f'{100 * hi:.1f} %'} |")
    lines += ["", "What drives each criterion (Spearman rho with its worst value / limit):", "",
              "| criterion | first | second |", "|---|---|---|"]
    for name, ranked in summary.get("drivers", {}).items():
        cells = [f"{r['parameter']}{' (distance)' if r['form'] == 'distance' else ''} "
                 f"{r['spearman_rho']:+.2f}" for r in ranked]
        lines.append(f"| {name} | " + " | ".join(cells + [""] * (2 - len(cells))) + " |")
    return "\n".join(lines) + "\n"
