"""Traces of a closed-loop run: one row per sample, named columns, CSV in and out.

The columns are fixed: the loop's indices, the plant's state (:data:`PLANT_COLUMNS`, the
names of :data:`crane_servo.sim.plant.STATE_NAMES`) and the controller's signals
(:data:`SIGNAL_COLUMNS`, the names of
:data:`crane_servo.controller.twin.servo_controller.SIGNAL_NAMES`, which the library binding
returns too). A row must give every column and nothing else:
:meth:`Trace.append` refuses a missing or an unknown key (:class:`TraceError`, naming it),
so a renamed signal cannot turn into a column of zeros.

Files round-trip exactly: :meth:`Trace.to_csv` writes every float as ``repr(float)`` (the
shortest text that reads back to the same double, ``-0.0``, ``nan`` and ``inf`` included) and
the integer columns (:data:`INT_COLUMNS`) without decimals, so :meth:`Trace.from_csv` returns
the very doubles that were written and "bit-identical" can be checked from two files
(:mod:`crane_servo.experiments.compare`). :meth:`Trace.to_npz` / :meth:`Trace.from_npz` store
the same table in NumPy's binary ``.npz``; :meth:`Trace.save` / :meth:`Trace.load` pick the
format from the suffix (CSV unless ``.npz``).
"""

from __future__ import annotations

import csv
import io
import math
import zipfile
from pathlib import Path
from typing import Iterator, Mapping

import numpy as np

from ..controller.twin import SIGNAL_NAMES
from ..errors import CraneServoError
from ..sim.plant import STATE_NAMES

__all__ = ["TRACE_COLUMNS", "PLANT_COLUMNS", "SIGNAL_COLUMNS", "INT_COLUMNS", "Trace",
           "TraceError"]

#: Indices of the loop: trip number, sample of the run, sample of the trip, time [s].
LOOP_COLUMNS = ("trip", "k", "j", "t")
#: True plant state before the step.
PLANT_COLUMNS = STATE_NAMES
#: Controller signals of the step (the keys of the binding's / twin's signal dict).
SIGNAL_COLUMNS = SIGNAL_NAMES
#: Every column, in CSV order.
TRACE_COLUMNS = LOOP_COLUMNS + PLANT_COLUMNS + SIGNAL_COLUMNS
#: Columns written as integers (when a value is not a whole number it is written as a float,
#: so nothing is ever lost).
INT_COLUMNS = frozenset({"trip", "k", "j", "sample", "phase", "faults", "flags", "status"})


class TraceError(CraneServoError):
    """A row does not fit the trace: a column missing or unknown, or the trace is full."""


class Trace:
    """A preallocated table of float columns, filled row by row.

    Parameters
    ----------
    n_rows : int
        Number of samples.
    columns : sequence of str
        Column names (``TRACE_COLUMNS`` by default).
    """

    def __init__(self, n_rows: int, columns: tuple[str, ...] = TRACE_COLUMNS) -> None:
        self.columns = tuple(columns)
        self.index = {name: i for i, name in enumerate(self.columns)}
        self.data = np.zeros((n_rows, len(self.columns)))
        self.n_filled = 0

    def append(self, values: Mapping[str, float]) -> None:
        """Fill the next row from a mapping with exactly the trace's columns as keys.

        Raises
        ------
        TraceError
            If a column is missing from ``values``, ``values`` has a key that is not a
            column, or every row is filled.
        """
        if self.n_filled >= self.data.shape[0]:
            raise TraceError(f"the trace is full ({self.data.shape[0]} rows)")
        try:
            row = [values[name] for name in self.columns]
        except KeyError as exc:
            raise TraceError(f"trace row has no value for column {exc.args[0]!r}") from None
        if len(values) != len(self.columns):
            unknown = sorted(set(values) - set(self.columns))
            raise TraceError(f"trace row has unknown key(s) {', '.join(map(repr, unknown))}")
        self.data[self.n_filled] = row
        self.n_filled += 1

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[: self.n_filled, self.index[name]]

    def __len__(self) -> int:
        return self.n_filled

    def rows(self, mask: np.ndarray) -> "Trace":
        """Return a new trace with the rows selected by a boolean mask."""
        out = Trace(0, self.columns)
        out.data = self.data[: self.n_filled][mask].copy()
        out.n_filled = out.data.shape[0]
        return out

    def trips(self) -> Iterator[tuple[int, "Trace"]]:
        """Yield ``(trip number, rows of that trip)``."""
        trip = self["trip"]
        for number in np.unique(trip).astype(int):
            yield number, self.rows(trip == number)

    def to_csv(self, path: str | Path) -> None:
        """Write the trace as CSV with a header row; :meth:`from_csv` reads back every value.

        Floats are written as ``repr(float)``, the shortest decimal that reads back to the
        same double (``-0.0``, ``5e-324``, ``nan``, ``inf`` included); the whole numbers of
        :data:`INT_COLUMNS` without decimals.
        """
        int_cols = [c in INT_COLUMNS for c in self.columns]
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(self.columns)
            for row in self.data[: self.n_filled].tolist():  # Python floats: repr round-trips
                writer.writerow([_int_text(v) if is_int else repr(v)
                                 for v, is_int in zip(row, int_cols)])

    @classmethod
    def from_csv(cls, path: str | Path) -> "Trace":
        """Read a trace written by :meth:`to_csv` (or any CSV of a header and numbers).

        Raises
        ------
        TraceError
            If the file cannot be read, or is not a trace: no header, an empty, numeric or
            repeated column name, a row of another length, or a value that is not a number
            (the message names the file, line and column).
        """
        try:
            text = _read(path).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise TraceError(f"{path} is not a trace CSV ({exc})") from None
        try:
            reader = csv.reader(io.StringIO(text, newline=""))
            columns = tuple(next(reader, ()))
            _check_header(path, columns)
            rows = [_parse_row(path, reader.line_num, columns, row) for row in reader if row]
        except csv.Error as exc:
            raise TraceError(f"{path} is not a trace CSV ({exc})") from None
        return cls._of(columns, np.array(rows, dtype=float).reshape(len(rows), len(columns)))

    def to_npz(self, path: str | Path) -> None:
        """Write the trace as NumPy ``.npz`` (binary, exact): ``columns`` and ``data``."""
        with open(path, "wb") as fh:  # np.savez would append ".npz" to another suffix
            np.savez(fh, columns=np.array(self.columns, dtype=str),
                     data=self.data[: self.n_filled])

    @classmethod
    def from_npz(cls, path: str | Path) -> "Trace":
        """Read a trace written by :meth:`to_npz`.

        Raises
        ------
        TraceError
            If the file cannot be read or does not hold a trace's ``columns`` and ``data``.
        """
        from ..files.limits import MAX_TABLE_BYTES

        raw = _read(path)
        try:
            if not zipfile.is_zipfile(io.BytesIO(raw)):  # e.g. a .npy renamed
                raise ValueError("not a zip archive")
            with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
                # the stored sizes, before anything is inflated: no zip bomb
                if sum(i.file_size for i in npz.zip.infolist()) > MAX_TABLE_BYTES:
                    raise ValueError(f"it inflates beyond {MAX_TABLE_BYTES // 2 ** 20} MiB")
                columns = tuple(str(c) for c in npz["columns"])
                data = np.asarray(npz["data"], dtype=float)
        except (KeyError, ValueError, TypeError, EOFError, OSError,
                zipfile.BadZipFile) as exc:
            raise TraceError(f"{path} is not a trace .npz ({exc})") from None
        _check_header(path, columns)
        if data.ndim != 2 or data.shape[1] != len(columns):
            raise TraceError(f"{path}: data of shape {data.shape} does not fit "
                             f"{len(columns)} columns")
        return cls._of(columns, data)

    def save(self, path: str | Path) -> None:
        """Write the trace, as ``.npz`` if ``path`` ends so, else as CSV."""
        (self.to_npz if str(path).endswith(".npz") else self.to_csv)(path)

    @classmethod
    def load(cls, path: str | Path) -> "Trace":
        """Read a trace written by :meth:`save` (``.npz`` by suffix, else CSV)."""
        return cls.from_npz(path) if str(path).endswith(".npz") else cls.from_csv(path)

    @classmethod
    def _of(cls, columns: tuple[str, ...], data: np.ndarray) -> "Trace":
        out = cls(0, columns)
        out.data = data
        out.n_filled = data.shape[0]
        return out


def _read(path: str | Path) -> bytes:
    """The bytes of a trace file: a regular file within the size limit (files/limits.py)."""
    from ..files.limits import MAX_TABLE_BYTES, FileError, read_bytes

    try:
        return read_bytes(path, MAX_TABLE_BYTES)
    except FileError as exc:  # "PATH: RULE"
        raise TraceError(f"cannot read trace {exc}") from None


def _int_text(value: float) -> str:
    """A whole number without decimals; anything else (NaN, 0.5, -0.0) as a float."""
    if value.is_integer() and (value != 0.0 or math.copysign(1.0, value) > 0):
        return str(int(value))
    return repr(value)


def _check_header(path: str | Path, columns: tuple[str, ...]) -> None:
    if not columns:
        raise TraceError(f"{path} is not a trace: it is empty (no header row)")
    for name in columns:
        if not name.strip() or _is_number(name):
            raise TraceError(f"{path} is not a trace: the header has a column named "
                             f"{name!r} (a header row of names is needed)")
    repeated = sorted({c for c in columns if columns.count(c) > 1})
    if repeated:
        raise TraceError(f"{path} is not a trace: column(s) {', '.join(repeated)} repeated")


def _parse_row(path: str | Path, line: int, columns: tuple[str, ...],
               row: list[str]) -> list[float]:
    if len(row) != len(columns):
        raise TraceError(f"{path}:{line}: {len(row)} values for {len(columns)} columns")
    try:
        return [float(v) for v in row]  # Python's float() rounds correctly: exact round trip
    except ValueError:
        bad = next(i for i, v in enumerate(row) if not _is_number(v))
        raise TraceError(f"{path}:{line}: column {columns[bad]!r} holds {row[bad]!r}, "
                         f"not a number") from None


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
