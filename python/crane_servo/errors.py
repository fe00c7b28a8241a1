"""Exception types of crane_servo.

Every error the package raises on purpose derives from :class:`CraneServoError`, so a caller can
catch the package's own failures without catching programming errors.
"""

from __future__ import annotations

__all__ = [
    "CraneServoError",
    "ClusterError",
    "ConfigError",
    "DesignError",
    "LibraryError",
    "ProtocolError",
    "TransportError",
]


class CraneServoError(Exception):
    """Base class of every error raised by crane_servo."""


class ConfigError(CraneServoError, ValueError):
    """A parameter set or controller configuration is invalid."""


class ClusterError(CraneServoError):
    """A sweep's Dask cluster failed or was refused: unreachable or lost scheduler, no worker,
    a worker without this crane_servo version."""


class DesignError(CraneServoError):
    """A gain design does not meet its own checks (poles, observer speed, k_theta)."""


class LibraryError(CraneServoError):
    """The C library returned an error status.

    Parameters
    ----------
    status : int
        The ``cs_status`` code.
    name : str
        The status name, e.g. ``"CS_ERR_CONFIG"``.
    message : str
        The library's last-error text.
    """

    def __init__(self, status: int, name: str, message: str) -> None:
        super().__init__(f"{name} ({status}): {message}")
        self.status = status
        self.name = name
        self.message = message


class ProtocolError(CraneServoError):
    """A serial-protocol frame or message is invalid (docs/serial_protocol.md).

    Parameters
    ----------
    reason : str
        One of ``"cobs"``, ``"oversize"``, ``"crc"``, ``"version"``, ``"malformed"``,
        ``"encode"`` (a value does not fit its field).
    message : str
        What was wrong.
    """

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(f"{reason}: {message}")
        self.reason = reason


class TransportError(CraneServoError):
    """The byte link failed: a port that cannot be opened, a timeout, a closed link."""
