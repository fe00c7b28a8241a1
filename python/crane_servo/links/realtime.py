"""A real-time section for the processes of a paced run (serial HIL, RT-DAC board loop).

A 10 ms loop whose harness is a Python process loses its tail latency to two things the
code does not control: the scheduler giving the core to another process (a build, a test
run) when the harness or the firmware wakes up, and the garbage collector pausing the
harness mid-sample. Inside :func:`realtime_section` both are dealt with as far as the machine
allows: the collector is off (objects are freed by reference counting as before; cycles wait
until the end) and this process and the given ones (the firmware) run under ``SCHED_FIFO``,
which preempts every normal process. Linux keeps 5 % of each second for normal processes
(``sched_rt_runtime_us``), so a runaway loop cannot lock the machine; the paced loops here
sleep most of each sample anyway. Without the privilege (not root, no ``CAP_SYS_NICE``) the
section runs with normal scheduling and says so; nothing else changes.
"""

from __future__ import annotations

import contextlib
import gc
import os
from dataclasses import dataclass, field
from typing import Iterable, Iterator

__all__ = ["RealtimeInfo", "realtime_section"]

#: ``SCHED_FIFO`` priority of the processes of a run: above the kernel's default threaded-IRQ
#: handlers' 50 would starve the serial/USB interrupt threads the link needs, so below them.
PRIORITY = 40


@dataclass
class RealtimeInfo:
    """What a :func:`realtime_section` obtained.

    Attributes
    ----------
    fifo : bool
        True when every process of the run got ``SCHED_FIFO``.
    priority : int
        Its priority (0 when ``fifo`` is False).
    gc_disabled : bool
        True when the collector was off in the section.
    refused : list of str
        Why a process kept normal scheduling (empty when ``fifo``).
    """

    fifo: bool = False
    priority: int = 0
    gc_disabled: bool = False
    refused: list[str] = field(default_factory=list)

    def describe(self) -> str:
        """One line for a report: the scheduling the run had."""
        sched = (f"SCHED_FIFO priority {self.priority}" if self.fifo
                 else f"normal scheduling ({'; '.join(self.refused) or 'not asked'})")
        return f"{sched}, garbage collector {'off' if self.gc_disabled else 'on'}"


def _fifo(pid: int, priority: int) -> tuple[int, os.sched_param] | str:
    """Put ``pid`` under SCHED_FIFO; return its old policy and parameter, or why not."""
    try:
        old = os.sched_getscheduler(pid), os.sched_getparam(pid)
        os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(priority))
        return old
    except (OSError, AttributeError) as exc:  # AttributeError: a platform without sched_*
        return f"pid {pid}: {getattr(exc, 'strerror', None) or exc}"


@contextlib.contextmanager
def realtime_section(pids: Iterable[int] = (), *, priority: int = PRIORITY,
                     enabled: bool = True) -> Iterator[RealtimeInfo]:
    """Run the body with the collector off and this process (and ``pids``) under SCHED_FIFO.

    Parameters
    ----------
    pids : iterable of int
        Other processes of the run (the firmware, QEMU); 0 or this process's pid are skipped.
    priority : int
        ``SCHED_FIFO`` priority (1-99).
    enabled : bool
        False: a no-op section (reported as such), for runs that must not change scheduling.

    Yields
    ------
    RealtimeInfo
        What was obtained; the old scheduling and collector state are restored on exit.
    """
    info = RealtimeInfo()
    if not enabled:
        yield info
        return
    restore: list[tuple[int, tuple[int, os.sched_param]]] = []
    for pid in [0, *(p for p in pids if p and p != os.getpid())]:
        got = _fifo(pid, priority)
        if isinstance(got, str):
            info.refused.append(got)
        else:
            restore.append((pid, got))
    info.fifo = not info.refused
    info.priority = priority if info.fifo else 0
    was_enabled = gc.isenabled()
    gc.collect()  # start clean: nothing left for the collector to want mid-run
    gc.disable()
    info.gc_disabled = True
    try:
        yield info
    finally:
        if was_enabled:
            gc.enable()
        for pid, (policy, param) in reversed(restore):
            with contextlib.suppress(OSError):  # the firmware may have exited already
                os.sched_setscheduler(pid, policy, param)
