"""The C++ baselines (include/crane_servo/baselines/, crane_servo_baselines.h) against their
Python twins: the same shapers, profiles and closed-loop voltages."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crane_servo.controller.baselines.binding import library_shaped_profile, library_shaper
from crane_servo.controller.baselines.reference import HoistSchedule, MoveReference
from crane_servo.controller.baselines.shaping import design_shaper, shaped_travel_acceleration
from crane_servo.errors import ConfigError
from crane_servo.experiments.compare_controllers import run_controller
from crane_servo.experiments.paper import Scenario
from crane_servo.model.trips import paper_trips


@pytest.mark.parametrize("rope", [0.02, 0.05, 0.25, 0.6])
@pytest.mark.parametrize("kind", ["zv", "zvd"])
def test_library_shaper_is_the_python_one(kind, rope):
    cpp, py = library_shaper(kind, rope, 9.81, 0.01), design_shaper(kind, rope, 9.81, 0.01)
    assert cpp.delays == py.delays
    # the same closed form on the same libm: equal (measured: bit-identical)
    assert np.allclose(cpp.weights, py.weights, rtol=0.0, atol=1e-15)


def _hoist(gains, trip) -> tuple[HoistSchedule, float]:
    """The hoist schedule MoveReference hands a profile for ``trip``, and the distance."""
    got: list[HoistSchedule] = []
    ref = MoveReference(gains.config, lambda d, h: got.append(h) or np.zeros(1))
    start = paper_trips(gains.trajectories)[trip - 2] if trip > 1 else None
    x0, l0 = ((gains.trajectories.travel.start, gains.trajectories.hoist.start) if start is None
              else (start.x_target, start.l_target))
    ref.reset(x0, l0)
    t = paper_trips(gains.trajectories)[trip - 1]
    ref.start(t.x_target, t.l_target, t.zone)
    return got[0], t.x_target - x0


@pytest.mark.parametrize("follow_rope", [False, True])
@pytest.mark.parametrize("kind", ["zv", "zvd"])
@pytest.mark.parametrize("trip", [1, 2])
def test_library_shaped_profile_is_the_python_one(gains, kind, follow_rope, trip):
    cfg = gains.config
    hoist, distance = _hoist(gains, trip)
    kw = dict(accel_max=cfg.travel.accel_max, speed_max=cfg.travel.speed_max,
              gravity=cfg.gravity, ts=cfg.ts, n_final=cfg.n_final, follow_rope=follow_rope)
    cpp = library_shaped_profile(kind, distance, hoist, **kw)
    py = shaped_travel_acceleration(kind, distance, hoist, **kw)
    # summation order only (measured <= 1.6e-16 m/s^2 on 0.03 m/s^2 peaks)
    assert np.abs(cpp - py).max() <= 5e-16


def test_library_profile_refuses_what_python_refuses(gains):
    cfg = gains.config
    hoist, distance = _hoist(gains, 1)
    with pytest.raises(ConfigError):  # no room: t_f shorter than the shaper
        library_shaped_profile("zvd", distance, hoist, accel_max=cfg.travel.accel_max,
                               speed_max=cfg.travel.speed_max, gravity=cfg.gravity,
                               ts=cfg.ts, n_final=50, follow_rope=False)
    with pytest.raises(ConfigError):
        shaped_travel_acceleration("zvd", distance, hoist, accel_max=cfg.travel.accel_max,
                                   speed_max=cfg.travel.speed_max, gravity=cfg.gravity,
                                   ts=cfg.ts, n_final=50, follow_rope=False)


@pytest.mark.parametrize("name", ["lqr", "pid"])
def test_library_closed_loop_is_the_python_twin(gains, name):
    trips = paper_trips(gains.trajectories)[:2]
    scenario = Scenario("parity", initial_swing=(math.radians(1.0), 0.0))
    cpp = run_controller(name, gains, scenario, "library", trips=trips)
    py = run_controller(name, gains, scenario, "python", trips=trips)
    assert (cpp.backend, py.backend) == ("library", "python")
    # two trips of closed loop; measured: PID bit-identical, LQR 1.6e-12 V (the order of the
    # 4-term gain product, fed back through the plant)
    for column in ("u_x", "u_l"):
        assert np.abs(cpp.trace[column] - py.trace[column]).max() <= 5e-12


def test_library_shaped_controller_is_the_python_twin(gains):
    trip1 = paper_trips(gains.trajectories)[:1]
    cpp = run_controller("zvd-rope", gains, Scenario("parity"), "library", trips=trip1)
    py = run_controller("zvd-rope", gains, Scenario("parity"), "python", trips=trip1)
    assert (cpp.backend, py.backend) == ("library", "python")
    # the paper's servo core: C++ and twin agree to 1e-9 V (test_parity's tolerance)
    assert np.abs(cpp.trace["u_x"] - py.trace["u_x"]).max() <= 1e-9
