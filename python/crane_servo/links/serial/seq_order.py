"""Which frames are new: 16-bit sequence numbers in serial number arithmetic (RFC 1982).

The board acts once per new host frame and answers a repeated or older one without acting
(``docs/serial_protocol.md``, "Sequence numbers"; the firmware's
``firmware_sim/app/seq_order.hpp``); the harness classifies the board's frames the same way.
``seq`` is newer than ``than`` when ``(seq - than) mod 2**16`` is in ``[1, 2**15)``, so the
order holds through the wrap at 65535 -> 0.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["seq_newer", "SeqOrder", "Verdict"]


def seq_newer(seq: int, than: int) -> bool:
    """Whether ``seq`` comes after ``than`` (16-bit, through the wrap).

    Examples
    --------
    >>> seq_newer(0, 65535), seq_newer(65535, 0), seq_newer(5, 5)
    (True, False, False)
    """
    d = (seq - than) & 0xFFFF
    return 0 < d < 0x8000


class Verdict(Enum):
    """What a frame's number says about it."""

    NEW = "new"          #: newer than every frame so far (or the first): act on it
    REPEAT = "repeat"    #: the newest number again: a retransmission
    STALE = "stale"      #: older than the newest: delayed, reordered or replayed


class SeqOrder:
    """The newest sequence number seen, and the verdict on the next one."""

    def __init__(self) -> None:
        self.newest: int | None = None

    def restart(self) -> None:
        """A new numbering (a Hello): the next frame is new, whatever its number."""
        self.newest = None

    def take(self, seq: int) -> Verdict:
        """Classify ``seq``; a new one becomes the newest."""
        if self.newest is None or seq_newer(seq, self.newest):
            self.newest = seq & 0xFFFF
            return Verdict.NEW
        return Verdict.REPEAT if seq == self.newest else Verdict.STALE
