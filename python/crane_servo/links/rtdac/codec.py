"""The RT-DAC/USB2 frame: 504 bytes, 252 little-endian 16-bit words (logic version 0103).

Layout and rules are those of ``docs/guides/rtdac.md`` (from the board's public, INTECO-derived
description):

- *read* (board -> PC): the PC writes :data:`READ_REQUEST` (``FF 8F 00 00``) to EP 0x02 and
  reads 504 bytes from EP 0x84; :class:`ReadFrame` is a typed view of them (a numpy
  structured record, :data:`READ_DTYPE`, over the bytes: parsing copies nothing);
- *write* (PC -> board): 504 bytes to EP 0x02, bytes 0-1 ``0F 8F`` in place of word 0, every
  other word with its top bit cleared (15 bits each). :func:`encode_write` builds them from a
  :class:`WriteCommand`, with the write-side PWM placement (mode in bit 1 and prescaler bit 15
  in bit 0 of word ``21 + 3i``: not the read layout) and the digital I/O split (bits 0-14 in
  the even word, 15-25 in the odd one).

Nothing is ever truncated: a frame of the wrong length, a write word with its top bit set, or
a value that does not fit its field raises :class:`FrameError` (naming the field) before a
byte is produced, so nothing is sent. :func:`encode_read` / :func:`decode_write` are the
board's side (the simulated board, tests).

Counters are unsigned 32-bit and wrap: :func:`count_delta` is the signed difference modulo
2^32.
"""

from __future__ import annotations

import struct
from functools import cached_property
from typing import Any, NamedTuple, Sequence

import numpy as np

from ...errors import ProtocolError

__all__ = ["FRAME_BYTES", "FRAME_WORDS", "READ_REQUEST", "WRITE_HEADER", "N_PWM",
           "N_ENCODERS", "N_TIMER_COUNTERS", "N_AD", "N_DA", "READ_DTYPE", "FrameError",
           "ConfigCounts", "ReadFrame", "WriteCommand", "encode_write", "decode_write",
           "encode_read", "count_delta", "LOGIC_VERSION", "LOGIC_0103_CONFIG"]

#: Words of a frame (read and write).
FRAME_WORDS = 252
#: Bytes of a frame: one bulk transfer.
FRAME_BYTES = 2 * FRAME_WORDS
#: The 4 bytes written to EP 0x02 before a 504-byte read from EP 0x84.
READ_REQUEST = bytes((0xFF, 0x8F, 0x00, 0x00))
#: Bytes 0-1 of a write frame (word 0).
WRITE_HEADER = bytes((0x0F, 0x8F))
_HEADER_WORD = 0x8F0F
#: The logic version this layout is that of ("0103").
LOGIC_VERSION = 0x0103
#: PWM blocks in the layout (words 20 + 3i).
N_PWM = 8
#: Encoders in the layout: logic 0103's encoders *with index*, 32-bit counters at words
#: 53 + 2i (the logic has no plain encoders).
N_ENCODERS = 8
#: Timer-counters (32-bit counters at words 72 + 2i, within 70-77).
N_TIMER_COUNTERS = 3
#: A/D channels (words 204 + i).
N_AD = 16
#: D/A channels at words 220 + i (*assumption*: how many the board has is not in the note;
#: the words are 0 on write unless set).
N_DA = 16

_W = "<u2"
#: The read frame as one numpy record (word offsets of the note's table).
READ_DTYPE = np.dtype({
    "names": ["version", "app", "date", "config", "dio", "pwm", "enc_bits", "enc",
              "tc_bits", "tc", "freq", "chrono", "ad_gain", "ad", "da"],
    "formats": [_W, (_W, 3), (_W, 2), (_W, 3), (_W, (4, 2)), (_W, (N_PWM, 3)), (_W, 3),
                (_W, (N_ENCODERS, 2)), (_W, 2), (_W, (N_TIMER_COUNTERS, 2)), (_W, 60),
                (_W, 56), (_W, 4), (_W, N_AD), (_W, N_DA)],
    "offsets": [2 * w for w in (0, 1, 4, 6, 10, 20, 50, 53, 70, 72, 80, 140, 200, 204, 220)],
    "itemsize": FRAME_BYTES,
})

_PACK = struct.Struct(f"<{FRAME_WORDS}H")
_DIO_MAX = (1 << 26) - 1
_DIO_NAMES = ("dio_mode", "dio_direction", "dio_output", "dio_input")


class FrameError(ProtocolError):
    """A frame of the wrong length or header, or a value that does not fit its field.

    Parameters
    ----------
    reason : str
        ``"length"``, ``"header"``, ``"word"`` (a write word with bit 15 set) or
        ``"encode"`` (a value out of its field).
    message : str
        What was wrong, naming the field.
    """


class ConfigCounts(NamedTuple):
    """How many blocks of each kind the board's logic has (read words 6-8, 4-bit fields).

    Attributes
    ----------
    pwm, encoder, encoder_index, timer : int
        Word 6, bits 0, 4, 8, 12. ``encoder`` counts plain encoders, ``encoder_index`` the
        encoders with index: the counters at words 53 + 2i are those.
    counter, timer_counter, generator, frequency_meter : int
        Word 7, bits 0, 4, 8, 12.
    chrono : int
        Word 8, bits 0-3.
    """

    pwm: int
    encoder: int
    encoder_index: int
    timer: int
    counter: int
    timer_counter: int
    generator: int
    frequency_meter: int
    chrono: int

    @property
    def encoders(self) -> int:
        """Encoders of both kinds, plain and with index (logic 0103: 0 + 8)."""
        return self.encoder + self.encoder_index


#: The configuration counts of a board with logic 0103 (its public driver): word 6 = 8 PWM,
#: 0 plain encoders, 8 encoders with index, 0 timers (0x0808). Words 7 and 8 are not in the
#: public description: 0 here.
LOGIC_0103_CONFIG = ConfigCounts(pwm=8, encoder=0, encoder_index=8, timer=0, counter=0,
                                 timer_counter=0, generator=0, frequency_meter=0, chrono=0)


def _check_length(data: bytes | bytearray | memoryview, what: str) -> None:
    if len(data) != FRAME_BYTES:
        raise FrameError("length", f"{what} frame has {len(data)} bytes, not {FRAME_BYTES}")


class ReadFrame:
    """A read frame (board -> PC), field by field; built by :meth:`parse`.

    The fields the loop reads every sample (encoder counters, digital inputs) are taken
    straight from the bytes: a 32-bit value ``(w[2i+1] << 16) | w[2i]`` is the little-endian
    ``uint32`` at byte ``4i``.
    """

    def __init__(self, data: bytes | bytearray | memoryview) -> None:
        _check_length(data, "read")
        self._data = bytes(data)

    @cached_property
    def words(self) -> np.ndarray:
        """The raw words ``w[0] .. w[251]`` (uint16, a view of the bytes)."""
        return np.frombuffer(self._data, dtype=_W)

    @cached_property
    def record(self) -> np.void:
        """The bytes as one :data:`READ_DTYPE` record."""
        return np.frombuffer(self._data, dtype=READ_DTYPE)[0]

    @classmethod
    def parse(cls, data: bytes | bytearray | memoryview) -> "ReadFrame":
        """Parse 504 bytes read from EP 0x84.

        Raises
        ------
        FrameError
            If ``data`` is not exactly 504 bytes.
        """
        return cls(data)

    # -- identification ------------------------------------------------------------------
    @property
    def logic_version(self) -> int:
        """Word 0: the logic version (0x0103 for this layout)."""
        return int(self.record["version"])

    @cached_property
    def application(self) -> str:
        """The 6-character application name: (w3 hi, w3 lo, w2 hi, w2 lo, w1 hi, w1 lo)."""
        w1, w2, w3 = (int(v) for v in self.record["app"])
        raw = bytes((w3 >> 8, w3 & 0xFF, w2 >> 8, w2 & 0xFF, w1 >> 8, w1 & 0xFF))
        return raw.decode("latin-1")

    @property
    def identity(self) -> bytes:
        """Words 0-8 (logic version, name, date, configuration): the same in every frame of
        one board."""
        return self._data[:18]

    @property
    def synthesis_date(self) -> int:
        """``(w5 << 16) + w4``."""
        lo, hi = (int(v) for v in self.record["date"])
        return (hi << 16) | lo

    @cached_property
    def config(self) -> ConfigCounts:
        """The configuration counts of words 6-8."""
        w6, w7, w8 = (int(v) for v in self.record["config"])
        return ConfigCounts(*(((w >> s) & 0xF) for w in (w6, w7) for s in (0, 4, 8, 12)),
                            w8 & 0xF)

    # -- digital I/O -----------------------------------------------------------------------
    def _dio(self, i: int) -> int:
        return int.from_bytes(self._data[20 + 4 * i:24 + 4 * i], "little")

    @property
    def dio_mode(self) -> int:
        """Pin mode, 32 bits (words 10-11)."""
        return self._dio(0)

    @property
    def dio_direction(self) -> int:
        """Pin direction, 32 bits (words 12-13)."""
        return self._dio(1)

    @property
    def dio_output(self) -> int:
        """Output latch, 32 bits (words 14-15)."""
        return self._dio(2)

    @property
    def dio_input(self) -> int:
        """Input pins, 32 bits (words 16-17): limit switches, thermal flags."""
        return self._dio(3)

    # -- PWM ------------------------------------------------------------------------------
    @property
    def pwm_prescaler(self) -> np.ndarray:
        """Prescaler of PWM 0-7 (words 20 + 3i)."""
        return self.record["pwm"][:, 0].copy()

    @property
    def pwm_mode12(self) -> np.ndarray:
        """PWM 0-7 in 12-bit mode (bit 0 of words 21 + 3i; False = 8-bit)."""
        return (self.record["pwm"][:, 1] & 1).astype(bool)

    @property
    def pwm_width(self) -> np.ndarray:
        """Width of PWM 0-7, 12 bits (words 22 + 3i)."""
        return self.record["pwm"][:, 2] & 0x0FFF

    # -- encoders -------------------------------------------------------------------------
    @property
    def encoder_reset(self) -> int:
        """Encoder reset bits (word 50, bit i = encoder i)."""
        return int(self.record["enc_bits"][0])

    @property
    def encoder_index_active(self) -> int:
        """Encoder index-active bits (word 51)."""
        return int(self.record["enc_bits"][1])

    @property
    def encoder_index_invert(self) -> int:
        """Encoder index-invert bits (word 52)."""
        return int(self.record["enc_bits"][2])

    @property
    def encoder_counts(self) -> np.ndarray:
        """Counters of encoders 0-7, unsigned 32-bit: ``(w[54+2i] << 16) | w[53+2i]``."""
        return np.frombuffer(self._data, dtype="<u4", count=N_ENCODERS, offset=2 * 53)

    # -- timer-counters, A/D, D/A ---------------------------------------------------------
    @property
    def timer_counter_reset(self) -> int:
        """Timer-counter reset bits (word 70)."""
        return int(self.record["tc_bits"][0])

    @property
    def timer_counter_mode(self) -> int:
        """Timer-counter mode bits (word 71)."""
        return int(self.record["tc_bits"][1])

    @property
    def timer_counters(self) -> np.ndarray:
        """The 32-bit timer-counters at words 72 + 2i."""
        tc = self.record["tc"].astype(np.uint32)
        return (tc[:, 1] << np.uint32(16)) | tc[:, 0]

    @property
    def ad_gain(self) -> np.ndarray:
        """A/D gains of channels 0-15: 3-bit fields every 4 bits of words 200-203."""
        w = self.record["ad_gain"].astype(np.int64)
        return np.array([(w[c // 4] >> (4 * (c % 4))) & 7 for c in range(N_AD)])

    @property
    def ad_value(self) -> np.ndarray:
        """A/D values of channels 0-15, 12 bits (words 204 + i)."""
        return self.record["ad"] & 0x0FFF

    @property
    def ad_busy(self) -> np.ndarray:
        """A/D busy flags (bit 12 of words 204 + i)."""
        return (self.record["ad"] >> 12 & 1).astype(bool)

    @property
    def da(self) -> np.ndarray:
        """D/A values, 14 bits (words 220 + i)."""
        return self.record["da"] & 0x3FFF


def _ints(name: str, values: Sequence[Any], n: int, top: int) -> list[int]:
    """``values`` as ``n`` ints in ``[0, top]``, or a FrameError naming the field."""
    out = list(values)
    if len(out) != n:
        raise FrameError("encode", f"{name} needs {n} values, got {len(out)}")
    if all(type(v) is int for v in out) and min(out) >= 0 and max(out) <= top:
        return out  # the common case, checked in one pass
    return [_int(f"{name}[{i}]", v, top) for i, v in enumerate(out)]


def _int(name: str, v: Any, top: int) -> int:
    if type(v) is not int:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            raise FrameError("encode", f"{name} must be an integer, got {v!r}")
        v = int(v)
    if not 0 <= v <= top:
        raise FrameError("encode", f"{name} = {v} does not fit its field (0..{top})")
    return v


class WriteCommand(NamedTuple):
    """What a write frame (PC -> board) carries; :func:`encode_write` checks every field.

    A named tuple (cheap to make once per sample); ``_replace`` changes fields.

    Attributes
    ----------
    pwm_width : tuple of 8 int
        PWM widths, 12 bits (at most 255 for a channel in 8-bit mode).
    pwm_mode12 : tuple of 8 bool
        12-bit mode per channel (False: 8-bit).
    pwm_prescaler : tuple of 8 int
        Prescalers, 16 bits.
    dio_mode, dio_direction, dio_output : int
        Pin mode, direction, output latch: bits 0-25.
    encoder_reset, encoder_index_active, encoder_index_invert : int
        Bit i = encoder i (8 bits); a reset bit held at 1 keeps counter i at zero.
    timer_counter_reset, timer_counter_mode : int
        Bit i = timer-counter i.
    ad_gain : tuple of 16 int
        A/D gains, 3 bits each.
    da : tuple of 16 int
        D/A values, 14 bits.
    """

    pwm_width: tuple[int, ...] = (0,) * N_PWM
    pwm_mode12: tuple[bool, ...] = (True,) * N_PWM
    pwm_prescaler: tuple[int, ...] = (0,) * N_PWM
    dio_mode: int = 0
    dio_direction: int = 0
    dio_output: int = 0
    encoder_reset: int = 0
    encoder_index_active: int = 0
    encoder_index_invert: int = 0
    timer_counter_reset: int = 0
    timer_counter_mode: int = 0
    ad_gain: tuple[int, ...] = (0,) * N_AD
    da: tuple[int, ...] = (0,) * N_DA

    def with_pwm(self, widths: Sequence[int]) -> "WriteCommand":
        """The same command with other PWM widths (the per-sample change)."""
        return self._replace(pwm_width=tuple(widths))

    @property
    def all_pwm_zero(self) -> bool:
        """Every PWM width is 0 (the safe state)."""
        return not any(self.pwm_width)


#: The last command's static part (all but widths and output latch) as a frame, and its key:
#: a loop changes only those two fields, so the rest is checked and packed once.
_TEMPLATE: list[tuple[tuple[Any, ...], bytes]] = []
_U16 = struct.Struct("<H")
_DIO_OUT = struct.Struct("<HH")


def encode_write(cmd: WriteCommand) -> bytes:
    """Build the 504-byte write frame of ``cmd``.

    Raises
    ------
    FrameError
        If a value does not fit its field (nothing is built).
    """
    key = cmd[1:5] + cmd[6:]  # every field but pwm_width (0) and dio_output (5)
    if not (_TEMPLATE and _TEMPLATE[0][0] == key):
        words = _words(cmd)  # checks every field, or raises before the template changes
        _TEMPLATE[:] = [(key, _PACK.pack(*words))]
        return _TEMPLATE[0][1]
    widths = _ints("pwm_width", cmd.pwm_width, N_PWM, 0x0FFF)
    out = _int("dio_output", cmd.dio_output, _DIO_MAX)
    modes = cmd.pwm_mode12
    frame = bytearray(_TEMPLATE[0][1])
    for i, width in enumerate(widths):
        if width > 0xFF and not modes[i]:
            raise FrameError("encode", f"pwm_width[{i}] = {width} does not fit 8-bit mode "
                                       f"(0..255)")
        _U16.pack_into(frame, 2 * (22 + 3 * i), width)
    _DIO_OUT.pack_into(frame, 28, out & 0x7FFF, out >> 15)
    return bytes(frame)


def _words(cmd: WriteCommand) -> list[int]:
    """Every word of the write frame of ``cmd``, each field checked."""
    w = [0] * FRAME_WORDS
    w[0] = _HEADER_WORD
    widths = _ints("pwm_width", cmd.pwm_width, N_PWM, 0x0FFF)
    modes = cmd.pwm_mode12
    if len(modes) != N_PWM:
        raise FrameError("encode", f"pwm_mode12 needs {N_PWM} values, got {len(modes)}")
    pres = _ints("pwm_prescaler", cmd.pwm_prescaler, N_PWM, 0xFFFF)
    for i in range(N_PWM):
        m = modes[i]
        if type(m) is not bool and not isinstance(m, np.bool_):
            raise FrameError("encode", f"pwm_mode12[{i}] must be true or false, got {m!r}")
        if not m and widths[i] > 0xFF:
            raise FrameError("encode", f"pwm_width[{i}] = {widths[i]} does not fit 8-bit "
                                       f"mode (0..255)")
        p = pres[i]
        w[20 + 3 * i] = p & 0x7FFF
        w[21 + 3 * i] = (2 if m else 0) | (p >> 15)
        w[22 + 3 * i] = widths[i]
    for k, name in enumerate(_DIO_NAMES[:3]):
        v = _int(name, getattr(cmd, name), _DIO_MAX)
        w[10 + 2 * k] = v & 0x7FFF
        w[11 + 2 * k] = v >> 15
    w[50] = _int("encoder_reset", cmd.encoder_reset, 0xFF)
    w[51] = _int("encoder_index_active", cmd.encoder_index_active, 0xFF)
    w[52] = _int("encoder_index_invert", cmd.encoder_index_invert, 0xFF)
    top_tc = (1 << N_TIMER_COUNTERS) - 1
    w[70] = _int("timer_counter_reset", cmd.timer_counter_reset, top_tc)
    w[71] = _int("timer_counter_mode", cmd.timer_counter_mode, top_tc)
    g = _ints("ad_gain", cmd.ad_gain, N_AD, 7)
    for k in range(4):
        w[200 + k] = g[4 * k] | g[4 * k + 1] << 4 | g[4 * k + 2] << 8 | g[4 * k + 3] << 12
    w[220:220 + N_DA] = _ints("da", cmd.da, N_DA, 0x3FFF)
    return w


def decode_write(data: bytes | bytearray | memoryview) -> WriteCommand:
    """Read a write frame back into its :class:`WriteCommand` (the board's side).

    Raises
    ------
    FrameError
        On a wrong length, a header other than ``0F 8F``, or a word with bit 15 set.
    """
    _check_length(data, "write")
    if bytes(data[:2]) != WRITE_HEADER:
        raise FrameError("header", f"write frame starts {bytes(data[:2]).hex(' ')}, "
                                   f"not {WRITE_HEADER.hex(' ')}")
    w = np.frombuffer(data, dtype=_W)
    high = np.flatnonzero(w[1:] & 0x8000)
    if high.size:
        raise FrameError("word", f"write word {int(high[0]) + 1} has its top bit set "
                                 f"(0x{int(w[high[0] + 1]):04x})")
    wl = w.tolist()
    dio = [wl[10 + 2 * k] | (wl[11 + 2 * k] << 15) for k in range(3)]
    return WriteCommand(
        pwm_width=tuple(wl[22 + 3 * i] & 0x0FFF for i in range(N_PWM)),
        pwm_mode12=tuple(bool(wl[21 + 3 * i] & 2) for i in range(N_PWM)),
        pwm_prescaler=tuple(wl[20 + 3 * i] | ((wl[21 + 3 * i] & 1) << 15)
                            for i in range(N_PWM)),
        dio_mode=dio[0], dio_direction=dio[1], dio_output=dio[2],
        encoder_reset=wl[50], encoder_index_active=wl[51], encoder_index_invert=wl[52],
        timer_counter_reset=wl[70], timer_counter_mode=wl[71],
        ad_gain=tuple((wl[200 + c // 4] >> (4 * (c % 4))) & 7 for c in range(N_AD)),
        da=tuple(v & 0x3FFF for v in wl[220:220 + N_DA]))


def encode_read(*, version: int = LOGIC_VERSION, application: str = "",
                synthesis_date: int = 0, config: Sequence[int] = (0,) * 9,
                dio: Sequence[int] = (0, 0, 0, 0),
                pwm_prescaler: Sequence[int] = (0,) * N_PWM,
                pwm_mode12: Sequence[bool] = (False,) * N_PWM,
                pwm_width: Sequence[int] = (0,) * N_PWM,
                encoder_bits: Sequence[int] = (0, 0, 0),
                encoder_counts: Sequence[int] = (0,) * N_ENCODERS,
                ad_value: Sequence[int] = (0,) * N_AD,
                da: Sequence[int] = (0,) * N_DA) -> bytes:
    """Build a read frame as a board sends it (the simulated board, tests).

    ``config`` is the 9 counts of :class:`ConfigCounts` (4 bits each); ``dio`` the 32-bit
    mode, direction, output and input; ``encoder_bits`` the reset / index-active /
    index-invert words.

    Raises
    ------
    FrameError
        If a value does not fit its field, or the name is not 6 Latin-1 characters or fewer.
    """
    w = [0] * FRAME_WORDS
    w[0] = _int("version", version, 0xFFFF)
    try:
        name = application.ljust(6)[:6].encode("latin-1") if len(application) <= 6 else b""
    except UnicodeEncodeError:
        name = b""
    if len(name) != 6:
        raise FrameError("encode", f"application {application!r} is not <= 6 Latin-1 "
                                   f"characters")
    w[3], w[2], w[1] = (name[0] << 8) | name[1], (name[2] << 8) | name[3], (name[4] << 8) | name[5]
    date = _int("synthesis_date", synthesis_date, 0xFFFFFFFF)
    w[4], w[5] = date & 0xFFFF, date >> 16
    counts = _ints("config", config, 9, 0xF)
    for k in range(8):
        w[6 + k // 4] |= counts[k] << (4 * (k % 4))
    w[8] = counts[8]
    for k, v in enumerate(_ints("dio", dio, 4, 0xFFFFFFFF)):
        w[10 + 2 * k], w[11 + 2 * k] = v & 0xFFFF, v >> 16
    pres = _ints("pwm_prescaler", pwm_prescaler, N_PWM, 0xFFFF)
    widths = _ints("pwm_width", pwm_width, N_PWM, 0x0FFF)
    for i in range(N_PWM):
        w[20 + 3 * i], w[21 + 3 * i], w[22 + 3 * i] = pres[i], int(bool(pwm_mode12[i])), widths[i]
    w[50:53] = _ints("encoder_bits", encoder_bits, 3, 0xFFFF)
    for i, c in enumerate(_ints("encoder_counts", encoder_counts, N_ENCODERS, 0xFFFFFFFF)):
        w[53 + 2 * i], w[54 + 2 * i] = c & 0xFFFF, c >> 16
    w[204:204 + N_AD] = _ints("ad_value", ad_value, N_AD, 0x1FFF)
    w[220:220 + N_DA] = _ints("da", da, N_DA, 0x3FFF)
    return _PACK.pack(*w)


def count_delta(count: int, reference: int) -> int:
    """Signed difference ``count - reference`` of two unsigned 32-bit counters, modulo 2^32.

    Examples
    --------
    >>> count_delta(5, 0xFFFFFFFE)
    7
    >>> count_delta(0xFFFFFFFF, 0)
    -1
    """
    d = (int(count) - int(reference)) & 0xFFFFFFFF
    return d - (1 << 32) if d & 0x80000000 else d
