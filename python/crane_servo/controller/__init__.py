"""The controller: its configuration, the C++ library through cffi, and the Python twin."""

from ..types.config import AxisConfig, ControllerConfig, Fault, Flag, HoistZone, Phase, Status

__all__ = ["AxisConfig", "ControllerConfig", "Fault", "Flag", "HoistZone", "Phase", "Status"]
