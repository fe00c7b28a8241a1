"""The simulated nonlinear crane: the *truth* the harness closes the loop around.

:class:`CranePlant` puts together the parts of :mod:`crane_servo.sim`: the equations of
motion, eqs (6)-(8) (:mod:`~crane_servo.sim.dynamics`, the one implementation), a Coulomb
friction model (:mod:`~crane_servo.sim.friction`: stick-slip by default, or tanh-smoothed),
the encoders (:mod:`~crane_servo.sim.encoders`) and an integrator
(:mod:`~crane_servo.sim.integrators`: fixed-step RK4 by default, ``solve_ivp`` as the
reference), configured by :class:`~crane_servo.sim.options.PlantOptions`.

State ``[x, v_x, l, v_l, theta, omega]`` (:data:`STATE_NAMES`; metres, m/s, radians, rad/s),
``theta`` positive toward +x.

Inputs and sensors: :meth:`CranePlant.step` clips the voltages to the plant's own ``u_max``,
optionally rounds them to a PWM step, and holds them over ``[t, t + ts]`` (zero-order hold);
:meth:`CranePlant.read` reads the encoders at the state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigError, CraneServoError
from ..model.params import CraneParams
from .dynamics import CraneDynamics
from .encoders import Encoders, Reading
from .friction import StickSlip, TanhFriction
from .integrators import Rhs, rk4_fixed, solve_ivp_interval
from .options import PlantOptions

__all__ = ["CranePlant", "PlantError", "rest_state", "STATE_NAMES"]

#: Names of the state entries, in order.
STATE_NAMES = ("x", "v_x", "l", "v_l", "theta", "omega")

#: Largest ``h * lambda`` the RK4 stability guard accepts (RK4's real-axis limit is 2.785).
_RK4_STABILITY = 2.0
#: ``h * lambda`` of the automatic RK4 substep, and its upper bound [s]. 0.3, not the stability
#: limit: in the closed loop an axis creeps inside the tanh band for seconds, and at 1.5 the
#: four trips were 0.64 mm / 1.5 mrad off their own solve_ivp run (0.3: 0.4 um / 2e-8 rad,
#: tests/python/test_batch_plant.py).
_RK4_AUTO_HLAMBDA = 0.3
_RK4_DEFAULT_STEP = 5e-3
#: Automatic RK4 substep without friction stiffness (stick-slip friction or none) [s].
_RK4_SMOOTH_STEP = 2e-3


class PlantError(CraneServoError):
    """The simulated plant left its valid domain (rope length <= 0 or a non-finite state)."""


def rest_state(x: float = 0.0, l: float = 0.25, theta: float = 0.0,  # noqa: E741
               omega: float = 0.0) -> np.ndarray:
    """Return the state ``[x, 0, l, 0, theta, omega]``: axes at rest, optional initial swing."""
    return np.array([x, 0.0, l, 0.0, theta, omega], dtype=float)


class CranePlant:
    """Nonlinear overhead crane, eqs (6)-(8), integrated over zero-order-hold samples.

    Parameters
    ----------
    params : CraneParams
        The plant's own parameter set (the truth; may differ from the controller's, e.g.
        ``dataclasses.replace(paper_crane(), travel=paper_crane().travel.scaled(J=1.1))``).
    options : PlantOptions
        Friction, damping, sensors, integrator.
    initial_state : array_like, shape (6,), optional
        ``[x, v_x, l, v_l, theta, omega]``; default :func:`rest_state` ``()`` (x = 0,
        l = 0.25 m, at rest, no swing).

    Raises
    ------
    ConfigError
        On an invalid state, or if the RK4 substep cannot resolve the friction band
        (``rk4_max_step * alpha / (v_eps J) > 2``).

    Examples
    --------
    >>> from crane_servo.model.params import paper_crane
    >>> plant = CranePlant(paper_crane(), initial_state=rest_state(0.05, 0.25, theta=0.02))
    >>> u_hold = plant.hold_voltage()
    >>> state = plant.step([2.0, u_hold], 0.01)
    >>> y = plant.measure()
    """

    def __init__(self, params: CraneParams, options: PlantOptions = PlantOptions(),
                 initial_state: ArrayLike | None = None) -> None:
        if not isinstance(params, CraneParams):
            raise ConfigError(f"params must be a CraneParams, got {type(params).__name__}")
        if not isinstance(options, PlantOptions):
            raise ConfigError(f"options must be a PlantOptions, got {type(options).__name__}")
        self._params = params
        self._options = options
        self._u_max = float(params.u_max)
        self._dynamics = CraneDynamics(params, options.damping)
        self.encoders = Encoders(params.resolution, options.encoder_zero, options.noise_std,
                                 options.quantization, options.seed)
        locked = (options.lock_travel, options.lock_hoist)
        self._ss: StickSlip | None = None
        self._tanh: TanhFriction | None = None
        self._rhs: Rhs
        if options.friction and options.friction_model == "stick_slip":
            self._ss = StickSlip(self._dynamics, static_factor=options.static_factor,
                                 v_stick=options.v_stick, locked=locked, method=options.method,
                                 rtol=options.rtol, atol=options.atol)
            self._rhs = self._dynamics.rhs
        elif options.friction:
            self._tanh = TanhFriction(self._dynamics, options.v_eps, locked)
            self._rhs = self._tanh.rhs
        else:
            dyn, free = self._dynamics.rhs, (not locked[0], not locked[1])

            def frictionless(x: float, vx: float, l: float, vl: float, th: float,  # noqa: E741
                             om: float, ux: float, ul: float) -> tuple[float, ...]:
                return dyn(x, vx, l, vl, th, om, ux, ul, 0.0, 0.0, *free)

            self._rhs = frictionless
        lam = self.friction_stiffness()
        if options.rk4_max_step is None:
            self._rk4_h = _RK4_SMOOTH_STEP if lam == 0 else min(_RK4_DEFAULT_STEP,
                                                                _RK4_AUTO_HLAMBDA / lam)
        else:
            self._rk4_h = float(options.rk4_max_step)
        if options.integrator == "rk4" and self._rk4_h * lam > _RK4_STABILITY:
            raise ConfigError(
                f"rk4_max_step={options.rk4_max_step} cannot resolve the friction band: "
                f"h*lambda = {self._rk4_h * lam:.2f} > {_RK4_STABILITY} "
                f"(lambda = alpha/(v_eps J) = {lam:.1f} 1/s); lower rk4_max_step or "
                f"raise v_eps")
        self._state = rest_state() if initial_state is None else self._check_state(initial_state)
        self._t = 0.0
        self._applied = np.zeros(2)

    def _check_state(self, state: ArrayLike) -> np.ndarray:
        arr = np.array(state, dtype=float).reshape(-1)
        if arr.shape != (6,) or not np.all(np.isfinite(arr)):
            raise ConfigError(f"state must be 6 finite numbers [x, v_x, l, v_l, theta, omega], "
                              f"got {state!r}")
        if arr[2] <= 0:
            raise ConfigError(f"rope length l must be > 0, got {arr[2]}")
        if self._options.lock_travel and arr[1] != 0:
            raise ConfigError("lock_travel needs v_x = 0 in the state")
        if self._options.lock_hoist and arr[3] != 0:
            raise ConfigError("lock_hoist needs v_l = 0 in the state")
        return arr

    # ------------------------------------------------------------------ properties
    @property
    def params(self) -> CraneParams:
        """The plant's own parameter set."""
        return self._params

    @property
    def options(self) -> PlantOptions:
        """The plant options."""
        return self._options

    @property
    def state(self) -> np.ndarray:
        """A copy of the state ``[x, v_x, l, v_l, theta, omega]``."""
        return self._state.copy()

    @property
    def rk4_step(self) -> float:
        """The largest RK4 substep in use [s] (``rk4_max_step`` or the automatic one)."""
        return self._rk4_h

    @property
    def t(self) -> float:
        """Simulated time since the last :meth:`reset` [s]."""
        return self._t

    @property
    def applied_voltage(self) -> np.ndarray:
        """The voltage the last :meth:`step` applied (after saturation and PWM) [V]."""
        return self._applied.copy()

    def reset(self, state: ArrayLike | None = None) -> None:
        """Set the state (default :func:`rest_state` ``()``), time 0, re-seed the noise."""
        self._state = rest_state() if state is None else self._check_state(state)
        self._t = 0.0
        self._applied = np.zeros(2)
        self.encoders.reset()

    # ------------------------------------------------------------------ physics
    def hold_voltage(self) -> float:
        """Hoist voltage that holds a still, hanging load: ``-c_l m g / K_l`` [V]."""
        return self._dynamics.hold_voltage()

    def friction_stiffness(self) -> float:
        """Largest slope of the friction per inertia [1/s]: ``alpha / (v_eps J)`` for tanh
        friction, 0 for stick-slip friction (no smoothing band) or friction off."""
        return 0.0 if self._tanh is None else self._tanh.stiffness()

    def friction(self, v: ArrayLike) -> np.ndarray:
        """Kinetic Coulomb friction ``[f_cfx(v_x), f_cfl(v_l)]`` at the velocities ``v``.

        tanh model: ``alpha tanh(v / v_eps)``. Stick-slip: ``alpha1`` / ``-alpha2`` for
        ``|v| > v_stick``, and 0 inside the rest band, where the friction is a holding force
        that depends on the whole state and the voltages (:meth:`friction_force`).
        """
        vx, vl = (float(x) for x in np.asarray(v, dtype=float).reshape(2))
        model = self._tanh or self._ss
        if model is None:
            return np.zeros(2)
        force = model.force if isinstance(model, TanhFriction) else model.kinetic_force
        return np.array([force(vx, 0), force(vl, 1)])

    def slip_modes(self, state: ArrayLike, u: ArrayLike) -> tuple[int, int]:
        """Stick-slip mode of ``(travel, hoist)`` at ``state`` under ``u`` (as applied).

        ``0`` = stuck (or locked), ``+1`` / ``-1`` = slipping with kinetic friction
        ``alpha1`` / ``-alpha2``. Without stick-slip friction: the sign of each velocity
        (``0`` for a locked axis or a velocity of exactly 0).
        """
        s = self._check_state(state).tolist()
        ux, ul = np.asarray(u, dtype=float).reshape(2)
        if self._ss is not None:
            return self._ss.classify(s, float(ux), float(ul))
        o = self._options
        mx = 0 if o.lock_travel else (s[1] > 0) - (s[1] < 0)
        ml = 0 if o.lock_hoist else (s[3] > 0) - (s[3] < 0)
        return (mx, ml)

    def friction_force(self, state: ArrayLike, u: ArrayLike) -> np.ndarray:
        """Coulomb friction ``[f_cfx, f_cfl]`` the plant applies at ``state`` under ``u``.

        For a stuck stick-slip axis this is the holding force that keeps its acceleration
        at 0 (within the breakaway level); for a slipping one ``alpha1`` / ``-alpha2``; for
        tanh friction :meth:`friction` of the velocities. A locked axis reports its
        constraint force the same way.
        """
        s = self._check_state(state).tolist()
        ux, ul = np.asarray(u, dtype=float).reshape(2)
        if self._ss is None:
            return self.friction([s[1], s[3]])
        return np.array(self._ss.friction_force(s, float(ux), float(ul)))

    def linear_system(self, state: ArrayLike, u: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Return ``(A, b)`` with ``A @ [x'', l'', theta''] = b`` at ``state`` under ``u``.

        The rows are eq (7), eq (8) and eq (6) with the acceleration terms of ``f_d`` moved
        to the left (:mod:`crane_servo.sim.dynamics`), with the friction of
        :meth:`friction_force` (so a stuck stick-slip axis gets ``b`` that makes its
        acceleration 0). Locks are not applied here.
        """
        s = self._check_state(state)
        return self._dynamics.linear_system(s, u, self.friction_force(s, u))

    def accelerations(self, state: ArrayLike, u: ArrayLike) -> tuple[float, float, float]:
        """Return ``(x'', l'', theta'')`` at ``state`` under the voltage ``u`` (as applied)."""
        s = self._check_state(state)
        ux, ul = np.asarray(u, dtype=float).reshape(2)
        d = self._derivs(s.tolist(), float(ux), float(ul))
        return (d[1], d[3], d[5])

    def derivatives(self, t: float, state: ArrayLike, u: ArrayLike) -> np.ndarray:
        """ODE right-hand side ``d state / dt`` (``t`` unused; ``u`` taken as applied).

        With stick-slip friction this is the Karnopp right-hand side of the mode
        :meth:`slip_modes` picks at ``state``: a stuck axis has zero velocity derivative and
        zero acceleration (its velocity, at most ``v_stick``, counts as 0).
        """
        del t
        s = np.asarray(state, dtype=float).reshape(6)
        ux, ul = np.asarray(u, dtype=float).reshape(2)
        return np.array(self._derivs(s.tolist(), float(ux), float(ul)))

    def _derivs(self, s: list[float], ux: float, ul: float) -> tuple[float, ...]:
        if self._ss is None:
            return self._rhs(*s, ux, ul)
        mx, ml = self._ss.classify(s, ux, ul)  # snaps in-band velocities of s
        return self._rhs(*s, *self._ss.mode_args(ux, ul, mx, ml))

    def energy(self, state: ArrayLike | None = None, u: ArrayLike = (0.0, 0.0)) -> float:
        """Mechanical energy of the whole crane at ``state`` (default: the current one) under
        constant voltages ``u``; conserved without friction and damping
        (:meth:`CraneDynamics.energy <crane_servo.sim.dynamics.CraneDynamics.energy>`)."""
        return self._dynamics.energy(self._state if state is None else state, u)

    def pendulum_energy(self, state: ArrayLike | None = None) -> float:
        """Swing energy per unit mass, ``l^2 w^2 / 2 + g l (1 - cos theta)`` [J/kg], at
        ``state`` (default: the current one)."""
        return self._dynamics.pendulum_energy(self._state if state is None else state)

    # ------------------------------------------------------------------ simulation
    def apply_limits(self, u: ArrayLike) -> np.ndarray:
        """Return the voltage the actuators would apply: saturated, then PWM-rounded."""
        return np.array(self._limits(u))

    def _limits(self, u: ArrayLike) -> tuple[float, float]:
        arr = np.asarray(u, dtype=float)
        if arr.shape != (2,):
            raise ConfigError(f"u must be 2 finite voltages [u_x, u_l], got {u!r}")
        ux, ul = float(arr[0]), float(arr[1])
        if not (math.isfinite(ux) and math.isfinite(ul)):
            raise ConfigError(f"u must be 2 finite voltages [u_x, u_l], got {u!r}")
        o = self._options
        lim = self._u_max
        if o.saturate:
            ux = min(max(ux, -lim), lim)
            ul = min(max(ul, -lim), lim)
        step = o.pwm_step
        if step > 0:
            ux = step * round(ux / step)
            ul = step * round(ul / step)
            if o.saturate:  # rounding must not push past the limit
                top = step * math.floor(lim / step + 1e-12)
                ux = min(max(ux, -top), top)
                ul = min(max(ul, -top), top)
        return ux, ul

    def step(self, u: ArrayLike, ts: float) -> np.ndarray:
        """Hold ``u`` (after :meth:`apply_limits`) over ``[t, t + ts]`` and integrate.

        Parameters
        ----------
        u : array_like, shape (2,)
            Commanded voltages ``[u_x, u_l]`` [V].
        ts : float
            Sample interval [s].

        Returns
        -------
        numpy.ndarray, shape (6,)
            The new state (a copy).

        Raises
        ------
        ConfigError
            On a bad ``u`` or ``ts``.
        PlantError
            If the rope length reaches 0 or the state becomes non-finite.
        """
        if isinstance(ts, bool) or not isinstance(ts, (int, float)) or not math.isfinite(ts) \
                or ts <= 0:
            raise ConfigError(f"ts must be finite and > 0, got {ts!r}")
        ux, ul = self._limits(u)
        o = self._options
        end: Sequence[float]
        if self._ss is not None:
            n = max(1, math.ceil(ts / self._rk4_h - 1e-9))
            end = (self._ss.advance_rk4(self._state.tolist(), ts / n, n, ux, ul)
                   if o.integrator == "rk4" else
                   self._ss.advance_ivp(self._state.tolist(), ts, ux, ul))
        elif o.integrator == "rk4":
            n = max(1, math.ceil(ts / self._rk4_h - 1e-9))
            end = rk4_fixed(self._rhs, self._state.tolist(), ts / n, n, (ux, ul))
        else:
            end = solve_ivp_interval(self._rhs, self._state, ts, args=(ux, ul),
                                     method=o.method, rtol=o.rtol, atol=o.atol).tolist()
        if not all(map(math.isfinite, end)) or end[2] <= 0:
            raise PlantError(f"plant left its domain at t = {self._t + ts:.4f} s: state {end}")
        self._state = np.array(end)
        self._t += ts
        self._applied = np.array((ux, ul))
        return np.array(end)

    def read(self, state: ArrayLike | None = None) -> Reading:
        """Read the encoders at ``state`` (default: the current state), drawing fresh noise."""
        s = self._state if state is None else np.asarray(state, dtype=float).reshape(6)
        return self.encoders.read([s[0], s[2], s[4]])

    def measure(self, state: ArrayLike | None = None) -> np.ndarray:
        """Return ``[y_x, y_l, y_theta]`` [m, m, rad] after quantization (and noise)."""
        return self.read(state).y

    def counts(self, state: ArrayLike | None = None) -> np.ndarray:
        """Return the raw integer encoder counts of ``x``, ``l``, ``theta``."""
        return self.read(state).counts
