"""Parity between controller implementations: the same measurements in, voltages compared.

A measurement stream is recorded once from a closed-loop run (the paper's four trips on the
simulated crane); every implementation then replays that stream open-loop, so differences in
the voltages come from the controllers alone, not from diverging plants.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..types.config import ControllerConfig, CorrectionMode
from ..design.gains import Gains
from .closed_loop import Backend, make_controller
from .paper import Scenario, run_scenario
from ..model.trips import Trip, paper_trips

__all__ = ["MeasurementStream", "record_stream", "replay", "ParityResult", "compare", "Event",
           "full_script", "replay_signals", "signal_differences", "INT_SIGNALS"]


@dataclass(frozen=True)
class MeasurementStream:
    """Measurements of a run and the moves they belong to.

    Attributes
    ----------
    y : numpy.ndarray
        ``(n, 3)``: y_x, y_l, y_theta per sample.
    trips : tuple of Trip
        The moves; each lasts ``n_final + n_correction`` samples, back to back.
    x0, l0 : float
        Reset positions of the controller.
    u : numpy.ndarray
        ``(n, 2)`` voltages of the recording run (for reference).
    """

    y: np.ndarray
    trips: tuple[Trip, ...]
    x0: float
    l0: float
    u: np.ndarray


def record_stream(gains: Gains, backend: Backend = "python",
                  scenario: Scenario | None = None) -> MeasurementStream:
    """Record the measurements of a closed-loop run (the paper's swing-control run by default,
    with the paper's t_p correction)."""
    scenario = scenario or Scenario("swing_control", trips=tuple(paper_trips(gains.trajectories)),
                                    correction=CorrectionMode.PAPER)
    run = run_scenario(gains, scenario, backend=backend)
    t = run.trace
    y = np.column_stack([t["y_x"], t["y_l"], t["y_theta"]])
    trips = scenario.trips or tuple(paper_trips(gains.trajectories))
    return MeasurementStream(y=y, trips=tuple(trips), x0=float(t["x"][0]),
                             l0=float(t["l"][0]), u=np.column_stack([t["u_x"], t["u_l"]]))


def replay(config: ControllerConfig, stream: MeasurementStream, backend: Backend = "library",
           scalar: str = "double") -> np.ndarray:
    """Feed a recorded stream to a controller open-loop and return its voltages ``(n, 2)``."""
    controller = make_controller(config, backend, scalar)
    controller.reset(stream.x0, stream.l0)
    n_trip = config.n_final + config.n_correction
    u = np.zeros((stream.y.shape[0], 2))
    for i, trip in enumerate(stream.trips):
        controller.start_move(trip.x_target, trip.l_target, trip.zone)
        rows = slice(i * n_trip, (i + 1) * n_trip)
        step_many = getattr(controller, "step_many", None)
        if step_many is not None:
            u[rows] = step_many(stream.y[rows])
        else:
            for k in range(rows.start, min(rows.stop, stream.y.shape[0])):
                u[k], _ = controller.step_voltages(*map(float, stream.y[k]))
    return u


@dataclass(frozen=True)
class ParityResult:
    """Largest voltage differences between implementations on one stream [V]."""

    samples: int
    double_vs_twin: float
    float_vs_twin: float
    float_vs_double: float
    fixed_vs_double: float

    def lines(self) -> Sequence[str]:
        """Return a human-readable report."""
        return [f"parity over {self.samples} samples (4 trips, recorded closed-loop stream):",
                f"  library double vs Python twin: max |du| = {self.double_vs_twin:.3e} V",
                f"  library float  vs Python twin: max |du| = {self.float_vs_twin:.3e} V",
                f"  library float  vs double:      max |du| = {self.float_vs_double:.3e} V",
                f"  library fixed  vs double:      max |du| = {self.fixed_vs_double:.3e} V"]


def compare(gains: Gains, stream: MeasurementStream | None = None) -> ParityResult:
    """Replay one stream through the twin and the library in double, float and fixed point
    (the paper's configuration: its t_p correction, as the stream was recorded)."""
    stream = stream or record_stream(gains)
    config = gains.config.replace(correction=CorrectionMode.PAPER)
    twin = replay(config, stream, "python")
    lib_d = replay(config, stream, "library", "double")
    lib_f = replay(config, stream, "library", "float")
    lib_q = replay(config, stream, "library", "fixed")
    return ParityResult(samples=stream.y.shape[0],
                        double_vs_twin=float(np.max(np.abs(lib_d - twin))),
                        float_vs_twin=float(np.max(np.abs(lib_f - twin))),
                        float_vs_double=float(np.max(np.abs(lib_f - lib_d))),
                        fixed_vs_double=float(np.max(np.abs(lib_q - lib_d))))


# ---- every signal over a stream with idle, fault, reset and external-reference segments ------

#: Integer signals: compared exactly for every scalar.
INT_SIGNALS: tuple[str, ...] = ("status", "sample", "phase", "faults", "flags")


@dataclass(frozen=True)
class Event:
    """One command of a parity script.

    Attributes
    ----------
    kind : {"reset", "move", "step", "reference"}
        ``reset(x0, l0)``, ``start_move(x, l, zone)``, a step with measurements ``y``, or a
        step tracking the external reference sample ``reference`` (``cs_step_with_reference``).
    args : tuple of float
        ``(x0, l0)``, ``(x_target, l_target, zone)`` or the measurements ``(y_x, y_l, y_theta)``.
    reference : ReferenceSample or None
        The sample of a ``"reference"`` step.
    """

    kind: str
    args: tuple[float, ...]
    reference: Any = None


def full_script(config: ControllerConfig, stream: MeasurementStream) -> list[Event]:
    """The recorded four trips with every path parity must cover around them.

    Idle steps after a reset (the index counts while holding), a move started while idle, a
    NaN measurement during a move (latched, then good measurements still fault), a reset in the
    middle of a move, a rope out of range in the correction phase, a swing beyond the limit
    while idle, and an external-reference segment that ends where the next move starts; the
    four trips themselves are replayed whole.
    """
    from ..controller.twin import ReferenceSample

    n_trip = config.n_final + config.n_correction
    trip_rows = [stream.y[i * n_trip:(i + 1) * n_trip] for i in range(len(stream.trips))]
    x0, l0 = stream.x0, stream.l0
    ev: list[Event] = [Event("reset", (x0, l0))]

    def steps(rows: np.ndarray) -> None:
        ev.extend(Event("step", tuple(float(v) for v in row)) for row in rows)

    def move(trip: Trip) -> None:
        ev.append(Event("move", (trip.x_target, trip.l_target, int(trip.zone))))

    def idle(n: int, y: np.ndarray, wobble: float = 2e-3) -> None:
        # held measurements with a small swing, so dtheta and the disturbance are not zero
        steps(np.array([[y[0], y[1], wobble * np.sin(0.7 * k)] for k in range(n)]))

    t1, t2, t3, t4 = stream.trips[:4]
    idle(25, stream.y[0])                       # idle after reset: index 0, 1, 2, ...
    move(t1)                                    # a move started while idle
    steps(trip_rows[0])
    idle(7, trip_rows[0][-1])                   # after a finished move: 1400, 1401, ...
    move(t2)
    steps(trip_rows[1][:300])
    bad = trip_rows[1][300].copy()
    bad[1] = np.nan                             # NaN rope length during the motion phase
    steps(bad[None, :])
    steps(trip_rows[1][301:304])                # latched: good measurements still fault
    ev.append(Event("reset", (x0, l0)))         # reset in the middle of the (aborted) move
    idle(3, stream.y[0])
    ev.append(Event("reset", (t1.x_target, t1.l_target)))  # where trip 1 ended
    move(t2)
    steps(trip_rows[1])
    move(t3)
    steps(trip_rows[2][:1000])                  # into the correction phase
    bad = trip_rows[2][1000].copy()
    bad[1] = config.rope_max + 0.05             # rope out of range
    steps(bad[None, :])
    steps(trip_rows[2][1001:1003])
    ev.append(Event("reset", (t2.x_target, t2.l_target)))
    move(t3)
    steps(trip_rows[2])
    # an external reference: a short cosine excursion of the travel reference from the end of
    # trip 3, swing damping on in its first half; the next move plans from where it ends
    end = trip_rows[2][-1]
    p0 = float(t3.x_target)
    n_ext = 120
    amp = float(np.copysign(2e-3, t4.x_target - p0))  # toward trip 4's target: it still fits
    for k in range(n_ext):
        w = np.pi / (n_ext * config.ts)
        p = p0 + 0.5 * amp * (1.0 - np.cos(w * k * config.ts))
        v = 0.5 * amp * w * np.sin(w * k * config.ts)
        a = 0.5 * amp * w * w * np.cos(w * k * config.ts)
        ref = ReferenceSample(float(p), float(v), float(t3.l_target), 0.0, float(a), 0.0,
                              phase=1, swing_damping=k < n_ext // 2)
        ev.append(Event("reference", (float(end[0]), float(end[1]),
                                      float(2e-3 * np.sin(0.3 * k))), ref))
    move(t4)
    steps(trip_rows[3])
    idle(10, trip_rows[3][-1])
    bad = trip_rows[3][-1].copy()
    bad[2] = config.swing_limit + 0.01          # swing beyond the limit while idle
    steps(bad[None, :])
    ev.append(Event("reset", (t4.x_target, t4.l_target)))
    idle(3, trip_rows[3][-1])
    return ev


def _library_reference_step(controller: Any, ref: Any, y: tuple[float, ...]) -> int:
    """``cs_step_with_reference_*`` on a LibraryController (status; the signals are read after)."""
    from ..controller.binding import load

    ffi, lib = load()
    io = "d" if controller.scalar in ("double", "fixed") else "f"
    sfx = {"double": "d", "float": "f", "fixed": "q"}[controller.scalar]
    c_ref = ffi.new(f"cs_reference_{io} *")
    c_ref.x_r = [ref.x_rm, ref.v_xrm, ref.l_rm, ref.v_lrm]
    c_ref.a_r = [ref.a_xr, ref.a_lr]
    c_ref.phase = int(ref.phase)
    c_ref.swing_damping = int(bool(ref.swing_damping))
    u = ffi.new(f"{'double' if io == 'd' else 'float'}[2]")
    return int(getattr(lib, f"cs_step_with_reference_{sfx}")(controller._handle, c_ref, *y, u))


def replay_signals(config: ControllerConfig, events: Sequence[Event],
                   backend: Backend = "library", scalar: str = "double") -> dict[str, np.ndarray]:
    """Run a script and return every signal of every step, plus its status, as arrays.

    Returns
    -------
    dict
        ``{name: (n_steps,) array}`` for ``"status"`` and every signal name.
    """
    from ..types.config import Status
    from ..controller.twin import SIGNAL_NAMES

    controller = make_controller(config, backend, scalar)
    rows: list[dict[str, Any]] = []
    for event in events:
        if event.kind == "reset":
            controller.reset(*event.args)
        elif event.kind == "move":
            x, l, zone = event.args
            controller.start_move(x, l, int(zone))  # type: ignore[arg-type]
        elif event.kind == "step":
            _, signals = controller.step(*event.args)
            rows.append({"status": int(controller.last_status), **signals})
        elif event.kind == "reference":
            if backend == "python":
                _, signals = controller.step_with_reference(  # type: ignore[attr-defined]
                    event.reference, *event.args)
                status = int(controller.last_status)  # type: ignore[attr-defined]
            else:
                status = _library_reference_step(controller, event.reference, event.args)
                signals = controller.signals()  # type: ignore[attr-defined]
                status = int(Status.FAULT) if status == Status.FAULT else status
            rows.append({"status": status, **signals})
        else:
            raise ValueError(f"unknown event {event.kind!r}")
    names = ("status", *SIGNAL_NAMES)
    return {name: np.array([row[name] for row in rows],
                           dtype=np.int64 if name in INT_SIGNALS else float)
            for name in names}


def signal_differences(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict[str, float]:
    """Largest ``|a - b|`` per signal (NaN in both counts as equal; NaN in one as inf)."""
    out: dict[str, float] = {}
    for name, values in a.items():
        other = b[name]
        both_nan = np.isnan(values.astype(float)) & np.isnan(other.astype(float))
        diff = np.abs(values.astype(float) - other.astype(float))
        diff = np.where(both_nan, 0.0, np.where(np.isnan(diff), np.inf, diff))
        out[name] = float(diff.max()) if diff.size else 0.0
    return out
