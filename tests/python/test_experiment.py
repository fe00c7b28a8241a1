"""The paper's experiment on the simulated crane meets the acceptance figures of Section V."""

from __future__ import annotations

import json

import pytest

from crane_servo.experiments.report import largest, metrics_table, write_outputs
from crane_servo.experiments.trace import TRACE_COLUMNS, Trace
from crane_servo.model.trips import paper_trips


@pytest.fixture(scope="module")
def runs(paper_runs):
    return paper_runs


def _trips(runs):
    return [(name, t) for name, run in runs.items() for t in run.trips]


def test_both_runs_have_four_trips_and_no_fault(runs):
    assert set(runs) == {"swing_control", "no_swing_control"}
    for run in runs.values():
        assert [t.trip for t in run.trips] == [1, 2, 3, 4]
        assert run.faults == 0


def test_voltages_stay_within_24_volts(runs):
    for name, t in _trips(runs):
        assert max(t.max_abs_voltage_x_v, t.max_abs_voltage_l_v) <= 24.0, (name, t.trip)


def test_final_position_errors(runs, gains):
    print("\n" + metrics_table(runs))
    count_x, count_l = (r * 1e3 for r in gains.crane.resolution[:2])  # one count [mm]
    for name, t in _trips(runs):
        # the acceptance numbers (README): 0.2 mm travel, 0.1 mm hoist
        assert t.final_error_x_mm <= 0.2, (name, t.trip)
        assert t.final_error_l_mm <= 0.1, (name, t.trip)
        # and what the encoders allow: within one travel count (0.058 mm; measured up to
        # 0.014 mm) and two hoist counts (0.041 mm; measured up to 0.025 mm)
        assert t.final_error_x_mm <= count_x, (name, t.trip)
        assert t.final_error_l_mm <= 2 * count_l, (name, t.trip)


def test_tracking_errors_below_2_mm(runs):
    for name, t in _trips(runs):
        assert t.max_tracking_error_x_mm <= 2.0, (name, t.trip)  # the acceptance number
        assert t.max_tracking_error_l_mm <= 2.0, (name, t.trip)
        # measured up to 0.023 mm travel, 0.028 mm hoist (README table): bound about 4x
        assert max(t.max_tracking_error_x_mm, t.max_tracking_error_l_mm) <= 0.1, (name, t.trip)


def test_swing_control_cuts_the_largest_swing_by_a_quarter(runs):
    swing = largest(runs, "max_swing_deg")
    print(f"largest swing: {swing}")
    assert swing["swing_control"] <= 0.75 * swing["no_swing_control"]  # the requirement
    # measured: 0.253 deg with, 0.678 without (63 % lower); at least half
    assert swing["swing_control"] <= 0.5 * swing["no_swing_control"]


def test_reference_model_ends_each_trip_on_its_target(runs, gains):
    """The t_p correction (Steps 1-4) brings the deviated reference back onto the target."""
    n_trip = gains.config.n_final + gains.config.n_correction
    trips = paper_trips(gains.trajectories)
    for run in runs.values():
        for number, rows in run.trace.trips():
            last = rows["j"] == n_trip - 1
            assert rows["x_rm"][last] == pytest.approx(trips[number - 1].x_target, abs=1e-12)
            assert rows["l_rm"][last] == pytest.approx(trips[number - 1].l_target, abs=1e-12)
            assert rows["v_xrm"][last] == pytest.approx(0.0, abs=1e-12)


def test_outputs_are_written(runs, gains, tmp_path):
    out = write_outputs(runs, gains, tmp_path, plots=False)
    summary = json.loads((out / "summary.json").read_text())
    keys = {"trip", "max_swing_deg", "residual_swing_deg", "final_error_x_mm",
            "final_error_l_mm", "max_tracking_error_x_mm", "max_tracking_error_l_mm",
            "rms_tracking_error_x_mm", "rms_tracking_error_l_mm", "max_abs_voltage_x_v",
            "max_abs_voltage_l_v"}
    for name in ("swing_control", "no_swing_control"):
        assert [set(t) for t in summary[name]["trips"]] == [keys] * 4
    assert summary["backend"] == "library" and summary["scalar"] == "double"
    trace = Trace.from_csv(out / "trace_swing_control.csv")
    assert trace.columns == TRACE_COLUMNS and len(trace) == 4 * 1400
    for name in ("gains_swing_control.json", "crane_servo_gains_no_swing_control.h",
                 "trace_no_swing_control.csv"):
        assert (out / name).stat().st_size > 0


def test_tracking_stays_bounded_with_model_mismatch_and_noise(gains):
    """Theorem (iii): a bounded model error gives a bounded tracking error.

    The simulated crane carries a 20 % heavier load, 10 % more trolley inertia and 20 % more
    trolley friction than the controller's model, and its encoders are noisy (0.3 counts rms).
    """
    import dataclasses

    from crane_servo.experiments.paper import Scenario, run_scenario
    from crane_servo.model.params import paper_crane
    from crane_servo.sim import PlantOptions

    model = paper_crane()
    plant = dataclasses.replace(model, mass=0.96, travel=model.travel.scaled(J=1.1, alpha1=1.2,
                                                                             alpha2=1.2))
    run = run_scenario(gains, Scenario("mismatch", plant_crane=plant, plant_options=PlantOptions(
        noise_std=(0.3, 0.3, 0.3), seed=7)))
    assert run.faults == 0
    for t in run.trips:
        assert max(t.max_tracking_error_x_mm, t.max_tracking_error_l_mm) <= 2.0, t
        # measured up to 0.27 mm travel / 0.10 mm hoist tracking and 0.24 / 0.10 mm final:
        # bounds 2-4x
        assert t.max_tracking_error_x_mm <= 1.0 and t.max_tracking_error_l_mm <= 0.4, t
        assert t.final_error_x_mm <= 0.5 and t.final_error_l_mm <= 0.2, t
