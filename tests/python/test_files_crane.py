"""Crane files: the paper's file is Table I and gives the paper's gains; each rule refuses a
file with FILE: FIELD: RULE; written files load back; the design records the file."""

from __future__ import annotations

import copy
import re
import subprocess
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from crane_servo.cli import main
from crane_servo.commands.paper import paper_files
from crane_servo.controller.binding import header_path
from crane_servo.design.codegen import render_header
from crane_servo.design.gains import DesignSettings, design
from crane_servo.files import FileError, load_crane, write_crane
from crane_servo.files.crane import CraneFile
from crane_servo.model.params import paper_crane, paper_trajectories

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
PAPER = EXAMPLES / "crane_paper.toml"
PAPER_DATA = tomllib.loads(PAPER.read_text())


def _write(tmp_path: Path, change, name: str = "crane.toml") -> Path:
    data = copy.deepcopy(PAPER_DATA)
    change(data)
    path = tmp_path / name
    path.write_text(json.dumps(data) if name.endswith(".json") else tomli_w.dumps(data))
    return path


def test_the_paper_file_is_table_i_and_table_iii():
    crane = load_crane(PAPER)
    assert crane.params == paper_crane()
    assert crane.trajectories() == paper_trajectories()
    assert crane.settings == DesignSettings()


def test_the_paper_file_gives_the_paper_gains_and_records_itself():
    gains, reference = load_crane(PAPER).design(), design()
    assert gains.config == reference.config  # every number the controller runs with
    for ours, theirs in zip(gains.axes(), reference.axes()):
        np.testing.assert_array_equal(ours.K, theirs.K)
        np.testing.assert_array_equal(ours.L, theirs.L)
    digest = gains.provenance["crane_sha256"]
    assert gains.provenance["crane_file"] == str(PAPER) and len(digest) == 64
    assert json.loads(gains.to_json())["provenance"]["crane_sha256"] == digest
    assert f"sha256 {digest}" in render_header(gains)
    assert "provenance" not in json.loads(reference.to_json())  # design() alone: unchanged


def test_the_packaged_paper_files_are_the_examples():
    crane, scenario = paper_files()
    assert crane.read_bytes() == PAPER.read_bytes()
    assert scenario.read_bytes() == (EXAMPLES / "scenario_paper.toml").read_bytes()


def test_json_is_read_like_toml(tmp_path):
    path = _write(tmp_path, lambda d: None, "crane.json")
    assert load_crane(path).params == paper_crane()


@pytest.mark.parametrize("change, field, rule", [
    (lambda d: d["crane"].update(mass_kg=-0.8), "crane.mass_kg", "must be > 0, got -0.8"),
    (lambda d: d["crane"]["hoist"].update(alpha1=-1e-3), "crane.hoist.alpha1",
     "must be >= 0, got -0.001"),
    (lambda d: d["design"]["travel"].update(poles=[0.62, 1.02]), "design.travel.poles",
     r"must be inside the unit circle \(\|p\| < 1\), got 1.02"),
    (lambda d: d["design"]["hoist"].update(poles=[0.7]), "design.hoist.poles",
     "must have 2 numbers, got 1"),
    (lambda d: d["crane"]["travel"].update(R_pp=1.0), "crane.travel.R_pp",
     r"unknown key \(did you mean 'R_p'\?\)"),
    (lambda d: d["design"].update(k_theta=0.2), "design.k_theta",
     r"unknown key \(did you mean 'k_theta_m_s'\?\)"),
    (lambda d: d["crane"]["travel"].pop("K"), "crane.travel.K", "is required"),
    (lambda d: d["crane"].update(encoder_counts_per_rev=4096.5),
     "crane.encoder_counts_per_rev", "must be an integer"),
    (lambda d: d["design"].update(t_correction_s=5.01), "design.t_correction_s",
     "must be an even number"),
    (lambda d: d["design"].update(t_final_s=9.005), "design.t_final_s",
     "must be a whole number of samples"),
    (lambda d: d["design"].update(k_theta_m_s=0.1), "design.k_theta_m_s",
     "theorem condition iv"),
    (lambda d: d["limits"].update(x_max_m=-1.0), "limits.x_max_m", "must be > x_min_m"),
    (lambda d: d["limits"].update(rope_max_m=0.01), "limits.rope_max_m",
     "must be > rope_min_m"),
    (lambda d: d["design"]["travel"].update(final_m=0.7), "design.travel.final_m",
     "must be <= 0.6"),
    (lambda d: d.update(format="crane/2"), "format", "must be 'crane_servo.crane/1'"),
])
def test_each_rule_refuses_the_file_naming_file_field_and_rule(tmp_path, change, field, rule):
    path = _write(tmp_path, change)
    with pytest.raises(FileError, match=rf"^{re.escape(str(path))}: {field}: .*{rule}"):
        load_crane(path)


def test_a_refused_crane_file_writes_nothing(tmp_path, capsys):
    path = _write(tmp_path, lambda d: d["crane"].update(mass_kg=0.0))
    out = tmp_path / "design"
    assert main(["design", "--crane", str(path), "--out", str(out)]) == 2
    assert f"{path}: crane.mass_kg: must be > 0" in capsys.readouterr().err
    assert not out.exists()


def test_a_design_the_gains_refuse_names_the_file(tmp_path):
    # The observer cannot be faster than loop poles at 0.05 with this little process noise.
    path = _write(tmp_path, lambda d: d["design"]["travel"].update(poles=[0.05, 0.06]))
    with pytest.raises(FileError, match=rf"^{path}: design refused: travel: observer poles"):
        load_crane(path).design()


def test_a_written_crane_file_loads_back_equal(tmp_path):
    heavy = paper_crane().__class__(**{**paper_crane().__dict__, "mass": 1.6})
    crane = CraneFile.from_params(heavy, settings=DesignSettings(sigma_fd=(3e-3, 2e-3)),
                                  name="heavy", identification={"logs": ["a.csv"],
                                                                "travel": {"J_ci": [1e-3, 2e-3]}})
    for name in ("c.toml", "c.json"):
        back = load_crane(write_crane(crane, tmp_path / name))
        assert back.params == crane.params and back.settings == crane.settings
        assert back.timing == crane.timing and back.trajectories() == crane.trajectories()
        assert (back.name, back.x_min, back.x_max) == ("heavy", crane.x_min, crane.x_max)
        assert back.identification == crane.identification


def test_the_writer_refuses_what_would_not_load(tmp_path):
    bad = CraneFile.from_params(paper_crane(), x_min=0.5, x_max=0.4)
    with pytest.raises(FileError, match="limits.x_max_m: must be > x_min_m"):
        write_crane(bad, tmp_path / "bad.toml")
    assert not any(tmp_path.iterdir())


def test_design_command_records_the_crane_file_in_json_and_header(tmp_path, capsys):
    out = tmp_path / "d"
    assert main(["design", "--crane", str(EXAMPLES / "crane_heavy.toml"), "--out",
                 str(out)]) == 0
    text = capsys.readouterr().out
    assert "margins" in text and "K x[" in text
    gains = json.loads((out / "gains.json").read_text())
    digest = gains["provenance"]["crane_sha256"]
    assert gains["crane"]["mass"] == 1.6
    assert f"crane_heavy.toml (sha256 {digest})" in (out / "crane_servo_gains.h").read_text()
    assert "margins: none thin" in text


def test_file_to_design_to_header_that_compiles(tmp_path, require_tool):
    # A path with "*/" must not end the header's comment early.
    folder = tmp_path / "lab*"
    folder.mkdir()
    path = _write(folder, lambda d: d["crane"].update(mass_kg=1.2))
    out = tmp_path / "d"
    assert main(["design", "--crane", str(path), "--out", str(out)]) == 0
    gcc = require_tool("gcc")
    include = header_path().parents[1]  # the crane_servo.h the package uses
    (out / "use.c").write_text('#include "crane_servo_gains.h"\n'
                               "int main(void) { return crane_servo_gains_d.mass == 1.2; }\n")
    subprocess.run([gcc, "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{include}", f"-I{out}",
                    str(out / "use.c"), "-o", str(out / "use")], check=True)
    assert subprocess.run([str(out / "use")]).returncode == 1  # the file's 1.2 kg
    assert "lab*_/crane.toml (sha256 " in (out / "crane_servo_gains.h").read_text()
