"""The paper's acceptance numbers, checked on a run's trip metrics.

One definition for every command and test that asks "does this run meet the paper?": the
simulated paper run, an RT-DAC or HIL run, a design for another crane, a sweep's pass rates.
The limits are the README's: the paper reports (Section V, Figs. 5-8) "high tracking precision at
the end of each trajectory" and swings "successfully suppressed"; our reading of that in numbers,
with the simulated paper run's achieved values in brackets:

- voltage within the +-24 V limit on both motors (8.7 V travel, 19.8 V hoist);
- final error <= 0.2 mm travel (0.014 mm), <= 0.1 mm hoist (0.025 mm) at the end of t_p;
- tracking error <= 2 mm on both axes during the whole trip (0.028 mm);
- largest swing during motion <= 0.5 deg with swing control (0.253 deg; 0.678 deg without);
  a run that starts with a larger swing passes its first trip if the swing never grows beyond
  where it started (damping cannot undo an initial swing at t = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Iterable, Sequence

from .metrics import TripMetrics

if TYPE_CHECKING:
    from .paper import Run

__all__ = ["Criterion", "CriterionResult", "PAPER_CRITERIA", "check_run", "check_trips",
           "criteria_for", "passed"]


@dataclass(frozen=True)
class Criterion:
    """One acceptance rule: the largest value of a trip metric allowed on every trip.

    Attributes
    ----------
    name : str
        Short identifier (summary keys, sweep columns).
    metrics : tuple of str
        :class:`TripMetrics` fields; the criterion holds when each stays <= ``limit``.
    limit : float
        The bound, in the unit of the fields.
    text : str
        What the rule means, for reports.
    from_initial : bool
        On the first trip the limit is at least the run's initial value of the quantity (the
        initial swing): the rule then asks that it not grow.
    """

    name: str
    metrics: tuple[str, ...]
    limit: float
    text: str
    from_initial: bool = False


@dataclass(frozen=True)
class CriterionResult:
    """A criterion checked on a run: its worst value over the trips, and whether it held."""

    criterion: Criterion
    worst: float
    worst_trip: int
    ok: bool

    def line(self) -> str:
        """One report line: ``name: worst <= limit (trip k) ok|FAILED``."""
        c = self.criterion
        return (f"{c.name}: {self.worst:.4g} <= {c.limit:g} (worst trip {self.worst_trip}) "
                f"{'ok' if self.ok else 'FAILED'}  [{c.text}]")


#: The paper's acceptance rules (the module's docstring gives the numbers and their reading).
PAPER_CRITERIA: tuple[Criterion, ...] = (
    Criterion("voltage", ("max_abs_voltage_x_v", "max_abs_voltage_l_v"), 24.0,
              "|u| within the 24 V limit (V)"),
    Criterion("final_error_x", ("final_error_x_mm",), 0.2, "travel final error (mm)"),
    Criterion("final_error_l", ("final_error_l_mm",), 0.1, "hoist final error (mm)"),
    Criterion("tracking_error", ("max_tracking_error_x_mm", "max_tracking_error_l_mm"), 2.0,
              "tracking error during the trip (mm)"),
    Criterion("swing", ("max_swing_deg",), 0.5,
              "largest swing during motion, with swing control (deg)", from_initial=True),
)


def criteria_for(swing_control: bool) -> tuple[Criterion, ...]:
    """The criteria of a run: all of :data:`PAPER_CRITERIA`, without ``swing`` when the run has
    no swing control (the paper's swing claim is about swing control)."""
    return PAPER_CRITERIA if swing_control else tuple(c for c in PAPER_CRITERIA
                                                      if c.name != "swing")


def check_trips(trips: Sequence[TripMetrics], criteria: Iterable[Criterion] = PAPER_CRITERIA,
                *, initial_swing_deg: float = 0.0) -> list[CriterionResult]:
    """Check every criterion on the trips of one run.

    Parameters
    ----------
    trips : sequence of TripMetrics
        The run's trips (at least one), in order.
    criteria : iterable of Criterion
        The rules (default: :data:`PAPER_CRITERIA`; :func:`criteria_for` leaves out ``swing``
        for a run without swing control).
    initial_swing_deg : float
        ``|theta|`` at the start of the run [deg], for the ``from_initial`` rules.

    Returns
    -------
    list of CriterionResult
        One per criterion, in order.
    """
    if not trips:
        raise ValueError("check_trips needs at least one trip")
    out = []
    for c in criteria:
        def limit(i: int, c: Criterion = c) -> float:
            return max(c.limit, abs(initial_swing_deg)) if c.from_initial and i == 0 else c.limit
        # the worst trip is the one furthest beyond (or least within) its own limit
        _, worst, trip, ok = max((getattr(t, m) - limit(i), getattr(t, m), t.trip,
                                  getattr(t, m) <= limit(i))
                                 for i, t in enumerate(trips) for m in c.metrics)
        out.append(CriterionResult(c, float(worst), trip, bool(ok)))
    return out


def check_run(run: "Run", swing_control: bool) -> list[CriterionResult]:
    """:func:`check_trips` on a run's trips, with its scenario's initial swing.

    Parameters
    ----------
    run : Run
        A finished run (:func:`~crane_servo.experiments.paper.run_scenario` and the like).
    swing_control : bool
        Whether the run had swing control (``k_theta > 0``): else ``swing`` is not checked.
    """
    theta0 = math.degrees(abs(run.scenario.initial_swing[0]))
    return check_trips(run.trips, criteria_for(swing_control), initial_swing_deg=theta0)


def passed(results: Iterable[CriterionResult]) -> bool:
    """True when every checked criterion held."""
    return all(r.ok for r in results)
