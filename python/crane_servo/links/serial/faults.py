"""Test transports: a port wrapper that damages frames at chosen rates, and one that cuts.

:class:`FaultyPort` wraps any port with the :class:`~crane_servo.links.serial.transport.
SerialLike` subset (pyserial, a pty, a socket, an in-process peer) and treats the byte
stream as frames delimited by ``0x00`` (the protocol's framing). Each frame written (and/or
read, by direction) independently suffers, with the probabilities of :class:`FaultRates`:
bit flips (anywhere, delimiter included: line noise does not know the framing), a drop, a
duplicate, a reorder (held back and sent after the next frame), a delay, and a truncation
(the frame cut short, its delimiter kept). The faults are drawn from a seeded
:func:`numpy.random.default_rng`, so a run is repeatable; :attr:`FaultyPort.events` lists
what was done to which frame.

:class:`CutPort` cuts the link after a number of frames: from then on writes vanish and/or
reads return nothing, as with a pulled cable. :class:`ReplayPort` sends old or foreign frames
again (a replay: the board must not step on a measurement it has answered, or that is not
this run's).

No threads: delayed and held frames are released when the port is next used after their
time (the harness polls its port while it waits).
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, fields
from typing import Callable, Literal

import numpy as np

from ...errors import ConfigError
from .protocol import FrameReader
from .transport import SerialLike

__all__ = ["FaultRates", "FaultEvent", "PortWrapper", "FaultyPort", "CutPort", "ReplayPort",
           "Direction", "frame_type"]

#: Which way a fault acts: host to board (``"out"``), board to host (``"in"``), or both.
Direction = Literal["out", "in", "both"]


@dataclass(frozen=True)
class FaultRates:
    """Probability per frame of each fault (independent draws, in this order).

    Attributes
    ----------
    flip : float
        Flip ``flip_bits`` distinct random bits of the frame (delimiter included).
    drop : float
        The frame vanishes.
    duplicate : float
        The frame goes out twice.
    reorder : float
        The frame is held back and goes out after the next one.
    delay : float
        The frame goes out ``delay_s`` later.
    truncate : float
        Only a random prefix of the frame goes out (then its delimiter).
    flip_bits : int
        Bits flipped per flipped frame (>= 1).
    delay_s : float
        Delay of a delayed frame [s].
    """

    flip: float = 0.0
    drop: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    delay: float = 0.0
    truncate: float = 0.0
    flip_bits: int = 1
    delay_s: float = 0.005

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ("flip_bits", "delay_s"):
                continue
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"FaultRates.{f.name} must be a probability in [0, 1], "
                                  f"got {value!r}")
        if self.flip_bits < 1 or not self.delay_s >= 0:
            raise ConfigError(f"FaultRates needs flip_bits >= 1 and delay_s >= 0, got "
                              f"{self.flip_bits!r}, {self.delay_s!r}")

    @property
    def any(self) -> bool:
        """Whether any fault can happen."""
        return any(getattr(self, k) > 0 for k in
                   ("flip", "drop", "duplicate", "reorder", "delay", "truncate"))


@dataclass(frozen=True)
class FaultEvent:
    """One fault done to one frame: direction, index of the frame in that direction, kind."""

    direction: str
    frame: int
    kind: str


class _Mangler:
    """Frames of one direction through the faults; released bytes collect in ``out``."""

    def __init__(self, name: str, rates: FaultRates, rng: np.random.Generator,
                 events: list[FaultEvent]) -> None:
        self.name, self.rates, self.rng, self.events = name, rates, rng, events
        self.partial = bytearray()
        self.n = 0
        self.held: bytes | None = None          # a reordered frame, out after the next
        self.delayed: list[tuple[float, bytes]] = []
        self.out = bytearray()

    def feed(self, data: bytes, now: float) -> None:
        start = 0
        while True:
            end = data.find(b"\x00", start)
            if end < 0:
                self.partial += data[start:]
                break
            self.partial += data[start:end + 1]
            self._frame(bytes(self.partial), now)
            self.partial.clear()
            start = end + 1
        self.release(now)

    def release(self, now: float) -> None:
        due = [d for d in self.delayed if d[0] <= now]
        if due:
            self.delayed = [d for d in self.delayed if d[0] > now]
            for _, frame in due:
                self.out += frame

    def _event(self, kind: str) -> None:
        self.events.append(FaultEvent(self.name, self.n, kind))

    def _frame(self, frame: bytes, now: float) -> None:
        r, rng = self.rates, self.rng
        draws = rng.random(6)  # always six draws: one frame's faults do not shift the next's
        if draws[0] < r.flip:
            buf = bytearray(frame)
            for bit in rng.choice(8 * len(buf), size=min(r.flip_bits, 8 * len(buf)),
                                  replace=False):
                buf[bit // 8] ^= 1 << (bit % 8)
            frame = bytes(buf)
            self._event("flip")
        if draws[5] < r.truncate and len(frame) > 1:
            frame = frame[: int(rng.integers(0, len(frame) - 1))] + b"\x00"
            self._event("truncate")
        copies = [frame]
        if draws[1] < r.drop:
            copies = []
            self._event("drop")
        elif draws[2] < r.duplicate:
            copies = [frame, frame]
            self._event("duplicate")
        self.n += 1
        if not copies:
            return
        if draws[4] < r.delay:
            self._event("delay")
            for c in copies:
                self.delayed.append((now + r.delay_s, c))
            return
        held, self.held = self.held, None
        if draws[3] < r.reorder and held is None:
            self._event("reorder")
            self.held = copies[0]
            copies = copies[1:]
        for c in copies:
            self.out += c
        if held is not None:
            self.out += held


class PortWrapper:
    """A port in front of another: what it does not change, it forwards (pyserial's
    ``timeout``, ``in_waiting``, ``read``, ``write``, ``flush``, ``close``)."""

    def __init__(self, port: SerialLike) -> None:
        self.port = port

    @property
    def timeout(self) -> float | None:
        """Read timeout of the wrapped port [s] (None: block)."""
        return self.port.timeout

    @timeout.setter
    def timeout(self, value: float | None) -> None:
        self.port.timeout = value

    @property
    def in_waiting(self) -> int:
        """Bytes received and not yet read."""
        return self.port.in_waiting

    def read(self, size: int = 1) -> bytes:
        """Return up to ``size`` received bytes (fewer, or none, when the timeout passes)."""
        return self.port.read(size)

    def write(self, data: bytes) -> int:
        """Send ``data``; return the number of bytes taken."""
        return self.port.write(data)

    def flush(self) -> None:
        """Wait until what was written has been sent."""
        self.port.flush()

    def close(self) -> None:
        """Close the port."""
        self.port.close()


class FaultyPort(PortWrapper):
    """A port that damages the frames passing through it.

    Parameters
    ----------
    port : SerialLike
        The real port (or an in-process peer).
    out : FaultRates, optional
        Faults of the frames written (harness to firmware).
    inbound : FaultRates, optional
        Faults of the frames read (firmware to harness).
    seed : int
        Seed of the fault generator.

    Examples
    --------
    >>> import serial
    >>> loop = serial.serial_for_url("loop://", timeout=0, baudrate=1_000_000)
    >>> port = FaultyPort(loop, FaultRates(drop=1.0))
    >>> port.write(b"\\x01\\x00") and port.read(10)
    b''
    """

    def __init__(self, port: SerialLike, out: FaultRates | None = None,
                 inbound: FaultRates | None = None, seed: int = 0) -> None:
        self.port = port
        rng = np.random.default_rng(seed)
        self.events: list[FaultEvent] = []
        self._out = _Mangler("out", out or FaultRates(), rng, self.events)
        self._in = _Mangler("in", inbound or FaultRates(), rng, self.events)

    def counts(self) -> dict[str, int]:
        """Number of events per ``"<direction>.<kind>"``."""
        return dict(Counter(f"{e.direction}.{e.kind}" for e in self.events))

    def write(self, data: bytes) -> int:
        """Send ``data``; return the number of bytes taken."""
        now = time.perf_counter()
        self._out.feed(bytes(data), now)
        self._drain_out()
        return len(data)

    def _drain_out(self) -> None:
        self._out.release(time.perf_counter())
        if self._out.out:
            self.port.write(bytes(self._out.out))
            self._out.out.clear()

    def _pull(self) -> None:
        self._drain_out()  # delayed writes go out while the harness waits
        waiting = self.port.in_waiting
        if waiting:
            self._in.feed(self.port.read(waiting), time.perf_counter())
        else:
            self._in.release(time.perf_counter())

    @property
    def in_waiting(self) -> int:
        """Bytes received and not yet read."""
        self._pull()
        return len(self._in.out)

    def read(self, size: int = 1) -> bytes:
        """Return up to ``size`` received bytes (fewer, or none, when the timeout passes)."""
        self._pull()
        if not self._in.out:
            # block (up to the port's timeout) for more bytes, as pyserial would
            first = self.port.read(1)
            if first:
                more = self.port.in_waiting
                self._in.feed(first + (self.port.read(more) if more else b""),
                              time.perf_counter())
        data = bytes(self._in.out[:size])
        del self._in.out[:size]
        return data

    def flush(self) -> None:
        """Wait until what was written has been sent."""
        self._drain_out()
        self.port.flush()


def frame_type(frame: bytes) -> int | None:
    """The message type of one encoded frame (with or without its delimiter), None if it is
    not a valid frame: for :class:`CutPort`'s ``counts``, e.g. measurements only."""
    frames = FrameReader().feed(frame if frame.endswith(b"\x00") else frame + b"\x00")
    return int(frames[0].message.TYPE) if frames else None


class CutPort(PortWrapper):
    """A port that is cut after ``after_frames`` frames written (counted by ``counts``).

    Parameters
    ----------
    port : SerialLike
        The real port.
    after_frames : int or None
        Frames written before the cut (the ``after_frames``-th goes through, then nothing);
        None: only :meth:`cut` cuts.
    direction : {"both", "out", "in"}
        What the cut stops: writes, reads, or both (a pulled cable).
    counts : callable, optional
        Which written frames count (e.g. measurement frames only); default every frame.
    duration : float, optional
        The link comes back this long after the cut [s] (None: never).
    """

    def __init__(self, port: SerialLike, after_frames: int | None = None,
                 direction: Direction = "both",
                 counts: Callable[[bytes], bool] | None = None,
                 duration: float | None = None) -> None:
        if direction not in ("both", "out", "in"):
            raise ConfigError(f"direction must be 'both', 'out' or 'in', got {direction!r}")
        self.port = port
        self.after_frames = after_frames
        self.direction = direction
        self._counts = counts or (lambda frame: True)
        self.frames_written = 0
        self.duration = duration
        self.cut_at: float | None = None   # time.perf_counter() of the cut
        self._partial = bytearray()

    @property
    def is_cut(self) -> bool:
        """Whether the link is cut (now)."""
        if self.cut_at is None:
            return False
        return self.duration is None or time.perf_counter() < self.cut_at + self.duration

    def cut(self) -> None:
        """Cut the link now (once: a link that came back stays up)."""
        if self.cut_at is None:
            self.cut_at = time.perf_counter()

    def write(self, data: bytes) -> int:
        """Send ``data``; return the number of bytes taken."""
        data = bytes(data)
        if self.is_cut and self.direction != "in":
            return len(data)
        start = 0
        while start < len(data):  # pass whole frames until the cut
            end = data.find(b"\x00", start)
            piece = data[start:] if end < 0 else data[start:end + 1]
            if not (self.is_cut and self.direction != "in"):
                self.port.write(piece)
            if end < 0:
                self._partial += piece
                break
            frame = bytes(self._partial) + piece
            self._partial.clear()
            if self._counts(frame):
                self.frames_written += 1
                if self.after_frames is not None and self.frames_written >= self.after_frames:
                    self.cut()
            start = end + 1
        return len(data)

    @property
    def in_waiting(self) -> int:
        """Bytes received and not yet read."""
        if self.is_cut and self.direction != "out":
            self.port.read(self.port.in_waiting)  # what arrives is lost on the cut cable
            return 0
        return self.port.in_waiting

    def read(self, size: int = 1) -> bytes:
        """Return up to ``size`` received bytes (fewer, or none, when the timeout passes)."""
        if self.is_cut and self.direction != "out":
            timeout = self.port.timeout
            if timeout:
                time.sleep(timeout)  # a read blocks until its timeout, as on a dead line
            return b""
        return self.port.read(size)



class ReplayPort(PortWrapper):
    """A port that replays frames: after each counted frame written from the ``start``-th
    on, one recorded frame goes out too, ``count`` times in all.

    What is replayed is either this link's own frame ``lag`` counted frames back (an old
    frame of the same session, e.g. a measurement the board has already answered) or the
    next of ``frames`` (frames recorded elsewhere, e.g. from an earlier session, whose
    sequence numbers may be ahead of this one's).

    Parameters
    ----------
    port : SerialLike
        The real port.
    start : int
        The counted frame after which the first replay goes out (1 = after the first).
    count : int
        Frames replayed in all.
    lag : int
        How many counted frames back the replayed frame of this link is (used without
        ``frames``).
    frames : sequence of bytes, optional
        Encoded frames to replay instead, in order.
    counts : callable, optional
        Which written frames count (and are recorded); default every frame.
    """

    def __init__(self, port: SerialLike, start: int, count: int, lag: int = 1,
                 frames: "list[bytes] | None" = None,
                 counts: Callable[[bytes], bool] | None = None) -> None:
        if start < 1 or count < 0 or lag < 1:
            raise ConfigError(f"ReplayPort needs start >= 1, count >= 0, lag >= 1, got "
                              f"{start!r}, {count!r}, {lag!r}")
        self.port, self.start, self.count, self.lag = port, start, count, lag
        self._source = None if frames is None else list(frames)
        self._counts = counts or (lambda frame: True)
        #: Every counted frame written (encoded, with its delimiter).
        self.recorded: list[bytes] = []
        #: The frames replayed, in order.
        self.replayed: list[bytes] = []
        self._partial = bytearray()

    def write(self, data: bytes) -> int:
        """Send ``data`` (and the replays it is due); return the number of bytes taken."""
        data = bytes(data)
        self.port.write(data)
        self._partial += data
        while (end := self._partial.find(b"\x00")) >= 0:
            frame = bytes(self._partial[:end + 1])
            del self._partial[:end + 1]
            if frame != b"\x00" and self._counts(frame):
                self.recorded.append(frame)
                self._replay()
        return len(data)

    def _replay(self) -> None:
        if len(self.recorded) < self.start or len(self.replayed) >= self.count:
            return
        if self._source is not None:
            if len(self.replayed) >= len(self._source):
                return
            frame = self._source[len(self.replayed)]
        elif len(self.recorded) > self.lag:
            frame = self.recorded[-1 - self.lag]
        else:
            return
        self.replayed.append(frame)
        self.port.write(frame)

