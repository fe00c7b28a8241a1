"""The firmware images: what each is (board, scalar, toolchain, budget) and how it is built.

Each image is one CMake build of ``firmware_sim/`` (``build/fw-<name>`` by default).
"""

from __future__ import annotations

import os
import subprocess
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from ..errors import CraneServoError
from .tools import require_tool, source_dir

__all__ = ["BOARDS", "IMAGES", "Image", "ImageSpec", "build_image", "build_images"]

#: board -> QEMU machine (None: the POSIX host build, run natively).
BOARDS: dict[str, str | None] = {
    "mps2-an386": "mps2-an386",
    "mps2-an385": "mps2-an385",
    "microbit": "microbit",
    "posix": None,
}


@dataclass(frozen=True)
class ImageSpec:
    """One firmware image: a board, a scalar, and what it is measured against.

    Attributes
    ----------
    name : str
        Short name, also the build folder ``build/fw-<name>``.
    board : str
        ``CRANE_SERVO_BOARD`` (a key of :data:`BOARDS`).
    scalar : {"float", "fixed", "double"}
        ``CRANE_SERVO_SCALAR``.
    toolchain : str or None
        Toolchain file under ``cmake/`` (None for the host build).
    core : str
        Human-readable core and number format.
    insn_target : int or None
        Budget: instructions per controller step it must stay within (None: no target).
    enhanced : bool
        Built with the controller's enhanced mode (``CRANE_SERVO_FW_ENHANCED``); the paper's
        images leave it out.
    """

    name: str
    board: str
    scalar: str
    toolchain: str | None
    core: str
    insn_target: int | None = None
    enhanced: bool = False

    @property
    def machine(self) -> str | None:
        """QEMU machine (``-M``), None for the host build."""
        return BOARDS[self.board]

    @property
    def cross(self) -> bool:
        """Whether this is a Cortex-M image (run under QEMU)."""
        return self.toolchain is not None


#: Every image the project builds and checks. Budget targets of the issue: Cortex-M4F float
#: <= 600 instructions per step, Cortex-M3 fixed point <= 1500.
IMAGES: dict[str, ImageSpec] = {s.name: s for s in (
    ImageSpec("an386-float", "mps2-an386", "float", "cortex-m4f.cmake",
              "Cortex-M4F, hard float", 600),
    ImageSpec("an385-fixed", "mps2-an385", "fixed", "cortex-m3.cmake",
              "Cortex-M3, fixed point", 1500),
    ImageSpec("an385-float", "mps2-an385", "float", "cortex-m3.cmake",
              "Cortex-M3, soft float"),
    ImageSpec("microbit-fixed", "microbit", "fixed", "cortex-m0.cmake",
              "Cortex-M0, fixed point"),
    ImageSpec("microbit-float", "microbit", "float", "cortex-m0.cmake",
              "Cortex-M0, soft float"),
    ImageSpec("posix-float", "posix", "float", None, "host, float"),
)}


@dataclass(frozen=True)
class Image:
    """A built image: its spec and its files."""

    spec: ImageSpec
    build_dir: Path

    @property
    def elf(self) -> Path:
        """The application (``crane_servo_fw.elf``, or the host executable)."""
        return self.build_dir / ("crane_servo_fw.elf" if self.spec.cross else "crane_servo_fw")

    @property
    def ctl_only(self) -> Path:
        """Startup + HAL + controller, no application (sizing image)."""
        return self.build_dir / "crane_servo_ctl_only.elf"

    @property
    def no_ctl(self) -> Path:
        """The same sizing image without the controller."""
        return self.build_dir / "crane_servo_no_ctl.elf"

    @property
    def ctl_lib(self) -> Path:
        """The controller's translation unit as a static library."""
        return self.build_dir / "libcrane_servo_ctl.a"


def build_image(spec: ImageSpec | str, build_dir: str | Path | None = None,
                source: str | Path | None = None, gains_header: str | Path | None = None,
                jobs: int | None = None) -> Image:
    """Configure and build one image with CMake.

    Parameters
    ----------
    spec : ImageSpec or str
        The image (or its name in :data:`IMAGES`).
    build_dir : path-like, optional
        Build folder (default ``<source>/build/fw-<name>``).
    source : path-like, optional
        Source tree (default :func:`~crane_servo.target.tools.source_dir`).
    gains_header : path-like, optional
        ``CRANE_SERVO_GAINS_HEADER`` (default: ``firmware_sim/config/crane_servo_gains.h``).
    jobs : int, optional
        Parallel build jobs (default: the CPU count).

    Raises
    ------
    CraneServoError
        If CMake fails (its output is in the message).
    """
    spec = IMAGES[spec] if isinstance(spec, str) else spec
    root = Path(source).resolve() if source else source_dir()
    bdir = Path(build_dir) if build_dir else root / "build" / f"fw-{spec.name}"
    cmd = [require_tool("cmake"), "-S", str(root / "firmware_sim"), "-B", str(bdir),
           f"-DCRANE_SERVO_BOARD={spec.board}", f"-DCRANE_SERVO_SCALAR={spec.scalar}"]
    if spec.toolchain:
        cmd.append(f"-DCMAKE_TOOLCHAIN_FILE={root / 'cmake' / spec.toolchain}")
    if gains_header:
        cmd.append(f"-DCRANE_SERVO_GAINS_HEADER={Path(gains_header).resolve()}")
    cmd.append(f"-DCRANE_SERVO_FW_ENHANCED={'ON' if spec.enhanced else 'OFF'}")
    steps = [cmd, [require_tool("cmake"), "--build", str(bdir), "-j",
                   str(jobs or os.cpu_count() or 2)]]
    for step in steps:
        proc = subprocess.run(step, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise CraneServoError(f"firmware build of {spec.name} failed: {' '.join(step)}\n"
                                  f"{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    image = Image(spec, bdir)
    if not image.elf.is_file():
        raise CraneServoError(f"build of {spec.name} produced no {image.elf}")
    return image


def build_images(names: Iterable[str] | None = None, build_root: str | Path | None = None,
                 source: str | Path | None = None, prefix: str = "fw-") -> dict[str, Image]:
    """Build several images (default: all of :data:`IMAGES`) under ``build_root``."""
    root = Path(source).resolve() if source else source_dir()
    broot = Path(build_root) if build_root else root / "build"
    return {n: build_image(n, broot / f"{prefix}{n}", root) for n in (names or IMAGES)}
