"""ZV / ZVD input shaping: the defining property (no residual vibration of a linear pendulum
at the design frequency), ZVD's insensitivity, exact landing, and the shaped closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crane_servo.controller.baselines.shaping import (design_shaper, fit_lspb,
                                                      residual_vibration,
                                                      shaped_travel_acceleration, zv_shaper)
from crane_servo.controller.twin import plan_lspb
from crane_servo.errors import ConfigError

G, TS = 9.81, 0.01
# rope lengths whose half period is not a whole number of samples (0.25 m: 50.17 samples)
ROPES = (0.05, 0.25, 0.6)


def _lspb(distance: float = 0.45) -> np.ndarray:
    plan = plan_lspb(distance, 0.0225, 0.09, TS)
    return np.array([plan.acceleration(j) for j in range(plan.n_total)])


@pytest.mark.parametrize("distance", [0.45, 0.1])
@pytest.mark.parametrize("kind", ["zv", "zvd"])
@pytest.mark.parametrize("rope", ROPES)
def test_shaped_lspb_leaves_no_residual_vibration_at_the_design_frequency(kind, rope,
                                                                          distance):
    accel = _lspb(distance)
    # scale: the swing one sample of the peak acceleration leaves (an LSPB may itself come
    # close to a zero of its spectrum at some rope length)
    scale = residual_vibration(np.array([np.abs(accel).max()]), rope, G, TS)
    shaped = residual_vibration(design_shaper(kind, rope, G, TS).apply(accel), rope, G, TS)
    # zero to rounding: at most 2.5e-13 of the scale achieved (2e-17 rad against 1e-4 rad)
    assert shaped < 1e-12 * scale


@pytest.mark.parametrize("rope", ROPES)
def test_shaper_weights_are_positive_and_sum_to_one(rope):
    for kind in ("zv", "zvd"):
        shaper = design_shaper(kind, rope, G, TS)
        assert all(w > 0 for w in shaper.weights)
        assert math.isclose(sum(shaper.weights), 1.0, rel_tol=1e-12)
        # its span is the continuous shaper's (T/2 for ZV, T for ZVD) rounded up to a sample
        period = 2 * math.pi * math.sqrt(rope / G) / TS
        m = math.floor(period / 2)
        assert shaper.span == (m + 1 if kind == "zv" else 2 * m + 2)


def test_whole_half_period_gives_the_classic_two_impulse_zv():
    omega = math.pi / (50 * TS)  # half period exactly 50 samples
    shaper = zv_shaper(omega, TS)
    assert shaper.delays == (0, 50) and shaper.weights == (0.5, 0.5)


def test_zvd_residual_is_second_order_in_the_frequency_error_zv_first_order():
    accel, rope = np.array([1.0]), 0.25  # one sample: the shaper's own sensitivity
    ratios = {}
    for kind in ("zv", "zvd"):
        shaped = design_shaper(kind, rope, G, TS).apply(accel)
        # the pendulum 1 % and 2 % longer than designed for
        r1 = residual_vibration(shaped, rope * 1.01, G, TS)
        r2 = residual_vibration(shaped, rope * 1.02, G, TS)
        ratios[kind] = r2 / r1
    # doubling the error doubles ZV's residual and quadruples ZVD's (a double zero)
    assert ratios["zv"] == pytest.approx(2.0, rel=0.05)
    assert ratios["zvd"] == pytest.approx(4.0, rel=0.05)


@pytest.mark.parametrize("follow_rope", [False, True])
@pytest.mark.parametrize("kind", ["zv", "zvd"])
def test_shaped_move_lands_on_the_target_at_rest_within_t_f(kind, follow_rope):
    n_final = 900
    # trip 1: rope 0.25 -> 0.05 m in the first 4 s
    lengths = np.concatenate((np.linspace(0.25, 0.05, 400), np.full(500, 0.05)))
    accel = shaped_travel_acceleration(kind, 0.45, lengths, accel_max=0.0225, speed_max=0.09,
                                       gravity=G, ts=TS, n_final=n_final,
                                       follow_rope=follow_rope)
    assert len(accel) == n_final
    v = x = 0.0
    for a in accel:  # the reference model's forward Euler (eq 14)
        x, v = x + TS * v, v + TS * a
    assert abs(v) < 1e-15 and x == pytest.approx(0.45, abs=1e-14)
    if not follow_rope:
        # shaped for the start length: no residual at 0.25 m
        assert residual_vibration(accel, 0.25, G, TS) < 1e-12


def test_rope_following_shaper_stops_without_swing_at_the_end_length():
    # trip 1: the trolley decelerates (from sample 450) with the rope at 0.05 m
    lengths = np.concatenate((np.linspace(0.25, 0.05, 400), np.full(500, 0.05)))
    kw = dict(accel_max=0.0225, speed_max=0.09, gravity=G, ts=TS, n_final=900)
    follow = shaped_travel_acceleration("zv", 0.45, lengths, follow_rope=True, **kw)[450:]
    fixed = shaped_travel_acceleration("zv", 0.45, lengths, follow_rope=False, **kw)[450:]
    scale = residual_vibration(np.array([0.0225]), 0.05, G, TS)
    assert residual_vibration(follow, 0.05, G, TS) < 1e-12 * scale  # measured 3e-18 rad
    assert residual_vibration(fixed, 0.05, G, TS) > 3 * scale        # measured 3.1e-3 rad


def test_fit_lspb_keeps_the_speed_limit_and_fits():
    plan = fit_lspb(0.45, 0.0225, 0.09, TS, 799)
    assert plan.n_total == 799
    speed = plan.accel * plan.n_blend * TS
    assert speed <= 0.09 * (1 + 1e-12)
    assert plan.accel * plan.n_blend * (plan.n_blend + plan.n_cruise) * TS * TS == \
        pytest.approx(0.45, rel=1e-12)


def test_shaper_refuses_a_mode_faster_than_the_sampling():
    with pytest.raises(ConfigError):
        zv_shaper(2 * math.pi * 30.0, TS)  # 30 Hz at 100 Hz sampling
    with pytest.raises(ConfigError):
        design_shaper("zx", 0.25, G, TS)


def test_rope_following_zv_on_the_crane_leaves_less_swing_than_the_paper(gains):
    from crane_servo.experiments.registry import build_controller
    from crane_servo.experiments.compare_controllers import run_controller
    from crane_servo.experiments.paper import Scenario
    from crane_servo.model.trips import paper_trips

    assert build_controller("zv-rope", gains, backend="python") is not None
    trip1 = paper_trips(gains.trajectories)[:1]
    scenario = Scenario("trip1")
    shaped = run_controller("zv-rope", gains, scenario, "python", trips=trip1)
    paper = run_controller("paper-no-swing", gains, scenario, "python", trips=trip1)
    count = math.degrees(gains.crane.resolution[2])
    # the hoist shortens the rope during the move; the shaper follows it: under one count
    # of residual swing after t_f (the unshaped paper law: ~4 counts, 0.35 deg)
    assert shaped.trips[0].residual_swing_deg < count
    assert paper.trips[0].residual_swing_deg > 3 * shaped.trips[0].residual_swing_deg
    assert shaped.trips[0].final_error_x_mm < 0.058  # one encoder count of x


def test_fit_lspb_of_a_short_move_becomes_triangular_and_lands():
    # 2 cm never reaches the speed limit: the fitted profile is a shorter triangle
    plan = fit_lspb(0.02, 0.0225, 0.09, TS, 100)
    assert (plan.n_blend, plan.n_cruise) == (50, 0)
    assert plan.accel * plan.n_blend ** 2 * TS * TS == pytest.approx(0.02, rel=1e-12)
