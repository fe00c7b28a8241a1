"""Malformed documents of every file format the command line reads (issue 24, "bad input is
refused before anything runs"): hypothesis breaks one field of a valid file (a number beyond
any plausible range or not finite, a value of another type, an array nested 40 deep, an
unknown key), or its bytes (invalid UTF-8), and the command that reads it must refuse it in one
line, exit 2, with no traceback and no output.

In-process through ``crane_servo.cli.main``, so a few hundred examples per format run in
seconds (twice the profile's count: 300 in ``make test``, 10000 with
``CRANE_SERVO_HYPOTHESIS=long``).
"""

from __future__ import annotations

import copy
import json
import math
import shutil
import tomllib
from pathlib import Path
from typing import Any, Callable

import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from crane_servo.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAPER_CRANE = ROOT / "examples" / "crane_paper.toml"
PROFILE = ROOT / "python" / "crane_servo" / "links" / "rtdac" / "profiles" / "inteco_2d.toml"
EXAMPLES = 2 * settings.default.max_examples

#: A short scenario: one servo move and one open-loop excitation from ``exc.csv``.
SCENARIO = {
    "format": "crane_servo.scenario/1",
    "initial": {"x_m": 0.05, "l_m": 0.25, "theta_deg": 0.5},
    "controller": {"correction": "paper"},
    "runs": [{"name": "swing_control", "k_theta_m_s": 0.2}],
    "moves": [{"x_m": 0.10, "l_m": 0.25, "dwell_s": 0.0},
              {"kind": "excitation", "file": "exc.csv", "limits": {"x_max_m": 0.55}}],
    "plant": {"mass_kg": 1.0, "travel": {"J_factor": 1.1},
              "sensors": {"noise_counts": [0.1, 0.1, 0.1], "seed": 3},
              "actuators": {"pwm_step_v": 0.01}},
    "record": {"trace": "none", "plots": False},
}
SPEC = {
    "sweep": {"name": "fuzz", "samples": 2, "plan": "sobol", "seed": 1, "chunk": 2},
    "base": {"correction": "paper", "swing_control": True,
             "plant_options": {"friction_model": "stick_slip", "static_factor": 1.2}},
    "parameters": {"mass_kg": {"dist": "uniform", "low": 0.4, "high": 1.6},
                   "noise_counts": {"dist": "lognormal", "median": 0.2, "sigma": 0.7,
                                    "high": 1.5},
                   "theta0_deg": {"dist": "normal", "mean": 0.0, "std": 1.0, "low": -2.0,
                                  "high": 2.0},
                   "swing_control": {"dist": "discrete", "values": [True, False]}},
}

_DEEP: list[Any] = [1.0]
for _ in range(40):
    _DEEP = [_DEEP]
#: Values no field of any format accepts in place of a number.
NOT_A_NUMBER = [1e308, -1e308, 1e30, -1e30, math.nan, math.inf, -math.inf, 2 ** 70, -2 ** 70,
                "1.0", [1.0], {"a": 1.0}, _DEEP]
#: ... in place of a string, a boolean, a table or an array.
NOT_A_STRING = [1.0, [], {"a": "b"}, _DEEP, True]
NOT_A_BOOL = [2, "true", [], {"a": True}, _DEEP, math.nan]
NOT_A_TABLE = [1.0, "x", [1, 2], _DEEP, math.inf]
NOT_A_LIST = [1.0, "x", {"a": 1}, _DEEP, math.nan]


def _leaves(data: Any, path: tuple = ()) -> list[tuple]:
    """Every path into ``data`` (tables and arrays included)."""
    out = [path] if path else []
    items = data.items() if isinstance(data, dict) else (
        enumerate(data) if isinstance(data, list) else ())
    for key, value in items:
        out += _leaves(value, path + (key,))
    return out


def _bad_for(value: Any) -> list[Any]:
    if isinstance(value, bool):
        return NOT_A_BOOL
    if isinstance(value, (int, float)):
        return NOT_A_NUMBER
    if isinstance(value, str):
        return NOT_A_STRING
    if isinstance(value, dict):
        return NOT_A_TABLE
    return NOT_A_LIST


def _set(data: Any, path: tuple, value: Any) -> None:
    for key in path[:-1]:
        data = data[key]
    data[path[-1]] = value


def _get(data: Any, path: tuple) -> Any:
    for key in path:
        data = data[key]
    return data


@st.composite
def broken(draw: Callable, base: dict, free: tuple[str, ...] = ()) -> tuple[str, bytes]:
    """A document of ``base`` with one field broken: ``(suffix, bytes)``."""
    doc = copy.deepcopy(base)
    paths = [p for p in _leaves(doc) if not (p and p[0] in free)]
    how = draw(st.sampled_from(["value", "value", "value", "unknown key", "utf-8"]))
    if how == "value":
        path = draw(st.sampled_from(paths))
        _set(doc, path, copy.deepcopy(draw(st.sampled_from(_bad_for(_get(doc, path))))))
    elif how == "unknown key":
        tables = [()] + [p for p in paths if isinstance(_get(doc, p), dict)]
        _get(doc, draw(st.sampled_from(tables)))["no_such_key_zz"] = 1.0
    suffix = draw(st.sampled_from([".toml", ".json"]))
    text = (json.dumps(doc) if suffix == ".json" else tomli_w.dumps(doc)).encode()
    if how == "utf-8":
        at = draw(st.integers(0, len(text)))
        text = text[:at] + draw(st.sampled_from([b"\xff", b"\xc3\x28", b"\xed\xa0\x80"])) \
            + text[at:]
    return suffix, text


def _refused(argv: list[str], out: Path, capsys: pytest.CaptureFixture) -> str:
    """Run the command: exit 2, one line on stderr, no traceback, nothing at ``out``."""
    capsys.readouterr()
    code = main(argv)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and lines[0].startswith("crane-servo: error: "), err
    assert not out.exists(), f"{out} was written"
    return lines[0]


@pytest.fixture
def work(tmp_path: Path) -> Path:
    (tmp_path / "exc.csv").write_text("u_x_v,u_l_v\n" + "1.0,0.0\n" * 20)
    return tmp_path


def _fresh(work: Path, name: str, data: bytes) -> Path:
    path = work / name
    path.write_bytes(data)
    out = work / "out"
    if out.exists():
        shutil.rmtree(out)
    return path


@settings(max_examples=EXAMPLES)
@given(case=broken(tomllib.loads(PAPER_CRANE.read_text()), free=("identification",)))
def test_a_broken_crane_file_is_refused(work, capsys, case):
    suffix, data = case
    crane = _fresh(work, f"crane{suffix}", data)
    _refused(["design", "--crane", str(crane), "--out", str(work / "out")], work / "out",
             capsys)


@settings(max_examples=EXAMPLES)
@given(case=broken(SCENARIO))
def test_a_broken_scenario_file_is_refused(work, capsys, case):
    suffix, data = case
    scenario = _fresh(work, f"scenario{suffix}", data)
    _refused(["run", "--crane", str(PAPER_CRANE), "--scenario", str(scenario), "--out",
              str(work / "out"), "--no-plots"], work / "out", capsys)


_CELLS = ["nan", "inf", "-inf", "1e308", "-1e400", "1001", "x", "", "1,2", "\xff"]


@settings(max_examples=EXAMPLES)
@given(row=st.integers(0, 20), column=st.integers(0, 1), cell=st.sampled_from(_CELLS),
       header=st.booleans())
def test_a_broken_excitation_file_is_refused(work, capsys, row, column, cell, header):
    rows = [["u_x_v", "u_l_v"]] + [["1.0", "0.0"] for _ in range(20)]
    if header:
        row = 0
    rows[row][column] = cell
    data = "\n".join(",".join(r) for r in rows).encode().replace("\xff".encode(), b"\xff")
    _fresh(work, "exc.csv", data)
    scenario = work / "scenario.toml"
    scenario.write_text(tomli_w.dumps(SCENARIO))
    _refused(["run", "--crane", str(PAPER_CRANE), "--scenario", str(scenario), "--out",
              str(work / "out"), "--no-plots"], work / "out", capsys)


@pytest.fixture(scope="module")
def travel_log(tmp_path_factory) -> list[list[str]]:
    """The first 300 rows of an identification log of ``excite --simulate``."""
    ex = tmp_path_factory.mktemp("excite") / "ex"
    assert main(["excite", "--crane", str(PAPER_CRANE), "--out", str(ex), "--simulate"]) == 0
    lines = (ex / "log_travel.csv").read_text().splitlines()[:301]
    return [line.split(",") for line in lines]


#: Per column, values no crane logs (a time of -1e308 goes back in time).
_LOG_CELLS = {"t": ["nan", "inf", "-1e308"], "y_x": ["nan", "inf", "1e5", "-1e308"],
              "y_l": ["nan", "0", "-0.1", "1e308"], "y_theta": ["nan", "inf", "2", "-4"],
              "u_x": ["nan", "inf", "-inf", "24.5", "-1e308"],
              "u_l": ["nan", "inf", "25", "-25"],
              "load_mass": ["-1", "0", "nan", "inf", "1e7", "-0.0"]}


@settings(max_examples=EXAMPLES)
@given(column=st.sampled_from(sorted(_LOG_CELLS)), row=st.integers(2, 300),
       data=st.data())
def test_a_broken_identify_log_is_refused_naming_file_column_and_row(travel_log, work, capsys,
                                                                     column, row, data):
    rows = copy.deepcopy(travel_log)
    rows[row][rows[0].index(column)] = data.draw(st.sampled_from(_LOG_CELLS[column]))
    log = _fresh(work, "log.csv", "\n".join(",".join(r) for r in rows).encode())
    out = work / "out"
    line = _refused(["identify", str(log), "--crane", str(PAPER_CRANE), "--out", str(out)],
                    out, capsys)
    assert f"{log}: column {column}, row {row}: " in line, line


@settings(max_examples=EXAMPLES)
@given(case=broken(SPEC))
def test_a_broken_sweep_spec_is_refused(work, capsys, case):
    suffix, data = case
    spec = _fresh(work, f"spec{suffix}", data)
    _refused(["sweep", str(spec), "--out", str(work / "out"), "--workers", "0"], work / "out",
             capsys)


@settings(max_examples=EXAMPLES)
@given(case=broken(tomllib.loads(PROFILE.read_text())))
def test_a_broken_rtdac_profile_is_refused(work, capsys, case):
    suffix, data = case
    profile = _fresh(work, f"profile{suffix}", data)
    _refused(["rtdac", "--profile", str(profile), "--list", "--out", str(work / "out")],
             work / "out", capsys)
