"""The command line: design writes its files, paper writes the experiment's outputs."""

from __future__ import annotations

import json

from crane_servo.cli import main


def test_design_prints_gains_and_writes_json_and_header(tmp_path, capsys):
    assert main(["design", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "eig(A-BK)" in out and "0.6200" in out and "0.8800" in out
    assert json.loads((tmp_path / "gains.json").read_text())["ts"] == 0.01
    assert "crane_servo_gains_d" in (tmp_path / "crane_servo_gains.h").read_text()


def test_paper_prints_the_metric_table_and_writes_the_summary(tmp_path, capsys):
    assert main(["paper", "--out", str(tmp_path), "--backend", "python", "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "no_swing_control" in out and "lower" in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["backend"] == "python" and len(summary["swing_control"]["trips"]) == 4


def test_errors_of_the_package_become_exit_code_2(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["paper", "--out", str(out), "--backend", "python", "--scalar", "float"]) == 2
    assert "double only" in capsys.readouterr().err
    assert not out.exists()   # a failed run leaves no output folder


def test_parity_reports_every_implementation(capsys):
    assert main(["parity"]) == 0
    out = capsys.readouterr().out
    for name in ("double vs Python twin", "float  vs Python twin", "fixed  vs double"):
        assert name in out


def test_version_is_the_one_version_hpp_holds(capsys):
    """One version source: include/crane_servo/version.hpp (CMake and pyproject read it)."""
    import re
    from pathlib import Path

    import pytest

    header = (Path(__file__).resolve().parents[2] / "include" / "crane_servo" /
              "version.hpp").read_text()
    version = re.search(r'CRANE_SERVO_VERSION_STRING "([^"]+)"', header).group(1)
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"crane-servo {version}\n"
