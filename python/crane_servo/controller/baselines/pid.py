"""Cascaded PID position loop per axis, as an industrial drive has it: the ``pid`` baseline.

Per axis: an outer proportional position loop gives the speed set point
``v_set = v_r + kp_x (p_r - y)`` (speed feedforward of the reference), an inner PI speed
loop gives the voltage ``u = kp_v (v_set - v_f) + I``, with ``v_f`` the backward difference of
the encoder filtered by a first-order lag of time constant ``tau``; the integral is held while
the voltage saturates in the direction it would grow (conditional integration: anti-windup).
No swing feedback: a plain drive does not know the load swings.

Tuning rule (Kessler's magnitude optimum, applied twice, "Betragsoptimum"): the speed loop of
``J v' + B v = K u`` is ``Kv / (1 + s T)`` with ``T = J/B``, ``Kv = K/B``; its small lags sum
to ``T_sigma = Ts + tau`` (half a sample of hold, half a sample of the backward difference,
the filter). The PI cancels ``T``: ``Ti = T``, ``kp_v = T / (2 Kv T_sigma)``; the closed speed
loop is then about ``1 / (1 + 2 T_sigma s)``, and the position loop (an integrator behind it)
gets ``kp_x = 1 / (2 * 2 T_sigma)`` by the same rule. ``T`` and ``Kv`` come from the
controller's own discrete model (``a = exp(-Ts B/J)``, ``b / (1 - a) = K/B``).

The hoist's integrator starts at the voltage that holds the load at rest (``lambda c m g``,
the paper's static feedforward), as a drive's load-holding preset does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...types.config import AxisConfig, ControllerConfig, Fault, Status
from ...errors import ConfigError
from .common import MovingController, measurement_faults, signals_dict, state_flags
from .reference import MoveReference

__all__ = ["PidGains", "design_pid_axis", "PidAxis", "PidController"]


@dataclass(frozen=True)
class PidGains:
    """Gains of one axis's cascade.

    Attributes
    ----------
    kp_x : float
        Position loop gain [1/s].
    kp_v : float
        Speed loop gain [V/(m/s)].
    ti : float
        Integral time of the speed loop [s].
    alpha : float
        Speed filter coefficient per sample, ``Ts / (tau + Ts)``.
    u_max : float
        Voltage limit [V].
    """

    kp_x: float
    kp_v: float
    ti: float
    alpha: float
    u_max: float


def design_pid_axis(axis: AxisConfig, ts: float, filter_samples: float = 1.0) -> PidGains:
    """Magnitude-optimum gains of one axis (module docstring).

    Parameters
    ----------
    axis : AxisConfig
        The axis's discrete model ``a, b`` and voltage limit.
    ts : float
        Sample time [s].
    filter_samples : float
        Speed filter time constant ``tau`` in samples (>= 0).
    """
    if not (math.isfinite(filter_samples) and filter_samples >= 0):
        raise ConfigError(f"filter_samples must be >= 0, got {filter_samples}")
    tau = filter_samples * ts
    t_mech = -ts / math.log(axis.a)        # J / B
    gain = axis.b / (1.0 - axis.a)         # K / B [m/s per V]
    t_sigma = ts + tau
    kp_v = t_mech / (2.0 * gain * t_sigma)
    kp_x = 1.0 / (2.0 * 2.0 * t_sigma)
    return PidGains(kp_x=kp_x, kp_v=kp_v, ti=t_mech, alpha=ts / (tau + ts), u_max=axis.u_max)


class PidAxis:
    """State of one axis's cascade: last position, filtered speed, integral."""

    def __init__(self, gains: PidGains, ts: float) -> None:
        self.g, self.ts = gains, float(ts)
        self.reset(0.0)

    def reset(self, p0: float, integral: float = 0.0) -> None:
        """At rest at ``p0``, integral preset to ``integral`` [V]."""
        self.y_prev: float | None = None
        self.v_f = 0.0
        self.integral = float(integral)
        self.last = float(p0)

    def step(self, p_r: float, v_r: float, y: float) -> tuple[float, float]:
        """``(u_raw, u)`` for the reference ``(p_r, v_r)`` and the measurement ``y``."""
        g = self.g
        v_meas = 0.0 if self.y_prev is None else (y - self.y_prev) / self.ts
        self.v_f += g.alpha * (v_meas - self.v_f)
        error = v_r + g.kp_x * (p_r - y) - self.v_f
        u_raw = g.kp_v * error + self.integral
        u = min(max(u_raw, -g.u_max), g.u_max)
        # conditional integration: hold the integral while it would deepen the saturation
        if u == u_raw or (u_raw > u) != (error > 0):
            self.integral += g.kp_v * self.ts / g.ti * error  # ki_ts of pid_axis.hpp
        self.y_prev = y
        return u_raw, u


class PidController(MovingController):
    """The PID baseline as a closed-loop Controller (Python).

    Parameters
    ----------
    config : ControllerConfig
        The axes' models and limits, the sample time, t_f and t_p.
    filter_samples : float
        Speed filter time constant in samples.
    backend : {"python", "library"}
        The cascades in Python (:class:`PidAxis`) or in C++ (``pid_axis.hpp``).
    """

    def __init__(self, config: ControllerConfig, filter_samples: float = 1.0,
                 backend: str = "python") -> None:
        self._config = config
        ts = float(config.ts)
        self.gains = (design_pid_axis(config.travel, ts, filter_samples),
                      design_pid_axis(config.hoist, ts, filter_samples))
        if backend == "python":
            self._axes: tuple[Any, Any] = (PidAxis(self.gains[0], ts), PidAxis(self.gains[1], ts))
        elif backend == "library":
            from .binding import LibraryPidAxis
            self._axes = (LibraryPidAxis(self.gains[0], ts), LibraryPidAxis(self.gains[1], ts))
        else:
            raise ConfigError(f"unknown backend {backend!r:.60} (library or python)")
        hoist = config.hoist
        # voltage that holds the load at rest: lambda * f_dl with f_dl = -c m g (eq 5)
        self._hold = -hoist.bd / hoist.b * hoist.c * config.mass * config.gravity
        self._reference = MoveReference(config)
        self.reset(0.0, 0.0)

    def reset(self, x0: float, l0: float) -> None:
        """At rest at ``(x0, l0)``, faults cleared."""
        self._axes[0].reset(x0)
        self._axes[1].reset(l0, self._hold)
        self._reference.reset(x0, l0)
        self._faults = 0
        self._status = Status.OK

    def step(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, dict[str, Any]]:
        """One step of both cascades."""
        y_x, y_l, y_theta = float(y_x), float(y_l), float(y_theta)
        r = self._reference.sample()
        faults = self._faults | measurement_faults(self._config, y_x, y_l, y_theta)
        if faults:
            self._faults = faults | (int(Fault.LATCHED) if self._faults else 0)
            self._status = Status.FAULT
            return np.zeros(2), signals_dict(
                sample=r.sample, phase=int(r.phase), faults=self._faults,
                flags=state_flags(r.phase, False, False), y_x=y_x, y_l=y_l, y_theta=y_theta,
                x_rm=r.x_rm, v_xrm=r.v_xrm, l_rm=r.l_rm, v_lrm=r.v_lrm)
        tx, hl = self._axes
        raw_x, u_x = tx.step(r.x_rm, r.v_xrm, y_x)
        raw_l, u_l = hl.step(r.l_rm, r.v_lrm, y_l)
        signals = signals_dict(
            sample=r.sample, phase=int(r.phase), faults=0,
            flags=state_flags(r.phase, u_x != raw_x, u_l != raw_l),
            y_x=y_x, y_l=y_l, y_theta=y_theta, a_xr=r.a_xr, a_lr=r.a_lr,
            u_cx=r.a_xr, u_cl=r.a_lr, x_rm=r.x_rm, v_xrm=r.v_xrm, l_rm=r.l_rm, v_lrm=r.v_lrm,
            xhat_x=y_x, xhat_vx=tx.v_f, xhat_l=y_l, xhat_vl=hl.v_f,
            u_fb_x=raw_x, u_fb_l=raw_l, u_raw_x=raw_x, u_raw_l=raw_l, u_x=u_x, u_l=u_l)
        self._reference.advance()
        self._status = Status.OK
        return np.array([u_x, u_l]), signals
