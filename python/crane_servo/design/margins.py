"""Robustness margins of a design: how far the crane may be from its model before a loop fails.

Per axis the servo loop is linear in the crane's state and the observer's (the feedforward and
the computed disturbance enter from outside and cannot destabilise it). With the crane's axis
``(A_p, B_p)`` and the model's ``A, B``, ``K``, ``L``, regulation ``u = -K x_hat`` gives::

    [x  ]+   [ A_p        -B_p K       ] [x  ]
    [x^ ]  = [ L C    A - B K - L C    ] [x^ ]

whose eigenvalues are ``eig(A - B K)`` and ``eig(A - L C)`` when the crane is the design's
model (separation principle). The crane is not quite that model even when Table I is exact: it
integrates the velocity over a sample (the model's position row is the paper's forward Euler,
eq 12) and the hoist lifts the load's inertia too (``c_l m l''`` in eq 5). So
:func:`design_margins` reports the loop's poles on the crane the model describes (exact
zero-order hold, load inertia), and for each parameter of the axis (force per volt ``K``,
inertia ``J``, damping ``B``) the range of factors on its value over which the loop stays
stable (spectral radius < 1), and the largest input delay in samples it tolerates.
:meth:`Margins.warnings` says which are thin: less than :data:`THIN_FACTOR` either way, a pole
closer to the unit circle than :data:`THIN_POLE`, or no tolerance of a one-sample delay.
The travel loop is taken without the pendulum (swing damping is a loop of its own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..model.params import AxisParams
from .gains import AxisGains, Gains

__all__ = ["AxisMargins", "Margins", "design_margins", "loop_matrix", "THIN_FACTOR",
           "THIN_POLE", "PARAMETERS"]

#: Parameters whose error is scanned, as :class:`~crane_servo.model.params.AxisParams` fields.
PARAMETERS = ("K", "J", "B")
#: A tolerated factor range narrower than [1/THIN_FACTOR, THIN_FACTOR] is thin: an identified
#: model is within a few per cent, but the load, friction and the drive change by tens.
THIN_FACTOR = 1.5
#: A closed-loop pole of modulus above this is thin (it decays by less than 1 % per sample).
THIN_POLE = 0.99
#: Scanned factor range and resolution (log grid), and the largest delay tried [samples].
_FACTOR_SPAN = 100.0
_GRID = 200
_MAX_DELAY = 20


def plant_matrices(axis: AxisParams, ts: float, load_inertia: float = 0.0,
                   **factors: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization of an axis ``J q'' + B q' = K u``, position too.

    The design's model writes the position row as the paper does (``q+ = q + Ts v``); the crane
    integrates the velocity over the sample, so its position row is ``q+ = q + (1-a)/beta v +
    K/B (Ts - (1-a)/beta) u`` with ``beta = B / J``. The margins use this row for the crane.

    Parameters
    ----------
    axis : AxisParams
        The axis (its ``J``, ``B``, ``K``).
    ts : float
        Sample time [s].
    load_inertia : float
        Inertia the load adds to the axis (the hoist lifts ``c_l m``: eq (5)'s ``c_l m l''``).
    **factors : float
        Factors on ``J``, ``B``, ``K`` of the crane (1 when absent).

    Returns
    -------
    A_p, B_p : numpy.ndarray
        2x2 and 2x1.
    """
    J = axis.J * factors.get("J", 1.0) + load_inertia
    B = axis.B * factors.get("B", 1.0)
    K = axis.K * factors.get("K", 1.0)
    beta = B / J
    one_minus_a = -math.expm1(-beta * ts)
    A_p = np.array([[1.0, one_minus_a / beta], [0.0, 1.0 - one_minus_a]])
    B_p = np.array([[K / B * (ts - one_minus_a / beta)], [K / B * one_minus_a]])
    return A_p, B_p


def loop_matrix(g: AxisGains, A_p: np.ndarray, B_p: np.ndarray, delay: int = 0) -> np.ndarray:
    """The closed-loop matrix of one axis on a crane ``(A_p, B_p)`` with an input delay.

    Parameters
    ----------
    g : AxisGains
        The design of the axis (model ``A, B``, gains ``K, L``).
    A_p, B_p : numpy.ndarray
        The crane's discrete axis (2x2, 2x1), e.g. :func:`plant_matrices`, or ``g.A, g.B``
        for the design's own model.
    delay : int
        Samples between the controller's voltage and the crane (0: none).

    Returns
    -------
    numpy.ndarray
        ``(4 + delay) x (4 + delay)``: crane state, observer state, delayed voltages.
    """
    n = 4 + delay
    M = np.zeros((n, n))
    M[2:4, 0:2] = g.L @ g.C
    M[2:4, 2:4] = g.A - g.B @ g.K - g.L @ g.C  # the observer is fed the commanded voltage
    M[0:2, 0:2] = A_p
    if delay == 0:
        M[0:2, 2:4] = -B_p @ g.K
    else:  # u(k) = -K x_hat(k) enters a shift register; the crane gets u(k - delay)
        M[4, 2:4] = -g.K[0]
        for i in range(1, delay):
            M[4 + i, 4 + i - 1] = 1.0
        M[0:2, n - 1:n] = B_p
    return M


def _radius(M: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(M))))


@dataclass(frozen=True)
class AxisMargins:
    """Margins of one axis.

    Attributes
    ----------
    name : str
        ``"travel"`` or ``"hoist"``.
    design_poles : numpy.ndarray
        ``eig(A-BK)`` and ``eig(A-LC)``: the loop's poles on the design's own model.
    poles : numpy.ndarray
        The loop's poles on the crane the model describes (exact ZOH, load inertia).
    radius : float
        Their largest modulus.
    factors : dict of str to (float, float)
        Per parameter, the factor range ``(low, high)`` on its true value over which the loop
        stays stable (``0`` / ``inf`` when stable over the whole scanned span of 1/100..100).
    max_delay : int
        The largest input delay [samples] the loop tolerates (up to 20).
    """

    name: str
    design_poles: np.ndarray
    poles: np.ndarray
    radius: float
    factors: dict[str, tuple[float, float]]
    max_delay: int

    def warnings(self) -> list[str]:
        """The margins that are thin, as sentences (empty when none is)."""
        out = []
        for p, (lo, hi) in self.factors.items():
            if lo > 1 / THIN_FACTOR or hi < THIN_FACTOR:
                out.append(f"{self.name}: thin margin on {p}: the loop is stable only for "
                           f"{_fmt_range(lo, hi)} of the model's value")
        if self.radius > THIN_POLE:
            out.append(f"{self.name}: a closed-loop pole of modulus {self.radius:.4f} > "
                       f"{THIN_POLE}: slow, and near instability")
        if self.max_delay < 1:
            out.append(f"{self.name}: the loop does not tolerate a one-sample input delay")
        return out


@dataclass(frozen=True)
class Margins:
    """Margins of both axes of a design."""

    travel: AxisMargins
    hoist: AxisMargins

    def axes(self) -> tuple[AxisMargins, AxisMargins]:
        """Return ``(travel, hoist)``."""
        return (self.travel, self.hoist)

    def warnings(self) -> list[str]:
        """Every thin margin of both axes."""
        return self.travel.warnings() + self.hoist.warnings()

    def summary(self) -> str:
        """A short table: poles on the model, tolerated parameter errors, delay."""
        lines = ["margins (loop with observer on the crane the model describes; factors on "
                 "its parameters that keep it stable):"]
        for m in self.axes():
            tol = "  ".join(f"{p} {_fmt_range(*m.factors[p])}" for p in PARAMETERS)
            lines.append(f"{m.name:>8}: |poles| <= {m.radius:.4f}   {tol}   "
                         f"delay <= {m.max_delay}{'+' if m.max_delay >= _MAX_DELAY else ''} "
                         f"samples")
        warnings = self.warnings()
        lines += [f"warning: {w}" for w in warnings] or ["margins: none thin"]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready data (infinite bounds as None)."""
        def bound(v: float) -> float | None:
            return None if not np.isfinite(v) else float(v)

        return {m.name: {"radius": m.radius,
                         "poles": [[float(z.real), float(z.imag)] for z in m.poles],
                         "design_poles": [[float(z.real), float(z.imag)]
                                          for z in m.design_poles],
                         "factors": {p: [bound(lo), bound(hi)] for p, (lo, hi)
                                     in m.factors.items()},
                         "max_delay": m.max_delay} for m in self.axes()}


def _fmt_range(lo: float, hi: float) -> str:
    left = "0" if lo == 0 else f"{lo:.3g}"
    right = "inf" if not np.isfinite(hi) else f"{hi:.3g}"
    return f"x[{left}, {right}]"


def _edge(stable_at: Callable[[float], bool], direction: float) -> float:
    """The factor (from 1 toward ``direction``: 1/100 or 100) where stability is first lost,
    found on a log grid and refined by bisection; 0 or inf when never lost."""
    grid = np.geomspace(1.0, direction, _GRID)
    for i in range(1, len(grid)):
        if not stable_at(float(grid[i])):
            good, bad = float(grid[i - 1]), float(grid[i])
            for _ in range(40):
                mid = float(np.sqrt(good * bad))
                good, bad = (mid, bad) if stable_at(mid) else (good, mid)
            return good
    return 0.0 if direction < 1 else float("inf")


def _axis_margins(g: AxisGains, params: AxisParams, ts: float,
                  load_inertia: float) -> AxisMargins:
    design_poles = np.concatenate([g.closed_loop_poles, g.observer_poles])
    poles = np.linalg.eigvals(loop_matrix(g, *plant_matrices(params, ts, load_inertia)))
    factors = {}
    for p in PARAMETERS:
        def stable_at(f: float, p: str = p) -> bool:
            return _radius(loop_matrix(g, *plant_matrices(params, ts, load_inertia,
                                                          **{p: f}))) < 1.0

        factors[p] = (_edge(stable_at, 1 / _FACTOR_SPAN), _edge(stable_at, _FACTOR_SPAN))
    A_p, B_p = plant_matrices(params, ts, load_inertia)
    delay = 0
    while delay < _MAX_DELAY and _radius(loop_matrix(g, A_p, B_p, delay + 1)) < 1.0:
        delay += 1
    return AxisMargins(g.name, design_poles, poles, float(np.max(np.abs(poles))), factors,
                       delay)


def design_margins(gains: Gains) -> Margins:
    """Compute the margins of a design on its own model.

    Parameters
    ----------
    gains : Gains
        The design (its model is ``gains.crane``).

    Returns
    -------
    Margins
        Poles, tolerated parameter factors and input delay per axis.
    """
    crane = gains.crane
    # The load adds inertia to the hoist (c_l m l'' of eq 5); to the travel only c_x m S^2.
    return Margins(travel=_axis_margins(gains.travel, crane.travel, gains.ts, 0.0),
                   hoist=_axis_margins(gains.hoist, crane.hoist, gains.ts,
                                       crane.hoist.c * crane.mass))
