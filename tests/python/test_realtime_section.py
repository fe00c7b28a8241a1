"""The real-time section of paced runs: collector off, SCHED_FIFO where permitted, all restored."""

from __future__ import annotations

import gc
import os
import subprocess
import sys

from crane_servo.links.realtime import PRIORITY, realtime_section


def _may_use_fifo() -> bool:
    """Root (CI here) may; otherwise only with CAP_SYS_NICE / an rtprio limit."""
    try:
        old = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except PermissionError:
        return False
    os.sched_setscheduler(0, *old)
    return True


def test_collector_is_off_inside_and_restored_after():
    assert gc.isenabled()
    with realtime_section() as info:
        assert not gc.isenabled() and info.gc_disabled
    assert gc.isenabled()


def test_this_process_and_the_firmware_run_fifo_and_get_their_policy_back():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        before = os.sched_getscheduler(0), os.sched_getscheduler(child.pid)
        with realtime_section([child.pid]) as info:
            inside = os.sched_getscheduler(0), os.sched_getscheduler(child.pid)
            prio = os.sched_getparam(child.pid).sched_priority
        after = os.sched_getscheduler(0), os.sched_getscheduler(child.pid)
    finally:
        child.kill()
        child.wait(timeout=10)
    assert after == before == (os.SCHED_OTHER, os.SCHED_OTHER)
    if _may_use_fifo():
        assert info.fifo and inside == (os.SCHED_FIFO, os.SCHED_FIFO) and prio == PRIORITY
        assert "SCHED_FIFO priority 40" in info.describe()
    else:  # refused: normal scheduling, and the report says why
        assert not info.fifo and inside == before and info.refused
        assert "normal scheduling" in info.describe()


def test_a_disabled_section_changes_nothing():
    with realtime_section(enabled=False) as info:
        assert gc.isenabled() and os.sched_getscheduler(0) == os.SCHED_OTHER
    assert not info.fifo and not info.gc_disabled


def test_a_process_that_is_gone_is_reported_not_raised():
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait(timeout=10)
    with realtime_section([child.pid]) as info:
        pass
    assert not info.fifo and any(str(child.pid) in r for r in info.refused)
