"""``crane-servo design``: the gains, printed and written as JSON and a C header."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..design.codegen import write_header
    from ..design.gains import design
    from ..experiments.report import staged_folder

    gains = design()
    print(gains.summary())
    out = Path(args.out)
    with staged_folder(args.out) as stage:  # both files or neither
        gains.to_json(stage / "gains.json")
        header = out / write_header(gains, stage).name
    print(f"wrote {out / 'gains.json'} and {header}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``design`` to the command line."""
    p = sub.add_parser("design", help="design the gains, print them, write JSON and header")
    p.add_argument("--out", default="out/design", help="output folder (default out/design)")
    p.set_defaults(func=_run)
