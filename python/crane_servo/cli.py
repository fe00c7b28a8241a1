"""Command line: ``crane-servo COMMAND``; each command is a module of :mod:`crane_servo.commands`."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Sequence

from . import commands
from .errors import CraneServoError

__all__ = ["main"]

# Listed first in ``--help``, in this order; any other command module follows by name.
_FIRST = ("paper", "run", "design", "parity", "bench", "firmware", "hil", "compare")


def _command_modules() -> list[str]:
    """The command modules: every public module of :mod:`crane_servo.commands` with ``register``."""
    names = [m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_")]
    return sorted(names, key=lambda n: (_FIRST.index(n) if n in _FIRST else len(_FIRST), n))


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="crane-servo", description="crane_servo: design, "
                                     "simulate, and run the overhead-crane servo controller")
    sub = parser.add_subparsers(dest="command", required=True)
    for name in _command_modules():
        module = importlib.import_module(f"{commands.__name__}.{name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def _os_error(exc: OSError) -> str:
    """One line for an OS error: what failed on which file, without a traceback."""
    names = " -> ".join(str(n) for n in (exc.filename, exc.filename2) if n is not None)
    what = exc.strerror or str(exc) or type(exc).__name__
    return f"{names}: {what}" if names else what


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code (2 on an error, reported in one line)."""
    args = _parser().parse_args(argv)
    try:
        return int(args.func(args))
    except (CraneServoError, OSError) as exc:
        text = _os_error(exc) if isinstance(exc, OSError) else str(exc)
        print(f"crane-servo: error: {' '.join(text.split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
