"""`crane-servo identify` checks its logs column by column (issue 24, item 3): a load mass of
-1 or 0, an infinite voltage (never clipped to the limit first), a voltage beyond the crane's
limit, a time that goes back, a measurement that is not finite are refused in one line naming
the file, the column and the row, before anything is fitted or written; and a --check
scenario that would be refused is refused before --out is written (item 8)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from crane_servo.cli import main

ROOT = Path(__file__).resolve().parents[2]
PAPER = str(ROOT / "examples" / "crane_paper.toml")


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    """The three logs of the paper crane's simulated experiment (``excite --simulate``)."""
    ex = tmp_path_factory.mktemp("ex") / "ex"
    assert main(["excite", "--crane", PAPER, "--out", str(ex), "--simulate"]) == 0
    return {p.stem: p for p in ex.glob("log_*.csv")}


def _edited(logs: dict[str, Path], tmp_path: Path, column: str, row: int, value: str) -> list[str]:
    """The three logs, the travel one with ``column`` of data row ``row`` (1 = first) set to
    ``value`` (every row of it with ``row = 0``)."""
    with open(logs["log_travel"], newline="") as fh:
        rows = list(csv.reader(fh))
    at = rows[0].index(column)
    for r in (range(1, len(rows)) if row == 0 else [row]):
        rows[r][at] = value
    bad = tmp_path / "log_travel.csv"
    with open(bad, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    return [str(bad), str(logs["log_hoist"]), str(logs["log_hoist_added_load"])]


def _refused(argv: list[str], capsys) -> str:
    capsys.readouterr()
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, (code, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    return err.strip()


@pytest.mark.parametrize("mass", ["-1", "0"])
def test_a_load_mass_that_is_not_positive_is_refused(logs, tmp_path, capsys, mass):
    # Before: exit 0 and a crane file with travel J = 1.26e27.
    files = _edited(logs, tmp_path, "load_mass", 0, mass)
    out = tmp_path / "crane.toml"
    line = _refused(["identify", *files, "--out", str(out)], capsys)
    assert f"{files[0]}: column load_mass, row 1: must be a load mass > 0" in line
    assert not out.exists()


@pytest.mark.parametrize("column, row, value, rule", [
    ("u_x", 101, "inf", "must be a finite voltage within the crane's limit +-24 V"),
    ("u_l", 7, "-inf", "must be a finite voltage"),
    ("u_x", 12, "24.5", "within the crane's limit +-24 V"),   # the paper crane's 24 V
    ("y_x", 30, "nan", "must be a finite trolley position"),
    ("y_theta", 40, "2.0", "within +-pi/2 rad"),
    ("y_l", 50, "0", "must be a finite rope length"),
    ("t", 60, "0.0", "must increase"),
])
def test_a_corrupt_column_is_refused_naming_file_column_and_row(logs, tmp_path, capsys, column,
                                                                row, value, rule):
    # Before: an inf voltage was clipped to 24 V and fitted (exit 0).
    files = _edited(logs, tmp_path, column, row, value)
    out = tmp_path / "crane.toml"
    line = _refused(["identify", *files, "--out", str(out)], capsys)
    assert f"{files[0]}: column {column}, row {row}: " in line and rule in line, line
    assert not out.exists()


def test_a_load_mass_option_beyond_the_plausible_range_is_refused(logs, tmp_path, capsys):
    out = tmp_path / "crane.toml"
    log = str(logs["log_travel"])
    line = _refused(["identify", log, "--load", f"{log}=1e300", "--out", str(out)], capsys)
    assert "--load wants LOG=KG with a mass > 0 and <= 1e+06 kg" in line
    assert not out.exists()


def test_a_bad_check_scenario_is_refused_before_out_is_written(logs, tmp_path, capsys):
    # Before: the crane file was written, then --check refused.
    bad = tmp_path / "check.toml"
    bad.write_text('format = "crane_servo.scenario/1"\n[initial]\nx_m = 0.05\n')
    out, report = tmp_path / "crane.toml", tmp_path / "report"
    line = _refused(["identify", *map(str, logs.values()), "--out", str(out), "--report",
                     str(report), "--check", str(bad)], capsys)
    assert str(bad) in line and "initial.l_m: is required" in line
    assert not out.exists() and not report.exists()
