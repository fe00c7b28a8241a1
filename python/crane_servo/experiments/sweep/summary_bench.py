"""Time and peak memory of a sweep's summary (``crane-servo sweep-bench --summary-rows``), on
synthetic results files with :func:`~.runner.run_chunk`'s columns, written a block at a time
(a million rows need no million-row buffers to make)."""

from __future__ import annotations

import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ..acceptance import PAPER_CRITERIA
from .runner import METRICS

__all__ = ["PARAMETERS", "bench_summary", "synthetic_results"]

#: The parameters of the synthetic rows: those of sweeps/default.toml.
PARAMETERS = ("mass_kg", "rope_final_m", "travel_friction_scale", "hoist_friction_scale",
              "travel_inertia_scale", "noise_counts", "theta0_deg", "swing_control")

_LIMITS = {m: c.limit for c in PAPER_CRITERIA for m in c.metrics}


def _block(rng: np.random.Generator, start: int, n: int) -> Any:
    """Rows ``start..start+n-1``: parameters in the default spec's ranges, metrics that grow
    with the load mass (so the sensitivity has something to find), 1 % of runs not done."""
    import pyarrow as pa

    cols: dict[str, Any] = {"index": np.arange(start, start + n, dtype=np.int64)}
    for p in PARAMETERS:
        cols[p] = rng.random(n) < 0.5 if p == "swing_control" else rng.uniform(0.5, 1.5, n)
    done = rng.random(n) >= 0.01
    cols["status"] = np.where(done, "done", "plant_error")
    cols["faults"] = np.where(rng.random(n) < 0.005, 4, 0).astype(np.int64)
    for m in METRICS:
        v = 0.5 * _LIMITS.get(m, 1.0) * cols["mass_kg"] * rng.lognormal(0.0, 0.4, n)
        cols[m] = np.where(done, v, np.nan)
    ratios = []
    for c in PAPER_CRITERIA:
        ratio = np.max([cols[m] for m in c.metrics], axis=0) / c.limit
        applies = cols["swing_control"] if c.name == "swing" else np.ones(n, bool)
        cols[f"pass_{c.name}"] = pa.array(done & (ratio <= 1), mask=~applies)
        ratios.append(np.where(applies, ratio, 0.0))
    cols["pass_all"] = done & (cols["faults"] == 0) & (np.max(ratios, axis=0) <= 1)
    cols["score"] = np.where(done, np.max(ratios, axis=0), np.inf)
    cols["seconds"] = np.full(n, 0.5)
    return pa.table(cols)


def synthetic_results(path: str | Path, rows: int, seed: int = 0, block: int = 100_000) -> None:
    """Write ``rows`` synthetic results (the columns of :func:`~.runner.run_chunk`) to the
    Parquet file ``path``, ``block`` rows at a time."""
    import pyarrow.parquet as pq

    rng = np.random.default_rng(seed)
    writer = None
    try:
        for start in range(0, rows, block):
            table = _block(rng, start, min(block, rows - start))
            writer = writer or pq.ParquetWriter(path, table.schema)
            writer.write_table(table)
    finally:
        if writer is not None:
            writer.close()


def _peak_rss_mb() -> float:
    """This process's peak resident memory (Linux ``VmHWM``: unlike ``ru_maxrss``, it does not
    carry the parent's peak over the spawn's exec)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return float(line.split()[1]) / 1024.0
    raise OSError("/proc/self/status: no VmHWM")


def _measure(path: str) -> tuple[float, float, float]:
    """In a fresh process: the summary's seconds, peak RSS growth and peak RSS [MB]."""
    import pyarrow.compute  # noqa: F401  (the imports are the process's, not the summary's)
    import pyarrow.parquet  # noqa: F401
    from scipy.stats import spearmanr

    from .summary import summarize

    spearmanr([1.0, 2.0, 3.0], [1.0, 3.0, 2.0])
    base = _peak_rss_mb()
    t0 = time.perf_counter()
    summarize(path, list(PARAMETERS))
    seconds = time.perf_counter() - t0
    peak = _peak_rss_mb()
    return seconds, peak - base, peak


def bench_summary(rows: Sequence[int], print_line: Callable[[str], None] = print,
                  folder: str | Path | None = None) -> dict[str, Any]:
    """Measure and print the summary's time and peak memory at each number of ``rows``.

    Parameters
    ----------
    rows : sequence of int
        Numbers of synthetic scenarios.
    print_line : callable
        Where the lines go.
    folder : path, optional
        Where the synthetic files go (default: a temporary folder, removed after).

    Returns
    -------
    dict
        ``summary_<rows>``: {``seconds``, ``peak_growth_mb``, ``peak_rss_mb``} for each.
    """
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        for n in rows:
            path = Path(tmp) / f"results-{n}.parquet"
            synthetic_results(path, n)
            # a fresh process for each: its peak RSS is this summary's alone
            with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
                seconds, growth, peak = pool.submit(_measure, str(path)).result()
            path.unlink()
            out[f"summary_{n}"] = {"seconds": seconds, "peak_growth_mb": growth,
                                   "peak_rss_mb": peak}
            print_line(f"summary of {n:,} scenarios from the Parquet columns: {seconds:.2f} s, "
                       f"peak memory {growth:.0f} MB above the process's {peak - growth:.0f} MB")
    return out
