"""Twin of ``smooth_correction.hpp``: the smooth t_p correction of the travel reference.

The floating-point plan (the 2x2 solve over the n-term sums), operation for operation;
docs/algorithm.md "A move".
"""

from __future__ import annotations

__all__ = ["SmoothCorrection"]


class SmoothCorrection:
    """The smooth t_p correction of the travel reference (``smooth_correction.hpp``).

    Over ``n`` samples, ``a(i) = a0 (1-s)^2 + A s (1-s) + B s (1-s) (1-2s)`` with ``s = i/n``,
    ``A`` and ``B`` from the landing conditions of the forward-Euler reference model:
    ``v0 + Ts sum a = 0`` and ``p0 + n Ts v0 + Ts^2 sum (n-1-i) a(i) = target``.
    """

    __slots__ = ("a0", "a", "b", "n")

    def __init__(self) -> None:
        self.a0 = self.a = self.b = 0.0
        self.n = 0

    @staticmethod
    def _shapes(i: int, n: int) -> tuple[float, float, float]:
        s = i / n
        u = 1.0 - s
        f1 = s * u
        return u * u, f1, f1 * (1.0 - 2.0 * s)

    def plan(self, n: int, ts: float, p0: float, v0: float, a0: float, target: float) -> None:
        """Plan ``n >= 4`` samples from ``(p0, v0)``, acceleration ``a0``, to ``(target, 0)``."""
        s0 = s1 = s2 = w0 = w1 = w2 = 0.0
        for i in range(n):
            f0, f1, f2 = self._shapes(i, n)
            weight = float(n - 1 - i)
            s0 += f0
            s1 += f1
            s2 += f2
            w0 += weight * f0
            w1 += weight * f1
            w2 += weight * f2
        rhs1 = -v0 / ts - a0 * s0
        rhs2 = (target - p0 - n * ts * v0) / (ts * ts) - a0 * w0
        det = s1 * w2 - s2 * w1
        self.a0 = a0
        self.a = (rhs1 * w2 - s2 * rhs2) / det
        self.b = (s1 * rhs2 - rhs1 * w1) / det
        self.n = n

    def acceleration(self, i: int) -> float:
        """``a(i)``; 0 from ``i = n`` on."""
        if i >= self.n:
            return 0.0
        f0, f1, f2 = self._shapes(i, self.n)
        return self.a0 * f0 + self.a * f1 + self.b * f2
