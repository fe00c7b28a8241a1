"""The enhanced mode (issue 12 items 2-3, docs/enhanced_mode.md) on the paper's simulated crane.

The bounds are the issue's numbers: one encoder count of theta (0.088 deg) for the residual
swing, one count of x (0.058 mm) and of l (0.021 mm) for the final errors, 0.20 deg during
motion, 2 mm tracking, the +-24 V limit, 1 % saturated samples. The achieved values (double,
Python twin = library bit for bit) are in the comments.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from crane_servo.types.config import (ControllerConfig, ControllerMode, CorrectionMode,
                                      EnhancedConfig)
from crane_servo.controller.twin import TwinController
from crane_servo.design.enhanced import EnhancedSettings, enhance
from crane_servo.errors import ConfigError, DesignError, LibraryError
from crane_servo.experiments.closed_loop import make_controller
from crane_servo.experiments.paper import Scenario, run_scenario
from crane_servo.model.params import paper_crane

THETA_COUNT_DEG = 360.0 / 4096          # 0.088 deg
X_COUNT_MM = 2e3 * math.pi * 37.5e-3 / 4096   # 0.058 mm
L_COUNT_MM = 2e3 * math.pi * 13.5e-3 / 4096   # 0.021 mm


@pytest.fixture(scope="module")
def enhanced(gains):
    return enhance(gains)


@pytest.fixture(scope="module")
def nominal(enhanced):
    return run_scenario(enhanced, Scenario("enhanced"), backend="python")


def _worst(run, name):
    return max(getattr(t, name) for t in run.trips)


def test_enhance_switches_the_mode_and_keeps_the_paper_design(gains, enhanced):
    config = enhanced.config
    assert config.mode == ControllerMode.ENHANCED
    assert config.correction == CorrectionMode.SMOOTH
    # the paper's axes and limits are untouched; only the mode and its gains are added
    assert config.replace(mode=ControllerMode.PAPER, enhanced=EnhancedConfig(),
                          correction=gains.config.correction) == gains.config
    # the regulator moves the trolley under the load: a positive angle (load ahead) pulls
    # the trolley forward, and the rate term damps
    assert config.enhanced.k_angle > 0 and config.enhanced.k_rate > 0
    assert ControllerConfig.from_dict(config.to_dict()) == config


def test_library_is_bit_identical_to_the_twin(enhanced, nominal):
    library = run_scenario(enhanced, Scenario("enhanced"), backend="library")
    for name in ("u_x", "u_l", "x_rm", "v_xrm", "a_xr", "u_cx", "dtheta", "fd_hat_x",
                 "fd_hat_l", "xhat_vx", "theta"):
        np.testing.assert_array_equal(library.trace[name], nominal.trace[name], err_msg=name)


def test_every_trip_meets_the_issue_numbers(nominal):
    assert nominal.faults == 0
    for t in nominal.trips:
        assert t.residual_swing_deg <= THETA_COUNT_DEG, t       # achieved <= 0.057 deg
        assert t.max_swing_deg <= 0.20, t                        # <= 0.187 deg
        assert t.final_error_x_mm <= X_COUNT_MM, t               # <= 0.022 mm
        assert t.final_error_l_mm <= L_COUNT_MM, t               # <= 0.0085 mm
        assert max(t.max_abs_voltage_x_v, t.max_abs_voltage_l_v) <= 24.0, t  # 19.8 V
        assert max(t.max_tracking_error_x_mm, t.max_tracking_error_l_mm) <= 2.0, t  # 0.28


def test_residual_swing_is_below_the_papers(gains, nominal):
    # the paper's law with the smooth correction leaves 0.13-0.14 deg after t_f
    paper = run_scenario(gains, Scenario("paper", correction=CorrectionMode.SMOOTH),
                         backend="python")
    assert _worst(nominal, "residual_swing_deg") < 0.6 * _worst(paper, "residual_swing_deg")


def test_swing_observer_beats_the_backward_difference(gains, nominal):
    # rate error against the plant's true rate, over the four trips; the backward difference
    # of the 1.53 mrad-quantised angle is off by ~0.2 rad/s rms at Ts = 10 ms
    paper = run_scenario(gains, Scenario("paper", correction=CorrectionMode.SMOOTH),
                         backend="python")

    def rms(run):
        return float(np.sqrt(np.mean((run.trace["dtheta"] - run.trace["omega"]) ** 2)))

    assert rms(nominal) < rms(paper) / 3.0


def test_initial_swing_of_two_degrees_decays_within_the_first_trip(enhanced):
    run = run_scenario(enhanced, Scenario("swing", initial_swing=(math.radians(2.0), 0.0)),
                       backend="python")
    theta = np.degrees(np.abs(run.trace["theta"]))
    # hoisting 0.25 -> 0.05 m alone would grow a free swing as l^(-3/4), 3.3x
    assert theta.max() <= 2.0 + 1e-9
    first = run.trace["trip"] == 1
    assert theta[first][-100:].max() < 0.1          # achieved 0.02 deg over its last second
    for t in run.trips:
        assert t.final_error_x_mm <= X_COUNT_MM and t.final_error_l_mm <= L_COUNT_MM, t


def _plant(**changes):
    crane = paper_crane()
    hoist = changes.pop("hoist", {})
    return dataclasses.replace(crane, hoist=crane.hoist.scaled(**hoist), **changes)


@pytest.mark.parametrize("plant", [
    {"mass": 0.4}, {"mass": 1.0}, {"mass": 1.6},
    {"hoist": {"K": 2.0}}, {"hoist": {"alpha1": 2.0, "alpha2": 2.0}},
    {"hoist": {"alpha1": 0.5, "alpha2": 0.5}},
    {"mass": 1.6, "hoist": {"K": 2.0, "alpha1": 2.0, "alpha2": 2.0}},
], ids=lambda p: ",".join(f"{k}={v}" for k, v in p.items()))
def test_offset_free_under_an_unknown_load(enhanced, plant):
    # the controller keeps its 0.8 kg / Table I model: the disturbance states absorb the rest
    run = run_scenario(enhanced, Scenario("load", plant_crane=_plant(**dict(plant))),
                       backend="python")
    saturated = np.mean((run.trace["flags"].astype(np.int64) & 3) != 0)
    assert saturated <= 0.01                                     # achieved 0
    for t in run.trips:
        assert t.final_error_x_mm <= X_COUNT_MM, t                # <= 0.023 mm
        assert t.final_error_l_mm <= L_COUNT_MM, t                # <= 0.0095 mm
        assert max(t.max_tracking_error_x_mm, t.max_tracking_error_l_mm) <= 2.0, t  # 0.86


def test_paper_mode_ignores_the_enhanced_gains(gains, enhanced):
    """The paper's mode with the enhanced gains filled in runs exactly as the paper's."""
    config = gains.config.replace(correction=CorrectionMode.PAPER)
    loaded = config.replace(enhanced=enhanced.config.enhanced)
    runs = []
    for c in (config, loaded):
        ctl = TwinController(c)
        ctl.reset(0.05, 0.25)
        ctl.start_move(0.5, 0.05)
        runs.append([ctl.step(0.05 + 1e-4 * k, 0.25, 0.0015 * (k % 3 - 1))[0].tolist()
                     for k in range(300)])
    assert runs[0] == runs[1]


@pytest.mark.parametrize("backend", ["python", "library"])
def test_refusals(enhanced, backend):
    config = enhanced.config
    error = ConfigError if backend == "python" else LibraryError
    with pytest.raises(error, match="smooth"):
        make_controller(config.replace(correction=CorrectionMode.PAPER), backend)
    bad = dataclasses.replace(config.enhanced, dist_max=0.0)
    with pytest.raises(error, match="dist_max"):
        make_controller(config.replace(enhanced=bad), backend)
    unstable = dataclasses.replace(config.enhanced, hoist_l_dist=1e3)
    with pytest.raises(error, match="observer"):
        make_controller(config.replace(enhanced=unstable), backend)
    nan = dataclasses.replace(config.enhanced, k_angle=float("nan"))
    with pytest.raises(error, match="k_angle"):
        make_controller(config.replace(enhanced=nan), backend)


def test_fixed_point_refuses_the_enhanced_mode(enhanced):
    with pytest.raises(LibraryError, match="floating-point"):
        make_controller(enhanced.config, "library", "fixed")


def test_design_refuses_bad_settings(gains):
    with pytest.raises(ConfigError):
        EnhancedSettings(rope_nominal=0.0)
    with pytest.raises(ConfigError):
        enhance(gains.config)  # type: ignore[arg-type]
    with pytest.raises(DesignError):
        enhance(gains, EnhancedSettings(r_accel=1e-9, sigma_accel=1e3))
