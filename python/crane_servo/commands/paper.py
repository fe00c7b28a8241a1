"""``crane-servo paper``: the paper's experiment on the simulated crane, report and plots."""

from __future__ import annotations

import argparse
from pathlib import Path

from .progress import Progress

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..design.gains import design
    from ..experiments.paper import paper_experiment
    from ..experiments.report import largest, metrics_table, staged_folder, write_outputs

    gains = design()
    print(gains.summary())
    print(f"paper experiment: 4 trips with and without swing control "
          f"(backend {args.backend}, scalar {args.scalar})")
    runs = {}
    with staged_folder(args.out) as stage:  # a failed run leaves the old output, never half
        for name, run in paper_experiment(gains, args.backend, args.scalar,
                                          progress=Progress()).items():
            runs[name] = run
        write_outputs(runs, gains, stage, plots=not args.no_plots)
    out = Path(args.out)
    print(metrics_table(runs))
    swing = largest(runs, "max_swing_deg")
    if "no_swing_control" in swing and swing["no_swing_control"] > 0:
        cut = 1 - swing["swing_control"] / swing["no_swing_control"]
        print(f"largest swing during motion: {swing['swing_control']:.3f} deg with, "
              f"{swing['no_swing_control']:.3f} deg without swing control ({cut:.0%} lower)")
    print(f"wrote {out}/")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``paper`` to the command line."""
    p = sub.add_parser("paper", help="run the paper's experiment on the simulated crane")
    p.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    p.add_argument("--backend", choices=("library", "python"), default="library")
    p.add_argument("--scalar", choices=("double", "float", "fixed"), default="double")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=_run)
