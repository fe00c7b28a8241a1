"""Stage folders of an output written all at once (``experiments.report.staged_folder``).

A stage is a hidden folder ``.crane-servo-<pid>-<random>.tmp`` beside the output: the process
id of the run that owns it is in its name. A run that ends normally, on an error or on a
signal it can see removes its own stage; one killed outright (SIGKILL, power loss) cannot, so
every later run that stages into the same folder removes the stages of runs that are no longer
alive, when they belong to its own user. A stage of a live run is never touched.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path

from .limits import FileError

__all__ = ["STAGE_PREFIX", "make_stage", "remove_stale_stages", "check_moves"]

#: Every stage folder's name starts so.
STAGE_PREFIX = ".crane-servo-"
_STAGE = re.compile(rf"^{re.escape(STAGE_PREFIX)}(\d+)-[^/]*\.tmp$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):  # no such process (or no such pid at all)
        return False
    except PermissionError:  # alive, another user's
        pass
    return True


def remove_stale_stages(folder: Path) -> list[Path]:
    """Remove the stage folders in ``folder`` whose run is no longer alive and that belong to
    this user; return them."""
    removed = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    for entry in entries:
        match = _STAGE.match(entry.name)
        if match is None or _alive(int(match.group(1))):
            continue
        try:
            if not entry.is_dir() or entry.is_symlink() or entry.stat().st_uid != os.getuid():
                continue
        except OSError:
            continue
        shutil.rmtree(entry, ignore_errors=True)
        removed.append(entry)
    return removed


def make_stage(out: Path) -> Path:
    """Create the stage of ``out`` beside it (inside it when its parent is read-only), after
    removing the stale stages there."""
    def stage_in(folder: Path) -> Path:
        remove_stale_stages(folder)
        return Path(tempfile.mkdtemp(prefix=f"{STAGE_PREFIX}{os.getpid()}-", suffix=".tmp",
                                     dir=folder))

    try:
        return stage_in(out.resolve().parent)
    except PermissionError:  # a writable folder in a read-only one: stage inside it
        return stage_in(out)


def check_moves(stage: Path, out: Path) -> None:
    """Refuse, before anything is moved, a staged entry that cannot replace what ``out``
    holds under its name: a file where a folder is, a folder where a file or a folder that
    is not empty is (a folder moves only onto an empty one).

    Raises
    ------
    FileError
        Naming the entry; ``out`` is left as it was.
    """
    for entry in stage.iterdir():
        target = out / entry.name
        if not target.exists() and not target.is_symlink():
            continue
        if entry.is_dir() != target.is_dir() or (entry.is_dir() and any(target.iterdir())):
            have, new = (("a folder", "file") if target.is_dir() else ("a file", "folder"))
            if entry.is_dir() and target.is_dir():
                have, new = "a folder that is not empty", "folder"
            raise FileError(f"{target}: is {have}, which the new {new} cannot replace; move "
                            f"it away (nothing of the new output was written)")
