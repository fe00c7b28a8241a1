"""The sweep's Dask cluster: a TLS-secured ``LocalCluster`` on the loopback or a running
scheduler, checked before anything is submitted (every worker runs this crane_servo version),
and the chunks' results handed back one at a time, each released once written. Every wait is
bounded: a lost scheduler, or a cluster without a worker for ``worker_wait`` seconds, ends the
sweep with one :class:`~crane_servo.errors.ClusterError` line."""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
from concurrent.futures import CancelledError
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from ... import __version__
from ...errors import ClusterError, ConfigError

__all__ = ["SWEEP_CLUSTER_CONFIG", "WORKER_WAIT_S", "ClusterLost", "check_workers",
           "local_cluster", "on_dask", "tls_security"]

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

#: How long a sweep waits for a worker, at the start or after the last one left [s].
WORKER_WAIT_S = 30.0
#: How often the client looks at the cluster while no chunk finishes [s].
_POLL_S = 1.0


class ClusterLost(ClusterError):
    """The cluster went away during a sweep (scheduler lost, no worker left): resumable."""


def tls_security(ca_file: str | None, cert: str | None, key: str | None) -> Any:
    """The client's ``distributed.Security`` for a TLS scheduler from PEM files.

    Parameters
    ----------
    ca_file, cert, key : str or None
        The certificate authority, this client's certificate and its key (``key`` may be
        omitted when the key is appended to ``cert``). All None: None (Dask's own
        configuration, ``distributed.comm.tls.*``, applies).

    Raises
    ------
    ConfigError
        If only some are given or a file cannot be read.
    """
    if ca_file is None and cert is None and key is None:
        return None
    if ca_file is None or cert is None:
        raise ConfigError("--tls-ca-file and --tls-cert go together (--tls-key unless the key "
                          "is in the --tls-cert file)")
    for flag, path in (("--tls-ca-file", ca_file), ("--tls-cert", cert), ("--tls-key", key)):
        if path is not None and not (Path(path).is_file() and os.access(path, os.R_OK)):
            raise ConfigError(f"{flag} {path}: not a readable file")
    from distributed import Security

    return Security(require_encryption=True, tls_ca_file=ca_file, tls_client_cert=cert,
                    tls_client_key=key)


def local_cluster(workers: int | None) -> Any:
    """A ``LocalCluster`` of worker processes on the loopback, one thread each, with
    :data:`SWEEP_CLUSTER_CONFIG` (the nannies hand the workers the configuration they were
    created with), talking TLS with temporary credentials that exist only in this process and
    its workers: another local process can neither join nor run code on it.

    Raises
    ------
    ConfigError
        If the ``cryptography`` package (for the temporary credentials) is missing.
    """
    import dask
    from distributed import LocalCluster, Security

    try:
        security = Security.temporary()
    except ImportError:
        raise ConfigError("the local cluster's TLS credentials need the 'cryptography' "
                          "package: pip install cryptography") from None
    n = workers or os.cpu_count() or 1
    # the workers log nothing short of critical: their tasks' errors reach the client, and a
    # stopped sweep's cancelled tasks and lost heartbeats are no news (the variable is set
    # before a worker imports distributed, which reads it)
    environ = {**dask.config.get("distributed.nanny.pre-spawn-environ"),
               "DASK_LOGGING__DISTRIBUTED": "critical"}
    with dask.config.set({**SWEEP_CLUSTER_CONFIG,
                          "distributed.nanny.pre-spawn-environ": environ}), _sigint_ignored(), \
            _environment_kept():
        # the scheduler's HTTP routes on a free loopback port (None still binds :8787)
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                            host="127.0.0.1", protocol="tls", security=security,
                            dashboard_address="127.0.0.1:0")


@contextlib.contextmanager
def _environment_kept() -> Iterator[None]:
    """This process's environment as it was: the nannies of a local cluster run in this
    process and write their workers' variables (``pre-spawn-environ``: the quiet log level,
    single-threaded BLAS) into ``os.environ``, where every process started later would
    inherit them (a worker started by the user after an in-process sweep logged nothing)."""
    saved = dict(os.environ)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


@contextlib.contextmanager
def _sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while the worker processes are spawned, which inherit that: a terminal's
    Ctrl-C reaches the whole process group, and only this process is to answer it (a worker
    would print its own KeyboardInterrupt traceback); the cluster's close stops the workers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _version_probe() -> Callable[[], str]:
    """What a worker runs to tell its crane_servo version: a lambda, which cloudpickle sends by
    value, so it unpickles on a worker that cannot import crane_servo (and says so)."""
    return lambda: __import__("crane_servo").__version__


def check_workers(client: Any, addresses: Sequence[str] | None = None) -> set[str]:
    """Refuse unless every worker (of ``addresses``, default all) imports crane_servo of this
    version; return the addresses checked.

    Raises
    ------
    ClusterError
        Naming each worker that cannot import crane_servo or has another version.
    """
    got = client.run(_version_probe(), workers=addresses, on_error="return")
    bad = [f"{addr} cannot import crane_servo ({v})" if isinstance(v, BaseException) else
           f"{addr} has crane_servo {v}" for addr, v in sorted(got.items())
           if v != __version__]
    if bad:
        raise ClusterError(f"refused: worker {'; worker '.join(bad)}; this client has "
                           f"crane_servo {__version__}: install it on every worker")
    return set(got)


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Dask's own log lines off in this process (client, and a local cluster's scheduler and
    nannies): what a sweep must tell (a lost scheduler, no worker left, a refused worker, an
    interruption) it tells in one line of its own, not in the servers' tracebacks."""
    names = ["distributed", *(n for n in logging.root.manager.loggerDict
                              if n.startswith("distributed."))]  # some have levels of their own
    levels = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for n, level in levels.items():
            logging.getLogger(n).setLevel(level)


def on_dask(task: Callable[..., Any], text: str, todo: Sequence[tuple[int, int]],
            workers: int | None, scheduler: str | None, security: Any = None,
            worker_wait: float = WORKER_WAIT_S) -> Iterator[tuple[tuple[int, int], Any]]:
    """Run ``task(text, start, stop)`` for each chunk of ``todo`` on Dask; yield each chunk's
    bounds and result as it finishes, releasing the result once the consumer took it.

    Parameters
    ----------
    task : callable
        The chunk function (:func:`~.runner.run_chunk`).
    text : str
        The spec (canonical JSON).
    todo : sequence of (int, int)
        The chunks.
    workers : int or None
        Workers of the local cluster (when ``scheduler`` is None).
    scheduler : str or None
        Address of a running scheduler.
    security : distributed.Security, optional
        The client's credentials for ``scheduler`` (default: Dask's configuration).
    worker_wait : float
        Seconds to wait for a worker, at the start or after the last one left.

    Raises
    ------
    ClusterError
        If the scheduler cannot be reached or a worker is refused (:func:`check_workers`).
    ClusterLost
        If the scheduler is lost or no worker is left for ``worker_wait`` seconds.
    """
    from distributed import Client, wait
    from distributed.scheduler import KilledWorker

    where = scheduler or "the local cluster"
    stack = contextlib.ExitStack()
    stack.enter_context(_quiet())  # closed last: the teardown is quiet too
    try:
        cluster = None if scheduler else stack.enter_context(local_cluster(workers))
        if cluster is not None:
            security = cluster.security
        try:
            client = Client(scheduler or cluster, timeout="20s",
                            **({} if security is None else {"security": security}))
        except (OSError, ValueError) as exc:  # ValueError: e.g. tls:// without credentials
            raise ClusterError(f"cannot reach the Dask scheduler {where}: "
                               f"{' '.join(str(exc).split()) or type(exc).__name__}") from None
        stack.callback(client.close)
        try:
            client.wait_for_workers(1, timeout=worker_wait)
        except TimeoutError:
            raise ClusterError(f"no Dask worker joined {where} within {worker_wait:g} s") \
                from None
        checked = check_workers(client)
        pending = {client.submit(task, text, a, b, pure=False): (a, b) for a, b in todo}
        idle_since: float | None = None
        while pending:
            try:
                done, _ = wait(list(pending), timeout=_POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            except CancelledError:  # the client cancels every future when it loses the scheduler
                raise ClusterLost(f"lost the Dask scheduler {where}") from None
            if client.status != "running" or any(f.cancelled() for f in done):
                raise ClusterLost(f"lost the Dask scheduler {where}")
            for fut in done:
                a, b = pending.pop(fut)
                try:
                    cols = fut.result()
                except KilledWorker as exc:
                    raise ClusterLost(f"chunk {a}-{b} killed every worker that ran it ({exc})") \
                        from None
                yield (a, b), cols
                fut.release()  # written: the worker may drop it
            if done:
                continue
            try:
                joined = set(client.nthreads())
                if joined - checked:
                    checked |= check_workers(client, sorted(joined - checked))
            except (OSError, CancelledError):  # the scheduler went between the two looks
                raise ClusterLost(f"lost the Dask scheduler {where}") from None
            if joined:
                idle_since = None
            elif idle_since is None:
                idle_since = time.monotonic()
            elif time.monotonic() - idle_since > worker_wait:
                raise ClusterLost(f"no Dask worker left on {where} for {worker_wait:g} s")
    finally:
        stack.close()
