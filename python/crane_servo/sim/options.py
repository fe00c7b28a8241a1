"""Options of the simulated plant: how it departs from (or simplifies) the paper's model.

Friction model and levels, damping, actuator limits, sensors and integrator of
:class:`crane_servo.sim.plant.CranePlant`; validated on construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ConfigError
from .integrators import SOLVE_IVP_METHODS

__all__ = ["PlantOptions"]


def _finite_tuple(name: str, value: ArrayLike, n: int) -> tuple[float, ...]:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"PlantOptions.{name} must be {n} finite numbers, got {value!r}")
    return tuple(float(v) for v in arr)


@dataclass(frozen=True)
class PlantOptions:
    """How the simulated plant departs from (or simplifies) the paper's model.

    Attributes
    ----------
    friction : bool
        Coulomb friction on (eq 17).
    friction_model : {"stick_slip", "tanh"}
        ``"stick_slip"`` (default): Karnopp-type Coulomb friction with exact sticking
        (:mod:`crane_servo.sim.friction`). ``"tanh"``: eq (17) smoothed over the band ``v_eps``.
    damping : bool
        Viscous damping ``B`` on.
    v_eps : float
        Velocity band of the ``tanh`` friction smoothing [m/s], > 0 (``"tanh"`` only).
    v_stick : float
        Stick-slip: speed [m/s], > 0, up to which an axis counts as at rest where the plant
        (re)classifies it (start of a step or substep); default 1e-6 m/s, see
        :mod:`crane_servo.sim.friction`.
    static_factor : float
        Stick-slip: breakaway (static) level over the kinetic level ``alpha``, >= 1
        (default 1: static = kinetic, as eq 17).
    pwm_step : float
        Voltage resolution [V]: applied voltages are rounded to a multiple of it; 0 = none.
    saturate : bool
        Clip voltages to the plant's ``CraneParams.u_max``.
    noise_std : tuple of 3 floats
        Std of Gaussian measurement noise of ``x``, ``l``, ``theta`` in encoder counts
        (divide an SI value by ``CraneParams.resolution`` to get counts).
    seed : int or None
        Seed of the noise generator; :meth:`CranePlant.reset` re-seeds it.
    quantization : {"round", "floor"}
        Encoder quantizer: nearest count (unbiased) or truncation toward -inf.
    encoder_zero : tuple of 3 floats
        ``(x, l, theta)`` at which the encoders read 0 counts [m, m, rad].
    lock_travel, lock_hoist : bool
        Hold an axis fixed (``x'' = 0`` / ``l'' = 0``; its velocity must be 0), e.g. to
        study the pendulum with the trolley held.
    integrator : {"rk4", "solve_ivp"}
        Fixed-step RK4 (fast default) or ``scipy.integrate.solve_ivp`` (reference). With
        stick-slip friction both integrate mode by mode and stop at every stick/slip event.
    rk4_max_step : float or None
        Largest RK4 substep [s]; a ZOH interval ``ts`` uses ``ceil(ts / rk4_max_step)``
        equal substeps. ``None`` (default) picks, for stick-slip friction (or none), 2 ms
        (5 substeps per 10 ms sample), and for tanh friction ``min(5 ms, 0.3 / lambda)``
        with the friction stiffness ``lambda = alpha / (v_eps J)``
        (:meth:`CranePlant.friction_stiffness`): 52 substeps per sample at ``v_eps = 2e-4``
        (what agreement with the ``solve_ivp`` reference in the closed loop takes).
    method : str
        ``solve_ivp`` method.
    rtol, atol : float
        ``solve_ivp`` tolerances.
    """

    friction: bool = True
    friction_model: Literal["stick_slip", "tanh"] = "stick_slip"
    damping: bool = True
    v_eps: float = 2e-4
    v_stick: float = 1e-6
    static_factor: float = 1.0
    pwm_step: float = 0.0
    saturate: bool = True
    noise_std: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int | None = None
    quantization: Literal["round", "floor"] = "round"
    encoder_zero: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lock_travel: bool = False
    lock_hoist: bool = False
    integrator: Literal["rk4", "solve_ivp"] = "rk4"
    rk4_max_step: float | None = None
    method: str = "DOP853"
    rtol: float = 1e-10
    atol: float = 1e-12

    def __post_init__(self) -> None:
        for name in ("friction", "damping", "saturate", "lock_travel", "lock_hoist"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"PlantOptions.{name} must be a bool")
        for name in ("v_eps", "v_stick", "rk4_max_step", "rtol", "atol"):
            value = getattr(self, name)
            if name == "rk4_max_step" and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise ConfigError(f"PlantOptions.{name} must be finite and > 0, got {value!r}")
        if self.friction_model not in ("stick_slip", "tanh"):
            raise ConfigError(f"PlantOptions.friction_model must be 'stick_slip' or 'tanh', "
                              f"got {self.friction_model!r}")
        if isinstance(self.static_factor, bool) \
                or not isinstance(self.static_factor, (int, float)) \
                or not math.isfinite(self.static_factor) or self.static_factor < 1:
            raise ConfigError(f"PlantOptions.static_factor must be finite and >= 1, "
                              f"got {self.static_factor!r}")
        if isinstance(self.pwm_step, bool) or not isinstance(self.pwm_step, (int, float)) \
                or not math.isfinite(self.pwm_step) or self.pwm_step < 0:
            raise ConfigError(f"PlantOptions.pwm_step must be finite and >= 0, "
                              f"got {self.pwm_step!r}")
        noise = _finite_tuple("noise_std", self.noise_std, 3)
        if min(noise) < 0:
            raise ConfigError(f"PlantOptions.noise_std must be >= 0, got {self.noise_std!r}")
        object.__setattr__(self, "noise_std", noise)
        object.__setattr__(self, "encoder_zero",
                           _finite_tuple("encoder_zero", self.encoder_zero, 3))
        if self.seed is not None and (isinstance(self.seed, bool)
                                      or not isinstance(self.seed, (int, np.integer))):
            raise ConfigError(f"PlantOptions.seed must be an int or None, got {self.seed!r}")
        if self.quantization not in ("round", "floor"):
            raise ConfigError(f"PlantOptions.quantization must be 'round' or 'floor', "
                              f"got {self.quantization!r}")
        if self.integrator not in ("rk4", "solve_ivp"):
            raise ConfigError(f"PlantOptions.integrator must be 'rk4' or 'solve_ivp', "
                              f"got {self.integrator!r}")
        if self.method not in SOLVE_IVP_METHODS:
            raise ConfigError(f"PlantOptions.method must be one of {SOLVE_IVP_METHODS}, "
                              f"got {self.method!r}")
