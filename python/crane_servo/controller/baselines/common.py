"""Pieces the baseline controllers share: the signal dict, the measurement check, the paper's
servo loop of one axis (used for the hoist of the LQR baseline)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...errors import CraneServoError
from ...types.config import (TRAVEL_LIMIT_M, AxisConfig, ControllerConfig, Fault, Flag,
                             HoistZone, Phase, Status)
from ..twin import FRICTION_DEADBAND, SIGNAL_NAMES

__all__ = ["signals_dict", "measurement_faults", "MovingController", "PaperAxis", "state_flags"]


def signals_dict(**values: Any) -> dict[str, Any]:
    """A signal dict with every key of :data:`SIGNAL_NAMES`; the ones not given are 0."""
    out: dict[str, Any] = dict.fromkeys(SIGNAL_NAMES, 0.0)
    for key in ("sample", "phase", "faults", "flags"):
        out[key] = 0
    out.update(values)
    return out


def state_flags(phase: int, sat_x: bool, sat_l: bool) -> int:
    """Flags of a step: MOVING / CORRECTION from the phase, SAT_X / SAT_L."""
    flags = 0
    if phase != Phase.IDLE:
        flags |= int(Flag.MOVING)
    if phase == Phase.CORRECTION:
        flags |= int(Flag.CORRECTION)
    if sat_x:
        flags |= int(Flag.SAT_X)
    if sat_l:
        flags |= int(Flag.SAT_L)
    return flags


def measurement_faults(config: ControllerConfig, y_x: float, y_l: float, y_theta: float) -> int:
    """Fault bits of a measurement, by the paper controller's rules (0 when valid)."""
    faults = 0
    if not (math.isfinite(y_x) and math.isfinite(y_l) and math.isfinite(y_theta)):
        faults |= Fault.NONFINITE
    if math.isfinite(y_l) and not config.rope_min <= y_l <= config.rope_max:
        faults |= Fault.ROPE_LENGTH
    if math.isfinite(y_theta) and abs(y_theta) >= config.swing_limit:
        faults |= Fault.SWING_ANGLE
    if math.isfinite(y_x) and not abs(y_x) <= TRAVEL_LIMIT_M:
        faults |= Fault.TRAVEL_POSITION
    return int(faults)


class MovingController:
    """What every baseline does around its own step: moves on its reference (one at a time),
    and :meth:`step_voltages`. A subclass sets ``_reference`` (a
    :class:`~crane_servo.controller.baselines.reference.MoveReference`) and ``_status``, and
    defines :meth:`step`."""

    _reference: Any
    _status: Status

    def start_move(self, x_target: float, l_target: float,
                   zone: HoistZone = HoistZone.ACCELERATING) -> None:
        """Plan a move to ``(x_target, l_target)`` [m] (refused while one runs)."""
        if self._reference.moving:
            raise CraneServoError("move in progress")
        self._reference.start(x_target, l_target, HoistZone(zone))

    def step(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, dict[str, Any]]:
        """One step from the measurement: the voltages and the signals."""
        raise NotImplementedError

    def step_voltages(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, Status]:
        """:meth:`step` returning only ``(u, status)``."""
        u, _ = self.step(y_x, y_l, y_theta)
        return u, self._status


class PaperAxis:
    """The paper's servo loop of one axis: feedforward (eq 19), feedback (eq 13), observer
    (eq 16), fed the applied voltage and a computed disturbance.

    Parameters
    ----------
    axis : AxisConfig
        Model, gains and limits of the axis.
    ts : float
        Sample time [s].
    """

    def __init__(self, axis: AxisConfig, ts: float) -> None:
        self.axis, self.ts = axis, float(ts)
        self.phi = (1.0 - axis.a) / axis.b
        self.gamma = self.ts / axis.b
        self.lam = axis.bd / axis.b
        self.p_hat = self.v_hat = 0.0

    def reset(self, p0: float) -> None:
        """Estimate ``[p0, 0]``."""
        self.p_hat, self.v_hat = float(p0), 0.0

    def friction(self, v: float) -> float:
        """Coulomb friction of eq (17) at the (reference) speed ``v``."""
        if v > FRICTION_DEADBAND:
            return self.axis.alpha1
        if v < -FRICTION_DEADBAND:
            return -self.axis.alpha2
        return 0.0

    def voltages(self, p_rm: float, v_rm: float, u_c: float, fd: float
                 ) -> tuple[float, float, float]:
        """``(u_ff, u_fb, u_raw)`` of the step."""
        u_ff = self.phi * v_rm + self.gamma * u_c + self.lam * fd
        u_fb = self.axis.k_pos * (p_rm - self.p_hat) + self.axis.k_vel * (v_rm - self.v_hat)
        return u_ff, u_fb, u_ff + u_fb

    def saturate(self, u: float) -> float:
        """Clamp to the voltage limit."""
        return min(max(u, -self.axis.u_max), self.axis.u_max)

    def update(self, y: float, u: float, fd: float) -> None:
        """Observer step of eq (16) with the applied voltage ``u``."""
        a = self.axis
        e = y - self.p_hat
        p_hat = self.p_hat + self.ts * self.v_hat + a.l_pos * e
        self.v_hat = a.a * self.v_hat + a.b * u - a.bd * fd + a.l_vel * e
        self.p_hat = p_hat
