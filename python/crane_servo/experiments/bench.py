"""Benchmarks that print their figures (``crane-servo bench``); no timed assertions anywhere.

Figures: the C++ step in ns (double, float, fixed point; ``cs_step_many`` over a recorded
stream, so the binding's cost is amortised away), one binding call (``cs_step`` through
cffi), the Python twin step in µs, their ratio, one closed-loop run with and without
recording the signals (``step`` vs ``step_voltages``), and the real-time factor of the full
paper experiment (two runs of four trips) with each plant integrator.
"""

from __future__ import annotations

import dataclasses
import time
from functools import partial
from typing import Callable, Sequence

from ..types.config import ControllerConfig
from ..design.gains import Gains, design
from .closed_loop import run_loop
from .paper import paper_experiment, paper_scenarios
from .parity import MeasurementStream, record_stream, replay
from ..sim.options import PlantOptions

__all__ = ["run_benchmarks"]


def best_of(fn: Callable[[], object], repeat: int) -> float:
    """Return the shortest wall time of ``repeat`` calls of ``fn`` [s]."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def _paper_config(gains: Gains) -> ControllerConfig:
    """The configuration the stream was recorded with: the paper's swing-control run."""
    return paper_scenarios()[0].controller_config(gains)


def _step_many_ns(gains: Gains, stream: MeasurementStream, scalar: str, repeat: int) -> float:
    """C++ step time: ``cs_step_many`` over the stream, one call per trip."""
    from ..controller.binding import LibraryController

    config = _paper_config(gains)
    ctl = LibraryController(config, scalar)  # type: ignore[arg-type]
    n_trip = config.n_final + config.n_correction
    trips = [(trip, stream.y[i * n_trip:(i + 1) * n_trip]) for i, trip in enumerate(stream.trips)]

    def run() -> None:
        ctl.reset(stream.x0, stream.l0)
        for trip, y in trips:
            ctl.start_move(trip.x_target, trip.l_target, trip.zone)
            ctl.step_many(y)

    return best_of(run, repeat) / stream.y.shape[0] * 1e9


def _binding_call_ns(gains: Gains, stream: MeasurementStream, repeat: int) -> float:
    from ..controller.binding import LibraryController

    ctl = LibraryController(_paper_config(gains))
    trip = stream.trips[0]
    lib_step, handle, u = ctl._fn["step"], ctl._handle, ctl._u  # the bare cffi call
    rows = [tuple(map(float, r)) for r in stream.y[:1000]]

    def calls() -> None:
        for y in rows:
            lib_step(handle, y[0], y[1], y[2], u)

    ctl.reset(stream.x0, stream.l0)
    ctl.start_move(trip.x_target, trip.l_target, trip.zone)
    return best_of(calls, repeat) / len(rows) * 1e9


def _loop(gains: Gains, record: bool) -> None:
    """One run of the four trips: library controller on the RK4 plant."""
    from ..controller.binding import LibraryController
    from ..model.trips import paper_trips
    from ..sim.plant import CranePlant

    start, c = gains.trajectories, _paper_config(gains)
    plant = CranePlant(gains.crane, PlantOptions(),
                       [start.travel.start, 0.0, start.hoist.start, 0.0, 0.0, 0.0])
    run_loop(plant, LibraryController(c), paper_trips(start), ts=c.ts, n_final=c.n_final,
             n_correction=c.n_correction, reset=(start.travel.start, start.hoist.start),
             record=record)


def run_benchmarks(quick: bool = False) -> Sequence[str]:
    """Run every benchmark and return the report lines."""
    repeat = 3 if quick else 7
    gains = design()
    stream = record_stream(gains, backend="library")
    n = stream.y.shape[0]
    lines = [f"benchmarks ({n} controller steps per stream, best of {repeat})"]

    step_ns = {}
    for scalar in ("double", "float", "fixed"):
        step_ns[scalar] = _step_many_ns(gains, stream, scalar, repeat)
        lines.append(f"  C++ step, {scalar:<6} (cs_step_many):   {step_ns[scalar]:9.1f} ns")
    call_ns = _binding_call_ns(gains, stream, repeat)
    lines.append(f"  one binding call (cffi cs_step_d):   {call_ns:9.1f} ns")
    twin_us = best_of(partial(replay, _paper_config(gains), stream, "python"),
                      max(1, repeat // 3)) / n * 1e6
    lines.append(f"  Python twin step:                    {twin_us:9.2f} us")
    ratio = twin_us * 1e3 / step_ns["double"]
    lines.append(f"  twin / C++ double step:              {ratio:9.0f} x")
    for record in (True, False):
        wall = best_of(partial(_loop, gains, record), max(1, repeat // 3))
        label = "step (signals)" if record else "step_voltages"
        lines.append(f"  closed loop, {label:<14}:         {wall / n * 1e6:9.2f} us per sample")

    simulated = 2 * n * gains.ts
    for integrator in ("rk4", "solve_ivp"):
        if quick and integrator == "solve_ivp":
            continue
        options = dataclasses.replace(PlantOptions(), integrator=integrator)
        wall = best_of(partial(paper_experiment, gains, plant_options=options), 1)
        lines.append(f"  paper experiment, {integrator:<9} plant: {wall:7.2f} s wall for "
                     f"{simulated:.0f} s simulated = {simulated / wall:6.1f}x real time")
    return lines


if __name__ == "__main__":  # pragma: no cover
    for line in run_benchmarks():
        print(line)
