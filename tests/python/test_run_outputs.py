"""The files beside a run are the run's controller: every output folder's gains.json, header
and summary describe the configuration that ran (law, t_p correction, k_theta, its hash),
one pair per run where the runs differ, for ``paper``, ``run``, ``hil`` and ``rtdac``."""

from __future__ import annotations

import json
import re
from pathlib import Path

from crane_servo.cli import main
from crane_servo.types.config import ControllerConfig
from crane_servo.types.config_hash import config_hash

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _described(out: Path, run: str, files: list[str]) -> ControllerConfig:
    """The configuration the run's gains.json holds, checked against its header and summary."""
    gains_json, header = (out / f for f in files)
    data = json.loads(gains_json.read_text())
    config = ControllerConfig.from_dict(data["config"])
    digest = f"0x{config_hash(config):016x}"
    assert data["config_hash"] == digest
    text = header.read_text()
    law, correction = re.search(r"Law: (\w+), t_p correction: (\w+)", text).groups()
    assert digest in text
    assert re.search(rf"{config.k_theta!r}, /\* k_theta \*/", text)
    ran = json.loads((out / "summary.json").read_text())[run]["controller"]
    assert ran == {"name": ran["name"], "mode": law, "correction": correction,
                   "k_theta": config.k_theta, "config_hash": digest, "gains": files}
    return config


def test_paper_writes_each_runs_controller(tmp_path: Path) -> None:
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--no-plots"]) == 0
    swing = _described(out, "swing_control",
                       ["gains_swing_control.json", "crane_servo_gains_swing_control.h"])
    none = _described(out, "no_swing_control",
                      ["gains_no_swing_control.json", "crane_servo_gains_no_swing_control.h"])
    assert swing.correction == none.correction == 0  # the paper's t_p correction, as run
    assert (swing.k_theta, none.k_theta) == (0.2, 0.0)
    assert not (out / "gains.json").exists()  # no file that would describe only one of them


def test_run_writes_the_controller_of_its_scenario(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["run", "--crane", str(EXAMPLES / "crane_heavy.toml"), "--scenario",
                 str(EXAMPLES / "scenario_three_moves.toml"), "--out", str(out),
                 "--no-plots"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    runs = [k for k, v in summary.items() if isinstance(v, dict) and "controller" in v]
    assert runs == ["swing_control"]
    config = _described(out, "swing_control", ["gains.json", "crane_servo_gains.h"])
    assert config.k_theta == summary["swing_control"]["k_theta"]


def test_run_with_the_enhanced_mode_writes_the_enhanced_configuration(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert main(["run", "--crane", str(EXAMPLES / "crane_heavy.toml"), "--scenario",
                 str(EXAMPLES / "scenario_three_moves.toml"), "--out", str(out),
                 "--no-plots", "--controller", "enhanced"]) == 0
    config = _described(out, "swing_control", ["gains.json", "crane_servo_gains.h"])
    assert int(config.mode) == 1
    assert "Law: enhanced" in (out / "crane_servo_gains.h").read_text()


def test_rtdac_writes_the_controller_that_drove_the_board(tmp_path: Path) -> None:
    out = tmp_path / "rtdac"
    assert main(["rtdac", "--backend", "sim", "--max-samples", "60", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    run = next(k for k, v in summary.items() if isinstance(v, dict) and "controller" in v)
    config = _described(out, run, ["gains.json", "crane_servo_gains.h"])
    assert config.correction == 0 and config.k_theta == 0.2
