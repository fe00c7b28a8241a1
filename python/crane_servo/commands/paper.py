"""``crane-servo paper``: the paper's experiment on the simulated crane, report and plots.

The experiment is the packaged paper files (``crane_servo/files/paper/crane.toml`` and
``scenario.toml``, equal to ``examples/crane_paper.toml`` / ``examples/scenario_paper.toml``),
run as ``crane-servo run`` runs any pair.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from .progress import Progress, add_controller_argument

__all__ = ["register", "paper_files"]


def paper_files() -> tuple[Path, Path]:
    """Return the packaged paper crane and scenario files."""
    folder = Path(__file__).resolve().parent.parent / "files" / "paper"
    return folder / "crane.toml", folder / "scenario.toml"


def _run(args: argparse.Namespace) -> int:
    from ..experiments.report import largest, metrics_table, staged_folder
    from ..experiments.scenario_run import run_files, write_results
    from ..files.crane import load_crane
    from ..files.scenario import load_scenario

    crane_path, scenario_path = paper_files()
    crane = load_crane(crane_path)
    # Provenance without this machine's install path.
    crane = dataclasses.replace(crane, source=dataclasses.replace(
        crane.source, path="crane_servo/files/paper/crane.toml"))  # type: ignore[arg-type]
    scenario = load_scenario(scenario_path, crane=crane)
    scenario = dataclasses.replace(scenario, source="crane_servo/files/paper/scenario.toml")
    gains = crane.design()
    print(gains.summary())
    if args.controller == "paper":
        print(f"paper experiment: 4 trips with and without swing control "
              f"(backend {args.backend}, scalar {args.scalar})")
    else:  # another controller: one run of the four trips, named after it
        scenario = dataclasses.replace(scenario, runs=(dataclasses.replace(
            scenario.runs[0], name=args.controller.replace("-", "_")),))
        print(f"paper experiment: 4 trips with controller {args.controller} "
              f"(backend {args.backend}, scalar {args.scalar})")
    with staged_folder(args.out) as stage:  # a failed run leaves the old output, never half
        result = run_files(crane, scenario, args.backend, args.scalar, progress=Progress(),
                           gains=gains, controller=args.controller)
        write_results(result, stage, plots=not args.no_plots)
    runs = result.runs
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
    add_controller_argument(p)
    p.set_defaults(func=_run)
