"""Reading a TOML/JSON document and checking its fields, with errors that say where.

Every user file (crane, scenario, sweep, RT-DAC profile) goes through :func:`read_document` and
:class:`Document`, so a refused file always reads ``FILE: FIELD: RULE`` and an unknown key comes
with the nearest known one (``did you mean 'mass_kg'?``).
"""

from __future__ import annotations

import difflib
import math
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping

from .limits import FileError, parse_document

__all__ = ["Document", "FileError", "read_document"]


def read_document(path: str | Path) -> "Document":
    """Read a ``.toml`` or ``.json`` file into a :class:`Document`.

    Parameters
    ----------
    path : str or pathlib.Path
        The file; its suffix picks the parser (``.json`` is JSON, anything else TOML).

    Raises
    ------
    FileError
        The file is missing or unreadable, not a regular file, larger than
        :data:`~crane_servo.files.limits.MAX_DOCUMENT_BYTES`, not UTF-8, not valid TOML/JSON
        (with the parser's line), nested too deep or holding a number that is not finite.
    """
    path = Path(path)
    return Document(parse_document(path), str(path), "")


class Document:
    """A table of a user file, read field by field with checks that name the field.

    Read every field through the typed getters, then call :meth:`done`, which refuses keys that
    were never read (unknown keys, with the nearest known one suggested).

    Parameters
    ----------
    data : mapping
        The table.
    file : str
        The file name, for messages.
    where : str
        Dotted path of this table in the file (``""`` at the top).
    """

    def __init__(self, data: Mapping[str, Any], file: str, where: str) -> None:
        self.data = dict(data)
        self.file = file
        self.where = where
        self._read: set[str] = set()

    # -- messages -----------------------------------------------------------------------------
    def field(self, key: str) -> str:
        """The dotted name of ``key`` in this table."""
        return f"{self.where}.{key}" if self.where else key

    def error(self, key: str, rule: str) -> FileError:
        """A :class:`FileError` ``FILE: FIELD: RULE`` for ``key`` (returned, to be raised)."""
        return FileError(f"{self.file}: {self.field(key)}: {rule}")

    # -- presence -----------------------------------------------------------------------------
    def has(self, key: str) -> bool:
        """True when ``key`` is present."""
        return key in self.data

    def _get(self, key: str, default: Any, required: bool) -> Any:
        self._read.add(key)
        if key in self.data:
            return self.data[key]
        if required:
            raise self.error(key, "is required")
        return default

    def known(self, *keys: str) -> None:
        """Count ``keys`` as known (read) without reading them: optional keys that are absent
        still get suggested for a misspelt one, and are not refused by :meth:`done`."""
        self._read.update(keys)

    # -- typed getters ------------------------------------------------------------------------
    def optional_number(self, key: str, **bounds: Any) -> float | None:
        """A finite number as :meth:`number` (same bounds), or None when absent."""
        self.known(key)
        return self.number(key, required=True, **bounds) if key in self.data else None

    def number(self, key: str, default: float | None = None, *, required: bool = False,
               min: float | None = None, max: float | None = None,
               min_exclusive: bool = False, max_exclusive: bool = False) -> float:
        """A finite number, optionally within bounds (inclusive unless told otherwise)."""
        value = self._get(key, default, required or default is None)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"must be a number, got {value!r:.80}")
        value = float(value)
        if not math.isfinite(value):
            raise self.error(key, f"must be finite, got {value!r:.80}")
        if min is not None and (value <= min if min_exclusive else value < min):
            raise self.error(key, f"must be {'>' if min_exclusive else '>='} {min:g}, "
                                  f"got {value:g}")
        if max is not None and (value >= max if max_exclusive else value > max):
            raise self.error(key, f"must be {'<' if max_exclusive else '<='} {max:g}, "
                                  f"got {value:g}")
        return value

    def integer(self, key: str, default: int | None = None, *, required: bool = False,
                min: int | None = None, max: int | None = None) -> int:
        """An integer, optionally within inclusive bounds."""
        value = self._get(key, default, required or default is None)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"must be an integer, got {value!r:.80}")
        if (min is not None and value < min) or (max is not None and value > max):
            raise self.error(key, f"must be in [{min if min is not None else '-inf'}, "
                                  f"{max if max is not None else 'inf'}], got {value}")
        return value

    def boolean(self, key: str, default: bool | None = None, *, required: bool = False) -> bool:
        """A boolean (``true``/``false``)."""
        value = self._get(key, default, required or default is None)
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {value!r:.80}")
        return value

    def string(self, key: str, default: str | None = None, *, required: bool = False,
               choices: Iterable[str] | None = None) -> str:
        """A string, optionally one of ``choices``."""
        value = self._get(key, default, required or default is None)
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {value!r:.80}")
        if choices is not None:
            options = list(choices)
            if value not in options:
                raise self.error(key, f"must be one of {', '.join(map(repr, options))}, got "
                                      f"{value!r}{_suggest(value, options)}")
        return value

    def format_tag(self, expected: str) -> None:
        """Refuse a file whose required ``format`` key is not ``expected`` (its kind/version)."""
        fmt = self.string("format", required=True)
        if fmt != expected:
            raise self.error("format", f"must be {expected!r}, got {fmt!r}")

    def numbers(self, key: str, default: Iterable[float] | None = None, *,
                required: bool = False, length: int | None = None,
                max_abs: float | None = None) -> tuple[float, ...]:
        """A list of finite numbers, optionally of a given length and within +-``max_abs``."""
        value = self._get(key, None if default is None else list(default),
                          required or default is None)
        if not isinstance(value, list) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                              for v in value):
            raise self.error(key, f"must be a list of numbers, got {value!r:.80}")
        if length is not None and len(value) != length:
            raise self.error(key, f"must have {length} numbers, got {len(value)}")
        out = tuple(float(v) for v in value)  # TOML and JSON integers fit (64 bits)
        if not all(math.isfinite(v) for v in out):
            raise self.error(key, f"must be finite, got {value!r:.80}")
        if max_abs is not None and not all(abs(v) <= max_abs for v in out):
            raise self.error(key, f"must be within +-{max_abs:g}, got {value!r:.80}")
        return out

    def table(self, key: str, *, required: bool = False) -> "Document":
        """A sub-table (an empty one when absent and not required)."""
        value = self._get(key, {}, required)
        if not isinstance(value, dict):
            raise self.error(key, f"must be a table, got {value!r:.80}")
        return Document(value, self.file, self.field(key))

    def tables(self, key: str, *, required: bool = False) -> Iterator["Document"]:
        """An array of tables (``[[key]]`` in TOML), each as a :class:`Document`."""
        value = self._get(key, [], required)
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.error(key, "must be an array of tables")
        if required and not value:
            raise self.error(key, "needs at least one entry")
        for i, item in enumerate(value):
            yield Document(item, self.file, f"{self.field(key)}[{i}]")

    # -- the end ------------------------------------------------------------------------------
    def done(self) -> None:
        """Refuse every key that was not read: unknown, with the nearest known key suggested."""
        unknown = [k for k in self.data if k not in self._read]
        if unknown:
            key = unknown[0]
            raise self.error(key, f"unknown key{_suggest(key, sorted(self._read))}")


def _suggest(word: str, options: Iterable[str]) -> str:
    """``" (did you mean 'x'?)"`` for the nearest option, or ``""``."""
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
