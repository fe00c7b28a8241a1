"""``crane-servo run``: a scenario file on the simulated crane with a crane file's gains."""

from __future__ import annotations

import argparse
from pathlib import Path

from .progress import Progress, add_controller_argument

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..design.margins import design_margins
    from ..experiments.report import metrics_table, staged_folder
    from ..experiments.scenario_run import describe, run_files, write_results
    from ..files.crane import load_crane
    from ..files.scenario import load_scenario

    crane = load_crane(args.crane)
    scenario = load_scenario(args.scenario, crane=crane)  # both refused before any output
    gains = crane.design()
    print(gains.summary())
    for warning in design_margins(gains).warnings():
        print(f"warning: {warning}")
    print(f"scenario {scenario.name}: {len(scenario.runs)} run(s) of {len(scenario.moves)} "
          f"move(s) (backend {args.backend}, scalar {args.scalar})")
    with staged_folder(args.out) as stage:  # a failed run leaves the old output, never half
        result = run_files(crane, scenario, args.backend, args.scalar, progress=Progress(),
                           gains=gains, controller=args.controller)
        write_results(result, stage, plots=not args.no_plots)
    if any(run.trips for run in result.runs.values()):
        print(metrics_table({n: r for n, r in result.runs.items() if r.trips}))
    for line in describe(result):
        print(line)
    print(f"wrote {Path(args.out)}/")
    return 1 if result.stopped else 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``run`` to the command line."""
    p = sub.add_parser("run", help="run a scenario file on the simulated crane with the gains "
                       "of a crane file (exit 1 if a safety limit stopped an excitation)")
    p.add_argument("--crane", required=True, metavar="FILE", help="crane file (.toml/.json)")
    p.add_argument("--scenario", required=True, metavar="FILE",
                   help="scenario file (.toml/.json)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--backend", choices=("library", "python"), default="library")
    p.add_argument("--scalar", choices=("double", "float", "fixed"), default="double")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    add_controller_argument(p)
    p.set_defaults(func=_run)
