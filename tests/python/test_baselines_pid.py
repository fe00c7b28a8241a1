"""The PID baseline: its step response on the linear model is the magnitude optimum's, its
integral removes a constant load, its anti-windup bounds the overshoot of a saturated step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crane_servo.controller.baselines.pid import PidAxis, design_pid_axis
from crane_servo.errors import ConfigError


def _step_response(axis, ts, step, n=400, load=0.0):
    """The paper's discrete axis model (eq 12) under the cascade; ``load`` a constant f_d."""
    pid = PidAxis(design_pid_axis(axis, ts), ts)
    pid.reset(0.0)
    x = v = 0.0
    xs, us = [], []
    for _ in range(n):
        _, u = pid.step(step, 0.0, x)
        xs.append(x)
        us.append(u)
        x, v = x + ts * v, axis.a * v + axis.b * u - axis.bd * load
    return np.array(xs), np.array(us)


@pytest.mark.parametrize("name", ["travel", "hoist"])
def test_step_response_on_the_linear_model_is_the_magnitude_optimum(gains, name):
    cfg = gains.config
    axis = getattr(cfg, name)
    xs, _ = _step_response(axis, cfg.ts, 1e-3)
    t_eq = 2 * 2 * cfg.ts  # closed speed loop ~ 1 / (1 + 2 T_sigma s), T_sigma = 2 Ts
    # magnitude optimum of the position loop: 4.3 % overshoot, 2 % settling in 8.4 T_eq
    # (measured: 0.8 % travel, 3.9 % hoist; settled in 0.29-0.30 s against 0.34 s)
    overshoot = xs.max() / 1e-3 - 1.0
    assert overshoot < 2 * 0.043
    settled = (np.flatnonzero(np.abs(xs - 1e-3) > 0.02e-3)[-1] + 1) * cfg.ts
    assert 0.5 * 8.4 * t_eq < settled < 2 * 8.4 * t_eq
    assert abs(xs[-1] - 1e-3) < 1e-12  # no steady error


def test_integral_action_removes_a_constant_load(gains):
    cfg = gains.config
    hoist = cfg.hoist
    weight = -hoist.c * cfg.mass * cfg.gravity  # the load's f_dl at rest (eq 5)
    xs, us = _step_response(hoist, cfg.ts, 0.0, n=600, load=weight)
    assert abs(xs[-1]) < 1e-9  # back on the set point
    # and the integral holds the load: u = lambda f_d (eq 19 at rest)
    assert us[-1] == pytest.approx(hoist.bd / hoist.b * weight, rel=1e-6)
    assert abs(xs).max() > 1e-6  # the load did push it off first


def test_anti_windup_bounds_a_saturated_step(gains):
    cfg = gains.config
    xs, us = _step_response(cfg.travel, cfg.ts, 0.05, n=800)  # 5 cm: saturates
    assert np.abs(us).max() == cfg.travel.u_max
    # conditional integration: no windup overshoot (measured: none; the same cascade with a
    # free integral overshoots this step by 41 %)
    assert xs.max() / 0.05 - 1.0 < 0.01
    assert abs(xs[-1] - 0.05) < 1e-9


def test_design_refuses_a_negative_filter(gains):
    with pytest.raises(ConfigError):
        design_pid_axis(gains.config.travel, gains.config.ts, filter_samples=-1.0)


def test_pid_on_the_crane_ends_within_a_count_but_leaves_the_swing(gains):
    from crane_servo.experiments.compare_controllers import run_controller
    from crane_servo.experiments.paper import Scenario
    from crane_servo.model.trips import paper_trips

    trip1 = paper_trips(gains.trajectories)[:1]
    run = run_controller("pid", gains, Scenario("trip1"), "python", trips=trip1)
    x_count, l_count, theta_count = gains.crane.resolution
    trip = run.trips[0]
    assert trip.final_error_x_mm < x_count * 1e3
    assert trip.final_error_l_mm < l_count * 1e3
    # no swing feedback: several counts of swing remain (measured 0.6 deg, 7 counts)
    assert trip.residual_swing_deg > 3 * math.degrees(theta_count)
