"""``crane-servo compare-controllers``: every controller through the same trips, one table."""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

from .progress import Progress

__all__ = ["register"]


def _names(text: str) -> list[str]:
    return [n.strip() for n in text.split(",") if n.strip()]


def _run(args: argparse.Namespace) -> int:
    from ..types.config import CorrectionMode
    from ..experiments.registry import CONTROLLERS
    from ..design.gains import design
    from ..errors import ConfigError
    from ..experiments.compare_controllers import (compare_controllers, format_table,
                                                   summary_rows, sweep_pass_rates,
                                                   write_comparison)
    from ..experiments.paper import Scenario
    from ..experiments.report import staged_folder

    names = _names(args.controllers) if args.controllers else list(CONTROLLERS)
    if not math.isfinite(args.initial_swing):
        raise ConfigError(f"--initial-swing must be finite, got {args.initial_swing}")
    correction = CorrectionMode.PAPER if args.correction == "paper" else CorrectionMode.SMOOTH
    scenario = Scenario("compare", correction=correction,
                        initial_swing=(math.radians(args.initial_swing), 0.0))
    instructions = None
    if args.bench:
        from ..experiments.compare_controllers import bench_instructions, build_bench
        with tempfile.TemporaryDirectory(prefix="crane-servo-bench-") as tmp:
            instructions = bench_instructions(build_bench(tmp))
        print("instructions per step on the Cortex-M4F (float, QEMU -icount): " +
              ", ".join(f"{k} {v}" for k, v in instructions.items()))
    gains = design()
    print(f"comparing {len(names)} controllers on the simulated crane "
          f"({args.trips or 'all'} trips, backend {args.backend}, scalar {args.scalar})")
    with staged_folder(args.out) as stage:  # a failed run leaves the old output, never half
        runs = compare_controllers(gains, names, scenario, args.backend, args.scalar,
                                   args.trips, progress=Progress())
        sweep = None
        if args.sweep:
            sweep = sweep_pass_rates(gains, names, args.sweep, backend=args.backend,
                                     scalar=args.scalar, n_trips=args.trips,
                                     progress=Progress())
        rows = summary_rows(runs, instructions, sweep)
        write_comparison(runs, rows, stage, plot=not args.no_plots)
    print(format_table(rows))
    print("worst trip of each figure; n/m: not measured (--bench, --sweep N measure them); "
          "resid t_p: max |theta| over the correction phase")
    print(f"wrote {Path(args.out)}/")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``compare-controllers`` to the command line."""
    p = sub.add_parser("compare-controllers",
                       help="run the paper's controller and the baselines (ZV, ZVD, LQR, "
                            "PID, ...) through the same trips; write a table and a figure")
    p.add_argument("--out", default="out/compare-controllers",
                   help="output folder (default out/compare-controllers)")
    p.add_argument("--controllers", default=None, metavar="A,B,...",
                   help="controllers to run, comma separated (default: all of paper, "
                        "paper-no-swing, enhanced, zv, zvd, zv-rope, zvd-rope, lqr, pid)")
    p.add_argument("--trips", type=int, default=None, metavar="N",
                   help="run only the first N of the four trips (a reduced run)")
    p.add_argument("--backend", choices=("library", "python"), default="library",
                   help="backend of the controllers that have a C++ build (lqr and pid run "
                        "in Python)")
    p.add_argument("--scalar", choices=("double", "float", "fixed"), default="double")
    p.add_argument("--correction", choices=("paper", "smooth"), default="paper",
                   help="t_p correction of the paper's controller (default: the paper's)")
    p.add_argument("--initial-swing", type=float, default=0.0, metavar="DEG",
                   help="initial swing angle of the load [deg]")
    p.add_argument("--sweep", type=int, default=0, metavar="N",
                   help="also run every controller through the first N scenarios of "
                        "sweeps/default.toml and count those passing the paper's acceptance "
                        "criteria (about 1 s per scenario and controller)")
    p.add_argument("--bench", action="store_true",
                   help="build the Cortex-M4F bench ELF (firmware_sim/baseline_bench) and fill "
                        "the instructions-per-step column from its QEMU -icount run")
    p.add_argument("--no-plots", action="store_true", help="skip comparison.png")
    p.set_defaults(func=_run)
