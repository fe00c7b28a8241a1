"""``crane-servo build-image``, ``pil`` and ``budget``: the firmware images and their gains."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from ..errors import CraneServoError

if TYPE_CHECKING:
    from ..types.config import ControllerConfig
    from ..design.gains import Gains

__all__ = ["firmware_gains", "register"]


def _selected_images(args: argparse.Namespace) -> list[str]:
    from ..target.images import IMAGES

    names = [n for n, spec in IMAGES.items()
             if (not args.board or spec.board in args.board)
             and (not args.scalar or spec.scalar in args.scalar)]
    if not names:
        raise CraneServoError("no firmware image matches the --board/--scalar selection")
    return names


def _pil(args: argparse.Namespace) -> int:
    from ..design.gains import design
    from ..target import pil
    from ..target.image_gains import image_for
    from ..target.images import IMAGES
    from ..target.tools import require_tool, source_dir

    names = _selected_images(args)
    source_dir()  # a clear error outside the source tree, before anything else
    if any(IMAGES[n].cross for n in names):
        require_tool("qemu-system-arm")
    gains = design()
    config = pil.default_config()  # each image built for it (once), compared with its own
    images = {n: image_for(n, gains, config, args.build_root, notify=_stderr) for n in names}
    stream = pil.truncate_stream(pil.paper_stream(gains), args.samples)
    print(f"processor-in-the-loop: {stream.y.shape[0]} samples of the paper's experiment "
          f"({len(stream.trips)} trips, recorded closed-loop, float32), each image vs the host "
          f"library")
    refs: dict = {}
    results = [pil.compare_image(img, stream, references=refs, icount=False)
               for img in images.values()]
    for line in pil.format_pil(results):
        print(line)
    return 0 if all(r.passed for r in results) else 1


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def _budget(args: argparse.Namespace) -> int:
    from ..target import budget, pil
    from ..target.images import IMAGES, build_images
    from ..target.tools import require_tool, source_dir

    require_tool("qemu-system-arm")
    names = [n for n in _selected_images(args) if IMAGES[n].cross]
    source_dir()
    print(f"building {len(names)} firmware image(s): {', '.join(names)}", file=sys.stderr)
    images = build_images(names, args.build_root, prefix=args.prefix)
    stream = pil.paper_stream()
    rows = budget.budget_table(images, stream)
    if args.enhanced:  # the enhanced mode's M4F image (issue 12's <= 700 instructions)
        from ..target.enhanced import build_enhanced_image, enhanced_budget

        rows.append(enhanced_budget(build_enhanced_image(build_root=args.build_root)))
    print(f"budget: {stream.y.shape[0]} controller steps per image under qemu-system-arm "
          f"-icount shift=0 (instructions counted by the firmware: SysTick, calibrated); "
          f"sizes by arm-none-eabi-size, flash = text + data, RAM = data + bss; controller = "
          f"crane_servo_ctl_only.elf - crane_servo_no_ctl.elf")
    for line in budget.format_budget(rows):
        print(line)
    ok = all(r.insn_ok is not False for r in rows) and all(r.size_ok for r in rows
                                                            if r.insn_target is not None)
    return 0 if ok or not args.check else 1


def firmware_gains(crane: str | None) -> tuple["Gains", "ControllerConfig"]:
    """The design and configuration a firmware image runs: a crane file's design, or the
    paper's with the paper's t_p correction (what ``hil`` runs on the paper's crane)."""
    if crane is not None:
        from ..files.crane import load_crane

        gains = load_crane(crane).design()
        return gains, gains.config
    from ..design.gains import design
    from ..target.pil import default_config

    return design(), default_config()


def _build_image(args: argparse.Namespace) -> int:
    from ..types.config_hash import config_hash
    from ..experiments.hil import TARGETS
    from ..target.image_gains import image_for

    gains, config = firmware_gains(args.crane)
    image = image_for(str(TARGETS[args.firmware].image), gains, config, args.build_root,
                      notify=_stderr)
    spec = image.spec
    print(f"{spec.board} {spec.scalar} image for gains 0x{config_hash(config):016x}: "
          f"{image.elf} (its configuration: {image.build_dir / 'gains.json'})")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``build-image``, ``pil`` and ``budget`` to the command line."""
    p = sub.add_parser("build-image", help="build (or find) the firmware image of a design: "
                       "the paper's, or a crane file's; prints the ELF to flash")
    p.add_argument("--firmware", choices=("host", "mps2-an386", "mps2-an385"),
                   default="mps2-an386", help="the image (default mps2-an386: Cortex-M4F float)")
    p.add_argument("--crane", default=None, metavar="FILE",
                   help="crane file whose design the image runs (default: the paper's)")
    p.add_argument("--build-root", default=None,
                   help="image folders <root>/fw-<image>/<config hash> (default <source>/build)")
    p.set_defaults(func=_build_image)
    for name, func, text in (
            ("pil", _pil, "build the firmware images, replay the paper's experiment on "
             "each under qemu-system-arm, compare with the host library (max |du|)"),
            ("budget", _budget, "build the Cortex-M images and print instructions per "
             "step (QEMU -icount), flash and RAM of each image and of the controller")):
        p = sub.add_parser(name, help=text)
        p.add_argument("--board", action="append",
                       choices=("mps2-an386", "mps2-an385", "microbit", "posix"),
                       help="only this board (repeatable; default: all)")
        p.add_argument("--scalar", action="append", choices=("float", "fixed"),
                       help="only this scalar (repeatable; default: all)")
        if name == "pil":
            p.add_argument("--build-root", default=None,
                           help="image folders <root>/fw-<image>/<config hash> (default "
                           "<source>/build)")
            p.add_argument("--samples", type=int, default=None,
                           help="replay only the first N samples (default: all 5600)")
        else:
            p.add_argument("--build-root", default=None,
                           help="build folders <root>/<prefix><image> (default "
                           "<source>/build)")
            p.add_argument("--prefix", default="fw-",
                           help="build folder prefix (default fw-)")
            p.add_argument("--check", action="store_true",
                           help="exit 1 if a target is missed")
            p.add_argument("--enhanced", action="store_true",
                           help="also the M4F image with the enhanced mode (target 700)")
        p.set_defaults(func=func)
