"""Running a sweep: chunks of scenarios as tasks, on Dask or in this process, resumable.

A chunk ``[start, stop)`` of scenario indices is one task (:func:`run_chunk`): it rebuilds
the samples from the spec alone, runs the chunk in the compiled batch kernel
(:func:`crane_servo.experiments.batch.run_batch`) and returns one row per scenario (parameters,
worst-over-trips metrics, the acceptance criteria, a score). :func:`run_sweep` hands the
chunks that are not on disk yet to a Dask ``LocalCluster`` (processes on the loopback, one per
core by default, TLS), to an existing cluster given its scheduler address (:mod:`.cluster`),
or runs them here (``workers=0``), and writes each finished chunk at once as
``parts/chunk-START-STOP.parquet`` (atomically), so an interrupted sweep keeps what it
finished and re-running resumes. The folder's ``sweep.json`` ties it to one spec (its digest)
and chunk size.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import time
from dataclasses import fields
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ...design.gains import Gains, design
from ...errors import ConfigError
from ..acceptance import PAPER_CRITERIA, check_trips, criteria_for
from ..metrics import TripMetrics
from .cluster import WORKER_WAIT_S, ClusterLost, on_dask
from .cluster import SWEEP_CLUSTER_CONFIG, local_cluster  # noqa: F401  (their former home)
from .sampling import sample_table, scenario_for
from .spec import SweepSpec, parse_spec

__all__ = ["METRICS", "SWEEP_CLUSTER_CONFIG", "SweepRun", "chunk_bounds", "local_cluster",
           "run_chunk", "run_sweep", "read_results", "write_results"]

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
    from ..batch import run_batch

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


def write_results(out: str | Path, dest: str | Path) -> None:
    """Write every chunk of a sweep folder into one Parquet file ``dest``, in index order, one
    chunk in memory at a time (the parts' names sort by their first index)."""
    import pyarrow.parquet as pq

    parts = sorted((Path(out) / "parts").glob("chunk-*.parquet"))
    if not parts:
        raise ConfigError(f"{out}: no finished chunks")
    with pq.ParquetWriter(dest, pq.read_schema(parts[0])) as writer:
        for part in parts:
            writer.write_table(pq.read_table(part))


def run_sweep(spec: SweepSpec, out: str | Path, workers: int | None = None,
              scheduler: str | None = None, progress: Callable[[int, int], None] | None = None,
              max_chunks: int | None = None, security: Any = None,
              worker_wait: float = WORKER_WAIT_S) -> SweepRun:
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
    security : distributed.Security, optional
        The client's TLS credentials for ``scheduler`` (default: Dask's configuration).
    worker_wait : float
        Seconds to wait for a Dask worker, at the start or after the last one left.

    Raises
    ------
    ConfigError
        If ``out`` holds another sweep, or on bad ``workers``.
    ClusterError
        If the cluster is unreachable, refused (a worker without this crane_servo) or lost
        (the message then says how many chunks are kept and how to resume).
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
        return _run_chunks(spec, parts, workers, scheduler, progress, max_chunks, security,
                           worker_wait)
    except BaseException:
        # a sweep that failed before finishing any chunk leaves nothing behind; one that
        # finished some keeps them (re-running resumes)
        if created and not any(parts.glob("chunk-*.parquet")):
            shutil.rmtree(out, ignore_errors=True)
        raise


def _run_chunks(spec: SweepSpec, parts: Path, workers: int | None, scheduler: str | None,
                progress: Callable[[int, int], None] | None,
                max_chunks: int | None, security: Any, worker_wait: float) -> SweepRun:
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
        try:
            with contextlib.closing(on_dask(run_chunk, spec.text, todo, workers, scheduler,
                                            security, worker_wait)) as finished:
                for b, cols in finished:
                    _write_part(parts, *b, cols)
                    done += 1
                    if progress is not None:
                        progress(done, len(bounds))
        except ClusterLost as exc:
            raise ClusterLost(f"{exc}; {done} of {len(bounds)} chunks are kept in {parts}: run "
                              f"the same command again to resume") from None
    complete = all((parts / _part_name(*b)).exists() for b in bounds)
    return SweepRun(len(todo), reused, len(bounds), time.perf_counter() - t0, complete)
