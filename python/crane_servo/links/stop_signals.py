"""The signals that end a run on hardware (RT-DAC, serial HIL): SIGINT, SIGTERM,
SIGHUP, SIGQUIT.

A Ctrl-C, a ``kill``, a closed terminal, a logout, a systemd stop: each must stop the motors
and leave a summary that says so. :class:`SignalGuard` turns them into :class:`Signalled` in
the main thread while the loop drives (so the loop's safe stop runs), and holds them
(records, acts later) while the stop frame is written and the outputs saved. A signal the
process was started with ignored stays ignored (``nohup``: the run was asked to outlive a
hang-up; it still stops safely at its end). SIGKILL and power loss cannot be seen: the RT-DAC
guide says what protects the crane then.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType

__all__ = ["STOP_SIGNALS", "Signalled", "SignalGuard"]

#: The signals that end a run (those the platform has).
STOP_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP", "SIGQUIT")
                     if hasattr(signal, n))


class Signalled(BaseException):
    """A stop signal arrived (a BaseException, as KeyboardInterrupt is: ``except Exception``
    does not swallow it).

    Parameters
    ----------
    signum : int
        The signal.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum

    @property
    def name(self) -> str:
        """``"SIGTERM"``, ...."""
        return signal.Signals(self.signum).name


class SignalGuard:
    """While entered (main thread only; elsewhere it does nothing): the stop signals are held
    (:meth:`hold`, the state on entry) or raise :class:`Signalled` (:meth:`arm`). Only the
    first signal raises, so a second one cannot break into the safe stop the first started.
    """

    def __init__(self) -> None:
        self.received: list[int] = []
        self._armed = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> "SignalGuard":
        if threading.current_thread() is threading.main_thread():
            for s in STOP_SIGNALS:
                if signal.getsignal(s) is not signal.SIG_IGN:
                    self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        for s, old in self._previous.items():
            signal.signal(s, old)  # type: ignore[arg-type]
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        self.received.append(signum)
        if self._armed and len(self.received) == 1:
            raise Signalled(signum)

    def arm(self) -> None:
        """Raise from now on: at once if a signal came while held."""
        self._armed = True
        if self.received:
            raise Signalled(self.received[0])

    def hold(self) -> None:
        """Record signals without raising."""
        self._armed = False

    @property
    def first(self) -> str | None:
        """The name of the first signal received (None: none)."""
        return signal.Signals(self.received[0]).name if self.received else None
