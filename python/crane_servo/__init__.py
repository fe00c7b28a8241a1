"""crane_servo: discrete-time servo control of overhead cranes.

Design the gains (:mod:`crane_servo.design.gains`), run the controller in C++ through the C ABI
(:mod:`crane_servo.controller.binding`) or as its Python twin (:mod:`crane_servo.controller.twin`), simulate
the nonlinear crane (:mod:`crane_servo.sim.plant`) and reproduce the paper's experiment
(:mod:`crane_servo.experiments.closed_loop`).
"""

from .types.config import AxisConfig, ControllerConfig, Fault, Flag, HoistZone, Phase, Status
from .errors import ConfigError, CraneServoError, DesignError, LibraryError


def _version() -> str:
    """The installed distribution's version (pyproject.toml reads it from version.hpp)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("crane_servo")
    except PackageNotFoundError:  # the source tree on the path, not installed
        return "unknown"


#: The package version.
__version__ = _version()

__all__ = [
    "AxisConfig", "ControllerConfig", "Fault", "Flag", "HoistZone", "Phase", "Status",
    "ConfigError", "CraneServoError", "DesignError", "LibraryError", "__version__",
]
