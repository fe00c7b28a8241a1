"""A simulated RT-DAC/USB2 board with the nonlinear crane behind it.

:class:`SimBoard` holds a :class:`~crane_servo.sim.plant.CranePlant` and answers as the real
board would: a read request gets the read frame (logic version, application name,
configuration counts, the PWM and digital I/O registers as last written, the encoder counters
of the plant's positions through the profile: ``sign * (count - count at reset)`` as unsigned
32-bit values that wrap, the digital inputs); a write frame sets the encoder reset bits (held
at 1: counter at zero) and the motor voltages from the PWM widths and direction bits through
the profile (so with 12-bit quantisation). Pacing: *lockstep* advances the plant one ``ts``
per write (deterministic, as fast as the link; a write that holds an encoder reset of the
profile's axes is the PC's setup and does not advance it); *real time* advances it every
``ts`` on the wall clock (a thread) with the last voltages written.

The encoders are the plant's sensor model (noise, quantiser and zero of its
:class:`~crane_servo.sim.options.PlantOptions`) at the profile's metres per count, read once
per plant step, so a repeated read returns the same counts.

Fault modes for tests (:class:`BoardFaults`): dropped replies, late replies, a stuck encoder,
an active limit switch. Every write frame received can be kept (``record``): the tests check
the last one. A host-loss timeout (``host_timeout``, off by default: whether the real board
has one is not known) models a watchdog: no write frame for that long, and the PWM widths go
to 0, as a host killed mid-run (SIGKILL, power loss) leaves them.

The board reports what a board with logic 0103 reports (:data:`DEFAULT_CONFIG_COUNTS`: 8 PWM,
8 encoders with index, no plain encoders).

:class:`UdpBoardServer` serves a board over UDP (``crane-servo rtdac-sim``), on 127.0.0.1
unless told otherwise: datagrams are ``seq (u16 LE) + the USB bytes``; a write is applied once
per ``seq`` and acknowledged with ``seq`` alone. It serves one client per session: the one
named, or the first peer that sends a well-formed request; every other peer's datagrams are
counted and dropped unanswered. A session ends when its client has been silent for
``session_idle`` seconds (the next run is a new client).
"""

from __future__ import annotations

import contextlib
import math
import select
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ...errors import ConfigError
from ...model.params import CraneParams, paper_crane, paper_trajectories
from ...sim.encoders import Encoders
from ...sim.options import PlantOptions
from ...sim.plant import CranePlant
from .backends import SEQ
from .codec import (FRAME_BYTES, LOGIC_0103_CONFIG, LOGIC_VERSION, N_ENCODERS, N_PWM,
                    READ_REQUEST, WRITE_HEADER, FrameError, WriteCommand, decode_write,
                    encode_read)
from .profile import AXES, Profile

__all__ = ["BoardFaults", "SimBoard", "UdpBoardServer", "DEFAULT_CONFIG_COUNTS", "paper_board"]

#: Configuration counts the simulated board reports (PWM, encoder, encoder-with-index, timer;
#: counter, timer-counter, generator, frequency meter; chrono): logic 0103's.
DEFAULT_CONFIG_COUNTS = tuple(LOGIC_0103_CONFIG)


@dataclass(frozen=True)
class BoardFaults:
    """Faults the simulated board shows; samples count the writes applied.

    Attributes
    ----------
    drop : frozenset of int
        Samples whose first read reply is not sent (the client asks again).
    late_from, late_count : int
        From sample ``late_from`` (-1: never), ``late_count`` read replies are delayed ...
    late_s : float
        ... by this long [s].
    stuck_channel, stuck_from : int
        Encoder ``stuck_channel`` keeps its count from sample ``stuck_from`` on (-1: never).
    switch_bit, switch_from : int
        Digital input ``switch_bit`` reads 1 from sample ``switch_from`` on (-1: never).
    """

    drop: frozenset[int] = frozenset()
    late_from: int = -1
    late_count: int = 0
    late_s: float = 0.0
    stuck_channel: int = 0
    stuck_from: int = -1
    switch_bit: int = 0
    switch_from: int = -1


class SimBoard:
    """The board (see the module docstring).

    Parameters
    ----------
    profile : Profile
        How the crane is wired (encoder channels and scales, PWM channels, sign encoding).
    plant : CranePlant
        The crane.
    ts : float
        Sample time [s].
    realtime : bool
        Advance the plant on the wall clock (:meth:`start_clock`) instead of per write.
    faults : BoardFaults
        Fault modes.
    application : str
        Application name reported (6 characters at most).
    config_counts : sequence of 9 int
        Configuration counts reported.
    record : bool
        Keep every write frame received (:attr:`writes`).
    host_timeout : float, optional
        Host-loss timeout [s]: with no write frame for this long the PWM widths go to 0
        (:meth:`watch_host`; None: no timeout).
    """

    def __init__(self, profile: Profile, plant: CranePlant, ts: float, *,
                 realtime: bool = False, faults: BoardFaults = BoardFaults(),
                 application: str = "CRANE", config_counts: Sequence[int] = DEFAULT_CONFIG_COUNTS,
                 record: bool = False, host_timeout: float | None = None) -> None:
        if not ts > 0:
            raise ConfigError(f"the board needs ts > 0, got {ts!r}")
        if host_timeout is not None and not host_timeout > 0:
            raise ConfigError(f"the host-loss timeout must be > 0 s, got {host_timeout!r}")
        self.host_timeout = host_timeout
        self.host_losses = 0  # times the timeout put the PWM at 0
        self._last_write_at: float | None = None
        self.profile, self.plant, self.ts = profile, plant, float(ts)
        self.realtime, self.faults = realtime, faults
        self.application = profile.application or application
        self.config_counts = tuple(config_counts)
        o = plant.options
        self.encoders = Encoders(profile.resolution(), o.encoder_zero, o.noise_std,
                                 o.quantization, o.seed)
        self._axis_of = {profile.encoders[a].channel: i for i, a in enumerate(AXES)}
        self._sign = [profile.encoders[a].sign for a in AXES]
        self._used_mask = sum(1 << ch for ch in self._axis_of)
        self.lock = threading.Lock()
        self.writes: list[bytes] | None = [] if record else None
        self.samples = 0            # writes applied (lockstep) or clock ticks (real time)
        self.reads = 0
        self._raw = self._read_raw()
        self._base = np.zeros(3, dtype=np.int64)
        # power-up counters: nonzero, so a PC that forgets the reset sees garbage
        self._counters = [0x7000_0000 + 0x1111 * ch for ch in range(N_ENCODERS)]
        self._reset_mask = 0
        self._stuck: int | None = None
        self._last = WriteCommand(pwm_mode12=(False,) * 8)
        self._u = (0.0, 0.0)
        self._applied_seq: int | None = None
        self._late_done = 0
        self._dropped: set[int] = set()
        self._clock: threading.Thread | None = None
        self._stop = threading.Event()
        self._t0: float | None = None
        self._tick = 1

    # -- the plant side -------------------------------------------------------------------
    def _read_raw(self) -> np.ndarray:
        s = self.plant.state
        return self.encoders.read([s[0], s[2], s[4]]).counts

    def _latch(self) -> None:
        """Counters from the plant's positions (after a plant step or a reset change)."""
        self._raw = self._read_raw()
        f = self.faults
        for ch, i in self._axis_of.items():
            if self._reset_mask >> ch & 1:
                self._base[i] = self._raw[i]
                self._counters[ch] = 0
            elif f.stuck_from >= 0 and ch == f.stuck_channel and self.samples >= f.stuck_from:
                continue  # stuck: keeps its count
            else:
                self._counters[ch] = (self._sign[i] * int(self._raw[i] - self._base[i])) \
                    & 0xFFFFFFFF

    def _advance(self) -> None:
        self.plant.step(np.array(self._u), self.ts)
        self.samples += 1
        self._latch()

    def start_clock(self) -> None:
        """Real time: advance the plant every ``ts`` on the wall clock (a thread)."""
        if not self.realtime or self._clock is not None:
            return
        self._stop.clear()
        self._clock = threading.Thread(target=self._run_clock, name="rtdac-sim-clock",
                                       daemon=True)
        self._clock.start()

    def stop_clock(self) -> None:
        """Stop the wall-clock thread (bounded wait)."""
        self._stop.set()
        if self._clock is not None:
            self._clock.join(timeout=5.0)
            self._clock = None

    def run_due(self, now: float) -> float:
        """Real time: advance the plant by every ``ts`` due at ``now`` (a
        :func:`time.perf_counter` time); return when the next one is due."""
        if self._t0 is None:
            self._t0, self._tick = now, 1
        while now >= self._t0 + self._tick * self.ts:
            with self.lock:
                self._advance()
            self._tick += 1
        return self._t0 + self._tick * self.ts

    def _run_clock(self) -> None:
        while not self._stop.is_set():
            now = time.perf_counter()
            due = min(self.run_due(now), now + self.watch_host(now))
            self._stop.wait(max(0.0, due - time.perf_counter()))

    def watch_host(self, now: float) -> float:
        """The host-loss timeout at ``now`` (a :func:`time.perf_counter` time): PWM widths to 0
        when no write frame came for ``host_timeout``; return how long until it must look
        again [s] (inf: nothing to watch)."""
        if self.host_timeout is None or self._last_write_at is None:
            return math.inf
        left = self._last_write_at + self.host_timeout - now
        if left > 0:
            return left
        with self.lock:
            self._last_write_at = None  # fired: watched again from the next write
            if any(self._last.pwm_width):
                self._last = self._last.with_pwm((0,) * N_PWM)
                # what the widths at 0 apply (full reverse with an offset encoding)
                self._u = self.profile.voltages(self._last)
                self.host_losses += 1
        return math.inf

    # -- frames ---------------------------------------------------------------------------
    def inputs(self) -> int:
        """The digital input word now (limit switches of the fault mode)."""
        f = self.faults
        if f.switch_from >= 0 and self.samples >= f.switch_from:
            return 1 << f.switch_bit
        return 0

    def read_frame(self) -> bytes:
        """The read frame the board sends now."""
        c = self._last
        return encode_read(
            version=LOGIC_VERSION, application=self.application, synthesis_date=0x20240101,
            config=self.config_counts,
            dio=(c.dio_mode, c.dio_direction, c.dio_output, self.inputs()),
            pwm_prescaler=c.pwm_prescaler, pwm_mode12=c.pwm_mode12, pwm_width=c.pwm_width,
            encoder_bits=(c.encoder_reset, c.encoder_index_active, c.encoder_index_invert),
            encoder_counts=self._counters)

    def apply_write(self, frame: bytes) -> WriteCommand:
        """Take a write frame: reset bits, voltages; in lockstep, advance one ``ts``."""
        cmd = decode_write(frame)
        if self.writes is not None:
            self.writes.append(bytes(frame))
        self._last_write_at = time.perf_counter()
        self._last = cmd
        self._u = self.profile.voltages(cmd)
        was = self._reset_mask
        self._reset_mask = cmd.encoder_reset
        # lockstep: a write that holds an encoder reset is the PC's setup, not a sample
        if not self.realtime and not (self._reset_mask & self._used_mask):
            self._advance()
        elif was != self._reset_mask:
            self._latch()
        return cmd

    def handle(self, datagram: bytes) -> bytes | None:
        """Answer one datagram (``seq + USB bytes``); None: no reply (a dropped one).

        A malformed datagram gets no reply (as a board ignores a bad transfer).
        """
        self.watch_host(time.perf_counter())  # a frame after the timeout finds it fired
        if len(datagram) < SEQ.size:
            return None
        seq = datagram[:SEQ.size]
        payload = datagram[SEQ.size:]
        if payload == READ_REQUEST:
            with self.lock:
                f = self.faults
                k = self.samples
                if k in f.drop and k not in self._dropped:
                    self._dropped.add(k)
                    return None
                late = (f.late_from >= 0 and k >= f.late_from
                        and self._late_done < f.late_count)
                if late:
                    self._late_done += 1
                self.reads += 1
                frame = self.read_frame()
            if late:
                time.sleep(f.late_s)
            return seq + frame
        if len(payload) == FRAME_BYTES and payload[:2] == WRITE_HEADER:
            with self.lock:
                number = SEQ.unpack(seq)[0]
                if number != self._applied_seq:  # a repeated write is acknowledged only
                    try:
                        self.apply_write(payload)
                    except FrameError:
                        return None
                    self._applied_seq = number
            return seq
        return None

    @property
    def last_write(self) -> WriteCommand | None:
        """The last write frame received, decoded (needs ``record``)."""
        if not self.writes:
            return None
        return decode_write(self.writes[-1])


def paper_board(profile: Profile, *, plant_options: PlantOptions | None = None,
                crane: CraneParams | None = None, ts: float = 0.01, realtime: bool = False,
                faults: BoardFaults = BoardFaults(), record: bool = False,
                host_timeout: float | None = None) -> SimBoard:
    """A board with the paper's crane at the start of its trips (x = 0.05 m, l = 0.25 m, at
    rest), as ``crane-servo paper``'s plant (same parameters and options)."""
    start = paper_trajectories()
    initial = np.array([start.travel.start, 0.0, start.hoist.start, 0.0, 0.0, 0.0])
    plant = CranePlant(crane or paper_crane(), plant_options or PlantOptions(), initial)
    return SimBoard(profile, plant, ts, realtime=realtime, faults=faults, record=record,
                    host_timeout=host_timeout)


def _is_request(data: memoryview) -> bool:
    """A datagram a client of the board sends: ``seq`` + the read request or a write frame."""
    payload = data[SEQ.size:]
    return payload == READ_REQUEST or (len(payload) == FRAME_BYTES
                                       and payload[:2] == WRITE_HEADER)


#: Receive buffer asked for the board's sockets [bytes]: a burst is taken in, not dropped.
_RCVBUF = 1 << 20
#: Datagrams of other peers read in a row before the client's queue is looked at again.
_BATCH = 64
#: SO_REUSEPORT (Linux, BSD, macOS): the session's own socket on the board's port.
_REUSEPORT: int | None = getattr(socket, "SO_REUSEPORT", None)


@dataclass
class UdpBoardServer:
    """Serve a :class:`SimBoard` over UDP from a thread (which also runs a real-time
    board's clock: one thread, so a reply never waits for another thread's turn), to one
    client per session (see the module docstring).

    Parameters
    ----------
    board : SimBoard
        The board.
    host : str
        Address to listen on (127.0.0.1).
    port : int
        Port (0: an ephemeral one; :attr:`port` tells which).
    client : (str, int), optional
        The only peer served (None: the first that sends a well-formed request, for each
        session).
    session_idle : float
        A session's client silent this long [s] ends the session.

    Attributes
    ----------
    ignored : int
        Datagrams from peers other than the session's client (dropped unanswered).
    ignored_peers : int
        How many such peers (distinct addresses, counted up to 65536).
    sessions : int
        Sessions served.
    """

    board: SimBoard
    host: str = "127.0.0.1"
    port: int = 0
    client: tuple[str, int] | None = None
    session_idle: float = 2.0
    ignored: int = field(default=0, init=False)
    sessions: int = field(default=0, init=False)
    _others: set[tuple[str, int]] = field(default_factory=set, init=False, repr=False)
    _sock: socket.socket | None = field(default=None, init=False, repr=False)
    _thread: threading.Thread | None = field(default=None, init=False, repr=False)
    _stop: threading.Event = field(default_factory=threading.Event, init=False, repr=False)

    @property
    def ignored_peers(self) -> int:
        """Distinct peers whose datagrams were ignored."""
        return len(self._others)

    def start(self) -> "UdpBoardServer":
        """Bind, start the board's clock (real time) and the serving thread."""
        sock = self._socket()
        sock.bind((self.host, self.port))
        self._sock = sock
        self.port = sock.getsockname()[1]
        self._thread = threading.Thread(target=self.serve, name="rtdac-sim-udp", daemon=True)
        self._thread.start()
        return self

    @staticmethod
    def _socket() -> socket.socket:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _RCVBUF)
        if _REUSEPORT is not None:
            sock.setsockopt(socket.SOL_SOCKET, _REUSEPORT, 1)
        sock.setblocking(False)
        return sock

    def _session_socket(self, peer: tuple[str, int]) -> socket.socket | None:
        """A second socket on the board's port, connected to the session's client: the
        kernel queues the client's datagrams there, apart from any other peer's (a flood
        fills the first socket's queue, not this one). None where the platform has no
        SO_REUSEPORT (the client then shares the first queue)."""
        if _REUSEPORT is None:
            return None
        sock = self._socket()
        try:
            sock.bind((self.host, self.port))
            sock.connect(peer)
        except OSError:
            sock.close()
            return None
        return sock

    def serve(self) -> None:
        """Answer the session's client until :meth:`stop`; drop (and count) every other
        peer's datagrams."""
        main = self._sock
        assert main is not None
        board = self.board
        buf = bytearray(FRAME_BYTES + 64)
        view = memoryview(buf)
        peer = self.client
        own = None if peer is None else self._session_socket(peer)
        self.sessions = int(peer is not None)
        heard = time.perf_counter()
        try:
            while not self._stop.is_set():
                now = time.perf_counter()
                wait = board.watch_host(now)  # the host-loss timeout, when it has one
                if board.realtime:  # the clock in this thread: no second one to wait for
                    wait = min(wait, board.run_due(now) - now)
                if peer is not None and self.client is None \
                        and now - heard > self.session_idle:
                    peer = None  # its client went quiet: the next one is a new session
                    if own is not None:
                        own.close()
                        own = None
                socks = [main] if own is None else [own, main]
                try:  # 50 ms at most: the stop flag
                    ready = select.select(socks, [], [], min(0.05, max(1e-4, wait)))[0]
                except (OSError, ValueError):
                    break
                if board.realtime:
                    board.run_due(time.perf_counter())  # a tick due while waiting comes first
                if own is not None and own in ready:  # the client first, always
                    with contextlib.suppress(OSError):  # an ICMP error of a reply
                        n = own.recv_into(buf)
                        heard = time.perf_counter()
                        reply = board.handle(bytes(view[:n]))
                        if reply is not None:
                            own.send(reply)
                    continue
                if main not in ready:
                    continue
                for _ in range(_BATCH):  # a bounded batch: then the client's queue again
                    try:
                        n, source = main.recvfrom_into(buf)
                    except (BlockingIOError, InterruptedError):
                        break
                    except OSError:
                        continue  # an ICMP error of an earlier reply
                    if peer is None and _is_request(view[:n]):
                        peer, heard = source, time.perf_counter()
                        self.sessions += 1
                        own = self._session_socket(peer)
                    if source != peer:
                        self.ignored += 1  # another peer: dropped, never answered
                        if len(self._others) < 65536:
                            self._others.add(source)
                        continue
                    heard = time.perf_counter()
                    reply = board.handle(bytes(view[:n]))
                    if reply is not None:
                        with contextlib.suppress(OSError):
                            main.sendto(reply, source)
        finally:
            if own is not None:
                own.close()

    def stop(self) -> None:
        """Stop serving (bounded wait)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self.board.stop_clock()
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def __enter__(self) -> "UdpBoardServer":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
