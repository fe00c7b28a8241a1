"""Limits on every file the project reads (issue 24, items 6 and 7): a size limit, a nesting
limit, UTF-8 checked, every number finite and within its plausible range
(crane_servo/files/limits.py, docs/reference/file_formats.md "Limits"); a refusal is one line
and exit 2, never a traceback; summary.json is strict JSON."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from crane_servo.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "examples" / "crane_paper.toml"
SCENARIO = ROOT / "examples" / "scenario_paper.toml"


def _one_line(argv: list[str], capsys) -> str:
    capsys.readouterr()
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, (code, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err.strip()


def _crane(tmp_path: Path, old: str, new: str, suffix: str = ".toml") -> Path:
    text = PAPER.read_text()
    assert old in text
    path = tmp_path / f"crane{suffix}"
    path.write_text(text.replace(old, new, 1))
    return path


def test_a_device_is_refused_before_it_is_read(tmp_path, capsys):
    # Before: MemoryError (read_text of /dev/zero never ends).
    line = _one_line(["design", "--crane", "/dev/zero", "--out", str(tmp_path / "o")], capsys)
    assert "/dev/zero: cannot read: it is a character device, not a regular file" in line
    assert not (tmp_path / "o").exists()


def test_a_file_beyond_the_size_limit_is_refused(tmp_path, capsys):
    big = tmp_path / "crane.toml"
    with open(big, "wb") as fh:
        fh.truncate(16 * 2 ** 20 + 1)  # files/limits.py MAX_DOCUMENT_BYTES; sparse
    line = _one_line(["design", "--crane", str(big), "--out", str(tmp_path / "o")], capsys)
    assert "larger than 16 MiB" in line


@pytest.mark.parametrize("suffix", [".toml", ".json"])
@pytest.mark.parametrize("depth", [40, 100_000])
def test_nested_arrays_are_refused(tmp_path, capsys, suffix, depth):
    # Before: RecursionError at 100000 (TOML and JSON).
    path = tmp_path / f"crane{suffix}"
    if suffix == ".toml":
        path.write_text(PAPER.read_text().replace("name = \"paper\"",
                                                  "name = " + "[" * depth + "]" * depth))
    else:
        path.write_text('{"format": "crane_servo.crane/1", "name": ' + "[" * depth
                        + "]" * depth + "}")
    line = _one_line(["design", "--crane", str(path), "--out", str(tmp_path / "o")], capsys)
    assert "nested deeper than 16 tables or arrays" in line


def test_an_integer_of_5000_digits_is_refused(tmp_path, capsys):
    path = _crane(tmp_path, "encoder_counts_per_rev = 4096", "encoder_counts_per_rev = "
                  + "9" * 5000)
    assert "not valid TOML" in _one_line(["design", "--crane", str(path), "--out",
                                          str(tmp_path / "o")], capsys)


@pytest.mark.parametrize("old, new, field", [
    ("ts_s = 0.01", "ts_s = 5e-324", "design.ts_s: must be >= 1e-06"),
    ("t_final_s = 9.0", "t_final_s = 1e308", "design.t_final_s: must be <= 86400"),
    ("mass_kg = 0.8", "mass_kg = 1e308", "crane.mass_kg: must be <= 1e+06"),
    ("J = 75e-4", "J = 1.2595236901353016e+27", "crane.travel.J: must be <= 1e+09"),
    ("J = 75e-4", "J = 5e-324", "crane.travel.J: must be >= 1e-09"),
    ("k_theta_m_s = 0.2", "k_theta_m_s = 1e308", "design.k_theta_m_s: must be <= 20"),
    ("gravity_m_s2 = 9.81", "gravity_m_s2 = 1e-300", "crane.gravity_m_s2: must be >= 1"),
    ("voltage_limit_v = 24.0", "voltage_limit_v = 1e308",
     "crane.voltage_limit_v: must be <= 1000"),
    ("x_max_m = 0.6", "x_max_m = 1e308", "limits.x_max_m: must be <= 10000"),
    ("speed_max_m_s = 0.09", "speed_max_m_s = 1e308",
     "design.travel.speed_max_m_s: must be <= 20"),
])
def test_a_crane_number_beyond_its_plausible_range_is_refused(tmp_path, capsys, old, new,
                                                              field):
    # Before: accepted, or an OverflowError / ZeroDivisionError traceback.
    path = _crane(tmp_path, old, new)
    line = _one_line(["design", "--crane", str(path), "--out", str(tmp_path / "o")], capsys)
    assert f"{path}: {field}" in line, line
    assert not (tmp_path / "o").exists()


def test_a_scenario_k_theta_of_1e308_is_refused_before_the_run(tmp_path, capsys):
    # Before: the run drove +-24 V, faulted NONFINITE and wrote Infinity into summary.json.
    scenario = tmp_path / "scenario.toml"
    text = SCENARIO.read_text()
    assert "k_theta_m_s = 0.2" in text
    scenario.write_text(text.replace("k_theta_m_s = 0.2", "k_theta_m_s = 1e308", 1))
    line = _one_line(["run", "--crane", str(PAPER), "--scenario", str(scenario), "--out",
                      str(tmp_path / "o"), "--no-plots"], capsys)
    assert "runs[0].k_theta_m_s: must be <= 20" in line
    assert not (tmp_path / "o").exists()


SPEC = """[sweep]
samples = 4
[parameters.{name}]
{dist}
"""


@pytest.mark.parametrize("name, dist, says", [
    ("mass_kg", "dist = [1, 2]", "dist: must be one of"),                   # was TypeError
    ("theta0_deg", 'dist = "lognormal"\nmedian = 1.0\nsigma = 0.5\nhigh = -1',
     "holds 0 of the lognormal's probability"),                             # was all 0.0
    ("mass_kg", 'dist = "lognormal"\nmedian = 1.0\nsigma = 0.5\nhigh = -1', "mass_kg.high: "),
    ("theta0_deg", 'dist = "normal"\nmean = 0.0\nstd = 1.0\nlow = 40.0\nhigh = 41.0',
     "holds 0 of the normal's probability"),                                # was +-inf
    ("noise_counts", 'dist = "uniform"\nlow = -1.0\nhigh = 1.0', "noise_counts.low: "),
    ("mass_kg", 'dist = "normal"\nmean = 0.8\nstd = 0.3', "give low inside it"),
    ("mass_kg", 'dist = "uniform"\nlow = 1.0\nhigh = 1e308', "mass_kg.high: "),
    ("mass_kg", 'dist = "discrete"\nvalues = [1.0, -1.0]', "mass_kg.values: "),
])
def test_a_sweep_spec_outside_its_distribution_or_range_is_refused(tmp_path, capsys, name,
                                                                   dist, says):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.format(name=name, dist=dist))
    line = _one_line(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "0"],
                     capsys)
    assert str(spec) in line and says in line, line
    assert not (tmp_path / "o").exists()


def test_a_sweep_spec_that_is_not_utf8_is_refused(tmp_path, capsys):
    # Before: UnicodeDecodeError traceback.
    spec = tmp_path / "spec.toml"
    spec.write_bytes(b"[sweep]\nname = \"\xff\"\n")
    line = _one_line(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "0"],
                     capsys)
    assert f"{spec}: line 2: not UTF-8 text" in line


def test_a_npy_renamed_npz_is_refused(tmp_path, capsys):
    # Before: AttributeError traceback (np.load returned an array, not an archive).
    fake = tmp_path / "trace.npz"
    with open(fake, "wb") as fh:
        np.save(fh, np.zeros((3, 2)))
    line = _one_line(["compare", str(fake), str(fake)], capsys)
    assert f"{fake} is not a trace .npz" in line


def test_summary_text_is_strict_json():
    from crane_servo.files.writers import summary_text

    text = summary_text({"a": math.nan, "b": [math.inf, 1.5], "c": {"d": -math.inf}})
    assert json.loads(text, parse_constant=lambda c: pytest.fail(c)) == \
        {"a": None, "b": [None, 1.5], "c": {"d": None}}


def test_the_run_summary_is_strict_json(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", "--crane", str(PAPER), "--scenario", str(SCENARIO), "--out", str(out),
                 "--no-plots"]) == 0
    json.loads((out / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(c))
