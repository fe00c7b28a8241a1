"""``crane-servo compare``: two trace files, column by column."""

from __future__ import annotations

import argparse
from typing import Sequence

from ..errors import ConfigError, CraneServoError

__all__ = ["register"]


def _column_tolerances(items: Sequence[str]) -> dict[str, float]:
    """Parse ``--column-tolerance col=X`` arguments."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise ConfigError(f"--column-tolerance wants COLUMN=NUMBER, got {item!r}")
    return out


def _run(args: argparse.Namespace) -> int:
    from ..experiments.compare import compare_traces
    from ..experiments.trace import Trace
    from ..files.writers import check_output

    if args.plot is not None:
        check_output(args.plot, folder=False)  # before anything is read or drawn
    a, b = Trace.load(args.a), Trace.load(args.b)
    result = compare_traces(a, b, args.tolerance,
                            column_tolerances=_column_tolerances(args.column_tolerance),
                            columns=args.column, name_a=args.a, name_b=args.b)
    for line in result.lines():
        print(line)
    if args.plot:
        from ..experiments.compare_plot import plot_comparison

        try:
            print(f"wrote {plot_comparison(a, b, args.plot, args.a, args.b, result)}")
        except OSError as exc:
            raise CraneServoError(f"cannot write {args.plot}: {exc.strerror or exc}") from None
    return 0 if result.passed else 1


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``compare`` to the command line."""
    p = sub.add_parser("compare", help="compare two trace files column by column (max, RMS "
                       "and first sample beyond tolerance); exit 1 if they differ")
    p.add_argument("a", help="trace A, the reference (.csv, or .npz)")
    p.add_argument("b", help="trace B")
    p.add_argument("--tolerance", type=float, default=0.0,
                   help="largest |B - A| accepted in every column (default 0: identical)")
    p.add_argument("--column-tolerance", action="append", default=[], metavar="COL=X",
                   help="tolerance of one column (repeatable)")
    p.add_argument("--column", action="append", default=None, metavar="COL",
                   help="compare only this column (repeatable; default: all)")
    p.add_argument("--plot", default=None, metavar="PNG",
                   help="write the overlay of both traces and their difference (a PNG file "
                   "of exactly this name)")
    p.set_defaults(func=_run)
