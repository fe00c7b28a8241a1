"""Design margins: the loop's poles on the model, and the parameter errors it tolerates — the
predicted edge checked against the nonlinear crane with the C++ controller."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from crane_servo.design.gains import DesignSettings, design
from crane_servo.design.margins import THIN_FACTOR, design_margins, loop_matrix, plant_matrices
from crane_servo.experiments.paper import Scenario, run_scenario
from crane_servo.model.params import paper_crane
from crane_servo.model.trips import paper_trips


def test_on_the_design_model_the_loop_has_the_controller_and_observer_poles():
    gains = design()
    margins = design_margins(gains)
    for g, m in zip(gains.axes(), margins.axes()):
        loop = np.sort_complex(np.linalg.eigvals(loop_matrix(g, g.A, g.B)))
        expected = np.sort_complex(np.concatenate([g.closed_loop_poles, g.observer_poles]))
        np.testing.assert_allclose(loop, expected, atol=1e-9)  # separation principle
        np.testing.assert_allclose(np.sort_complex(m.design_poles), expected, atol=1e-12)


def test_the_crane_integrates_the_velocity_over_the_sample():
    # A unit voltage held one sample from rest: the velocity is b, and the position has moved
    # by the integral of the velocity ramp-up (not 0, as the paper's Euler row says).
    axis = paper_crane().travel
    A_p, B_p = plant_matrices(axis, 0.01)
    a, b = design().travel.a, design().travel.b
    assert A_p[1, 1] == pytest.approx(a, rel=1e-12) and B_p[1, 0] == pytest.approx(b, rel=1e-12)
    tau = axis.J / axis.B
    assert B_p[0, 0] == pytest.approx(axis.K / axis.B * (0.01 - tau * (1 - a)), rel=1e-12)
    assert A_p[0, 1] == pytest.approx(tau * (1 - a), rel=1e-12)


def test_the_paper_design_margins():
    m = design_margins(design())
    # On the crane the poles move a little from the design's (0.88 travel, 0.74 hoist): the
    # position integrates over the sample, and the hoist lifts the load's inertia.
    assert m.travel.radius == pytest.approx(0.88, abs=0.02)
    assert m.hoist.radius == pytest.approx(0.74, abs=0.07)
    # The issue's far plants sit at the paper gains' edge: 5x the winch's force per volt
    # (5.18 tolerated) and a quarter of the trolley's mass (0.236); a larger K or a lighter
    # trolley, or both at once, is unstable.
    assert 4.0 < m.hoist.factors["K"][1] < 7.0 and m.travel.factors["K"][1] > 2.0
    assert 0.15 < m.travel.factors["J"][0] < 0.35
    assert m.travel.max_delay >= 1 and m.hoist.max_delay >= 1 and m.warnings() == []
    assert "none thin" in m.summary()


def _hoist_run(factor: float):
    crane = paper_crane()
    plant = dataclasses.replace(crane, hoist=crane.hoist.scaled(K=factor))
    return run_scenario(design(), Scenario("k", plant_crane=plant, trips=tuple(paper_trips()[:1])))


def test_the_predicted_force_per_volt_edge_is_where_the_crane_goes_unstable():
    edge = design_margins(design()).hoist.factors["K"][1]
    inside, outside = _hoist_run(0.9 * edge), _hoist_run(1.1 * edge)
    # Inside: the hoist settles (its voltage constant over the last second of t_p, the trip
    # on target); outside: it oscillates between the +-24 V limits and never settles.
    def late_swing_of_voltage(run):
        return float(np.ptp(run.trace["u_l"][-100:]))

    assert late_swing_of_voltage(inside) < 0.01 and inside.trips[0].final_error_l_mm < 0.5
    assert inside.trips[0].max_abs_voltage_l_v < 24.0
    assert late_swing_of_voltage(outside) == pytest.approx(48.0)
    assert outside.trips[0].final_error_l_mm > 2 * inside.trips[0].final_error_l_mm

def test_slow_poles_near_the_unit_circle_are_reported_thin():
    m = design_margins(design(settings=DesignSettings(travel_poles=(0.99, 0.995))))
    text = " ".join(m.travel.warnings())
    assert "closed-loop pole of modulus 0.99" in text and "thin margin on K" in text
    assert m.travel.factors["K"][1] < THIN_FACTOR
    assert m.hoist.warnings() == []


def test_design_warns_about_thin_margins_of_a_crane_file(tmp_path, capsys):
    from pathlib import Path

    from crane_servo.cli import main

    text = (Path(__file__).resolve().parents[2] / "examples" / "crane_paper.toml").read_text()
    slow = tmp_path / "slow.toml"
    slow.write_text(text.replace("poles = [0.62, 0.88]", "poles = [0.99, 0.995]"))
    assert main(["design", "--crane", str(slow), "--out", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    assert "warning: travel: thin margin on K" in out and "warning: hoist" not in out
