"""Twin of ``lspb.hpp``: the sample-exact LSPB trajectory of one axis.

``N_b`` samples of ``+a``, ``N_c`` of 0, ``N_b`` of ``-a``, planned so that the reference
model's forward-Euler integration lands on the distance (docs/algorithm.md "A move").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...errors import ConfigError

__all__ = ["CEIL_RTOL", "LspbPlan", "ceil_tol", "plan_lspb"]

#: Relative tolerance of the ``ceil`` used by the trajectory planner (docs/algorithm.md).
CEIL_RTOL = 1e-9


def ceil_tol(value: float, rtol: float = CEIL_RTOL) -> int:
    """Return ``ceil(value)``, taking a value within ``rtol`` (relative) of an integer as it.

    Parameters
    ----------
    value : float
        A finite, non-negative number.
    rtol : float, optional
        Relative tolerance (default 1e-9), so that ``0.09 / (0.0225 * 0.01)`` gives 400.

    Returns
    -------
    int
        The smallest integer ``n`` with ``n >= value * (1 - rtol)``, in effect.
    """
    nearest = round(value)
    if abs(value - nearest) <= rtol * abs(value):
        return int(nearest)
    return int(math.ceil(value))


@dataclass(frozen=True)
class LspbPlan:
    """A sample-exact linear-segment-with-parabolic-blends profile.

    The acceleration is ``+accel`` for ``n_blend`` samples, 0 for ``n_cruise`` samples, then
    ``-accel`` for ``n_blend`` samples, and 0 after. Its forward-Euler double integration
    (eq 14) covers the planned distance exactly and ends at zero velocity.

    Attributes
    ----------
    n_blend : int
        Blend samples ``N_b`` (at least 1).
    n_cruise : int
        Cruise samples ``N_c``.
    accel : float
        Signed blend acceleration ``a = D / (N_b (N_b + N_c) Ts^2)`` [m/s^2].
    """

    n_blend: int
    n_cruise: int
    accel: float

    @property
    def n_total(self) -> int:
        """Samples the profile lasts, ``2 N_b + N_c``."""
        return 2 * self.n_blend + self.n_cruise

    def acceleration(self, j: int) -> float:
        """Return the reference acceleration ``a_r(j)`` at sample ``j`` of the profile.

        Parameters
        ----------
        j : int
            Sample index counted from the start of the profile (negative: before it).

        Returns
        -------
        float
            ``+accel`` on ``[0, N_b)``, ``-accel`` on ``[N_b + N_c, 2 N_b + N_c)``, else 0.
        """
        if 0 <= j < self.n_blend:
            return self.accel
        decel_start = self.n_blend + self.n_cruise
        if decel_start <= j < decel_start + self.n_blend:
            return -self.accel
        return 0.0


def plan_lspb(distance: float, accel_max: float, speed_max: float, ts: float) -> LspbPlan:
    """Plan a sample-exact LSPB profile over ``distance`` (docs/algorithm.md "A move").

    Parameters
    ----------
    distance : float
        Signed distance ``D = target - p0`` [m].
    accel_max, speed_max : float
        Trajectory limits [m/s^2], [m/s], both > 0.
    ts : float
        Sample time [s], > 0.

    Returns
    -------
    LspbPlan
        ``N_b = ceil(v_m / (a_m Ts))``, ``N_c = max(ceil(|D| / (v_m Ts)) - N_b, 0)``; when
        ``N_c == 0`` the triangular profile ``N_b = max(ceil(sqrt(|D| / (a_m Ts^2))), 1)``;
        ``a = D / (N_b (N_b + N_c) Ts^2)`` (``a = 0`` when ``D == 0``). ``ceil`` uses the
        relative tolerance :data:`CEIL_RTOL`.

    Raises
    ------
    ConfigError
        If an argument is not finite or a limit / the sample time is not positive.

    Examples
    --------
    >>> plan_lspb(0.45, 0.0225, 0.09, 0.01)   # Table III, travel
    LspbPlan(n_blend=400, n_cruise=100, accel=0.0225)
    """
    for name, value in (("distance", distance), ("accel_max", accel_max),
                        ("speed_max", speed_max), ("ts", ts)):
        if not math.isfinite(value):
            raise ConfigError(f"plan_lspb: {name} must be finite, got {value}")
    if accel_max <= 0 or speed_max <= 0 or ts <= 0:
        raise ConfigError("plan_lspb: accel_max, speed_max and ts must be > 0")
    dist = abs(distance)
    n_blend = max(ceil_tol(speed_max / (accel_max * ts)), 1)
    n_total = ceil_tol(dist / (speed_max * ts))
    n_cruise = max(n_total - n_blend, 0)
    if n_cruise == 0:
        n_blend = max(ceil_tol(math.sqrt(dist / (accel_max * ts * ts))), 1)
    if distance == 0.0:
        accel = 0.0
    else:
        accel = distance / (n_blend * (n_blend + n_cruise) * ts * ts)
    return LspbPlan(n_blend=int(n_blend), n_cruise=int(n_cruise), accel=float(accel))
