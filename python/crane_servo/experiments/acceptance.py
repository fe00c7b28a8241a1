"""The paper's acceptance numbers, checked on a run's trip metrics.

One definition for every command and test that asks "does this run meet the paper?": the
simulated paper run, an RT-DAC or HIL run, a design for another crane, a sweep's pass rates.
The limits are the README's: the paper reports (Section V, Figs. 5-8) "high tracking precision at
the end of each trajectory" and swings "successfully suppressed"; our reading of that in numbers,
with the simulated paper run's achieved values in brackets:

- voltage within the +-24 V limit on both motors (8.7 V travel, 19.8 V hoist);
- final error <= 0.2 mm travel (0.014 mm), <= 0.1 mm hoist (0.025 mm) at the end of t_p;
- tracking error <= 2 mm on both axes during the whole trip (0.028 mm);
- largest swing during motion <= 0.5 deg with swing control (0.253 deg; 0.678 deg without).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Sequence

from .metrics import TripMetrics

__all__ = ["Criterion", "CriterionResult", "PAPER_CRITERIA", "check_trips", "passed"]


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
    """

    name: str
    metrics: tuple[str, ...]
    limit: float
    text: str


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


PAPER_CRITERIA: tuple[Criterion, ...] = (
    Criterion("voltage", ("max_abs_voltage_x_v", "max_abs_voltage_l_v"), 24.0,
              "|u| within the 24 V limit (V)"),
    Criterion("final_error_x", ("final_error_x_mm",), 0.2, "travel final error (mm)"),
    Criterion("final_error_l", ("final_error_l_mm",), 0.1, "hoist final error (mm)"),
    Criterion("tracking_error", ("max_tracking_error_x_mm", "max_tracking_error_l_mm"), 2.0,
              "tracking error during the trip (mm)"),
    Criterion("swing", ("max_swing_deg",), 0.5,
              "largest swing during motion, with swing control (deg)"),
)


def check_trips(trips: Sequence[TripMetrics],
                criteria: Iterable[Criterion] = PAPER_CRITERIA) -> list[CriterionResult]:
    """Check every criterion on the trips of one run.

    Parameters
    ----------
    trips : sequence of TripMetrics
        The run's trips (at least one).
    criteria : iterable of Criterion
        The rules (default: :data:`PAPER_CRITERIA`; leave out ``swing`` for a run without
        swing control).

    Returns
    -------
    list of CriterionResult
        One per criterion, in order.
    """
    if not trips:
        raise ValueError("check_trips needs at least one trip")
    out = []
    for c in criteria:
        worst, trip = max((getattr(t, m), t.trip) for t in trips for m in c.metrics)
        out.append(CriterionResult(c, float(worst), trip, bool(worst <= c.limit)))
    return out


def passed(results: Iterable[CriterionResult]) -> bool:
    """True when every checked criterion held."""
    return all(r.ok for r in results)
