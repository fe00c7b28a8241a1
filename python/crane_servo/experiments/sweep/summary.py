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
from pathlib import Path
from typing import Any

import numpy as np

from ..acceptance import PAPER_CRITERIA
from .runner import METRICS

__all__ = ["ResultColumns", "summarize", "summary_markdown", "QUANTILES"]

#: Quantiles of each metric in the summary.
QUANTILES = (0.0, 0.05, 0.5, 0.95, 0.99, 1.0)


class ResultColumns:
    """The columns of a sweep's results Parquet file, each read from the file when asked for
    and not kept: a summary of 10^6 scenarios holds a few numpy columns (8 MB each) at a time,
    never the rows as Python objects.

    Parameters
    ----------
    path : path
        A Parquet file of :func:`~.runner.run_chunk`'s columns, sorted by ``index``.
    """

    def __init__(self, path: str | Path) -> None:
        import pyarrow.parquet as pq

        self._file = pq.ParquetFile(path)
        self.rows = self._file.metadata.num_rows

    def arrow(self, *names: str) -> Any:
        """The named columns as a ``pyarrow.Table``."""
        # one thread: a reading thread pool keeps buffers of its own per thread
        return self._file.read(columns=list(names), use_threads=False)

    def __getitem__(self, name: str) -> np.ndarray:
        """A column as numpy (``float`` with NaN for the metrics, ``bool``, ``int``...)."""
        return self.arrow(name).column(0).to_numpy()

    def flags(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """A ``pass_*`` column as (applies, passed): where it has a value, and that value."""
        import pyarrow.compute as pc

        col = self.arrow(name).column(0)
        return (pc.is_valid(col).to_numpy(zero_copy_only=False),
                pc.fill_null(col, False).to_numpy(zero_copy_only=False))


def summarize(path: str | Path, parameters: list[str], worst: int = 5) -> dict[str, Any]:
    """Summarize a sweep's results file (the columns of :func:`~.runner.run_chunk`, all chunks,
    in index order) from its Parquet columns.

    Returns
    -------
    dict
        ``scenarios``, ``pass_rates`` (criterion -> {rate, passed, of}), ``quantiles``
        (metric -> {q: value}), ``worst`` (the ``worst`` highest scores: index, score,
        failed criteria, parameters), ``sensitivity`` (ranked list), ``drivers`` (criterion
        -> the two parameters most correlated with its worst value / limit), ``status``
        counts.
    """
    from scipy.stats import rankdata

    cols = ResultColumns(path)
    n = cols.rows
    rates: dict[str, Any] = {}
    for name in [c.name for c in PAPER_CRITERIA] + ["all"]:
        applies, passed = cols.flags(f"pass_{name}")
        of, ok = int(applies.sum()), int(passed.sum())
        rates[name] = {"rate": ok / of if of else None, "passed": ok, "of": of}
    quantiles = {}
    for m in METRICS:
        v = cols[m]
        v = v[np.isfinite(v)]
        quantiles[m] = {str(q): (float(np.quantile(v, q)) if v.size else None)
                        for q in QUANTILES}
    score = cols["score"]
    order = np.argsort(-np.where(np.isfinite(score), score, np.inf), kind="stable")
    worst_rows = []
    picked = {name: cols.arrow(name).column(0).take(order[:worst]).to_pylist()  # one at a time
              for name in ("index", "status", "faults",
                           *(f"pass_{c.name}" for c in PAPER_CRITERIA), *parameters)}
    for k, i in enumerate(order[:worst]):
        row = {name: values[k] for name, values in picked.items()}
        failed = [c.name for c in PAPER_CRITERIA if row[f"pass_{c.name}"] is False]
        if row["faults"]:
            failed.append(f"controller fault (bits {row['faults']})")
        worst_rows.append({"index": row["index"], "score": float(score[i]),
                           "status": row["status"], "failed": failed,
                           "parameters": {p: row[p] for p in parameters}})
    fails = ~cols["pass_all"]
    capped = np.where(np.isfinite(score), score, np.nanmax(score[np.isfinite(score)],
                                                           initial=1.0) * 10)
    del score, order
    capped_ranks = rankdata(capped)

    def rho_of(x: np.ndarray) -> float:
        return 0.0 if n < 3 or np.ptp(x) == 0 else _rho(rankdata(x), capped_ranks)

    sens = []
    for p in parameters:
        x = cols[p].astype(float)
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
    # the criteria that share the rows they apply to (all that ran; those with swing control)
    # share the parameters' ranks too: each parameter is ranked once per set of rows
    groups: dict[bytes, list[tuple[str, np.ndarray, np.ndarray]]] = {}
    for c in PAPER_CRITERIA:
        applies, _ = cols.flags(f"pass_{c.name}")
        ratio = np.max([cols[m] for m in c.metrics], axis=0) / c.limit
        keep = applies & np.isfinite(ratio)
        if keep.sum() < 3 or np.ptp(ratio[keep]) == 0:
            continue
        groups.setdefault(np.packbits(keep).tobytes(), []).append(
            (c.name, keep, rankdata(ratio[keep])))
    ranked: dict[str, list[dict[str, Any]]] = {}
    for group in groups.values():
        keep = group[0][1]
        for p in parameters:
            x = cols[p].astype(float)[keep]
            d = np.abs(x - np.median(x))
            forms = [(None if np.ptp(z) == 0 else rankdata(z), form)
                     for z, form in ((x, "value"), (d, "distance"))]
            for name, _, target in group:
                options = [(0.0 if r is None else _rho(r, target), form) for r, form in forms]
                rho, form = max(options, key=lambda o: abs(o[0]))
                ranked.setdefault(name, []).append({"parameter": p, "spearman_rho": rho,
                                                    "form": form})
    drivers: dict[str, list[dict[str, Any]]] = {}
    for c in PAPER_CRITERIA:
        if c.name in ranked:
            drivers[c.name] = sorted(ranked[c.name], key=lambda r: -abs(r["spearman_rho"]))[:2]
    counts = cols.arrow("status").column(0).value_counts().to_pylist()
    status = {c["values"]: int(c["counts"]) for c in counts}
    return {"scenarios": n, "pass_rates": rates, "quantiles": quantiles, "worst": worst_rows,
            "sensitivity": sens, "drivers": drivers, "status": status}


def _rho(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rho of two rank arrays (scipy.stats.rankdata), as scipy.stats.spearmanr
    computes it from the values (the same operations: the same bits); 0 where undefined."""
    rho = float(np.corrcoef(np.column_stack((a, b)), rowvar=False)[1, 0])
    return 0.0 if math.isnan(rho) else rho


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
