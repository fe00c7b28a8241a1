"""The project stands alone: a clone has everything its files refer to.

No tracked file names the folder beside the work tree that a clone does not have, nor the
notes kept there (the design notes, the RT-DAC/USB2 notes); what the project relies on from
them is in its own docs: the settled readings of the paper (docs/paper_readings.md, in the
site's toctree, citing the paper by its title) and the RT-DAC frame facts (the RT-DAC guide).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

import crane_servo_docs  # noqa: E402  (docs/_ext: writes the index's generated toctrees)

# Built from parts so that this file does not hold the strings it looks for.
OUTSIDE = ("../" + "shared", "DESIGN" + ".md", "rtdac-usb2" + ".md")
PAPER_TITLE = ("Application of Independent Joint Control Strategy for Discrete-Time Servo "
               "Control of Overhead Cranes")
READINGS = "paper_readings"


def tracked_files() -> list[Path]:
    """The files git tracks in the work tree (a missing git is a failure, not a skip)."""
    git = shutil.which("git")
    if git is None:
        pytest.fail("git is not on PATH: the tracked files cannot be listed")
    out = subprocess.run([git, "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True,
                         timeout=60).stdout
    return [ROOT / name for name in out.decode().split("\0") if name]


def test_no_tracked_file_refers_to_files_outside_the_project() -> None:
    hits = []
    for path in tracked_files():
        if not path.is_file():  # deleted in the work tree, not yet in the index
            continue
        text = path.read_bytes().decode("utf-8", errors="replace")
        hits += [f"{path.relative_to(ROOT)}:{number}: {line.strip()}"
                 for number, line in enumerate(text.splitlines(), start=1)
                 if any(needle in line for needle in OUTSIDE)]
    if hits:
        pytest.fail("files refer to notes a clone does not have:\n" + "\n".join(hits))


def _flat(text: str) -> str:
    """Text with Markdown emphasis dropped and runs of whitespace made one space."""
    return re.sub(r"\s+", " ", text.replace("*", ""))


def test_readings_page_cites_the_paper_by_its_title() -> None:
    page = DOCS / f"{READINGS}.md"
    assert page.is_file(), f"{page.relative_to(ROOT)} is missing"
    assert PAPER_TITLE in _flat(page.read_text())
    assert PAPER_TITLE in _flat((DOCS / "index.md").read_text())
    assert f"{READINGS}.md" in (DOCS / "algorithm.md").read_text(), \
        "docs/algorithm.md does not link the settled readings"


def test_rtdac_guide_carries_the_frame_facts() -> None:
    text = _flat((DOCS / "guides" / "rtdac.md").read_text())
    for fact in ("## The board's USB frame", "504 bytes", "FF 8F 00 00", "0F 8F", "53 + 2i",
                 "8 PWM channels, 0 plain encoders and 8 encoders with index"):
        assert fact in text, f"docs/guides/rtdac.md does not say {fact!r}"


def _toctree_entries(text: str) -> set[str]:
    blocks = re.findall(r"```\{toctree\}\n(.*?)```", text, re.S)
    return {line.strip() for block in blocks for line in block.splitlines()
            if line.strip() and not line.lstrip().startswith(":")}


def test_readings_page_is_in_a_toctree(tmp_path: Path) -> None:
    # The index lists some pages itself and includes the toctree the build writes for the
    # other top-level pages: write that one into a copy of the top level, as the build does.
    index = (DOCS / "index.md").read_text()
    for page in DOCS.glob("*.md"):
        shutil.copy(page, tmp_path / page.name)
    crane_servo_docs.write_extra_pages(tmp_path)
    entries = _toctree_entries(index)
    if "_generated/extra_pages.md" in index:
        entries |= _toctree_entries((tmp_path / "_generated" / "extra_pages.md").read_text())
    assert READINGS in entries, f"{READINGS} is in no toctree of docs/index.md: {entries}"
