"""Hardware in the loop over a serial link: the firmware controls the simulated crane.

The harness runs the nonlinear crane (:class:`~crane_servo.sim.plant.CranePlant`) and the
board runs the controller; :class:`~crane_servo.links.serial.session.SerialController` is
the controller of :func:`~crane_servo.experiments.closed_loop.run_loop`, so the loop, the
plant and the trace are those of an in-process run. Then the same scenario runs in-process
with the library in the board's scalar, fed the measurement exactly as the board converts
the counts (:class:`BoardCounts`), and the two traces are compared
(:func:`~crane_servo.experiments.compare.compare_traces`): in lockstep the voltages must be
identical (max ``|du|`` = 0).

Targets (:data:`TARGETS`): ``host`` (the POSIX firmware over a pty), ``mps2-an386`` (the M4F
float image) and ``mps2-an385`` (the M3 fixed-point image) under QEMU with the UART on a TCP
socket, ``python`` (an in-process board, :class:`~crane_servo.links.serial.peer.PeerPort`:
the harness without firmware), or any port URL (a board on ``/dev/ttyUSB0``).
:func:`open_target` builds the image of the run's configuration (or reuses it: images are kept by
their configuration's hash, :mod:`crane_servo.target.image_gains`) and starts and stops the
process; the in-process reference runs the image's own configuration.

The HIL trace has the trace's columns; the controller's internal signals stay on the board,
so those columns are NaN except what a Command carries (``u_x``, ``u_l``, ``faults``,
``flags``, ``phase``) and the measurement as the board sees it (``y_*``). The trips'
tracking errors are taken against the reference trajectory of the in-process run: the
reference model does not depend on the measurements, so it is the board's too.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterator, Sequence

import numpy as np

from ..controller.binding import LibraryController
from ..types.config import ControllerConfig, HoistZone, Status
from ..design.gains import Gains
from ..errors import ConfigError, TransportError
from ..files.writers import summary_text
from ..links.realtime import realtime_section
from ..links.serial.pacing import Lockstep, Pacing, link_occupancy
from ..links.serial.session import CountCodec, LinkStats, SerialController, StaleFrameError
from ..links.serial.transport import FrameStream, SerialLike
from ..links.stop_signals import Signalled
from ..model.trips import paper_trips
from ..sim.plant import CranePlant
from .closed_loop import ProgressFn, run_loop
from .compare import TraceComparison, compare_traces
from .metrics import trip_metrics
from .paper import Run, Scenario
from .trace import PLANT_COLUMNS, Trace

if TYPE_CHECKING:
    from ..target.images import Image
    from .hil_launch import LaunchInfo

__all__ = ["TARGETS", "Target", "BoardCounts", "HilResult", "open_target", "run_hil",
           "reference_run", "write_hil_outputs", "hil_lines", "COMPARED_COLUMNS",
           "frame_bytes_per_sample"]


@dataclass(frozen=True)
class Target:
    """Where the controller runs: a firmware image and how it is reached."""

    name: str
    image: str | None      # crane_servo.target.images.IMAGES key, None for the Python board
    scalar: str            # the board's scalar (the in-process reference runs the same)


#: ``--firmware`` choices.
TARGETS: dict[str, Target] = {t.name: t for t in (
    Target("host", "posix-float", "float"),
    Target("mps2-an386", "an386-float", "float"),
    Target("mps2-an385", "an385-fixed", "fixed"),
    Target("python", None, "float"),
)}

#: Columns the HIL and in-process traces share by construction (the rest of the signals stay
#: on the board): what a Command carries, the measurement, the plant.
COMPARED_COLUMNS = ("u_x", "u_l", "faults", "flags", "phase", "y_x", "y_l", "y_theta",
                    "x", "v_x", "l", "v_l", "theta", "omega")


class BoardCounts:
    """An in-process controller fed the counts path of a board.

    Wraps a controller so that it receives the measurement as the board computes it from
    the Measurement's counts (:meth:`CountCodec.board_y`), not the plant's double, and
    its voltages reach the plant as a Command carries them (float32): the in-process twin
    of a :class:`SerialController` run.
    """

    def __init__(self, controller: LibraryController, codec: CountCodec) -> None:
        self.inner, self.codec = controller, codec

    def reset(self, x0: float, l0: float) -> None:
        """Reset at ``(x0, l0)`` [m] rounded to float32, as the Reset frame carries them."""
        x0, l0 = float(np.float32(x0)), float(np.float32(l0))  # as the Reset frame carries
        self.codec.reset(x0, l0)
        self.inner.reset(x0, l0)

    def start_move(self, x_target: float, l_target: float,
                   zone: HoistZone = HoistZone.ACCELERATING) -> None:
        """Start a trip to the targets rounded to float32, as a Move frame carries them."""
        self.inner.start_move(float(np.float32(x_target)), float(np.float32(l_target)), zone)

    def step(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, dict[str, Any]]:
        """One step on the measurement as the board sees it; voltages as a Command carries them."""
        u, signals = self.inner.step(*self.codec.board_y(self.codec.counts((y_x, y_l, y_theta))))
        u = _as_sent(u)
        signals["u_x"], signals["u_l"] = float(u[0]), float(u[1])
        return u, signals

    def step_voltages(self, y_x: float, y_l: float,
                      y_theta: float) -> tuple[np.ndarray, Status]:
        """:meth:`step` returning only the voltages and the status."""
        u, status = self.inner.step_voltages(
            *self.codec.board_y(self.codec.counts((y_x, y_l, y_theta))))
        return _as_sent(u), status


def _as_sent(u: np.ndarray) -> np.ndarray:
    """Voltages as a Command carries them (float32; a fixed-point board's ``to_float``)."""
    return np.asarray(u, dtype=float).astype(np.float32).astype(float)


@dataclass
class HilResult:
    """A HIL run, its in-process reference and their comparison."""

    target: str
    pacing: str
    run: Run
    reference: Run
    comparison: TraceComparison
    stats: LinkStats
    wall_s: float
    board: dict[str, Any]
    error: str | None = None
    #: The link's controller (send times, commands, fault reports), after the run.
    controller: SerialController | None = None
    #: The scheduling of a real-time run (:meth:`RealtimeInfo.describe`), "" in lockstep.
    scheduling: str = ""
    #: How the run ended: ``"completed"``, ``"error"`` (``error`` says why), or
    #: ``"signal SIGTERM"`` (the signal's name).
    ended: str = "completed"
    #: The stop frame at the end (:meth:`SerialController.stop`): ``"confirmed"`` or
    #: ``"not confirmed: ..."``.
    stop: str = ""

    @property
    def identical(self) -> bool:
        """The voltages are the same to the bit over every sample (and the lengths agree)."""
        c = self.comparison
        return c.same_length and all(c[n].max_abs == 0 for n in ("u_x", "u_l"))

    def summary(self) -> dict[str, Any]:
        """JSON-ready: target, pacing, link statistics, the comparison, wall time."""
        c = self.comparison
        return {
            "target": self.target, "pacing": self.pacing, "board": self.board,
            "samples": len(self.run.trace), "wall_s": round(self.wall_s, 4),
            "samples_per_s": round(len(self.run.trace) / self.wall_s, 1) if self.wall_s else None,
            "link": self.stats.as_dict(), "error": self.error, "ended": self.ended,
            "stop": self.stop,
            "scheduling": self.scheduling or None,
            "comparison": {"reference": f"library {self.reference.scalar}, in-process",
                           "identical_u": self.identical,
                           "rows": [c.n_compared, c.len_a, c.len_b],
                           "max_abs": {d.name: d.max_abs for d in c.columns},
                           "verdict": c.verdict()},
        }


def frame_bytes_per_sample() -> int:
    """Bytes on the wire per sample: one Measurement and one Command frame, encoded."""
    from ..links.serial.protocol import Command, Measurement, encode_frame
    return (len(encode_frame(Measurement((1, 1, 1)), 1))
            + len(encode_frame(Command((1.0, 1.0), 1, 1, 1, 1, 1, 1), 1)))


# ---------------------------------------------------------------------- targets
@contextlib.contextmanager
def open_target(target: str, gains: Gains, config: ControllerConfig,
                port: str | None = None, build_root: str | Path | None = None,
                baudrate: int = 1_000_000, info: "LaunchInfo | None" = None,
                notify: Callable[[str], None] | None = None) -> Iterator[SerialLike]:
    """Start the board of ``target`` (build or reuse its image, launch) and yield its port.

    Parameters
    ----------
    target : str
        A key of :data:`TARGETS`.
    gains : Gains
        The design (the image's header and ``gains.json``; the Python board's resolution).
    config : ControllerConfig
        The configuration the board runs: a firmware image is built for it (once: kept by
        its hash), the Python board runs it.
    port : str, optional
        A port URL (``/dev/ttyUSB0``, ``socket://...``): use that board, start nothing (its
        hello's hash is checked against ``config`` by :func:`run_hil`).
    build_root : path-like, optional
        Folder of the ``fw-<image>/<hash>`` builds (default ``<source>/build``).
    baudrate : int
        Line rate of a real port.
    info : LaunchInfo, optional
        Filled with the image, the started firmware's command and process id (and its end).
    notify : callable, optional
        Told one line before an image is built (:func:`~crane_servo.target.image_gains.image_for`).

    Raises
    ------
    ConfigError
        On an unknown target.
    CraneServoError
        If the firmware cannot be built or started.
    """
    from ..links.serial.transport import open_port

    if port is not None:
        p = open_port(port, baudrate=baudrate)
        try:
            yield p
        finally:
            p.close()
        return
    if target not in TARGETS:
        raise ConfigError(f"unknown HIL target {target!r} ({', '.join(TARGETS)})")
    spec = TARGETS[target]
    if spec.image is None:
        from ..links.serial.peer import PeerPort
        yield PeerPort(config, spec.scalar, gains.crane.resolution)
        return
    from ..target.image_gains import image_for
    from . import hil_launch
    image = image_for(spec.image, gains, config, build_root, notify)
    with hil_launch.launch(image, info=info) as p:
        yield p


# ---------------------------------------------------------------------- runs
def _plant(gains: Gains, scenario: Scenario) -> tuple[CranePlant, np.ndarray]:
    start = gains.trajectories
    theta0, omega0 = scenario.initial_swing
    initial = np.array([start.travel.start, 0.0, start.hoist.start, 0.0, theta0, omega0])
    return CranePlant(scenario.plant_crane or gains.crane, scenario.plant_options,
                      initial), initial


def _loop(gains: Gains, scenario: Scenario, config: ControllerConfig, controller: Any,
          plant: CranePlant, initial: np.ndarray, progress: ProgressFn | None = None) -> Any:
    return run_loop(plant, controller, _trips(gains, scenario), ts=config.ts,
                    n_final=config.n_final, n_correction=config.n_correction,
                    reset=(float(initial[0]), float(initial[2])), progress=progress,
                    name=scenario.name)


def _trips(gains: Gains, scenario: Scenario) -> list[Any]:
    return list(scenario.trips or paper_trips(gains.trajectories))


def reference_run(gains: Gains, scenario: Scenario, scalar: str,
                  board_resolution: Any = None, config: ControllerConfig | None = None) -> Run:
    """The scenario in-process, the library in ``scalar`` configured with ``config`` (default
    the scenario's), fed the board's counts path."""
    config = config or scenario.controller_config(gains)
    plant, initial = _plant(gains, scenario)
    codec = CountCodec(plant.encoders, board_resolution, scalar)
    controller = BoardCounts(LibraryController(config, scalar), codec)  # type: ignore[arg-type]
    result = _loop(gains, scenario, config, controller, plant, initial)
    trace = result.trace
    faults = int(np.bitwise_or.reduce(trace["faults"].astype(np.int64)))
    return Run(scenario, trace, result.trips, result.final_state, "library", scalar, faults,
               config=config)


def _hil_metrics(trace: Trace, reference: Trace, scenario: Scenario, gains: Gains,
                 config: ControllerConfig, final_state: np.ndarray) -> list[Any]:
    """Trip figures of the HIL trace, tracking against the in-process reference trajectory."""
    view = Trace(0, trace.columns)
    view.data, view.n_filled = trace.data[: len(trace)].copy(), len(trace)
    n = min(len(trace), len(reference))
    for col in ("x_rm", "v_xrm", "l_rm", "v_lrm"):
        view.data[:n, view.index[col]] = reference[col][:n]
    trips = _trips(gains, scenario)
    out = []
    number = view["trip"]
    state_cols = [view.index[c] for c in ("x", "v_x", "l", "v_l", "theta", "omega")]
    for trip in trips:
        mask = number == trip.number
        if mask.sum() < config.n_final + config.n_correction:
            break  # a run cut short: figures of the complete trips only
        last = int(np.flatnonzero(mask)[-1])
        end = view.data[last + 1, state_cols] if last + 1 < len(view) else final_state
        out.append(trip_metrics(trip, view.rows(mask), end, config.n_final))
    return out


def run_hil(gains: Gains, scenario: Scenario, port: SerialLike, pacing: Pacing | None = None,
            target: str = "port", progress: ProgressFn | None = None,
            hello_timeout: float = 10.0, kick: float | None = None,
            pids: Sequence[int] = (), config: ControllerConfig | None = None,
            mismatch_hint: str = "rebuild the firmware with these gains") -> HilResult:
    """Run ``scenario`` with the controller on the board behind ``port``, then compare.

    Parameters
    ----------
    gains : Gains
        The design.
    scenario : Scenario
        What to run (its configuration must be the board's: checked by hash).
    port : SerialLike
        The board's port (:func:`open_target`), possibly wrapped in a test transport.
    pacing : Lockstep or RealTime, optional
        Default :class:`Lockstep`.
    target : str
        Name for the report.
    progress : callable, optional
        ``progress(name, done, total)``.
    hello_timeout : float
        How long the board's hello is awaited [s].
    kick : float, optional
        Idle ``0x00`` interval while waiting (:class:`SerialController`; QEMU: 1e-3).
    pids : sequence of int
        The board's processes (host firmware, QEMU): with real-time pacing they share the
        harness's :func:`~crane_servo.links.realtime.realtime_section` (SCHED_FIFO where
        permitted, no garbage collection mid-run).
    config : ControllerConfig, optional
        The configuration the board runs (an image's own, :func:`~crane_servo.target.
        image_gains.image_config`); default the scenario's. The board's hello must carry its
        hash; the in-process reference runs it.
    mismatch_hint : str
        What the refusal of a board with another configuration tells the user to do.

    Returns
    -------
    HilResult
        The run (its trace ends at the sample where the link was lost, or a signal came:
        ``error`` and ``ended`` say so), the in-process reference and the comparison. The
        run fails (``error``) too when stale, replayed or foreign frames changed what the
        board's controller saw. However it ends, the board gets the stop frame (``stop``).

    Raises
    ------
    TransportError
        If the board never answers the hello.
    ConfigError
        If the board runs another configuration or protocol version.
    """
    config = config or scenario.controller_config(gains)
    pacing = pacing or Lockstep()
    plant, initial = _plant(gains, scenario)
    controller = SerialController(FrameStream(port), plant.encoders, pacing,
                                  expect_config=config, hello_timeout=hello_timeout,
                                  kick=kick, mismatch_hint=mismatch_hint)
    recorder = _Recorder(controller, plant, config.ts, config.n_final + config.n_correction,
                         _trips(gains, scenario))
    error: str | None = None
    ended = "completed"
    trace: Trace | None = None
    with realtime_section(pids, enabled=pacing.realtime) as rt:
        started = time.perf_counter()
        try:
            result = _loop(gains, scenario, config, recorder, plant, initial, progress)
            trace, final_state = result.trace, result.final_state
            wall = time.perf_counter() - started
            try:
                controller.telemetry()
            except StaleFrameError:
                raise
            except TransportError:
                pass  # no counters from the board: nothing to verify
            controller.verify_steps(len(recorder.rows))  # stale frames stepped on: an error
        except TransportError as exc:
            error, ended = str(exc), "error"
        except (KeyboardInterrupt, Signalled) as exc:
            ended = f"signal {_signal_name(exc)}"
            error = f"interrupted by {_signal_name(exc)} at sample {len(recorder.rows)}"
        if trace is None:
            trace, final_state = recorder.trace(), plant.state
            wall = time.perf_counter() - started
    try:
        stop = controller.stop()
    except (KeyboardInterrupt, Signalled) as exc:  # the first signal came now: stop anyway
        if not ended.startswith("signal"):
            ended, error = f"signal {_signal_name(exc)}", f"interrupted by {_signal_name(exc)}"
        stop = controller.stop()
    stats = controller.sync_stats()
    hello = dataclasses.asdict(controller.hello)
    hello["config_hash"] = f"0x{controller.hello.config_hash:016x}"
    reference = reference_run(gains, scenario, controller.scalar, controller.hello.resolution,
                              config)
    faults = int(np.bitwise_or.reduce(trace["faults"].astype(np.int64))) if len(trace) else 0
    trips = _hil_metrics(trace, reference.trace, scenario, gains, config, final_state)
    run = Run(scenario, trace, trips, final_state, f"firmware ({target})", controller.scalar,
              faults, config=config)
    comparison = compare_traces(reference.trace, trace, columns=COMPARED_COLUMNS,
                                name_a=f"in-process {controller.scalar}",
                                name_b=f"HIL {target}")
    return HilResult(target, pacing.name, run, reference, comparison, stats, wall, hello, error,
                     controller, rt.describe() if pacing.realtime else "", ended, stop)


def _signal_name(exc: BaseException) -> str:
    """The signal that ended a run (a Ctrl-C without :class:`SignalGuard` is SIGINT)."""
    return exc.name if isinstance(exc, Signalled) else "SIGINT"


class _Recorder:
    """Passes a controller through and keeps the rows of the steps answered, so that a run
    cut by a lost link still has its trace up to the cut (``run_loop`` raises, its trace
    is gone). In ``step`` the plant has not moved yet: its state is the row's."""

    def __init__(self, controller: SerialController, plant: CranePlant, ts: float,
                 n_trip: int, trips: list[Any]) -> None:
        self.controller, self.plant = controller, plant
        self.ts, self.n_trip, self.trips = ts, n_trip, trips
        self.rows: list[dict[str, Any]] = []

    def reset(self, x0: float, l0: float) -> None:
        self.controller.reset(x0, l0)

    def start_move(self, x_target: float, l_target: float,
                   zone: HoistZone = HoistZone.ACCELERATING) -> None:
        self.controller.start_move(x_target, l_target, zone)

    def step(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, dict[str, Any]]:
        state = self.plant.state
        u, signals = self.controller.step(y_x, y_l, y_theta)
        k = len(self.rows)
        row = dict(signals)
        row.update(zip(PLANT_COLUMNS, state))
        row.update(trip=self.trips[k // self.n_trip].number, k=k, j=k % self.n_trip,
                   t=k * self.ts)
        self.rows.append(row)
        return u, signals

    def step_voltages(self, y_x: float, y_l: float,
                      y_theta: float) -> tuple[np.ndarray, Status]:
        return self.controller.step_voltages(y_x, y_l, y_theta)

    def trace(self) -> Trace:
        """The rows of the steps answered."""
        trace = Trace(len(self.rows))
        for row in self.rows:
            trace.append(row)
        return trace


# ---------------------------------------------------------------------- output
def write_hil_outputs(result: HilResult, gains: Gains, out: str | Path,
                      image: "Image | None" = None) -> Path:
    """Write the run as ``crane-servo paper`` does, plus the link and the comparison.

    ``summary.json`` (the paper's keys, and ``"hil"`` with the image's files), ``trace_<run>.csv``
    (the HIL trace), ``trace_<run>_inprocess.csv`` (the reference), ``comparison.txt``, the
    gains and header of the configuration the board ran, and the parameters.
    """
    from .report import write_outputs

    name = result.run.scenario.name
    out = write_outputs({name: result.run}, gains, out, plots=False)
    summary = json.loads((out / "summary.json").read_text())
    summary["hil"] = result.summary()
    if image is not None:
        summary["hil"]["image"] = {"elf": str(image.elf),
                                   "gains": str(image.build_dir / "gains.json")}
    (out / "summary.json").write_text(summary_text(summary))
    result.reference.trace.to_csv(out / f"trace_{name}_inprocess.csv")
    (out / "comparison.txt").write_text("\n".join(result.comparison.lines()) + "\n")
    return out


def hil_lines(result: HilResult, ts: float) -> list[str]:
    """What ``crane-servo hil`` prints after a run."""
    s, lat = result.stats, result.stats.latency
    n = len(result.run.trace)
    per = (s.bytes_sent + s.bytes_received) / n if n else math.nan
    lines = [
        f"HIL {result.target} ({result.board.get('board', '?')}, {result.run.scalar}), "
        f"{result.pacing}: {n} samples in {result.wall_s:.2f} s "
        f"({n / result.wall_s if result.wall_s else math.nan:.0f} samples/s)",
        f"link: frames sent {s.frames_sent}, received {s.frames_received}; CRC errors "
        f"{s.crc_errors}, resyncs {s.resyncs}, sequence gaps {s.seq_gaps}, retransmits "
        f"{s.retransmits}, stale replies {s.stale_replies}, fault reports {s.fault_reports}"
        + (f", idle bytes {s.kicks}" if s.kicks else ""),
        f"round trip: p50 {lat.p50 * 1e6:.0f} us, p99 {lat.p99 * 1e6:.0f} us, max "
        f"{lat.max * 1e6:.0f} us; deadline misses {s.deadline_misses}"
        + (f"; {result.scheduling}" if result.scheduling else ""),
        f"bytes per sample {per:.1f}: link occupancy "
        f"{link_occupancy(per, ts, 115200):.1%} at 115200 baud, "
        f"{link_occupancy(per, ts, 1_000_000):.1%} at 1000000 (x 8 bits / Ts)",
    ]
    lines.append(f"stop frame (0 V): {result.stop}; stale or repeated frames answered without "
                 f"a step: board {(s.board or {}).get('duplicates', '?')}, stale answers "
                 f"{s.stale_answers}, repeated {s.repeated_replies}, out of order "
                 f"{s.out_of_order}")
    if result.error:
        lines.append(f"run ended ({result.ended}): {result.error}")
    lines += result.comparison.lines()
    lines.append(f"max |du| vs in-process library {result.run.scalar}: "
                 f"{max(result.comparison['u_x'].max_abs, result.comparison['u_l'].max_abs):.3g}"
                 f" V ({'identical' if result.identical else 'DIFFERENT'})")
    return lines

