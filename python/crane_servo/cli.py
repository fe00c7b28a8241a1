"""Command line: ``crane-servo COMMAND``; each command is a module of :mod:`crane_servo.commands`."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import pkgutil
import signal
import sys
import threading
from typing import Iterator, Sequence

from . import commands
from .errors import CraneServoError

__all__ = ["main", "Terminated"]

# Listed first in ``--help``, in this order; any other command module follows by name.
_FIRST = ("paper", "run", "design", "parity", "bench", "firmware", "hil", "compare")


def _command_modules() -> list[str]:
    """The command modules: every public module of :mod:`crane_servo.commands` with ``register``."""
    names = [m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_")]
    return sorted(names, key=lambda n: (_FIRST.index(n) if n in _FIRST else len(_FIRST), n))


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(prog="crane-servo", description="crane_servo: design, "
                                     "simulate, and run the overhead-crane servo controller")
    parser.add_argument("--version", action="version", version=f"crane-servo {__version__}")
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


class Terminated(BaseException):
    """SIGTERM or SIGHUP arrived: raised from the signal handler, so every ``finally`` and
    staged output cleans up on the way out (not an ``Exception``: nothing swallows it)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated(signum)


@contextlib.contextmanager
def _terminate_as_exception() -> Iterator[None]:
    """SIGTERM and SIGHUP raise :class:`Terminated` while a command runs (in the main thread,
    where their action is the default one: an ignored signal stays ignored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}
    for sig in (signal.SIGTERM, signal.SIGHUP):
        if signal.getsignal(sig) is signal.SIG_DFL:
            old[sig] = signal.signal(sig, _raise_terminated)
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


# Arguments that name what a command writes: refused before the command runs when they name
# a device, a FIFO or a socket (files/writers.py check_output).
_OUTPUTS = ("out", "report", "plot")


def _error(text: str) -> None:
    print(f"crane-servo: error: {' '.join(text.split())}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code: 2 on an error (reported in one line, as
    is everything the package raises on purpose), 130 on Ctrl-C, 128 + N on signal N."""
    from .files.writers import check_output

    args = _parser().parse_args(argv)
    try:
        with _terminate_as_exception():
            for name in _OUTPUTS:
                if getattr(args, name, None) is not None:
                    check_output(getattr(args, name))
            return int(args.func(args))
    except (CraneServoError, OSError) as exc:
        _error(_os_error(exc) if isinstance(exc, OSError) else str(exc))
        return 2
    except KeyboardInterrupt:
        _error("interrupted (Ctrl-C)")
        return 128 + signal.SIGINT
    except Terminated as exc:
        _error(f"terminated by {exc}")
        return 128 + exc.signum


if __name__ == "__main__":
    sys.exit(main())
