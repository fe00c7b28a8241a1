"""A board in the harness's own process: the protocol's board side over a library controller.

:class:`PeerPort` is a port (the :class:`~crane_servo.links.serial.transport.SerialLike`
subset) whose other end is a board written in Python: what the harness writes is parsed with
the protocol's :class:`~crane_servo.links.serial.protocol.FrameReader` and answered at once
(Hello, Reset and StartMove with an Ack, Measurement with a Command, TelemetryRequest with a
Telemetry), following ``docs/serial_protocol.md``: counts are converted as the board does
(:class:`~crane_servo.links.serial.session.CountCodec`), and only a frame with a new sequence
number is acted on, as the firmware does (:mod:`.seq_order`): a repeat of the newest frame
gets its stored answer again, an older one an answer with status ``STATUS_STALE`` (a Command
at 0 V that is not a step, an Ack of a Reset or move not done). It tests the harness without
firmware, and is the ``--firmware python`` target of ``crane-servo hil``.

It has no clock, so no link watchdog: a cut link is the firmware's test.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...controller.binding import LibraryController
from ...types.config import ControllerConfig, HoistZone
from ...errors import LibraryError
from ...sim.encoders import Encoders
from ...types.config_hash import config_hash
from .protocol import (ACK_BAD_ARGUMENT, PROTOCOL_VERSION, STATUS_STALE, TELEMETRY_REQUESTED,
                       Ack, Command, FrameReader, HelloReply, HelloRequest, Measurement,
                       Message, Reset, Scalar, StartMove, Telemetry, TelemetryRequest,
                       encode_frame)
from .seq_order import SeqOrder, Verdict
from .session import CountCodec

__all__ = ["PeerPort"]

_SCALARS = {"double": Scalar.DOUBLE, "float": Scalar.FLOAT, "fixed": Scalar.FIXED}


class PeerPort:
    """A port whose far end is :class:`LibraryController` behind the board's protocol.

    Parameters
    ----------
    config : ControllerConfig
        The board's configuration (its hash goes in the HelloReply).
    scalar : {"double", "float", "fixed"}
        The library scalar the board runs.
    resolution : sequence of float
        Metres / radians per count the board converts with (float32 on the wire).
    timeout : float
        ``read`` timeout, as pyserial's (only used when nothing is buffered).
    """

    def __init__(self, config: ControllerConfig, scalar: str, resolution: Any,
                 timeout: float = 0.0) -> None:
        self.timeout = timeout
        self.controller = LibraryController(config, scalar)  # type: ignore[arg-type]
        self.config = config
        self.scalar = scalar
        res32 = tuple(float(np.float32(r)) for r in np.asarray(resolution, dtype=float))
        self.resolution: tuple[float, float, float] = res32  # type: ignore[assignment]
        # float boards multiply by the float32 resolution, fixed ones by the double one
        self._codec = CountCodec(Encoders(resolution), res32, scalar)
        self._reader = FrameReader()
        self._out = bytearray()
        self._seq = 0
        self._order = SeqOrder()
        self._last: tuple[type, bytes] | None = None  # the newest frame's type, its answer
        #: Controller steps in all.
        self.steps = 0
        self._steps_at_reset = 0
        #: Measurements answered again (a repeat of the newest), and older ones (not stepped).
        self.duplicates = 0
        self.stale = 0
        self.closed = False

    # ------------------------------------------------------------------ port
    @property
    def in_waiting(self) -> int:
        """Bytes received and not yet read."""
        return len(self._out)

    def read(self, size: int = 1) -> bytes:
        """Return up to ``size`` received bytes (fewer, or none, when the timeout passes)."""
        data = bytes(self._out[:size])
        del self._out[:size]
        return data

    def write(self, data: bytes) -> int:
        """Send ``data``; return the number of bytes taken."""
        for frame in self._reader.feed(bytes(data)):
            self._handle(frame.seq, frame.message)
        return len(data)

    def flush(self) -> None:
        """Nothing is buffered on the way out."""

    def close(self) -> None:
        """Close the port."""
        self.closed = True

    # ------------------------------------------------------------------ board
    def _send(self, message: Message) -> bytes:
        data = encode_frame(message, self._seq)
        self._seq = (self._seq + 1) & 0xFFFF
        self._out += data
        return data

    def _ack(self, msg: Message, seq: int, status: int) -> None:
        faults = int(self.controller.signals()["faults"]) if status else 0
        self._send(Ack(int(msg.TYPE), status, seq, faults))

    def _handle(self, seq: int, msg: Message) -> None:
        if isinstance(msg, HelloRequest):
            self._order.restart()  # a (new) host: its numbering starts here
            self._send(HelloReply(PROTOCOL_VERSION, int(_SCALARS[self.scalar]), 0,
                                  int(round(self.config.ts * 1e6)), 0,
                                  config_hash(self.config), self.resolution, "python-peer"))
            return
        verdict = self._order.take(seq)
        if verdict is Verdict.REPEAT and self._last is not None and self._last[0] is type(msg):
            self.duplicates += isinstance(msg, Measurement)
            self._out += self._last[1]  # a retransmission: the same answer, nothing done again
            return
        if verdict is not Verdict.NEW:
            self._stale(seq, msg)
            return
        start = len(self._out)
        self._act(seq, msg)
        self._last = (type(msg), bytes(self._out[start:]))

    def _stale(self, seq: int, msg: Message) -> None:
        """An older frame: answered with ``STATUS_STALE``, not acted on."""
        faults = int(self.controller.signals()["faults"])
        if isinstance(msg, Measurement):
            self.stale += 1
            self._send(Command((0.0, 0.0), faults, 0, 0, seq, STATUS_STALE, 0))
        elif isinstance(msg, (Reset, StartMove)):
            self._send(Ack(int(msg.TYPE), STATUS_STALE, seq, faults))
        elif isinstance(msg, TelemetryRequest):
            self._telemetry()

    def _act(self, seq: int, msg: Message) -> None:
        if isinstance(msg, Reset):
            if msg.pacing not in (0, 1):
                self._ack(msg, seq, ACK_BAD_ARGUMENT)
                return
            self.controller.reset(msg.x0, msg.l0)
            self._codec.reset(msg.x0, msg.l0)
            self._steps_at_reset = self.steps  # Telemetry: steps since the last Reset
            self._ack(msg, seq, 0)
        elif isinstance(msg, StartMove):
            try:
                self.controller.start_move(msg.x_target, msg.l_target, HoistZone(msg.hoist_zone))
            except (LibraryError, ValueError) as exc:
                self._ack(msg, seq, int(getattr(exc, "status", ACK_BAD_ARGUMENT)))
                return
            self._ack(msg, seq, 0)
        elif isinstance(msg, Measurement):
            y = self._codec.board_y(msg.counts)
            u, status = self.controller.step_voltages(*y)
            s = self.controller.signals()
            self.steps += 1
            self._send(Command((float(u[0]), float(u[1])), int(s["faults"]), 0,
                               int(s["flags"]), seq, int(status), int(s["phase"])))
        elif isinstance(msg, TelemetryRequest):
            self._telemetry()

    def _telemetry(self) -> None:
        st = self._reader.stats
        # duplicates: measurements answered without a step (repeats and older ones)
        self._send(Telemetry(TELEMETRY_REQUESTED, 0, st.frames_ok, st.crc_errors,
                             st.cobs_errors, st.oversize, st.malformed, 0,
                             self.duplicates + self.stale, 0,
                             self.steps - self._steps_at_reset, 0))
