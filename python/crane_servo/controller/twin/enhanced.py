"""Twin of ``enhanced.hpp``: the parts of the enhanced mode (docs/enhanced_mode.md).

:class:`Cubic`, the shaping's half-split (:func:`shaping_half`) and the Taylor ``sincos``;
the shaped plan is in :class:`.LspbReference`, the swing observer in :class:`.TwinController`.
"""

from __future__ import annotations

import math

__all__ = ["Cubic", "SHAPING_HALF_MAX", "START_LAG_FRACTION", "shaping_half"]

#: Enhanced mode: a quarter of the pendulum period is ``QUARTER_PERIOD sqrt(l / g)``.
_QUARTER_PERIOD = 0.5 * math.pi

#: Enhanced mode: bound on the shaping's half-split [samples] (a 2.3 m rope at Ts = 10 ms).
SHAPING_HALF_MAX = 120

#: Enhanced mode: fraction of the first acceleration step delayed by half a pendulum period.
START_LAG_FRACTION = 0.25

# The last step's split lags by 2/5 of a quarter period (0.1 T; a centred split lags T/4):
# the swing at t_f is a/(2g) (1 - cos(2 pi 0.1)), about 0.1 a/g, for a velocity of
# 0.15 a T left to the t_p correction.


def _sincos(theta: float) -> tuple[float, float]:
    """Enhanced mode: sin and cos by their Taylor polynomials (``enhanced::sincos``)."""
    t = theta * theta
    s = theta * (1.0 + t * (-1.0 / 6.0 + t * (1.0 / 120.0)))
    c = 1.0 + t * (-0.5 + t * (1.0 / 24.0 + t * (-1.0 / 720.0)))
    return s, c


def shaping_half(rope: float, gravity: float, ts: float) -> int:
    """Return a quarter of the pendulum period ``(pi/2) sqrt(l/g)`` in samples, rounded.

    Parameters
    ----------
    rope, gravity, ts : float
        Rope length [m], g [m/s^2], sample time [s].

    Returns
    -------
    int
        At most :data:`SHAPING_HALF_MAX`.
    """
    return min(int(_QUARTER_PERIOD * math.sqrt(rope / gravity) / ts + 0.5), SHAPING_HALF_MAX)


class Cubic:
    """Enhanced mode: the smooth correction's profile planned with closed-form sums, as a cubic.

    ``enhanced::Cubic`` of ``enhanced.hpp``, operation for operation: the sums
    ``s0 = 1 + (n-1)(2n-1)/(6n)``, ``s1 = (n^2-1)/(6n)``, ``s2 = 0``,
    ``w0 = (n-1) s0 - (n^2-1)/12``, ``w1 = (n^2-1)(n-2)/(12n)``,
    ``w2 = (n^2-1)(n^2-4)/(60 n^2)`` of :class:`.SmoothCorrection`, and
    ``a(s) = c0 + c1 s + c2 s^2 + c3 s^3``, ``s = i/n``.
    """

    __slots__ = ("c0", "c1", "c2", "c3", "inv_n", "n")

    def __init__(self) -> None:
        self.c0 = self.c1 = self.c2 = self.c3 = self.inv_n = 0.0
        self.n = 0

    def plan(self, n: int, ts: float, p0: float, v0: float, a0: float, target: float) -> None:
        """Plan ``n >= 4`` samples from ``(p0, v0)``, acceleration ``a0``, to ``(target, 0)``."""
        if n < 4:
            return
        nn = float(n)
        m = nn * nn - 1.0
        s0 = 1.0 + (nn - 1.0) * (2.0 * nn - 1.0) / (6.0 * nn)
        s1 = m / (6.0 * nn)
        w0 = (nn - 1.0) * s0 - m / 12.0
        w1 = m * (nn - 2.0) / (12.0 * nn)
        w2 = m * (nn * nn - 4.0) / (60.0 * nn * nn)
        rhs1 = -v0 / ts - a0 * s0
        rhs2 = (target - p0 - nn * ts * v0) / (ts * ts) - a0 * w0
        a = rhs1 / s1
        b = (s1 * rhs2 - rhs1 * w1) / (s1 * w2)
        self.c0 = a0
        self.c1 = -2.0 * a0 + a + b
        self.c2 = a0 - a - 3.0 * b
        self.c3 = 2.0 * b
        self.inv_n = 1.0 / nn
        self.n = n

    def at(self, i: int) -> float:
        """``a(i)``; 0 from ``i = n`` on."""
        if i >= self.n:
            return 0.0
        x = float(i) * self.inv_n
        return self.c0 + x * (self.c1 + x * (self.c2 + x * self.c3))
