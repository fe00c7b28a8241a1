"""The closed loop: any plant and any controller, sample by sample, over a list of moves.

:func:`run_loop` needs of the plant only :class:`Plant` (its state, a measurement, a step
under held voltages) and of the controller only :class:`Controller` (reset, start a move, a
step), so the simulated crane (:class:`crane_servo.sim.plant.CranePlant`), another
simulator, or a link to a real crane, and the C++ library or the Python twin
(:func:`make_controller`) or a controller of one's own, all run through the same loop.
The paper's runs on the simulated crane are :mod:`crane_servo.experiments.paper`.

Each sample: read the plant's state (for the trace), measure, step the controller, hold
its voltages over ``ts`` on the plant. A loop that records gets a :class:`Trace` row per
sample and the figures of every trip; one that does not uses the controller's
:meth:`Controller.step_voltages` (no signal dict: the fast path).

A plant of one's own is a few lines, e.g. a wrapper that logs what the loop applies::

    class Logged:
        def __init__(self, plant): self.plant, self.applied = plant, []
        @property
        def state(self): return self.plant.state
        def measure(self): return self.plant.measure()
        def step(self, u, ts): self.applied.append(u); return self.plant.step(u, ts)

    result = run_loop(Logged(plant), controller, trips, ts=0.01, n_final=900,
                      n_correction=500, reset=(0.05, 0.25))
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Literal, Mapping, Protocol, Sequence

import numpy as np

from ..types.config import ControllerConfig, HoistZone, Status
from ..errors import ConfigError
from ..model.trips import Trip
from .metrics import TripMetrics, trip_metrics
from .trace import PLANT_COLUMNS, Trace

__all__ = ["Backend", "Controller", "LoopResult", "Plant", "ProgressFn", "make_controller",
           "run_loop"]

#: Which implementation runs the controller: the C++ library through the C ABI, or the
#: Python twin.
Backend = Literal["library", "python"]
#: ``progress(name, samples_done, samples_total)``, called now and then.
ProgressFn = Callable[[str, int, int], None]


class Plant(Protocol):
    """What the loop needs of a plant (simulated, or a link to a real crane).

    ``state`` is ``[x, v_x, l, v_l, theta, omega]`` (:data:`~crane_servo.sim.plant.STATE_NAMES`;
    metres, m/s, radians, rad/s): the truth for the trace and the trip figures (a real crane
    gives its best knowledge, NaN where it has none). ``measure()`` returns
    ``[y_x, y_l, y_theta]`` [m, m, rad] as the controller receives them (e.g. through
    :class:`~crane_servo.sim.encoders.Encoders`); ``step(u, ts)`` holds the voltages
    ``u = [u_x, u_l]`` [V] for ``ts`` seconds.
    """

    @property
    def state(self) -> np.ndarray:
        """The true state ``[x, v_x, l, v_l, theta, omega]`` (NaN where it is unknown)."""
        ...

    def measure(self) -> np.ndarray:
        """Return the measurement ``[y_x, y_l, y_theta]`` [m, m, rad] of this sample."""
        ...

    def step(self, u: np.ndarray, ts: float) -> Any:
        """Hold the voltages ``u = [u_x, u_l]`` [V] for ``ts`` seconds."""
        ...


class Controller(Protocol):
    """What the loop needs of a controller (library, Python twin, or one's own).

    ``step`` returns the voltages and the step's signals: a mapping with exactly the keys of
    :data:`~crane_servo.experiments.trace.SIGNAL_COLUMNS` (a recording loop refuses others);
    ``step_voltages`` is the same step returning only the voltages and the status.
    """

    def reset(self, x0: float, l0: float) -> None:
        """Start at travel position ``x0`` [m] and rope length ``l0`` [m], at rest."""
        ...

    def start_move(self, x_target: float, l_target: float, zone: HoistZone = ...) -> None:
        """Plan a trip to ``(x_target, l_target)`` [m] with the hoist in ``zone``."""
        ...

    def step(self, y_x: float, y_l: float,
             y_theta: float) -> tuple[np.ndarray, Mapping[str, Any]]:
        """One sample: return the voltages ``[u_x, u_l]`` [V] and the step's signals."""
        ...

    def step_voltages(self, y_x: float, y_l: float,
                      y_theta: float) -> tuple[np.ndarray, Status]:
        """One sample: return the voltages ``[u_x, u_l]`` [V] and the step's status."""
        ...


def make_controller(config: ControllerConfig, backend: Backend = "library",
                    scalar: str = "double") -> Controller:
    """Return a controller of the given backend, configured.

    Parameters
    ----------
    config : ControllerConfig
        Configuration to run.
    backend : {"library", "python"}
        The C++ library through the C ABI, or the Python twin.
    scalar : str
        The library's scalar type (``"double"``, ``"float"``, ...); the twin is double only.
    """
    if backend == "library":
        from ..controller.binding import LibraryController
        return LibraryController(config, scalar)  # type: ignore[arg-type]
    if backend == "python":
        if scalar != "double":
            raise ConfigError("the Python twin runs in double only")
        from ..controller.twin import TwinController
        return TwinController(config)
    raise ConfigError(f"unknown backend {backend!r} (library or python)")


@dataclass
class LoopResult:
    """What a loop produced.

    Attributes
    ----------
    trace : Trace or None
        One row per sample (None if the loop did not record).
    trips : list of TripMetrics
        The figures of every trip (empty if the loop did not record).
    final_state : numpy.ndarray
        The plant's state after the last step.
    first_fault : int or None
        Sample index ``k`` of the first step the controller answered with a fault.
    """

    trace: Trace | None
    trips: list[TripMetrics]
    final_state: np.ndarray
    first_fault: int | None


def run_loop(plant: Plant, controller: Controller, trips: Sequence[Trip], *, ts: float,
             n_final: int, n_correction: int, reset: tuple[float, float] | None = None,
             record: bool = True, progress: ProgressFn | None = None,
             name: str = "loop") -> LoopResult:
    """Close the loop between ``controller`` and ``plant`` for the moves ``trips``.

    Parameters
    ----------
    plant : Plant
        The crane.
    controller : Controller
        The controller; reset once, then one :meth:`~Controller.start_move` per trip.
    trips : sequence of Trip
        The moves, back to back, ``n_final + n_correction`` samples each.
    ts : float
        Sample time [s].
    n_final, n_correction : int
        t_f and t_p in samples (the trip figures tell motion from correction by t_f).
    reset : (float, float), optional
        ``(x0, l0)`` to reset the controller at; default: the plant's first measurement,
        as on a real crane.
    record : bool
        Record a trace row per sample and the trips' figures (``Controller.step``), or only
        run (``Controller.step_voltages``).
    progress : callable, optional
        Called as ``progress(name, samples_done, samples_total)`` every 200 samples.
    name : str
        Name passed to ``progress``.

    Raises
    ------
    crane_servo.experiments.trace.TraceError
        If a recording loop gets signals that are not the trace's columns.
    """
    n_trip = n_final + n_correction
    total = n_trip * len(trips)
    if reset is None:
        y0 = plant.measure()
        reset = (float(y0[0]), float(y0[1]))
    controller.reset(*reset)
    trace = Trace(total) if record else None
    metrics: list[TripMetrics] = []
    first_fault: int | None = None
    k = 0
    for trip in trips:
        controller.start_move(trip.x_target, trip.l_target, trip.zone)
        first = k
        for j in range(n_trip):
            if trace is not None:
                state = plant.state
                y = plant.measure()
                u, signals = controller.step(float(y[0]), float(y[1]), float(y[2]))
                row = dict(signals)
                row.update(zip(PLANT_COLUMNS, state))
                row.update(trip=trip.number, k=k, j=j, t=k * ts)
                trace.append(row)
                faulted = bool(signals["faults"])
            else:
                y = plant.measure()
                u, status = controller.step_voltages(float(y[0]), float(y[1]), float(y[2]))
                faulted = status == Status.FAULT
            if faulted and first_fault is None:
                first_fault = k
            plant.step(u, ts)
            if progress is not None and k % 200 == 0:
                progress(name, k, total)
            k += 1
        if trace is not None:
            rows = trace.rows(np.arange(len(trace)) >= first)
            metrics.append(trip_metrics(trip, rows, plant.state, n_final))
    if progress is not None:
        progress(name, total, total)
    return LoopResult(trace=trace, trips=metrics, final_state=np.asarray(plant.state),
                      first_fault=first_fault)
