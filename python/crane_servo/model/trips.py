"""The trips of the paper's experiment (docs/paper_readings.md: "The four trips")."""

from __future__ import annotations

from dataclasses import dataclass

from ..types.config import HoistZone
from .params import Trajectories, paper_trajectories

__all__ = ["Trip", "paper_trips"]


@dataclass(frozen=True)
class Trip:
    """One move of the crane.

    Attributes
    ----------
    number : int
        1-based trip number.
    x_target, l_target : float
        Where the trolley and the rope length go [m].
    zone : HoistZone
        Hoist in the accelerating zone (start of the move) or the decelerating zone (end).
    """

    number: int
    x_target: float
    l_target: float
    zone: HoistZone


def paper_trips(trajectories: Trajectories | None = None, repetitions: int = 2) -> list[Trip]:
    """Return the paper's trips: out and back, ``repetitions`` times (4 trips by default).

    Trip 1 travels start -> final with the load hoisted (rope shortened) in the accelerating
    zone; trip 2 comes back with the load lowered in the decelerating zone; then again.
    """
    t = trajectories or paper_trajectories()
    out_and_back = [
        (t.travel.final, t.hoist.final, HoistZone.ACCELERATING),
        (t.travel.start, t.hoist.start, HoistZone.DECELERATING),
    ]
    return [Trip(i + 1, *out_and_back[i % 2]) for i in range(2 * repetitions)]
