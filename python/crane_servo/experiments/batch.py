"""The compiled batched closed loop: N scenarios of the paper's kind stepped together.

:func:`run_batch` runs a list of :class:`~crane_servo.experiments.paper.Scenario` in the
compiled kernel of ``libcrane_servo_sim`` (``src/sim/``, ``crane_servo_sim.h``): per sample,
every scenario's encoders, one ``cs_step_batch_d`` over all their controllers (the C++
library), then every plant over the zero-order hold, with the trip figures accumulated on the
way. The plant is :class:`~crane_servo.sim.plant.CranePlant` written again in C++ operation
for operation (stick-slip friction with its event location, tanh friction or none, locks,
saturation, PWM, encoder quantisation and noise) and built with ``-ffp-contract=off``, so
the :class:`~crane_servo.experiments.metrics.TripMetrics` of every scenario are bit-identical
to :func:`~crane_servo.experiments.paper.run_scenario`'s, the readable reference path
(``tests/python/test_batch_plant.py``). Encoder noise comes from the same
:func:`numpy.random.default_rng` stream as :class:`~crane_servo.sim.encoders.Encoders`
(the kernel draws it from each scenario's generator through numpy's exported
``random_standard_normal``).

What the kernel does not do: the ``solve_ivp`` integrator (use
:func:`~crane_servo.experiments.paper.run_scenario`), the ``float`` and fixed-point
controllers (it steps the ``double`` one) and traces (it keeps only the figures; re-run a
scenario singly for its trace).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Sequence

import cffi
import numpy as np

from ..controller.binding import LibraryController, library_path, load
from ..types.config import ControllerConfig
from ..design.gains import Gains
from ..errors import ConfigError, CraneServoError
from .metrics import TripMetrics
from ..model.trips import Trip, paper_trips
from ..sim.plant import CranePlant

__all__ = ["BatchResult", "STATUS_NAMES", "compiled_step", "load_sim", "pairwise_sum",
           "plant_struct_values", "run_batch", "sim_library_path"]

#: ``cs_sim_state.status`` values.
STATUS_NAMES = {0: "running", 1: "done", 2: "plant_error", 3: "controller_error"}
_SIM_LIB = "libcrane_servo_sim.so"


def sim_library_path() -> Path:
    """Return ``libcrane_servo_sim``: ``$CRANE_SERVO_SIM_LIBRARY``, else next to the C library.

    Raises
    ------
    CraneServoError
        If it is not found.
    """
    env = os.environ.get("CRANE_SERVO_SIM_LIBRARY")
    path = Path(env) if env else library_path().resolve().parent / _SIM_LIB
    if not path.is_file():
        raise CraneServoError(f"the compiled batch plant {path} was not found: build the "
                              f"crane_servo_sim target or set CRANE_SERVO_SIM_LIBRARY")
    return path


def _header() -> str:
    lib = library_path().resolve().parent
    for path in (lib / "include" / "crane_servo" / "crane_servo_sim.h",
                 Path(__file__).resolve().parents[3] / "src" / "sim" / "crane_servo_sim.h"):
        if path.is_file():
            text = path.read_text()
            body = text.split("/* cffi:begin */", 1)[1].split("/* cffi:end */", 1)[0]
            return body.replace("CS_SIM_API ", "")
    raise CraneServoError("crane_servo_sim.h was not found next to the package")


@lru_cache(maxsize=None)
def load_sim() -> tuple[cffi.FFI, Any]:
    """Return ``(ffi, lib)`` of the compiled batch plant, loading it (after the C library)."""
    load()  # the C library first: the kernel binds to the very copy the controllers live in
    ffi = cffi.FFI()
    ffi.cdef(_header())
    ffi.cdef("double random_standard_normal(void *bitgen_state);")  # numpy_standard_normal
    path = sim_library_path()
    try:
        lib = ffi.dlopen(str(path))
        lib.cs_sim_advance
    except (OSError, AttributeError) as exc:
        raise CraneServoError(f"{path} is not the crane_servo_sim library: "
                              f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
                              ) from None
    return ffi, lib


@lru_cache(maxsize=None)
def numpy_standard_normal() -> Any:
    """numpy's ``random_standard_normal(bitgen_t *)``, the draw behind
    ``Generator.standard_normal``, as the kernel's ``cs_sim_normal_fn``.

    ``numpy.random._generator`` exports it for code that extends numpy.random (numpy's own
    cffi example loads it this way); the kernel calls it on each noisy scenario's generator,
    three draws a sample, so that its noise is the stream the Python plant draws.
    """
    return _numpy_random().random_standard_normal


@lru_cache(maxsize=None)
def _numpy_random() -> Any:
    ffi, _ = load_sim()
    return ffi.dlopen(np.random._generator.__file__)  # kept: the pointer lives as long


def plant_struct_values(plant: CranePlant, ts: float) -> dict[str, Any]:
    """The ``cs_sim_plant`` fields of a plant: the very floats its Python code computes with.

    Raises
    ------
    ConfigError
        For the ``solve_ivp`` integrator (the kernel integrates with RK4 only).
    """
    o = plant.options
    if o.integrator != "rk4":
        raise ConfigError("the compiled batch plant integrates with RK4 only; run "
                          "integrator='solve_ivp' through experiments.paper.run_scenario")
    dyn = plant._dynamics
    p = plant.params
    values: dict[str, Any] = dict(dyn.constants)
    lim = float(p.u_max)
    step = float(o.pwm_step)
    values.update(u_max=lim, pwm_step=step,
                  pwm_top=step * math.floor(lim / step + 1e-12) if step > 0 else 0.0,
                  saturate=int(o.saturate), lock_travel=int(o.lock_travel),
                  lock_hoist=int(o.lock_hoist),
                  n_sub=max(1, math.ceil(ts / plant.rk4_step - 1e-9)))
    tr, ho = p.travel, p.hoist
    values["kinetic"] = [float(tr.alpha1), float(tr.alpha2), float(ho.alpha1),
                         float(ho.alpha2)]
    values["inertia"] = [float(tr.J), float(ho.J)]
    values["levels"] = [0.0] * 4
    values["v_stick"] = 0.0
    values["inv_eps"] = 0.0
    if plant._ss is not None:
        values["friction"] = 1
        values["levels"] = [v for pair in plant._ss.levels for v in pair]
        values["kinetic"] = [v for pair in plant._ss.kinetic for v in pair]
        values["v_stick"] = plant._ss.v_stick
    elif plant._tanh is not None:
        values["friction"] = 2
        values["kinetic"] = [v for pair in plant._tanh.levels for v in pair]
        values["inv_eps"] = plant._tanh.inv_eps
    else:
        values["friction"] = 0
    enc = plant.encoders
    values.update(quant_floor=int(enc.quantization == "floor"), noisy=int(enc._noisy),
                  resolution=enc.resolution.tolist(), zero=enc.zero.tolist(),
                  noise_std=enc.noise_std.tolist())
    return values


@dataclass
class BatchResult:
    """What the kernel found for one scenario.

    Attributes
    ----------
    trips : list of TripMetrics
        The figures of every completed trip (all of them unless ``status`` is an error).
    final_state : numpy.ndarray
        The plant state at the end (or where it stopped).
    faults : int
        OR of the controller's fault bits over the run.
    first_fault : int or None
        Sample of the first fault.
    status : str
        ``"done"``, ``"plant_error"`` (rope length <= 0 or a non-finite state: where
        :class:`~crane_servo.sim.plant.PlantError` stops ``run_scenario``) or
        ``"controller_error"`` (a controller call refused, e.g. the next move after a latched
        fault: where ``run_scenario`` raises a ``LibraryError``).
    samples : int
        Samples run.
    error : str
        The refused call's status name (``CS_ERR_...``), empty otherwise.
    """

    trips: list[TripMetrics]
    final_state: np.ndarray
    faults: int
    first_fault: int | None
    status: str
    samples: int
    error: str = ""


def _fill(ffi: cffi.FFI, target: Any, values: dict[str, Any]) -> None:
    for name, value in values.items():
        if isinstance(value, list):
            arr = getattr(target, name)
            for i, v in enumerate(value):
                arr[i] = v
        else:
            setattr(target, name, value)


def _controllers(configs: Sequence[ControllerConfig]) -> tuple[list[Any], list[int]]:
    """One ``double`` controller per configuration, in one block of aligned storage.

    Each distinct configuration is validated once by a :class:`LibraryController` (its errors
    are the binding's); the others of the same configuration are ``cs_init_d`` calls on its
    C configuration. Returns what must stay alive and the handles' addresses.
    """
    main_ffi, main_lib = load()
    size = int(main_lib.cs_storage_size_d())
    align = int(main_lib.cs_storage_align())
    stride = -(-size // align) * align
    raw = main_ffi.new("char[]", stride * len(configs) + align)
    base = int(main_ffi.cast("uintptr_t", raw))
    base += (-base) % align
    keep: list[Any] = [raw]
    first: dict[Any, LibraryController] = {}
    handles = []
    out = main_ffi.new("cs_controller_d **")
    for i, cfg in enumerate(configs):
        key: Any = cfg
        try:
            hash(cfg)
        except TypeError:  # a configuration with an unhashable field: no sharing
            key = id(cfg)
        proto = first.get(key)
        if proto is None:
            proto = first[key] = LibraryController(cfg)  # validates, names what it refuses
            keep.append(proto)
        status = main_lib.cs_init_d(main_ffi.cast("void *", base + i * stride), size,
                                    proto._c_config, out)
        proto._check(status)
        handles.append(int(main_ffi.cast("uintptr_t", out[0])))
    return keep, handles


def run_batch(gains: Gains, scenarios: Sequence[Any], block: int = 350) -> list[BatchResult]:
    """Run scenarios together in the compiled kernel; the same figures as ``run_scenario``.

    Parameters
    ----------
    gains : Gains
        The design (controller model, trajectories), as for
        :func:`~crane_servo.experiments.paper.run_scenario`.
    scenarios : sequence of Scenario
        What to run; they must share the number of trips, ``ts``, ``n_final`` and
        ``n_correction`` (each has its own plant, controller, trips' targets and noise).
    block : int
        Samples per kernel call (between calls Python can take a keyboard interrupt).

    Returns
    -------
    list of BatchResult
        One per scenario, in order.

    Raises
    ------
    ConfigError
        On scenarios that cannot share a batch, or an option the kernel does not implement.
    """
    if not scenarios:
        return []
    if isinstance(block, bool) or not isinstance(block, int) or block < 1:
        raise ConfigError(f"block must be an int >= 1, got {block!r}")
    ffi, lib = load_sim()
    n = len(scenarios)
    configs: list[ControllerConfig] = [s.controller_config(gains) for s in scenarios]
    c0 = configs[0]
    trips_of: list[list[Trip]] = [list(s.trips or paper_trips(gains.trajectories))
                                  for s in scenarios]
    n_trips = len(trips_of[0])
    for cfg, trips in zip(configs, trips_of):
        if (cfg.ts, cfg.n_final, cfg.n_correction) != (c0.ts, c0.n_final, c0.n_correction) \
                or len(trips) != n_trips:
            raise ConfigError("scenarios of one batch must share ts, n_final, n_correction "
                              "and the number of trips")
    ts, n_final, n_corr = float(c0.ts), int(c0.n_final), int(c0.n_correction)
    n_trip = n_final + n_corr
    start = gains.trajectories
    plants = ffi.new("cs_sim_plant[]", n)
    states = ffi.new("cs_sim_state[]", n)
    c_trips = ffi.new("cs_sim_trip[]", n * n_trips)
    storage, handles = _controllers(configs)
    ctl = ffi.new("void *[]", [ffi.cast("void *", h) for h in handles])
    rngs: list[np.random.Generator] = []
    bitgens = ffi.new("void *[]", n)
    for i, s in enumerate(scenarios):
        theta0, omega0 = s.initial_swing
        initial = [start.travel.start, 0.0, start.hoist.start, 0.0, theta0, omega0]
        plant = CranePlant(s.plant_crane or gains.crane, s.plant_options, initial)
        values = plant_struct_values(plant, ts)
        _fill(ffi, plants[i], values)
        y0 = plant.state.tolist()
        for j in range(6):
            states[i].y[j] = y0[j]
        for t, trip in enumerate(trips_of[i]):
            c_trips[i * n_trips + t].x_target = trip.x_target
            c_trips[i * n_trips + t].l_target = trip.l_target
            c_trips[i * n_trips + t].zone = int(trip.zone)
        if values["noisy"]:  # the kernel draws from the generator the Python plant would use
            rng = np.random.default_rng(s.plant_options.seed)
            rngs.append(rng)  # alive while the kernel draws from its state
            bitgens[i] = ffi.cast("void *", rng.bit_generator.ctypes.bit_generator.value)
    normal = numpy_standard_normal() if rngs else ffi.NULL
    sums = ffi.new("cs_sim_sum[]", 2 * n)
    leaves = ffi.new("double[]", n * lib.cs_sim_leaves_size(n_final, n_corr))
    metrics = ffi.new("cs_sim_metrics[]", n * n_trips)
    y = ffi.new("double[]", 3 * n)
    u = ffi.new("double[]", 2 * n)
    status = ffi.new("int32_t[]", n)
    total = n_trip * n_trips
    done = 0
    while done < total:
        steps = min(block, total - done)
        got = lib.cs_sim_advance(n, plants, ctl, states, c_trips, n_trips, ts, n_final, n_corr,
                                 normal, bitgens, steps, sums, leaves, metrics, y, u, status)
        if got < 0:
            raise CraneServoError("cs_sim_advance refused its arguments")
        if got < steps:  # every scenario stopped
            break
        done += steps
    del storage  # the controllers the kernel stepped live until here
    return [_result(states[i], metrics, i, n_trips, trips_of[i], n_trip)
            for i in range(n)]


def _result(st: Any, metrics: Any, i: int, n_trips: int, trips: list[Trip],
            n_trip: int) -> BatchResult:
    status = STATUS_NAMES.get(int(st.status), "running")
    if status == "running" and int(st.k) >= n_trip * n_trips:
        status = "done"
    complete = min(int(st.k) // n_trip, n_trips)
    out = []
    for t in range(complete):
        m = metrics[i * n_trips + t]
        trip = trips[t]
        out.append(TripMetrics(
            trip=trip.number,
            max_swing_deg=float(np.degrees(np.float64(m.max_abs_theta_motion))),
            residual_swing_deg=float(np.degrees(np.float64(m.max_abs_theta_corr))),
            final_error_x_mm=float(abs(np.float64(m.end_x) - trip.x_target) * 1e3),
            final_error_l_mm=float(abs(np.float64(m.end_l) - trip.l_target) * 1e3),
            max_tracking_error_x_mm=float(m.max_abs_err_x),
            max_tracking_error_l_mm=float(m.max_abs_err_l),
            rms_tracking_error_x_mm=float(np.sqrt(np.float64(m.sum_sq_err_x) / n_trip)),
            rms_tracking_error_l_mm=float(np.sqrt(np.float64(m.sum_sq_err_l) / n_trip)),
            max_abs_voltage_x_v=float(m.max_abs_u_x),
            max_abs_voltage_l_v=float(m.max_abs_u_l),
        ))
    first = int(st.first_fault)
    error = ""
    if status == "controller_error":
        ffi, lib = load()
        error = ffi.string(lib.cs_status_name(int(st.error_code))).decode()
    return BatchResult(trips=out, final_state=np.array([st.y[j] for j in range(6)]),
                       faults=int(st.faults), first_fault=None if first < 0 else first,
                       status=status, samples=int(st.k), error=error)


def compiled_step(plant: CranePlant, state: Sequence[float], u: Sequence[float],
                  ts: float) -> tuple[np.ndarray, bool]:
    """One sample of the compiled plant from ``state`` under ``u`` (after the plant's limits).

    The compiled counterpart of :meth:`CranePlant.step` for one row (the tests compare the
    two bit for bit). Returns ``(new_state, ok)``; ``ok`` is False where
    :meth:`CranePlant.step` raises :class:`~crane_servo.sim.plant.PlantError`.
    """
    ffi, lib = load_sim()
    p = ffi.new("cs_sim_plant *")
    _fill(ffi, p, plant_struct_values(plant, ts))
    y = ffi.new("double[6]", [float(v) for v in state])
    ux, uy = (float(v) for v in u)
    ok = lib.cs_sim_plant_step(p, y, ux, uy, float(ts)) == 0
    return np.array([y[i] for i in range(6)]), ok


def pairwise_sum(values: Sequence[float]) -> float:
    """The kernel's streaming copy of numpy's pairwise float64 sum (``np.sum``, bit for bit)."""
    ffi, lib = load_sim()
    arr = np.ascontiguousarray(values, dtype=np.float64)
    leaves = ffi.new("double[]", max(1, lib.cs_sim_leaves_size(arr.size, 0) // 2))
    return float(lib.cs_sim_pairwise_sum(ffi.cast("double *", ffi.from_buffer(arr)), arr.size,
                                         leaves))
