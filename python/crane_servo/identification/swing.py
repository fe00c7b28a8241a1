"""The swing's effective rope length, from the free swings of the travel log.

While the trolley stands still (the swing a stop left behind rings during the dwell) the load
is a pendulum ``l_e theta'' + g sin(theta) = 0`` whose length ``l_e`` may differ from the
measured rope length ``l`` by an offset (the load's centre of mass below the rope's end, a
hook). :func:`rope_offset` fits ``l_e`` to every such interval (each with its own initial
angle and rate) by ``least_squares`` on the measured angle and returns ``l_e - l``.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import scipy.optimize

from .estimate import Z95, LogData

__all__ = ["free_swings", "rope_offset"]


def free_swings(log: LogData, min_length: int = 100, min_swing: float = 0.01
                ) -> list[tuple[int, int]]:
    """Intervals ``[start, stop)`` where neither axis moves and the load swings.

    Parameters
    ----------
    log : LogData
        A travel log.
    min_length : int
        Shortest interval [samples].
    min_swing : float
        Smallest swing amplitude in the interval [rad].
    """
    # Still: the speed over 10 samples below 3 mm/s on both axes (encoder jitter of a
    # count or two stays below it).
    still = np.zeros(len(log.y), dtype=bool)
    w = 5
    speed = np.max(np.abs(log.y[2 * w:, :2] - log.y[:-2 * w, :2]), axis=1) / (2 * w * log.ts)
    still[w:-w] = speed < 3e-3
    out = []
    k, n = 0, len(still)
    while k < n:
        if not still[k]:
            k += 1
            continue
        start = k
        while k < n and still[k]:
            k += 1
        if k - start >= min_length and np.max(np.abs(log.y[start:k, 2])) > min_swing:
            out.append((start + 5, k))  # the first samples may still carry the stop
    return out


def _pendulum(le: float, g: float, th0: float, om0: float, ts: float, n: int) -> np.ndarray:
    """Angles of ``le theta'' + g sin(theta) = 0`` at n samples (RK4, 4 substeps)."""
    out = np.empty(n)
    th, om = th0, om0
    h = ts / 4.0
    k = g / le
    for i in range(n):
        out[i] = th
        for _ in range(4):
            k1t, k1o = om, -k * math.sin(th)
            k2t, k2o = om + 0.5 * h * k1o, -k * math.sin(th + 0.5 * h * k1t)
            k3t, k3o = om + 0.5 * h * k2o, -k * math.sin(th + 0.5 * h * k2t)
            k4t, k4o = om + h * k3o, -k * math.sin(th + h * k3t)
            th += h / 6.0 * (k1t + 2 * k2t + 2 * k3t + k4t)
            om += h / 6.0 * (k1o + 2 * k2o + 2 * k3o + k4o)
    return out


def rope_offset(logs: Sequence[LogData], gravity: float) -> tuple[float, float] | None:
    """Fit the effective rope length to the free swings; return ``(offset, ci95)`` [m].

    Returns None when the logs have no free swing (:func:`free_swings`).
    """
    pieces = [(lg, a, b) for lg in logs for a, b in free_swings(lg)]
    if not pieces:
        return None
    pieces = pieces[:6]  # a few rings suffice, and keep the fit quick
    l_meas = float(np.mean([np.mean(lg.y[a:b, 1]) for lg, a, b in pieces]))
    z0 = [l_meas]
    for lg, a, b in pieces:
        th = lg.y[a:b, 2]
        z0 += [th[0], (th[1] - th[0]) / lg.ts]

    def residuals(z: np.ndarray) -> np.ndarray:
        out = []
        for i, (lg, a, b) in enumerate(pieces):
            sim = _pendulum(z[0], gravity, z[1 + 2 * i], z[2 + 2 * i], lg.ts, b - a)
            out.append(sim - lg.y[a:b, 2])
        return np.concatenate(out)

    res = scipy.optimize.least_squares(residuals, np.array(z0), x_scale="jac")
    dof = max(1, len(res.fun) - len(res.x))
    s2 = float(res.fun @ res.fun) / dof
    try:
        var = float(np.linalg.inv(res.jac.T @ res.jac)[0, 0] * s2)
    except np.linalg.LinAlgError:
        return None
    return float(res.x[0] - l_meas), float(Z95 * math.sqrt(max(var, 0.0)))
