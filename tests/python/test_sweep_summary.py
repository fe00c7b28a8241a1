"""The sweep summary from the Parquet columns (issue 24, item 10): the same summary as the
computation it replaced (every row as Python lists, kept here as the reference), in memory
that does not hold the rows, and the benchmark of ``crane-servo sweep-bench --summary-rows``."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pyarrow.parquet as pq

from crane_servo.cli import main
from crane_servo.experiments.acceptance import PAPER_CRITERIA
from crane_servo.experiments.sweep.runner import METRICS
from crane_servo.experiments.sweep.summary import QUANTILES, summarize
from crane_servo.experiments.sweep.summary_bench import (PARAMETERS, bench_summary,
                                                          synthetic_results)


# ------------------------------------------------------------------ the replaced computation
# summarize() as it was before issue 24 (git history: experiments/sweep/summary.py), verbatim:
# the reference the new one must equal
def _numeric(values: list[Any]) -> np.ndarray:
    return np.array([float(v) for v in values], dtype=float)


def _old_summarize(cols: dict[str, list[Any]], parameters: list[str],
                   worst: int = 5) -> dict[str, Any]:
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


def _plain(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


# ------------------------------------------------------------------ tests
def test_the_summary_from_the_columns_equals_the_one_from_python_lists(tmp_path) -> None:
    path = tmp_path / "results.parquet"
    synthetic_results(path, 10_000, seed=3, block=3_000)  # 4 row groups, the last one short
    got = summarize(path, list(PARAMETERS), worst=7)
    want = _old_summarize(pq.read_table(path).to_pydict(), list(PARAMETERS), worst=7)
    assert json.dumps(got) == json.dumps(want)  # the same numbers, to the bit, in the same order
    # not vacuous: every part of the summary has something in it
    assert got["scenarios"] == 10_000 and len(got["worst"]) == 7
    assert 0 < got["pass_rates"]["all"]["passed"] < 10_000
    assert got["pass_rates"]["swing"]["of"] < 10_000  # only the rows with swing control
    assert got["status"]["plant_error"] > 0 and set(got["drivers"]) == {
        c.name for c in PAPER_CRITERIA}
    assert got["sensitivity"][0]["parameter"] == "mass_kg"  # the synthetic metrics grow with it


def test_the_summary_does_not_hold_the_rows(tmp_path) -> None:
    # 10^5 rows: the Python lists of the old computation grew the process by ~190 MB (1.8 KB a
    # row: 1.8 GB at 10^6); the columns the summary holds at once (~15 float64 arrays) are
    # 12 MB, the Parquet reader and the allocators' pools ~50 MB more
    figures = bench_summary([100_000], print_line=lambda line: None, folder=tmp_path)
    growth = figures["summary_100000"]["peak_growth_mb"]
    assert 0 < growth < 120, figures


def test_cli_sweep_bench_measures_the_summary(tmp_path, capsys) -> None:
    out = tmp_path / "bench.json"
    assert main(["sweep-bench", "--summary-rows", "10000", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "summary of 10,000 scenarios from the Parquet columns:" in text and " MB " in text
    assert "one process" not in text  # the summary alone, not the throughput measurements
    got = json.loads(out.read_text())["summary_10000"]
    assert got["seconds"] > 0 and got["peak_rss_mb"] > got["peak_growth_mb"] > 0
    assert main(["sweep-bench", "--summary-rows", "0"]) == 2
