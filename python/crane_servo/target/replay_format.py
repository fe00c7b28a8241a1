"""The replay file format of the firmware (``firmware_sim/app/replay_format.h``).

An input file is a header, the moves and one sample (``y``: 3 float32) per step; the
firmware writes one record (``u``: 2 float32, status, faults, flags, phase) per step and a
trailer (sample count, first fault, step timing, calibration, board). Little-endian.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..types.config import HoistZone
from ..errors import CraneServoError
from ..model.trips import Trip

__all__ = ["HEADER_DTYPE", "MAGIC_IN", "MAGIC_TRAILER", "MAX_MOVES", "MOVE_DTYPE", "NO_FAULT",
           "PartialBlockWarning", "RECORD_DTYPE", "SAMPLE_DTYPE", "TRAILER_DTYPE", "read_output",
           "read_replay",
           "write_replay"]

MAGIC_IN = 0x49525343       # "CSRI"
MAGIC_TRAILER = 0x45525343  # "CSRE"
VERSION = 1
MAX_MOVES = 16
NO_FAULT = 0xFFFFFFFF

HEADER_DTYPE = np.dtype([("magic", "<u4"), ("version", "<u4"), ("n_samples", "<u4"),
                         ("n_moves", "<u4"), ("x0", "<f4"), ("l0", "<f4"), ("flags", "<u4"),
                         ("reserved", "<u4")])
MOVE_DTYPE = np.dtype([("x_target", "<f4"), ("l_target", "<f4"), ("hoist_zone", "<u4")])
SAMPLE_DTYPE = np.dtype([("y", "<f4", (3,))])
RECORD_DTYPE = np.dtype([("u", "<f4", (2,)), ("status", "u1"), ("faults", "u1"),
                         ("flags", "u1"), ("phase", "u1")])
TRAILER_DTYPE = np.dtype([("magic", "<u4"), ("version", "<u4"), ("n_samples", "<u4"),
                          ("status", "<u4"), ("first_fault", "<u4"), ("steps_timed", "<u4"),
                          ("step_ticks", "<u4"), ("max_block_ticks", "<u4"),
                          ("max_block_steps", "<u4"), ("cycle_hz", "<u4"),
                          ("calib_instructions", "<u4"), ("calib_ticks", "<u4"),
                          ("insn_per_step_x100", "<u4"), ("board", "S12")])
assert HEADER_DTYPE.itemsize == 32 and MOVE_DTYPE.itemsize == 12
assert SAMPLE_DTYPE.itemsize == 12 and RECORD_DTYPE.itemsize == 12
assert TRAILER_DTYPE.itemsize == 64


def write_replay(path: str | Path, y: np.ndarray, trips: Sequence[Trip], x0: float,
                 l0: float) -> Path:
    """Write a replay input file.

    Parameters
    ----------
    path : path-like
        File to write.
    y : numpy.ndarray
        ``(n, 3)`` measurements: y_x [m], y_l [m], y_theta [rad].
    trips : sequence of Trip
        The moves, started one after the other (at most 16).
    x0, l0 : float
        Reset position and rope length.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    y = np.array(y, dtype=np.float64, ndmin=2)
    if y.ndim != 2 or y.shape[1] != 3:
        raise CraneServoError("y must be n x 3 (y_x, y_l, y_theta)")
    if len(trips) > MAX_MOVES:
        raise CraneServoError(f"at most {MAX_MOVES} moves in a replay stream")
    header = np.zeros(1, HEADER_DTYPE)
    header[0] = (MAGIC_IN, VERSION, y.shape[0], len(trips), x0, l0, 0, 0)
    moves = np.array([(t.x_target, t.l_target, int(t.zone)) for t in trips], MOVE_DTYPE)
    samples = np.zeros(y.shape[0], SAMPLE_DTYPE)
    samples["y"] = y.astype(np.float32)
    path = Path(path)
    path.write_bytes(header.tobytes() + moves.tobytes() + samples.tobytes())
    return path


class PartialBlockWarning(UserWarning):
    """A replay file ends inside a block (a sample or a record): the complete ones are kept."""


def _complete(path: str | Path, body: bytes, dtype: np.dtype, what: str,
              expected: int | None = None) -> np.ndarray:
    """The complete blocks of ``body``; a partial last one is dropped with a warning that
    says so (never silently), as is a count short of ``expected``."""
    n, rest = divmod(len(body), dtype.itemsize)
    if expected is not None and n >= expected:
        n, rest = expected, 0
    of = f" of {expected}" if expected is not None else ""
    if rest:
        warnings.warn(PartialBlockWarning(
            f"{path}: the last {what} is partial ({rest} of {dtype.itemsize} bytes): kept the "
            f"{n} complete {what}s{of}"), stacklevel=3)
    elif expected is not None and n < expected:
        warnings.warn(PartialBlockWarning(f"{path}: the file ends after {n} complete "
                                          f"{what}s{of}"), stacklevel=3)
    return np.frombuffer(body, dtype, count=n)


def read_replay(path: str | Path) -> tuple[np.ndarray, list[Trip], float, float]:
    """Read a replay input file back: ``(y, trips, x0, l0)`` (y as float64).

    A file cut short keeps every complete sample; a :class:`PartialBlockWarning` says how
    many of the header's count there are.

    Raises
    ------
    CraneServoError
        Not a replay input file, or cut short before its moves end.
    """
    data = Path(path).read_bytes()
    if len(data) < HEADER_DTYPE.itemsize:
        raise CraneServoError(f"{path}: not a replay input file ({len(data)} bytes)")
    header = np.frombuffer(data[:HEADER_DTYPE.itemsize], HEADER_DTYPE)[0]
    if int(header["magic"]) != MAGIC_IN or int(header["version"]) != VERSION:
        raise CraneServoError(f"{path}: not a replay input file (magic/version)")
    n_moves, n = int(header["n_moves"]), int(header["n_samples"])
    off = HEADER_DTYPE.itemsize
    if n_moves > MAX_MOVES or len(data) < off + n_moves * MOVE_DTYPE.itemsize:
        raise CraneServoError(f"{path}: {n_moves} moves: more than {MAX_MOVES}, or cut short")
    moves = np.frombuffer(data, MOVE_DTYPE, count=n_moves, offset=off)
    off += n_moves * MOVE_DTYPE.itemsize
    samples = _complete(path, data[off:], SAMPLE_DTYPE, "sample", expected=n)
    trips = [Trip(i + 1, float(m["x_target"]), float(m["l_target"]),
                  HoistZone(int(m["hoist_zone"])))
             for i, m in enumerate(moves)]
    return samples["y"].astype(np.float64), trips, float(header["x0"]), float(header["l0"])


def read_output(path: str | Path) -> tuple[np.ndarray, dict[str, Any]]:
    """Read a replay output file: ``(records, trailer)``.

    Raises
    ------
    CraneServoError
        If the file is too short, has no trailer, or its record count disagrees.
    """
    data = Path(path).read_bytes()
    if len(data) < TRAILER_DTYPE.itemsize:
        raise CraneServoError(f"{path}: output too short ({len(data)} bytes)")
    trailer = np.frombuffer(data[-TRAILER_DTYPE.itemsize:], TRAILER_DTYPE)[0]
    if int(trailer["magic"]) != MAGIC_TRAILER:
        raise CraneServoError(f"{path}: no trailer (bad magic)")
    records = _complete(path, data[:-TRAILER_DTYPE.itemsize], RECORD_DTYPE, "record")
    info = {name: (trailer[name].decode() if name == "board" else int(trailer[name]))
            for name in TRAILER_DTYPE.names or ()}
    if len(records) != info["n_samples"]:
        raise CraneServoError(f"{path}: {len(records)} records, trailer says {info['n_samples']}")
    return records, info
