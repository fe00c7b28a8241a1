"""Limits on every file the project reads: its kind, size, text encoding and nesting, and the
plausible range of every number in it (``docs/reference/file_formats.md``, "Limits").

A file is read only when it is a regular file (a device, a FIFO or a socket is refused before
it is opened: ``/dev/zero`` would never end, a FIFO would block), no larger than its format's
limit, UTF-8 when it is text, and no deeper than :data:`MAX_DEPTH` tables and arrays when it
is a document. The ranges are where a number stops describing a crane: each says where it
comes from.
"""

from __future__ import annotations

import json
import math
import os
import stat
import tomllib
from pathlib import Path
from typing import Any

from ..types.config import TRAVEL_LIMIT_M
from ..errors import ConfigError

__all__ = ["FileError", "MAX_DOCUMENT_BYTES", "MAX_TABLE_BYTES", "MAX_DEPTH", "read_bytes",
           "read_text", "parse_document", "check_values", "file_kind", "MASS_MAX_KG",
           "GRAVITY_RANGE", "VOLTAGE_MAX_V", "POSITION_MAX_M", "ROPE_MAX_M", "SPEED_MAX_M_S",
           "ACCEL_MAX_M_S2", "TS_RANGE_S", "DURATION_MAX_S", "AXIS_MIN", "AXIS_MAX",
           "FACTOR_RANGE", "K_THETA_MAX_M_S", "OMEGA_MAX_DEG_S", "NOISE_MAX_COUNTS",
           "STATIC_FACTOR_MAX", "UINT32_MAX", "INT64_MAX"]


class FileError(ConfigError):
    """A user file that cannot be read, or a field of it that breaks a rule."""


#: Crane, scenario, sweep, profile and experiment files: written by hand or by ``excite``
#: (an inline excitation of 10^5 samples is about 4 MB).
MAX_DOCUMENT_BYTES = 16 * 2 ** 20
#: Traces, identification logs and excitation CSV files: an hour at 100 Hz of a trace's 40
#: columns is about 300 MB of text.
MAX_TABLE_BYTES = 512 * 2 ** 20
#: Tables and arrays inside each other: the formats use at most 4 (``[[moves]]`` > ``limits``).
MAX_DEPTH = 16

#: A load [kg]: > 0, at most 1000 t (the largest overhead cranes lift about 500 t).
MASS_MAX_KG = 1.0e6
#: Gravity [m/s^2]: the Moon's 1.62 to Jupiter's 24.8, with margin.
GRAVITY_RANGE = (1.0, 30.0)
#: A motor voltage or its limit [V]: crane drives run on at most about 1 kV.
VOLTAGE_MAX_V = 1000.0
#: A trolley position [m]: the controller's plausibility limit (``TRAVEL_LIMIT_M``).
POSITION_MAX_M = TRAVEL_LIMIT_M
#: A rope length [m]: > 0, at most 1 km (tower and harbour cranes hoist some 100 m).
ROPE_MAX_M = 1000.0
#: A speed [m/s]: industrial overhead cranes travel at up to about 4 m/s.
SPEED_MAX_M_S = 20.0
#: An acceleration [m/s^2]: at most 5 g (a crane's are below 1 m/s^2).
ACCEL_MAX_M_S2 = 50.0
#: The sample time [s]: a 1 MHz loop to a 10 s one.
TS_RANGE_S = (1.0e-6, 10.0)
#: A duration (a move's t_f or t_p, a dwell) [s]: at most a day.
DURATION_MAX_S = 86400.0
#: J, B, K, alpha, r_g, R_p of Table I (the crane's effective units): at most 1e9, and all
#: but the Coulomb levels alpha (which may be 0) at least 1e-9 (the paper's are 1e-3 to 1e-1;
#: beyond, the design's products of them leave the range of a double).
AXIS_MAX = 1.0e9
#: The smallest J, B, K, r_g, R_p (see :data:`AXIS_MAX`).
AXIS_MIN = 1.0e-9
#: A scenario's factor on a Table I value: 1/1000 to 1000.
FACTOR_RANGE = (1.0e-3, 1.0e3)
#: k_theta [m/s per rad]: the trolley-speed correction k_theta * theta within the speed bound
#: for a swing of 1 rad.
K_THETA_MAX_M_S = SPEED_MAX_M_S
#: A swing rate [deg/s]: 10 turns a second (a 2 cm pendulum at 90 deg swings at 1800 deg/s).
OMEGA_MAX_DEG_S = 3600.0
#: Encoder noise std [counts].
NOISE_MAX_COUNTS = 1.0e6
#: Stick-slip breakaway over kinetic friction.
STATIC_FACTOR_MAX = 100.0
#: The C ABI's counters (samples, encoder counts per revolution).
UINT32_MAX = 2 ** 32 - 1
#: Seeds and other integers: TOML's 64-bit signed integers.
INT64_MAX = 2 ** 63 - 1


def file_kind(path: str | Path) -> str | None:
    """Return what ``path`` is when it is neither a regular file nor a folder ("a character
    device", "a FIFO", ...), or None (a file, a folder, or nothing there).

    Symbolic links are followed: a link to a device is a device.
    """
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return None
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    for test, name in ((stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a file or folder"


def read_bytes(path: str | Path, limit: int) -> bytes:
    """Read a regular file of at most ``limit`` bytes.

    Raises
    ------
    FileError
        ``FILE: RULE`` when it is missing, unreadable, not a regular file, or larger.
    """
    try:
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            kind = "a folder" if stat.S_ISDIR(mode) else file_kind(path)
            raise FileError(f"{path}: cannot read: it is {kind}, not a regular file")
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)  # a file growing while read is cut here too
    except OSError as exc:
        raise FileError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise FileError(f"{path}: larger than {limit // 2 ** 20} MiB, the limit of its "
                        f"format")
    return data


def read_text(path: str | Path, limit: int = MAX_DOCUMENT_BYTES) -> str:
    """Read a UTF-8 text file of at most ``limit`` bytes (see :func:`read_bytes`)."""
    data = read_bytes(path, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise FileError(f"{path}: line {line}: not UTF-8 text (byte {exc.start})") from None


def parse_document(path: str | Path) -> dict[str, Any]:
    """Read a ``.json`` (by suffix) or TOML document within the limits above: a top-level
    table, :data:`MAX_DEPTH` levels at most, every number finite and within 64 bits."""
    is_json = Path(path).suffix.lower() == ".json"
    text = read_text(path)
    try:
        data = json.loads(text) if is_json else tomllib.loads(text)
    except ValueError as exc:  # the decode errors, and an integer of over 4300 digits
        raise FileError(f"{path}: not valid {'JSON' if is_json else 'TOML'}: {exc}") from None
    except RecursionError:  # the parsers recurse: far deeper than MAX_DEPTH
        raise FileError(f"{path}: nested deeper than {MAX_DEPTH} tables or arrays") from None
    if not isinstance(data, dict):
        raise FileError(f"{path}: the top level must be a table")
    check_values(data, str(path))
    return data


def check_values(data: Any, file: str, limit: int = MAX_DEPTH) -> None:
    """Refuse a document nested deeper than ``limit`` tables and arrays, or holding a float
    that is not finite (TOML's ``inf``, JSON's ``1e999`` or ``NaN``) or an integer beyond 64
    bits, wherever it is (free-form tables too). Iterative: no depth exhausts the stack."""
    todo: list[tuple[Any, int, str]] = [(data, 0, "")]
    while todo:
        item, depth, where = todo.pop()
        if isinstance(item, (dict, list)):
            if depth >= limit:
                raise FileError(f"{file}: {where}: nested deeper than {limit} tables or "
                                f"arrays")
            pairs = item.items() if isinstance(item, dict) else enumerate(item)
            todo.extend((v, depth + 1, f"{where}[{k}]" if isinstance(item, list)
                         else f"{where}.{k}" if where else str(k)) for k, v in pairs)
        elif isinstance(item, float) and not math.isfinite(item):
            raise FileError(f"{file}: {where}: must be a finite number, got {item!r}")
        elif isinstance(item, int) and not isinstance(item, bool) and abs(item) > INT64_MAX:
            raise FileError(f"{file}: {where}: must be an integer within 64 bits")
