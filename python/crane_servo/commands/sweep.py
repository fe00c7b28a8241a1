"""``crane-servo sweep``: a Monte Carlo sweep of the closed loop from a spec file."""

from __future__ import annotations

import argparse
import math
import sys
import time

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..experiments.sweep.cluster import tls_security
    from ..experiments.sweep.report import write_report
    from ..experiments.sweep.runner import run_sweep
    from ..experiments.sweep.spec import load_spec

    from ..errors import ConfigError

    if args.worst < 0:
        raise ConfigError(f"--worst must be >= 0, got {args.worst}")
    if not 0 < args.worker_wait < math.inf:  # every wait bounded
        raise ConfigError(f"--worker-wait must be a number of seconds > 0, got "
                          f"{args.worker_wait}")
    security = tls_security(args.tls_ca_file, args.tls_cert, args.tls_key)
    if security is not None and not (args.scheduler or "").startswith("tls://"):
        raise ConfigError("--tls-ca-file, --tls-cert and --tls-key go with a --scheduler "
                          "tls://HOST:PORT")
    spec = load_spec(args.spec)
    if args.samples is not None:
        spec = spec.with_samples(args.samples)
    if args.chunk is not None:
        spec = spec.with_chunk(args.chunk)
    started = time.perf_counter()

    def progress(done: int, total: int) -> None:
        tty = sys.stderr.isatty()
        if not tty and done < total and done % max(1, total // 10):
            return
        width = 30
        filled = width * done // max(total, 1)
        sys.stderr.write(f"{chr(13) if tty else ''}  sweep {spec.name:<12} "
                         f"[{'#' * filled}{'.' * (width - filled)}] {done:>4}/{total} chunks  "
                         f"{time.perf_counter() - started:6.1f} s" + ("" if tty else "\n"))
        if tty and done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    where = args.scheduler or ("this process" if args.workers == 0 else
                               f"a local cluster of {args.workers or 'one per core'} workers")
    print(f"sweep {spec.name}: {spec.samples} scenarios in chunks of {spec.chunk} on {where}")
    try:
        run = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                        progress=progress, max_chunks=args.max_chunks, security=security,
                        worker_wait=args.worker_wait)
    except KeyboardInterrupt:
        print(f"\ninterrupted: the finished chunks are kept in {args.out}/parts; run the same "
              f"command again to resume", file=sys.stderr)
        return 130
    if not run.complete:
        print(f"stopped after {run.computed} chunks ({run.reused + run.computed} of {run.total}"
              f" on disk); run the same command again to resume")
        return 3
    from ..experiments.sweep.runner import _gains

    config = _gains().config  # the paper's four trips of n_final + n_correction samples
    chunk_steps = 4 * (config.n_final + config.n_correction) * spec.samples / max(run.total, 1)
    steps = chunk_steps * run.computed
    rate = steps / run.seconds if run.seconds > 0 and run.computed else None
    summary = write_report(spec, args.out, worst=args.worst, extra={
        "chunks_computed": run.computed, "chunks_reused": run.reused,
        "seconds": run.seconds, "scenario_steps_per_s": rate,
        "workers": args.workers, "scheduler": args.scheduler})
    for name, r in summary["pass_rates"].items():
        rate_text = "n/a" if r["rate"] is None else f"{100 * r['rate']:5.1f} %"
        print(f"  pass {name:<15} {rate_text}  ({r['passed']}/{r['of']})")
    top = summary["sensitivity"][0] if summary["sensitivity"] else None
    if top:
        form = "" if top["form"] == "value" else " distance from the middle"
        print(f"  most influential parameter: {top['parameter']}{form} "
              f"(Spearman rho {top['spearman_rho']:+.2f} with the score)")
    print(f"  {run.computed} chunks run, {run.reused} resumed from disk, {run.seconds:.1f} s"
          + (f", {rate / 1e6:.2f} M scenario-steps/s" if rate else ""))
    print(f"wrote {args.out}/results.parquet, summary.md, figures/, worst/")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``sweep`` to the command line."""
    p = sub.add_parser("sweep", help="Monte Carlo sweep of the closed loop over a spec's "
                       "parameter distributions (Dask; resumable; Parquet, summary, figures)")
    p.add_argument("spec", help="sweep spec (TOML; sweeps/default.toml)")
    p.add_argument("--out", required=True, help="sweep folder (re-running resumes it)")
    p.add_argument("--workers", type=int, default=None,
                   help="local cluster worker processes (default: one per core; 0: run in "
                        "this process, no Dask)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="use a running Dask cluster, e.g. tls://10.0.0.5:8786 (its TLS "
                        "credentials: the --tls-* options or Dask's distributed.comm.tls "
                        "configuration)")
    p.add_argument("--tls-ca-file", default=None, metavar="PEM",
                   help="the certificate authority of a --scheduler tls:// cluster")
    p.add_argument("--tls-cert", default=None, metavar="PEM",
                   help="this client's certificate for a --scheduler tls:// cluster")
    p.add_argument("--tls-key", default=None, metavar="PEM",
                   help="the key of --tls-cert (unless that file holds it)")
    p.add_argument("--worker-wait", type=float, default=30.0, metavar="SECONDS",
                   help="how long to wait for a Dask worker, at the start or after the last "
                        "one left, before stopping (30)")
    p.add_argument("--samples", type=int, default=None,
                   help="override the spec's number of samples (a reduced run)")
    p.add_argument("--chunk", type=int, default=None, help="override scenarios per task")
    p.add_argument("--worst", type=int, default=5,
                   help="how many of the worst scenarios to re-run with full traces (5)")
    p.add_argument("--max-chunks", type=int, default=None, help=argparse.SUPPRESS)
    p.set_defaults(func=_run)
