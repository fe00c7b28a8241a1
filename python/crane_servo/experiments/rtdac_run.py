"""The control loop on the PC: the C library controller drives the crane through the board.

Every sample, as :func:`crane_servo.experiments.closed_loop.run_loop` does in-process: read
the board (the encoder counters -> ``[y_x, y_l, y_theta]`` through the profile), step the
controller (:class:`~crane_servo.controller.binding.LibraryController`, double, float or
fixed), write its voltages as PWM widths and direction bits. The trace has the columns of
``crane-servo paper`` (the plant columns hold what the PC knows: the measured positions, NaN
velocities) plus the raw counters, the widths written and the loop's timing
(:data:`RTDAC_COLUMNS`).

:class:`BoardSession` connects (checks the logic version, application name and
configuration counts against the profile, holds the encoder resets until the first control
write) and stops: whatever ends the run -- its end, a limit switch, too many late samples in a
row, a controller fault, a tracking error beyond the profile's guard, a lost link, an
exception, a signal (SIGINT, SIGTERM, SIGHUP, SIGQUIT: :mod:`..stop_signals`) -- the last
frame written puts every PWM width at its stop width (0) and is read back (confirmed), with
the signals held off while it is written; the result says how the run ended
(:attr:`RtdacResult.ended`). Every read frame's identification (logic version, application
name, date, configuration words) must be the one of connect: a frame that is not the board's
stops the run before anything in it (a limit switch, a counter) is used.

Pacing: *lockstep* (the simulated board advances one ``ts`` per write: deterministic, as fast
as the link) or *real time* (read ``k`` at ``t0 + k ts`` on :func:`time.perf_counter`, sleep
then spin; a sample whose write leaves later than ``late_after * ts`` after its slot is late).
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..controller.binding import LibraryController
from ..design.gains import Gains
from ..errors import ConfigError, CraneServoError, ProtocolError, TransportError
from .closed_loop import ProgressFn
from .metrics import trip_metrics
from .paper import Run, Scenario
from .trace import PLANT_COLUMNS, TRACE_COLUMNS, Trace
from ..model.trips import Trip, paper_trips
from ..links.realtime import realtime_section
from ..links.rtdac.backends import Backend
from ..links.rtdac.codec import ConfigCounts, ReadFrame, WriteCommand, count_delta, encode_write
from ..links.rtdac.profile import AXES, MOTORS, Profile
from ..links.stop_signals import SignalGuard, Signalled

__all__ = ["RTDAC_EXTRA_COLUMNS", "RTDAC_COLUMNS", "BoardInfo", "BoardSession", "SafeStop",
           "ForeignFrame", "LoopTiming", "RtdacResult", "run_rtdac"]

#: Columns beyond the paper trace's: raw 32-bit counters, widths written, digital words,
#: loop timing (read time since the start, read + write transfer time, period, late flag).
RTDAC_EXTRA_COLUMNS = ("count_x", "count_l", "count_theta", "pwm_x", "pwm_l", "dio_out",
                       "inputs", "t_read", "exchange_s", "period_s", "late")
#: Every column of an RT-DAC trace: ``crane-servo paper``'s, then the extra ones.
RTDAC_COLUMNS = TRACE_COLUMNS + RTDAC_EXTRA_COLUMNS
#: Tries of the safe-stop write before it is reported as failed.
_STOP_TRIES = 3
#: Below this much time to the slot, the real-time wait spins instead of sleeping [s].
_SPIN = 2.0e-4


class SafeStop(CraneServoError):
    """A condition that ends the run with the motors stopped (limit switch, late samples...)."""


class ForeignFrame(SafeStop):
    """A read frame that cannot be the board's: its identification words differ from those
    of connect (another logic, garbage, a board swapped or restarted)."""


@dataclass(frozen=True)
class BoardInfo:
    """What the board says of itself on connect."""

    logic_version: int
    application: str
    synthesis_date: int
    config: ConfigCounts

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"logic_version": f"0x{self.logic_version:04x}",
                "application": self.application,
                "synthesis_date": f"0x{self.synthesis_date:08x}",
                "config": self.config._asdict()}


class BoardSession:
    """One connection to a board for a run: connect, read, write, safe stop.

    Parameters
    ----------
    backend : Backend
        The way to the board.
    profile : Profile
        The crane's wiring.
    home : (float, float)
        ``(x, l)`` where the run starts [m]: the encoders are reset there.
    """

    def __init__(self, backend: Backend, profile: Profile, home: tuple[float, float]) -> None:
        self.backend, self.profile = backend, profile
        self.home = (float(home[0]), float(home[1]), 0.0)
        self.safe = profile.base_command()
        self._axes = [profile.encoders[a] for a in AXES]
        self._channels = [e.channel for e in self._axes]
        self._offset = [e.home_counts(h) for e, h in zip(self._axes, self.home)]
        self._reference: list[int] | None = None
        self._identity = b""
        self.last_written: WriteCommand | None = None
        self.info: BoardInfo | None = None

    def connect(self) -> BoardInfo:
        """Open, identify and check the board, stop the motors and hold the encoder resets.

        Raises
        ------
        ConfigError
            The board is not the profile's (logic version, application, too few PWM
            channels or encoders, plain and with index: logic 0103 has 8 with index).
        TransportError
            It does not answer.
        """
        self.backend.open()
        frame = ReadFrame.parse(self.backend.read())
        info = BoardInfo(frame.logic_version, frame.application, frame.synthesis_date,
                         frame.config)
        p = self.profile
        where = f"board ({p.source})"
        if p.logic_version is not None and info.logic_version != p.logic_version:
            raise ConfigError(f"{where}: logic version 0x{info.logic_version:04x}, the profile "
                              f"expects 0x{p.logic_version:04x}")
        if p.application is not None and info.application.rstrip() != p.application.rstrip():
            raise ConfigError(f"{where}: application {info.application!r}, the profile "
                              f"expects {p.application!r}")
        need_pwm = 1 + max(m.pwm_channel for m in p.motors.values())
        need_enc = 1 + max(self._channels)
        have = info.config
        if have.pwm < need_pwm or have.encoders < need_enc:  # both kinds of encoder count
            raise ConfigError(f"{where}: the logic has {have.pwm} PWM and {have.encoders} "
                              f"encoders ({have.encoder} plain, {have.encoder_index} with "
                              f"index); the profile uses PWM up to {need_pwm - 1} and "
                              f"encoders up to {need_enc - 1}")
        self._write(p.base_command(reset_encoders=True))  # held until the first control write
        self.info, self._identity = info, frame.identity
        return info

    def _frame(self) -> ReadFrame:
        """Read a frame; after connect, one with another identification is refused."""
        frame = ReadFrame.parse(self.backend.read())
        if self.info is not None and frame.identity != self._identity:
            raise ForeignFrame(self._foreign(frame, self.info))
        return frame

    def _foreign(self, frame: ReadFrame, info: BoardInfo) -> str:
        """One line: what of ``frame``'s identification differs from the board's."""
        what = []
        if frame.logic_version != info.logic_version:
            what.append(f"logic version 0x{frame.logic_version:04x} (on connect "
                        f"0x{info.logic_version:04x})")
        if frame.application != info.application:
            what.append(f"application {frame.application!r} (on connect "
                        f"{info.application!r})")
        if frame.synthesis_date != info.synthesis_date:
            what.append(f"synthesis date 0x{frame.synthesis_date:08x} (on connect "
                        f"0x{info.synthesis_date:08x})")
        if frame.config != info.config:
            words = " ".join(f"{int(w):04x}" for w in frame.words[6:9])
            what.append(f"configuration words 6-8 {words}")
        return (f"read frame {self.backend.counters.reads} is not the board's: "
                f"{'; '.join(what)}")

    def _write(self, cmd: WriteCommand) -> None:
        frame = encode_write(cmd)  # refuses a bad value before anything is sent
        self.backend.write(frame)
        self.last_written = cmd

    def read(self) -> tuple[np.ndarray, list[int], int]:
        """Read the board: ``(y [m, m, rad], raw counters of x, l, theta, input word)``.

        Raises
        ------
        ForeignFrame
            The frame's identification is not the board's (nothing of it is used).
        """
        frame = self._frame()
        raw = frame.encoder_counts
        counts = [int(raw[ch]) for ch in self._channels]
        if self._reference is None:  # the first read after the reset: the zero of the run
            self._reference = counts
        y = np.array([e.position(count_delta(c, r), h) for e, c, r, h in
                      zip(self._axes, counts, self._reference, self.home)])
        return y, counts, frame.dio_input

    def write(self, u: Sequence[float]) -> WriteCommand:
        """Write the voltages ``(u_x, u_l)`` [V] (encoder resets released)."""
        cmd = self.profile.command(self.safe, (float(u[0]), float(u[1])))
        self._write(cmd)
        return cmd

    def safe_stop(self) -> str | None:
        """Write the stop frame (every PWM at its stop width), read the widths back, close;
        None, or what failed (not written, or not confirmed)."""
        error: str | None = None
        stop = list(self.safe.pwm_width)
        for _ in range(_STOP_TRIES):
            try:
                self._write(self.safe)
                widths = ReadFrame.parse(self.backend.read()).pwm_width.tolist()
                if widths == stop:
                    error = None
                    break
                error = f"the board reads PWM widths {widths} after the stop frame {stop}"
            except CraneServoError as exc:
                error = str(exc)
        with contextlib.suppress(Exception):
            self.backend.close()
        return error


@dataclass
class LoopTiming:
    """The loop's timing figures [s]."""

    realtime: bool
    ts: float
    exchange: list[float] = field(default_factory=list)
    period: list[float] = field(default_factory=list)
    late: int = 0
    worst_lag: float = 0.0
    scheduling: str = ""

    def as_dict(self) -> dict[str, Any]:
        """p50 / p99 / max of the exchange time and of the period jitter |period - ts| [us]."""
        def pct(values: list[float]) -> dict[str, float | None]:
            if not values:
                return {"p50_us": None, "p99_us": None, "max_us": None}
            a = np.asarray(values)
            return {"p50_us": round(float(np.percentile(a, 50)) * 1e6, 1),
                    "p99_us": round(float(np.percentile(a, 99)) * 1e6, 1),
                    "max_us": round(float(a.max()) * 1e6, 1)}
        jitter = [abs(p - self.ts) for p in self.period]
        return {"pacing": "realtime" if self.realtime else "lockstep",
                "exchange": pct(self.exchange),
                "period_jitter": pct(jitter) if self.realtime else pct([]),
                "late_samples": self.late, "worst_lag_us": round(self.worst_lag * 1e6, 1),
                "scheduling": self.scheduling}


@dataclass
class RtdacResult:
    """A run through the board.

    Attributes
    ----------
    run : Run
        Trace (:data:`RTDAC_COLUMNS`) and the figures of every complete trip.
    board : BoardInfo or None
        The board's identification (None if it never answered).
    timing : LoopTiming
        Exchange times, periods, late samples, the scheduling the run had.
    stopped : str or None
        Why the run ended early (None: it completed).
    stop_error : str or None
        Why the stop frame could not be written or confirmed (None: it was both).
    last_command : WriteCommand or None
        The last frame written.
    link : dict
        The backend's counters.
    ended : str
        How the run ended: ``"completed"``, ``"signal SIGTERM"`` (or the signal's name),
        ``"safe stop"`` (a limit switch, a fault, the guards), ``"board fault"`` (a frame
        that is not the board's), ``"link lost"``.
    """

    run: Run
    board: BoardInfo | None
    timing: LoopTiming
    stopped: str | None
    stop_error: str | None
    last_command: WriteCommand | None
    link: dict[str, int]
    ended: str = "completed"

    @property
    def completed(self) -> bool:
        """Every sample ran and the motors were stopped."""
        return self.stopped is None and self.stop_error is None

    def summary(self) -> dict[str, Any]:
        """JSON-ready: board, timing, link, how it ended."""
        return {"board": None if self.board is None else self.board.as_dict(),
                "samples": len(self.run.trace), "timing": self.timing.as_dict(),
                "link": self.link, "ended": self.ended, "stopped": self.stopped,
                "stop_error": self.stop_error, "stop_confirmed": self.stop_error is None,
                "last_frame_safe": None if self.last_command is None
                else bool(self.last_command.all_pwm_zero)}


def _trips(gains: Gains, scenario: Scenario) -> list[Trip]:
    return list(scenario.trips or paper_trips(gains.trajectories))


def run_rtdac(gains: Gains, scenario: Scenario, backend: Backend, profile: Profile, *,
              scalar: str = "double", realtime: bool = False, max_samples: int | None = None,
              max_tracking_error: float = 0.01, progress: ProgressFn | None = None) -> RtdacResult:
    """Run ``scenario`` with the library controller on the PC and the crane behind the board.

    Parameters
    ----------
    gains : Gains
        The design.
    scenario : Scenario
        What to run (its trips; the plant settings are the board's business).
    backend : Backend
        The way to the board (not yet open).
    profile : Profile
        The crane's wiring.
    scalar : {"double", "float", "fixed"}
        The library's scalar.
    realtime : bool
        Pace at Ts on the wall clock (default: lockstep).
    max_samples : int, optional
        Stop (safely) after this many samples: a short run, e.g. the first check at a new
        crane.
    max_tracking_error : float
        Stop when ``|x_rm - y_x|`` or ``|l_rm - y_l|`` exceeds this [m] (a stuck encoder, a
        wrong sign in the profile).
    progress : callable, optional
        ``progress(name, done, total)`` every 200 samples.

    Returns
    -------
    RtdacResult
        The run, however it ended (a stop signal included: see :mod:`..stop_signals`); the
        stop frame has been written and read back (or ``stop_error`` says why not).
    """
    config = scenario.controller_config(gains)
    trips = _trips(gains, scenario)
    ts = config.ts
    n_trip = config.n_final + config.n_correction
    total = n_trip * len(trips) if max_samples is None else min(max_samples,
                                                                n_trip * len(trips))
    if total <= 0:
        raise ConfigError(f"max_samples must be >= 1, got {max_samples}")
    start = gains.trajectories
    home = (start.travel.start, start.hoist.start)
    controller = LibraryController(config, scalar)  # type: ignore[arg-type]
    session = BoardSession(backend, profile, home)
    trace = Trace(total, RTDAC_COLUMNS)
    timing = LoopTiming(realtime, ts)
    stopped: str | None = None
    ended = "completed"
    board: BoardInfo | None = None
    final_y: np.ndarray | None = None
    late_in_row = 0
    late_limit = profile.late_after * ts
    guard = SignalGuard()  # a stop signal in connect is held: acted on once it has answered
    stack = contextlib.ExitStack()
    stack.enter_context(guard)
    try:
        board = session.connect()  # refuses a wrong board before a motor frame is written
    except BaseException:
        with contextlib.suppress(Exception):
            backend.close()
        stack.close()
        raise
    try:
        try:
            guard.arm()
            controller.reset(*home)
            # real time: SCHED_FIFO where permitted, no collector pause mid-sample
            timing.scheduling = stack.enter_context(
                realtime_section(enabled=realtime)).describe()
            t0 = time.perf_counter() + (ts if realtime else 0.0)
            k = 0
            prev_read = math.nan
            for trip in trips:
                if k >= total:
                    break
                controller.start_move(trip.x_target, trip.l_target, trip.zone)
                for j in range(n_trip):
                    if k >= total:
                        break
                    slot = t0 + k * ts
                    if realtime:
                        _wait_until(slot)
                    r0 = time.perf_counter()
                    y, counts, inputs = session.read()
                    r1 = time.perf_counter()
                    active = profile.active_switches(inputs)
                    if active:
                        raise SafeStop(f"switch {', '.join(active)} active at sample {k} "
                                       f"(digital inputs 0x{inputs:08x})")
                    u, signals = controller.step(float(y[0]), float(y[1]), float(y[2]))
                    w0 = time.perf_counter()
                    cmd = session.write(u)
                    w1 = time.perf_counter()
                    lag = w1 - slot
                    if realtime and lag > late_limit:
                        timing.late += 1
                        late_in_row += 1
                    else:
                        late_in_row = 0
                    timing.worst_lag = max(timing.worst_lag, lag if realtime else 0.0)
                    timing.exchange.append((r1 - r0) + (w1 - w0))
                    if k:
                        timing.period.append(r0 - prev_read)
                    row = dict(signals)
                    row.update(zip(PLANT_COLUMNS, (y[0], math.nan, y[1], math.nan, y[2],
                                                   math.nan)))
                    widths = [cmd.pwm_width[profile.motors[m].pwm_channel] for m in MOTORS]
                    row.update(trip=trip.number, k=k, j=j, t=k * ts, count_x=counts[0],
                               count_l=counts[1], count_theta=counts[2], pwm_x=widths[0],
                               pwm_l=widths[1], dio_out=cmd.dio_output, inputs=inputs,
                               t_read=r0 - t0, exchange_s=(r1 - r0) + (w1 - w0),
                               period_s=(r0 - prev_read) if k else math.nan,
                               late=float(realtime and lag > late_limit))
                    trace.append(row)
                    prev_read = r0
                    k += 1
                    if signals["faults"]:
                        raise SafeStop(f"controller fault 0x{int(signals['faults']):x} at "
                                       f"sample {k - 1}")
                    err = max(abs(signals["x_rm"] - y[0]), abs(signals["l_rm"] - y[1]))
                    if err > max_tracking_error:
                        raise SafeStop(f"tracking error {err * 1e3:.1f} mm > "
                                       f"{max_tracking_error * 1e3:g} mm at sample {k - 1} "
                                       f"(a stuck encoder, or a sign of the profile?)")
                    if late_in_row >= profile.max_late_in_row:
                        raise SafeStop(f"{late_in_row} late samples in a row at sample "
                                       f"{k - 1} (write {lag * 1e3:.2f} ms after its slot, "
                                       f"limit {late_limit * 1e3:g} ms)")
                    if progress is not None and k % 200 == 0:
                        progress(scenario.name, k, total)
            if realtime:
                _wait_until(t0 + k * ts)
            final_y = session.read()[0]  # the state after the last step, for the trip figures
        finally:
            guard.hold()  # from here a signal waits: the stop frame is written and read back
    except Signalled as exc:  # (also one that came just as the loop ended)
        stopped, ended = f"interrupted by signal {exc.name}", f"signal {exc.name}"
    except KeyboardInterrupt:  # SIGINT's own handler, where the guard could not be set
        stopped, ended = "interrupted (SIGINT / Ctrl-C)", "signal SIGINT"
    except ForeignFrame as exc:
        stopped, ended = str(exc), "board fault"
    except SafeStop as exc:
        stopped, ended = str(exc), "safe stop"
    except (TransportError, ProtocolError) as exc:
        stopped, ended = f"link: {exc}", "link lost"
    finally:
        stop_error = session.safe_stop()
        stack.close()
    if guard.first is not None and stopped is None:  # it came while the motors stopped
        stopped, ended = f"interrupted by signal {guard.first}", f"signal {guard.first}"
    if progress is not None:
        progress(scenario.name, len(trace), total)
    run = _run_of(gains, scenario, trace, trips, final_y, scalar, backend.name, config.n_final,
                  n_trip)
    return RtdacResult(run, board, timing, stopped, stop_error, session.last_written,
                       backend.counters.as_dict(), ended)


def _wait_until(due: float) -> None:
    """Sleep until just before ``due``, then spin (a sleep alone overshoots)."""
    while True:
        left = due - time.perf_counter()
        if left <= 0:
            return
        if left > _SPIN:
            time.sleep(left - _SPIN)


def _run_of(gains: Gains, scenario: Scenario, trace: Trace, trips: list[Trip],
            final_y: np.ndarray | None, scalar: str, backend: str, n_final: int,
            n_trip: int) -> Run:
    """The run's :class:`Run`: figures of the complete trips (end state = next measurement)."""
    figures = []
    number = trace["trip"]
    cols = [trace.index[c] for c in ("x", "v_x", "l", "v_l", "theta", "omega")]
    for trip in trips:
        mask = number == trip.number
        if mask.sum() < n_trip:
            break
        last = int(np.flatnonzero(mask)[-1])
        if last + 1 < len(trace):
            end = trace.data[last + 1, cols]
        elif final_y is not None:
            end = np.array([final_y[0], math.nan, final_y[1], math.nan, final_y[2], math.nan])
        else:
            break
        figures.append(trip_metrics(trip, trace.rows(mask), end, n_final))
    faults = int(np.bitwise_or.reduce(trace["faults"].astype(np.int64))) if len(trace) else 0
    end_state = np.full(6, math.nan) if final_y is None else np.array(
        [final_y[0], math.nan, final_y[1], math.nan, final_y[2], math.nan])
    return Run(scenario, trace, figures, end_state, f"library via rtdac {backend}", scalar,
               faults)
