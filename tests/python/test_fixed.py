"""The fixed-point controller (C ABI cs_*_q) closing the loop on the simulated crane.

The acceptance numbers of the plant issue for every trip of both runs, no saturation of any
fixed-point intermediate, the voltages within a measured bound of the double controller on
the same measurement stream, and the checked-in formats header up to date.
"""

from __future__ import annotations

import numpy as np
import pytest

from crane_servo.controller import binding
from crane_servo.types.config import CorrectionMode, Flag
from crane_servo.experiments import parity
from crane_servo.errors import LibraryError
from crane_servo.experiments.paper import paper_experiment
from pathlib import Path

from crane_servo.design.fixed_formats import (DEFAULT_HEADER, FIXED_VS_DOUBLE_BOUND_V, derive_formats,
                                              render_formats_header)

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def fixed_runs(gains):
    binding.reset_fixed_saturations()
    runs = paper_experiment(gains, backend="library", scalar="fixed")
    return runs, binding.fixed_saturations()


@pytest.fixture(scope="module")
def double_runs(gains):
    return paper_experiment(gains, backend="library", scalar="double")


def _trips(runs):
    return [t for run in runs.values() for t in run.trips]


def test_fixed_meets_the_acceptance_numbers(fixed_runs):
    runs, _ = fixed_runs
    assert set(runs) == {"swing_control", "no_swing_control"}
    for run in runs.values():
        assert run.faults == 0 and len(run.trips) == 4
    for t in _trips(runs):
        assert max(t.max_abs_voltage_x_v, t.max_abs_voltage_l_v) <= 24.0
        assert t.final_error_x_mm <= 0.2
        assert t.final_error_l_mm <= 0.1
        assert t.max_tracking_error_x_mm <= 2.0
        assert t.max_tracking_error_l_mm <= 2.0
    with_sc = max(t.max_swing_deg for t in runs["swing_control"].trips)
    without = max(t.max_swing_deg for t in runs["no_swing_control"].trips)
    assert with_sc <= 0.75 * without


def test_no_fixed_point_intermediate_saturates_in_the_experiment(fixed_runs):
    runs, saturations = fixed_runs
    assert saturations == 0
    # The per-step flag in the trace agrees: no step of either run was clamped.
    for run in runs.values():
        flags = np.asarray(run.trace["flags"], dtype=np.int64)
        assert flags.size > 0 and not np.any(flags & int(Flag.FIXED_SATURATED))


def test_fixed_voltages_stay_near_the_double_controller(gains, stream):
    # The stream is the paper's experiment: replayed with its configuration (t_p correction).
    config = gains.config.replace(correction=CorrectionMode.PAPER)
    u_double = parity.replay(config, stream, "library", "double")
    binding.reset_fixed_saturations()
    u_fixed = parity.replay(config, stream, "library", "fixed")
    assert binding.fixed_saturations() == 0
    diff = np.abs(u_fixed - u_double).max(axis=0)
    print(f"fixed vs double on the recorded stream: max |du| = {diff[0]:.3e} V (travel), "
          f"{diff[1]:.3e} V (hoist)")
    # Derived from the reference velocity's LSB and k_pos (fixed_formats.py), 3x measured.
    assert diff.max() <= FIXED_VS_DOUBLE_BOUND_V


def test_formats_header_is_up_to_date(gains, double_runs):
    text = render_formats_header(derive_formats(gains, double_runs))
    assert (REPO / DEFAULT_HEADER).read_text() == text, (
        "include/crane_servo/fixed_formats_paper.hpp is stale: run "
        "`python -m crane_servo.experiments.paper_formats`")


def test_checked_in_formats_cover_the_signals_of_the_runs_with_margin(double_runs):
    # Read from the header and the traces directly (not through derive_formats): every signal
    # of both double runs times the margin 4 fits the format of its quantity.
    import re
    text = (REPO / DEFAULT_HEADER).read_text()
    bits = {m[1]: int(m[2]) for m in re.finditer(r"static constexpr int k(\w+) = (\d+);", text)}
    signals = {"Position": ("y_x", "y_l", "x_rm", "l_rm", "xhat_x", "xhat_l"),
               "Velocity": ("v_xrm", "v_lrm", "xhat_vx", "xhat_vl"),
               "Acceleration": ("a_xr", "a_lr", "u_cx", "u_cl"),
               "Angle": ("y_theta",), "AngleRate": ("dtheta",),
               "Force": ("fd_hat_x", "fd_hat_l"),
               "Voltage": ("u_ff_x", "u_ff_l", "u_fb_x", "u_fb_l", "u_raw_x", "u_raw_l")}
    for run in double_runs.values():
        for quantity, names in signals.items():
            limit = (2 ** 31 - 1) / 2.0 ** bits[quantity]
            for name in names:
                peak = float(np.max(np.abs(np.asarray(run.trace[name], dtype=float))))
                assert 4.0 * peak < limit, (quantity, name, peak, limit)
    assert bits["Trig"] == 30  # holds cos(0) = 1 exactly


def test_config_value_out_of_format_is_refused(gains):
    bad = gains.config.replace(rope_max=10.0)  # valid in double, beyond the position format
    binding.LibraryController(bad, "double")
    with pytest.raises(LibraryError) as err:
        binding.LibraryController(bad, "fixed")
    assert "rope_max" in str(err.value) and "fixed-point format" in str(err.value)


def test_measurement_outside_its_format_faults(gains):
    ctl = binding.LibraryController(gains.config, "fixed")
    start = gains.trajectories
    ctl.reset(start.travel.start, start.hoist.start)
    u, s = ctl.step(100.0, start.hoist.start, 0.0)  # x beyond the position format
    # CS_FAULT_TRAVEL_POSITION (16): the cause named (issue 13 finding 4)
    assert ctl.faulted and s["faults"] == 16 and np.all(u == 0.0)
    ctl.reset(start.travel.start, start.hoist.start)
    u, s = ctl.step(start.travel.start, 1e3, 0.0)
    assert ctl.faulted and s["faults"] & 2
    ctl.reset(start.travel.start, start.hoist.start)
    u, s = ctl.step(start.travel.start, start.hoist.start, float("nan"))
    assert ctl.faulted and s["faults"] & 1
    ctl.reset(start.travel.start, start.hoist.start)
    u, s = ctl.step(start.travel.start, start.hoist.start, 50.0)
    assert ctl.faulted and s["faults"] & 4


def test_at_rest_every_scalar_holds_the_load_against_gravity(gains):
    # At rest with no swing, eq 5 leaves f_d,l = -c_l m g, fed forward as lambda_l f_d,l
    # (eq 19); the travel needs nothing. Relative error: double ~1e-16, float ~1e-7, fixed 3e-6
    # (c_l and c_l m held in Q0.31, 0.5 LSB / 1.8e-4 + 0.5 LSB / 1.4e-4): bound 4e-6 relative.
    cfg = gains.config
    hoist = cfg.hoist
    expected = hoist.bd / hoist.b * (-hoist.c * cfg.mass * cfg.gravity)
    for scalar in ("double", "float", "fixed"):
        ctl = binding.LibraryController(cfg, scalar)
        ctl.reset(0.0, 0.3)
        u, s = ctl.step(0.0, 0.3, 0.0)
        assert s["flags"] & int(Flag.FIXED_SATURATED) == 0
        assert abs(u[0]) <= 1e-6, scalar
        assert u[1] == pytest.approx(expected, rel=4e-6), scalar
