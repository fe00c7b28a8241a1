"""The closed loop over any plant and any controller (experiments/closed_loop.py), and the
trace that refuses rows that do not fit it (experiments/trace.py)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from crane_servo.controller.binding import LibraryController
from crane_servo.types.config import HoistZone, Status
from crane_servo.controller.twin import TwinController
from crane_servo.experiments.closed_loop import run_loop
from crane_servo.experiments.trace import SIGNAL_COLUMNS, TRACE_COLUMNS, Trace, TraceError
from crane_servo.model.params import CraneParams
from crane_servo.model.trips import Trip, paper_trips
from crane_servo.sim import CranePlant, Encoders, PlantOptions


class RigidLoadCrane:
    """Not the simulated crane: the load held rigidly under the trolley (theta = 0), no
    friction. Eqs (7)-(8) at S = 0, C = 1 are then two decoupled linear axes,

        J_x x'' + B_x x' = K_x u_x,    (J_l + c_l m) l'' + B_l l' = K_l u_l + c_l m g,

    advanced by their exact solution over each zero-order-hold sample."""

    def __init__(self, p: CraneParams, x0: float, l0: float) -> None:
        tr, ho = p.travel, p.hoist
        self.axes = ((tr.J, tr.B, tr.K, 0.0), (ho.J + ho.c * p.mass, ho.B, ho.K,
                                               ho.c * p.mass * p.gravity))
        self.q = [[x0, 0.0], [l0, 0.0]]
        self.encoders = Encoders(p.resolution)
        self.steps: list[float] = []

    @property
    def state(self) -> np.ndarray:
        (x, vx), (l, vl) = self.q  # noqa: E741
        return np.array([x, vx, l, vl, 0.0, 0.0])

    def measure(self) -> np.ndarray:
        return self.encoders.read([self.q[0][0], self.q[1][0], 0.0]).y

    def step(self, u: np.ndarray, ts: float) -> None:
        self.steps.append(ts)
        for axis, (j, b, k, f), ui in zip(self.q, self.axes, u):
            v_inf = (k * ui + f) / b  # J v' + B v = F: v -> F / B with time constant J / B
            a = math.exp(-b * ts / j)
            axis[0] += v_inf * ts + (axis[1] - v_inf) * j / b * (1 - a)
            axis[1] = v_inf + (axis[1] - v_inf) * a


class Logged:
    """A wrapper plant: passes everything through and keeps what the loop did to it."""

    def __init__(self, plant: CranePlant) -> None:
        self.plant, self.applied, self.measured = plant, [], []

    @property
    def state(self) -> np.ndarray:
        return self.plant.state

    def measure(self) -> np.ndarray:
        y = self.plant.measure()
        self.measured.append(y)
        return y

    def step(self, u: np.ndarray, ts: float) -> np.ndarray:
        self.applied.append((np.array(u), ts))
        return self.plant.step(u, ts)


def _timing(config):
    return dict(ts=config.ts, n_final=config.n_final, n_correction=config.n_correction)


def _start(gains):
    return gains.trajectories.travel.start, gains.trajectories.hoist.start


def test_a_plant_of_ones_own_runs_through_the_same_loop(gains):
    """The paper's controller, told the plant has no friction, on a frictionless rigid-load
    crane: it follows its references and stops on target, and holds the hanging load with
    the voltage physics says."""
    frictionless = dataclasses.replace(
        gains.config,
        travel=dataclasses.replace(gains.config.travel, alpha1=0.0, alpha2=0.0),
        hoist=dataclasses.replace(gains.config.hoist, alpha1=0.0, alpha2=0.0))
    x0, l0 = _start(gains)
    plant = RigidLoadCrane(gains.crane, x0, l0)
    trips = paper_trips(gains.trajectories)
    result = run_loop(plant, LibraryController(frictionless), trips, reset=(x0, l0),
                      **_timing(gains.config))
    n = len(trips) * (gains.config.n_final + gains.config.n_correction)
    assert plant.steps == [gains.config.ts] * n and len(result.trace) == n
    assert result.first_fault is None
    print("\nrigid-load crane: " + ", ".join(
        f"trip {t.trip}: e_x {t.final_error_x_mm:.4f} mm, e_l {t.final_error_l_mm:.4f} mm, "
        f"max {t.max_tracking_error_x_mm:.3f} / {t.max_tracking_error_l_mm:.3f} mm"
        for t in result.trips))
    count_x, count_l = (r * 1e3 for r in gains.crane.resolution[:2])  # one count [mm]
    for t in result.trips:
        # the model matches the plant but for l'' vs the reference's acceleration, so what is
        # left is the encoders': each trip ends within one count of its target (measured up
        # to 0.020 of 0.058 mm travel, 0.005 of 0.021 mm hoist) and tracks within two counts
        # (0.028 mm travel, 0.022 mm hoist)
        assert t.final_error_x_mm <= count_x and t.final_error_l_mm <= count_l, t
        assert t.max_tracking_error_x_mm <= 2 * count_x, t
        assert t.max_tracking_error_l_mm <= 2 * count_l, t
        assert t.max_swing_deg == 0.0  # the rigid load does not swing
    # at rest after the last trip the hoist carries m g through the rope: u_l = -c_l m g / K_l
    # (eq 8 with l'' = l' = 0), up to the feedback on half a count, the quantizer's largest
    # error (measured 0.008 V off, half a count is 0.041 V)
    p = gains.crane
    hold = -p.hoist.c * p.mass * p.gravity / p.hoist.K
    u_l_end = result.trace["u_l"][-1]
    half_count_volts = 0.5 * gains.config.hoist.k_pos * p.resolution[1]
    assert abs(u_l_end - hold) <= half_count_volts, (u_l_end, hold)


def test_the_loop_applies_the_controllers_voltages_once_per_sample(gains):
    x0, l0 = _start(gains)
    trips = paper_trips(gains.trajectories)[:1]
    plant = Logged(CranePlant(gains.crane, PlantOptions(),
                              [x0, 0.0, l0, 0.0, 0.02, 0.0]))
    result = run_loop(plant, TwinController(gains.config), trips, reset=(x0, l0),
                      **_timing(gains.config))
    tr = result.trace
    n = gains.config.n_final + gains.config.n_correction
    assert len(plant.applied) == len(plant.measured) == len(tr) == n
    np.testing.assert_array_equal([u for u, _ in plant.applied],
                                  np.column_stack([tr["u_x"], tr["u_l"]]))
    assert {ts for _, ts in plant.applied} == {gains.config.ts}
    # the trace holds what the controller measured and the plant's state before the step
    np.testing.assert_array_equal(plant.measured, np.column_stack([tr["y_x"], tr["y_l"],
                                                                   tr["y_theta"]]))
    assert tr["theta"][0] == 0.02 and tr["x"][0] == x0
    np.testing.assert_array_equal(tr["k"], np.arange(n))
    np.testing.assert_allclose(tr["t"], np.arange(n) * gains.config.ts, rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", ["library", "python"])
def test_a_loop_without_recording_ends_in_the_same_state(gains, backend):
    """record=False runs the controllers' fast step (no signals): the same closed loop, bit
    for bit, so the same final state of the plant."""
    x0, l0 = _start(gains)
    trips = paper_trips(gains.trajectories)[:2]
    ends = []
    for record in (True, False):
        plant = CranePlant(gains.crane, PlantOptions(noise_std=(0.3, 0.3, 0.3), seed=3),
                           [x0, 0.0, l0, 0.0, 0.01, 0.0])
        controller = (LibraryController(gains.config) if backend == "library"
                      else TwinController(gains.config))
        result = run_loop(plant, controller, trips, reset=(x0, l0), record=record,
                          **_timing(gains.config))
        assert (result.trace is None) == (not record) and result.first_fault is None
        ends.append(result.final_state)
    np.testing.assert_array_equal(ends[0], ends[1])
    # and the trolley did make both trips: it is back at the start, within a millimetre
    assert abs(ends[1][0] - trips[1].x_target) < 1e-3


#: A shorter move than the paper's: its profile fits t_f from any start near the paper's.
SHORT = (Trip(1, 0.30, 0.20, HoistZone.ACCELERATING),)


def test_reset_defaults_to_the_first_measurement_and_a_fault_is_reported(gains):
    x0, l0 = _start(gains)
    plant = Logged(CranePlant(gains.crane, initial_state=[x0, 0.0, l0, 0.0, 0.0, 0.0]))
    trips = SHORT
    ctl = LibraryController(gains.config)
    result = run_loop(plant, ctl, trips, record=False, **_timing(gains.config))
    assert len(plant.measured) == len(plant.applied) + 1  # one reading for the reset
    assert result.first_fault is None and ctl.last_status == Status.OK
    assert abs(result.final_state[0] - 0.30) < 1e-3 and abs(result.final_state[2] - 0.20) < 1e-3

    class Broken(Logged):
        def measure(self) -> np.ndarray:  # the rope encoder dies at sample 100
            y = super().measure()
            return y if len(self.measured) <= 101 else np.array([y[0], math.nan, y[2]])

    for record in (True, False):
        broken = Broken(CranePlant(gains.crane, initial_state=[x0, 0.0, l0, 0.0, 0.0, 0.0]))
        result = run_loop(broken, LibraryController(gains.config), trips, record=record,
                          **_timing(gains.config))
        assert result.first_fault == 100
        assert all(np.all(u == 0.0) for u, _ in broken.applied[100:])  # the safe state


class Renamed(TwinController):
    """A controller whose signals do not match the trace: one renamed."""

    def step(self, y_x: float, y_l: float, y_theta: float):
        u, signals = super().step(y_x, y_l, y_theta)
        signals = dict(signals)
        signals["fault"] = signals.pop("faults")
        return u, signals


def test_the_loop_refuses_signals_that_are_not_the_trace_columns(gains):
    x0, l0 = _start(gains)
    plant = CranePlant(gains.crane, initial_state=[x0, 0.0, l0, 0.0, 0.0, 0.0])
    with pytest.raises(TraceError, match="'faults'"):
        run_loop(plant, Renamed(gains.config), SHORT, **_timing(gains.config))


def test_trace_refuses_a_missing_or_unknown_key_and_a_full_trace():
    row = dict.fromkeys(TRACE_COLUMNS, 1.0)
    trace = Trace(2)
    trace.append(row)
    with pytest.raises(TraceError, match="'u_l'"):
        trace.append({k: v for k, v in row.items() if k != "u_l"})
    with pytest.raises(TraceError, match="'u_z'"):
        trace.append({**row, "u_z": 0.0})
    assert len(trace) == 1  # a refused row is not half written
    trace.append({**row, "u_x": 7.0})
    with pytest.raises(TraceError, match="full"):
        trace.append(row)
    assert trace["u_x"].tolist() == [1.0, 7.0]


def test_trace_columns_are_the_plant_state_and_the_controllers_signals(gains, tmp_path):
    ctl = TwinController(gains.config)
    ctl.reset(0.05, 0.25)
    _, signals = ctl.step(0.05, 0.25, 0.0)
    assert sorted(signals) == sorted(SIGNAL_COLUMNS)
    assert TRACE_COLUMNS[:10] == ("trip", "k", "j", "t", "x", "v_x", "l", "v_l", "theta",
                                  "omega")
    # integers and floats survive the CSV exactly (the round trip: tests/python/test_compare.py)
    row = dict.fromkeys(TRACE_COLUMNS, 0.0)
    row.update(faults=9, flags=21, phase=2, sample=1399, u_x=1.2345678912345)
    trace = Trace(1)
    trace.append(row)
    trace.to_csv(tmp_path / "t.csv")
    back = Trace.from_csv(tmp_path / "t.csv")
    assert back.columns == TRACE_COLUMNS
    assert (back["faults"][0], back["flags"][0], back["sample"][0]) == (9, 21, 1399)
    assert back["u_x"][0] == 1.2345678912345
