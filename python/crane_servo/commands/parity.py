"""``crane-servo parity``: the library (double, float, fixed) against the Python twin."""

from __future__ import annotations

import argparse

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..design.gains import design
    from ..experiments.parity import compare

    for line in compare(design()).lines():
        print(line)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``parity`` to the command line."""
    p = sub.add_parser("parity", help="compare the library (double, float) with the twin")
    p.set_defaults(func=_run)
