"""Tests of the twin's LSPB planner (crane_servo.controller.twin.lspb, lspb.hpp).

They check it against the paper (Table III) and docs/algorithm.md "A move", not against the
C++ library.
"""

from __future__ import annotations

import math

import pytest

from crane_servo.controller.twin import LspbPlan, ceil_tol, plan_lspb
from crane_servo.errors import ConfigError

TS = 0.01
X0, L0 = 0.05, 0.25          # Table III start
X1, L1 = 0.50, 0.05          # Table III end


def test_plan_travel_matches_table_iii() -> None:
    plan = plan_lspb(X1 - X0, 0.0225, 0.09, TS)
    assert (plan.n_blend, plan.n_cruise) == (400, 100)
    assert plan.accel == pytest.approx(0.0225, rel=1e-12)
    assert plan.n_total == 900            # t_f = 9 s


def test_plan_hoist_matches_table_iii() -> None:
    plan = plan_lspb(L1 - L0, 0.05, 0.1, TS)
    assert (plan.n_blend, plan.n_cruise) == (200, 0)
    assert plan.accel == pytest.approx(-0.05, rel=1e-12)   # signed: hoisting up
    assert plan.n_total == 400                             # done within t_b = 4 s


def test_plan_acceleration_profile_shape() -> None:
    plan = LspbPlan(n_blend=3, n_cruise=2, accel=0.5)
    got = [plan.acceleration(j) for j in range(-1, 10)]
    assert got == [0.0, 0.5, 0.5, 0.5, 0.0, 0.0, -0.5, -0.5, -0.5, 0.0, 0.0]


def test_ceil_tolerance_is_relative_1e9() -> None:
    assert ceil_tol(400.0 * (1 + 1e-12)) == 400
    assert ceil_tol(400.0 * (1 - 1e-12)) == 400
    assert ceil_tol(400.0 * (1 + 1e-8)) == 401
    assert ceil_tol(400.5) == 401
    assert ceil_tol(0.0) == 0


def test_plan_zero_distance_gives_zero_acceleration() -> None:
    plan = plan_lspb(0.0, 0.0225, 0.09, TS)
    assert plan.accel == 0.0
    assert all(plan.acceleration(j) == 0.0 for j in range(plan.n_total + 2))


@pytest.mark.parametrize("distance", [0.45, -0.45, 0.2, -0.2, 0.01, 1e-5, 0.3333, 0.36])
def test_plan_euler_lands_on_distance_within_limits(distance: float) -> None:
    accel_max, speed_max = 0.0225, 0.09
    plan = plan_lspb(distance, accel_max, speed_max, TS)
    assert abs(plan.accel) <= accel_max * (1 + 1e-9)
    p = v = peak = 0.0
    for j in range(plan.n_total + 5):
        p, v = p + TS * v, v + TS * plan.acceleration(j)
        peak = max(peak, abs(v))
    assert p == pytest.approx(distance, abs=1e-12)
    assert abs(v) < 1e-15
    assert peak <= speed_max * (1 + 1e-9)


def test_plan_refuses_bad_limits() -> None:
    with pytest.raises(ConfigError):
        plan_lspb(0.1, 0.0, 0.09, TS)
    with pytest.raises(ConfigError):
        plan_lspb(math.nan, 0.0225, 0.09, TS)
