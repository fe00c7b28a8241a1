"""The reference of a baseline's move: the paper's hoist LSPB and a travel acceleration profile.

Both axes are forward-Euler double integrators (eq 14), like the paper's reference model,
driven by the planned accelerations only (no swing term), so the travel reference lands on
the target with zero velocity when its profile does; at the end of the move the target is
held exactly. The hoist profile sits in the accelerating or the decelerating zone as in the
paper (docs/paper_readings.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ...types.config import ControllerConfig, HoistZone, Phase
from ..twin import LspbPlan, ReferenceSample, plan_lspb
from ...errors import ConfigError

__all__ = ["HoistSchedule", "MoveReference", "TravelProfile"]


@dataclass(frozen=True)
class HoistSchedule:
    """The hoist reference of a move.

    Attributes
    ----------
    l0 : float
        Rope length at the move's start [m].
    plan : LspbPlan
        The hoist's LSPB.
    start : int
        Sample at which the LSPB starts (0, or ``n_final - plan.n_total``).
    lengths : numpy.ndarray
        The reference's rope length before each of the move's ``n_final`` samples.
    """

    l0: float
    plan: LspbPlan
    start: int
    lengths: np.ndarray


#: ``profile(distance, hoist)`` -> travel acceleration per sample of the move.
TravelProfile = Callable[[float, HoistSchedule], np.ndarray]


class MoveReference:
    """Reference state and accelerations of the moves of a baseline controller.

    Parameters
    ----------
    config : ControllerConfig
        Sample time, limits, t_f and t_p.
    travel_profile : callable, optional
        ``travel_profile(distance, hoist)`` returns the travel acceleration of a move (at most
        ``n_final`` samples; ``hoist`` is the move's :class:`HoistSchedule`). Default: the
        paper's LSPB.
    """

    def __init__(self, config: ControllerConfig,
                 travel_profile: TravelProfile | None = None) -> None:
        self._ts = float(config.ts)
        self._n_final = int(config.n_final)
        self._n_move = self._n_final + int(config.n_correction)
        self._config = config
        self._profile = travel_profile
        self.reset(0.0, 0.0)

    def reset(self, x0: float, l0: float) -> None:
        """Reference ``[x0, 0, l0, 0]``, no move."""
        self.x_rm, self.v_xrm, self.l_rm, self.v_lrm = float(x0), 0.0, float(l0), 0.0
        self.moving = False
        self.j = 0
        self._ax = np.zeros(0)
        self._al = np.zeros(0)
        self._target = (float(x0), float(l0))

    def start(self, x_target: float, l_target: float, zone: HoistZone) -> None:
        """Plan a move from the reference position to the targets.

        Raises
        ------
        ConfigError
            If a profile does not fit in ``n_final`` samples.
        """
        cfg, n = self._config, self._n_final
        plan_l = plan_lspb(float(l_target) - self.l_rm, cfg.hoist.accel_max,
                           cfg.hoist.speed_max, self._ts)
        if plan_l.n_total > n:
            raise ConfigError(f"move refused: hoist profile needs {plan_l.n_total} samples, "
                              f"more than n_final = {n}")
        start = 0 if zone == HoistZone.ACCELERATING else n - plan_l.n_total
        al = np.array([plan_l.acceleration(j - start) for j in range(n)])
        # the hoist reference's rope length per sample (what a rope-following shaper uses)
        lengths = self._euler_positions(self.l_rm, al)
        distance = float(x_target) - self.x_rm
        if self._profile is None:
            plan_x = plan_lspb(distance, cfg.travel.accel_max, cfg.travel.speed_max, self._ts)
            ax = np.array([plan_x.acceleration(j) for j in range(plan_x.n_total)])
        else:
            hoist = HoistSchedule(self.l_rm, plan_l, start, lengths)
            ax = np.asarray(self._profile(distance, hoist), dtype=float)
        if len(ax) > n:
            raise ConfigError(f"move refused: travel profile needs {len(ax)} samples, more "
                              f"than n_final = {n}")
        self._ax = np.concatenate((ax, np.zeros(n - len(ax))))
        self._al = al
        self._target = (float(x_target), float(l_target))
        self.j = 0
        self.moving = True

    def _euler_positions(self, p0: float, accel: np.ndarray) -> np.ndarray:
        """Positions of the Euler double integrator from rest at ``p0`` (before each step),
        advanced as the reference is (eq 14), so that C++ and Python round alike."""
        out = np.empty(len(accel))
        p, v = float(p0), 0.0
        for j, a in enumerate(accel):
            out[j] = p
            p, v = p + self._ts * v, v + self._ts * float(a)
        return out

    def sample(self) -> ReferenceSample:
        """The reference of the coming step (no swing damping: baselines do their own)."""
        j = self.j
        if not self.moving:
            return ReferenceSample(self.x_rm, self.v_xrm, self.l_rm, self.v_lrm, sample=j)
        if j < self._n_final:
            return ReferenceSample(self.x_rm, self.v_xrm, self.l_rm, self.v_lrm,
                                   float(self._ax[j]), float(self._al[j]), Phase.MOTION,
                                   False, j)
        return ReferenceSample(self.x_rm, self.v_xrm, self.l_rm, self.v_lrm,
                               phase=Phase.CORRECTION, sample=j)

    def advance(self) -> None:
        """Eq (14) driven by the planned accelerations; the target held at the move's end."""
        r = self.sample()
        ts = self._ts
        self.x_rm, self.v_xrm = r.x_rm + ts * r.v_xrm, r.v_xrm + ts * r.a_xr
        self.l_rm, self.v_lrm = r.l_rm + ts * r.v_lrm, r.v_lrm + ts * r.a_lr
        self.j += 1
        if self.moving and self.j == self._n_final:
            # the profiles landed to rounding: hold the targets exactly from here
            (self.x_rm, self.l_rm), self.v_xrm, self.v_lrm = self._target, 0.0, 0.0
        if self.moving and self.j == self._n_move:
            self.moving = False
