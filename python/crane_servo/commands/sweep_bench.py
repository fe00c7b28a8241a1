"""``crane-servo sweep-bench``: closed-loop throughput of the batch kernel, on Dask, and of the
usual per-sample loops (solve_ivp, python-control); with ``--summary-rows``, the time and peak
memory of a sweep's summary instead."""

from __future__ import annotations

import argparse
import json

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..errors import ConfigError
    from ..experiments.sweep.bench import run_bench
    from ..experiments.sweep.runner import _gains

    for name in ("scenarios", "chunk", "user_samples", "memory_scenarios"):
        if getattr(args, name) < 1:
            raise ConfigError(f"--{name.replace('_', '-')} must be >= 1")
    if args.workers < 0:
        raise ConfigError("--workers must be >= 0")
    if args.summary_rows is not None:
        try:
            rows = [int(n) for n in args.summary_rows.split(",")]
        except ValueError:
            rows = []
        if not rows or min(rows) < 1:
            raise ConfigError(f"--summary-rows takes numbers >= 1 separated by commas, got "
                              f"{args.summary_rows!r}")
        from ..experiments.sweep.summary_bench import bench_summary

        figures = bench_summary(rows)
    else:
        figures = run_bench(_gains(), scenarios=args.scenarios, chunk=args.chunk,
                            workers=args.workers, user_samples=args.user_samples,
                            memory_scenarios=args.memory_scenarios)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)
        print(f"wrote {args.json}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``sweep-bench`` to the command line."""
    p = sub.add_parser("sweep-bench", help="closed-loop scenario-steps per second: batch "
                       "kernel, Dask local cluster, Python loop, solve_ivp, python-control")
    p.add_argument("--scenarios", type=int, default=2000,
                   help="scenarios of the batch measurements (5,600 steps each)")
    p.add_argument("--chunk", type=int, default=125,
                   help="scenarios per task (rounds of them keep both workers busy)")
    p.add_argument("--workers", type=int, default=2,
                   help="workers of the local cluster (0: no Dask measurement)")
    p.add_argument("--user-samples", type=int, default=100,
                   help="samples of the per-sample solve_ivp / python-control loops")
    p.add_argument("--memory-scenarios", type=int, default=1000,
                   help="batch size of the memory measurement (scaled to 1,000)")
    p.add_argument("--summary-rows", default=None, metavar="N[,N...]",
                   help="measure instead the time and peak memory of a sweep's summary of N "
                        "synthetic scenarios (e.g. 100000,1000000)")
    p.add_argument("--json", default=None, help="also write the figures to this JSON file")
    p.set_defaults(func=_run)
