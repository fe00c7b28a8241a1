"""Processor-in-the-loop runs of the crane_servo firmware under qemu-system-arm.

The firmware (firmware_sim/) replays a measurement stream (format: app/replay_format.h) and
writes back the voltages it computed; this module writes the stream, runs QEMU (or the POSIX
host build of the same firmware), reads the voltages, and measures the instruction budget
(``-icount shift=0``: one instruction = 1 ns of virtual time; SysTick counts the processor
clock, so the firmware's nop-loop calibration gives instructions per tick).

Typical use::

    from firmware_sim import pil          # or: python3 firmware_sim/pil.py ...
    y = pil.synthetic_measurements(600)
    run = pil.run_firmware("build/fw-an386/crane_servo_fw.elf", "mps2-an386", y,
                           pil.paper_moves()[:1], icount=True)
    run.u                                 # (n, 2) voltages, float64
    run.insn_per_step                     # instructions per controller step

Command line: ``python3 firmware_sim/pil.py run|budget|size|build ...`` (see ``--help``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

__all__ = [
    "BOARDS", "HEADER_DTYPE", "MOVE_DTYPE", "SAMPLE_DTYPE", "RECORD_DTYPE", "TRAILER_DTYPE",
    "Move", "FirmwareRun", "paper_moves", "synthetic_measurements", "write_replay",
    "read_output", "qemu_command", "run_firmware", "host_voltages", "library_voltages",
    "image_sizes", "build", "main",
]

FIRMWARE_DIR = Path(__file__).resolve().parent
REPO_DIR = FIRMWARE_DIR.parent

#: board -> (QEMU machine, toolchain file, default scalar)
BOARDS = {
    "mps2-an386": ("mps2-an386", "cortex-m4f.cmake", "float"),
    "mps2-an385": ("mps2-an385", "cortex-m3.cmake", "float"),
    "microbit": ("microbit", "cortex-m0.cmake", "float"),
    "posix": (None, None, "float"),
}

MAGIC_IN = 0x49525343
MAGIC_TRAILER = 0x45525343
VERSION = 1
MAX_MOVES = 16

# The layouts of app/replay_format.h (little-endian, no padding).
HEADER_DTYPE = np.dtype([("magic", "<u4"), ("version", "<u4"), ("n_samples", "<u4"),
                         ("n_moves", "<u4"), ("x0", "<f4"), ("l0", "<f4"), ("flags", "<u4"),
                         ("reserved", "<u4")])
MOVE_DTYPE = np.dtype([("x_target", "<f4"), ("l_target", "<f4"), ("hoist_zone", "<u4")])
SAMPLE_DTYPE = np.dtype([("y", "<f4", (3,))])
RECORD_DTYPE = np.dtype([("u", "<f4", (2,)), ("status", "u1"), ("faults", "u1"),
                         ("flags", "u1"), ("phase", "u1")])
TRAILER_DTYPE = np.dtype([("magic", "<u4"), ("version", "<u4"), ("n_samples", "<u4"),
                          ("status", "<u4"), ("first_fault", "<u4"), ("steps_timed", "<u4"),
                          ("step_ticks", "<u4"), ("max_block_ticks", "<u4"),
                          ("max_block_steps", "<u4"), ("cycle_hz", "<u4"),
                          ("calib_instructions", "<u4"), ("calib_ticks", "<u4"),
                          ("insn_per_step_x100", "<u4"), ("board", "S12")])
assert HEADER_DTYPE.itemsize == 32 and MOVE_DTYPE.itemsize == 12
assert SAMPLE_DTYPE.itemsize == 12 and RECORD_DTYPE.itemsize == 12
assert TRAILER_DTYPE.itemsize == 64

#: Samples of one trip (n_final + n_correction of the paper: 900 + 500).
SAMPLES_PER_TRIP = 1400


@dataclasses.dataclass(frozen=True)
class Move:
    """One trip: targets and hoist zone (0 accelerating, 1 decelerating)."""

    x_target: float
    l_target: float
    hoist_zone: int = 0


def paper_moves(repetitions: int = 2) -> list[Move]:
    """The paper's trips (DESIGN.md section 2): x 0.05 -> 0.50 with the rope 0.25 -> 0.05 in
    the accelerating zone, back with 0.05 -> 0.25 in the decelerating zone, repeated."""
    out_and_back = [Move(0.50, 0.05, 0), Move(0.05, 0.25, 1)]
    return [out_and_back[i % 2] for i in range(2 * repetitions)]


def synthetic_measurements(n: int, moves: Sequence[Move] | None = None, x0: float = 0.05,
                           l0: float = 0.25, seed: int = 1) -> np.ndarray:
    """A plausible measurement stream (n x 3: x, l, theta) without a plant simulation.

    Each trip's positions follow a smooth-step from the previous target to the next within
    the first 1000 samples of its 1400; the swing is a small damped sine; the positions are
    quantized to the 4096-count encoders. Good for comparing two implementations of the
    controller on the same input, not as a physical trace.
    """
    moves = list(moves) if moves is not None else paper_moves()
    rng = np.random.default_rng(seed)
    y = np.zeros((n, 3))
    x_from, l_from = x0, l0
    k = 0
    for move in moves + [Move(x_from, l_from)] * max(0, -(-n // SAMPLES_PER_TRIP) - len(moves)):
        j = np.arange(SAMPLES_PER_TRIP)
        s = np.clip(j / 1000.0, 0.0, 1.0)
        smooth = s * s * (3.0 - 2.0 * s)
        xs = x_from + (move.x_target - x_from) * smooth
        ls = l_from + (move.l_target - l_from) * smooth
        th = 0.03 * np.sin(2 * np.pi * j / 140.0 + rng.uniform(0, 1)) * np.exp(-j / 900.0)
        m = min(SAMPLES_PER_TRIP, n - k)
        y[k:k + m] = np.column_stack([xs, ls, th])[:m]
        k += m
        x_from, l_from = move.x_target, move.l_target
        if k >= n:
            break
    q = np.array([2 * np.pi * 37.5e-3 / 4096, 2 * np.pi * 13.5e-3 / 4096, 2 * np.pi / 4096])
    return np.round(y / q) * q


def write_replay(path: str | Path, y: np.ndarray, moves: Sequence[Move], x0: float = 0.05,
                 l0: float = 0.25) -> Path:
    """Write a replay input file (app/replay_format.h)."""
    y = np.asarray(y, dtype=np.float64)
    if y.ndim != 2 or y.shape[1] != 3:
        raise ValueError("y must be n x 3 (x, l, theta)")
    if len(moves) > MAX_MOVES:
        raise ValueError(f"at most {MAX_MOVES} moves")
    header = np.zeros(1, HEADER_DTYPE)
    header[0] = (MAGIC_IN, VERSION, y.shape[0], len(moves), x0, l0, 0, 0)
    mv = np.array([(m.x_target, m.l_target, int(m.hoist_zone)) for m in moves], MOVE_DTYPE)
    samples = np.zeros(y.shape[0], SAMPLE_DTYPE)
    samples["y"] = y.astype(np.float32)
    path = Path(path)
    with open(path, "wb") as f:
        f.write(header.tobytes())
        f.write(mv.tobytes())
        f.write(samples.tobytes())
    return path


def read_output(path: str | Path) -> tuple[np.ndarray, dict]:
    """Read a replay output file: (records, trailer as a dict)."""
    data = Path(path).read_bytes()
    if len(data) < TRAILER_DTYPE.itemsize:
        raise RuntimeError(f"{path}: output too short ({len(data)} bytes)")
    trailer = np.frombuffer(data[-TRAILER_DTYPE.itemsize:], TRAILER_DTYPE)[0]
    if int(trailer["magic"]) != MAGIC_TRAILER:
        raise RuntimeError(f"{path}: no trailer (bad magic)")
    body = data[:-TRAILER_DTYPE.itemsize]
    records = np.frombuffer(body, RECORD_DTYPE, count=len(body) // RECORD_DTYPE.itemsize)
    info = {name: (trailer[name].decode() if name == "board" else int(trailer[name]))
            for name in TRAILER_DTYPE.names}
    if len(records) != info["n_samples"]:
        raise RuntimeError(f"{path}: {len(records)} records, trailer says {info['n_samples']}")
    return records, info


@dataclasses.dataclass
class FirmwareRun:
    """Result of one replay run."""

    u: np.ndarray             # (n, 2) voltages, float64
    records: np.ndarray       # RECORD_DTYPE: u, status, faults, flags, phase per sample
    trailer: dict             # TRAILER_DTYPE fields
    exit_status: int
    log: str                  # the firmware's text (UART / semihosting / stderr)
    command: list[str]

    @property
    def instructions_per_tick(self) -> float:
        """From the firmware's calibration loop (meaningful only with icount)."""
        t = self.trailer
        return t["calib_instructions"] / t["calib_ticks"] if t["calib_ticks"] else float("nan")

    @property
    def insn_per_step(self) -> float:
        """Instructions per controller step (meaningful only with icount)."""
        t = self.trailer
        if not t["steps_timed"] or not t["calib_ticks"]:
            return float("nan")
        return t["step_ticks"] * self.instructions_per_tick / t["steps_timed"]

    @property
    def max_block_insn_per_step(self) -> float:
        """Instructions per step of the slowest timed block."""
        t = self.trailer
        if not t["max_block_steps"] or not t["calib_ticks"]:
            return float("nan")
        return t["max_block_ticks"] * self.instructions_per_tick / t["max_block_steps"]


def qemu_command(elf: str | Path, board: str, in_name: str, out_name: str,
                 icount: bool = True, qemu: str = "qemu-system-arm") -> list[str]:
    """The QEMU command line of a replay run (file names relative to QEMU's cwd)."""
    machine = BOARDS[board][0]
    if machine is None:
        raise ValueError(f"{board} is not a QEMU board")
    cmd = [qemu, "-M", machine, "-nographic", "-monitor", "none",
           "-semihosting-config",
           f"enable=on,target=native,arg=crane_servo_fw,arg={in_name},arg={out_name}",
           "-kernel", str(Path(elf).resolve())]
    if icount:
        cmd += ["-icount", "shift=0"]
    return cmd


def run_firmware(exe: str | Path, board: str, y: np.ndarray, moves: Sequence[Move],
                 x0: float = 0.05, l0: float = 0.25, icount: bool = True,
                 timeout: float = 120.0, workdir: str | Path | None = None) -> FirmwareRun:
    """Replay ``y`` through the firmware on ``board`` (QEMU) or ``posix`` (host build)."""
    tmp = tempfile.TemporaryDirectory(prefix="crane_pil_") if workdir is None else None
    wd = Path(workdir or tmp.name)  # type: ignore[union-attr]
    try:
        write_replay(wd / "in.bin", y, moves, x0, l0)
        out = wd / "out.bin"
        if out.exists():
            out.unlink()
        if board == "posix":
            cmd = [str(Path(exe).resolve()), "in.bin", "out.bin"]
        else:
            cmd = qemu_command(exe, board, "in.bin", "out.bin", icount=icount)
        proc = subprocess.run(cmd, cwd=wd, stdin=subprocess.DEVNULL, capture_output=True,
                              timeout=timeout)
        log = proc.stdout.decode(errors="replace") + proc.stderr.decode(errors="replace")
        if not out.exists():
            raise RuntimeError(f"firmware wrote no output (exit {proc.returncode}):\n{log}")
        records, trailer = read_output(out)
        return FirmwareRun(records["u"].astype(np.float64), records, trailer,
                           proc.returncode, log, cmd)
    finally:
        if tmp is not None:
            tmp.cleanup()


def library_voltages(y: np.ndarray, moves: Sequence[Move], x0: float = 0.05, l0: float = 0.25,
                     scalar: str = "float", config=None) -> np.ndarray | None:
    """The host library's voltages for the same replay, through ``crane_servo.binding``;
    None when the binding or its shared library is not available. ``config`` defaults to the
    stand-in paper gains of tools/gen_default_gains.py (what a default firmware build uses).
    """
    try:
        from crane_servo import binding  # type: ignore
        from crane_servo.config import ControllerConfig, HoistZone  # type: ignore
        if config is None:
            config = ControllerConfig.from_dict(default_gains_dict())
        ctl = binding.LibraryController(config, scalar=scalar)
    except Exception:  # noqa: BLE001 - any missing piece means "not available"
        return None
    y32 = np.asarray(y, dtype=np.float32).astype(np.float64)
    ctl.reset(float(np.float32(x0)), float(np.float32(l0)))
    pending = list(moves)
    u = np.zeros((y32.shape[0], 2))
    for k, row in enumerate(y32):
        if pending:
            # "No move active" is what start_move itself checks: CS_ERR_BUSY keeps the move
            # pending, any other refusal drops it (the firmware does the same).
            m = pending[0]
            try:
                ctl.start_move(float(np.float32(m.x_target)), float(np.float32(m.l_target)),
                               HoistZone(m.hoist_zone))
                pending.pop(0)
            except Exception as exc:  # noqa: BLE001
                if getattr(exc, "status", None) != 5 and "BUSY" not in str(exc):
                    pending.pop(0)
        u[k], _ = ctl.step(*row)
    return u


def default_gains_dict() -> dict:
    """The stand-in gains of tools/gen_default_gains.py as a ControllerConfig dict."""
    sys.path.insert(0, str(FIRMWARE_DIR / "tools"))
    try:
        import gen_default_gains as g  # type: ignore
    finally:
        sys.path.pop(0)
    return g.default_config()


def host_voltages(host_exe: str | Path, y: np.ndarray, moves: Sequence[Move],
                  x0: float = 0.05, l0: float = 0.25) -> np.ndarray:
    """Voltages of the POSIX host build of the firmware for the same replay."""
    return run_firmware(host_exe, "posix", y, moves, x0, l0).u


def image_sizes(elf: str | Path, size_tool: str = "arm-none-eabi-size") -> dict:
    """text/data/bss of an ELF or archive (Berkeley format); flash = text + data,
    RAM = data + bss (summed over the members of an archive)."""
    out = subprocess.run([size_tool, "-B", str(elf)], capture_output=True, text=True,
                         check=True).stdout.splitlines()[1:]
    text = data = bss = 0
    for line in out:
        fields = line.split()
        text += int(fields[0])
        data += int(fields[1])
        bss += int(fields[2])
    return {"text": text, "data": data, "bss": bss, "flash": text + data, "ram": data + bss}


def build(board: str, scalar: str | None = None, build_dir: str | Path | None = None,
          gains_header: str | Path | None = None, jobs: int = 4) -> Path:
    """Configure and build the firmware for ``board``; returns crane_servo_fw(.elf)."""
    machine, toolchain, default_scalar = BOARDS[board]
    scalar = scalar or default_scalar
    build_dir = Path(build_dir or REPO_DIR / "build" / f"fw-{board}-{scalar}")
    cmd = ["cmake", "-S", str(FIRMWARE_DIR), "-B", str(build_dir),
           f"-DCRANE_SERVO_BOARD={board}", f"-DCRANE_SERVO_SCALAR={scalar}"]
    if toolchain:
        cmd.append(f"-DCMAKE_TOOLCHAIN_FILE={REPO_DIR / 'cmake' / toolchain}")
    if gains_header:
        cmd.append(f"-DCRANE_SERVO_GAINS_HEADER={Path(gains_header).resolve()}")
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    subprocess.run(["cmake", "--build", str(build_dir), "-j", str(jobs)], check=True,
                   capture_output=True, text=True)
    return build_dir / ("crane_servo_fw" + ("" if board == "posix" else ".elf"))


def _load_y(path: str | None, n: int) -> np.ndarray:
    if path is None:
        return synthetic_measurements(n)
    arr = np.load(path) if path.endswith(".npy") else np.loadtxt(path, delimiter=",")
    return np.asarray(arr, dtype=np.float64)[:, :3]


def main(argv: Iterable[str] | None = None) -> int:
    """Command line: run a replay, measure the budget, size images, or build."""
    p = argparse.ArgumentParser(prog="pil", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    for name in ("run", "budget"):
        s = sub.add_parser(name, help="replay a measurement stream" if name == "run"
                           else "instructions per step (icount)")
        s.add_argument("--board", choices=sorted(BOARDS), required=True)
        s.add_argument("--elf", required=True, help="firmware image (or the host executable)")
        s.add_argument("--measurements", help=".npy or .csv, n x 3 (x, l, theta); "
                       "default: a synthetic stream")
        s.add_argument("--samples", type=int, default=4 * SAMPLES_PER_TRIP)
        s.add_argument("--trips", type=int, default=4)
        s.add_argument("--out", help="write the voltages (n x 2) to this .npy")
        s.add_argument("--timeout", type=float, default=300.0)
    s = sub.add_parser("size", help="arm-none-eabi-size of images")
    s.add_argument("files", nargs="+")
    s = sub.add_parser("build", help="configure and build an image")
    s.add_argument("--board", choices=sorted(BOARDS), required=True)
    s.add_argument("--scalar", choices=("float", "fixed", "double"))
    s.add_argument("--build-dir")
    s.add_argument("--gains-header")
    args = p.parse_args(list(argv) if argv is not None else None)

    if args.cmd in ("run", "budget"):
        moves = paper_moves()[:args.trips]
        y = _load_y(args.measurements, args.samples)
        run = run_firmware(args.elf, args.board, y, moves, icount=args.cmd == "budget"
                           or args.board != "posix", timeout=args.timeout)
        if args.out:
            np.save(args.out, run.u)
        summary = {"board": args.board, "samples": int(run.trailer["n_samples"]),
                   "exit_status": run.exit_status, "first_fault": run.trailer["first_fault"],
                   "instructions_per_tick": run.instructions_per_tick,
                   "insn_per_step": run.insn_per_step,
                   "max_block_insn_per_step": run.max_block_insn_per_step,
                   "command": " ".join(run.command)}
        print(json.dumps(summary, indent=2))
        return 0 if run.exit_status == 0 else 1
    if args.cmd == "size":
        for f in args.files:
            print(json.dumps({"file": f, **image_sizes(f)}))
        return 0
    if args.cmd == "build":
        print(build(args.board, args.scalar, args.build_dir, args.gains_header))
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
