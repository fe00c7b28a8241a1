"""Images built for a configuration: the gains travel with the image, images are kept by the
configuration's hash, and a harness compares a board with the image's own configuration."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from crane_servo.types.config_hash import config_hash
from crane_servo.errors import ConfigError, CraneServoError
from crane_servo.experiments.hil import run_hil
from crane_servo.experiments.paper import paper_scenarios
from crane_servo.links.serial.peer import PeerPort
from crane_servo.target.image_gains import image_config, image_dir, image_for
from crane_servo.target.pil import default_config


@pytest.fixture(scope="module")
def root(tmp_path_factory, require_tool):
    require_tool("cmake")
    return tmp_path_factory.mktemp("images")


def test_an_image_is_built_once_per_configuration_and_reused(gains, root) -> None:
    said: list[str] = []
    config = default_config()
    first = image_for("posix-float", gains, config, root, notify=said.append)
    digest = f"{config_hash(config):016x}"
    assert first.build_dir == root / "fw-posix-float" / digest == image_dir(
        "posix-float", config, root)
    assert said[0] == f"building posix float for gains 0x{digest}: about 10 s"
    assert image_config(first) == config
    built = first.elf.stat().st_mtime_ns

    said.clear()
    again = image_for("posix-float", gains, config, root, notify=said.append)
    assert again.elf == first.elf and again.elf.stat().st_mtime_ns == built
    assert said == []  # reused: nothing to announce

    other = config.replace(k_theta=0.25)
    third = image_for("posix-float", gains, other, root, notify=said.append)
    assert third.build_dir.name == f"{config_hash(other):016x}" != digest
    assert image_config(third) == other and image_config(first) == config
    assert len(said) == 2 and said[0].startswith("building posix float")


def test_an_image_whose_gains_json_was_edited_is_refused(gains, root, tmp_path) -> None:
    image = image_for("posix-float", gains, default_config(), root)
    data = json.loads((image.build_dir / "gains.json").read_text())
    data["config"]["k_theta"] = 0.3
    (tmp_path / "gains.json").write_text(json.dumps(data))
    with pytest.raises(CraneServoError, match="hashes to 0x"):
        image_config(tmp_path)
    with pytest.raises(CraneServoError, match="does not exist"):
        image_config(tmp_path / "nothing")


def test_a_board_with_other_gains_is_refused_with_what_to_flash(gains) -> None:
    scenario = next(s for s in paper_scenarios() if s.name == "swing_control")
    config = scenario.controller_config(gains)
    board = PeerPort(config.replace(k_theta=0.25), "float", gains.crane.resolution)
    with pytest.raises(ConfigError) as caught:
        run_hil(gains, scenario, board, mismatch_hint="flash X.elf")
    assert str(caught.value).endswith(
        f"expected 0x{config_hash(config):016x}: flash X.elf")


def test_hil_builds_the_image_says_so_and_records_its_configuration(gains, root,
                                                                      tmp_path) -> None:
    """`crane-servo hil` on a build root of its own: it builds the host image for the paper's
    configuration (saying so first), runs one trip identical to the in-process library, and
    writes the image's files and configuration into the run's output; a second run reuses
    the image."""
    cmd = [sys.executable, "-m", "crane_servo", "hil", "--firmware", "host", "--trips", "1",
           "--build-root", str(tmp_path / "fw"), "--out", str(tmp_path / "out")]
    first = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert first.returncode == 0, first.stdout + first.stderr
    config = default_config()
    assert f"building posix float for gains 0x{config_hash(config):016x}" in first.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    image = summary["hil"]["image"]
    assert image_config(tmp_path / "fw" / "fw-posix-float" / f"{config_hash(config):016x}") \
        == config
    assert json.loads(open(image["gains"]).read())["config_hash"] == \
        summary["hil"]["board"]["config_hash"] == f"0x{config_hash(config):016x}"
    written = json.loads((tmp_path / "out" / "gains.json").read_text())
    assert written["config_hash"] == f"0x{config_hash(config):016x}"
    assert written["config"]["correction"] == 0  # the paper's t_p correction ran
    second = subprocess.run(cmd[:-2], capture_output=True, text=True, timeout=300,
                            check=False)
    assert second.returncode == 0, second.stdout + second.stderr
    assert "building" not in second.stderr


def test_build_image_prints_the_elf_of_the_design(tmp_path, require_tool) -> None:
    require_tool("cmake")
    out = subprocess.run([sys.executable, "-m", "crane_servo", "build-image", "--firmware",
                          "host", "--build-root", str(tmp_path)], capture_output=True,
                         text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    digest = f"{config_hash(default_config()):016x}"
    elf = tmp_path / "fw-posix-float" / digest / "crane_servo_fw"
    assert out.stdout.strip() == (f"posix float image for gains 0x{digest}: {elf} (its "
                                  f"configuration: {elf.parent / 'gains.json'})")
    assert elf.is_file()



def test_the_refusal_names_the_elf_to_flash_and_the_command_that_builds_it(tmp_path) -> None:
    from crane_servo.commands.hil import _mismatch_hint

    config = default_config()
    elf = image_dir("an386-float", config, tmp_path) / "crane_servo_fw.elf"
    assert _mismatch_hint("mps2-an386", config, str(tmp_path)) == (
        f"flash {elf}, which `crane-servo build-image --firmware mps2-an386` builds for them")
    assert _mismatch_hint("python", config, str(tmp_path)).startswith(f"flash {elf},")
