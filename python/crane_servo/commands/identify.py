"""``crane-servo identify``: a crane file from logged experiments (output-error fit per axis)."""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import Any, Sequence

from ..errors import ConfigError, CraneServoError
from ..files.limits import MASS_MAX_KG

__all__ = ["register"]


def _loads(items: Sequence[str]) -> dict[str, float]:
    """Parse ``--load LOG=KG``."""
    out = {}
    for item in items:
        name, sep, value = item.rpartition("=")
        try:
            mass = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip() or not 0 < mass <= MASS_MAX_KG:
            raise ConfigError(f"--load wants LOG=KG with a mass > 0 and <= {MASS_MAX_KG:g} "
                              f"kg, got {item!r}")
        out[name.strip()] = mass
    return out


def _check_scenario(args: argparse.Namespace, nominal: Any) -> Any:
    """The ``--check`` scenario, read and checked against the nominal crane (before any log
    is read or anything written)."""
    from ..files.scenario import load_scenario

    scenario = load_scenario(args.check, crane=nominal)
    if not scenario.trips():
        raise ConfigError(f"{args.check}: the scenario has no servo moves to check")
    return scenario


def _check(args: argparse.Namespace, scenario: Any, nominal: Any, identified: Any,
           ident: Any) -> None:
    """Run the check scenario's servo moves on its plant (the scenario's differences applied
    to the *nominal* crane: the machine the logs came from) with the identified and the
    nominal design; print the identification errors and the paper's acceptance checks."""
    from ..experiments.acceptance import check_trips, criteria_for, passed
    from ..experiments.closed_loop import make_controller, run_loop
    from ..experiments.paper import Scenario
    from ..identification.report import errors_against
    from ..sim.plant import CranePlant

    truth = scenario.plant.crane(nominal.params)
    errors = errors_against(ident, truth)
    print(f"identified vs the plant of {args.check}:")
    for axis in ("travel", "hoist"):
        print(f"  {axis}: " + ", ".join(f"{k.split('.')[1]} {100 * v:+.2f} %"
                                        for k, v in errors.items() if k.startswith(axis)))
    print(f"  largest error {100 * max(abs(v) for v in errors.values()):.2f} %")
    trips = list(scenario.trips())
    init = scenario.initial
    for label, crane in (("identified", identified), ("nominal", nominal)):
        try:
            gains = crane.design()
        except CraneServoError as exc:
            print(f"{label} design: refused ({exc})")
            continue
        for spec in scenario.runs:
            config = Scenario(spec.name, k_theta=spec.k_theta,
                              correction=scenario.correction).controller_config(gains)
            plant = CranePlant(truth, scenario.plant.options, init.state())
            result = run_loop(plant, make_controller(config, args.backend), trips,
                              ts=config.ts, n_final=config.n_final,
                              n_correction=config.n_correction, reset=(init.x, init.l))
            results = check_trips(result.trips, criteria_for(config.k_theta > 0),
                                  initial_swing_deg=math.degrees(abs(init.theta)))
            print(f"{label} design, run {spec.name}: "
                  f"{'PASSED' if passed(results) else 'FAILED'}")
            for r in results:
                print(f"  {r.line()}")


def _run(args: argparse.Namespace) -> int:
    from ..experiments.report import staged_folder
    from ..files.crane import load_crane
    from ..files.writers import check_output, write_crane
    from ..identification.estimate import identify, read_logs
    from ..identification.report import report_lines, write_report

    if args.crane is None:
        from .paper import paper_files
        args.crane = str(paper_files()[0])
        print("nominal crane: the paper's (Table I); give --crane FILE for yours")
    check_output(args.out, folder=False)  # every refusal before the fit, and before any output
    if args.report:
        check_output(args.report, folder=True)
    nominal = load_crane(args.crane)
    scenario = _check_scenario(args, nominal) if args.check else None
    loads = _loads(args.load)
    unknown = sorted(set(loads) - set(args.logs))
    if unknown:
        raise ConfigError(f"--load names {', '.join(unknown)}, which is not a log given")
    logs = [lg for path in args.logs for lg in read_logs(path, nominal.params, loads.get(path))]
    ident = identify(logs, nominal.params)
    for line in report_lines(ident, nominal.params):
        print(line)
    identified = dataclasses.replace(nominal, name=f"{nominal.name}_identified",
                                     params=ident.crane, source=None)
    if args.report:
        # The report and the crane file, or neither: write_crane refuses a fit beyond the
        # crane file's plausible ranges before it writes.
        with staged_folder(args.report) as stage:
            write_report(ident, nominal.params, stage, plots=not args.no_plots)
            write_crane(identified, args.out)
        print(f"wrote the fit report to {args.report}/")
    else:
        write_crane(identified, args.out)
    print(f"wrote {args.out}")
    if scenario is not None:
        _check(args, scenario, nominal, load_crane(args.out), ident)
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``identify`` to the command line."""
    p = sub.add_parser("identify", help="identify J, B, K and the Coulomb levels per axis (and "
                       "the discrete a, b, bd) from logged experiments; write a crane file")
    p.add_argument("logs", nargs="+", metavar="LOG", help="trace CSV/.npz files of the "
                   "experiment (excite --simulate logs, or traces of crane-servo run)")
    p.add_argument("--crane", default=None, metavar="FILE",
                   help="the nominal crane file: known constants (r_g, R_p, load, encoders, "
                   "voltage limit), design choices, and the fit's starting point (default: "
                   "the paper's crane)")
    p.add_argument("--out", required=True, metavar="CRANE.toml",
                   help="the identified crane file (.toml or .json)")
    p.add_argument("--load", action="append", default=[], metavar="LOG=KG",
                   help="the load during LOG [kg] when the log has no load_mass column "
                   "(default: the crane file's mass); repeatable")
    p.add_argument("--report", default=None, metavar="DIR",
                   help="write the fit report (report.txt, report.json, fit plots) to DIR")
    p.add_argument("--no-plots", action="store_true", help="no PNG figures in the report")
    p.add_argument("--check", default=None, metavar="SCENARIO",
                   help="then run this scenario's moves on its plant (relative to --crane) "
                   "with the identified and the nominal design, and print the paper's "
                   "acceptance checks for both")
    p.add_argument("--backend", choices=("library", "python"), default="library",
                   help="controller backend of --check (default library)")
    p.set_defaults(func=_run)
