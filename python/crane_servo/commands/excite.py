"""``crane-servo excite``: the identification experiment of a crane file, as files to play."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from ..errors import ConfigError

__all__ = ["register"]


def _run(args: argparse.Namespace) -> int:
    from ..experiments.report import staged_folder
    from ..files.crane import load_crane
    from ..files.scenario import load_scenario
    from ..files.writers import dumps, write_scenario
    from ..identification.excitation import (EXCITATION_FORMAT, ExcitationSettings,
                                             design_excitation)
    from ..identification.player import simulate_excitation, write_logs
    from ..identification.scenarios import excitation_scenarios
    from ..sim.options import PlantOptions

    if args.noise < 0:
        raise ConfigError(f"--noise must be >= 0 counts, got {args.noise}")
    if (args.plant or args.noise) and not args.simulate:
        raise ConfigError("--plant and --noise describe the simulated crane: add --simulate")
    crane = load_crane(args.crane)
    plant = load_scenario(args.plant).plant if args.plant else None  # refused before output
    settings = ExcitationSettings(ts=crane.timing.ts, added_load=args.added_load,
                                  seed=args.seed)
    excitation = design_excitation(crane.params, settings)
    out = Path(args.out)
    for s in excitation.sessions:
        print(f"{s.name:<17} {s.axis:<6} load {s.load_mass:g} kg, runs {s.start:g} <-> "
              f"{s.end:g} m at {', '.join(f'{v:g}' for v in s.speeds)} m/s, loop "
              f"{s.kp:.4g} V/m, PRBS +-{s.prbs_amplitude:.3g} V"
              + (f", swing drive {s.swing_drive:g} V" if s.swing_drive else ""))
    played = []
    with staged_folder(args.out) as stage:
        doc = {"format": EXCITATION_FORMAT, "crane_file": str(args.crane),
               **excitation.to_dict()}
        (stage / "excitation.toml").write_text(dumps(doc, "excitation.toml"))
        scenarios = excitation_scenarios(excitation, crane)
        for name, scenario in scenarios.items():
            write_scenario(scenario, stage / name)
        if args.simulate:
            truth = plant.crane(crane.params) if plant else crane.params
            options = plant.options if plant else PlantOptions()
            if args.noise:
                options = dataclasses.replace(options, noise_std=(args.noise,) * 3,
                                              seed=args.seed if options.seed is None
                                              else options.seed)
            played = simulate_excitation(excitation, truth, options,
                                         progress=lambda line: print(f"simulated {line}"))
            write_logs(played, stage)
    print(f"wrote {out}/excitation.toml (closed-loop experiment), "
          f"{' and '.join(f'{out}/{n}' for n in scenarios)} (open loop, for crane-servo run)"
          + (f", {out}/log_*.csv" if args.simulate else ""))
    stopped = [p.session.name for p in played if p.stopped]
    if stopped:
        print(f"warning: a safety limit stopped {', '.join(stopped)}: its log is shorter")
    return 1 if stopped else 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``excite`` to the command line."""
    p = sub.add_parser("excite", help="design the identification experiment of a crane file; "
                       "write it as scenarios (and, with --simulate, play it on the simulated "
                       "crane and write the logs; exit 1 if a safety limit stopped a session)")
    p.add_argument("--crane", required=True, metavar="FILE",
                   help="the nominal crane file (.toml/.json): the experiment is sized on it")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--added-load", type=float, default=0.4, metavar="KG",
                   help="known load added for the second hoist session (default 0.4 kg; 0 "
                   "leaves it out, and the hoist's scale cannot be identified)")
    p.add_argument("--seed", type=int, default=1, help="PRBS seed (default 1)")
    p.add_argument("--simulate", action="store_true",
                   help="play the closed-loop experiment on the simulated crane and write "
                   "log_<session>.csv")
    p.add_argument("--plant", default=None, metavar="SCENARIO",
                   help="with --simulate: a scenario file whose [plant] section says how the "
                   "simulated crane differs from the crane file (mass, factors, noise)")
    p.add_argument("--noise", type=float, default=0.0, metavar="COUNTS",
                   help="with --simulate: Gaussian encoder noise of the logs, std in counts "
                   "(default: the --plant file's, else none)")
    p.set_defaults(func=_run)
