"""The products of a finished sweep, written all at once (experiments.report.staged_folder):
``results.parquet`` (every scenario's parameters and metrics), ``summary.json`` /
``summary.md``, ``figures/`` and ``worst/`` (the full traces of the worst scenarios, re-run
singly through the readable reference path, run_scenario, and checked against the batch)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from ...errors import CraneServoError
from ..paper import run_scenario
from ..report import staged_folder
from .figures import write_figures
from .runner import METRICS, _gains, _samples, read_results
from .sampling import scenario_for
from .spec import SweepSpec
from .summary import summarize, summary_markdown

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
    import pyarrow.parquet as pq

    table = read_results(out)
    cols = table.to_pydict()
    summary = summarize(cols, list(spec.parameters), worst)
    if extra:
        summary["run"] = extra
    gains = _gains()
    _, samples = _samples(spec.text)
    with staged_folder(out) as stage:
        pq.write_table(table, stage / "results.parquet")
        write_figures(cols, summary, stage / "figures")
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
            row = cols["index"].index(i)
            same = all(figures[m] == cols[m][row] for m in METRICS)
            if not same:
                raise CraneServoError(f"scenario {i}: the single re-run does not reproduce "
                                      f"the batch's figures")
            w["rerun"] = "identical"
            (folder / "metrics.json").write_text(json.dumps(
                {"index": i, "parameters": w["parameters"], **run.metrics_dict()},
                indent=2) + "\n")
        (stage / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        (stage / "summary.md").write_text(summary_markdown(summary, spec.name))
        # Everything is written: drop the previous report's folders, which staged_folder
        # cannot replace (a folder moves only onto an empty one). parts/ stays.
        for name in ("figures", "worst"):
            shutil.rmtree(Path(out) / name, ignore_errors=True)
    return summary
