"""Property-based tests (hypothesis, issue 13 "Keep it fixed"): for the parameter files, the
design settings, the configuration and both controllers, any input either works or raises the
package's own error (a :class:`CraneServoError`), never a foreign exception; and what works
keeps the controller's promises (finite voltages within u_max, 0 V on a fault).

The profile (conftest.py) is derandomized with a bounded number of examples per property, so
`make test` runs the same inputs every time.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np
from hypothesis import given, strategies as st

from crane_servo.controller.binding import LibraryController
from crane_servo.types.config import ControllerConfig, Status
from crane_servo.controller.twin import TwinController
from crane_servo.design.gains import DesignSettings, design
from crane_servo.errors import CraneServoError
from crane_servo.model.params import CraneParams, Trajectories, load_json, paper_crane, \
    paper_trajectories, save_json

# Anything a user might put where a number belongs.
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.floats(min_value=-10.0, max_value=10.0),
                    st.integers(min_value=-2 ** 70, max_value=2 ** 70))
ANYTHING = st.one_of(NUMBERS, st.booleans(), st.none(), st.text(max_size=4),
                     st.lists(st.floats(), max_size=3),
                     st.builds(np.array, st.lists(st.floats(), min_size=0, max_size=4)),
                     st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))
JSON_VALUES = st.recursive(st.one_of(st.none(), st.booleans(), st.floats(), st.integers(),
                                     st.text(max_size=5)),
                           lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                   st.dictionaries(st.text(max_size=5), inner,
                                                                   max_size=3)),
                           max_leaves=8)


def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path of nested dicts (the places a mutation can hit)."""
    out = []
    for key, value in data.items():
        out.append(prefix + (key,))
        if isinstance(value, dict):
            out += _paths(value, prefix + (key,))
    return out


def _mutate(data: dict, path: tuple, value: Any, delete: bool) -> dict:
    data = json.loads(json.dumps(data))
    target = data
    for key in path[:-1]:
        target = target[key]
    if delete:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


def _all_finite(obj: Any) -> bool:
    return all(math.isfinite(v) if isinstance(v, float) else _all_finite(v)
               if dataclasses.is_dataclass(v) else True
               for v in (getattr(obj, f.name) for f in dataclasses.fields(obj)))


PARAM_DOCS = [(CraneParams, paper_crane()), (Trajectories, paper_trajectories())]


@given(which=st.sampled_from(PARAM_DOCS), data=st.data(), value=st.one_of(JSON_VALUES, NUMBERS),
       delete=st.booleans())
def test_a_mutated_parameter_file_loads_or_is_refused(tmp_path_factory, which, data, value,
                                                      delete):
    cls, good = which
    path = tmp_path_factory.mktemp("p") / "params.json"
    save_json(good, path)
    doc = json.loads(path.read_text())
    where = data.draw(st.sampled_from(_paths(doc)))
    path.write_text(json.dumps(_mutate(doc, where, value, delete)))
    try:
        loaded = load_json(cls, path)
    except CraneServoError:
        return
    assert isinstance(loaded, cls) and _all_finite(loaded)


@given(text=st.one_of(st.text(max_size=40), JSON_VALUES.map(json.dumps)),
       raw=st.binary(max_size=40), use_raw=st.booleans())
def test_any_file_content_loads_or_is_refused(tmp_path_factory, text, raw, use_raw):
    path = tmp_path_factory.mktemp("f") / "params.json"
    if use_raw:
        path.write_bytes(raw)
    else:
        path.write_text(text)
    try:
        load_json(CraneParams, path)
    except CraneServoError:
        pass


SETTING_FIELDS = [f.name for f in dataclasses.fields(DesignSettings)]


@given(name=st.sampled_from(SETTING_FIELDS),
       value=st.one_of(ANYTHING, st.tuples(NUMBERS, NUMBERS),
                       st.tuples(st.floats(-0.99, 0.99), st.floats(-0.99, 0.99))))
def test_design_settings_design_or_are_refused(name, value):
    try:
        settings = DesignSettings(**{name: value})
        gains = design(settings=settings)
    except CraneServoError:
        return
    assert gains.config.is_finite()
    json.loads(gains.to_json())          # valid, finite JSON


def _config_dicts() -> st.SearchStrategy:
    base = design().config.to_dict()

    @st.composite
    def mutated(draw: st.DrawFn) -> Any:
        data = base
        for _ in range(draw(st.integers(1, 3))):
            data = _mutate(data, draw(st.sampled_from(_paths(data))),
                           draw(st.one_of(ANYTHING, NUMBERS).map(_jsonable)),
                           draw(st.booleans()) and draw(st.booleans()))
        return data
    return mutated()


def _jsonable(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray) else value


def _within_limits(u: np.ndarray, config: ControllerConfig) -> bool:
    # 1e-6: in float the limit is float32(u_max), a little above the double for most values
    limits = np.array([config.travel.u_max, config.hoist.u_max]) * (1 + 1e-6)
    return bool(np.all(np.abs(np.reshape(u, (-1, 2))) <= limits))


def _check_step(u: np.ndarray, status: Status, config: ControllerConfig) -> None:
    assert u.shape == (2,) and np.all(np.isfinite(u))
    assert _within_limits(u, config)
    if status == Status.FAULT:
        assert np.all(u == 0)


@given(data=_config_dicts(), backend=st.sampled_from(["double", "float", "fixed", "twin"]))
def test_any_configuration_runs_or_is_refused(data, backend):
    try:
        config = ControllerConfig.from_dict(data)
        ctl = TwinController(config) if backend == "twin" else LibraryController(config, backend)
        ctl.reset(0.05, 0.25)
        ctl.start_move(0.5, 0.05)
    except CraneServoError:
        return
    for _ in range(5):
        u, status = ctl.step_voltages(0.05, 0.25, 0.0)
        _check_step(u, status, config)


CALLS = st.sampled_from(["reset", "start_move", "step", "step_voltages", "step_many"])
ARGS = st.one_of(NUMBERS, NUMBERS, ANYTHING, st.sampled_from([0.05, 0.25, 0.5, 0.0]))


@given(backend=st.sampled_from(["double", "float", "fixed", "twin"]),
       calls=st.lists(st.tuples(CALLS, st.tuples(ARGS, ARGS, ARGS)), min_size=1, max_size=12),
       rows=st.one_of(ANYTHING, st.builds(np.array, st.lists(st.lists(NUMBERS, min_size=3,
                                                                      max_size=3),
                                                             max_size=4))))
def test_any_call_sequence_works_or_is_refused(gains, backend, calls, rows):
    config = gains.config
    ctl = TwinController(config) if backend == "twin" else LibraryController(config, backend)
    for name, (a, b, c) in calls:
        try:
            if name == "reset":
                ctl.reset(a, b)
            elif name == "start_move":
                ctl.start_move(a, b, c)
            elif name in ("step", "step_voltages"):
                u, extra = getattr(ctl, name)(a, b, c)
                _check_step(u, ctl.last_status, config)
            elif backend != "twin":
                u_many = ctl.step_many(rows)
                assert np.all(np.isfinite(u_many)) and _within_limits(u_many, config)
        except CraneServoError:
            pass


PARAM_FIELDS = ([("travel", f.name) for f in dataclasses.fields(paper_crane().travel)]
                + [("hoist", f.name) for f in dataclasses.fields(paper_crane().hoist)]
                + [(None, n) for n in ("mass", "gravity", "u_max", "encoder_counts")])


@given(where=st.sampled_from(PARAM_FIELDS),
       value=st.one_of(ANYTHING, st.floats(min_value=1e-12, max_value=1e12),
                       st.integers(min_value=1, max_value=2 ** 33)))
def test_any_crane_parameter_designs_or_is_refused(where, value):
    crane = paper_crane()
    axis, name = where
    try:
        if axis is None:
            crane = dataclasses.replace(crane, **{name: value})
        else:
            crane = dataclasses.replace(
                crane, **{axis: dataclasses.replace(getattr(crane, axis), **{name: value})})
        gains = design(crane=crane)
    except CraneServoError:
        return
    assert gains.config.is_finite()
    TwinController(gains.config)         # what design() returns, the controller accepts
