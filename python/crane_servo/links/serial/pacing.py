"""Pacing of a HIL run, and the latency figures of the link.

*Lockstep* (:class:`Lockstep`): the plant advances one sample per command received; nothing
waits on the clock but the retransmission timeout, so the run is deterministic and as fast
as the link allows (QEMU under ``-icount`` included).

*Real time* (:class:`RealTime`): measurement ``k`` goes out at ``t0 + k Ts`` on
:func:`time.perf_counter` (sleep until 0.2 ms before, then spin: a sleep alone
overshoots by the scheduler's slack); its command is due before measurement ``k + 1`` goes
out. A command that arrives later, or a harness that is itself late to send, is a deadline
miss.

:class:`LatencyStats` keeps every round trip (measurement written to command decoded) and
gives p50 / p99 / max; :func:`link_occupancy` is the share of a line's bit rate the frames
of one sample need.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import ConfigError

__all__ = ["Lockstep", "RealTime", "Pacing", "LatencyStats", "link_occupancy"]

#: Below this much time to go, :meth:`RealTime.wait_slot` spins instead of sleeping [s]
#: (a Linux sleep overshoots by ~0.1 ms; a longer spin takes a core from the firmware).
_SPIN = 2.0e-4


@dataclass
class LatencyStats:
    """Round-trip times of a link [s], one per answered measurement."""

    samples: list[float] = field(default_factory=list)

    def add(self, seconds: float) -> None:
        """Record one round trip."""
        self.samples.append(float(seconds))

    def __len__(self) -> int:
        return len(self.samples)

    def percentile(self, q: float) -> float:
        """The ``q``-th percentile [s] (NaN without samples)."""
        if not self.samples:
            return math.nan
        return float(np.percentile(np.asarray(self.samples), q))

    @property
    def p50(self) -> float:
        """Median round trip [s]."""
        return self.percentile(50.0)

    @property
    def p99(self) -> float:
        """99th-percentile round trip [s]."""
        return self.percentile(99.0)

    @property
    def max(self) -> float:
        """Longest round trip [s] (NaN without samples)."""
        return max(self.samples) if self.samples else math.nan

    def as_dict(self) -> dict[str, Any]:
        """The figures in microseconds, JSON-ready (None without samples)."""
        def us(v: float) -> float | None:
            return None if math.isnan(v) else round(v * 1e6, 1)
        return {"n": len(self.samples), "p50_us": us(self.p50), "p99_us": us(self.p99),
                "max_us": us(self.max)}


class Lockstep:
    """One sample per command; the only clock is the retransmission timeout.

    Parameters
    ----------
    timeout : float
        How long a command is awaited before the measurement is sent again [s]; below the
        board's link watchdog (1.5 Ts = 15 ms), so that a lost frame is resent in time.
    retries : int
        Retransmissions of one measurement before the link is given up.
    watchdog : float or None
        The board's link watchdog for this run [s] (Reset's ``watchdog_us``); None: the
        board's default, 1.5 Ts. Lockstep has no deadline, and a harness on a busy machine
        can pause longer than 15 ms between samples, so by default the watchdog only
        catches a dead harness (1 s).
    """

    name = "lockstep"
    realtime = False

    def __init__(self, timeout: float = 0.005, retries: int = 20,
                 watchdog: float | None = 1.0) -> None:
        if not timeout > 0 or retries < 0 or (watchdog is not None and not watchdog > 0):
            raise ConfigError(f"lockstep needs timeout > 0, retries >= 0 and watchdog > 0, "
                              f"got {timeout!r}, {retries!r}, {watchdog!r}")
        self.timeout = float(timeout)
        self.retries = int(retries)
        self.watchdog_us = 0 if watchdog is None else int(round(watchdog * 1e6))
        self.deadline_misses = 0
        self.late_sends = 0

    def start(self) -> None:
        """Start of the run (nothing to do in lockstep)."""

    def wait_slot(self, k: int) -> float:
        """Return at once: lockstep sends when the previous command is in."""
        del k
        return time.perf_counter()

    def reply_deadline(self, k: int, sent: float) -> float:
        """Give up waiting for command ``k`` at this :func:`time.perf_counter` time."""
        del k
        return sent + self.timeout

    def answered(self, k: int, received: float) -> None:
        """Command ``k`` arrived at ``received`` (no deadline in lockstep)."""


class RealTime:
    """Measurements at ``t0 + k Ts``; a command is due before the next measurement.

    Parameters
    ----------
    ts : float
        Sample time [s].
    timeout : float, optional
        Retransmission timeout within the sample [s]. Default ``ts / 5``: the board's watchdog
        trips 1.5 Ts after the previous valid measurement, i.e. 0.5 Ts after this one was due,
        so a lost measurement must be resent well before ``ts / 2`` to save the sample.
    retries : int
        Retransmissions of one measurement before the link is given up (each must fit in the
        remaining time; a miss is counted, the run goes on).
    """

    name = "realtime"
    realtime = True

    def __init__(self, ts: float, timeout: float | None = None, retries: int = 2) -> None:
        if not ts > 0:
            raise ConfigError(f"real-time pacing needs ts > 0, got {ts!r}")
        self.ts = float(ts)
        self.watchdog_us = 0  # the board's 1.5 Ts
        self.timeout = float(timeout) if timeout is not None else self.ts / 5
        self.retries = int(retries)
        self.t0 = math.nan
        self.deadline_misses = 0
        #: Samples the harness itself sent late (its slot was already over).
        self.late_sends = 0
        #: Largest lateness of a send behind its slot [s].
        self.worst_send_lag = 0.0

    def start(self) -> None:
        """Fix ``t0``: slot 0 is one sample from now (time to settle)."""
        self.t0 = time.perf_counter() + self.ts

    def slot(self, k: int) -> float:
        """The :func:`time.perf_counter` time measurement ``k`` is due to go out."""
        return self.t0 + k * self.ts

    def wait_slot(self, k: int) -> float:
        """Wait until slot ``k`` (sleep, then spin); return the send time."""
        due = self.slot(k)
        while True:
            now = time.perf_counter()
            left = due - now
            if left <= 0:
                break
            if left > _SPIN:
                time.sleep(left - _SPIN)
        lag = now - due
        if lag > self.ts:
            self.late_sends += 1
        self.worst_send_lag = max(self.worst_send_lag, lag)
        return now

    def reply_deadline(self, k: int, sent: float) -> float:
        """Stop waiting for command ``k`` at the earlier of the timeout and the next slot."""
        return min(sent + self.timeout, self.slot(k + 1))

    def answered(self, k: int, received: float) -> None:
        """Command ``k`` arrived at ``received``: a miss if after slot ``k + 1``."""
        if received > self.slot(k + 1):
            self.deadline_misses += 1


#: How a run is paced: :class:`Lockstep` or :class:`RealTime`.
Pacing = Lockstep | RealTime


def link_occupancy(bytes_per_sample: float, ts: float, baud: float,
                   bits_per_byte: float = 8.0) -> float:
    """Share of a line's bit rate the frames of one sample need: ``bytes x bits / Ts / baud``.

    ``bits_per_byte`` is 8 for the payload alone; an 8N1 UART sends 10 (start and stop bits).

    Examples
    --------
    >>> round(link_occupancy(36, 0.01, 115200), 4)
    0.25
    """
    if not (ts > 0 and baud > 0):
        raise ConfigError(f"link_occupancy needs ts > 0 and baud > 0, got {ts!r}, {baud!r}")
    return bytes_per_sample * bits_per_byte / ts / baud
