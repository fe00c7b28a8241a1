"""Twin of ``lspb_reference.hpp``: the paper's reference source.

The reference model (eq 14) driven by the LSPB of a move and the t_p correction, paper or
smooth; in enhanced mode the shaped plan of ``enhanced.hpp`` too (docs/algorithm.md "A move").
"""

from __future__ import annotations

from ...errors import ConfigError
from ...types.config import ControllerConfig, ControllerMode, CorrectionMode, HoistZone, Phase
from .enhanced import _QUARTER_PERIOD, SHAPING_HALF_MAX, START_LAG_FRACTION, Cubic, shaping_half
from .lspb import LspbPlan, plan_lspb
from .reference_source import ReferenceSample
from .smooth_correction import SmoothCorrection

__all__ = ["LspbReference", "MAX_SAMPLE"]

#: Largest sample index; the index saturates there while the controller holds.
MAX_SAMPLE = 2 ** 32 - 1


class LspbReference:
    """The paper's reference source: the reference model driven by the LSPB of a move.

    Eq (14) integrated with the command accelerations of each step, the sample-exact LSPB
    trajectories of a move, and the t_p correction of the travel reference, either the
    paper's (Steps 1-3) or the smooth one (:class:`.SmoothCorrection`).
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
        """Plan both axes from the reference position (see :meth:`.TwinController.start_move`)."""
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
