"""The column-by-column check of an identification log, before anything is fitted.

A log that a fit would take is one a crane could have written: the time strictly increasing,
every measurement a finite position, rope length and swing angle, every voltage finite and
within the crane's limit, the load mass > 0 and plausible, the trip numbers whole. A corrupt
log is refused with one line naming the file, the column and the row (the first data row is
row 1; in a CSV file it is on line 2), never fitted into a crane of absurd parameters.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import CraneServoError
from ..experiments.trace import Trace
from ..files.limits import MASS_MAX_KG, POSITION_MAX_M, ROPE_MAX_M
from ..model.params import CraneParams

__all__ = ["LogError", "check_log"]


class LogError(CraneServoError):
    """An identification log holds a value no crane could have logged."""


def _refuse(name: str, column: str, row: int, value: float, rule: str) -> LogError:
    return LogError(f"{name}: column {column}, row {row + 1}: {rule}, got {value!r}")


def _within(trace: Trace, name: str, column: str, low: float, high: float, rule: str,
            low_open: bool = False) -> None:
    """Refuse the first row of ``column`` that is not finite or outside [low, high]."""
    if column not in trace.index:
        return
    values = trace[column]
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(values) & (values <= high) & ((values > low) if low_open
                                                       else (values >= low))
    if not ok.all():
        row = int(np.argmin(ok))
        raise _refuse(name, column, row, float(values[row]), rule)


def check_log(trace: Trace, name: str, crane: CraneParams) -> None:
    """Refuse a log with a value that is not a crane's.

    Parameters
    ----------
    trace : Trace
        The whole log file (before it is cut into moves).
    name : str
        The file, for messages.
    crane : CraneParams
        The nominal crane: its voltage limit bounds ``u_x`` and ``u_l``.

    Raises
    ------
    LogError
        ``FILE: column C, row R: RULE, got VALUE`` for the first value that breaks a rule.
    """
    if "t" in trace.index:
        t = trace["t"]
        _within(trace, name, "t", -math.inf, math.inf, "must be a finite time [s]")
        steps = np.diff(t)
        if len(steps) and not np.all(steps > 0):
            row = int(np.argmin(steps > 0)) + 1
            raise _refuse(name, "t", row, float(t[row]),
                          f"must increase (the row before holds {float(t[row - 1])!r})")
    _within(trace, name, "y_x", -POSITION_MAX_M, POSITION_MAX_M,
            f"must be a finite trolley position within +-{POSITION_MAX_M:g} m")
    _within(trace, name, "y_l", 0.0, ROPE_MAX_M,
            f"must be a finite rope length in (0, {ROPE_MAX_M:g}] m", low_open=True)
    _within(trace, name, "y_theta", -math.pi / 2, math.pi / 2,
            "must be a finite swing angle within +-pi/2 rad (the load below the trolley)")
    u_max = crane.u_max * (1 + 1e-12)  # the limit as written, to the last bit
    for column in ("u_x", "u_l"):
        _within(trace, name, column, -u_max, u_max,
                f"must be a finite voltage within the crane's limit +-{crane.u_max:g} V")
    _within(trace, name, "load_mass", 0.0, MASS_MAX_KG,
            f"must be a load mass > 0 and <= {MASS_MAX_KG:g} kg", low_open=True)
    if "trip" in trace.index:
        trip = trace["trip"]
        _within(trace, name, "trip", 0.0, 2.0 ** 32 - 1, "must be a move number >= 0")
        whole = trip == np.round(trip)
        if not whole.all():
            row = int(np.argmin(whole))
            raise _refuse(name, "trip", row, float(trip[row]), "must be a whole move number")
