"""Twin of ``servo_controller.hpp``: :class:`TwinController`, the servo law of Fig. 2.

One :meth:`TwinController.step` is docs/algorithm.md "One step" (the enhanced law:
docs/enhanced_mode.md); a measurement fault is a state, not an exception, as in the C ABI.
The blocks of observer.hpp, disturbance.hpp, feedforward.hpp, state_feedback.hpp and
swing_damping.hpp are its methods under "parts of Fig. 2".
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ...errors import ConfigError, CraneServoError
from ...types.config import (TRAVEL_LIMIT_M, AxisConfig, ControllerConfig, ControllerMode,
                             Fault, Flag, HoistZone, Phase, Status)
from ...types.config_rules import validate_config
from ...validation import PLAIN_FLOATS, flag, real
from .enhanced import _sincos
from .lspb_reference import LspbReference
from .reference_source import ReferenceSample

__all__ = ["FRICTION_DEADBAND", "SIGNAL_NAMES", "TwinController"]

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
        Gains, model and limits; validated by :func:`.validate_config`.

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

        Each axis gets a sample-exact LSPB profile (:func:`.plan_lspb`). The travel profile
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
