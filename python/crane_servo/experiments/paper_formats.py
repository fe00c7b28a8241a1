"""The paper's fixed-point formats: derived from the paper's experiment run in double, and
written as ``include/crane_servo/fixed_formats_paper.hpp``
(``python -m crane_servo.experiments.paper_formats`` from the repository root)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from ..design.fixed_formats import (DEFAULT_HEADER, FixedFormats, derive_formats,
                                    render_formats_header)
from ..design.gains import Gains, design
from .paper import paper_experiment

__all__ = ["main", "paper_formats"]


def paper_formats(gains: Gains | None = None, margin: float = 4.0) -> FixedFormats:
    """Derive the formats from the paper's experiment run in double by the library."""
    gains = gains or design()
    return derive_formats(gains, paper_experiment(gains, "library", "double"), margin)


def main(argv: list[str] | None = None) -> int:
    """Write the paper's formats header (default: the checked-in one)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_HEADER)
    parser.add_argument("--margin", type=float, default=4.0)
    args = parser.parse_args(argv)
    formats = paper_formats(margin=args.margin)
    args.out.write_text(render_formats_header(formats))
    for q, r in dataclasses.asdict(formats).items():
        if isinstance(r, dict):
            print(f"{q:15s} max|x| = {r['max_abs']:.4g}  Q{31 - r['frac_bits']}.{r['frac_bits']}")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
