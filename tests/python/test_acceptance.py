"""The acceptance numbers: the paper's run meets them, and each rule catches what it names."""

from __future__ import annotations

import dataclasses

import pytest

from crane_servo.experiments.acceptance import PAPER_CRITERIA, check_trips, criteria_for, passed
from crane_servo.experiments.metrics import TripMetrics

_GOOD = TripMetrics(trip=1, max_swing_deg=0.25, residual_swing_deg=0.13, final_error_x_mm=0.01,
                    final_error_l_mm=0.02, max_tracking_error_x_mm=0.02,
                    max_tracking_error_l_mm=0.03, rms_tracking_error_x_mm=0.01,
                    rms_tracking_error_l_mm=0.02, max_abs_voltage_x_v=8.7,
                    max_abs_voltage_l_v=19.6)


def test_the_paper_run_with_swing_control_meets_every_criterion(paper_runs):
    results = check_trips(paper_runs["swing_control"].trips)
    assert passed(results), [r.line() for r in results if not r.ok]


def test_without_swing_control_only_the_swing_rule_fails(paper_runs):
    # the paper's Fig. 8: the swing grows without damping (0.678 deg here) while tracking
    # stays as good
    results = {r.criterion.name: r for r in check_trips(paper_runs["no_swing_control"].trips)}
    assert not results["swing"].ok
    assert all(r.ok for name, r in results.items() if name != "swing")


@pytest.mark.parametrize("criterion", PAPER_CRITERIA, ids=lambda c: c.name)
def test_each_rule_fails_just_past_its_limit_and_names_the_worst_trip(criterion):
    metric = criterion.metrics[-1]
    bad = dataclasses.replace(_GOOD, trip=3, **{metric: criterion.limit * 1.001})
    results = {r.criterion.name: r for r in check_trips([_GOOD, bad])}
    assert not results[criterion.name].ok and results[criterion.name].worst_trip == 3
    assert "FAILED" in results[criterion.name].line()
    assert all(r.ok for name, r in results.items() if name != criterion.name)
    at_limit = dataclasses.replace(_GOOD, **{metric: criterion.limit})
    assert passed(check_trips([at_limit]))


def test_no_trips_is_an_error():
    with pytest.raises(ValueError):
        check_trips([])


def test_an_initial_swing_may_only_shrink_on_the_first_trip():
    start = dataclasses.replace(_GOOD, trip=1, max_swing_deg=2.0)  # the 2 deg it started with
    later = dataclasses.replace(_GOOD, trip=2, max_swing_deg=0.3)
    swing = {r.criterion.name: r for r in check_trips([start, later], initial_swing_deg=2.0)}
    assert swing["swing"].ok
    grown = dataclasses.replace(start, max_swing_deg=2.1)
    assert not {r.criterion.name: r for r in
                check_trips([grown, later], initial_swing_deg=2.0)}["swing"].ok
    # the allowance is the first trip's only: later trips keep the 0.5 deg
    late = dataclasses.replace(later, max_swing_deg=0.6)
    result = {r.criterion.name: r for r in check_trips([start, late], initial_swing_deg=2.0)}
    assert not result["swing"].ok and result["swing"].worst_trip == 2


def test_without_swing_control_the_swing_rule_is_not_checked():
    assert "swing" not in {c.name for c in criteria_for(False)}
    assert {c.name for c in criteria_for(True)} == {c.name for c in PAPER_CRITERIA}
