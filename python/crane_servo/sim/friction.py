"""Coulomb friction of the crane's two axes (eq 17): the stick-slip and the tanh model.

Two models (:class:`~crane_servo.sim.options.PlantOptions` ``friction_model``).

**Stick-slip (default)**, Karnopp-type with exact sticking: each axis is in a *mode*, slipping
``+1`` / ``-1`` with the kinetic friction of eq (17), ``alpha1`` / ``-alpha2``, at *any*
nonzero speed, or *stuck* (``0``). A stuck axis has ``v = 0`` and its acceleration
constrained to 0; its friction is the *holding force* that achieves that, from rows 1-2 of the
linear system with that axis' acceleration set to 0 while the other axis (stuck, or slipping
with its kinetic friction) and the pendulum keep moving
(:attr:`crane_servo.sim.dynamics.CraneDynamics.holding_forces`). It stays stuck while the
holding force is within the breakaway level, ``static_factor * alpha1`` pushing
positive and ``static_factor * alpha2`` negative (``static_factor`` 1 by default: static =
kinetic); beyond it, it slips toward the push. Both axes stick independently; if both would
break away at once, the larger excess acceleration goes first and the other is re-checked.

The model is integrated as a hybrid system, mode by mode: inside a mode the right-hand side
is smooth (a slipping axis' friction is held at its mode's value, not re-read from
``sign(v)``) and the integrators stop at every *event*: a slipping axis' velocity reaching 0
(then it sticks, or reverses if the holding force exceeds breakaway the other way), a stuck
axis' holding force reaching breakaway (then it slips). RK4 locates an event inside a substep
by regula falsi on the substep size (:func:`~crane_servo.sim.integrators.rk4_locate`, to
``|v| <= 1e-13`` m/s), ``solve_ivp`` with terminal events on its dense output (the
reference); both then set the stopped velocity to exactly 0 and continue the rest of the
interval in the new mode. Why not the textbook Karnopp shortcuts: ``a = -v/h`` inside a band
makes the stuck dynamics stiff (rate ``1/h``) and step-size dependent, and clamping ``v`` at
the end of a step lets one RK4 step straddle a friction switch (first-order there, and the
sign flips from step to step: chatter); with events no step straddles a switch, a stuck axis
is integrated as locked (its position is constant to the last bit), the holding force does no
work (``v = 0``), and the only state change is zeroing a velocity within ``1e-13`` m/s of 0.
The mode is classified at the start of every sample (the voltage changes there) and after
events; RK4 keeps it across substeps in between, so RK4 and the reference run the same
automaton and differ by truncation error only (four-trip test: 5e-11 m, 1e-8 rad, at 2 ms
substeps: about 30 us per 10 ms sample).

``v_stick`` (default 1e-6 m/s) is the speed up to which an axis counts as at rest where the
mode is classified from the state alone (a sample start,
:meth:`crane_servo.sim.plant.CranePlant.derivatives`, an arbitrary initial state); a
candidate sticks if its holding force allows it, and its velocity is then set to 0. 1e-6 m/s
is ten times below the slowest motion the controller commands (the 1e-5..1e-4 m/s ``t_p``
position-correction ramps, which must see the full kinetic friction), equals the
controller's own rest threshold (docs/algorithm.md step 4), and is far above the event
residual; zeroing at most 1e-6 m/s removes at most ``J v^2 / (2 c)`` ~ 1e-11 J, which
friction would have dissipated within ``J v / alpha`` ~ 3 us anyway.

**tanh**: ``f_cf(v) = alpha1 tanh(v / v_eps)`` for ``v >= 0`` and ``alpha2 tanh(v / v_eps)`` for
``v < 0``: eq (17) smoothed over a velocity band ``v_eps`` (default 2e-4 m/s). Outside a few
``v_eps`` it *is* eq (17) (``tanh(5) = 0.99991``). The price of smoothing: under a net force
``F`` below the breakaway level an axis creeps at ``v_eps * atanh(F / alpha)`` instead of
sticking (at ``F = alpha / 2`` about 0.11 mm/s, two travel encoder counts per second), and at
the controller's slow ``t_p`` ramps (1e-5..1e-4 m/s) the plant's friction is only a fraction
of the ``alpha`` the controller compensates, so it overshoots (0.29 mm final error on trip 1
of the paper experiment, vs 0.008 mm with stick-slip); the price of a smaller ``v_eps`` is
stiffness, ``alpha / (v_eps J)`` = 1533 1/s for the paper's travel at 2e-4 m/s, that the
fixed-step RK4 must resolve (the automatic substep keeps ``h lambda = 0.3``: 52 substeps per
10 ms sample, about 0.3 ms per sample; stable up to 2.8, but in the closed loop an axis creeps
inside the band and ``h lambda = 1.5`` put the paper run 0.6 mm off its ``solve_ivp``
reference; 1e-5 m/s would need about 1000 substeps).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from .dynamics import CraneDynamics
from .integrators import Rhs, rk4_fixed, rk4_locate, solve_ivp_segment

__all__ = ["StickSlip", "TanhFriction"]

#: Most mode switches a stick-slip step handles per RK4 substep (per sample for solve_ivp)
#: before it gives up locating them (a guard against a grazing holding force; never reached
#: in the tests).
_MAX_EVENTS = 16

#: An event function of the state: ``g(y) >= 0`` inside the mode.
_Event = Callable[[Sequence[float]], float]


class StickSlip:
    """Karnopp-type stick-slip Coulomb friction of both axes and its hybrid integration.

    Modes: ``0`` = stuck (the axis' acceleration is constrained to 0 and the friction is the
    holding force), ``+1`` / ``-1`` = slipping with the kinetic friction ``alpha1`` /
    ``-alpha2``, held fixed for the whole mode (its sign is not re-read from the velocity
    inside a step). A locked axis is a stuck axis that never breaks away. Everything works on
    plain floats; ``y`` is a list ``[x, v_x, l, v_l, theta, omega]``.
    """

    def __init__(self, dynamics: CraneDynamics, *, static_factor: float = 1.0,
                 v_stick: float = 1e-6, locked: tuple[bool, bool] = (False, False),
                 method: str = "DOP853", rtol: float = 1e-10, atol: float = 1e-12) -> None:
        tr, ho = dynamics.params.travel, dynamics.params.hoist
        a1x, a2x, a1l, a2l = (float(tr.alpha1), float(tr.alpha2), float(ho.alpha1),
                              float(ho.alpha2))
        sf = float(static_factor)
        #: breakaway levels (positive push, negative push) of travel and hoist
        self.levels = ((sf * a1x, sf * a2x), (sf * a1l, sf * a2l))
        self.kinetic = ((a1x, a2x), (a1l, a2l))
        self.inertia = (float(tr.J), float(ho.J))
        self.locked = locked
        self.v_stick = float(v_stick)
        self._method, self._rtol, self._atol = method, float(rtol), float(atol)
        self.rhs = dynamics.rhs
        self.hold = dynamics.holding_forces
        # the dynamics' friction arguments of each mode (index -1 picks the last entry)
        fxs = (0.0, a1x, -a2x)
        fls = (0.0, a1l, -a2l)
        self._args = {(mx, ml): (fxs[mx], fls[ml], mx != 0, ml != 0)
                      for mx in (-1, 0, 1) for ml in (-1, 0, 1)}

    def mode_args(self, ux: float, ul: float, mx: int, ml: int) -> tuple[float | bool, ...]:
        """Arguments after the state of :attr:`CraneDynamics.rhs` / ``holding_forces`` in the
        mode ``(mx, ml)``: ``(ux, ul, f_cx, f_cl, free_x, free_l)``."""
        return (ux, ul) + self._args[(mx, ml)]

    def kinetic_force(self, v: float, axis: int) -> float:
        """Eq (17) outside the rest band: ``alpha1`` / ``-alpha2``; 0 for ``|v| <= v_stick``
        (where the friction is a holding force that depends on the whole state)."""
        a1, a2 = self.kinetic[axis]
        return a1 if v > self.v_stick else -a2 if v < -self.v_stick else 0.0

    # ------------------------------------------------------------------ modes
    def classify(self, y: list[float], ux: float, ul: float,
                 hint: tuple[int, int] = (0, 0)) -> tuple[int, int]:
        """Return the mode ``(mx, ml)`` at ``y`` and snap the velocity of stuck axes to 0.

        An axis is a candidate to stick if ``|v| <= v_stick`` (or an event just brought it to
        rest); it sticks if its holding force, with all candidates stuck, is within the
        breakaway level. Otherwise it slips toward the excess force; if both candidates
        exceed, the one with the larger excess acceleration is released first and the other
        re-checked. A slipping axis keeps the mode of its velocity's sign. ``hint[i]``:
        ``+-1`` = axis i has just broken away in that direction (slips, no re-check);
        ``+-2`` = it has just come to rest from direction ``+-1`` (it may stick or reverse,
        but not go on).
        """
        vst = self.v_stick
        modes = [0, 0]
        cand = [False, False]
        for i, vi in enumerate((1, 3)):
            h = hint[i]
            v = y[vi]
            if self.locked[i]:
                modes[i] = 0
            elif h == 1 or h == -1:
                modes[i] = h
            elif h != 0 or -vst <= v <= vst:
                cand[i] = True
            else:
                modes[i] = 1 if v > 0.0 else -1
        if not (cand[0] or cand[1]):
            return (modes[0], modes[1])
        orig = (y[1], y[3])
        if cand[0]:
            y[1] = 0.0
        if cand[1]:
            y[3] = 0.0
        for _ in range(2):
            forces = self.hold(*y, *self.mode_args(ux, ul, modes[0], modes[1]))
            best, best_excess = -1, 0.0
            for i in (0, 1):
                if not cand[i]:
                    continue
                pos, neg = self.levels[i]
                f = forces[i]
                banned = hint[i] // 2  # the direction it came to rest from, or 0
                if f > pos and banned != 1:
                    d, excess = 1, (f - pos) / self.inertia[i]
                elif f < -neg and banned != -1:
                    d, excess = -1, (-neg - f) / self.inertia[i]
                else:
                    continue
                if excess > best_excess:
                    best, best_excess, best_d = i, excess, d
            if best < 0:
                break
            modes[best] = best_d
            cand[best] = False
            vi = 2 * best + 1
            if orig[best] * best_d > 0.0:  # slipping on the way it already creeps
                y[vi] = orig[best]
        return (modes[0], modes[1])

    def friction_force(self, y: list[float], ux: float, ul: float) -> tuple[float, float]:
        """Friction applied at ``y``: holding force of stuck axes, kinetic of slipping ones."""
        y = list(y)
        mx, ml = self.classify(y, ux, ul)
        hx, hl = self.hold(*y, *self.mode_args(ux, ul, mx, ml))
        (a1x, a2x), (a1l, a2l) = self.kinetic
        return (hx if mx == 0 else a1x if mx > 0 else -a2x,
                hl if ml == 0 else a1l if ml > 0 else -a2l)

    def events(self, mx: int, ml: int, ux: float,
               ul: float) -> list[tuple[_Event, int, int]]:
        """Event functions of the mode ``(mx, ml)``: ``(g, axis, hint)``, ``g >= 0`` inside.

        A slipping axis: ``g = m v`` (its velocity reaching 0; hint ``2 m``). A stuck,
        unlocked axis: ``g = level+ - f_hold`` and ``g = level- + f_hold`` (its holding force
        reaching breakaway; hint ``+-1``).
        """
        hold = self.hold
        args = self.mode_args(ux, ul, mx, ml)
        out: list[tuple[_Event, int, int]] = []
        for i, m in enumerate((mx, ml)):
            vi = 2 * i + 1
            if m != 0:
                def stops(y: Sequence[float], vi: int = vi, m: int = m) -> float:
                    return m * y[vi]

                out.append((stops, i, 2 * m))
            elif not self.locked[i]:
                pos, neg = self.levels[i]

                def breaks_pos(y: Sequence[float], i: int = i, pos: float = pos) -> float:
                    return pos - hold(*y, *args)[i]

                def breaks_neg(y: Sequence[float], i: int = i, neg: float = neg) -> float:
                    return neg + hold(*y, *args)[i]

                out.append((breaks_pos, i, 1))
                out.append((breaks_neg, i, -1))
        return out

    def _fired(self, y1: Sequence[float], mx: int, ml: int, ux: float, ul: float) -> bool:
        """Cheap test whether any event of the mode fired by the end of a step, at ``y1``."""
        if (mx != 0 and mx * y1[1] < 0.0) or (ml != 0 and ml * y1[3] < 0.0):
            return True
        sx = mx == 0 and not self.locked[0]
        sl = ml == 0 and not self.locked[1]
        if sx or sl:
            hx, hl = self.hold(*y1, *self.mode_args(ux, ul, mx, ml))
            (px, nx), (pl, nl) = self.levels
            if sx and not -nx <= hx <= px:
                return True
            if sl and not -nl <= hl <= pl:
                return True
        return False

    @staticmethod
    def _switch(y: list[float], axis: int, hint: int, hints: list[int]) -> None:
        """Apply an event: a velocity reaching 0 is set to exactly 0 (it is within the
        root-finder's tolerance of it); the hint tells the next :meth:`classify` what
        happened."""
        if hint in (2, -2):
            y[2 * axis + 1] = 0.0
        hints[axis] = hint

    # ------------------------------------------------------------------ integration
    def advance_rk4(self, y: list[float], h: float, n: int, ux: float,
                    ul: float) -> list[float]:
        """``n`` RK4 substeps of size ``h``, each split at the stick/slip events inside it.

        The mode is classified at the start of the interval and after each event only, and
        kept across substeps otherwise -- the same hybrid automaton as :meth:`advance_ivp`,
        so the two differ by truncation error alone.
        """
        flow, classify, fired = self.rhs, self.classify, self._fired
        hints = [0, 0]
        ttol = 1e-9 * h
        mode = None
        ybest: Sequence[float]
        for _ in range(n):
            left = h
            for _k in range(_MAX_EVENTS):
                if mode is None:
                    mode = classify(y, ux, ul, (hints[0], hints[1]))
                    hints = [0, 0]
                mx, ml = mode
                args = self.mode_args(ux, ul, mx, ml)
                y1 = rk4_fixed(flow, y, left, 1, args)
                if not fired(y1, mx, ml, ux, ul):
                    y = list(y1)
                    break
                mode = None
                tau, ybest, which = left, y1, None
                for g, axis, hint in self.events(mx, ml, ux, ul):
                    g1 = g(y1)
                    if g1 >= 0.0:
                        continue
                    gtol = 1e-13 if hint in (2, -2) else 1e-12 * self.levels[axis][0]
                    t_e, y_e = rk4_locate(flow, y, left, args, g, max(g(y), 0.0), g1, y1,
                                          gtol=gtol, ttol=ttol)
                    if which is None or t_e < tau:
                        tau, ybest, which = t_e, y_e, (axis, hint)
                y = list(ybest)
                if which is not None:
                    self._switch(y, which[0], which[1], hints)
                left -= tau
                if left <= ttol:
                    break
            else:  # too many switches in one substep: finish it in the last mode
                y = list(rk4_fixed(flow, y, left, 1, self.mode_args(ux, ul, mx, ml)))
        return y

    def advance_ivp(self, y: list[float], ts: float, ux: float, ul: float) -> list[float]:
        """``solve_ivp`` over ``ts``, restarted at every stick/slip event (the reference)."""
        t = 0.0
        hints = [0, 0]
        for _k in range(_MAX_EVENTS * 4):
            mx, ml = self.classify(y, ux, ul, (hints[0], hints[1]))
            hints = [0, 0]
            evs = self.events(mx, ml, ux, ul)
            t_e, y_e, k = solve_ivp_segment(self.rhs, y, ts - t,
                                            args=self.mode_args(ux, ul, mx, ml),
                                            events=[e[0] for e in evs], method=self._method,
                                            rtol=self._rtol, atol=self._atol)
            y = y_e.tolist()
            t += t_e
            if k is None:
                return y
            self._switch(y, evs[k][1], evs[k][2], hints)
            if ts - t <= 1e-12 * ts:
                return y
        mx, ml = self.classify(y, ux, ul, (hints[0], hints[1]))
        return solve_ivp_segment(self.rhs, y, ts - t, args=self.mode_args(ux, ul, mx, ml),
                                 method=self._method, rtol=self._rtol,
                                 atol=self._atol)[1].tolist()


class TanhFriction:
    """Eq (17) smoothed over a velocity band: ``alpha1 tanh(v / v_eps)`` for ``v >= 0``,
    ``alpha2 tanh(v / v_eps)`` below (module docstring).

    Parameters
    ----------
    dynamics : CraneDynamics
        The crane (its friction levels) and its equations of motion.
    v_eps : float
        The band [m/s], > 0.
    locked : tuple of bool
        Travel / hoist held fixed (acceleration 0).
    """

    def __init__(self, dynamics: CraneDynamics, v_eps: float,
                 locked: tuple[bool, bool] = (False, False)) -> None:
        tr, ho = dynamics.params.travel, dynamics.params.hoist
        self.levels = ((float(tr.alpha1), float(tr.alpha2)), (float(ho.alpha1),
                                                               float(ho.alpha2)))
        self.inertia = (float(tr.J), float(ho.J))
        self.v_eps = float(v_eps)
        (a1x, a2x), (a1l, a2l) = self.levels
        inv_eps = 1.0 / self.v_eps
        #: ``1 / v_eps``, as the right-hand side uses it.
        self.inv_eps = inv_eps
        tanh = math.tanh
        free_x, free_l = not locked[0], not locked[1]
        dyn = dynamics.rhs

        def force(v: float, a1: float, a2: float) -> float:
            f = tanh(v * inv_eps)
            return f * (a1 if f >= 0.0 else a2)

        def rhs(x: float, vx: float, l: float, vl: float, th: float, om: float,  # noqa: E741
                ux: float, ul: float) -> tuple[float, ...]:
            return dyn(x, vx, l, vl, th, om, ux, ul, force(vx, a1x, a2x), force(vl, a1l, a2l),
                       free_x, free_l)

        self._force = force
        #: ``rhs(x, v_x, l, v_l, theta, omega, u_x, u_l)``: the plant's right-hand side.
        self.rhs: Rhs = rhs

    def force(self, v: float, axis: int) -> float:
        """Friction force of ``axis`` (0 travel, 1 hoist) at the velocity ``v``."""
        return self._force(v, *self.levels[axis])

    def stiffness(self) -> float:
        """Largest slope of the friction per inertia, ``alpha / (v_eps J)`` [1/s]: what a
        fixed-step integrator must resolve."""
        return max(max(lv) / j for lv, j in zip(self.levels, self.inertia)) / self.v_eps
