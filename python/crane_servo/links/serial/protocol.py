"""Messages and frames of the serial HIL protocol (docs/serial_protocol.md).

A frame on the wire is ``cobs(raw) + b"\\x00"``; ``raw`` is version (u8), type (u8), sequence
number (u16), the payload of the type, and the CRC-32C of all that (u32), little-endian.
:func:`encode_frame` writes one, :class:`FrameReader` finds the valid ones in a byte stream
(resynchronising at every 0x00) and counts the rest. The firmware side is
``include/crane_servo/wire/``; ``tests/python/test_wire_protocol.py`` checks the two against
each other byte for byte.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple, Union

import crc
from cobs import cobs

from ...errors import ProtocolError

__all__ = [
    "MAX_ENCODED_FRAME", "MAX_PAYLOAD", "MAX_RAW_FRAME", "PROTOCOL_VERSION", "Ack", "Command",
    "Frame", "FrameReader", "HelloReply", "HelloRequest", "Measurement", "Message", "MsgType",
    "ReaderStats", "Reset", "StartMove", "Telemetry", "TelemetryRequest", "crc32c",
    "decode_raw", "encode_frame", "encode_raw",
]

#: The protocol version every frame carries (docs/serial_protocol.md).
PROTOCOL_VERSION = 1
HEADER_SIZE = 4
CRC_SIZE = 4
#: Largest payload of any message type [bytes].
MAX_PAYLOAD = 48
MIN_RAW_FRAME = HEADER_SIZE + CRC_SIZE
#: Largest raw frame (header, payload, CRC) [bytes].
MAX_RAW_FRAME = HEADER_SIZE + MAX_PAYLOAD + CRC_SIZE  # 56
#: Largest frame on the wire, COBS-encoded with its delimiter [bytes].
MAX_ENCODED_FRAME = MAX_RAW_FRAME + 1 + 1  # COBS (+1 below 254 bytes) and the delimiter
#: An encoded frame longer than this is dropped unread (no valid frame comes near it).
_MAX_BUFFER = 2 * MAX_ENCODED_FRAME

_CRC32C = crc.Calculator(crc.Configuration(
    width=32, polynomial=0x1EDC6F41, init_value=0xFFFFFFFF, final_xor_value=0xFFFFFFFF,
    reverse_input=True, reverse_output=True), optimized=True)


def _crc32c_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
        table.append(c)
    return tuple(table)


_TABLE = _crc32c_table()


def crc32c(data: bytes) -> int:
    """Return the CRC-32C (Castagnoli, iSCSI) of ``data``.

    Table-driven, a byte per step (as ``wire/crc.hpp``): ~3 us per frame, where the ``crc``
    package's ``Calculator`` (``_CRC32C``, the independent cross-check) takes ~150 us -- two
    per sample were most of a lockstep HIL run's time.
    """
    c = 0xFFFFFFFF
    table = _TABLE
    for b in data:
        c = table[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


class MsgType(enum.IntEnum):
    """Message types: ``0x0_`` host to board, ``0x8_`` board to host."""

    HELLO_REQUEST = 0x01
    RESET = 0x02
    START_MOVE = 0x03
    MEASUREMENT = 0x04
    TELEMETRY_REQUEST = 0x05
    HELLO_REPLY = 0x81
    ACK = 0x82
    COMMAND = 0x84
    TELEMETRY = 0x85


class Scalar(enum.IntEnum):
    """``HelloReply.scalar``."""

    DOUBLE = 0
    FLOAT = 1
    FIXED = 2


class Pacing(enum.IntEnum):
    """``Reset.pacing``."""

    LOCKSTEP = 0
    REAL_TIME = 1


CAP_STEP_CYCLES = 1
CAP_REAL_TIME = 2
ACK_LINK_FAULT = 0x40
ACK_BAD_ARGUMENT = 0x41
ACK_UNSUPPORTED = 0x42
#: Command / Ack status of a frame older than the board's newest: answered, not acted on.
STATUS_STALE = 0x43
FAULT_LINK_WATCHDOG = 0x400
TELEMETRY_REQUESTED = 0
TELEMETRY_FAULT = 1


def _pack(fmt: str, *values: object) -> bytes:
    try:
        return struct.pack(fmt, *values)
    except (struct.error, OverflowError, TypeError) as exc:
        raise ProtocolError("encode", f"{values!r} does not fit {fmt!r}: {exc}") from exc


@dataclass(frozen=True)
class HelloRequest:
    """Host asks the board who it is (no payload; layout frozen across versions)."""

    TYPE: ClassVar[MsgType] = MsgType.HELLO_REQUEST

    def payload(self) -> bytes:
        """Return the payload bytes."""
        return b""

    @classmethod
    def unpack(cls, p: bytes) -> "HelloRequest":
        """Decode a payload (length already checked)."""
        return cls()


@dataclass(frozen=True)
class TelemetryRequest:
    """Host asks for a :class:`Telemetry` (no payload)."""

    TYPE: ClassVar[MsgType] = MsgType.TELEMETRY_REQUEST

    def payload(self) -> bytes:
        """Return the payload bytes."""
        return b""

    @classmethod
    def unpack(cls, p: bytes) -> "TelemetryRequest":
        """Decode a payload (length already checked)."""
        return cls()


@dataclass(frozen=True)
class HelloReply:
    """The board: protocol version, scalar, sample time, configuration hash, encoders, name.

    Attributes
    ----------
    protocol_version, scalar, capabilities, ts_us, cycle_hz, config_hash : int
        See docs/serial_protocol.md (``scalar``: :class:`Scalar`; ``capabilities``:
        ``CAP_*`` bits; ``cycle_hz``: unit of ``Command.step_cycles``).
    resolution : tuple of float
        Metres per count of x and l, radians per count of theta (float32 values).
    board : str
        Board name, at most 16 latin-1 characters (NUL-padded on the wire).
    """

    protocol_version: int
    scalar: int
    capabilities: int
    ts_us: int
    cycle_hz: int
    config_hash: int
    resolution: tuple[float, float, float]
    board: str

    TYPE: ClassVar[MsgType] = MsgType.HELLO_REPLY
    _FMT: ClassVar[str] = "<BBHIIQfff16s"

    def payload(self) -> bytes:
        """Return the payload bytes."""
        try:
            name = self.board.encode("latin-1")
        except UnicodeEncodeError as exc:
            raise ProtocolError("encode", f"board name {self.board!r}: {exc}") from exc
        if len(name) > 16:
            raise ProtocolError("encode", f"board name {self.board!r} longer than 16 bytes")
        return _pack(self._FMT, self.protocol_version, self.scalar, self.capabilities,
                     self.ts_us, self.cycle_hz, self.config_hash, *self.resolution, name)

    @classmethod
    def unpack(cls, p: bytes) -> "HelloReply":
        """Decode a payload (length already checked)."""
        v, s, caps, ts, hz, h, rx, rl, rt, name = struct.unpack(cls._FMT, p)
        return cls(v, s, caps, ts, hz, h, (rx, rl, rt), name.rstrip(b"\0").decode("latin-1"))


@dataclass(frozen=True)
class Reset:
    """Reset the controller at ``(x0, l0)`` [m], clear every fault, set pacing and watchdog.

    ``watchdog_us`` 0 means 1.5 Ts; ``pacing`` is :class:`Pacing`.
    """

    x0: float
    l0: float
    watchdog_us: int = 0
    pacing: int = Pacing.LOCKSTEP

    TYPE: ClassVar[MsgType] = MsgType.RESET
    _FMT: ClassVar[str] = "<ffIB3s"

    def payload(self) -> bytes:
        """Return the payload bytes."""
        return _pack(self._FMT, self.x0, self.l0, self.watchdog_us, self.pacing, b"")

    @classmethod
    def unpack(cls, p: bytes) -> "Reset | None":
        """Decode a payload; None if a reserved byte is not zero."""
        x0, l0, wd, pacing, reserved = struct.unpack(cls._FMT, p)
        return None if any(reserved) else cls(x0, l0, wd, pacing)


@dataclass(frozen=True)
class StartMove:
    """Start a trip to ``(x_target, l_target)`` [m] with a hoist zone (``cs_hoist_zone``)."""

    x_target: float
    l_target: float
    hoist_zone: int

    TYPE: ClassVar[MsgType] = MsgType.START_MOVE
    _FMT: ClassVar[str] = "<ffB3s"

    def payload(self) -> bytes:
        """Return the payload bytes."""
        return _pack(self._FMT, self.x_target, self.l_target, self.hoist_zone, b"")

    @classmethod
    def unpack(cls, p: bytes) -> "StartMove | None":
        """Decode a payload; None if a reserved byte is not zero."""
        x, l_, zone, reserved = struct.unpack(cls._FMT, p)
        return None if any(reserved) else cls(x, l_, zone)


@dataclass(frozen=True)
class Measurement:
    """Encoder counts of x, l, theta (int32), relative to the position of the last Reset."""

    counts: tuple[int, int, int]

    TYPE: ClassVar[MsgType] = MsgType.MEASUREMENT
    _FMT: ClassVar[str] = "<iii"

    def payload(self) -> bytes:
        """Return the payload bytes."""
        return _pack(self._FMT, *self.counts)

    @classmethod
    def unpack(cls, p: bytes) -> "Measurement":
        """Decode a payload (length already checked)."""
        return cls(struct.unpack(cls._FMT, p))


@dataclass(frozen=True)
class Ack:
    """Answer to a Reset or StartMove (status 0 = accepted, else cs_status or ``ACK_*``)."""

    acked_type: int
    status: int
    acked_seq: int
    faults: int

    TYPE: ClassVar[MsgType] = MsgType.ACK
    _FMT: ClassVar[str] = "<BBHI"

    def payload(self) -> bytes:
        """Return the payload bytes."""
        return _pack(self._FMT, self.acked_type, self.status, self.acked_seq, self.faults)

    @classmethod
    def unpack(cls, p: bytes) -> "Ack":
        """Decode a payload (length already checked)."""
        return cls(*struct.unpack(cls._FMT, p))


@dataclass(frozen=True)
class Command:
    """The board's answer to a Measurement: applied voltages and the step's status.

    Attributes
    ----------
    u : tuple of float
        Applied voltages of travel and hoist [V] (float32 values).
    faults, step_cycles, flags, echo_seq, status, phase : int
        Fault word, the step's duration in ``cycle_hz`` units (0: not measured),
        ``CS_FLAG_*`` bits, the answered measurement's sequence number, ``cs_status``,
        ``cs_phase``.
    """

    u: tuple[float, float]
    faults: int
    step_cycles: int
    flags: int
    echo_seq: int
    status: int
    phase: int

    TYPE: ClassVar[MsgType] = MsgType.COMMAND
    _FMT: ClassVar[str] = "<ffIIHHBB"

    def payload(self) -> bytes:
        """Return the payload bytes."""
        return _pack(self._FMT, *self.u, self.faults, self.step_cycles, self.flags,
                     self.echo_seq, self.status, self.phase)

    @classmethod
    def unpack(cls, p: bytes) -> "Command":
        """Decode a payload (length already checked)."""
        ux, ul, *rest = struct.unpack(cls._FMT, p)
        return cls((ux, ul), *rest)


@dataclass(frozen=True)
class Telemetry:
    """Fault report or answer to a TelemetryRequest: faults and link counters of the board."""

    reason: int
    faults: int
    frames_ok: int = 0
    crc_errors: int = 0
    cobs_errors: int = 0
    oversize: int = 0
    malformed: int = 0
    seq_gaps: int = 0
    duplicates: int = 0
    watchdog_trips: int = 0
    steps: int = 0
    max_step_cycles: int = 0

    TYPE: ClassVar[MsgType] = MsgType.TELEMETRY
    _FMT: ClassVar[str] = "<B3s11I"

    def payload(self) -> bytes:
        """Return the payload bytes."""
        return _pack(self._FMT, self.reason, b"", self.faults, self.frames_ok, self.crc_errors,
                     self.cobs_errors, self.oversize, self.malformed, self.seq_gaps,
                     self.duplicates, self.watchdog_trips, self.steps, self.max_step_cycles)

    @classmethod
    def unpack(cls, p: bytes) -> "Telemetry | None":
        """Decode a payload; None if a reserved byte is not zero."""
        reason, reserved, *words = struct.unpack(cls._FMT, p)
        return None if any(reserved) else cls(reason, *words)


#: Any message of the protocol.
Message = Union[HelloRequest, TelemetryRequest, HelloReply, Reset, StartMove, Measurement, Ack,
                Command, Telemetry]

_CLASSES: dict[int, type] = {c.TYPE: c for c in (
    HelloRequest, TelemetryRequest, HelloReply, Reset, StartMove, Measurement, Ack, Command,
    Telemetry)}
#: Payload size per type byte.
PAYLOAD_SIZE: dict[int, int] = {t: struct.calcsize(getattr(c, "_FMT", "<")) for t, c in
                                _CLASSES.items()}
#: Types whose layout is the same in every protocol version.
_FROZEN = (MsgType.HELLO_REQUEST, MsgType.HELLO_REPLY)


class Frame(NamedTuple):
    """A valid frame: the sender's sequence number and the message."""

    seq: int
    message: Message


def encode_raw(message: Message, seq: int) -> bytes:
    """Return header + payload + CRC of ``message`` with sequence number ``seq``.

    Raises
    ------
    ProtocolError
        If a value does not fit its field (reason ``"encode"``).
    """
    body = _pack("<BBH", PROTOCOL_VERSION, message.TYPE, seq) + message.payload()
    return body + struct.pack("<I", crc32c(body))


def encode_frame(message: Message, seq: int) -> bytes:
    """Return the bytes to send: ``cobs(encode_raw(message, seq)) + b"\\x00"``."""
    return bytes(cobs.encode(encode_raw(message, seq))) + b"\0"


def decode_raw(raw: bytes) -> Frame:
    """Check and decode a raw frame (COBS already removed).

    Raises
    ------
    ProtocolError
        ``"malformed"`` (runt, unknown type, wrong length, reserved byte set), ``"crc"``,
        ``"version"``; checked in the firmware's order (length, CRC, version, type).
    """
    if len(raw) < MIN_RAW_FRAME:
        raise ProtocolError("malformed", f"{len(raw)}-byte frame is shorter than a header + CRC")
    if crc32c(raw[:-CRC_SIZE]) != struct.unpack_from("<I", raw, len(raw) - CRC_SIZE)[0]:
        raise ProtocolError("crc", f"CRC mismatch in a {len(raw)}-byte frame")
    version, type_, seq = struct.unpack_from("<BBH", raw)
    if version != PROTOCOL_VERSION and type_ not in _FROZEN:
        raise ProtocolError("version", f"protocol version {version}, expected {PROTOCOL_VERSION}")
    cls = _CLASSES.get(type_)
    payload = raw[HEADER_SIZE:-CRC_SIZE]
    if cls is None or len(payload) != PAYLOAD_SIZE[type_]:
        raise ProtocolError("malformed", f"type 0x{type_:02x} with a {len(payload)}-byte payload")
    message = cls.unpack(payload)
    if message is None:
        raise ProtocolError("malformed", f"type 0x{type_:02x}: reserved bytes not zero")
    return Frame(seq, message)


@dataclass
class ReaderStats:
    """Counters of a :class:`FrameReader` (the names of the firmware's ``Stats``)."""

    frames_ok: int = 0
    crc_errors: int = 0
    cobs_errors: int = 0
    oversize: int = 0
    malformed: int = 0
    bad_version: int = 0
    bytes: int = 0

    @property
    def resyncs(self) -> int:
        """Frames discarded (the reader resynchronised at the next delimiter)."""
        return (self.crc_errors + self.cobs_errors + self.oversize + self.malformed
                + self.bad_version)


_COUNTER = {"crc": "crc_errors", "cobs": "cobs_errors", "oversize": "oversize",
            "malformed": "malformed", "version": "bad_version"}


@dataclass
class FrameReader:
    """Finds the valid frames in a byte stream; counts and drops everything else.

    ``feed(data)`` returns the frames completed by ``data`` (any chunking: one byte at a time
    or a whole read). A frame is yielded only if its COBS structure, length, CRC, version,
    type and reserved bytes are right.
    """

    stats: ReaderStats = field(default_factory=ReaderStats)
    _buf: bytearray = field(default_factory=bytearray)
    _overflow: bool = False

    def feed(self, data: bytes) -> list[Frame]:
        """Consume ``data``; return the valid frames it completed, in order."""
        out: list[Frame] = []
        self.stats.bytes += len(data)
        start = 0
        while True:
            end = data.find(0, start)
            chunk = data[start:] if end < 0 else data[start:end]
            if not self._overflow:
                self._buf += chunk
                if len(self._buf) > _MAX_BUFFER:
                    self._overflow = True
                    self._buf.clear()
            if end < 0:
                return out
            frame = self._close()
            if frame is not None:
                out.append(frame)
            start = end + 1

    def clear(self) -> None:
        """Drop a partial frame (the counters stay)."""
        self._buf.clear()
        self._overflow = False

    def _close(self) -> Frame | None:
        encoded, overflow = bytes(self._buf), self._overflow
        self.clear()
        if overflow:
            self.stats.oversize += 1
            return None
        if not encoded:
            return None  # consecutive delimiters: an empty frame, not an error
        try:
            try:
                raw = bytes(cobs.decode(encoded))
            except cobs.DecodeError as exc:
                raise ProtocolError("cobs", str(exc)) from exc
            if len(raw) > MAX_RAW_FRAME:
                raise ProtocolError("oversize", f"{len(raw)}-byte frame")
            frame = decode_raw(raw)
        except ProtocolError as exc:
            counter = _COUNTER[exc.reason]
            setattr(self.stats, counter, getattr(self.stats, counter) + 1)
            return None
        self.stats.frames_ok += 1
        return frame
