"""Figures of a trip beyond :class:`~crane_servo.experiments.metrics.TripMetrics`, the same
code for every controller: swing left over the last second, settling of the swing to one
encoder count after t_f, energy ``sum u^2 Ts``, share of saturated samples."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .trace import Trace

__all__ = ["SwingMetrics", "swing_metrics"]


@dataclass(frozen=True)
class SwingMetrics:
    """Extra figures of one trip (angles in degrees, times in s, energy in V^2 s).

    Attributes
    ----------
    trip : int
        Trip number.
    residual_last_second_deg : float
        Largest |theta| over the trip's last second.
    swing_settling_s : float
        Time after t_f from which |theta| stays within one encoder count to the trip's end;
        0 if it already is at t_f, ``inf`` if it is not at the trip's end.
    energy_x_v2s, energy_l_v2s : float
        ``sum u^2 Ts`` of each axis over the trip.
    saturated_fraction : float
        Share of the trip's samples with either voltage at its limit.
    """

    trip: int
    residual_last_second_deg: float
    swing_settling_s: float
    energy_x_v2s: float
    energy_l_v2s: float
    saturated_fraction: float


def swing_metrics(trip: int, rows: Trace, ts: float, n_final: int, swing_count: float,
                  u_max: float) -> SwingMetrics:
    """Compute the extra figures of one trip from its trace rows.

    Parameters
    ----------
    trip : int
        Trip number.
    rows : Trace
        The trip's rows (true plant ``theta``, applied ``u_x``, ``u_l``, trip sample ``j``).
    ts : float
        Sample time [s].
    n_final : int
        t_f in samples.
    swing_count : float
        One encoder count of theta [rad].
    u_max : float
        Voltage limit [V].
    """
    theta = np.abs(rows["theta"])
    j = rows["j"]
    last = j >= j.max() + 1 - round(1.0 / ts)
    outside = np.flatnonzero((j >= n_final) & (theta > swing_count))
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == len(theta) - 1:
        settling = math.inf
    else:
        settling = float((j[outside[-1]] + 1 - n_final) * ts)
    u_x, u_l = rows["u_x"], rows["u_l"]
    saturated = (np.abs(u_x) >= u_max) | (np.abs(u_l) >= u_max)
    return SwingMetrics(
        trip=int(trip),
        residual_last_second_deg=float(np.degrees(theta[last].max())),
        swing_settling_s=settling,
        energy_x_v2s=float(np.sum(u_x ** 2) * ts),
        energy_l_v2s=float(np.sum(u_l ** 2) * ts),
        saturated_fraction=float(np.mean(saturated)),
    )
