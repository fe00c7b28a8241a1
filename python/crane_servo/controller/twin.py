"""Pure-Python twin of the crane_servo controller.

This module restates ``docs/algorithm.md`` (the step, sample by sample) in plain Python so that
the C++ library can be cross-checked against it. It follows the contract's order of operations
and formulas literally; it is written from the paper (eqs 13-20, Steps 1-4 of Section IV-A) and
that contract, not from the C++ code.

The controller is made of the five parts of the paper's Fig. 2, one small method each:

* reference model (eqs 14-15): :meth:`LspbReference.advance`;
* observer (eq 16): :meth:`TwinController._observer_update`;
* computed disturbance (eqs 4, 5, 17): :meth:`TwinController._computed_disturbance`;
* feedforward (eqs 18-20): :meth:`TwinController._feedforward`;
* state feedback (eq 13): :meth:`TwinController._feedback`;
* swing damping (theorem condition iv): :meth:`TwinController._command_accelerations`;

plus the reference source the servo law tracks (``reference_source.hpp``): the paper's
:class:`LspbReference` (:func:`plan_lspb`, the t_p correction, paper or
:class:`SmoothCorrection`), or a user's :class:`ReferenceSample` per step
(:meth:`TwinController.step_with_reference`).

Like the C ABI, a measurement fault is a *state*, not an exception: :meth:`TwinController.step`
then commands 0 V and reports the fault bits in its signals until :meth:`TwinController.reset`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigError, CraneServoError
from ..types.config import (TRAVEL_LIMIT_M, AxisConfig, ControllerConfig, ControllerMode,
                            CorrectionMode, Fault, Flag, HoistZone, Phase, Status)
from ..types.config_rules import validate_config
from ..validation import PLAIN_FLOATS, flag, real

__all__ = [
    "Cubic",
    "LspbPlan",
    "plan_lspb",
    "ceil_tol",
    "TwinController",
    "ReferenceSample",
    "LspbReference",
    "SmoothCorrection",
    "SIGNAL_NAMES",
]

#: Relative tolerance of the ``ceil`` used by the trajectory planner (docs/algorithm.md).
CEIL_RTOL = 1e-9

#: Keys of the signals dict returned by :meth:`TwinController.step`, in trace order.
SIGNAL_NAMES: tuple[str, ...] = (
    "sample", "phase", "faults", "flags",
    "y_x", "y_l", "y_theta", "dtheta",
    "a_xr", "a_lr", "u_cx", "u_cl",
    "x_rm", "v_xrm", "l_rm", "v_lrm",
    "xhat_x", "xhat_vx", "xhat_l", "xhat_vl",
    "fd_hat_x", "fd_hat_l",
    "u_ff_x", "u_ff_l", "u_fb_x", "u_fb_l",
    "u_raw_x", "u_raw_l", "u_x", "u_l",
)

_INT_SIGNALS = ("sample", "phase", "faults", "flags")


# --------------------------------------------------------------------------------------------
# Trajectory planning
# --------------------------------------------------------------------------------------------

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


# --------------------------------------------------------------------------------------------
# Reference sources
# --------------------------------------------------------------------------------------------

#: Largest sample index; the index saturates there while the controller holds.
MAX_SAMPLE = 2 ** 32 - 1


@dataclass(slots=True)
class ReferenceSample:
    """What the servo law tracks in one step (``reference_source.hpp``).

    Attributes
    ----------
    x_rm, v_xrm, l_rm, v_lrm : float
        Reference state per axis [m, m/s].
    a_xr, a_lr : float
        Reference accelerations (feedforward) [m/s^2].
    phase : Phase
        Reported in the signals; it sets the MOVING / CORRECTION flags.
    swing_damping : bool
        Whether ``u_cx = a_xr + k_theta dtheta / cos(theta)`` in this step.
    sample : int
        Sample index reported in the signals.
    """

    x_rm: float
    v_xrm: float
    l_rm: float
    v_lrm: float
    a_xr: float = 0.0
    a_lr: float = 0.0
    phase: Phase = Phase.IDLE
    swing_damping: bool = False
    sample: int = 0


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


class Cubic:
    """Enhanced mode: the smooth correction's profile planned with closed-form sums, as a cubic.

    ``enhanced::Cubic`` of ``enhanced.hpp``, operation for operation: the sums
    ``s0 = 1 + (n-1)(2n-1)/(6n)``, ``s1 = (n^2-1)/(6n)``, ``s2 = 0``,
    ``w0 = (n-1) s0 - (n^2-1)/12``, ``w1 = (n^2-1)(n-2)/(12n)``,
    ``w2 = (n^2-1)(n^2-4)/(60 n^2)`` of :class:`SmoothCorrection`, and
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


class LspbReference:
    """The paper's reference source: the reference model driven by the LSPB of a move.

    Eq (14) integrated with the command accelerations of each step, the sample-exact LSPB
    trajectories of a move, and the t_p correction of the travel reference, either the
    paper's (Steps 1-3) or the smooth one (:class:`SmoothCorrection`).
    """

    def __init__(self, config: ControllerConfig) -> None:
        self._config = config
        self._ts = float(config.ts)
        self._n_final = int(config.n_final)
        self._n_correction = int(config.n_correction)
        self._smooth = CorrectionMode(config.correction) == CorrectionMode.SMOOTH
        # Enhanced mode: the plan (LSPB, then rest at the target) is kept apart from the
        # reference model, which the swing regulator moves and pulls back to it.
        self._enhanced = ControllerMode(config.mode) == ControllerMode.ENHANCED
        # reach of a split step: twice the half-split of the longest rope (a longer one faults)
        self._reach = 2 * shaping_half(float(config.rope_max), float(config.gravity), self._ts)
        self._first = SmoothCorrection()
        self._second = SmoothCorrection()
        self.reset(0.0, 0.0)

    def reset(self, x0: float, l0: float) -> None:
        """Reference state ``[x0, 0, l0, 0]``, no move, index 0."""
        self.x_rm, self.v_xrm, self.l_rm, self.v_lrm = float(x0), 0.0, float(l0), 0.0
        self.moving = False
        self.j = 0
        self.x_plan, self.v_plan = self.x_rm, 0.0
        self._x_target = float(x0)
        self._plan_x = LspbPlan(1, 0, 0.0)
        self._plan_l = LspbPlan(1, 0, 0.0)
        self._hoist_start = 0

    def start(self, x_target: float, l_target: float, zone: HoistZone) -> None:
        """Plan both axes from the reference position (see :meth:`TwinController.start_move`)."""
        cfg = self._config
        plan_x = plan_lspb(float(x_target) - self.x_rm, cfg.travel.accel_max,
                           cfg.travel.speed_max, self._ts)
        plan_l = plan_lspb(float(l_target) - self.l_rm, cfg.hoist.accel_max,
                           cfg.hoist.speed_max, self._ts)
        for name, plan in (("travel", plan_x), ("hoist", plan_l)):
            if plan.n_total > self._n_final:
                raise ConfigError(f"move refused: {name} profile needs {plan.n_total} samples, "
                                  f"more than n_final = {self._n_final}")
        self._plan_x = plan_x
        self._plan_l = plan_l
        self._hoist_start = 0 if zone == HoistZone.ACCELERATING else self._n_final - plan_l.n_total
        self._x_target = float(x_target)
        self.j = 0
        self.moving = True
        self.x_plan, self.v_plan = self.x_rm, self.v_xrm
        self._correction = Cubic()
        self._catch_up = Cubic()
        # the start is shaped if the first blend leaves room to catch the lag up
        h0 = shaping_half(self.l_rm, self._config.gravity, self._ts)
        self._start_half = h0 if self._enhanced and 4 * h0 <= plan_x.n_blend else 0

    def _phase(self) -> Phase:
        if not self.moving:
            return Phase.IDLE
        return Phase.MOTION if self.j < self._n_final else Phase.CORRECTION

    def held(self) -> ReferenceSample:
        """The state as held, nothing applied (what a faulted step reports)."""
        return ReferenceSample(self.x_rm, self.v_xrm, self.l_rm, self.v_lrm,
                               phase=self._phase(), sample=self.j)

    def sample(self) -> ReferenceSample:
        """The reference of the coming step (the paper's correction applied before use)."""
        j = self.j
        phase = self._phase()
        if not self.moving:
            return ReferenceSample(self.x_rm, self.v_xrm, self.l_rm, self.v_lrm, sample=j)
        a_xr = self._plan_x.acceleration(j)
        a_lr = self._plan_l.acceleration(j - self._hoist_start)
        v_xrm = self.v_xrm
        half = self._n_correction // 2
        if self._enhanced:
            # the shaped plan, then its smooth correction; the swing regulator stays on
            # the swing terms rest in the last quarter of t_p (the swing is below a count;
            # the excursion's return then injects no encoder noise)
            damping = j < self._n_final + self._n_correction - self._n_correction // 4
            return ReferenceSample(self.x_rm, v_xrm, self.l_rm, self.v_lrm,
                                   self._plan_acceleration(j), a_lr, phase, damping, j)
        if self._smooth:
            if phase == Phase.CORRECTION:
                i = j - self._n_final
                a_xr = (self._first.acceleration(i) if i < half
                        else self._second.acceleration(i - half))
            damping = phase == Phase.MOTION or j < self._n_final + half
        else:
            # Steps 1-3: at t_f the velocity that reaches the target in t_p/2, then 0.
            if j == self._n_final:
                v_xrm = (self._x_target - self.x_rm) / (half * self._ts)
            elif j == self._n_final + half:
                v_xrm = 0.0
            damping = phase == Phase.MOTION
        return ReferenceSample(self.x_rm, v_xrm, self.l_rm, self.v_lrm, a_xr, a_lr, phase,
                               damping, j)

    def advance(self, used: ReferenceSample, u_cx: float, u_cl: float) -> None:
        """Eq (14) from the state the step used, driven by ``u_c``; the index counts on."""
        ts = self._ts
        self.x_rm = used.x_rm + ts * used.v_xrm
        self.v_xrm = used.v_xrm + ts * u_cx
        self.l_rm = used.l_rm + ts * used.v_lrm
        self.v_lrm = used.v_lrm + ts * u_cl
        was_moving = self.moving
        self.j = min(self.j + 1, MAX_SAMPLE)
        n_move = self._n_final + self._n_correction
        if was_moving and self.j == n_move:
            self.moving = False
        if self._enhanced:
            self._advance_plan(used, was_moving)
            return
        if not (self._smooth and was_moving):
            return
        half = self._n_correction // 2
        if not self.moving:
            # end of the move: the plan landed to rounding; hold the target exactly
            self.x_rm, self.v_xrm = self._x_target, 0.0
        elif self.j == self._n_final:
            self._first = SmoothCorrection()
            self._first.plan(self._n_correction, ts, self.x_rm, self.v_xrm, 0.0, self._x_target)
        elif self.j == self._n_final + half:
            # damping off from here: replan from where it left the reference
            a0 = self._first.acceleration(half)
            self._second = SmoothCorrection()
            self._second.plan(half, ts, self.x_rm, self.v_xrm, a0, self._x_target)


    _start_half = 0
    x_plan = v_plan = 0.0

    #: Enhanced mode: the measured rope length of this step, set by the controller (the
    #: shaping's half-split is a quarter of its pendulum period).
    rope: float = 0.0
    _half = _lead_lag = 0
    _rope_lo, _rope_hi = 1.0, 0.0  # empty: the first use computes

    def _update_half(self) -> None:
        """``h`` of the rope and the interval of ropes that round to it (``update_half``)."""
        g = float(self._config.gravity)
        h = shaping_half(self.rope, g, self._ts)
        k = self._ts / _QUARTER_PERIOD
        lo = (float(h) - 0.5) * k
        hi = (float(h) + 0.5) * k
        self._half = h
        self._lead_lag = (2 * h + 2) // 5
        self._rope_lo = 0.0 if h == 0 else g * lo * lo
        self._rope_hi = 1e30 if h >= SHAPING_HALF_MAX else g * hi * hi

    def _plan_acceleration(self, j: int) -> float:
        """Enhanced mode: the plan's travel acceleration at sample ``j`` of the move.

        Every step of the LSPB acceleration but the first is split in two halves a half
        pendulum period apart, centred on it (a zero-vibration shaper that neither leads nor
        lags, so the shaped plan keeps the LSPB's end state): ``(a(j - h) + a(j + h)) / 2``,
        ``a`` extended before the start by its first value. From ``n_final + n_correction/4``
        on, the smooth correction of what the shaping left.
        """
        start = self._n_final + self._n_correction // 8
        if j >= start:
            return self._correction.at(j - start)
        plan = self._plan_x
        steps = (plan.n_blend, plan.n_blend + plan.n_cruise, plan.n_total)
        if any(t - self._reach <= j < t + self._reach for t in steps):
            if not self._rope_lo <= self.rope < self._rope_hi:
                self._update_half()
            h = lag = self._half
            if j >= (plan.n_blend + plan.n_cruise + plan.n_total + 1) // 2:
                # second half of the deceleration: the split of the last step leads
                lag = self._lead_lag
            a = 0.5 * (plan.acceleration(max(j - lag, 0)) + plan.acceleration(j + 2 * h - lag))
        else:
            # no step within reach: both halves are a(j), and (a + a)/2 = a exactly
            a = plan.acceleration(j)
        h0 = self._start_half
        if h0:
            # the first step: a quarter of it a half period late, the lag caught up before
            # the end of the blend (the deviation's smooth correction)
            if j < 2 * h0:
                a -= START_LAG_FRACTION * plan.acceleration(0)
            else:
                a += self._catch_up.at(j - 2 * h0)
        return a

    def _advance_plan(self, used: ReferenceSample, was_moving: bool) -> None:
        """Enhanced mode: the plan integrates the planned acceleration only."""
        if was_moving and self.moving:
            self.x_plan += self._ts * self.v_plan
            self.v_plan += self._ts * used.a_xr
            h0 = self._start_half
            if h0 and self.j == 2 * h0:
                # behind the LSPB by what the lagged quarter missed over 2 h0 samples
                ts = self._ts
                lagged = START_LAG_FRACTION * self._plan_x.acceleration(0)
                dv = -lagged * (2.0 * h0) * ts
                dp = -lagged * ts * ts * h0 * (2.0 * h0 - 1.0)
                self._catch_up.plan(self._plan_x.n_blend - 2 * h0, ts, dp, dv, 0.0, 0.0)
            start = self._n_final + self._n_correction // 8
            if self.j == start:
                self._correction.plan(self._n_final + self._n_correction - start, self._ts,
                                      self.x_plan, self.v_plan, used.a_xr, self._x_target)
            return
        if was_moving:
            # end of the move: the regulator has brought the reference back; hold the target
            self.x_rm, self.v_xrm = self._x_target, 0.0
        self.x_plan, self.v_plan = self.x_rm, self.v_xrm


# --------------------------------------------------------------------------------------------
# The controller
# --------------------------------------------------------------------------------------------

#: Reference speeds at or below this count as rest in the friction model [m/s]. Rounding
#: leaves ~1e-17 m/s where exact arithmetic gives 0 (docs/algorithm.md, step 4).
FRICTION_DEADBAND = 1e-6


class _Axis:
    """Per-axis constants and estimate, as plain floats (fast inside :meth:`step`)."""

    __slots__ = ("ts", "a", "b", "bd", "k_pos", "k_vel", "l_pos", "l_vel", "c", "alpha1", "alpha2",
                 "u_max", "phi", "gamma", "lam", "p_hat", "v_hat")

    def __init__(self, axis: AxisConfig, ts: float) -> None:
        self.ts = float(ts)
        self.a = float(axis.a)
        self.b = float(axis.b)
        self.bd = float(axis.bd)
        self.k_pos = float(axis.k_pos)
        self.k_vel = float(axis.k_vel)
        self.l_pos = float(axis.l_pos)
        self.l_vel = float(axis.l_vel)
        self.c = float(axis.c)
        self.alpha1 = float(axis.alpha1)
        self.alpha2 = float(axis.alpha2)
        self.u_max = float(axis.u_max)
        # eq (20)
        self.phi = (1.0 - self.a) / self.b
        self.gamma = ts / self.b
        self.lam = self.bd / self.b
        self.p_hat = self.v_hat = 0.0

    def friction(self, v: float) -> float:
        """Coulomb friction model of eq (17); rest is ``|v| <= FRICTION_DEADBAND``."""
        if v > FRICTION_DEADBAND:
            return self.alpha1
        if v < -FRICTION_DEADBAND:
            return -self.alpha2
        return 0.0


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


# Flag bits as plain ints (IntFlag arithmetic is slow inside the step).
_SAT_X, _SAT_L = int(Flag.SAT_X), int(Flag.SAT_L)
_MOVING, _DAMPING, _CORRECTION = int(Flag.MOVING), int(Flag.SWING_DAMPING), int(Flag.CORRECTION)


def _state_flags(phase: Phase) -> int:
    """Flags that describe the state (moving, correction phase), set on faulted steps too."""
    if phase == Phase.IDLE:
        return 0
    if phase == Phase.CORRECTION:
        return _MOVING | _CORRECTION
    return _MOVING


class TwinController:
    """The crane servo controller of the paper, in pure Python (docs/algorithm.md).

    Parameters
    ----------
    config : ControllerConfig
        Gains, model and limits; validated by :func:`validate_config`.

    Raises
    ------
    ConfigError
        If the configuration breaks a rule of docs/algorithm.md "Configuration".

    Notes
    -----
    A fresh controller is in the state ``reset(0.0, 0.0)``. Call :meth:`reset` with the
    measured positions before the first step, then :meth:`start_move` for each trip, or
    :meth:`step_with_reference` to track a trajectory of one's own.

    Examples
    --------
    >>> ctl = TwinController(config)                      # doctest: +SKIP
    >>> ctl.reset(0.05, 0.25)                                  # doctest: +SKIP
    >>> ctl.start_move(0.50, 0.05, HoistZone.ACCELERATING)     # doctest: +SKIP
    >>> u, signals = ctl.step(0.05, 0.25, 0.0)                 # doctest: +SKIP
    """

    def __init__(self, config: ControllerConfig) -> None:
        validate_config(config)
        self._config = config
        self._ts = float(config.ts)
        self._mass = float(config.mass)
        self._gravity = float(config.gravity)
        self._k_theta = float(config.k_theta)
        self._rope_min = float(config.rope_min)
        self._rope_max = float(config.rope_max)
        self._swing_limit = float(config.swing_limit)
        self._tx = _Axis(config.travel, self._ts)
        self._hl = _Axis(config.hoist, self._ts)
        self._reference = LspbReference(config)
        self._enhanced = ControllerMode(config.mode) == ControllerMode.ENHANCED
        self._e = config.enhanced
        self._inv_gravity = 1.0 / self._gravity
        self._last_signals: dict[str, float] = {}
        self._set_state(0.0, 0.0)

    # ---------------------------------------------------------------- public state
    @property
    def config(self) -> ControllerConfig:
        """The (validated) configuration."""
        return self._config

    @property
    def moving(self) -> bool:
        """Whether a move is active."""
        return self._reference.moving

    @property
    def faulted(self) -> bool:
        """Whether a measurement fault is latched (cleared by :meth:`reset`)."""
        return self._faults != 0

    @property
    def last_status(self) -> Status:
        """Status of the last :meth:`step` (``Status.FAULT`` or ``Status.OK``)."""
        return self._last_status

    @property
    def sample(self) -> int:
        """Sample index ``j`` the next step will have."""
        return self._reference.j

    @property
    def reference_state(self) -> np.ndarray:
        """Reference-model state ``[x_rm, v_xrm, l_rm, v_lrm]`` (a copy)."""
        r = self._reference
        return np.array([r.x_rm, r.v_xrm, r.l_rm, r.v_lrm], dtype=float)

    @property
    def estimate(self) -> np.ndarray:
        """Observer state ``[x_hat, v_x_hat, l_hat, v_l_hat]`` (a copy)."""
        return np.array([self._tx.p_hat, self._tx.v_hat, self._hl.p_hat, self._hl.v_hat],
                        dtype=float)

    @property
    def last_signals(self) -> dict[str, float]:
        """Signals of the last step (a copy; empty before the first step)."""
        return dict(self._last_signals)

    # ---------------------------------------------------------------- commands
    def reset(self, x0: float, l0: float) -> None:
        """Reset the controller at the positions ``x0`` (trolley) and ``l0`` (rope).

        The reference model and the estimate become ``[x0, 0, l0, 0]``, no move is active, the
        previous swing measurement is forgotten (the next step uses ``dtheta = 0``) and
        faults are cleared.

        Parameters
        ----------
        x0, l0 : float
            Initial positions [m].

        Raises
        ------
        ConfigError
            If ``x0`` or ``l0`` is not finite, ``l0`` is outside ``[rope_min, rope_max]`` or
            ``|x0| > TRAVEL_LIMIT_M`` (the C ABI's ``CS_ERR_MOVE``).
        """
        x0, l0 = real("reset: x0", x0), real("reset: l0", l0)
        for name, value in (("x0", x0), ("l0", l0)):
            if not math.isfinite(value):
                raise ConfigError(f"reset: {name} must be finite, got {value}")
        # the start state must be one a measurement could report (the observer starts there)
        if not self._rope_min <= l0 <= self._rope_max:
            raise ConfigError(f"reset: l0 must lie in [rope_min, rope_max] = "
                              f"[{self._rope_min}, {self._rope_max}], got {l0}")
        if not abs(x0) <= TRAVEL_LIMIT_M:
            raise ConfigError(f"reset: x0 must satisfy |x0| <= {TRAVEL_LIMIT_M:g} m, got {x0}")
        self._set_state(x0, l0)

    def _set_state(self, x0: float, l0: float) -> None:
        """The state of a reset at ``(x0, l0)``, unchecked (also the fresh state at 0, 0)."""
        for axis, p0 in ((self._tx, float(x0)), (self._hl, float(l0))):
            axis.p_hat = p0
            axis.v_hat = 0.0
        self._reference.reset(x0, l0)
        self._theta_prev: float | None = None
        # enhanced mode: swing estimate, last travel command, disturbance estimates
        self._theta_hat = self._omega_hat = self._ucx_prev = 0.0
        self._d_hat = [0.0, 0.0]
        self._faults = 0
        self._last_status = Status.OK

    def start_move(self, x_target: float, l_target: float,
                   zone: HoistZone = HoistZone.ACCELERATING) -> None:
        """Start a trip from the current reference position to ``(x_target, l_target)``.

        Each axis gets a sample-exact LSPB profile (:func:`plan_lspb`). The travel profile
        starts at sample 0, the hoist profile at sample 0 (accelerating zone) or so that it
        ends at ``n_final`` (decelerating zone). The move lasts ``n_final + n_correction``
        samples.

        Parameters
        ----------
        x_target, l_target : float
            Targets [m]; ``l_target`` must lie in ``[rope_min, rope_max]``.
        zone : HoistZone, optional
            Where the hoist profile sits (default: accelerating zone).

        Raises
        ------
        CraneServoError
            ``"move in progress"`` while a move is active (the C ABI's ``CS_ERR_BUSY``).
        ConfigError
            If a target is not finite, ``l_target`` is out of range or a profile does not fit
            in ``n_final`` samples (``CS_ERR_MOVE``).
        """
        if self._reference.moving:
            raise CraneServoError("move in progress")
        x_target = real("start_move: x_target", x_target)
        l_target = real("start_move: l_target", l_target)
        if isinstance(zone, (bool, np.bool_)) or not isinstance(zone, (int, np.integer)):
            raise ConfigError(f"move refused: zone must be a HoistZone, got {zone!r:.60}")
        for name, value in (("x_target", x_target), ("l_target", l_target)):
            if not math.isfinite(value):
                raise ConfigError(f"move refused: {name} must be finite, got {value}")
        if not self._rope_min <= l_target <= self._rope_max:
            raise ConfigError(f"move refused: l_target {l_target} outside "
                              f"[rope_min, rope_max] = [{self._rope_min}, {self._rope_max}]")
        if not abs(x_target) <= TRAVEL_LIMIT_M:
            raise ConfigError(f"move refused: x_target must satisfy |x_target| <= "
                              f"{TRAVEL_LIMIT_M:g} m, got {x_target}")
        try:
            zone = HoistZone(zone)
        except ValueError as exc:
            raise ConfigError(f"move refused: unknown hoist zone {zone!r}") from exc
        self._reference.start(x_target, l_target, zone)

    # ---------------------------------------------------------------- the step
    def step(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, dict[str, float]]:
        """Run one control step from the measurements (docs/algorithm.md "One step").

        Parameters
        ----------
        y_x, y_l : float
            Measured trolley position and rope length [m].
        y_theta : float
            Measured swing angle [rad].

        Returns
        -------
        u : numpy.ndarray
            Applied voltages ``[u_x, u_l]`` [V], shape (2,); ``[0, 0]`` on a fault.
        signals : dict
            The signals of the step (:data:`SIGNAL_NAMES`): the states as the step used them
            and everything it computed. ``sample, phase, faults, flags`` are ints.

        Notes
        -----
        A measurement fault does not raise: the step commands 0 V, changes no state and sets
        :attr:`last_status` to ``Status.FAULT``; the fault is latched until :meth:`reset`.
        """
        return self._run(None, y_x, y_l, y_theta)

    def step_voltages(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, Status]:
        """Run one control step and return only ``(u, status)`` (the closed loop's fast path).

        Returns
        -------
        u : numpy.ndarray
            Applied voltages ``[u_x, u_l]`` [V] (zero on a fault).
        status : Status
            ``Status.OK`` or ``Status.FAULT``.
        """
        u, _ = self._run(None, y_x, y_l, y_theta)
        return u, self._last_status

    def step_with_reference(self, reference: ReferenceSample, y_x: float, y_l: float,
                            y_theta: float) -> tuple[np.ndarray, dict[str, float]]:
        """One step tracking a reference sample of one's own (``cs_step_with_reference_*``).

        The sample is used as given (its ``sample`` field is replaced by the controller's
        index). Afterwards the planned reference holds the sample's state advanced by this
        step, so that a later :meth:`start_move` plans from there.

        Raises
        ------
        CraneServoError
            ``"move in progress"`` while a planned move runs (``CS_ERR_BUSY``).
        ConfigError
            If a value of the sample is not finite (``CS_ERR_MOVE``).
        """
        if not isinstance(reference, ReferenceSample):
            raise ConfigError(f"reference must be a ReferenceSample, got "
                              f"{type(reference).__name__}")
        if self._reference.moving:
            raise CraneServoError("move in progress")
        names = ("x_rm", "v_xrm", "l_rm", "v_lrm", "a_xr", "a_lr")
        values = tuple(real(f"reference.{n}", getattr(reference, n)) for n in names)
        for n, v in zip(names, values):
            if not math.isfinite(v):
                raise ConfigError(f"reference refused: reference.{n} must be finite, got {v}")
        if isinstance(reference.phase, (bool, np.bool_)) or not isinstance(
                reference.phase, (int, np.integer)) or reference.phase not in (
                Phase.IDLE, Phase.MOTION, Phase.CORRECTION):
            raise ConfigError(f"reference refused: reference.phase must be a Phase, got "
                              f"{reference.phase!r:.60}")
        sample = dataclasses.replace(
            reference, **dict(zip(names, values)), phase=Phase(reference.phase),
            swing_damping=flag("reference.swing_damping", reference.swing_damping),
            sample=self._reference.j)
        return self._run(sample, y_x, y_l, y_theta)

    def _run(self, external: ReferenceSample | None, y_x: float, y_l: float, y_theta: float
             ) -> tuple[np.ndarray, dict[str, float]]:
        """The servo law on the sample of the LSPB source (``external`` None) or a user's."""
        if not (type(y_x) in PLAIN_FLOATS and type(y_l) in PLAIN_FLOATS
                and type(y_theta) in PLAIN_FLOATS):
            # Not plain floats: numbers of another type are converted, anything else refused.
            y_x, y_l, y_theta = real("y_x", y_x), real("y_l", y_l), real("y_theta", y_theta)
        y_x = float(y_x)  # numpy scalars too: the arithmetic below is on Python floats
        y_l = float(y_l)
        y_theta = float(y_theta)
        tx, hl = self._tx, self._hl
        if self._enhanced:
            return self._run_enhanced(external, y_x, y_l, y_theta)

        # 0. measurement check (a latched fault stays until reset)
        if self._faults:
            self._faults |= Fault.LATCHED
            return self._fault_step(y_x, y_l, y_theta, external)
        faults = self._measurement_faults(y_x, y_l, y_theta)
        if faults:
            self._faults = faults
            return self._fault_step(y_x, y_l, y_theta, external)

        # 1. the reference sample (the paper's t_p correction applied before use)
        r = self._reference.sample() if external is None else external

        # 2. swing rate (backward difference)
        dtheta = self._swing_rate(y_theta)

        # 3. command accelerations, swing damping where the source says
        u_cx, u_cl = self._command_accelerations(r.a_xr, r.a_lr, dtheta, y_theta,
                                                 r.swing_damping)

        # 4. computed disturbance
        fd_x, fd_l = self._computed_disturbance(r, u_cx, u_cl, y_l, y_theta, dtheta)

        # 5.-7. feedforward, feedback, saturation
        u_x, u_l, signals = self._servo_law(r, y_x, y_l, y_theta, dtheta, u_cx, u_cl, fd_x, fd_l)

        # 8. observer, fed the applied voltage; 9. reference model (the LSPB source follows
        # an external sample too); 10. bookkeeping
        self._observer_update(tx, y_x, u_x, fd_x)
        self._observer_update(hl, y_l, u_l, fd_l)
        self._reference.advance(r, u_cx, u_cl)
        self._theta_prev = y_theta
        self._last_status = Status.OK
        self._last_signals = signals
        return np.array([u_x, u_l], dtype=float), signals

    def _run_enhanced(self, external: ReferenceSample | None, y_x: float, y_l: float,
                      y_theta: float) -> tuple[np.ndarray, dict[str, float]]:
        """The enhanced servo law (docs/enhanced_mode.md "One step")."""
        tx, hl, e = self._tx, self._hl, self._e
        if self._faults:
            self._faults |= Fault.LATCHED
            return self._fault_step(y_x, y_l, y_theta, external)
        faults = self._measurement_faults(y_x, y_l, y_theta)
        if faults:
            self._faults = faults
            return self._fault_step(y_x, y_l, y_theta, external)

        # 1. the shaping follows the measured rope: a quarter pendulum period, in samples
        ts = self._ts
        self._reference.rope = y_l
        r = self._reference.sample() if external is None else external

        # 2. swing observer: predict with the last travel command, correct with y_theta
        theta_hat, omega_hat = self._swing_observer(y_theta, y_l, r.v_lrm)

        # 3. command accelerations: the swing regulator on the swing estimate and on the
        # reference's excursion from the plan (none for a user's sample)
        u_cx, u_cl = r.a_xr, r.a_lr
        dx = dv = 0.0
        if external is None and self._reference.moving:
            dx = r.x_rm - self._reference.x_plan
            dv = r.v_xrm - self._reference.v_plan
            u_cx = r.a_xr - e.k_excursion * dx - e.k_excursion_rate * dv
        if r.swing_damping:
            # the swing about the plan's quasi-static angle -a_xr / g
            swing = theta_hat + r.a_xr * self._inv_gravity
            u_cx += e.k_angle * swing + e.k_rate * omega_hat

        # 4. computed disturbance from the estimate, plus the estimated constant disturbance
        # the travel friction is signed by the plan (v_plan + Ts a_plan), which the swing
        # regulator does not move: no sign chatter while the reference hovers about rest
        v_fx = None
        if external is None and self._reference.moving:
            v_fx = self._reference.v_plan + ts * r.a_xr
        sin_t, cos_t = _sincos(theta_hat)
        fd_x, fd_l = self._computed_disturbance(r, u_cx, u_cl, y_l, theta_hat, omega_hat, v_fx,
                                                (sin_t, cos_t))
        fdt_x = fd_x + self._d_hat[0]
        fdt_l = fd_l + self._d_hat[1]

        # 5.-7. feedforward, feedback, saturation
        u_x, u_l, signals = self._servo_law(r, y_x, y_l, y_theta, omega_hat, u_cx, u_cl, fdt_x,
                                            fdt_l)

        # 8. augmented observers, fed the applied voltage; 9. reference; 10. swing memory
        self._d_hat[0] = self._disturbance_update(tx, y_x, u_x, fd_x, self._d_hat[0],
                                                  e.travel_l_pos, e.travel_l_vel,
                                                  e.travel_l_dist)
        self._d_hat[1] = self._disturbance_update(hl, y_l, u_l, fd_l, self._d_hat[1],
                                                  e.hoist_l_pos, e.hoist_l_vel, e.hoist_l_dist)
        self._reference.advance(r, u_cx, u_cl)
        self._theta_hat, self._omega_hat, self._ucx_prev = theta_hat, omega_hat, u_cx
        self._theta_prev = y_theta
        self._last_status = Status.OK
        self._last_signals = signals
        return np.array([u_x, u_l], dtype=float), signals

    def _swing_observer(self, y_theta: float, y_l: float, v_l: float) -> tuple[float, float]:
        """Swing estimate ``(theta, omega)`` of this step (current-estimator form).

        Predicts the linearised pendulum ``l theta'' = -g theta - a_x - 2 l' theta'`` over the
        last sample (``a_x`` the last travel command, ``l`` the measured rope, ``l'`` the
        reference hoist speed), then corrects with the angle measured now. The first step
        after a reset takes the measured angle and a zero rate.
        """
        if self._theta_prev is None:
            return y_theta, 0.0
        ts, e = self._ts, self._e
        th, om = self._theta_hat, self._omega_hat
        alpha = -(self._gravity * th + self._ucx_prev + 2.0 * v_l * om) / y_l
        th_pred = th + ts * om + 0.5 * ts * ts * alpha
        om_pred = om + ts * alpha
        innovation = y_theta - th_pred
        return th_pred + e.obs_theta * innovation, om_pred + e.obs_omega * innovation

    def _disturbance_update(self, axis: _Axis, y: float, u: float, fd: float, d: float,
                            l_pos: float, l_vel: float, l_dist: float) -> float:
        """Axis observer with a constant-disturbance state; returns the new ``d_hat``.

        ``e = y - p_hat``; ``p_hat := p_hat + Ts v_hat + l_pos e``;
        ``v_hat := a v_hat + b u - bd (fd + d_hat) + l_vel e``; ``d_hat := d_hat + l_dist e``,
        bounded by ``dist_max``.
        """
        err = y - axis.p_hat
        p_hat = axis.p_hat + axis.ts * axis.v_hat + l_pos * err
        v_hat = axis.a * axis.v_hat + axis.b * u - axis.bd * (fd + d) + l_vel * err
        axis.p_hat = p_hat
        axis.v_hat = v_hat
        bound = self._e.dist_max
        return min(max(d + l_dist * err, -bound), bound)

    # ---------------------------------------------------------------- parts of Fig. 2
    def _measurement_faults(self, y_x: float, y_l: float, y_theta: float) -> int:
        """Fault bits of a measurement triple (0 when it is valid)."""
        faults = 0
        if not (math.isfinite(y_x) and math.isfinite(y_l) and math.isfinite(y_theta)):
            faults |= Fault.NONFINITE
        if math.isfinite(y_l) and (y_l <= 0.0 or y_l < self._rope_min or y_l > self._rope_max):
            faults |= Fault.ROPE_LENGTH
        if math.isfinite(y_theta) and abs(y_theta) >= self._swing_limit:
            faults |= Fault.SWING_ANGLE
        if math.isfinite(y_x) and not abs(y_x) <= TRAVEL_LIMIT_M:
            faults |= Fault.TRAVEL_POSITION
        return int(faults)

    def _fault_step(self, y_x: float, y_l: float, y_theta: float,
                    external: ReferenceSample | None = None
                    ) -> tuple[np.ndarray, dict[str, float]]:
        """Safe state: 0 V, no state change, the held states, the state flags, zeros else."""
        tx = self._tx
        hl = self._hl
        r = self._reference.held() if external is None else external
        signals: dict[str, float] = dict.fromkeys(SIGNAL_NAMES, 0.0)
        signals.update({
            "sample": int(r.sample), "phase": int(r.phase), "faults": int(self._faults),
            "flags": _state_flags(r.phase),
            "y_x": y_x, "y_l": y_l, "y_theta": y_theta,
            "x_rm": r.x_rm, "v_xrm": r.v_xrm, "l_rm": r.l_rm, "v_lrm": r.v_lrm,
            "xhat_x": tx.p_hat, "xhat_vx": tx.v_hat, "xhat_l": hl.p_hat, "xhat_vl": hl.v_hat,
        })
        self._last_status = Status.FAULT
        self._last_signals = signals
        return np.zeros(2, dtype=float), signals

    def _swing_rate(self, y_theta: float) -> float:
        """Backward difference of the swing angle, 0 on the first step after reset."""
        if self._theta_prev is None:
            return 0.0
        return (y_theta - self._theta_prev) / self._ts

    def _command_accelerations(self, a_xr: float, a_lr: float, dtheta: float, y_theta: float,
                               damping: bool) -> tuple[float, float]:
        """Command accelerations; swing damping ``u_cx = a_xr + k_theta dtheta / cos(theta)``."""
        if damping:
            return a_xr + self._k_theta * dtheta / math.cos(y_theta), a_lr
        return a_xr, a_lr

    def _computed_disturbance(self, r: ReferenceSample, u_cx: float, u_cl: float, y_l: float,
                              y_theta: float, dtheta: float,
                              v_friction_x: float | None = None,
                              trig: tuple[float, float] | None = None) -> tuple[float, float]:
        """Computed disturbance of eqs (4), (5), (17), friction sign from ``v_rm + Ts u_c``.

        ``v_friction_x`` (enhanced mode) replaces the travel velocity the friction sign is
        taken from, ``trig`` the sine and cosine of ``y_theta``.
        """
        tx, hl = self._tx, self._hl
        m, g, ts = self._mass, self._gravity, self._ts
        if trig is None:
            s = math.sin(y_theta)
            c = math.cos(y_theta)
        else:
            s, c = trig
        v_fx = r.v_xrm + ts * u_cx if v_friction_x is None else v_friction_x
        fd_x = (tx.c * m * (s * s * u_cx + s * u_cl - y_l * s * dtheta * dtheta - g * c * s)
                + tx.friction(v_fx))
        fd_l = (hl.c * m * (u_cl + s * u_cx - y_l * dtheta * dtheta - g * c)
                + hl.friction(r.v_lrm + ts * u_cl))
        return fd_x, fd_l

    def _servo_law(self, r: ReferenceSample, y_x: float, y_l: float, y_theta: float, rate: float,
                   u_cx: float, u_cl: float, fd_x: float,
                   fd_l: float) -> tuple[float, float, dict[str, Any]]:
        """Steps 5-7 of both laws: feedforward, feedback, saturation; the applied voltages and
        the step's signals (``rate``: the swing rate the step used)."""
        tx, hl = self._tx, self._hl
        u_ff_x = self._feedforward(tx, r.v_xrm, u_cx, fd_x)
        u_ff_l = self._feedforward(hl, r.v_lrm, u_cl, fd_l)
        u_fb_x = self._feedback(tx, r.x_rm, r.v_xrm)
        u_fb_l = self._feedback(hl, r.l_rm, r.v_lrm)
        u_raw_x = u_fb_x + u_ff_x
        u_raw_l = u_fb_l + u_ff_l
        u_x = self._saturate(tx, u_raw_x)
        u_l = self._saturate(hl, u_raw_l)

        flags = _state_flags(r.phase)
        if u_x != u_raw_x:
            flags |= _SAT_X
        if u_l != u_raw_l:
            flags |= _SAT_L
        if r.swing_damping:
            flags |= _DAMPING

        signals = {
            "sample": r.sample, "phase": int(r.phase), "faults": 0, "flags": flags,
            "y_x": y_x, "y_l": y_l, "y_theta": y_theta, "dtheta": rate,
            "a_xr": r.a_xr, "a_lr": r.a_lr, "u_cx": u_cx, "u_cl": u_cl,
            "x_rm": r.x_rm, "v_xrm": r.v_xrm, "l_rm": r.l_rm, "v_lrm": r.v_lrm,
            "xhat_x": tx.p_hat, "xhat_vx": tx.v_hat, "xhat_l": hl.p_hat, "xhat_vl": hl.v_hat,
            "fd_hat_x": fd_x, "fd_hat_l": fd_l,
            "u_ff_x": u_ff_x, "u_ff_l": u_ff_l, "u_fb_x": u_fb_x, "u_fb_l": u_fb_l,
            "u_raw_x": u_raw_x, "u_raw_l": u_raw_l, "u_x": u_x, "u_l": u_l,
        }
        return u_x, u_l, signals

    @staticmethod
    def _feedforward(axis: _Axis, v_rm: float, u_c: float, fd: float) -> float:
        """Feedforward of eq (19): ``phi v_rm + gamma u_c + lambda fd``."""
        return axis.phi * v_rm + axis.gamma * u_c + axis.lam * fd

    @staticmethod
    def _feedback(axis: _Axis, p_rm: float, v_rm: float) -> float:
        """State feedback of eq (13): ``K (x_rm - x_hat)``."""
        return axis.k_pos * (p_rm - axis.p_hat) + axis.k_vel * (v_rm - axis.v_hat)

    @staticmethod
    def _saturate(axis: _Axis, u: float) -> float:
        """Clamp a voltage to ``[-u_max, u_max]``."""
        return min(max(u, -axis.u_max), axis.u_max)

    @staticmethod
    def _observer_update(axis: _Axis, y: float, u: float, fd: float) -> None:
        """Predictor observer of eq (16), fed the applied (saturated) voltage.

        ``e = y - p_hat``; ``p_hat := p_hat + Ts v_hat + l_p e``;
        ``v_hat := a v_hat + b u - bd fd + l_v e``.
        """
        e = y - axis.p_hat
        p_hat = axis.p_hat + axis.ts * axis.v_hat + axis.l_pos * e
        v_hat = axis.a * axis.v_hat + axis.b * u - axis.bd * fd + axis.l_vel * e
        axis.p_hat = p_hat
        axis.v_hat = v_hat
