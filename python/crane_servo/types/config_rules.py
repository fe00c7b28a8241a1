"""The rules a controller configuration must meet: ``config.hpp``'s validation, restated.

Every entry point (the C ABI's ``cs_init``, the Python twin, a design) refuses a configuration
that breaks one, naming the rule (docs/algorithm.md, "Configuration").
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from .config import AxisConfig, ControllerConfig, ControllerMode, CorrectionMode

__all__ = ["validate_config"]


def _closed_loop_matrices(axis: AxisConfig, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(A - B K, A - L C)`` of one axis (eq 12)."""
    A = np.array([[1.0, ts], [0.0, axis.a]], dtype=float)  # noqa: N806
    B = np.array([[0.0], [axis.b]], dtype=float)  # noqa: N806
    C = np.array([[1.0, 0.0]], dtype=float)  # noqa: N806
    K = np.array([[axis.k_pos, axis.k_vel]], dtype=float)  # noqa: N806
    L = np.array([[axis.l_pos], [axis.l_vel]], dtype=float)  # noqa: N806
    return A - B @ K, A - L @ C


def validate_config(config: ControllerConfig) -> None:
    """Check a configuration against the rules of docs/algorithm.md "Configuration".

    Parameters
    ----------
    config : ControllerConfig
        The configuration to check.

    Raises
    ------
    ConfigError
        Naming the first rule that the configuration breaks.
    """
    if not isinstance(config, ControllerConfig):
        raise ConfigError(f"expected a ControllerConfig, got {type(config).__name__}")

    def finite(name: str, value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
            raise ConfigError(f"{name} must be a number, got {value!r}")
        if not math.isfinite(float(value)):
            raise ConfigError(f"{name} must be finite, got {value}")
        return float(value)

    ts = finite("ts", config.ts)
    shared = {name: finite(name, getattr(config, name))
              for name in ("mass", "gravity", "k_theta", "rope_min", "rope_max", "swing_limit")}
    for axis_name, axis in (("travel", config.travel), ("hoist", config.hoist)):
        if not isinstance(axis, AxisConfig):
            raise ConfigError(f"{axis_name} must be an AxisConfig")
        for field_name in AxisConfig.__dataclass_fields__:
            finite(f"{axis_name}.{field_name}", getattr(axis, field_name))

    if ts <= 0:
        raise ConfigError(f"ts must be > 0, got {ts}")
    if shared["mass"] <= 0:
        raise ConfigError(f"mass must be > 0, got {shared['mass']}")
    if shared["gravity"] <= 0:
        raise ConfigError(f"gravity must be > 0, got {shared['gravity']}")
    if shared["k_theta"] < 0:
        raise ConfigError(f"k_theta must be >= 0, got {shared['k_theta']}")
    if shared["rope_min"] <= 0:
        raise ConfigError(f"rope_min must be > 0, got {shared['rope_min']}")
    if not shared["rope_max"] > shared["rope_min"]:
        raise ConfigError(f"rope_max must be > rope_min, got {shared['rope_max']} <= "
                          f"{shared['rope_min']}")
    if not 0 < shared["swing_limit"] <= math.pi / 2:
        raise ConfigError(f"swing_limit must be in (0, pi/2], got {shared['swing_limit']}")
    for name in ("n_final", "n_correction"):
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ConfigError(f"{name} must be an integer number of samples, got {value!r}")
    if config.n_final < 1:
        raise ConfigError(f"n_final must be >= 1, got {config.n_final}")
    if config.n_correction < 2 or config.n_correction % 2 != 0:
        raise ConfigError(f"n_correction must be >= 2 and even, got {config.n_correction}")
    try:
        correction = CorrectionMode(config.correction)
    except ValueError as exc:
        raise ConfigError(f"correction must be paper or smooth, got {config.correction!r}") from exc
    if correction == CorrectionMode.SMOOTH and config.n_correction < 8:
        raise ConfigError(f"the smooth correction needs n_correction >= 8, got "
                          f"{config.n_correction}")
    try:
        mode = ControllerMode(config.mode)
    except ValueError as exc:
        raise ConfigError(f"mode must be paper or enhanced, got {config.mode!r}") from exc
    if mode == ControllerMode.ENHANCED:
        _validate_enhanced(config, finite)
    if config.enforce_passivity not in (0, 1) or not isinstance(
            config.enforce_passivity, (bool, int, np.integer)):
        raise ConfigError(f"enforce_passivity must be 0/1, got {config.enforce_passivity!r}")

    for axis_name, axis in (("travel", config.travel), ("hoist", config.hoist)):
        if not 0 < axis.a < 1:
            raise ConfigError(f"{axis_name}.a must satisfy 0 < a < 1, got {axis.a}")
        if axis.b <= 0:
            raise ConfigError(f"{axis_name}.b must be > 0, got {axis.b}")
        if axis.bd <= 0:
            raise ConfigError(f"{axis_name}.bd must be > 0, got {axis.bd}")
        if axis.alpha1 < 0 or axis.alpha2 < 0:
            raise ConfigError(f"{axis_name}.alpha1/alpha2 must be >= 0, got "
                              f"{axis.alpha1}, {axis.alpha2}")
        if axis.u_max <= 0:
            raise ConfigError(f"{axis_name}.u_max must be > 0, got {axis.u_max}")
        if axis.accel_max <= 0:
            raise ConfigError(f"{axis_name}.accel_max must be > 0, got {axis.accel_max}")
        if axis.speed_max <= 0:
            raise ConfigError(f"{axis_name}.speed_max must be > 0, got {axis.speed_max}")
        a_bk, a_lc = _closed_loop_matrices(axis, ts)
        radius = float(np.max(np.abs(np.linalg.eigvals(a_bk))))
        if not radius < 1:
            raise ConfigError(f"{axis_name}: eigenvalues of A - B K must lie strictly inside "
                              f"the unit circle (spectral radius {radius:.6g})")
        radius = float(np.max(np.abs(np.linalg.eigvals(a_lc))))
        if not radius < 1:
            raise ConfigError(f"{axis_name}: eigenvalues of A - L C must lie strictly inside "
                              f"the unit circle (spectral radius {radius:.6g})")

    if config.enforce_passivity and not shared["k_theta"] >= 1.5 * config.hoist.speed_max:
        raise ConfigError(
            f"passivity (theorem iv): k_theta must be >= 1.5 * hoist.speed_max = "
            f"{1.5 * config.hoist.speed_max:.6g}, got {shared['k_theta']}")


def _validate_enhanced(config: ControllerConfig, finite: object) -> None:
    """The enhanced mode's rules (docs/enhanced_mode.md "Configuration")."""
    e = config.enhanced
    for name in e.__dataclass_fields__:
        finite(f"enhanced.{name}", getattr(e, name))  # type: ignore[operator]
    if CorrectionMode(config.correction) != CorrectionMode.SMOOTH:
        raise ConfigError("the enhanced mode needs correction = smooth")
    if not e.dist_max > 0:
        raise ConfigError(f"enhanced.dist_max must be > 0, got {e.dist_max}")
    for axis_name, axis, gains in (
            ("travel", config.travel, (e.travel_l_pos, e.travel_l_vel, e.travel_l_dist)),
            ("hoist", config.hoist, (e.hoist_l_pos, e.hoist_l_vel, e.hoist_l_dist))):
        a3 = np.array([[1.0 - gains[0], config.ts, 0.0], [-gains[1], axis.a, -axis.bd],
                       [-gains[2], 0.0, 1.0]])
        radius = float(np.max(np.abs(np.linalg.eigvals(a3))))
        if not radius < 1:
            raise ConfigError(f"{axis_name}: the disturbance observer's eigenvalues must lie "
                              f"strictly inside the unit circle (spectral radius {radius:.6g})")
