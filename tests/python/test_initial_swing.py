"""The closed loop with a real swing: the paper's four trips starting from a 1, 2 or 3 degree
swing, on the simulated crane (stick-slip friction, 4096-count encoders).

With the smooth t_p correction (the default of a designed configuration) the swing damping
stays on into t_p and the correction never steps the reference velocity: the swing is damped
below its initial value and the trips meet the acceptance numbers. With the paper's correction
the velocity step at t_f re-excites the swing (the reason the smooth mode exists).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from crane_servo.types.config import CorrectionMode
from crane_servo.experiments.paper import Run, Scenario, run_scenario
from crane_servo.model.trips import paper_trips

# Acceptance numbers (README "What `make demo` shows"): per trip.
FINAL_X_MM, FINAL_L_MM, U_MAX_V, TRACKING_MM = 0.2, 0.1, 24.0, 2.0

# Measured with the smooth correction over 1-3 degrees, all four trips (library, double):
# final error x <= 0.022 mm, l <= 0.025 mm; tracking x <= 0.038 mm, l <= 0.029 mm; largest
# swing in t_p 0.195 deg (3 deg start), at the end of trip 1 0.19 deg; |u_x| <= 8.7 V,
# |u_l| <= 19.8 V (the hoist's own load; 24 V is the limit). Regression bounds: 3x those.
SMOOTH_FINAL_X_MM, SMOOTH_FINAL_L_MM = 0.066, 0.075
SMOOTH_TRACKING_MM = 0.12
SMOOTH_TP_SWING_DEG = 0.6


def _run(gains, degrees: float, mode: CorrectionMode, backend: str = "library") -> Run:
    g = dataclasses.replace(gains, config=gains.config.replace(correction=mode))
    scenario = Scenario(f"swing_{degrees:g}deg_{mode.name.lower()}",
                        initial_swing=(math.radians(degrees), 0.0))
    return run_scenario(g, scenario, backend=backend)  # type: ignore[arg-type]


def _trip_rows(run: Run, trip: int, n_trip: int) -> slice:
    return slice((trip - 1) * n_trip, trip * n_trip)


@pytest.fixture(scope="module", params=[1.0, 2.0, 3.0], ids=lambda d: f"{d:g}deg")
def smooth_run(request, gains):
    return request.param, _run(gains, request.param, CorrectionMode.SMOOTH)


def test_smooth_correction_damps_the_swing_below_its_initial_value(smooth_run, gains):
    degrees, run = smooth_run
    config = gains.config
    n_trip = config.n_final + config.n_correction
    theta = np.degrees(np.abs(run.trace["theta"]))
    for trip in range(1, 5):
        rows = theta[_trip_rows(run, trip, n_trip)]
        end = rows[-100:].max()          # the last second: a pendulum period or more
        t_p = rows[config.n_final:].max()
        print(f"{degrees:g} deg, trip {trip}: t_p max {t_p:.3f} deg, end {end:.3f} deg")
        assert end < degrees
        assert t_p <= SMOOTH_TP_SWING_DEG  # not re-excited in the correction phase
    # trip 1 starts from the swing: its end swing is a small part of it
    assert theta[_trip_rows(run, 1, n_trip)][-100:].max() < 0.2 * degrees


def test_smooth_correction_meets_the_acceptance_numbers(smooth_run):
    degrees, run = smooth_run
    assert run.faults == 0
    for t in run.trips:
        print(f"{degrees:g} deg trip {t.trip}: e_x {t.final_error_x_mm:.4f} mm, "
              f"e_l {t.final_error_l_mm:.4f} mm, track {t.max_tracking_error_x_mm:.3f} / "
              f"{t.max_tracking_error_l_mm:.3f} mm, |u| {t.max_abs_voltage_x_v:.2f} / "
              f"{t.max_abs_voltage_l_v:.2f} V")
        assert t.final_error_x_mm <= min(FINAL_X_MM, SMOOTH_FINAL_X_MM)
        assert t.final_error_l_mm <= min(FINAL_L_MM, SMOOTH_FINAL_L_MM)
        assert max(t.max_abs_voltage_x_v, t.max_abs_voltage_l_v) <= U_MAX_V
        assert max(t.max_tracking_error_x_mm, t.max_tracking_error_l_mm) <= \
            min(TRACKING_MM, SMOOTH_TRACKING_MM)


def test_smooth_reference_lands_on_the_target_at_rest(smooth_run, gains):
    """The last correction sample leaves the travel reference on the target: the trace's
    reference of the first sample after a trip (the next trip's j = 0) is the trip's target,
    and its velocity is 0 (to the Euler sums' rounding: 1e-15 m, 1e-16 m/s in double)."""
    _, run = smooth_run
    n_trip = gains.config.n_final + gains.config.n_correction
    t = run.trace
    trips = paper_trips(gains.trajectories)
    assert len(trips) == 4
    for i, trip in enumerate(trips[:-1], start=1):
        k = i * n_trip                   # j = 0 of the next trip
        assert t["j"][k] == 0
        assert t["x_rm"][k] == trip.x_target and t["v_xrm"][k] == 0.0


def test_paper_correction_re_excites_the_swing(gains):
    """Documents why the smooth mode exists: with 3 degrees of initial swing, damped to about
    0.14 deg by t_f, the paper's velocity step at t_f (damping off) swings the load up to
    7.2 deg in t_p and the trolley ends 0.35 mm off (measured); the smooth mode keeps t_p
    below 0.2 deg and ends within 0.02 mm."""
    config = gains.config
    paper = _run(gains, 3.0, CorrectionMode.PAPER)
    smooth = _run(gains, 3.0, CorrectionMode.SMOOTH)
    rows = slice(0, config.n_final + config.n_correction)  # trip 1
    swing = {name: np.degrees(np.abs(run.trace["theta"][rows]))
             for name, run in (("paper", paper), ("smooth", smooth))}
    at_tf = swing["paper"][config.n_final]
    t_p = {name: s[config.n_final:].max() for name, s in swing.items()}
    print(f"3 deg: at t_f {at_tf:.3f} deg; t_p max paper {t_p['paper']:.3f}, "
          f"smooth {t_p['smooth']:.3f} deg; e_x paper {paper.trips[0].final_error_x_mm:.3f}, "
          f"smooth {smooth.trips[0].final_error_x_mm:.4f} mm")
    assert at_tf < 0.3                                 # damped by t_f in both modes ...
    assert t_p["paper"] > 5.0 and t_p["paper"] > 20 * t_p["smooth"]   # ... then re-excited
    assert paper.trips[0].final_error_x_mm > FINAL_X_MM  # misses the acceptance number
    assert smooth.trips[0].final_error_x_mm < paper.trips[0].final_error_x_mm / 5


def test_twin_runs_the_smooth_closed_loop_like_the_library(gains):
    """The Python twin implements the smooth mode too: the same closed loop, the same trace."""
    lib = _run(gains, 2.0, CorrectionMode.SMOOTH, "library")
    twin = _run(gains, 2.0, CorrectionMode.SMOOTH, "python")
    for name in ("u_x", "u_l", "x_rm", "v_xrm", "theta"):
        assert np.array_equal(lib.trace[name], twin.trace[name]), name
