"""Physical and trajectory parameters: the paper's Tables I and III as typed dataclasses.

Every value carries its unit in the field's metadata (``units(cls)`` lists them), and every
parameter set round-trips through JSON. ``paper_crane()`` and ``paper_trajectories()`` give
the values of ``docs/paper_readings.md`` (Table I as read there, Table III).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, TypeVar

from ..errors import ConfigError
from ..validation import finite, integer, positive

__all__ = [
    "AxisParams",
    "CraneParams",
    "AxisTrajectory",
    "TripTiming",
    "Trajectories",
    "paper_crane",
    "paper_trajectories",
    "units",
    "save_json",
    "load_json",
]

T = TypeVar("T")


def _unit(unit: str, doc: str) -> Any:
    return field(metadata={"unit": unit, "doc": doc})


def _check_finite_positive(obj: Any, allow_zero: tuple[str, ...] = (),
                           integers: tuple[str, ...] = (),
                           nested: Mapping[str, type] | None = None) -> None:
    """Check every field: a nested parameter set of its type, an integer, or a finite number
    > 0 (>= 0 in ``allow_zero``); raise :class:`ConfigError` naming the first bad one."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = f"{type(obj).__name__}.{f.name}"
        if nested and f.name in nested:
            if not isinstance(value, nested[f.name]):
                raise ConfigError(f"{name} must be {nested[f.name].__name__}, got "
                                  f"{type(value).__name__}")
        elif f.name in integers:
            integer(name, value, low=1)
        else:
            positive(name, value, allow_zero=f.name in allow_zero)


@dataclass(frozen=True)
class AxisParams:
    """Effective actuator model of one axis, eqs (7)-(8): ``J q'' + B q' = K v - f_d``.

    Attributes
    ----------
    J : float
        Effective inertia in the crane's coordinates.
    B : float
        Effective viscous damping.
    r_g : float
        Gear-box ratio.
    R_p : float
        Pulley radius [m].
    K : float
        Voltage-to-force constant.
    alpha1, alpha2 : float
        Coulomb friction for positive / negative motion (eq 17).
    """

    J: float = _unit("kg*m^2 (effective)", "effective inertia J_e")
    B: float = _unit("N*m*s/rad (effective)", "effective damping B_e")
    r_g: float = _unit("1", "gear-box ratio r_g")
    R_p: float = _unit("m", "pulley radius R_p")
    K: float = _unit("N*m/(A*Ohm) (effective)", "voltage-to-force constant K_e")
    alpha1: float = _unit("force (effective)", "Coulomb friction, positive motion")
    alpha2: float = _unit("force (effective)", "Coulomb friction, negative motion")

    def __post_init__(self) -> None:
        _check_finite_positive(self, allow_zero=("alpha1", "alpha2"))

    @property
    def c(self) -> float:
        """``r_g * R_p``: scales crane forces into the actuator equation [m]."""
        return self.r_g * self.R_p

    def scaled(self, **factors: float) -> "AxisParams":
        """Return a copy with some parameters multiplied by factors (for mismatch studies)."""
        unknown = sorted(set(factors) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ConfigError(f"AxisParams has no field(s) {', '.join(unknown)}")
        return dataclasses.replace(self, **{k: getattr(self, k) * finite(f"factor {k}", v)
                                            for k, v in factors.items()})


@dataclass(frozen=True)
class CraneParams:
    """The crane: both axes, the load, gravity and the sensors.

    Attributes
    ----------
    travel, hoist : AxisParams
        Table I rows.
    mass : float
        Load mass m [kg].
    gravity : float
        g [m/s^2].
    u_max : float
        Motor voltage limit [V].
    encoder_counts : int
        Encoder counts per revolution (pulleys and swing sensor).
    """

    travel: AxisParams
    hoist: AxisParams
    mass: float = _unit("kg", "load mass m")
    gravity: float = _unit("m/s^2", "gravitational acceleration g")
    u_max: float = _unit("V", "motor voltage limit")
    encoder_counts: int = _unit("counts/rev", "encoder resolution")

    def __post_init__(self) -> None:
        _check_finite_positive(self, integers=("encoder_counts",),
                               nested={"travel": AxisParams, "hoist": AxisParams})

    def axes(self) -> tuple[AxisParams, AxisParams]:
        """Return ``(travel, hoist)``."""
        return (self.travel, self.hoist)

    @property
    def resolution(self) -> tuple[float, float, float]:
        """Encoder resolution of x, l [m] and theta [rad]."""
        n = self.encoder_counts
        return (2 * math.pi * self.travel.R_p / n, 2 * math.pi * self.hoist.R_p / n,
                2 * math.pi / n)


@dataclass(frozen=True)
class AxisTrajectory:
    """LSPB limits and end points of one axis (Table III).

    Attributes
    ----------
    accel : float
        Acceleration limit a_i [m/s^2].
    speed : float
        Speed limit v_mi [m/s].
    start, final : float
        x_rmi(0), x_rmi(t_f) [m].
    """

    accel: float = _unit("m/s^2", "acceleration limit")
    speed: float = _unit("m/s", "speed limit")
    start: float = _unit("m", "start position")
    final: float = _unit("m", "final position")

    def __post_init__(self) -> None:
        _check_finite_positive(self, allow_zero=("start", "final"))


@dataclass(frozen=True)
class TripTiming:
    """Sampling and the durations of a trip.

    Attributes
    ----------
    ts : float
        Sample time [s].
    t_final : float
        t_f, end of motion [s].
    t_correction : float
        t_p, the position-correction interval after t_f [s].
    """

    ts: float = _unit("s", "sample time Ts")
    t_final: float = _unit("s", "t_f")
    t_correction: float = _unit("s", "t_p")

    def __post_init__(self) -> None:
        _check_finite_positive(self)
        for name in ("t_final", "t_correction"):
            n = getattr(self, name) / self.ts
            # The controller counts samples in uint32 (crane_servo.h).
            if not n <= 2 ** 32 - 1:
                raise ConfigError(f"TripTiming.{name} is {n:.6g} samples, more than the "
                                  f"controller's 2^32 - 1")
            if abs(n - round(n)) > 1e-9 * max(1.0, n):
                raise ConfigError(f"TripTiming.{name} must be a whole number of samples, "
                                  f"got {n}")
        if self.n_correction % 2:
            raise ConfigError("TripTiming.t_correction must be an even number of samples")

    @property
    def n_final(self) -> int:
        """t_f in samples."""
        return round(self.t_final / self.ts)

    @property
    def n_correction(self) -> int:
        """t_p in samples."""
        return round(self.t_correction / self.ts)

    @property
    def n_trip(self) -> int:
        """Samples of a whole trip, t_f + t_p."""
        return self.n_final + self.n_correction


@dataclass(frozen=True)
class Trajectories:
    """Table III: both axes and the timing.

    Attributes
    ----------
    travel, hoist : AxisTrajectory
        Limits and end points.
    timing : TripTiming
        Ts, t_f, t_p.
    """

    travel: AxisTrajectory
    hoist: AxisTrajectory
    timing: TripTiming

    def __post_init__(self) -> None:
        _check_finite_positive(self, nested={"travel": AxisTrajectory,
                                             "hoist": AxisTrajectory, "timing": TripTiming})


def paper_crane() -> CraneParams:
    """Return Table I as docs/paper_readings.md reads it, with m = 0.8 kg and g = 9.81."""
    return CraneParams(
        travel=AxisParams(J=75e-4, B=96.3e-3, r_g=13e-3, R_p=37.5e-3, K=14e-4,
                          alpha1=23e-4, alpha2=21e-4),
        hoist=AxisParams(J=66e-4, B=24.55e-2, r_g=13e-3, R_p=13.5e-3, K=14e-4,
                         alpha1=13e-4, alpha2=14e-4),
        mass=0.8, gravity=9.81, u_max=24.0, encoder_counts=4096,
    )


def paper_trajectories() -> Trajectories:
    """Return Table III: travel 0.05 -> 0.50 m, hoist 0.25 -> 0.05 m, t_f = 9 s, t_p = 5 s."""
    return Trajectories(
        travel=AxisTrajectory(accel=22.5e-3, speed=9e-2, start=5e-2, final=50e-2),
        hoist=AxisTrajectory(accel=50e-3, speed=10e-2, start=25e-2, final=5e-2),
        timing=TripTiming(ts=0.01, t_final=9.0, t_correction=5.0),
    )


def units(cls: type) -> dict[str, str]:
    """Return ``{field: unit}`` of a parameter dataclass."""
    return {f.name: f.metadata["unit"] for f in dataclasses.fields(cls) if "unit" in f.metadata}


_NESTED: dict[type, dict[str, type]] = {
    CraneParams: {"travel": AxisParams, "hoist": AxisParams},
    Trajectories: {"travel": AxisTrajectory, "hoist": AxisTrajectory, "timing": TripTiming},
}


def _from_dict(cls: type[T], data: Any) -> T:
    """Build a parameter dataclass from plain data; no value is coerced (the dataclass's
    checks refuse a string, a bool or 9.7 where an integer is expected)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{cls.__name__} must be a JSON object, got {type(data).__name__}")
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    unknown = sorted(str(k) for k in data if k not in names)
    missing = [n for n in names if n not in data]
    if unknown or missing:
        raise ConfigError(f"{cls.__name__}: " + "; ".join(
            ([f"unknown field(s) {', '.join(unknown)}"] if unknown else [])
            + ([f"missing field(s) {', '.join(missing)}"] if missing else [])))
    nested = _NESTED.get(cls, {})
    kwargs = {k: (_from_dict(nested[k], v) if k in nested else v) for k, v in data.items()}
    return cls(**kwargs)


def save_json(obj: Any, path: str | Path) -> None:
    """Write a parameter dataclass to a JSON file (values plus a ``units`` section)."""
    data = dataclasses.asdict(obj)
    data_units: dict[str, Any] = {
        f.name: units(type(getattr(obj, f.name)))
        for f in dataclasses.fields(obj) if dataclasses.is_dataclass(getattr(obj, f.name))}
    data_units.update(units(type(obj)))
    try:
        text = json.dumps({"type": type(obj).__name__, "values": data, "units": data_units},
                          indent=2, allow_nan=False)
    except ValueError as exc:  # a non-finite value: not JSON
        raise ConfigError(f"cannot write {type(obj).__name__} as JSON: {exc}") from None
    Path(path).write_text(text + "\n")


def load_json(cls: type[T], path: str | Path) -> T:
    """Read a parameter dataclass written by :func:`save_json`.

    Raises
    ------
    ConfigError
        If the file holds another type or invalid values.
    """
    try:
        doc = json.loads(Path(path).read_text(), parse_constant=_no_constant)
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path} is not a text file: {exc}") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path} is not JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("type") != cls.__name__:
        found = doc.get("type") if isinstance(doc, dict) else type(doc).__name__
        raise ConfigError(f"{path} holds {found!r}, not {cls.__name__}")
    if "values" not in doc:
        raise ConfigError(f"{path} has no 'values'")
    return _from_dict(cls, doc["values"])


def _no_constant(name: str) -> Any:
    raise ConfigError(f"{name} is not a JSON number (every value must be finite)")
