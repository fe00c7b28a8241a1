"""What the run commands share: a progress line for long runs, the ``--controller`` option."""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["Progress", "add_controller_argument"]


class Progress:
    """A self-overwriting status line on a terminal; one line per run otherwise (CI logs)."""

    def __init__(self) -> None:
        self.started = time.perf_counter()
        self.tty = sys.stderr.isatty()

    def __call__(self, name: str, done: int, total: int) -> None:
        """Report that run ``name`` has done ``done`` of ``total`` samples."""
        if not self.tty and done < total:
            return
        width = 30
        filled = width * done // max(total, 1)
        elapsed = time.perf_counter() - self.started
        sys.stderr.write(f"{chr(13) if self.tty else ''}  {name:<17} "
                         f"[{'#' * filled}{'.' * (width - filled)}] "
                         f"{done:>5}/{total} samples  {elapsed:5.1f} s")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def add_controller_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--controller NAME`` (:data:`~crane_servo.experiments.registry.CONTROLLERS`)."""
    from ..experiments.registry import CONTROLLERS

    parser.add_argument("--controller", choices=CONTROLLERS, default="paper",
                        help="the controller: the paper's (default), its enhanced mode, or a "
                        "baseline (docs/guides/controllers.md)")
