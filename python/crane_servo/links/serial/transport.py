"""The byte link under the HIL protocol: opening a port, and cutting the stream into frames.

:func:`open_port` opens anything :func:`serial.serial_for_url` opens -- a pty or a board's
``/dev/ttyUSB0``, ``socket://127.0.0.1:PORT`` (QEMU's UART as a TCP server), ``loop://`` --
with read and write timeouts, retrying a refused connection for a bounded time (QEMU's
server socket appears a moment after QEMU starts).

:class:`FrameStream` writes encoded messages and reads what the port has into the protocol's
:class:`~crane_servo.links.serial.protocol.FrameReader` (bounded buffer, resynchronisation at
every ``0x00``), returning valid frames only. Every wait is bounded by a deadline on
:func:`time.perf_counter` (the clock of the pacing).
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Protocol

from ...errors import TransportError
from .protocol import Frame, FrameReader, Message, encode_frame

__all__ = ["SerialLike", "StreamCounters", "FrameStream", "open_port"]



class SerialLike(Protocol):
    """What the link needs of a port: the subset of :class:`serial.Serial` it uses."""

    timeout: float | None

    def read(self, size: int = 1) -> bytes:
        """Return up to ``size`` received bytes (fewer, or none, when the timeout passes)."""
        ...

    def write(self, data: bytes) -> int | None:
        """Send ``data``; return the number of bytes taken."""
        ...

    def flush(self) -> None:
        """Wait until what was written has been sent."""
        ...

    def close(self) -> None:
        """Close the port."""
        ...

    @property
    def in_waiting(self) -> int:
        """Bytes received and not yet read."""
        ...


def open_port(url: str, *, baudrate: int = 1_000_000, timeout: float = 0.002,
              write_timeout: float = 1.0, connect_timeout: float = 5.0) -> Any:
    """Open ``url`` with :func:`serial.serial_for_url`.

    Parameters
    ----------
    url : str
        A device or pty path, ``socket://host:port``, ``loop://``, ...
    baudrate : int
        Line rate (ignored by ptys and sockets).
    timeout : float
        Read timeout [s]: how long one ``read`` blocks at most (the link polls in slices).
    write_timeout : float
        Longest a ``write`` may block [s].
    connect_timeout : float
        How long a refused or absent port is retried [s] (e.g. QEMU still starting).

    Returns
    -------
    serial.SerialBase
        The open port.

    Raises
    ------
    TransportError
        If the port cannot be opened within ``connect_timeout``.
    """
    import serial

    deadline = time.monotonic() + connect_timeout
    attempts = 0
    while True:
        attempts += 1
        try:
            return serial.serial_for_url(url, baudrate=baudrate, timeout=timeout,
                                         write_timeout=write_timeout)
        except (serial.SerialException, OSError, ValueError) as exc:
            if time.monotonic() >= deadline:
                raise TransportError(f"cannot open {url} ({attempts} attempts in "
                                     f"{connect_timeout:g} s): {exc}") from None
            time.sleep(0.05)


@dataclass
class StreamCounters:
    """Byte and frame counts of a :class:`FrameStream` (decode errors: ``reader.stats``)."""

    bytes_in: int = 0
    bytes_out: int = 0
    frames_out: int = 0


class FrameStream:
    """Protocol frames in and out of a port.

    Writing is one :func:`~crane_servo.links.serial.protocol.encode_frame` per message;
    reading feeds what the port has to a
    :class:`~crane_servo.links.serial.protocol.FrameReader`, which resynchronises at every
    ``0x00`` and counts what it drops (``reader.stats``: CRC, COBS, length errors).

    Parameters
    ----------
    port : SerialLike
        The open port (:func:`open_port`, or a test transport of
        :mod:`crane_servo.links.serial.faults`).
    """

    def __init__(self, port: SerialLike) -> None:
        self.port = port
        self.counters = StreamCounters()
        self.reader = FrameReader()
        self._frames: deque[Frame] = deque()

    def send(self, message: Message, seq: int) -> bytes:
        """Encode and write one message with sequence number ``seq``; return the bytes.

        Raises
        ------
        TransportError
            If the port refuses the write or times out.
        """
        data = encode_frame(message, seq & 0xFFFF)
        self.write(data)
        return data

    def write(self, data: bytes) -> None:
        """Write already encoded frame bytes (a retransmission sends the same bytes).

        Raises
        ------
        TransportError
            If the port refuses the write or times out.
        """
        try:
            self.port.write(data)
            self.port.flush()
        except Exception as exc:  # pyserial raises SerialTimeoutException, OSError...
            raise TransportError(f"write failed: {exc}") from None
        self.counters.bytes_out += len(data)
        self.counters.frames_out += 1

    def write_idle(self) -> None:
        """Write one idle ``0x00`` (an empty frame: a receiver ignores it); not a frame.

        Raises
        ------
        TransportError
            If the port refuses the write.
        """
        try:
            self.port.write(b"\x00")
            self.port.flush()
        except Exception as exc:  # pyserial raises SerialTimeoutException, OSError...
            raise TransportError(f"write failed: {exc}") from None
        self.counters.bytes_out += 1

    def receive(self, deadline: float) -> Frame | None:
        """Return the next valid frame, or None at ``deadline`` (a :func:`time.perf_counter`
        time; the port's read timeout is the polling slice).

        Raises
        ------
        TransportError
            If the port fails (closed, device gone).
        """
        while not self._frames:
            self._pump()
            if self._frames:
                break
            if time.perf_counter() >= deadline:
                return None
        return self._frames.popleft()

    def discard_input(self) -> None:
        """Drop decoded frames not yet taken and a partial frame."""
        self._frames.clear()
        self.reader.clear()

    def close(self) -> None:
        """Close the port (errors on close are ignored: the link is going away)."""
        try:
            self.port.close()
        except Exception:  # noqa: BLE001 - closing a dead port must not mask the real error
            pass

    def _pump(self) -> None:
        try:
            waiting = self.port.in_waiting
            data = self.port.read(waiting or 1)  # 1: block up to the port's timeout
            if data and not waiting:
                more = self.port.in_waiting
                if more:
                    data += self.port.read(more)
        except Exception as exc:  # pyserial: SerialException / OSError on a dead port
            raise TransportError(f"read failed: {exc}") from None
        if data:
            self.counters.bytes_in += len(data)
            self._frames.extend(self.reader.feed(data))
