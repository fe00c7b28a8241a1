"""The products of a finished sweep, written all at once (experiments.report.staged_folder):
``results.parquet`` (every scenario's parameters and metrics), ``summary.json`` /
``summary.md``, ``figures/`` and ``worst/`` (the full traces of the worst scenarios, re-run
singly through the readable reference path, run_scenario, and checked against the batch)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import CraneServoError
from ...files.writers import summary_text
from ..paper import run_scenario
from ..report import staged_folder
from .figures import write_figures
from .runner import METRICS, _gains, _samples, write_results
from .sampling import scenario_for
from .spec import SweepSpec
from .summary import ResultColumns, summarize, summary_markdown

__all__ = ["write_report"]


def write_report(spec: SweepSpec, out: str | Path, worst: int = 5,
                 extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Assemble the chunks of ``out`` and write the sweep's products into it.

    Parameters
    ----------
    spec : SweepSpec
        The sweep (must be complete in ``out/parts``).
    out : path
        The sweep folder.
    worst : int
        How many of the worst scenarios to re-run with full traces.
    extra : dict, optional
        Added to ``summary.json`` under ``run`` (throughput, workers...).

    Returns
    -------
    dict
        The summary.

    Raises
    ------
    CraneServoError
        If a re-run of a worst scenario does not reproduce the batch's figures.
    """
    gains = _gains()
    _, samples = _samples(spec.text)
    with staged_folder(out) as stage:
        # the rows go from the parts to the file and the summary reads the file's columns:
        # never every row in memory at once
        write_results(out, stage / "results.parquet")
        summary = summarize(stage / "results.parquet", list(spec.parameters), worst)
        if extra:
            summary["run"] = extra
        cols = ResultColumns(stage / "results.parquet")
        write_figures(cols, summary, stage / "figures")
        # the worst rows' figures in the sweep, a column at a time
        rows = np.searchsorted(cols["index"], [w["index"] for w in summary["worst"]])
        swept = {m: cols.arrow(m).column(0).take(rows).to_pylist() for m in METRICS}
        for rank, w in enumerate(summary["worst"], start=1):
            i = w["index"]
            scenario = scenario_for(spec, gains, i, {k: v[i] for k, v in samples.items()})
            folder = stage / "worst" / f"{rank}-scenario-{i}"
            folder.mkdir(parents=True)
            try:
                run = run_scenario(gains, scenario)
            except CraneServoError as exc:  # e.g. the plant left its domain
                (folder / "error.txt").write_text(f"{exc}\n")
                w["rerun"] = f"error: {exc}"
                continue
            run.trace.save(folder / "trace.csv")
            figures = {m: max(getattr(t, m) for t in run.trips) for m in METRICS}
            same = all(figures[m] == swept[m][rank - 1] for m in METRICS)
            if not same:
                raise CraneServoError(f"scenario {i}: the single re-run does not reproduce "
                                      f"the batch's figures")
            w["rerun"] = "identical"
            (folder / "metrics.json").write_text(json.dumps(
                {"index": i, "parameters": w["parameters"], **run.metrics_dict()},
                indent=2) + "\n")
        (stage / "summary.json").write_text(summary_text(summary))
        (stage / "summary.md").write_text(summary_markdown(summary, spec.name))
        # Everything is written: drop the previous report's folders, which staged_folder
        # cannot replace (a folder moves only onto an empty one). parts/ stays.
        for name in ("figures", "worst"):
            shutil.rmtree(Path(out) / name, ignore_errors=True)
    return summary
