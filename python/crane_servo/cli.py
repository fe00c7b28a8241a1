"""Command line: ``crane-servo design | paper | parity | bench``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Sequence

from .errors import CraneServoError

__all__ = ["main"]


class _Progress:
    """One self-overwriting status line on stderr."""

    def __init__(self) -> None:
        self.started = time.perf_counter()

    def __call__(self, name: str, done: int, total: int) -> None:
        width = 30
        filled = width * done // max(total, 1)
        elapsed = time.perf_counter() - self.started
        sys.stderr.write(f"\r  {name:<17} [{'#' * filled}{'.' * (width - filled)}] "
                         f"{done:>5}/{total} samples  {elapsed:5.1f} s")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _cmd_design(args: argparse.Namespace) -> int:
    from .codegen import write_header
    from .design import design

    gains = design()
    print(gains.summary())
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    gains.to_json(out / "gains.json")
    header = write_header(gains, out)
    print(f"wrote {out / 'gains.json'} and {header}")
    return 0


def _cmd_paper(args: argparse.Namespace) -> int:
    from .design import design
    from .experiment import paper_experiment
    from .report import largest, metrics_table, write_outputs

    gains = design()
    print(f"paper experiment: 4 trips with and without swing control "
          f"(backend {args.backend}, scalar {args.scalar})")
    runs = {}
    for name, run in paper_experiment(gains, args.backend, args.scalar,
                                      progress=_Progress()).items():
        runs[name] = run
    out = write_outputs(runs, gains, args.out, plots=not args.no_plots)
    print(metrics_table(runs))
    swing = largest(runs, "max_swing_deg")
    if "no_swing_control" in swing and swing["no_swing_control"] > 0:
        cut = 1 - swing["swing_control"] / swing["no_swing_control"]
        print(f"largest swing during motion: {swing['swing_control']:.3f} deg with, "
              f"{swing['no_swing_control']:.3f} deg without swing control ({cut:.0%} lower)")
    print(f"wrote {out}/")
    return 0


def _cmd_parity(args: argparse.Namespace) -> int:
    from .design import design
    from .parity import compare

    for line in compare(design()).lines():
        print(line)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import run_benchmarks

    for line in run_benchmarks(quick=args.quick):
        print(line)
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="crane-servo", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("design", help="design the gains, print them, write JSON and header")
    p.add_argument("--out", default="out/design", help="output folder (default out/design)")
    p.set_defaults(func=_cmd_design)

    p = sub.add_parser("paper", help="run the paper's experiment on the simulated crane")
    p.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    p.add_argument("--backend", choices=("library", "python"), default="library")
    p.add_argument("--scalar", choices=("double", "float"), default="double")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=_cmd_paper)

    p = sub.add_parser("parity", help="compare the library (double, float) with the twin")
    p.set_defaults(func=_cmd_parity)

    p = sub.add_parser("bench", help="time the controller step, the binding and the plant")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.set_defaults(func=_cmd_bench)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    args = _parser().parse_args(argv)
    try:
        return int(args.func(args))
    except CraneServoError as exc:
        print(f"crane-servo: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
