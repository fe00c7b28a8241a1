"""Firmware images of the enhanced mode (docs/enhanced_mode.md) and their budget.

The same firmware as :data:`~crane_servo.target.images.IMAGES`, built with a gains header of
``enhance(design())`` (``mode = CS_MODE_ENHANCED``): the Cortex-M4F float image is held to 700
instructions per step (issue 12). Fixed point has no enhanced formats, so there is no
Cortex-M3 fixed enhanced image (the C ABI's ``_q`` refuses the mode).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from ..design.enhanced import enhance
from ..design.gains import Gains, design
from .budget import BudgetRow, budget_row
from .images import IMAGES, Image, ImageSpec
from .pil import paper_stream

__all__ = ["ENHANCED_IMAGES", "build_enhanced_image", "enhanced_budget"]

#: The enhanced images: name -> spec (the budget target of the issue: M4F float <= 700).
ENHANCED_IMAGES: dict[str, ImageSpec] = {
    "an386-float-enhanced": dataclasses.replace(
        IMAGES["an386-float"], name="an386-float-enhanced",
        core="Cortex-M4F, hard float, enhanced mode", insn_target=700, enhanced=True),
}


def build_enhanced_image(name: str = "an386-float-enhanced",
                         build_root: str | Path | None = None,
                         gains: Gains | None = None) -> Image:
    """Build an enhanced image: its gains header (``enhance(gains)``), then the firmware.

    Parameters
    ----------
    name : str
        A key of :data:`ENHANCED_IMAGES`.
    build_root : path-like, optional
        Folder of the build folders (default ``<source>/build``).
    gains : Gains, optional
        The paper's design to enhance (default :func:`~crane_servo.design.gains.design`).

    Returns
    -------
    Image
        The built image.
    """
    from .image_gains import image_for

    enhanced = enhance(gains or design())
    return image_for(ENHANCED_IMAGES[name], enhanced, build_root=build_root, jobs=2)


def enhanced_budget(image: Image) -> BudgetRow:
    """Instructions per step and sizes of a built enhanced image.

    The paper's recorded stream (float32) is replayed open loop: the measurements are not the
    enhanced run's own, but every step takes the same path (plan, swing observer and
    regulator, augmented observers), which is what the count needs.
    """
    return budget_row(image, paper_stream())
