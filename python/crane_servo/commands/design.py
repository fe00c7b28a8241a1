"""``crane-servo design``: the gains, printed and written as JSON and a C header, with margins."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..design.codegen import write_gains_files
    from ..design.gains import design
    from ..design.margins import design_margins
    from ..experiments.report import staged_folder

    if args.crane is not None:
        from ..files.crane import load_crane
        gains = load_crane(args.crane).design()  # refused files write nothing
    else:
        gains = design()
    print(gains.summary())
    margins = design_margins(gains)
    print(margins.summary())
    out = Path(args.out)
    with staged_folder(args.out) as stage:  # both files or neither
        names = [path.name for path in write_gains_files(gains, gains.config, stage)]
    print(f"wrote {out / names[0]} and {out / names[1]}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``design`` to the command line."""
    p = sub.add_parser("design", help="design the gains, print them and their margins, write "
                       "JSON and header")
    p.add_argument("--crane", default=None, metavar="FILE",
                   help="crane file (.toml or .json; default: the paper's crane)")
    p.add_argument("--out", default="out/design", help="output folder (default out/design)")
    p.set_defaults(func=_run)
