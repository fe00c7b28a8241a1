"""The LQR baseline: its closed-loop eigenvalues are the design's, its model is the crane's
linearisation, and on the crane it damps the swing the plain loop leaves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from crane_servo.controller.baselines.lqr import (LqrSettings, design_lqr,
                                                  travel_swing_model)
from crane_servo.errors import ConfigError


@pytest.fixture(scope="module")
def lqr(gains):
    return design_lqr(gains.config)


def test_closed_loop_eigenvalues_are_those_of_the_lqr_design(gains, lqr, require_module):
    control = require_module("control")
    s = lqr.settings
    q = np.diag([1 / s.x_err ** 2, 1 / s.v_err ** 2, 1 / s.theta_err ** 2, 1 / s.omega_err ** 2])
    r = np.array([[1 / s.u_err ** 2]])
    for i in (0, len(lqr.lengths) // 2, len(lqr.lengths) - 1):
        a, b = lqr.A[i], lqr.B[i]
        # an independent solver: python-control's dlqr gives K and eig(A - B K)
        k_ref, _, e_ref = control.dlqr(a, b[:, None], q, r)
        assert np.allclose(lqr.K[i], np.asarray(k_ref)[0], rtol=1e-7, atol=0.0)
        eig = np.linalg.eigvals(a - np.outer(b, lqr.K[i]))
        assert np.allclose(np.sort_complex(eig), np.sort_complex(np.asarray(e_ref)),
                           rtol=0.0, atol=1e-9)
        assert np.abs(eig).max() < 1.0
        obs = np.linalg.eigvals(a - lqr.L[i] @ np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]]))
        assert np.abs(obs).max() < 1.0


def test_model_swings_at_the_pendulum_frequency(gains):
    cfg = gains.config
    for rope in (0.05, 0.25, 0.6):
        a, _ = travel_swing_model(cfg, rope)
        eig = np.linalg.eigvals(a)
        swing = eig[np.abs(eig.imag) > 1e-9]
        omega = np.abs(np.angle(swing[0])) / cfg.ts
        # the trolley's damping carries the pivot with it: between sqrt(g/l) and the cart-
        # pendulum's sqrt((g + c m g / J) / l) (the swing force moves the trolley)
        assert math.sqrt(cfg.gravity / rope) * 0.99 < omega < math.sqrt(cfg.gravity / rope) * 1.1


def test_gain_table_interpolates_between_lengths(lqr):
    a0, b0, k0, l0 = lqr.at(lqr.lengths[3])
    assert np.array_equal(k0, lqr.K[3]) and np.array_equal(a0, lqr.A[3])
    mid = 0.5 * (lqr.lengths[3] + lqr.lengths[4])
    assert np.allclose(lqr.at(mid)[2], 0.5 * (lqr.K[3] + lqr.K[4]))
    assert np.array_equal(lqr.at(0.0)[2], lqr.K[0])  # clamped to the table


def test_settings_refuse_nonsense():
    with pytest.raises(ConfigError):
        LqrSettings(u_err=0.0)
    with pytest.raises(ConfigError):
        LqrSettings(lengths=1)


def test_lqr_on_the_crane_damps_the_swing_of_the_plain_loop(gains):
    from crane_servo.experiments.compare_controllers import run_controller
    from crane_servo.experiments.paper import Scenario
    from crane_servo.model.trips import paper_trips

    trip1 = paper_trips(gains.trajectories)[:1]
    scenario = Scenario("trip1", initial_swing=(math.radians(1.0), 0.0))
    lqr = run_controller("lqr", gains, scenario, "python", trips=trip1)
    plain = run_controller("paper-no-swing", gains, scenario, "python", trips=trip1)
    # a 1 deg initial swing, the rope hoisted from 0.25 to 0.05 m (which pumps the swing: the
    # loop without swing feedback ends the trip at 3.8 deg). The LQR never lets it grow
    # (measured 1.03 deg at most, the start) and leaves 0.13 deg after t_f.
    assert lqr.trips[0].max_swing_deg < 1.1
    assert lqr.trips[0].residual_swing_deg < 0.3
    assert plain.trips[0].residual_swing_deg > 10 * lqr.trips[0].residual_swing_deg
    assert lqr.trips[0].max_abs_voltage_x_v <= gains.config.travel.u_max
    assert lqr.trips[0].final_error_x_mm < 1.0  # no integral action: stiction leaves ~0.2 mm
