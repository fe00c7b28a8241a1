"""Processor-in-the-loop: the firmware images under qemu-system-arm against the host library.

Every image of :data:`crane_servo.target.images.IMAGES` is built once per session (under
``build/fw-pytest-<image>``; ``CRANE_SERVO_FW_BUILD_ROOT`` overrides ``build/``) and replays
the paper's experiment (4 trips, 5600 samples, recorded closed-loop and rounded to float32)
once; the tests compare those runs with the host library on the same stream:

* float images (M4F hard float, M3 and M0 soft float, the POSIX build): the host float
  library, bit for bit (``FLOAT_TOLERANCE_V`` = 0 V);
* fixed-point images: the host fixed-point library (the C ABI's ``_q`` functions) and the
  host double library within the fixed-point bound.

Plus the replay format, the safe state on a NaN measurement, the SysTick calibration and the
budgets (instructions per step, controller flash and RAM). Nothing is skipped: a missing
qemu-system-arm, arm-none-eabi-size or CMake fails the test with the tool's name
(``crane_servo.target.tools.require_tool``; ``make system`` installs them).
"""

from __future__ import annotations

import dataclasses
import os
import re
from pathlib import Path

import numpy as np
import pytest

from crane_servo.design.fixed_formats import FIXED_VS_DOUBLE_BOUND_V
from crane_servo.errors import CraneServoError
from crane_servo.model.trips import paper_trips
from crane_servo.target import budget, pil, replay_format
from crane_servo.target.images import IMAGES, Image, build_image
from crane_servo.target.qemu import FirmwareRun, run_image
from crane_servo.target.tools import source_dir

REPO = Path(__file__).resolve().parents[2]
BUILD_ROOT = Path(os.environ.get("CRANE_SERVO_FW_BUILD_ROOT", REPO / "build"))
QEMU_IMAGES = [name for name, spec in IMAGES.items() if spec.cross]
FLOAT_IMAGES = [name for name, spec in IMAGES.items() if spec.scalar == "float"]
FIXED_IMAGES = [name for name, spec in IMAGES.items() if spec.scalar == "fixed"]
#: Instructions per SysTick tick under -icount shift=0: 25 MHz mps2, 16 MHz nRF51.
INSN_PER_TICK = {"mps2-an386": 40.0, "mps2-an385": 40.0, "microbit": 62.5}

@pytest.fixture(scope="session")
def images():
    """Build each image once per session (lazily)."""
    cache: dict[str, Image] = {}

    def get(name: str) -> Image:
        if name not in cache:
            cache[name] = build_image(name, BUILD_ROOT / f"fw-pytest-{name}", REPO)
        return cache[name]

    return get


@pytest.fixture(scope="session")
def fw_stream():
    """The paper's experiment as the firmware receives it (float32)."""
    return pil.paper_stream()


@pytest.fixture(scope="session")
def references(fw_stream):
    """Host library voltages per scalar, filled by compare_image."""
    return {}


@pytest.fixture(scope="session")
def runs(images, fw_stream):
    """One full icount run of each image on the stream."""
    cache: dict[str, FirmwareRun] = {}

    def get(name: str) -> FirmwareRun:
        if name not in cache:
            cache[name] = run_image(images(name), fw_stream, icount=True, timeout=300)
        return cache[name]

    return get


# ---- without QEMU ------------------------------------------------------------------------------

def test_paper_stream_is_the_four_trips_in_float32(fw_stream):
    assert fw_stream.y.shape == (5600, 3)
    assert [(t.x_target, t.l_target, t.zone) for t in fw_stream.trips] == [
        (float(np.float32(t.x_target)), float(np.float32(t.l_target)), t.zone)
        for t in paper_trips()]
    np.testing.assert_array_equal(fw_stream.y, fw_stream.y.astype(np.float32))
    assert np.all(np.isfinite(fw_stream.y))


def test_replay_format_round_trip(tmp_path, fw_stream):
    y = fw_stream.y[:10]
    trips = list(fw_stream.trips[:2])
    path = replay_format.write_replay(tmp_path / "in.bin", y, trips, fw_stream.x0, fw_stream.l0)
    data = path.read_bytes()
    assert len(data) == 32 + 2 * 12 + 10 * 12
    header = np.frombuffer(data[:32], replay_format.HEADER_DTYPE)[0]
    assert header["magic"] == 0x49525343 and data[:4] == b"CSRI"  # replay_format.h
    assert header["n_samples"] == 10 and header["n_moves"] == 2
    y_back, trips_back, x0, l0 = replay_format.read_replay(path)
    np.testing.assert_array_equal(y_back, y)
    assert (x0, l0) == (fw_stream.x0, fw_stream.l0)
    assert [(t.x_target, t.l_target, t.zone) for t in trips_back] == \
        [(t.x_target, t.l_target, t.zone) for t in trips]


def test_replay_format_rejects_bad_input(tmp_path, fw_stream):
    with pytest.raises(CraneServoError, match="n x 3"):
        replay_format.write_replay(tmp_path / "a.bin", np.zeros((4, 2)), [], 0.05, 0.25)
    with pytest.raises(CraneServoError, match="at most 16"):
        replay_format.write_replay(tmp_path / "a.bin", fw_stream.y[:4],
                                   list(fw_stream.trips) * 5, 0.05, 0.25)
    out = tmp_path / "out.bin"
    out.write_bytes(b"\0" * 80)
    with pytest.raises(CraneServoError, match="trailer"):
        replay_format.read_output(out)
    out.write_bytes(b"\0" * 10)
    with pytest.raises(CraneServoError, match="too short"):
        replay_format.read_output(out)


def test_source_dir_is_found_or_refused(tmp_path, monkeypatch):
    monkeypatch.delenv("CRANE_SERVO_SOURCE", raising=False)
    assert source_dir(REPO / "python" / "crane_servo") == REPO
    with pytest.raises(CraneServoError, match="firmware_sim/CMakeLists.txt"):
        source_dir(tmp_path)
    monkeypatch.setenv("CRANE_SERVO_SOURCE", str(tmp_path))
    with pytest.raises(CraneServoError, match="CRANE_SERVO_SOURCE"):
        source_dir()
    monkeypatch.setenv("CRANE_SERVO_SOURCE", str(REPO))
    assert source_dir() == REPO


def _header_fields(block: str) -> dict[str, float]:
    return {name: float(value)
            for value, name in re.findall(r"^\s*([-0-9.eE+]+)u?, /\* (\w+) \*/", block, re.M)}


def test_an_image_is_compared_with_the_configuration_it_was_built_from(images):
    """The PIL compares each image with the host library configured by the image's own
    gains.json (copied beside the ELF by the firmware's CMake): the double configuration of
    the header it was built with, field by field."""
    from crane_servo.target.image_gains import image_config

    image = images("posix-float")
    text = (image.build_dir / "gains" / "crane_servo_gains.h").read_text()
    block = text[text.index("cs_config_d crane_servo_gains_d"):]
    top, travel, hoist = re.split(r"^\s*\{$", block[:block.index("};")], flags=re.M)[:3]
    config = image_config(image)
    expected = {k: float(v) for k, v in config.to_dict().items()
                if not isinstance(v, dict) and k not in ("correction", "mode")}
    assert _header_fields(top) == expected
    assert _header_fields(travel.split("/* travel */")[0]) == config.travel.__dict__
    hoist_fields = _header_fields(hoist)  # correction and mode follow the hoist block
    assert hoist_fields.pop("correction") == float(config.correction)
    assert hoist_fields.pop("mode") == float(config.mode)
    assert hoist_fields == config.hoist.__dict__


# ---- every image against the host ------------------------------------------------------------

@pytest.mark.parametrize("name", list(IMAGES))
def test_image_replays_the_paper_experiment(runs, fw_stream, name):
    spec = IMAGES[name]
    run = runs(name)
    assert run.exit_status == 0, run.log
    assert run.trailer["n_samples"] == fw_stream.y.shape[0]
    assert run.trailer["board"] == spec.board
    assert f"scalar={spec.scalar}" in run.log
    phase = run.records["phase"]
    # Each trip: 900 motion + 500 correction samples; the next trip starts at once.
    ok = all(np.all(phase[1400 * i:1400 * i + 900] == 1)
             and np.all(phase[1400 * i + 900:1400 * (i + 1)] == 2) for i in range(4))
    clean = run.first_fault is None and bool(np.all(run.records["status"] == 0))
    assert ok, "the trips did not run 900 + 500 samples each"
    assert clean, run.log


@pytest.mark.parametrize("name", FLOAT_IMAGES)
def test_float_image_matches_host_float_library(images, runs, fw_stream, references, name):
    result = pil.compare_image(images(name), fw_stream, references=references, run=runs(name))
    # Same source, IEEE single precision, no FMA contraction: the image computes what the host
    # computes (observed: bit-identical on every board).
    assert result.max_du_vs_host <= pil.FLOAT_TOLERANCE_V, result
    assert result.passed, result
    # And float vs double stays what the library's own parity shows: 4.7 mV measured (README
    # "Parity"), bound 1e-2 V as test_parity's float-vs-twin bound.
    assert result.max_du_vs_double <= 1e-2, result


@pytest.mark.parametrize("name", FIXED_IMAGES)
def test_fixed_image_within_fixed_bound_of_double(images, runs, fw_stream, references, name):
    result = pil.compare_image(images(name), fw_stream, references=references, run=runs(name))
    assert result.first_fault is None, result
    assert result.max_du_vs_double <= FIXED_VS_DOUBLE_BOUND_V, result


@pytest.mark.parametrize("name", FIXED_IMAGES)
def test_fixed_image_matches_host_fixed_library(images, runs, fw_stream, references, name):
    result = pil.compare_image(images(name), fw_stream, references=references, run=runs(name))
    assert result.max_du_vs_host <= pil.FIXED_VS_HOST_FIXED_TOLERANCE_V, result


# ---- safe state ------------------------------------------------------------------------------

@pytest.mark.parametrize("channel", [0, 1, 2])
@pytest.mark.parametrize("name", list(IMAGES))
def test_nan_measurement_gives_zero_volts_and_fault(images, fw_stream, name, channel):
    spec = IMAGES[name]
    y = fw_stream.y[:300].copy()
    y[200, channel] = np.nan
    stream = dataclasses.replace(fw_stream, y=y, u=fw_stream.u[:300])
    run = run_image(images(name), stream, icount=False)
    assert run.exit_status == 0, run.log
    assert run.first_fault == 200
    status, faults = run.records["status"], run.records["faults"]
    assert np.all(status[:200] != 7)            # no fault before the NaN
    assert np.all(status[200:] == 7)            # CS_FAULT, latched until reset
    assert faults[200] & 1                      # CS_FAULT_NONFINITE
    assert np.all(faults[201:] & 8)             # CS_FAULT_LATCHED
    assert np.all(run.u[200:] == 0.0)           # the safe state
    if spec.scalar == "float":
        assert np.all(status[:200] == 0) and np.any(run.u[:200] != 0.0)


# ---- budgets ---------------------------------------------------------------------------------

@pytest.mark.parametrize("name", QEMU_IMAGES)
def test_systick_calibration(runs, name):
    run = runs(name)
    board = IMAGES[name].board
    assert run.instructions_per_tick == pytest.approx(INSN_PER_TICK[board], rel=2e-3)


@pytest.mark.parametrize("name", [n for n in QEMU_IMAGES if IMAGES[n].insn_target])
def test_instruction_budget(images, runs, fw_stream, name):
    spec = IMAGES[name]
    row = budget.budget_row(images(name), fw_stream, run=runs(name))
    message = (f"{row.insn_mean:.0f} mean, {row.insn_max:.0f} max instructions per step "
               f"(target {spec.insn_target})")
    assert row.insn_ok, message


@pytest.mark.parametrize("name", [n for n in QEMU_IMAGES if IMAGES[n].insn_target])
def test_controller_flash_and_ram(images, name):
    image = images(name)
    ctl = budget.image_sizes(image.ctl_only) - budget.image_sizes(image.no_ctl)
    message = f"controller: {ctl.flash} B flash, {ctl.ram} B RAM (16384 / 2048)"
    ok = ctl.flash <= budget.CONTROLLER_FLASH_BUDGET and ctl.ram <= budget.CONTROLLER_RAM_BUDGET
    assert ok, message
    assert ctl.flash > 1000 and ctl.ram > 0, message  # not a vacuous difference


@pytest.mark.parametrize("name", ["microbit-fixed"])
def test_fixed_controller_fits_the_m0_flash_budget(images, name):
    """The fixed-point controller on the Cortex-M0 (no FPU, no instruction target) fits 16 KiB:
    neither the step nor the move planning nor the replay edge links soft double."""
    image = images(name)
    ctl = budget.image_sizes(image.ctl_only) - budget.image_sizes(image.no_ctl)
    message = f"{name} controller: {ctl.flash} B flash, {ctl.ram} B RAM (16384 / 2048)"
    assert ctl.flash <= budget.CONTROLLER_FLASH_BUDGET, message
    assert ctl.ram <= budget.CONTROLLER_RAM_BUDGET, message
    assert ctl.flash > 1000 and ctl.ram > 0, message  # not a vacuous difference


def test_budget_command_prints_the_table(images, capsys, monkeypatch):
    from crane_servo.cli import main

    images("an386-float")  # built under BUILD_ROOT/fw-pytest-an386-float
    monkeypatch.setenv("CRANE_SERVO_SOURCE", str(REPO))
    code = main(["budget", "--board", "mps2-an386", "--build-root", str(BUILD_ROOT),
                 "--prefix", "fw-pytest-"])
    out = capsys.readouterr().out
    assert code == 0
    assert "| an386-float | Cortex-M4F, hard float | float |" in out
    assert "insn/step mean" in out and "controller flash" in out


def test_pil_command_reports_max_du(capsys, monkeypatch):
    """`crane-servo pil` builds (or finds) the image of its own design and compares it with
    the host library configured as the image says: bit for bit."""
    from crane_servo.cli import main
    from crane_servo.types.config_hash import config_hash

    monkeypatch.setenv("CRANE_SERVO_SOURCE", str(REPO))
    root = BUILD_ROOT / "pytest-pil"
    code = main(["pil", "--board", "mps2-an386", "--build-root", str(root), "--samples",
                 "1600"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "an386-float" in out and "0.000e+00 V" in out and "pass" in out
    assert (root / "fw-an386-float" / f"{config_hash(pil.default_config()):016x}" /
            "gains.json").is_file()
