"""``crane-servo bench``: the controller step, the binding and the plant, timed."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..experiments.bench import run_benchmarks

    for line in run_benchmarks(quick=args.quick):
        print(line)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``bench`` to the command line."""
    p = sub.add_parser("bench", help="time the controller step, the binding and the plant")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.set_defaults(func=_run)
