"""The gains a firmware image is built with: generated from a design, kept beside the image.

An image for a configuration lives in ``<build root>/fw-<image>/<config hash>/``: the gains
header and ``gains.json`` it was built from under ``config/``, and ``gains.json`` again beside
the ELF (the firmware's CMake copies it there). Asking for the same configuration again finds
the image by its hash; another configuration builds another image. What a harness compares an
image with is the image's own ``gains.json``, never a design computed anew (whose last bits
depend on the machine's BLAS).
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable

from ..types.config import ControllerConfig
from ..types.config_hash import config_hash
from ..design.codegen import DEFAULT_HEADER_NAME, GAINS_JSON, write_gains_files
from ..design.gains import Gains
from ..errors import CraneServoError
from .images import IMAGES, Image, ImageSpec, build_image
from .tools import source_dir

__all__ = ["BUILD_SECONDS", "image_config", "image_dir", "image_for"]

#: What a first build takes on a 2-core machine [s] (measured: host 5-12 s, Cortex-M 10-16 s).
BUILD_SECONDS = {False: 10, True: 15}


def image_config(image: Image | str | Path) -> ControllerConfig:
    """The configuration an image was built with (its ``gains.json``), its hash checked.

    Parameters
    ----------
    image : Image or path-like
        A built image, or its build folder.

    Raises
    ------
    CraneServoError
        If the image has no ``gains.json`` or the file does not hold the hash it says.
    """
    folder = image.build_dir if isinstance(image, Image) else Path(image)
    path = folder / GAINS_JSON
    try:
        data = json.loads(path.read_text())
        config = ControllerConfig.from_dict(data["config"])
        said = int(str(data["config_hash"]), 16)
    except FileNotFoundError:
        raise CraneServoError(f"{path} does not exist: the image was not built with a "
                              f"gains.json beside its header") from None
    except (ValueError, KeyError, TypeError) as exc:
        raise CraneServoError(f"{path} is not an image's gains.json ({exc})") from None
    if config_hash(config) != said:
        raise CraneServoError(f"{path}: its configuration hashes to "
                              f"0x{config_hash(config):016x}, not the 0x{said:016x} it says")
    return config


def image_dir(spec: ImageSpec | str, config: ControllerConfig,
              build_root: str | Path | None = None) -> Path:
    """The build folder of image ``spec`` for ``config``: ``<root>/fw-<image>/<hash>``."""
    name = spec if isinstance(spec, str) else spec.name
    root = Path(build_root) if build_root else source_dir() / "build"
    return root / f"fw-{name}" / f"{config_hash(config):016x}"


def image_for(spec: ImageSpec | str, gains: Gains, config: ControllerConfig | None = None,
              build_root: str | Path | None = None,
              notify: Callable[[str], None] | None = None, jobs: int | None = None) -> Image:
    """The image ``spec`` built for ``config``: reused when built before, else built now.

    Parameters
    ----------
    spec : ImageSpec or str
        The image (or its name in :data:`~crane_servo.target.images.IMAGES`).
    gains : Gains
        The design (the header's comments, ``gains.json``).
    config : ControllerConfig, optional
        The configuration the image runs (default ``gains.config``).
    build_root : path-like, optional
        Folder of the ``fw-<image>/<hash>`` builds (default ``<source>/build``).
    notify : callable, optional
        Told one line before a first build (what, for which gains, about how long).
    jobs : int, optional
        Parallel build jobs.

    Returns
    -------
    Image
        The built image; :func:`image_config` of it is ``config``.
    """
    spec = IMAGES[spec] if isinstance(spec, str) else spec
    config = config or gains.config
    digest = config_hash(config)
    bdir = image_dir(spec, config, build_root)
    image = Image(spec, bdir)
    built = image.elf.is_file() and (bdir / GAINS_JSON).is_file()
    if not built and notify is not None:
        notify(f"building {spec.board} {spec.scalar} for gains 0x{digest:016x}: about "
               f"{BUILD_SECONDS[spec.cross]} s")
    started = time.perf_counter()
    write_gains_files(gains, config, bdir / "config")  # same text when built before: no rebuild
    image = build_image(spec, bdir, gains_header=bdir / "config" / DEFAULT_HEADER_NAME,
                        jobs=jobs)
    if not built and notify is not None:
        notify(f"built {image.elf} in {time.perf_counter() - started:.0f} s")
    if image_config(image) != config:
        raise CraneServoError(f"{bdir / GAINS_JSON} does not hold the configuration the "
                              f"image was asked for")
    return image
