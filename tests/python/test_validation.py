"""Every public entry point checks types, finiteness and ranges and raises the package's own
error naming the field (issue 13, findings 8 and 9): parameters, files, design settings,
design(), the code generator, the configuration, the binding and the twin."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from crane_servo.controller.binding import LibraryController
from crane_servo.types.config import ControllerConfig
from crane_servo.controller.twin import ReferenceSample, TwinController
from crane_servo.design.codegen import render_header, write_header
from crane_servo.design.gains import DesignSettings, design
from crane_servo.errors import ConfigError, DesignError
from crane_servo.model.params import CraneParams, Trajectories, load_json, paper_crane, \
    paper_trajectories, save_json

#: Not numbers: each must be refused where a number is expected, never coerced.
NOT_NUMBERS = ["0.5", None, [0.5], (0.5,), True, np.array([0.5, 0.5]), {"v": 0.5}, 1j]


@pytest.mark.parametrize("value", NOT_NUMBERS, ids=repr)
def test_axis_parameters_refuse_what_is_not_a_number(value):
    with pytest.raises(ConfigError, match=r"AxisParams\.J must be a number"):
        dataclasses.replace(paper_crane().travel, J=value)


@pytest.mark.parametrize("change, message", [
    ({"mass": math.nan}, r"CraneParams\.mass must be finite"),
    ({"mass": 10 ** 400}, r"CraneParams\.mass is too large"),
    ({"encoder_counts": 9.7}, r"CraneParams\.encoder_counts must be an integer"),
    ({"encoder_counts": True}, r"CraneParams\.encoder_counts must be an integer"),
    ({"encoder_counts": 2 ** 40}, r"CraneParams\.encoder_counts must be in"),
    ({"travel": {"J": 1.0}}, r"CraneParams\.travel must be AxisParams"),
])
def test_crane_parameters_name_the_bad_field(change, message):
    with pytest.raises(ConfigError, match=message):
        dataclasses.replace(paper_crane(), **change)


def test_trajectories_refuse_a_wrong_part_and_an_absurd_sample_count():
    traj = paper_trajectories()
    with pytest.raises(ConfigError, match=r"Trajectories\.timing must be TripTiming"):
        dataclasses.replace(traj, timing=None)
    with pytest.raises(ConfigError, match=r"TripTiming\.t_final is .* more than"):
        dataclasses.replace(traj.timing, ts=1e-300)   # t_f / ts overflowed round() before


@pytest.mark.parametrize("edit, message", [
    (lambda v: v["travel"].__setitem__("J", "75e-4"), r"AxisParams\.J must be a number"),
    (lambda v: v.__setitem__("encoder_counts", 4096.5), r"encoder_counts must be an integer"),
    (lambda v: v.__setitem__("mass", None), r"CraneParams\.mass must be a number"),
    (lambda v: v.__setitem__("hoist", [1, 2]), r"CraneParams must be a JSON object|AxisParams "
                                                r"must be a JSON object"),
    (lambda v: v["travel"].pop("K"), r"AxisParams: missing field\(s\) K"),
])
def test_a_parameter_file_is_read_without_coercion(tmp_path, edit, message):
    path = tmp_path / "crane.json"
    save_json(paper_crane(), path)
    doc = json.loads(path.read_text())
    edit(doc["values"])
    path.write_text(json.dumps(doc))
    with pytest.raises(ConfigError, match=message):
        load_json(CraneParams, path)


@pytest.mark.parametrize("text", ["", "{", "[1, 2]", '{"type": "Trajectories"}', "NaN",
                                  '{"type": "Trajectories", "values": {"travel": NaN}}'])
def test_a_broken_parameter_file_is_a_config_error(tmp_path, text):
    path = tmp_path / "t.json"
    path.write_text(text)
    with pytest.raises(ConfigError):
        load_json(Trajectories, path)


@pytest.mark.parametrize("change, message", [
    ({"travel_poles": (math.nan, 0.88)}, r"travel_poles\[0\] must be finite"),
    ({"hoist_poles": (0.73,)}, r"hoist_poles must be two poles"),
    ({"k_theta": math.nan}, r"k_theta must be finite"),
    ({"k_theta": "0.2"}, r"k_theta must be a number"),
    ({"rope_min": 0.5, "rope_max": 0.1}, r"rope_max must be > rope_min"),
    ({"enforce_passivity": "no"}, r"enforce_passivity must be true or false"),
    ({"sigma_fd": (1e-3, math.inf)}, r"sigma_fd\[1\] must be finite"),
    ({"swing_limit": 2.0}, r"swing_limit must be in \(0, pi/2\]"),
])
def test_design_settings_name_the_bad_field(change, message):
    with pytest.raises(ConfigError, match="DesignSettings." + message):
        DesignSettings(**change)


def test_design_refuses_arguments_of_the_wrong_type():
    with pytest.raises(ConfigError, match="crane must be CraneParams"):
        design(crane=paper_trajectories())  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="settings must be DesignSettings"):
        design(settings={"k_theta": 0.2})  # type: ignore[arg-type]


def test_the_code_generator_refuses_non_finite_values(gains, tmp_path):
    bad = dataclasses.replace(gains, config=gains.config.replace(k_theta=math.nan))
    with pytest.raises(DesignError, match="k_theta = nan is not finite"):
        render_header(bad)
    with pytest.raises(DesignError, match="k_theta is not finite"):
        bad.to_json()
    with pytest.raises(DesignError):
        write_header(bad, tmp_path)
    assert list(tmp_path.iterdir()) == []   # nothing half-written
    # a double that float cannot hold is an inf in cs_config_f
    huge = dataclasses.replace(gains, config=gains.config.replace(mass=1e300))
    with pytest.raises(DesignError, match="mass = 1e\\+300 does not fit a float"):
        render_header(huge)
    with pytest.raises(ConfigError, match="travel.c is not finite"):
        gains.config.replace(travel=dataclasses.replace(gains.config.travel, c=math.inf)
                             ).to_json()


@pytest.mark.parametrize("change, message", [
    ({"n_final": 9.7}, "n_final must be an integer"),
    ({"n_final": 900.0}, "n_final must be an integer"),
    ({"enforce_passivity": "no"}, "enforce_passivity must be true or false"),
    ({"enforce_passivity": 2}, "enforce_passivity must be true or false"),
    ({"ts": "0.01"}, "ts must be a number"),
    ({"k_theta": None}, "k_theta must be a number"),
    ({"correction": 7}, "correction must be"),
    ({"travel": [1, 2]}, "travel must be a mapping"),
    ({"travel": {"a": 1}}, r"missing configuration field\(s\): travel.b"),
])
def test_controller_config_from_dict_does_not_coerce(gains, change, message):
    data = gains.config.to_dict()
    data.update(change)
    with pytest.raises(ConfigError, match=message):
        ControllerConfig.from_dict(data)


def test_controller_config_from_dict_names_missing_and_unknown_fields(gains):
    data = gains.config.to_dict()
    del data["hoist"]["u_max"]
    with pytest.raises(ConfigError, match=r"missing configuration field\(s\): hoist.u_max"):
        ControllerConfig.from_dict(data)
    data = gains.config.to_dict()
    data["gain"] = 1.0
    with pytest.raises(ConfigError, match=r"unknown configuration field\(s\): gain"):
        ControllerConfig.from_dict(data)
    assert ControllerConfig.from_dict(gains.config.to_dict()) == gains.config


@pytest.fixture(params=["library", "twin"])
def controller(request, gains):
    if request.param == "library":
        return LibraryController(gains.config)
    return TwinController(gains.config)


@pytest.mark.parametrize("value", ["0.05", None, [0.05], True, np.zeros((2, 2)), 10 ** 400],
                         ids=repr)
def test_controller_methods_refuse_what_is_not_a_number(controller, value):
    with pytest.raises(ConfigError, match="x0"):
        controller.reset(value, 0.25)
    controller.reset(0.05, 0.25)
    with pytest.raises(ConfigError, match="l_target"):
        controller.start_move(0.5, value)
    with pytest.raises(ConfigError, match="y_theta"):
        controller.step(0.05, 0.25, value)
    with pytest.raises(ConfigError, match="y_l"):
        controller.step_voltages(0.05, value, 0.0)
    u, _ = controller.step(0.05, 0.25, 0.0)    # the controller is unharmed
    assert np.all(np.isfinite(u)) and not controller.faulted


@pytest.mark.parametrize("zone", ["accelerating", None, 1.0, 2 ** 70])
def test_start_move_refuses_a_zone_that_is_not_an_integer(controller, zone):
    controller.reset(0.05, 0.25)
    with pytest.raises(ConfigError, match="zone"):
        controller.start_move(0.5, 0.05, zone)


def test_library_refuses_a_config_that_is_not_one_and_a_bad_scalar(gains):
    with pytest.raises(ConfigError, match="config must be a ControllerConfig"):
        LibraryController(gains.config.to_dict())  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="scalar must be"):
        LibraryController(gains.config, ["double"])  # type: ignore[arg-type]


@pytest.mark.parametrize("y, message", [
    (np.zeros((2, 3, 3)), r"got shape \(2, 3, 3\)"),   # was: stepped its first 6 numbers
    (np.zeros((4, 2)), r"got shape \(4, 2\)"),
    ([[0.05, 0.25, "x"]], "dtype"),
    ([[0.05, 0.25], [0.1]], "n x 3"),
    (np.array([[True, False, True]]), "dtype bool"),
    (np.array([[1j, 0, 0]]), "dtype complex"),
])
def test_step_many_refuses_what_is_not_n_by_3_numbers(gains, y, message):
    ctl = LibraryController(gains.config)
    ctl.reset(0.05, 0.25)
    with pytest.raises(ConfigError, match=message):
        ctl.step_many(y)
    assert ctl.step_many(np.array([0.05, 0.25, 0.0])).shape == (1, 2)   # one row still works


def test_twin_refuses_a_reference_sample_of_the_wrong_kind(gains):
    ctl = TwinController(gains.config)
    ctl.reset(0.05, 0.25)
    with pytest.raises(ConfigError, match="ReferenceSample"):
        ctl.step_with_reference((0.05, 0, 0.25, 0), 0.05, 0.25, 0.0)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="reference.l_rm must be a number"):
        ctl.step_with_reference(ReferenceSample(0.05, 0.0, "0.25", 0.0), 0.05, 0.25, 0.0)
    with pytest.raises(ConfigError, match="reference.phase"):
        ctl.step_with_reference(ReferenceSample(0.05, 0.0, 0.25, 0.0, phase=9), 0.05, 0.25, 0.0)
    with pytest.raises(ConfigError, match="reference.swing_damping"):
        ctl.step_with_reference(ReferenceSample(0.05, 0.0, 0.25, 0.0, swing_damping="yes"),
                                0.05, 0.25, 0.0)



@pytest.mark.parametrize("call, message", [
    (lambda c: c.reset(math.nan, 0.25), "x0 must be finite"),
    (lambda c: c.reset(0.05, math.inf), "l0 must be finite"),
    (lambda c: c.start_move(math.nan, 0.05), "x_target must be finite"),
    (lambda c: c.start_move(0.5, -math.inf), "l_target must be finite"),
])
def test_twin_messages_name_the_value(gains, call, message):
    ctl = TwinController(gains.config)
    with pytest.raises(ConfigError, match=message):
        call(ctl)


@pytest.mark.parametrize("change, message", [
    ({"k_theta": "0.2"}, r"Scenario\.k_theta must be a number"),
    ({"k_theta": -0.1}, r"Scenario\.k_theta must be >= 0"),
    ({"initial_swing": (math.nan, 0.0)}, r"Scenario\.initial_swing theta0 must be finite"),
    ({"initial_swing": 0.05}, r"Scenario\.initial_swing must be"),
    ({"plant_crane": {"mass": 0.8}}, r"Scenario\.plant_crane must be CraneParams"),
    ({"correction": "smooth"}, r"Scenario\.correction must be"),
])
def test_a_scenario_names_the_bad_field(change, message):
    from crane_servo.experiments.paper import Scenario

    with pytest.raises(ConfigError, match=message):
        Scenario("s", **change)
