"""The controller configuration: the data the C ABI's ``cs_config_d`` holds, in Python.

Field names and order are those of ``include/crane_servo/crane_servo.h``; the binding, the
Python twin and the code generator all consume this one type. It is produced by
:func:`crane_servo.design.gains.design` and normally not written by hand.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..errors import ConfigError
from ..validation import flag, integer, real

__all__ = ["AxisConfig", "ControllerConfig", "ControllerMode", "CorrectionMode",
           "EnhancedConfig", "HoistZone", "Phase", "Status", "Fault", "Flag"]


class Status(enum.IntEnum):
    """``cs_status`` codes of the C ABI."""

    OK = 0
    ERR_NULL = 1
    ERR_STORAGE = 2
    ERR_CONFIG = 3
    ERR_NOT_READY = 4
    ERR_BUSY = 5
    ERR_MOVE = 6
    FAULT = 7


#: Plausible travel range [m] of a measurement, a reset and a target (``kTravelLimit`` in
#: config.hpp): a larger finite value is a sensor or caller error, not a position.
TRAVEL_LIMIT_M = 1.0e4


class Fault(enum.IntFlag):
    """Bits of the ``faults`` signal."""

    NONFINITE = 1
    ROPE_LENGTH = 2
    SWING_ANGLE = 4
    LATCHED = 8
    TRAVEL_POSITION = 16  # |x| > TRAVEL_LIMIT_M (fixed point: outside the position format)


class Flag(enum.IntFlag):
    """Bits of the ``flags`` signal."""

    SAT_X = 1
    SAT_L = 2
    MOVING = 4
    SWING_DAMPING = 8
    CORRECTION = 16
    #: Fixed point only: a value of the step was clamped to its Q format's range.
    FIXED_SATURATED = 32


class HoistZone(enum.IntEnum):
    """Where the hoist profile sits in a move (docs/paper_readings.md)."""

    ACCELERATING = 0
    DECELERATING = 1


class CorrectionMode(enum.IntEnum):
    """How a move corrects the travel reference after t_f (``cs_correction``).

    ``PAPER`` is the paper's t_p correction (Steps 1-3: the velocity set at t_f and at
    t_f + t_p/2, swing damping off), kept bit for bit for the paper's experiment. ``SMOOTH``
    (the default of a configuration) is a smooth move that lands exactly on the target with
    zero velocity and acceleration, swing damping on in its first half (docs/algorithm.md).
    """

    PAPER = 0
    SMOOTH = 1


class ControllerMode(enum.IntEnum):
    """Which servo law runs (``cs_mode``).

    ``PAPER`` is the paper's law, bit for bit. ``ENHANCED`` (opt-in, docs/enhanced_mode.md)
    adds a swing observer and swing regulator that stays on through t_p, and a constant
    disturbance state in each axis observer (offset-free under an unknown load).
    """

    PAPER = 0
    ENHANCED = 1


class Phase(enum.IntEnum):
    """Phase of the controller in a step."""

    IDLE = 0
    MOTION = 1
    CORRECTION = 2


@dataclass(frozen=True)
class AxisConfig:
    """One axis of the controller (travel or hoist), units in the crane's coordinates.

    Attributes
    ----------
    a, b, bd : float
        ZOH velocity model ``v(k+1) = a v(k) + b u(k) - bd f_d(k)`` (b in m/s per V).
    k_pos, k_vel : float
        State-feedback gain ``K_i`` [V/m, V/(m/s)].
    l_pos, l_vel : float
        Predictor observer gain ``L_i`` [-, 1/s].
    c : float
        ``r_g * R_p``: scales crane forces into eqs (7)-(8) [m].
    alpha1, alpha2 : float
        Coulomb friction for positive / negative motion.
    u_max : float
        Voltage limit [V].
    accel_max, speed_max : float
        Trajectory limits [m/s^2], [m/s].
    """

    a: float
    b: float
    bd: float
    k_pos: float
    k_vel: float
    l_pos: float
    l_vel: float
    c: float
    alpha1: float
    alpha2: float
    u_max: float
    accel_max: float
    speed_max: float

    def __post_init__(self) -> None:
        # Types only: the values' ranges are the controller's to judge (validate_config,
        # cs_init_*), so a configuration can be built to be refused.
        for f in dataclasses.fields(self):
            real(f"AxisConfig.{f.name}", getattr(self, f.name))


@dataclass(frozen=True)
class EnhancedConfig:
    """Gains of the enhanced mode (``cs_enhanced_d``); all zero and unused in the paper's mode.

    Produced by :func:`crane_servo.design.enhanced.enhance`.

    Attributes
    ----------
    obs_theta, obs_omega : float
        Swing observer gains (current-estimator form) on the angle innovation [-, 1/s].
    k_angle, k_rate : float
        Swing regulator: travel acceleration per swing angle and rate [m/s^2/rad, m/s].
    k_excursion, k_excursion_rate : float
        Swing regulator: pull of the reference back to the planned trajectory
        [1/s^2, 1/s].
    travel_l_dist, hoist_l_dist : float
        Disturbance rows of the augmented axis observers [force units per m].
    travel_l_pos, travel_l_vel, hoist_l_pos, hoist_l_vel : float
        Position and velocity rows of the augmented (3-state) axis observers.
    dist_max : float
        Bound on each disturbance estimate [force units] (a saturated estimate cannot run
        away on a stalled axis).
    """

    obs_theta: float = 0.0
    obs_omega: float = 0.0
    k_angle: float = 0.0
    k_rate: float = 0.0
    k_excursion: float = 0.0
    k_excursion_rate: float = 0.0
    travel_l_pos: float = 0.0
    travel_l_vel: float = 0.0
    travel_l_dist: float = 0.0
    hoist_l_pos: float = 0.0
    hoist_l_vel: float = 0.0
    hoist_l_dist: float = 0.0
    dist_max: float = 0.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            real(f"EnhancedConfig.{f.name}", getattr(self, f.name))


@dataclass(frozen=True)
class ControllerConfig:
    """Whole-controller configuration, field for field the C struct ``cs_config_d``.

    Attributes
    ----------
    ts : float
        Sample time [s].
    mass, gravity : float
        Load mass [kg] and gravitational acceleration [m/s^2].
    k_theta : float
        Swing-damping gain [m/s].
    rope_min, rope_max : float
        Valid rope-length range [m].
    swing_limit : float
        Fault threshold on ``|theta|`` [rad], at most pi/2 (where ``1 / cos`` is unbounded);
        the design's default is 0.35 (``crane_servo::kDefaultSwingLimit``).
    n_final, n_correction : int
        t_f and t_p in samples.
    enforce_passivity : bool
        Refuse ``k_theta < 1.5 * hoist.speed_max``.
    travel, hoist : AxisConfig
        The two axes.
    correction : CorrectionMode
        The t_p correction (default ``SMOOTH``; the paper's experiment selects ``PAPER``).
    mode : ControllerMode
        The servo law (default ``PAPER``; ``ENHANCED`` needs ``correction = SMOOTH``).
    enhanced : EnhancedConfig
        Gains of the enhanced mode (unused in the paper's).
    """

    ts: float
    mass: float
    gravity: float
    k_theta: float
    rope_min: float
    rope_max: float
    swing_limit: float
    n_final: int
    n_correction: int
    enforce_passivity: bool
    travel: AxisConfig
    hoist: AxisConfig = field()
    correction: CorrectionMode = CorrectionMode.SMOOTH
    mode: ControllerMode = ControllerMode.PAPER
    enhanced: EnhancedConfig = field(default_factory=EnhancedConfig)

    def __post_init__(self) -> None:
        # Types only (see AxisConfig): a number, an integer sample count, a flag, an axis.
        for name in ("ts", "mass", "gravity", "k_theta", "rope_min", "rope_max",
                     "swing_limit"):
            real(name, getattr(self, name))
        for name in ("n_final", "n_correction"):
            integer(name, getattr(self, name))
        flag("enforce_passivity", self.enforce_passivity)
        for name in ("travel", "hoist"):
            if not isinstance(getattr(self, name), AxisConfig):
                raise ConfigError(f"{name} must be an AxisConfig, got "
                                  f"{type(getattr(self, name)).__name__}")
        if isinstance(self.correction, (bool, np.bool_)) or not isinstance(
                self.correction, (int, np.integer)) or self.correction not in (
                    CorrectionMode.PAPER, CorrectionMode.SMOOTH):
            raise ConfigError(f"correction must be CorrectionMode.PAPER or SMOOTH, got "
                              f"{self.correction!r:.60}")
        if isinstance(self.mode, (bool, np.bool_)) or not isinstance(
                self.mode, (int, np.integer)) or self.mode not in (
                    ControllerMode.PAPER, ControllerMode.ENHANCED):
            raise ConfigError(f"mode must be ControllerMode.PAPER or ENHANCED, got "
                              f"{self.mode!r:.60}")
        if not isinstance(self.enhanced, EnhancedConfig):
            raise ConfigError(f"enhanced must be an EnhancedConfig, got "
                              f"{type(self.enhanced).__name__}")

    def axes(self) -> tuple[AxisConfig, AxisConfig]:
        """Return ``(travel, hoist)``."""
        return (self.travel, self.hoist)

    def replace(self, **changes: Any) -> "ControllerConfig":
        """Return a copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Return the configuration as nested plain data (C field names)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "ControllerConfig":
        """Build a configuration from :meth:`to_dict` output.

        Raises
        ------
        ConfigError
            If a field is missing or unknown, or a value is not of its field's type (nothing
            is coerced: 9.7 is not a sample count, ``"no"`` is not a flag).
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"a controller configuration must be a mapping, got "
                              f"{type(data).__name__}")
        _known_fields(cls, data, "")
        axes = {}
        for name in ("travel", "hoist"):
            if not isinstance(data[name], Mapping):
                raise ConfigError(f"{name} must be a mapping, got {type(data[name]).__name__}")
            _known_fields(AxisConfig, data[name], f"{name}.")
            axes[name] = AxisConfig(**{k: real(f"{name}.{k}", v)
                                       for k, v in data[name].items()})
        kwargs = {k: v for k, v in data.items() if k not in axes}
        correction = kwargs.pop("correction", cls.__dataclass_fields__["correction"].default)
        if isinstance(correction, int) and not isinstance(correction, bool) and \
                correction in (CorrectionMode.PAPER, CorrectionMode.SMOOTH):
            correction = CorrectionMode(correction)
        mode = kwargs.pop("mode", ControllerMode.PAPER)
        if isinstance(mode, int) and not isinstance(mode, bool) and \
                mode in (ControllerMode.PAPER, ControllerMode.ENHANCED):
            mode = ControllerMode(mode)
        enhanced = kwargs.pop("enhanced", {})
        if not isinstance(enhanced, Mapping):
            raise ConfigError(f"enhanced must be a mapping, got {type(enhanced).__name__}")
        unknown = sorted(f"enhanced.{k}" for k in enhanced
                         if k not in EnhancedConfig.__dataclass_fields__)
        if unknown:
            raise ConfigError(f"unknown configuration field(s): {', '.join(unknown)}")
        gains = EnhancedConfig(**{k: real(f"enhanced.{k}", v) for k, v in enhanced.items()})
        fields: dict[str, Any] = {**kwargs, **axes, "correction": correction, "mode": mode,
                                  "enhanced": gains}
        return cls(**fields)

    def to_json(self) -> str:
        """Return the configuration as a JSON text.

        Raises
        ------
        ConfigError
            If a value is not finite (JSON has no NaN or infinity).
        """
        try:
            return json.dumps(self.to_dict(), indent=2, allow_nan=False)
        except ValueError:
            raise ConfigError(f"cannot write the configuration as JSON: "
                              f"{_first_nonfinite(self)} is not finite") from None

    @property
    def t_final(self) -> float:
        """t_f in seconds."""
        return self.n_final * self.ts

    @property
    def t_correction(self) -> float:
        """t_p in seconds."""
        return self.n_correction * self.ts

    def is_finite(self) -> bool:
        """Return whether every number in the configuration is finite."""
        values = [v for k, v in self.to_dict().items() if not isinstance(v, dict)]
        for axis in self.axes():
            values.extend(dataclasses.asdict(axis).values())
        values.extend(dataclasses.asdict(self.enhanced).values())
        return all(math.isfinite(float(v)) for v in values)


def _known_fields(cls: type, data: Mapping[str, Any], prefix: str) -> None:
    """Refuse unknown and missing fields of ``data``, naming them."""
    names = [f.name for f in dataclasses.fields(cls)]
    unknown = sorted(f"{prefix}{k}" for k in data if k not in names)
    required = [f.name for f in dataclasses.fields(cls)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [f"{prefix}{n}" for n in required if n not in data]
    if unknown:
        raise ConfigError(f"unknown configuration field(s): {', '.join(unknown)}")
    if missing:
        raise ConfigError(f"missing configuration field(s): {', '.join(missing)}")


def _first_nonfinite(config: ControllerConfig) -> str:
    """Return the name of the first non-finite number of a configuration (or ``"a value"``)."""
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if isinstance(value, (AxisConfig, EnhancedConfig)):
            for g in dataclasses.fields(value):
                if not math.isfinite(float(getattr(value, g.name))):
                    return f"{f.name}.{g.name}"
        elif not math.isfinite(float(value)):
            return f.name
    return "a value"
