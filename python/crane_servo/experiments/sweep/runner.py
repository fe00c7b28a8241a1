"""Running a sweep: chunks of scenarios as tasks, on Dask or in this process, resumable.

A chunk ``[start, stop)`` of scenario indices is one task (:func:`run_chunk`): it rebuilds
the samples from the spec alone, runs the chunk in the compiled batch kernel
(:func:`crane_servo.sim.batch.run_batch`) and returns one row per scenario (parameters,
worst-over-trips metrics, the acceptance criteria, a score). :func:`run_sweep` hands the
chunks that are not on disk yet to a Dask ``LocalCluster`` (processes on the loopback, one per
core by default), to an existing cluster given its scheduler address, or runs them here
(``workers=0``), and writes each finished chunk at once as ``parts/chunk-START-STOP.parquet``
(atomically), so an interrupted sweep keeps what it finished and re-running resumes. The
folder's ``sweep.json`` ties it to one spec (its digest) and chunk size.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from dataclasses import fields
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from ...design.gains import Gains, design
from ...errors import ConfigError
from ..acceptance import PAPER_CRITERIA, check_trips, criteria_for
from ..metrics import TripMetrics
from .sampling import sample_table, scenario_for
from .spec import SweepSpec, parse_spec

__all__ = ["METRICS", "SWEEP_CLUSTER_CONFIG", "SweepRun", "chunk_bounds", "local_cluster",
           "run_chunk", "run_sweep", "read_results"]

#: The per-scenario metrics: the worst (largest) value over the trips of each trip figure.
METRICS = tuple(f.name for f in fields(TripMetrics) if f.name != "trip")


@lru_cache(maxsize=4)
def _gains() -> Gains:
    return design()


@lru_cache(maxsize=4)
def _samples(text: str) -> tuple[SweepSpec, dict[str, np.ndarray]]:
    spec = parse_spec(json.loads(text))
    return spec, sample_table(spec)


def chunk_bounds(samples: int, chunk: int) -> list[tuple[int, int]]:
    """The ``[start, stop)`` index ranges of a sweep's tasks."""
    return [(s, min(s + chunk, samples)) for s in range(0, samples, chunk)]


def run_chunk(spec_text: str, start: int, stop: int) -> dict[str, list[Any]]:
    """Run scenarios ``start..stop-1`` of the spec (canonical JSON) and return their rows.

    Returns
    -------
    dict of str to list
        Columns: ``index``, the parameters, ``status``, ``faults``, :data:`METRICS`,
        ``pass_<criterion>`` (None where a criterion does not apply), ``pass_all``,
        ``score`` (the largest worst-value / limit over the applicable criteria: > 1 fails),
        ``seconds`` (this chunk's wall time, the same on every row of it).
    """
    from ...sim.batch import run_batch

    t0 = time.perf_counter()
    spec, table = _samples(spec_text)
    gains = _gains()
    indices = range(start, stop)
    values = [{k: v[i] for k, v in table.items()} for i in indices]
    scenarios = [scenario_for(spec, gains, i, v) for i, v in zip(indices, values)]
    results = run_batch(gains, scenarios)
    cols: dict[str, list[Any]] = {"index": list(indices)}
    for name in spec.parameters:
        cols[name] = [v[name].item() if isinstance(v[name], np.generic) else v[name]
                      for v in values]
    for key in ("status", "faults", *METRICS, *(f"pass_{c.name}" for c in PAPER_CRITERIA),
                "pass_all", "score"):
        cols[key] = []
    for scenario, res in zip(scenarios, results):
        swing = scenario.k_theta is None or scenario.k_theta > 0
        cols["status"].append(res.status)
        cols["faults"].append(res.faults)
        ok = res.status == "done" and len(res.trips) > 0
        for m in METRICS:
            cols[m].append(max(getattr(t, m) for t in res.trips) if ok else float("nan"))
        theta0 = math.degrees(abs(scenario.initial_swing[0]))
        checked = {r.criterion.name: r for r in check_trips(
            res.trips, criteria_for(swing), initial_swing_deg=theta0)} if ok else {}
        for c in PAPER_CRITERIA:
            applies = swing or c.name != "swing"
            cols[f"pass_{c.name}"].append(
                (checked[c.name].ok if ok else False) if applies else None)
        cols["pass_all"].append(ok and res.faults == 0 and all(r.ok for r in checked.values()))
        cols["score"].append(max(r.worst / r.criterion.limit for r in checked.values())
                             if ok else float("inf"))
    cols["seconds"] = [time.perf_counter() - t0] * len(cols["index"])
    return cols


class SweepRun:
    """What :func:`run_sweep` did: chunks computed now / found on disk, wall time, the rows."""

    def __init__(self, computed: int, reused: int, total: int, seconds: float,
                 complete: bool) -> None:
        self.computed, self.reused, self.total = computed, reused, total
        self.seconds, self.complete = seconds, complete


def _part_name(start: int, stop: int) -> str:
    return f"chunk-{start:09d}-{stop:09d}.parquet"


def _write_part(parts: Path, start: int, stop: int, cols: dict[str, list[Any]]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    def typed(name: str, values: list[Any]) -> Any:
        if name.startswith("pass_") or (values and isinstance(values[0], bool)):
            return pa.array(values, type=pa.bool_())  # an all-None swing column stays bool
        if name in ("index", "faults"):
            return pa.array(values, type=pa.int64())
        if name == "status":
            return pa.array(values, type=pa.string())
        return pa.array([float(v) for v in values], type=pa.float64())

    tmp = parts / f".{_part_name(start, stop)}.{os.getpid()}.tmp"
    pq.write_table(pa.table({k: typed(k, v) for k, v in cols.items()}), tmp)
    os.replace(tmp, parts / _part_name(start, stop))  # a chunk is on disk whole or not at all


def _manifest(out: Path, spec: SweepSpec) -> None:
    path = out / "sweep.json"
    want = {"digest": spec.digest, "samples": spec.samples, "chunk": spec.chunk,
            "spec": json.loads(spec.text)}
    if path.exists():
        try:
            have = json.loads(path.read_text())
        except (OSError, ValueError):
            have = {}
        if have.get("digest") != spec.digest:
            raise ConfigError(f"{out} holds another sweep (a different spec or sample count); "
                              f"give a new --out folder or remove it")
        return
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(want, indent=2) + "\n")


def read_results(out: str | Path) -> Any:
    """All chunks on disk of a sweep folder as one ``pyarrow.Table`` sorted by ``index``."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    parts = sorted((Path(out) / "parts").glob("chunk-*.parquet"))
    if not parts:
        raise ConfigError(f"{out}: no finished chunks")
    table = pa.concat_tables([pq.read_table(p) for p in parts])
    return table.sort_by("index")


def run_sweep(spec: SweepSpec, out: str | Path, workers: int | None = None,
              scheduler: str | None = None, progress: Callable[[int, int], None] | None = None,
              max_chunks: int | None = None) -> SweepRun:
    """Run every chunk of ``spec`` not yet in ``out/parts``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out : path
        The sweep folder (created; ``sweep.json`` and ``parts/``).
    workers : int, optional
        ``LocalCluster`` worker processes (default: one per core); 0 runs in this process.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``) to use instead.
    progress : callable, optional
        ``progress(chunks_done, chunks_total)`` after each chunk.
    max_chunks : int, optional
        Stop after computing this many chunks (an interrupted sweep, for tests).

    Raises
    ------
    ConfigError
        If ``out`` holds another sweep, or on bad ``workers``.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out} exists and is not a folder")
    if workers is not None and (isinstance(workers, bool) or workers < 0):
        raise ConfigError(f"--workers must be >= 0, got {workers}")
    created = not out.exists()
    _manifest(out, spec)
    parts = out / "parts"
    parts.mkdir(exist_ok=True)
    try:
        return _run_chunks(spec, parts, workers, scheduler, progress, max_chunks)
    except BaseException:
        # a sweep that failed before finishing any chunk leaves nothing behind; one that
        # finished some keeps them (re-running resumes)
        if created and not any(parts.glob("chunk-*.parquet")):
            shutil.rmtree(out, ignore_errors=True)
        raise


def _run_chunks(spec: SweepSpec, parts: Path, workers: int | None, scheduler: str | None,
                progress: Callable[[int, int], None] | None,
                max_chunks: int | None) -> SweepRun:
    bounds = chunk_bounds(spec.samples, spec.chunk)
    todo = [b for b in bounds if not (parts / _part_name(*b)).exists()]
    reused = len(bounds) - len(todo)
    if max_chunks is not None:
        todo = todo[:max_chunks]
    t0 = time.perf_counter()
    done = reused
    if progress is not None:
        progress(done, len(bounds))
    if todo and workers == 0 and scheduler is None:
        for b in todo:
            _write_part(parts, *b, run_chunk(spec.text, *b))
            done += 1
            if progress is not None:
                progress(done, len(bounds))
    elif todo:
        for b, cols in _on_dask(spec.text, todo, workers, scheduler):
            _write_part(parts, *b, cols)
            done += 1
            if progress is not None:
                progress(done, len(bounds))
    complete = all((parts / _part_name(*b)).exists() for b in bounds)
    return SweepRun(len(todo), reused, len(bounds), time.perf_counter() - t0, complete)


#: The Dask settings of the sweeps' ``LocalCluster``. A task is one long C call, so whatever the
#: cluster's servers do meanwhile only takes CPU from it: an idle 2-worker cluster with Dask's
#: defaults keeps 6-10 % of this 2-core machine busy, with these 1-2 %.
SWEEP_CLUSTER_CONFIG = {
    # the statistical profiler: a stack sample of every thread 100 times a second (under the
    # interpreter lock); of a task that is one C call it has nothing to tell
    "distributed.worker.profile.enabled": False,
    # the dashboard's CPU, memory and network figures, twice a second in every server
    "distributed.admin.system-monitor.interval": "5s",
    # the watchdog of blocked event loops, 50 times a second in every server
    "distributed.admin.tick.interval": "500ms",
    # the memory limits' check, 10 times a second (a chunk of 1,000 scenarios holds ~5 MB)
    "distributed.worker.memory.monitor-interval": "1s",
}


def local_cluster(workers: int | None) -> Any:
    """A ``LocalCluster`` of worker processes on the loopback, one thread each, with
    :data:`SWEEP_CLUSTER_CONFIG` (the nannies hand the workers the configuration they were
    created with)."""
    import dask
    from distributed import LocalCluster

    n = workers or os.cpu_count() or 1
    with dask.config.set(SWEEP_CLUSTER_CONFIG):
        # the scheduler's HTTP routes on a free loopback port (None still binds :8787)
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                            host="127.0.0.1", dashboard_address="127.0.0.1:0")


def _on_dask(text: str, todo: Sequence[tuple[int, int]], workers: int | None,
             scheduler: str | None) -> Any:
    from distributed import Client, as_completed

    cluster = None if scheduler else local_cluster(workers)
    try:
        with Client(scheduler or cluster, timeout="20s") as client:
            futures = {client.submit(run_chunk, text, a, b, pure=False): (a, b)
                       for a, b in todo}
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
    except OSError as exc:
        raise ConfigError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
    finally:
        if cluster is not None:
            cluster.close()
