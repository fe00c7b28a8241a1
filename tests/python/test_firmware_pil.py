"""Processor-in-the-loop tests of the firmware (firmware_sim/) under qemu-system-arm.

Each board's image is built from the same application (CMake, the project's toolchain files),
replays a short synthetic measurement stream through semihosting, and its voltages are
compared with the host library (``crane_servo.binding``, float build) when that library is
available, otherwise with the POSIX host build of the same firmware. The images are checked
for heap/exception symbols (cmake/check_no_heap.cmake) and their instruction budgets are
measured with ``-icount shift=0``.

Images are built under ``build/fw-pytest-<board>-<scalar>`` (override the root with
``CRANE_SERVO_FW_BUILD_ROOT``). Tests needing QEMU are skipped only when qemu-system-arm is
not installed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "firmware_sim"))
import pil  # noqa: E402

QEMU_BOARDS = ["mps2-an386", "mps2-an385", "microbit"]
BUILD_ROOT = Path(os.environ.get("CRANE_SERVO_FW_BUILD_ROOT", REPO / "build"))
needs_qemu = pytest.mark.skipif(shutil.which("qemu-system-arm") is None,
                                reason="qemu-system-arm is not installed")

# Trip 1 complete (1400 samples) and the start of trip 2: covers a move switch.
N_SAMPLES = 1600
MOVES = pil.paper_moves()[:2]
#: Instructions per SysTick tick under -icount shift=0: 25 MHz mps2, 16 MHz nRF51.
INSN_PER_TICK = {"mps2-an386": 40.0, "mps2-an385": 40.0, "microbit": 62.5}


def _build(board: str, scalar: str = "float") -> Path:
    build_dir = BUILD_ROOT / f"fw-pytest-{board}-{scalar}"
    try:
        return pil.build(board, scalar, build_dir)
    except subprocess.CalledProcessError as exc:
        pytest.fail(f"firmware build failed for {board}/{scalar}:\n{exc.stdout}\n{exc.stderr}")


@pytest.fixture(scope="module")
def images():
    cache: dict[tuple[str, str], Path] = {}

    def get(board: str, scalar: str = "float") -> Path:
        if (board, scalar) not in cache:
            cache[(board, scalar)] = _build(board, scalar)
        return cache[(board, scalar)]

    return get


@pytest.fixture(scope="module")
def stream() -> np.ndarray:
    return pil.synthetic_measurements(N_SAMPLES, MOVES)


@pytest.fixture(scope="module")
def expected(images, stream):
    """Voltages of the host library (float), else of the POSIX build of the firmware."""
    u = pil.library_voltages(stream, MOVES, scalar="float")
    if u is not None:
        return "library", u
    run = pil.run_firmware(images("posix"), "posix", stream, MOVES)
    assert run.exit_status == 0, run.log
    return "posix firmware", run.u


def test_replay_format_round_trip(tmp_path):
    y = pil.synthetic_measurements(10, MOVES)
    path = pil.write_replay(tmp_path / "in.bin", y, MOVES, 0.05, 0.25)
    data = path.read_bytes()
    header = np.frombuffer(data[:32], pil.HEADER_DTYPE)[0]
    assert header["magic"] == pil.MAGIC_IN and header["n_samples"] == 10
    assert header["n_moves"] == 2
    assert len(data) == 32 + 2 * 12 + 10 * 12
    samples = np.frombuffer(data[32 + 24:], pil.SAMPLE_DTYPE)
    np.testing.assert_array_equal(samples["y"], y.astype(np.float32))


def test_posix_build_replays_without_fault(images, stream):
    run = pil.run_firmware(images("posix"), "posix", stream, MOVES)
    assert run.exit_status == 0, run.log
    assert run.trailer["n_samples"] == N_SAMPLES
    assert run.trailer["first_fault"] == 0xFFFFFFFF
    assert np.all(run.records["status"] == 0)
    assert np.all(np.abs(run.u) <= 24.0)
    # Trip 1 runs 900 motion + 500 correction samples, then trip 2 starts at once.
    phase = run.records["phase"]
    assert np.all(phase[:900] == 1) and np.all(phase[900:1400] == 2) and phase[1400] == 1


@needs_qemu
@pytest.mark.parametrize("board", QEMU_BOARDS)
def test_firmware_matches_host(images, stream, expected, board):
    source, u_ref = expected
    run = pil.run_firmware(images(board), board, stream, MOVES, icount=True)
    assert run.exit_status == 0, run.log
    assert run.trailer["board"] == board
    assert run.trailer["n_samples"] == N_SAMPLES
    assert run.trailer["first_fault"] == 0xFFFFFFFF, run.log
    # Same source, same IEEE single precision, no FMA contraction: the images compute what
    # the host computes; the tolerance only allows for a host library built differently.
    err = np.max(np.abs(run.u - u_ref))
    assert err <= 1e-4, f"{board} vs {source}: max |du| = {err} V"


@needs_qemu
@pytest.mark.parametrize("board", QEMU_BOARDS)
def test_fault_goes_to_safe_state(images, stream, board):
    y = stream[:300].copy()
    y[200, 2] = 1.6  # |theta| >= swing_limit (pi/2): measurement fault, latched
    run = pil.run_firmware(images(board), board, y, MOVES[:1], icount=False)
    assert run.exit_status == 0, run.log
    assert run.trailer["first_fault"] == 200
    assert np.all(run.records["status"][:200] == 0)
    assert np.all(run.records["status"][200:] == 7)  # CS_FAULT, latched
    assert run.records["faults"][200] & 4  # CS_FAULT_SWING_ANGLE
    assert np.all(run.records["faults"][201:] & 8)  # CS_FAULT_LATCHED
    assert np.all(run.u[200:] == 0.0)


@needs_qemu
@pytest.mark.parametrize("board", QEMU_BOARDS)
def test_no_heap_or_exceptions_in_images(images, board):
    nm = shutil.which("arm-none-eabi-nm")
    assert nm, "arm-none-eabi-nm is needed"
    elf = images(board)
    for image in (elf, elf.with_name("crane_servo_ctl_only.elf")):
        proc = subprocess.run(["cmake", f"-DFILE={image}", f"-DNM={nm}",
                               "-DREQUIRE=Reset_Handler;main",
                               "-P", str(REPO / "cmake" / "check_no_heap.cmake")],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        syms = subprocess.run([nm, str(image)], capture_output=True, text=True).stdout
        assert "printf" not in syms


@needs_qemu
@pytest.mark.parametrize("board", QEMU_BOARDS)
def test_systick_calibration(images, stream, board):
    run = pil.run_firmware(images(board), board, stream[:100], MOVES[:1], icount=True)
    assert run.instructions_per_tick == pytest.approx(INSN_PER_TICK[board], rel=2e-3)


@needs_qemu
def test_budget_cortex_m4f_float(images, stream):
    run = pil.run_firmware(images("mps2-an386"), "mps2-an386", stream, MOVES, icount=True)
    assert run.insn_per_step <= 600, run.log
    assert run.max_block_insn_per_step <= 600, run.log


@needs_qemu
@pytest.mark.xfail(strict=False, reason="needs the tuned fixed-point controller: the generic "
                   "ServoController<Fixed<16>> measures ~2060 instructions per step")
def test_budget_cortex_m3_fixed(images, stream):
    run = pil.run_firmware(images("mps2-an385", "fixed"), "mps2-an385", stream, MOVES,
                           icount=True)
    assert run.exit_status == 0, run.log
    assert run.insn_per_step <= 1500, run.log


@pytest.mark.parametrize("board,scalar", [
    ("mps2-an386", "float"),
    pytest.param("mps2-an385", "fixed", marks=pytest.mark.xfail(
        strict=False, reason="generic ServoController<Fixed<16>> is ~24 KiB of code")),
])
def test_controller_size(images, board, scalar):
    if shutil.which("arm-none-eabi-size") is None:
        pytest.fail("arm-none-eabi-size is needed")
    lib = images(board, scalar).with_name("libcrane_servo_ctl.a")
    size = pil.image_sizes(lib)
    assert size["flash"] <= 16 * 1024, size
    assert size["ram"] <= 2 * 1024, size
