"""The configuration hash of the hello reply (docs/serial_protocol.md, "Configuration hash").

FNV-1a 64 over the canonical serialisation of the C struct ``cs_config_d``: every field in its
declaration order (``crane_servo.h``; the axes nested, travel then hoist), a double as its
IEEE-754 binary64 bit pattern (8 bytes little-endian), an integer as 4 bytes little-endian --
280 bytes. A configuration in the enhanced mode (``mode`` != 0) appends ``mode`` and its 13
``enhanced`` gains (108 bytes more), so the paper's configurations hash as before. The firmware computes the same from the configuration it was built from
(``include/crane_servo/wire/config_hash.hpp``), so a harness can refuse a board built with
other gains.
"""

from __future__ import annotations

import dataclasses
import struct

from .config import AxisConfig, ControllerConfig, EnhancedConfig

__all__ = ["config_bytes", "config_hash"]

FNV64_OFFSET = 0xCBF29CE484222325
FNV64_PRIME = 0x00000100000001B3
_MASK64 = (1 << 64) - 1

#: cs_axis_config_d, in declaration order.
_AXIS_FIELDS = ("a", "b", "bd", "k_pos", "k_vel", "l_pos", "l_vel", "c", "alpha1", "alpha2",
                "u_max", "accel_max", "speed_max")
_HEAD_DOUBLES = ("ts", "mass", "gravity", "k_theta", "rope_min", "rope_max", "swing_limit")


def _axis_bytes(axis: AxisConfig) -> bytes:
    return struct.pack("<13d", *(float(getattr(axis, f)) for f in _AXIS_FIELDS))


def config_bytes(config: ControllerConfig) -> bytes:
    """Return the canonical serialisation of ``config`` (280 bytes; 388 in the enhanced mode).

    Parameters
    ----------
    config : ControllerConfig
        The configuration, field for field ``cs_config_d``.
    """
    head = struct.pack("<7d", *(float(getattr(config, f)) for f in _HEAD_DOUBLES))
    ints = struct.pack("<IIi", int(config.n_final), int(config.n_correction),
                       int(bool(config.enforce_passivity)))
    tail = struct.pack("<i", int(config.correction))
    data = head + ints + _axis_bytes(config.travel) + _axis_bytes(config.hoist) + tail
    if int(config.mode) != 0:
        data += struct.pack("<i13d", int(config.mode),
                            *(float(getattr(config.enhanced, f.name))
                              for f in dataclasses.fields(EnhancedConfig)))
    return data


def fnv1a64(data: bytes) -> int:
    """Return the 64-bit FNV-1a hash of ``data``."""
    h = FNV64_OFFSET
    for b in data:
        h = ((h ^ b) * FNV64_PRIME) & _MASK64
    return h


def config_hash(config: ControllerConfig) -> int:
    """Return the configuration hash of ``config`` (an unsigned 64-bit integer)."""
    return fnv1a64(config_bytes(config))
