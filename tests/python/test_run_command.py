"""`crane-servo run` and `paper` from files: the paper's files give the paper's run bit for bit,
a non-paper scenario (initial swing, three moves, a heavier load) runs and meets the physics,
an open-loop excitation plays its voltages and stops at its safety limits."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from crane_servo.cli import main
from crane_servo.design.gains import design
from crane_servo.experiments.paper import paper_experiment
from crane_servo.experiments.scenario_run import DelayedPlant, hold_voltage, run_files
from crane_servo.experiments.trace import Trace
from crane_servo.files import load_crane, load_scenario
from crane_servo.files.scenario import ExcitationLimits, ExcitationMove, ScenarioFile, InitialState

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_the_paper_files_run_the_paper_experiment_bit_for_bit():
    crane = load_crane(EXAMPLES / "crane_paper.toml")
    ours = run_files(crane, load_scenario(EXAMPLES / "scenario_paper.toml", crane)).runs
    reference = paper_experiment(design())
    assert list(ours) == list(reference)
    for name, run in reference.items():
        np.testing.assert_array_equal(ours[name].trace.data, run.trace.data)
        assert ours[name].trips == run.trips


def test_run_three_moves_from_a_swing_with_a_heavier_load(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--crane", str(EXAMPLES / "crane_heavy.toml"), "--scenario",
                 str(EXAMPLES / "scenario_three_moves.toml"), "--out", str(out),
                 "--no-plots"]) == 0
    printed = capsys.readouterr().out
    assert "final_error_x" in printed and "starts with a 2 deg swing" in printed
    summary = json.loads((out / "summary.json").read_text())
    trips = summary["swing_control"]["trips"]
    assert len(trips) == 3 and summary["swing_control"]["plant_crane"]["mass"] == 1.68
    assert summary["files"]["crane_sha256"] == \
        json.loads((out / "gains.json").read_text())["provenance"]["crane_sha256"]
    # The 2 deg start swing is damped during trip 1 (to 0.15 deg at its end): below a quarter.
    assert trips[0]["max_swing_deg"] >= 2.0 and trips[0]["residual_swing_deg"] < 0.5
    for t in trips:
        # The paper's limits hold on every trip (achieved 21 V, 0.14/0.10 mm end, 0.15 mm
        # tracking), a 5 % heavier load and 10 % friction the model does not know
        # notwithstanding; the swing the moves cause stays below the paper's 0.5 deg (0.34).
        assert max(t["max_abs_voltage_x_v"], t["max_abs_voltage_l_v"]) <= 24.0
        assert t["final_error_x_mm"] <= 0.3 and t["final_error_l_mm"] <= 0.3
        assert max(t["max_tracking_error_x_mm"], t["max_tracking_error_l_mm"]) <= 2.0
    assert max(t["max_swing_deg"] for t in trips[1:]) <= 0.5
    trace = Trace.load(out / "trace_swing_control.csv")
    # 1 s of dwell after moves 1 and 2: the controller holds at the target within 3 counts.
    n_trip = 1400
    dwell = trace.rows((trace["trip"] == 1) & (trace["j"] >= n_trip))
    assert len(dwell) == 100 and len(trace) == 3 * n_trip + 200
    assert np.max(np.abs(dwell["x"] - 0.45)) < 3 * 2 * math.pi * 0.0375 / 4096


def test_controller_option_runs_the_named_controller(tmp_path, capsys):
    """``--controller enhanced`` runs the enhanced mode (its residual swing after t_f is below
    one theta count, 0.088 deg, where the paper's law leaves 0.13-0.24 deg), in one run named
    after it; ``paper`` is the default."""
    out = tmp_path / "enh"
    assert main(["paper", "--controller", "enhanced", "--out", str(out), "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert "enhanced" in summary and "swing_control" not in summary
    assert max(t["residual_swing_deg"] for t in summary["enhanced"]["trips"]) < 0.088
    with pytest.raises(SystemExit):  # argparse refuses an unknown name before anything runs
        main(["run", "--crane", "c.toml", "--scenario", "s.toml", "--controller", "nope",
              "--out", str(tmp_path / "x")])
    assert not (tmp_path / "x").exists()


def test_a_refused_scenario_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "s.toml"
    bad.write_text((EXAMPLES / "scenario_paper.toml").read_text().replace("x_m = 0.50",
                                                                          "x_m = 0.90", 1))
    out = tmp_path / "run"
    assert main(["run", "--crane", str(EXAMPLES / "crane_paper.toml"), "--scenario", str(bad),
                 "--out", str(out)]) == 2
    assert "moves[0].x_m: 0.9 m is outside the workspace" in capsys.readouterr().err
    assert not out.exists()


def _open_loop(u: np.ndarray, limits: ExcitationLimits = ExcitationLimits()) -> ScenarioFile:
    return ScenarioFile(name="exc", initial=InitialState(x=0.1, l=0.3),
                        moves=(ExcitationMove(u=u, limits=limits),))


def test_an_open_loop_step_reaches_the_speed_the_model_predicts():
    crane = load_crane(EXAMPLES / "crane_paper.toml")
    u = np.tile([3.0, 0.0], (300, 1))
    run = run_files(crane, _open_loop(u)).runs["swing_control"]
    tr = run.trace
    assert len(tr) == 300 and not run.trips  # no servo move, no trip figures
    # J v' + B v = K u - alpha1 at constant speed: v = (K u - alpha1) / B = 19.7 mm/s. The
    # swing the start excites pulls the trolley back and forth by c m g theta, so the speed is
    # averaged over the last 2 s (time constant J/B = 78 ms).
    p = crane.params.travel
    expected = (p.K * 3.0 - p.alpha1) / p.B
    late = tr["t"] >= 1.0
    speed = np.polyfit(tr["t"][late], tr["y_x"][late], 1)[0]
    assert speed == pytest.approx(expected, rel=0.005)  # achieved 0.13 %
    # The hoist held the load with the model's holding voltage: the rope did not run out.
    assert np.all(tr["u_l"] == hold_voltage(crane.params))
    assert np.max(np.abs(tr["l"] - 0.3)) < 1e-4
    assert np.all(np.isnan(tr["xhat_x"]))  # no controller ran


def test_a_safety_limit_stops_the_excitation_and_the_run(tmp_path):
    crane = load_crane(EXAMPLES / "crane_paper.toml")
    u = np.tile([12.0, 0.0], (500, 1))
    limits = ExcitationLimits(x_max=0.15)
    result = run_files(crane, _open_loop(u, limits))
    tr = result.runs["swing_control"].trace
    assert "measured x" in result.stopped["swing_control"] and "outside" in result.stopped[
        "swing_control"]
    # The trace ends at the last sample inside the limit; the next measurement was outside.
    assert len(tr) < 500 and tr["y_x"][-1] <= 0.15 and tr["x"][-1] > 0.14


class _Counter:
    """A plant whose measurement is the number of steps taken, and records what it gets."""

    def __init__(self):
        self.n, self.applied = 0, []

    @property
    def state(self):
        return np.zeros(6)

    def measure(self):
        return np.array([float(self.n), 0.0, 0.0])

    def step(self, u, ts):
        self.applied.append(float(u[0]))
        self.n += 1


def test_delays_shift_voltages_and_measurements_by_whole_samples():
    inner = _Counter()
    plant = DelayedPlant(inner, input_delay=2, measurement_delay=3, idle=np.array([-1.0, 0.0]))
    seen = []
    for k in range(6):
        seen.append(plant.measure()[0])
        plant.step(np.array([float(k), 0.0]), 0.01)
    assert seen == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0]  # y(k - 3), the first one before that
    assert inner.applied == [-1.0, -1.0, 0.0, 1.0, 2.0, 3.0]  # u(k - 2), idle before


def test_run_writes_the_excitation_figure_and_exits_1_on_a_stop(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    (tmp_path / "u.csv").write_text("u_x_v,u_l_v\n" + "12.0,0.0\n" * 200)
    scen.write_text('format = "crane_servo.scenario/1"\n[initial]\nx_m = 0.1\nl_m = 0.3\n'
                    '[[moves]]\nkind = "excitation"\nfile = "u.csv"\n'
                    '[moves.limits]\nspeed_x_max_m_s = 0.05\n')
    out = tmp_path / "out"
    assert main(["run", "--crane", str(EXAMPLES / "crane_paper.toml"), "--scenario",
                 str(scen), "--out", str(out)]) == 1
    assert "measured speed of x" in capsys.readouterr().out
    assert (out / "excitation_swing_control.png").stat().st_size > 10_000
    assert json.loads((out / "summary.json").read_text())["swing_control"]["stopped"]


def test_a_servo_move_after_an_excitation_starts_where_the_crane_is():
    crane = load_crane(EXAMPLES / "crane_paper.toml")
    from crane_servo.files.scenario import ServoMove

    push = ExcitationMove(u=np.tile([3.0, 0.0], (100, 1)), dwell=1.0)  # 1 s coasting to rest
    scenario = ScenarioFile(name="mix", initial=InitialState(x=0.1, l=0.3),
                            moves=(push, ServoMove(x=0.3, l=0.2)))
    run = run_files(crane, scenario).runs["swing_control"]
    tr = run.trace
    servo = tr.rows(tr["trip"] == 2)
    # The controller was reset at the measured position (the push moved the trolley 18.6 mm)
    # and its reference starts there; the move then ends on target (0.028 mm off).
    assert servo["x_rm"][0] == pytest.approx(servo["y_x"][0], abs=1e-12)
    assert servo["x"][0] - 0.1 > 0.01
    assert run.trips[0].trip == 2 and run.trips[0].final_error_x_mm < 0.1
