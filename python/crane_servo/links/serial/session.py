"""A controller on the other end of a serial link: :class:`SerialController`.

It has the shape :func:`crane_servo.experiments.closed_loop.run_loop` needs (``reset``,
``start_move``, ``step``, ``step_voltages``), so the same loop, plant and trace code run a
hardware-in-the-loop run and an in-process one. Each step sends the plant's encoder counts
(relative to the reset position, as ``docs/serial_protocol.md`` "Measurement" says) and
returns the voltages of the board's Command. The trace gets what the link carries (voltages,
faults, flags, phase, and the measurement as the board converts it, :class:`CountCodec`);
the controller's internal signals, which stay on the board, are NaN.

Every wait is bounded: a Reset / StartMove is answered by an Ack, a Measurement by the
Command echoing its sequence number, within the pacing's timeout; a lost frame is sent
again (the same bytes, the same sequence number: the board answers a repeat with the
command it already computed, so a retransmission does not step twice) up to the pacing's
retries, then the run ends with a :class:`~crane_servo.errors.TransportError` of one line.

Stale, repeated and out-of-order frames are counted (:class:`LinkStats`); the run ends with a
one-line :class:`~crane_servo.errors.TransportError` when they changed what the board's
controller saw: the board answered this sample's measurement as stale (it had taken a newer
frame), or stepped on a measurement this run did not send, or (:meth:`SerialController.
verify_steps`) stepped more often than there were samples. :meth:`SerialController.stop`
sends the stop frame (a Reset: 0 V at once) and awaits its Ack.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ...types.config import ControllerConfig, HoistZone, Status
from ...controller.twin import SIGNAL_NAMES
from ...errors import ConfigError, TransportError
from ...sim.encoders import Encoders
from ...types.config_hash import config_hash
from .pacing import LatencyStats, Lockstep, Pacing, RealTime
from .seq_order import seq_newer
from .protocol import (ACK_LINK_FAULT, FAULT_LINK_WATCHDOG, PROTOCOL_VERSION, STATUS_STALE,
                       Ack, Command, Frame, HelloReply, HelloRequest, Measurement, Message,
                       Reset, Scalar, StartMove, Telemetry, TelemetryRequest, TELEMETRY_FAULT)
from .protocol import Pacing as WirePacing
from .transport import FrameStream

__all__ = ["CountCodec", "LinkStats", "SerialController", "StaleFrameError", "SCALAR_NAMES",
           "fixed_edge_bits"]

#: ``HelloReply.scalar`` -> the library's scalar name.
SCALAR_NAMES = {Scalar.DOUBLE: "double", Scalar.FLOAT: "float", Scalar.FIXED: "fixed"}

#: Signals a Command carries (the rest of the trace's signal columns are NaN).
_CARRIED = ("faults", "flags", "phase", "u_x", "u_l", "y_x", "y_l", "y_theta")


class StaleFrameError(TransportError):
    """Stale, replayed or foreign frames changed what the board's controller saw."""


class CountCodec:
    """Positions to the counts a Measurement carries, and counts to what the board sees.

    The plant's measurement ``y`` is ``zero + counts * resolution`` (its
    :class:`~crane_servo.sim.encoders.Encoders`); the frame carries ``counts - counts at the
    reset position`` (theta: relative to theta = 0). The board turns them back into metres
    as ``x0 + rel * resolution`` in its own arithmetic (``firmware_sim/app/hil_session.cpp``);
    :meth:`board_y` does the same: a float image multiplies and adds in float32 with the
    float32 resolution; a fixed-point image rounds ``rel * resolution`` (double) and ``x0``
    (float32) each to the position format and adds them (the angle: to its format); a double
    board computes in double. So an in-process run is fed exactly what the board's
    controller is fed.

    Parameters
    ----------
    encoders : Encoders
        The plant's encoders.
    board_resolution : sequence of float, optional
        The board's resolution (the HelloReply's, float32 values); default the plant's.
    scalar : str
        The board's scalar (``"float"`` converts in float32).
    """

    def __init__(self, encoders: Encoders, board_resolution: Any = None,
                 scalar: str = "float") -> None:
        self.encoders = encoders
        self.scalar = scalar
        res = encoders.resolution if board_resolution is None else board_resolution
        self.board_resolution = np.asarray(res, dtype=float).reshape(3)
        # the fixed-point board multiplies with its own double resolution: the plant's
        self._res_d = np.asarray(encoders.resolution, dtype=float)
        self._bits = fixed_edge_bits() if scalar == "fixed" else (0, 0)
        self.origin = np.zeros(3, dtype=np.int64)
        self.x0 = self.l0 = 0.0

    def reset(self, x0: float, l0: float) -> None:
        """Take ``(x0, l0)`` (and theta = 0) as the reset position the counts are relative to.
        ``x0`` and ``l0`` are rounded to float32, as the Reset frame carries them."""
        self.x0, self.l0 = float(np.float32(x0)), float(np.float32(l0))
        # the counts of the reset position itself (no noise: the board's zero is exact)
        self.origin = np.round((np.array([x0, l0, 0.0]) - self.encoders.zero)
                               / self.encoders.resolution).astype(np.int64)

    def counts(self, y: Any) -> tuple[int, int, int]:
        """The relative counts of a plant measurement ``y = [y_x, y_l, y_theta]``.

        Raises
        ------
        ConfigError
            If ``y`` is not on the encoders' grid (not a measurement of these encoders).
        """
        y = np.asarray(y, dtype=float).reshape(3)
        enc = self.encoders
        raw = np.round((y - enc.zero) / enc.resolution)
        if not np.all(np.isfinite(raw)) or not np.array_equal(enc.to_si(raw.astype(np.int64)), y):
            raise ConfigError(f"measurement {y.tolist()} is not a reading of the plant's "
                              f"encoders (resolution {enc.resolution.tolist()})")
        rel = raw.astype(np.int64) - self.origin
        return (int(rel[0]), int(rel[1]), int(rel[2]))

    def board_y(self, rel: tuple[int, int, int]) -> tuple[float, float, float]:
        """``[y_x, y_l, y_theta]`` as the board computes them from relative counts."""
        if self.scalar == "float":
            f = np.float32
            r = self.board_resolution.astype(np.float32)
            return (float(f(self.x0) + f(rel[0]) * r[0]), float(f(self.l0) + f(rel[1]) * r[1]),
                    float(f(rel[2]) * r[2]))
        if self.scalar == "fixed":
            pos, ang = self._bits
            r = self._res_d
            return (_round_fixed(rel[0] * r[0], pos) + _round_fixed(self.x0, pos),
                    _round_fixed(rel[1] * r[1], pos) + _round_fixed(self.l0, pos),
                    _round_fixed(rel[2] * r[2], ang))
        r = self.board_resolution
        return (self.x0 + rel[0] * r[0], self.l0 + rel[1] * r[1], rel[2] * r[2])


def _round_fixed(value: float, frac_bits: int) -> float:
    """``Fixed<frac_bits>(value)`` as a double: nearest, ties away from zero."""
    scaled = value * 2.0 ** frac_bits
    return math.copysign(math.floor(abs(scaled) + 0.5), scaled) / 2.0 ** frac_bits


def fixed_edge_bits() -> tuple[int, int]:
    """Fraction bits of the fixed-point controller's position and angle formats, read from
    ``include/crane_servo/fixed_formats_paper.hpp`` (the formats the images are built with)."""
    from ...controller.binding import header_path

    path = header_path().parent / "fixed_formats_paper.hpp"
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read the fixed-point formats {path}: {exc}") from None
    found = dict(re.findall(r"k(Position|Angle)\s*=\s*(\d+)", text))
    if set(found) != {"Position", "Angle"}:
        raise ConfigError(f"{path} has no kPosition / kAngle format")
    return int(found["Position"]), int(found["Angle"])


@dataclass
class LinkStats:
    """What the harness counted on the link (JSON-ready with :meth:`as_dict`)."""

    frames_sent: int = 0
    frames_received: int = 0
    bytes_sent: int = 0
    bytes_received: int = 0
    crc_errors: int = 0
    cobs_errors: int = 0
    malformed: int = 0
    oversize: int = 0
    bad_version: int = 0
    resyncs: int = 0
    #: Board frames numbered ahead of the newest one + 1 (frames lost on the way back).
    seq_gaps: int = 0
    #: Board frames with the newest one's number again (a duplicate, a repeated answer).
    repeated_replies: int = 0
    #: Board frames older than the newest one (reordered or delayed on the way back).
    out_of_order: int = 0
    retransmits: int = 0
    #: Commands for an earlier measurement (answers to a retransmission that came late).
    stale_replies: int = 0
    #: Of those, the board's answers ``STATUS_STALE``: a measurement it got after a newer
    #: one (delayed, duplicated or replayed on the way out), answered without a step.
    stale_answers: int = 0
    deadline_misses: int = 0
    late_sends: int = 0
    fault_reports: int = 0
    #: Idle delimiters sent while waiting (``kick``).
    kicks: int = 0
    latency: LatencyStats = field(default_factory=LatencyStats)
    #: The board's link counters (its last Telemetry), if asked.
    board: dict[str, int] | None = None

    def as_dict(self) -> dict[str, Any]:
        """The counts and the latency figures (microseconds)."""
        out = {k: v for k, v in self.__dict__.items() if k not in ("latency", "board")}
        out["latency"] = self.latency.as_dict()
        out["board"] = self.board
        return out


class SerialController:
    """The controller on a board behind a frame link.

    Parameters
    ----------
    stream : FrameStream
        The link (over a port from :func:`~crane_servo.links.serial.transport.open_port`, or a
        test transport).
    encoders : Encoders
        The plant's encoders (what a measurement's counts are).
    pacing : Lockstep or RealTime
        How the run is paced (default :class:`Lockstep`).
    expect_config : ControllerConfig, optional
        The configuration the board must run: its hash is checked against the HelloReply's.
    hello_timeout : float
        How long the hello is awaited (a board still booting) [s].
    kick : float, optional
        While a reply is awaited, send an idle ``0x00`` (an empty frame, which the protocol
        lets a sender send at any time) every ``kick`` seconds. QEMU's UART takes a byte per
        main-loop turn and its main loop waits for socket traffic: the idle bytes bring the
        round trip from ~50 ms to about a millisecond.
    mismatch_hint : str
        What the refusal of a board with another configuration tells the user to do.

    Raises
    ------
    TransportError
        If the board does not answer the hello.
    ConfigError
        If it speaks another protocol version or runs another configuration.
    """

    def __init__(self, stream: FrameStream, encoders: Encoders, pacing: Pacing | None = None,
                 expect_config: ControllerConfig | None = None,
                 hello_timeout: float = 5.0, kick: float | None = None,
                 mismatch_hint: str = "rebuild the firmware with these gains") -> None:
        self.stream = stream
        self.kick = kick
        self.pacing: Pacing = pacing or Lockstep()
        self.stats = LinkStats()
        self._seq = 0
        self._last_rx_seq: int | None = None
        self._stepping = False  # after the first Reset: a Command must answer our measurement
        self.k = 0
        #: Unasked Telemetry (a fault latched on the board): (sample, time received, message).
        self.fault_reports: list[tuple[int, float, Telemetry]] = []
        #: :func:`time.perf_counter` time each measurement first went out, by sample.
        self.sent_times: list[float] = []
        #: Per answered step: (k, time sent, time answered, Command) for the real-time check.
        self.commands: list[tuple[int, float, float, Command]] = []
        self.hello = self._hello(hello_timeout)
        self.scalar = SCALAR_NAMES.get(Scalar(self.hello.scalar), "double") \
            if self.hello.scalar in set(Scalar) else "double"
        if expect_config is not None and self.hello.config_hash != config_hash(expect_config):
            raise ConfigError(
                f"the board runs another configuration: hash 0x{self.hello.config_hash:016x}, "
                f"expected 0x{config_hash(expect_config):016x}: {mismatch_hint}")
        self.codec = CountCodec(encoders, self.hello.resolution, self.scalar)
        self._u = np.zeros(2)
        self._cmd: Command | None = None
        self.last_status = Status.OK
        self._last_y = (math.nan, math.nan, math.nan)

    # ------------------------------------------------------------------ link
    def _next_seq(self) -> int:
        seq = self._seq
        self._seq = (self._seq + 1) & 0xFFFF
        return seq

    def _await(self, want: Callable[[Frame], bool], deadline: float) -> Frame | None:
        while True:
            if self.kick is None:
                frame = self.stream.receive(deadline)
            else:  # an idle delimiter every `kick` s while waiting (an empty frame: ignored)
                frame = None
                while frame is None and time.perf_counter() < deadline:
                    frame = self.stream.receive(min(deadline, time.perf_counter() + self.kick))
                    if frame is None:
                        self.stream.write_idle()
                        self.stats.kicks += 1
            if frame is None:
                return None
            self._count_rx(frame)
            if want(frame):
                return frame
            msg = frame.message
            if isinstance(msg, Command):
                self._unasked_command(msg)
            elif isinstance(msg, Telemetry) and msg.reason == TELEMETRY_FAULT:
                self.stats.fault_reports += 1
                self.fault_reports.append((self.k, time.perf_counter(), msg))

    def _unasked_command(self, cmd: Command) -> None:
        """A Command that is not the one awaited: a late or stale answer, or one for a
        measurement this run never sent (the board stepped on a replayed or foreign frame)."""
        sent = (self._seq - 1) & 0xFFFF
        if self._stepping and seq_newer(cmd.echo_seq, sent):
            raise StaleFrameError(
                f"the board stepped on a measurement this run did not send (seq "
                f"{cmd.echo_seq}, newest sent {sent}, sample {max(self.k - 1, 0)}): replayed or "
                f"foreign frames reached its controller")
        self.stats.stale_replies += 1
        self.stats.stale_answers += cmd.status == STATUS_STALE

    def _count_rx(self, frame: Frame) -> None:
        self.stats.frames_received += 1
        newest = self._last_rx_seq
        if newest is None or seq_newer(frame.seq, newest):
            if newest is not None and frame.seq != (newest + 1) & 0xFFFF:
                self.stats.seq_gaps += 1
            self._last_rx_seq = frame.seq
        elif frame.seq == newest:
            self.stats.repeated_replies += 1
        else:
            self.stats.out_of_order += 1

    def _request(self, message: Message, want: Callable[[Frame], bool], what: str,
                 timeout: float, retries: int) -> Frame:
        data = self.stream.send(message, self._next_seq())
        for attempt in range(retries + 1):
            if attempt:
                self.stats.retransmits += 1
                self.stream.write(data)
            reply = self._await(want, time.perf_counter() + timeout)
            if reply is not None:
                return reply
        raise TransportError(f"no answer to {what} after {retries + 1} tries of "
                             f"{timeout * 1e3:.0f} ms (sample {self.k}): link lost")

    def _hello(self, timeout: float) -> HelloReply:
        self.stream.discard_input()
        tries = max(1, int(timeout / 0.1))
        frame = self._request(HelloRequest(), lambda f: isinstance(f.message, HelloReply),
                              "hello", 0.1, tries - 1)
        hello = frame.message
        assert isinstance(hello, HelloReply)
        if hello.protocol_version != PROTOCOL_VERSION:
            raise ConfigError(f"the board speaks protocol version {hello.protocol_version}, "
                              f"the harness {PROTOCOL_VERSION}")
        return hello

    def _acked(self, message: Message, what: str) -> Ack:
        seq = self._seq
        frame = self._request(
            message, lambda f: isinstance(f.message, Ack) and f.message.acked_seq == seq
            and f.message.acked_type == message.TYPE, what, self.pacing.timeout,
            self.pacing.retries)
        assert isinstance(frame.message, Ack)
        return frame.message

    def telemetry(self) -> Telemetry:
        """Ask the board for its counters (also stored in ``stats.board``)."""
        frame = self._request(TelemetryRequest(),
                              lambda f: isinstance(f.message, Telemetry)
                              and f.message.reason != TELEMETRY_FAULT,
                              "telemetry request", 0.2, 5)
        msg = frame.message
        assert isinstance(msg, Telemetry)
        self.stats.board = {k: int(v) for k, v in msg.__dict__.items()}
        return msg

    def verify_steps(self, samples: int) -> None:
        """Check the board's step count (its last Telemetry) against the samples answered.

        Raises
        ------
        StaleFrameError
            If the board stepped more often than there were samples since the Reset: its
            controller ran on measurements that were not this run's samples.
        """
        board = self.stats.board
        if board is not None and board["steps"] > samples:
            raise StaleFrameError(
                f"the board stepped {board['steps']} times for {samples} samples: stale, "
                f"replayed or foreign measurements reached its controller")

    def stop(self) -> str:
        """Send the stop frame, a Reset at the run's reset position (the board applies 0 V at
        once and steps no more until a measurement comes), and await its Ack. A board that
        took a frame numbered ahead of ours (a replay) answers it as stale: then a Hello
        restarts its numbering and the Reset goes again.

        Returns
        -------
        str
            ``"confirmed"``, or ``"not confirmed: <why>"``.
        """
        self._stepping = False  # late Commands of the run are no reason to fail the stop
        pacing = WirePacing.REAL_TIME if self.pacing.realtime else WirePacing.LOCKSTEP
        stop = Reset(self.codec.x0, self.codec.l0, self.pacing.watchdog_us, int(pacing))
        try:
            ack = self._acked(stop, "the stop frame (reset)")
            if ack.status == STATUS_STALE:
                self.stream.send(HelloRequest(), self._next_seq())
                ack = self._acked(stop, "the stop frame (reset)")
        except TransportError as exc:
            return f"not confirmed: {exc}"
        return "confirmed" if ack.status == 0 else \
            f"not confirmed: the board answered status 0x{ack.status:02x}"

    def close(self) -> None:
        """Update the byte counts and close the link."""
        self.sync_stats()
        self.stream.close()

    def sync_stats(self) -> LinkStats:
        """Copy the transport's and the frame reader's counters into :attr:`stats`."""
        c, r, s = self.stream.counters, self.stream.reader.stats, self.stats
        s.frames_sent, s.bytes_sent, s.bytes_received = c.frames_out, c.bytes_out, c.bytes_in
        s.crc_errors, s.cobs_errors, s.malformed = r.crc_errors, r.cobs_errors, r.malformed
        s.oversize, s.bad_version, s.resyncs = r.oversize, r.bad_version, r.resyncs
        s.deadline_misses = self.pacing.deadline_misses
        s.late_sends = self.pacing.late_sends
        return s

    # ------------------------------------------------------------------ Controller
    def reset(self, x0: float, l0: float) -> None:
        """Reset the board's controller at ``(x0, l0)``, set the pacing, clear faults.

        Raises
        ------
        TransportError
            If the board does not acknowledge.
        ConfigError
            If it refuses (e.g. real-time pacing on a board without it).
        """
        pacing = WirePacing.REAL_TIME if self.pacing.realtime else WirePacing.LOCKSTEP
        ack = self._acked(Reset(float(x0), float(l0), self.pacing.watchdog_us, int(pacing)),
                          "reset")
        if ack.status != 0:
            raise ConfigError(f"the board refused the reset: status 0x{ack.status:02x}")
        self.codec.reset(x0, l0)
        self._stepping = True
        self.k = 0
        self.sent_times.clear()
        self._u = np.zeros(2)
        self._cmd = None
        self.last_status = Status.OK
        self.pacing.start()

    def start_move(self, x_target: float, l_target: float,
                   zone: HoistZone = HoistZone.ACCELERATING) -> None:
        """Start a trip on the board.

        Raises
        ------
        ConfigError
            If the board refuses the move (its status in the message).
        """
        ack = self._acked(StartMove(float(x_target), float(l_target), int(zone)), "start move")
        if ack.status == ACK_LINK_FAULT:
            raise TransportError(f"the board refused the move: link fault latched "
                                 f"(faults 0x{ack.faults:x}) at sample {self.k}")
        if ack.status != 0:
            raise ConfigError(f"the board refused the move to ({x_target}, {l_target}): "
                              f"status 0x{ack.status:02x}, faults 0x{ack.faults:x}")

    def step_voltages(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, Status]:
        """Send one measurement, return the board's ``(u, status)``.

        Lockstep: the command is awaited (retransmitting) or the link is given up. Real
        time: the measurement goes out at its slot; a command that misses its deadline
        leaves the previous voltages on the plant (a deadline miss is counted).

        Raises
        ------
        TransportError
            If no command comes within the pacing's retries (lockstep), or the link fails.
        StaleFrameError
            If the board answered this measurement as stale, or stepped on one this run did
            not send.
        """
        cmd0 = self._cmd
        if cmd0 is not None and cmd0.faults & FAULT_LINK_WATCHDOG:
            raise TransportError(
                f"link watchdog tripped on the board at sample {self.k - 1}: it applied 0 V "
                f"and latched fault 0x{cmd0.faults:x} (no valid measurement in time)")
        rel = self.codec.counts((y_x, y_l, y_theta))
        self._last_y = self.codec.board_y(rel)
        seq = self._next_seq()
        k = self.k
        self.k += 1
        pacing = self.pacing
        sent = pacing.wait_slot(k)
        data = self.stream.send(Measurement(rel), seq)
        self.sent_times.append(sent)

        def want(f: Frame) -> bool:
            return isinstance(f.message, Command) and f.message.echo_seq == seq

        for attempt in range(pacing.retries + 1):
            if attempt:
                self.stats.retransmits += 1
                self.stream.write(data)
            reply = self._await(want, pacing.reply_deadline(k, sent if not attempt
                                                            else time.perf_counter()))
            if reply is not None:
                break
            if isinstance(pacing, RealTime) and time.perf_counter() >= pacing.slot(k + 1):
                break
        else:
            reply = None
        if reply is None:
            if pacing.realtime:
                pacing.deadline_misses += 1
                return self._u.copy(), self.last_status
            raise TransportError(f"link lost at sample {k}: no command for measurement "
                                 f"{seq} after {pacing.retries + 1} tries of "
                                 f"{pacing.timeout * 1e3:.0f} ms")
        received = time.perf_counter()
        cmd = reply.message
        assert isinstance(cmd, Command)
        if cmd.status == STATUS_STALE:
            raise StaleFrameError(
                f"the board answered measurement {seq} (sample {k}) as stale: it had taken a "
                f"newer frame, replayed or from another host, and its controller no longer "
                f"follows this run")
        pacing.answered(k, received)
        self.stats.latency.add(received - sent)
        self.commands.append((k, sent, received, cmd))
        self._cmd = cmd
        self._u = np.array([float(cmd.u[0]), float(cmd.u[1])])
        self.last_status = Status(cmd.status) if cmd.status in set(Status) else Status.FAULT
        return self._u.copy(), self.last_status

    def step(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, dict[str, Any]]:
        """:meth:`step_voltages`, and the trace's signals: what the link carries, NaN else."""
        u, _ = self.step_voltages(y_x, y_l, y_theta)
        signals: dict[str, Any] = dict.fromkeys(SIGNAL_NAMES, math.nan)
        cmd = self._cmd
        signals.update(faults=cmd.faults if cmd else 0, flags=cmd.flags if cmd else 0,
                       phase=cmd.phase if cmd else math.nan, u_x=float(u[0]), u_l=float(u[1]))
        signals.update(zip(("y_x", "y_l", "y_theta"), self._last_y))
        return u, signals
