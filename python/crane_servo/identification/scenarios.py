"""The experiment as scenario files that ``crane-servo run`` (and the HIL/RT-DAC runs) play.

A scenario's excitation moves are open loop: per-sample voltages with safety limits
(``docs/guides/crane_files.md``). :func:`excitation_scenarios` records the voltages the
experiment's low-gain loops apply on the *nominal* crane and writes them as such moves: one
scenario with the working load (the travel session, then the hoist session) and one with the
added load (the second hoist session; its ``[plant] mass_kg`` makes the simulated crane carry
it, on a real crane one hangs it on). Played open loop, the voltages drift as far as the real
crane differs from the nominal one; the safety limits stop the move when it leaves its window.
For a crane far from its nominal file, play the closed-loop experiment
(:func:`~crane_servo.identification.player.simulate_excitation`, ``crane-servo excite
--simulate``), or identify once from the open-loop run and excite again with the result.
"""

from __future__ import annotations

import numpy as np

from ..files.crane import CraneFile
from ..files.scenario import (ExcitationLimits, ExcitationMove, InitialState, PlantSpec,
                              RecordSpec, RunSpec, ScenarioFile)
from .excitation import Excitation, Session
from .player import simulate_excitation

__all__ = ["excitation_scenarios", "HOLD_MARGIN"]

#: Window of the held axis around its hold position [m].
HOLD_MARGIN = 0.05


def _limits(s: Session) -> ExcitationLimits:
    lo, hi = s.window
    hold = (s.hold - HOLD_MARGIN, s.hold + HOLD_MARGIN)
    x, l = ((lo, hi), hold) if s.axis == "travel" else (hold, (lo, hi))  # noqa: E741
    return ExcitationLimits(x_min=x[0], x_max=x[1], l_min=max(l[0], 1e-3), l_max=l[1],
                            speed_x_max=s.speed_limit, speed_l_max=s.speed_limit,
                            swing_max=s.swing_limit)


def excitation_scenarios(excitation: Excitation, crane: CraneFile
                         ) -> dict[str, ScenarioFile]:
    """Return the experiment as open-loop scenarios, by file name.

    Parameters
    ----------
    excitation : Excitation
        The experiment (designed for ``crane.params``).
    crane : CraneFile
        The nominal crane file.

    Returns
    -------
    dict
        ``{"scenario.toml": ..., "scenario_added_load.toml": ...}`` (the second only when the
        experiment has an added-load session); each excitation move names its CSV file
        ``<session>.csv``.
    """
    played = simulate_excitation(excitation)
    groups: dict[float, list[ExcitationMove]] = {}
    for p in played:
        s = p.session
        u = np.column_stack([p.trace["u_x"], p.trace["u_l"]])
        groups.setdefault(s.load_mass, []).append(ExcitationMove(
            u=u, hoist_bias="none", limits=_limits(s), name=s.name, file=f"{s.name}.csv"))
    first = excitation.sessions[0]
    x0, l0 = (first.start, first.hold) if first.axis == "travel" else (first.hold, first.start)
    out = {}
    for mass, moves in groups.items():
        working = mass == crane.params.mass
        name = "scenario.toml" if working else "scenario_added_load.toml"
        out[name] = ScenarioFile(
            name="excitation" if working else "excitation_added_load",
            initial=InitialState(x=x0, l=l0), moves=tuple(moves),
            runs=(RunSpec("excitation"),),
            plant=PlantSpec(mass=None if working else mass),
            record=RecordSpec(trace="csv", plots=False))
    return out
