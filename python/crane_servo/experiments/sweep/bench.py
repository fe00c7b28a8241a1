"""Throughput of the closed loop, the ways it can be run (``crane-servo sweep-bench``).

One *scenario-step* is one controller step plus one plant sample. Measured, on the same
scenarios (the paper's four trips, stick-slip plant, encoder noise):

- the compiled batch kernel in one plain process (:func:`crane_servo.experiments.batch.run_batch`);
- the same chunks on a Dask ``LocalCluster`` of 1 worker (its overhead against that process)
  and of ``workers`` workers (:func:`_throughput`);
- today's per-sample Python loop (:func:`crane_servo.experiments.paper.run_scenario`);
- the loop written the way users usually write it: ``scipy.integrate.solve_ivp`` over every
  sample, and python-control's ``input_output_response`` over every sample, both on the
  plant's own right-hand side (tanh friction: a smooth ODE those integrators can take);
- memory per 1,000 scenarios in flight (peak RSS growth of a 1,000-scenario batch).
"""

from __future__ import annotations

import contextlib
import os
import resource
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any, Callable, Iterator

import numpy as np

from ...controller.binding import LibraryController
from ...design.gains import Gains
from ...model.trips import paper_trips
from ...sim.options import PlantOptions
from ...sim.plant import CranePlant
from ..paper import Scenario, run_scenario

__all__ = ["bench_scenarios", "run_bench"]

_STEPS = 4 * 1400  # samples of the paper's four trips
_ROUNDS = 16  # of the interleaved process / 1-worker measurements: short, so the drift cancels


def bench_scenarios(n: int, offset: int = 0) -> list[Scenario]:
    """``n`` noisy stick-slip scenarios of the paper's trips (each its own noise seed)."""
    return [Scenario(f"bench-{i}", k_theta=0.2 if i % 2 else 0.0,
                     plant_options=PlantOptions(noise_std=(0.3, 0.3, 0.3), seed=i),
                     initial_swing=(0.01 * ((i % 7) - 3) / 3, 0.0))
            for i in range(offset, offset + n)]


def _bench_chunk(start: int, stop: int) -> tuple[float, float]:
    """A Dask task: run scenarios ``start..stop-1`` of :func:`bench_scenarios`; its wall and
    CPU seconds (its own thread's: a worker's other threads are Dask's)."""
    from ..batch import run_batch
    from .runner import _gains

    gains = _gains()
    t0, c0 = time.perf_counter(), time.thread_time()
    run_batch(gains, bench_scenarios(stop - start, start))
    return time.perf_counter() - t0, time.thread_time() - c0


def _machine_busy() -> float:
    """CPU seconds this machine has been busy, all processes and cores (psutil)."""
    import psutil

    t = psutil.cpu_times()
    return t.user + t.nice + t.system + getattr(t, "irq", 0.0) + getattr(t, "softirq", 0.0)


def _user_loop(gains: Gains, samples: int, integrate: Callable[..., np.ndarray]) -> float:
    """Seconds per sample of the closed loop with ``integrate(plant, state, u, ts)``."""
    config = gains.config
    controller = LibraryController(config)
    plant = CranePlant(gains.crane, PlantOptions(friction_model="tanh"),
                       [0.05, 0.0, 0.25, 0.0, 0.0, 0.0])
    trip = paper_trips(gains.trajectories)[0]
    controller.reset(0.05, 0.25)
    controller.start_move(trip.x_target, trip.l_target, trip.zone)
    state = plant.state
    t0 = time.perf_counter()
    for _ in range(samples):
        y = plant.measure(state)
        u, _status = controller.step_voltages(float(y[0]), float(y[1]), float(y[2]))
        state = integrate(plant, state, plant.apply_limits(u), config.ts)
    return (time.perf_counter() - t0) / samples


def _solve_ivp_step(plant: CranePlant, state: np.ndarray, u: np.ndarray, ts: float) -> np.ndarray:
    from scipy.integrate import solve_ivp

    sol = solve_ivp(plant.derivatives, (0.0, ts), state, args=(u,), rtol=1e-6, atol=1e-9)
    return sol.y[:, -1]


def _control_step_factory() -> Callable[..., np.ndarray]:
    import control as ct

    cache: dict[int, Any] = {}

    def step(plant: CranePlant, state: np.ndarray, u: np.ndarray, ts: float) -> np.ndarray:
        sys = cache.get(id(plant))
        if sys is None:
            sys = ct.nlsys(lambda t, x, uu, params: plant.derivatives(t, x, uu), None,
                           inputs=2, states=6, name="crane")
            cache[id(plant)] = sys
        resp = ct.input_output_response(sys, [0.0, ts], np.column_stack([u, u]), X0=state,
                                        solve_ivp_kwargs={"rtol": 1e-6, "atol": 1e-9})
        return np.asarray(resp.states)[:, -1]

    return step


def _in_process(bounds: list[tuple[int, int]]) -> tuple[float, float]:
    """Wall and CPU seconds of the chunks run one after the other in this process."""
    t0, c0 = time.perf_counter(), time.thread_time()
    for a, b in bounds:
        _bench_chunk(a, b)
    return time.perf_counter() - t0, time.thread_time() - c0


def _on_cluster(client: Any, bounds: list[tuple[int, int]]) -> tuple[float, float, float]:
    """Wall seconds of the chunks as tasks on ``client``'s cluster; the tasks' own wall and
    CPU seconds summed."""
    t0 = time.perf_counter()
    tasks = client.gather([client.submit(_bench_chunk, a, b, pure=False) for a, b in bounds])
    return time.perf_counter() - t0, sum(t[0] for t in tasks), sum(t[1] for t in tasks)


@contextlib.contextmanager
def _worker_environment() -> Iterator[None]:
    """This process's environment with the variables Dask's nanny gives its workers
    (``distributed.nanny.pre-spawn-environ``: single-threaded BLAS, malloc trimming), so that
    a process spawned meanwhile differs from a worker only by Dask."""
    import dask
    import distributed  # noqa: F401  (its import loads the distributed.* configuration)

    extra = {k: str(v) for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()}
    saved = {k: os.environ.get(k) for k in extra}
    os.environ.update(extra)
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _throughput(out: dict, bounds: list[tuple[int, int]], steps: int, workers: int,
                print_line: Callable[[str], None]) -> None:
    """The chunks in one plain process, on a 1-worker and on a ``workers``-worker cluster.

    The speed of this machine's cores drifts by 10-20 % over seconds (a virtual machine on a
    shared host: a tight floating-point loop alone varies so), so two measurements taken one
    after the other compare the drift as much as Dask. The plain process and the 1-worker
    cluster (Dask's overhead) therefore take the chunks in rounds, back to back in
    alternating order, each figure the sum over the same rounds. The larger cluster takes all
    the chunks at once, as a sweep gives them.
    """
    from distributed import Client

    from .cluster import local_cluster

    rounds = [bounds[r::_ROUNDS] for r in range(min(_ROUNDS, len(bounds)))]
    wall = {0: 0.0, 1: 0.0}
    cpu = {0: 0.0, 1: 0.0}
    busy = 0.0
    # "one process" is a plain one: this process hosts the clusters' schedulers and clients,
    # whose event loops would take the interpreter lock from the chunks
    with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as plain, \
            local_cluster(1) if workers else contextlib.nullcontext() as cluster, \
            Client(cluster) if workers else contextlib.nullcontext() as client:
        with _worker_environment():  # spawned now: the environment a Dask worker gets
            plain.submit(_bench_chunk, 0, 2).result()
        if client is not None:
            client.run(_bench_chunk, 0, 2)  # the worker imports and designs before the clock
        for r, chunks in enumerate(rounds):
            for n in ((0, 1) if r % 2 == 0 else (1, 0)):
                if n == 0:
                    w, c = plain.submit(_in_process, chunks).result()
                elif client is not None:
                    w, b, c = _on_cluster(client, chunks)
                    busy += b
                else:
                    continue
                wall[n] += w
                cpu[n] += c
    out["single_process_steps_per_s"] = steps / wall[0]
    out["single_process_steps_per_cpu_s"] = steps / cpu[0]
    print_line(f"compiled batch kernel, one process: {steps / wall[0] / 1e6:.2f} M "
               f"scenario-steps/s ({steps // _STEPS} scenarios x {_STEPS} samples in "
               f"{wall[0]:.2f} s; {steps / cpu[0] / 1e6:.2f} M per CPU-second)")
    if not workers:
        return
    # the same chunks one after the other: the wall time beyond the tasks' own is Dask's
    # (scheduling, transfer); against the plain process, the whole difference
    out["dask_1_workers_steps_per_s"] = steps / wall[1]
    out["dask_1_workers_steps_per_cpu_s"] = steps / cpu[1]
    out["dask_overhead"] = wall[1] / busy - 1.0
    out["dask_overhead_vs_process"] = wall[1] / wall[0] - 1.0
    print_line(f"Dask LocalCluster, 1 worker: {steps / wall[1] / 1e6:.2f} M scenario-steps/s "
               f"({wall[1]:.2f} s; {steps / cpu[1] / 1e6:.2f} M per task CPU-second); "
               f"overhead {100 * out['dask_overhead']:+.1f} % over its tasks' time, "
               f"{100 * out['dask_overhead_vs_process']:+.1f} % against one process")
    if workers > 1:
        with local_cluster(workers) as cluster, Client(cluster) as client:
            client.run(_bench_chunk, 0, 2)
            m0 = _machine_busy()
            w, b, c = _on_cluster(client, bounds)
            # what the machine did besides the tasks' own threads: the cluster's servers (and
            # anything else running), which take their CPU from the tasks when cores are few
            rest = max(_machine_busy() - m0 - c, 0.0) / ((os.cpu_count() or 1) * w)
        key = f"dask_{workers}_workers"
        out[f"{key}_steps_per_s"] = steps / w
        out[f"{key}_steps_per_cpu_s"] = steps / c
        out[f"{key}_busy"] = b / (workers * w)
        out[f"{key}_other_cpu"] = rest
        print_line(f"Dask LocalCluster, {workers} workers: {steps / w / 1e6:.2f} M "
                   f"scenario-steps/s ({w:.2f} s; {steps / c / 1e6:.2f} M per task CPU-second; "
                   f"workers busy {100 * b / (workers * w):.0f} % of the time; the machine "
                   f"busy besides the tasks {100 * rest:.1f} %)")


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_bench(gains: Gains, scenarios: int = 2000, chunk: int = 125, workers: int = 2,
              user_samples: int = 100, memory_scenarios: int = 1000,
              print_line: Callable[[str], None] = print) -> dict:
    """Measure and print the throughput figures; return them as a dict.

    Parameters
    ----------
    gains : Gains
        The design.
    scenarios : int
        Scenarios of the batch measurements (each 5,600 scenario-steps).
    chunk : int
        Scenarios per task.
    workers : int
        Workers of the second local cluster (0: skip the Dask measurements).
    user_samples : int
        Samples of the per-sample solve_ivp / python-control loops.
    memory_scenarios : int
        Size of the batch whose memory is measured (scaled to 1,000: the kernel's buffers
        and the controllers grow linearly with the batch).
    print_line : callable
        Where the lines go.
    """
    from ..batch import run_batch

    out: dict[str, Any] = {"scenarios": scenarios, "chunk": chunk}
    load0 = os.getloadavg()[0]
    bounds = [(s, min(s + chunk, scenarios)) for s in range(0, scenarios, chunk)]
    steps = scenarios * _STEPS
    run_batch(gains, bench_scenarios(2))  # load the library, warm the caches
    rss0 = _rss_mb()  # before any large batch: the peak growth is the batch's
    run_batch(gains, bench_scenarios(memory_scenarios))
    out["memory_mb_per_1000"] = max(_rss_mb() - rss0, 0.0) * 1000 / memory_scenarios
    print_line(f"memory per 1,000 scenarios in flight: {out['memory_mb_per_1000']:.1f} MB peak "
               f"RSS growth (a batch of {memory_scenarios}; process baseline {rss0:.0f} MB)")
    _throughput(out, bounds, steps, workers, print_line)
    t0 = time.perf_counter()
    ref = run_scenario(gains, bench_scenarios(1)[0])
    python_loop = (time.perf_counter() - t0) / len(ref.trace)
    out["python_loop_steps_per_s"] = 1.0 / python_loop
    print_line(f"per-sample Python loop (run_scenario): {1 / python_loop:,.0f} scenario-steps/s "
               f"({python_loop * 1e6:.0f} us per step)")
    ivp = _user_loop(gains, user_samples, _solve_ivp_step)
    out["solve_ivp_steps_per_s"] = 1.0 / ivp
    print_line(f"solve_ivp per sample: {1 / ivp:,.0f} scenario-steps/s ({ivp * 1e6:.0f} us per "
               f"step, {ivp / python_loop:.1f}x the Python loop)")
    try:
        step = _control_step_factory()
    except ImportError:  # python-control is a test dependency, not a runtime one
        print_line("python-control input_output_response per sample: not measured "
                   "(pip install control)")
    else:
        ctl = _user_loop(gains, user_samples, step)
        out["python_control_steps_per_s"] = 1.0 / ctl
        print_line(f"python-control input_output_response per sample: {1 / ctl:,.0f} "
                   f"scenario-steps/s ({ctl * 1e6:.0f} us per step, {ctl / python_loop:.1f}x "
                   f"the Python loop)")
    load = os.getloadavg()[0]
    out["load_average"] = [load0, load]
    print_line(f"machine load (1-min average) at start / end: {load0:.1f} / {load:.1f} on "
               f"{os.cpu_count()} cores (the figures assume a quiet machine)")
    return out
