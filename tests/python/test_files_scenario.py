"""Scenario files: the paper's file is the paper's four trips; each rule refuses a file with
FILE: FIELD: RULE; excitation voltages come inline or from CSV; written files load back."""

from __future__ import annotations

import copy
import re
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from crane_servo.types.config import CorrectionMode, HoistZone
from crane_servo.files import (ExcitationMove, FileError, ServoMove, load_crane, load_scenario,
                               write_scenario)
from crane_servo.model.trips import paper_trips
from crane_servo.sim.options import PlantOptions

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
CRANE = load_crane(EXAMPLES / "crane_paper.toml")
PAPER_DATA = tomllib.loads((EXAMPLES / "scenario_paper.toml").read_text())


def _write(tmp_path: Path, change, name: str = "scenario.toml") -> Path:
    data = copy.deepcopy(PAPER_DATA)
    change(data)
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def test_the_paper_file_is_the_paper_experiment():
    s = load_scenario(EXAMPLES / "scenario_paper.toml", crane=CRANE)
    assert list(s.trips()) == paper_trips()
    assert [(r.name, r.k_theta) for r in s.runs] == [("swing_control", 0.2),
                                                     ("no_swing_control", 0.0)]
    assert s.correction == CorrectionMode.PAPER and s.plant.options == PlantOptions()
    assert s.plant.crane(CRANE.params) is CRANE.params  # no difference: the model itself
    assert (s.initial.x, s.initial.l, s.initial.theta) == (0.05, 0.25, 0.0)


def test_the_three_move_example_has_a_swing_three_moves_and_a_heavier_load():
    crane = load_crane(EXAMPLES / "crane_heavy.toml")
    s = load_scenario(EXAMPLES / "scenario_three_moves.toml", crane=crane)
    assert len(s.trips()) == 3 and s.initial.theta == pytest.approx(math.radians(2.0))
    plant = s.plant.crane(crane.params)
    assert plant.mass == pytest.approx(1.05 * crane.params.mass) and crane.params.mass == 1.6
    assert plant.travel.J == pytest.approx(1.1 * crane.params.travel.J)


@pytest.mark.parametrize("change, field, rule", [
    (lambda d: d["moves"][1].update(x_m=0.75), r"moves\[1\]\.x_m",
     r"0.75 m is outside the workspace \[0, 0.6\] m"),
    (lambda d: d["moves"][0].update(l_m=0.01), r"moves\[0\]\.l_m",
     r"outside the rope range \[0.02, 0.6\] m"),
    (lambda d: d["initial"].update(x_m=-0.1), r"initial\.x_m", "outside the workspace"),
    (lambda d: d["moves"][0].update(dwell_s=0.005), r"moves\[0\]\.dwell_s",
     "must be a whole number of samples"),
    (lambda d: d["initial"].update(theta_deg=25.0), r"initial\.theta_deg",
     "reaches the swing limit"),
])
def test_targets_outside_the_crane_are_refused_naming_the_crane(tmp_path, change, field, rule):
    path = _write(tmp_path, change)
    load_scenario(path)  # alone the file is well formed
    where = re.escape(str(path))
    with pytest.raises(FileError, match=rf"^{where}: {field}: .*{rule}.* \(crane file "):
        load_scenario(path, crane=CRANE)


@pytest.mark.parametrize("change, field, rule", [
    (lambda d: d["moves"][0].update(hoist_zone="accel"), r"moves\[0\]\.hoist_zone",
     "must be one of 'accelerating', 'decelerating'"),
    (lambda d: d["moves"][2].update(target=1.0), r"moves\[2\]\.target", "unknown key"),
    (lambda d: d.update(move=[]), "move", r"unknown key \(did you mean 'moves'\?\)"),
    (lambda d: d.update(plant={"mass_kg": -1.0}), r"plant\.mass_kg", "must be > 0"),
    (lambda d: d.update(plant={"travel": {"J_factor": 0.0}}), r"plant\.travel\.J_factor",
     "must be >= 0.001"),  # files/limits.py FACTOR_RANGE
    (lambda d: d.update(plant={"hoist": {"K_fctor": 2.0}}), r"plant\.hoist\.K_fctor",
     r"unknown key \(did you mean 'K_factor'\?\)"),
    (lambda d: d.update(plant={"sensors": {"noise_counts": [1.0, -1.0, 0.0]}}),
     r"plant\.sensors\.noise_counts", "must be >= 0"),
    (lambda d: d.update(plant={"actuators": {"input_delay_samples": -1}}),
     r"plant\.actuators\.input_delay_samples", "must be in"),
    (lambda d: d["runs"][1].update(name="swing_control"), r"runs\[1\]\.name",
     "the name of an earlier run"),
    (lambda d: d["runs"][0].update(name="a/b"), r"runs\[0\]\.name", "a file name"),
    (lambda d: d["controller"].update(correction="off"), r"controller\.correction",
     "must be one of 'paper', 'smooth'"),
    (lambda d: d.update(moves=[]), "moves", "needs at least one entry"),
    (lambda d: d.update(record={"trace": "parquet"}), r"record\.trace", "must be one of"),
])
def test_each_rule_refuses_the_file_naming_file_field_and_rule(tmp_path, change, field, rule):
    path = _write(tmp_path, change)
    with pytest.raises(FileError, match=rf"^{re.escape(str(path))}: {field}: .*{rule}"):
        load_scenario(path)


def _excitation(tmp_path: Path, move: dict, csv: str | None = None) -> Path:
    if csv is not None:
        (tmp_path / "u.csv").write_text(csv)
    return _write(tmp_path, lambda d: d.update(moves=[{"kind": "excitation", **move}]))


def test_excitation_voltages_inline_or_from_csv(tmp_path):
    inline = load_scenario(_excitation(tmp_path, {"u_x_v": [1.0, -1.0], "u_l_v": [0.0, 0.5],
                                                  "limits": {"speed_x_max_m_s": 0.1}}))
    move = inline.moves[0]
    assert isinstance(move, ExcitationMove) and move.hoist_bias == "hold"
    np.testing.assert_array_equal(move.u, [[1.0, 0.0], [-1.0, 0.5]])
    limits = move.limits.resolved(CRANE)
    assert limits.speed_x_max == 0.1 and limits.x_max == CRANE.x_max  # the rest: the crane's
    from_csv = load_scenario(_excitation(tmp_path, {"file": "u.csv"},
                                         "u_x_v,u_l_v\n1.0,0.0\n-1.0,0.5\n"))
    np.testing.assert_array_equal(from_csv.moves[0].u, move.u)


@pytest.mark.parametrize("move, csv, rule", [
    ({"u_x_v": [1.0]}, None, r"moves\[0\]\.u_l_v: is required"),
    ({"u_x_v": [1.0, 2.0], "u_l_v": [0.0]}, None,
     r"moves\[0\]\.u_l_v: must have as many values as u_x_v"),
    ({}, None, r"moves\[0\]\.file: give file"),
    ({"file": "u.csv", "u_x_v": [1.0], "u_l_v": [1.0]}, None, "not both"),
    ({"file": "u.csv"}, "u_x,u_l\n1,2\n", r"u\.csv: line 1: the header must be u_x_v,u_l_v"),
    ({"file": "u.csv"}, "u_x_v,u_l_v\n1,2\n3,nan\n", r"u\.csv: line 3: must be two finite"),
    ({"file": "u.csv"}, "u_x_v,u_l_v\n", r"u\.csv: no voltage rows"),
    ({"file": "nothere.csv"}, None, r"nothere\.csv: cannot read"),
    ({"u_x_v": [1.0], "u_l_v": [1.0], "hoist_bias": "gravity"}, None,
     r"hoist_bias: must be one of 'hold', 'none'"),
    ({"u_x_v": [1.0], "u_l_v": [1.0], "limits": {"x_min_m": 0.3, "x_max_m": 0.2}}, None,
     r"limits\.x_max_m: must be > x_min_m"),
])
def test_bad_excitations_are_refused(tmp_path, move, csv, rule):
    with pytest.raises(FileError, match=rule):
        load_scenario(_excitation(tmp_path, move, csv))


def test_a_written_scenario_loads_back_equal_with_its_csv(tmp_path):
    u = np.column_stack([np.sin(np.arange(50) / 5.0), np.zeros(50)])
    src = load_scenario(_write(tmp_path, lambda d: d.update(
        moves=[{"x_m": 0.3, "l_m": 0.3, "dwell_s": 1.0}],
        plant={"mass_kg": 1.0, "travel": {"J_factor": 1.2}, "sensors": {"seed": 3,
               "noise_counts": [0.5, 0.5, 0.2]}, "actuators": {"input_delay_samples": 2}})))
    import dataclasses
    src = dataclasses.replace(src, moves=src.moves + (
        ExcitationMove(u=u, name="sine", file="sine.csv"),
        ExcitationMove(u=u[:3], hoist_bias="none")))
    back = load_scenario(write_scenario(src, tmp_path / "out" / "s.toml"))
    assert (tmp_path / "out" / "sine.csv").exists()
    as_json = load_scenario(write_scenario(src, tmp_path / "json" / "s.json"))
    assert as_json.plant == src.plant and as_json.moves[0] == src.moves[0]
    assert back.plant == src.plant and back.runs == src.runs and back.initial == src.initial
    assert back.moves[0] == src.moves[0] and isinstance(back.moves[0], ServoMove)
    np.testing.assert_array_equal(back.moves[1].u, u)  # repr floats: exact
    np.testing.assert_array_equal(back.moves[2].u, u[:3])
    assert back.moves[2].hoist_bias == "none" and back.moves[0].zone == HoistZone.ACCELERATING
