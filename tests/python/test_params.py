"""Parameter sets: the paper's values, units, JSON files, refusal of bad values.

The expected numbers are typed here from docs/paper_readings.md (Table I, Table III), so a file
that round-trips is compared with the paper, not only with what wrote it.
"""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from crane_servo.types.config import ControllerConfig
from crane_servo.design.gains import design
from crane_servo.errors import ConfigError
from crane_servo.model.params import (AxisParams, CraneParams, Trajectories, TripTiming, load_json,
                                      paper_crane, paper_trajectories, save_json, units)

#: Table I as docs/paper_readings.md reads it.
TABLE_I = {
    "travel": {"J": 75e-4, "B": 96.3e-3, "r_g": 13e-3, "R_p": 37.5e-3, "K": 14e-4,
               "alpha1": 23e-4, "alpha2": 21e-4},
    "hoist": {"J": 66e-4, "B": 24.55e-2, "r_g": 13e-3, "R_p": 13.5e-3, "K": 14e-4,
              "alpha1": 13e-4, "alpha2": 14e-4},
}
CRANE = {"mass": 0.8, "gravity": 9.81, "u_max": 24.0, "encoder_counts": 4096}
#: Table III and the timing (Ts = 10 ms, t_f = 9 s, t_p = 5 s).
TABLE_III = {
    "travel": {"accel": 0.0225, "speed": 0.09, "start": 0.05, "final": 0.50},
    "hoist": {"accel": 0.05, "speed": 0.10, "start": 0.25, "final": 0.05},
    "timing": {"ts": 0.01, "t_final": 9.0, "t_correction": 5.0},
}


def test_table_one_as_design_md_reads_it():
    c = paper_crane()
    for axis in ("travel", "hoist"):
        assert dataclasses.asdict(getattr(c, axis)) == TABLE_I[axis]
    assert {k: getattr(c, k) for k in CRANE} == CRANE


def test_table_three_and_timing():
    t = paper_trajectories()
    assert dataclasses.asdict(t) == TABLE_III
    assert (t.timing.n_final, t.timing.n_correction, t.timing.n_trip) == (900, 500, 1400)


def test_encoder_resolution_is_one_count_of_the_pulley():
    """2 pi R_p / 4096, worked out by hand to 6 digits (so to 1e-5 relative; measured 5e-6)."""
    res = paper_crane().resolution
    assert res == pytest.approx((57.5243e-6, 20.7087e-6, 1.53398e-3), rel=1e-5)


def test_every_value_has_a_unit():
    assert units(AxisParams)["R_p"] == "m"
    assert units(CraneParams)["mass"] == "kg"
    assert set(units(AxisParams)) == {f.name for f in dataclasses.fields(AxisParams)}


def test_crane_file_holds_table_one_with_units(tmp_path):
    """The file itself (read as plain JSON) holds the paper's numbers and their units, and
    reads back as the same crane."""
    path = tmp_path / "crane.json"
    save_json(paper_crane(), path)
    doc = json.loads(path.read_text())
    assert doc["type"] == "CraneParams"
    for axis in ("travel", "hoist"):
        assert doc["values"][axis] == TABLE_I[axis]
        assert doc["units"][axis]["R_p"] == "m"
    assert {k: doc["values"][k] for k in CRANE} == CRANE
    assert doc["units"]["mass"] == "kg" and doc["units"]["u_max"] == "V"
    loaded = load_json(CraneParams, path)
    for axis in ("travel", "hoist"):
        assert dataclasses.asdict(getattr(loaded, axis)) == TABLE_I[axis]
    assert {k: getattr(loaded, k) for k in CRANE} == CRANE


def test_trajectories_file_holds_table_three(tmp_path):
    path = tmp_path / "traj.json"
    save_json(paper_trajectories(), path)
    assert json.loads(path.read_text())["values"] == TABLE_III
    loaded = load_json(Trajectories, path)
    assert dataclasses.asdict(loaded) == TABLE_III
    assert loaded.timing.n_trip == 1400


def test_a_hand_written_file_is_read(tmp_path):
    """A file a user writes (not produced by save_json) with a heavier load."""
    values = {**{a: TABLE_I[a] for a in ("travel", "hoist")}, **CRANE, "mass": 1.2}
    path = tmp_path / "mine.json"
    path.write_text(json.dumps({"type": "CraneParams", "values": values}))
    c = load_json(CraneParams, path)
    assert c.mass == 1.2 and c.hoist.B == 24.55e-2


def test_loading_the_wrong_type_is_refused(tmp_path):
    save_json(paper_crane(), tmp_path / "p.json")
    with pytest.raises(ConfigError, match="CraneParams"):
        load_json(Trajectories, tmp_path / "p.json")


def test_a_file_with_an_unknown_field_is_refused(tmp_path):
    values = {**{a: TABLE_I[a] for a in ("travel", "hoist")}, **CRANE, "masss": 0.8}
    path = tmp_path / "typo.json"
    path.write_text(json.dumps({"type": "CraneParams", "values": values}))
    with pytest.raises(ConfigError, match="masss"):
        load_json(CraneParams, path)


@pytest.mark.parametrize("field, value", [("J", 0.0), ("B", -1.0), ("K", math.nan),
                                          ("R_p", math.inf)])
def test_bad_axis_values_are_refused(field, value):
    with pytest.raises(ConfigError, match=f"AxisParams.{field} must be"):
        dataclasses.replace(paper_crane().travel, **{field: value})


def test_zero_friction_is_allowed_zero_inertia_is_not():
    assert dataclasses.replace(paper_crane().hoist, alpha1=0.0, alpha2=0.0).alpha1 == 0.0
    with pytest.raises(ConfigError, match="AxisParams.J must be > 0"):
        dataclasses.replace(paper_crane().hoist, J=0.0)


def test_timing_must_be_whole_even_samples():
    with pytest.raises(ConfigError, match="t_final must be a whole number"):
        TripTiming(ts=0.01, t_final=9.005, t_correction=5.0)
    with pytest.raises(ConfigError, match="even"):
        TripTiming(ts=0.01, t_final=9.0, t_correction=5.01)


def test_scaled_axis_for_mismatch_studies():
    ax = paper_crane().travel.scaled(J=1.1, alpha1=2.0)
    assert ax.J == pytest.approx(75e-4 * 1.1, rel=1e-15)
    assert ax.alpha1 == pytest.approx(46e-4, rel=1e-15)
    assert (ax.B, ax.alpha2) == (96.3e-3, 21e-4)           # the others untouched


def test_controller_config_file_holds_the_papers_numbers():
    """to_dict -> JSON text -> from_dict gives the configuration back, and the text holds
    Table I/III values and the ZOH a = exp(-B Ts / J) computed here."""
    config = design().config
    data = json.loads(config.to_json())
    for axis in ("travel", "hoist"):
        p, ax = TABLE_I[axis], data[axis]
        # cont2discrete vs exp(): a few roundings (measured 1.6e-16)
        assert ax["a"] == pytest.approx(math.exp(-p["B"] * 0.01 / p["J"]), rel=4e-16)
        assert ax["c"] == pytest.approx(p["r_g"] * p["R_p"], rel=2e-16)
        assert (ax["alpha1"], ax["alpha2"], ax["u_max"]) == (p["alpha1"], p["alpha2"], 24.0)
        assert (ax["accel_max"], ax["speed_max"]) == (TABLE_III[axis]["accel"],
                                                      TABLE_III[axis]["speed"])
    assert (data["ts"], data["n_final"], data["n_correction"]) == (0.01, 900, 500)
    assert ControllerConfig.from_dict(data) == config
    with pytest.raises(ConfigError, match="ts"):
        ControllerConfig.from_dict({k: v for k, v in data.items() if k != "ts"})
