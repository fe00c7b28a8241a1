"""ZV and ZVD input shapers (Singer-Seering) for a sampled reference, and the shaped move.

A shaper is a set of impulses ``A_i`` at sample delays ``n_i`` (weights sum to 1). Convolved
with the trolley's reference acceleration, it leaves no residual vibration of a linear
pendulum at the design frequency ``w``: ``sum_i A_i z^(n_i) = 0`` at ``z = exp(j w Ts)``.
The continuous-time ZV puts its second impulse at half a period, which is rarely a whole
number of samples; rounding the delay leaves a residual. The discrete form used here splits
that impulse over the two samples around the half period (three impulses at ``0, m, m+1``)
and solves for the weights so that the zero lies exactly at ``exp(j w Ts)``: the residual is
zero to rounding for the zero-order-held acceleration the servo tracks. ZVD is ZV convolved
with itself (a double zero: also insensitive to first order in the frequency).

:func:`shaped_travel_acceleration` builds a whole move's shaped travel acceleration: the
paper's LSPB planned over ``n_final`` minus the shaper's length (so that the shaped move still
ends at t_f, like the paper's), shaped with the pendulum frequency ``sqrt(g / l)`` of the rope
length at the trip's start, or of the hoist reference at every sample (``follow_rope``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ConfigError
from ..twin import LspbPlan, ceil_tol, plan_lspb

__all__ = ["Shaper", "zv_shaper", "zvd_shaper", "design_shaper", "residual_vibration",
           "fit_lspb", "shaped_travel_acceleration"]


@dataclass(frozen=True)
class Shaper:
    """Impulses of an input shaper on the sample grid.

    Attributes
    ----------
    delays : tuple of int
        Sample delays ``n_i`` (increasing, the first is 0).
    weights : tuple of float
        Impulse weights ``A_i`` (positive, sum 1).
    """

    delays: tuple[int, ...]
    weights: tuple[float, ...]

    @property
    def span(self) -> int:
        """Samples the shaper adds to a profile (its last delay)."""
        return self.delays[-1]

    def apply(self, accel: np.ndarray) -> np.ndarray:
        """Return ``accel`` convolved with the impulses (``len(accel) + span`` samples)."""
        out = np.zeros(len(accel) + self.span)
        for n, w in zip(self.delays, self.weights):
            out[n:n + len(accel)] += w * accel
        return out


def zv_shaper(omega: float, ts: float) -> Shaper:
    """Discrete ZV shaper for an undamped mode of ``omega`` rad/s at sample time ``ts``.

    Parameters
    ----------
    omega : float
        Design frequency [rad/s], with ``omega ts < pi / 2`` (at least 4 samples a period).
    ts : float
        Sample time [s].

    Returns
    -------
    Shaper
        Impulses at ``0, m, m+1`` with ``m = floor(pi / (omega ts))`` (two impulses when the
        half period is a whole number of samples).

    Raises
    ------
    ConfigError
        If ``omega`` or ``ts`` is not positive and finite or the mode is too fast.
    """
    if not (math.isfinite(omega) and math.isfinite(ts) and omega > 0 and ts > 0):
        raise ConfigError(f"zv_shaper: omega and ts must be > 0, got {omega}, {ts}")
    phi = omega * ts
    if phi >= math.pi / 2:
        raise ConfigError(f"zv_shaper: mode of {omega:.4g} rad/s too fast for Ts = {ts:g} s")
    half = math.pi / phi
    m = int(math.floor(half))
    if abs(half - round(half)) <= 1e-12 * half:
        return Shaper((0, int(round(half))), (0.5, 0.5))
    # A0 + A1 z^m + A2 z^(m+1) = 0 (real, imaginary parts) and A0 + A1 + A2 = 1; A0 taken
    # out by the sum, the 2 x 2 rest by Cramer's rule (as input_shaper.hpp)
    cm, sm = math.cos(m * phi), math.sin(m * phi)
    cm1, sm1 = math.cos((m + 1) * phi), math.sin((m + 1) * phi)
    det = (cm - 1.0) * sm1 - (cm1 - 1.0) * sm
    a1 = -sm1 / det
    a2 = sm / det
    return Shaper((0, m, m + 1), (1.0 - a1 - a2, a1, a2))


def zvd_shaper(omega: float, ts: float) -> Shaper:
    """Discrete ZVD shaper: :func:`zv_shaper` convolved with itself (see there)."""
    zv = zv_shaper(omega, ts)
    weights: dict[int, float] = {}
    for n1, w1 in zip(zv.delays, zv.weights):
        for n2, w2 in zip(zv.delays, zv.weights):
            weights[n1 + n2] = weights.get(n1 + n2, 0.0) + w1 * w2
    delays = tuple(sorted(weights))
    return Shaper(delays, tuple(weights[n] for n in delays))


def design_shaper(kind: str, rope: float, gravity: float, ts: float) -> Shaper:
    """Shaper ``kind`` (``"zv"`` or ``"zvd"``) for a pendulum of length ``rope`` [m]."""
    if kind not in ("zv", "zvd"):
        raise ConfigError(f"unknown shaper {kind!r} (zv or zvd)")
    if not (math.isfinite(rope) and rope > 0):
        raise ConfigError(f"shaper: rope length must be > 0, got {rope}")
    omega = math.sqrt(gravity / rope)
    return zv_shaper(omega, ts) if kind == "zv" else zvd_shaper(omega, ts)


def residual_vibration(accel: np.ndarray, rope: float, gravity: float, ts: float) -> float:
    """Swing amplitude [rad] a linear pendulum keeps after the zero-order-held ``accel``.

    The pendulum ``l theta'' + g theta = -x''`` starts at rest; the result is the amplitude
    ``sqrt(theta^2 + (omega'/w)^2)`` after the last sample (exact discretisation).

    Parameters
    ----------
    accel : numpy.ndarray
        Trolley acceleration per sample [m/s^2].
    rope, gravity, ts : float
        Rope length [m], g [m/s^2], sample time [s].
    """
    w = math.sqrt(gravity / rope)
    c, s = math.cos(w * ts), math.sin(w * ts)
    # one sample of theta'' = -w^2 theta - a/l under a held a: rotation plus forced part
    ad = np.array([[c, s / w], [-w * s, c]])
    bd = -np.array([(1.0 - c) / (w * w), s / w]) / rope
    state = np.zeros(2)
    for a in np.asarray(accel, dtype=float):
        state = ad @ state + bd * a
    return float(math.hypot(state[0], state[1] / w))


def fit_lspb(distance: float, accel_max: float, speed_max: float, ts: float,
             n_max: int) -> LspbPlan:
    """The paper's LSPB (:func:`plan_lspb`), or one of at most ``n_max`` samples.

    A profile that does not fit keeps the speed limit and raises the acceleration (a shorter
    blend); if even the cruise at the speed limit does not fit, it becomes triangular.
    """
    plan = plan_lspb(distance, accel_max, speed_max, ts)
    if plan.n_total <= n_max:
        return plan
    if n_max < 2:
        raise ConfigError(f"shaped move: no room for the travel profile ({n_max} samples)")
    n_sum = max(ceil_tol(abs(distance) / (speed_max * ts)), 1)  # N_b + N_c at v_max
    if n_sum < n_max <= 2 * n_sum:
        n_blend, n_cruise = n_max - n_sum, 2 * n_sum - n_max
    else:
        n_blend, n_cruise = n_max // 2, n_max % 2
    accel = distance / (n_blend * (n_blend + n_cruise) * ts * ts) if distance else 0.0
    return LspbPlan(n_blend, n_cruise, float(accel))


def _profile(plan: LspbPlan, n: int, start: int = 0) -> np.ndarray:
    """``plan``'s acceleration over ``n`` samples, starting at sample ``start``."""
    return np.array([plan.acceleration(j - start) for j in range(n)])


def shaped_travel_acceleration(kind: str, distance: float, hoist_length: Any, *,
                               accel_max: float, speed_max: float, gravity: float, ts: float,
                               n_final: int, follow_rope: bool) -> np.ndarray:
    """Shaped travel acceleration of one move, ``n_final`` samples, landing on ``distance``.

    Parameters
    ----------
    kind : {"zv", "zvd"}
        Shaper.
    distance : float
        Travel distance [m].
    hoist_length : numpy.ndarray or HoistSchedule
        Rope length of the hoist reference at each sample of the move (``n_final`` values),
        or the move's :class:`~crane_servo.controller.baselines.reference.HoistSchedule`.
    accel_max, speed_max : float
        Travel limits of the unshaped LSPB.
    gravity, ts : float
        g [m/s^2] and the sample time [s].
    n_final : int
        t_f in samples: the shaped move ends by then.
    follow_rope : bool
        False: one shaper for the rope length at the start. True: each sample's
        acceleration is spread with the shaper of that sample's rope length (weights sum to
        1 at every sample, so the velocity still ends at 0), and the whole profile is scaled
        so that the forward-Euler reference lands exactly on ``distance``.
    """
    lengths = np.asarray(getattr(hoist_length, "lengths", hoist_length), dtype=float)
    if not follow_rope:
        shaper = design_shaper(kind, float(lengths[0]), gravity, ts)
        plan = fit_lspb(distance, accel_max, speed_max, ts, n_final - shaper.span)
        return shaper.apply(_profile(plan, n_final - shaper.span))
    shapers = [design_shaper(kind, float(length), gravity, ts) for length in lengths]
    span = max(s.span for s in shapers)
    n_in = n_final - span
    plan = fit_lspb(distance, accel_max, speed_max, ts, n_in)
    out = np.zeros(n_final)
    for k, a in enumerate(_profile(plan, n_in)):
        if a:
            for n, w in zip(shapers[k].delays, shapers[k].weights):
                out[k + n] += w * a
    # x(N) = Ts^2 sum (N-1-j) a(j) for the Euler reference from rest; scale to land exactly
    reach = ts * ts * float(np.dot(np.arange(n_final - 1, -1, -1, dtype=float), out))
    return out * (distance / reach) if reach else out
