"""Ways to reach a board: one small interface, three backends.

A :class:`Backend` opens, does one sample's transfers -- :meth:`Backend.read` (the 4-byte read
request, then the 504-byte read frame) and :meth:`Backend.write` (one 504-byte write frame) --
and closes:

- :class:`UsbBackend`: the real board through ``pyusb`` (libusb): bulk EP 0x02 / 0x84 of the
  profile, its timeout, the device found by the profile's IDs (:func:`list_candidates` shows
  what is plugged in);
- :class:`UdpBackend`: a board served over UDP (the simulated board, ``crane-servo
  rtdac-sim``; or a bridge PC next to a real board). Datagrams are the USB bytes behind a
  2-byte little-endian sequence number; the board answers a read with ``seq + 504 bytes``
  and a write with ``seq`` alone. A reply not in within the timeout is asked again with the
  same ``seq`` (the board applies a write once per ``seq``), a reply of an older ``seq`` is
  dropped;
- :class:`MemoryBackend`: in-process, straight into a board object's ``handle``.

Every backend refuses a write frame of the wrong length before anything is sent
(:class:`~crane_servo.links.rtdac.codec.FrameError`), and raises
:class:`~crane_servo.errors.TransportError` when the board does not answer.
"""

from __future__ import annotations

import socket
import struct
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Protocol

from ...errors import TransportError
from .codec import FRAME_BYTES, READ_REQUEST, FrameError
from .profile import UsbSettings

__all__ = ["Backend", "UsbBackend", "UdpBackend", "MemoryBackend", "LinkCounters",
           "Candidate", "list_candidates", "SEQ"]

#: The sequence number in front of every UDP datagram.
SEQ = struct.Struct("<H")


def _check_write(frame: bytes) -> None:
    if len(frame) != FRAME_BYTES:
        raise FrameError("length", f"write frame has {len(frame)} bytes, not {FRAME_BYTES}: "
                                   f"not sent")


@dataclass
class LinkCounters:
    """What a backend counted: transfers, retries, stale replies."""

    reads: int = 0
    writes: int = 0
    retries: int = 0
    stale: int = 0

    def as_dict(self) -> dict[str, int]:
        """JSON-ready."""
        return {"reads": self.reads, "writes": self.writes, "retries": self.retries,
                "stale": self.stale}


class Backend(Protocol):
    """What the PC loop needs of a way to the board."""

    name: str
    counters: LinkCounters

    def open(self) -> None:
        """Connect (find the device, claim it; or open the socket)."""

    def read(self) -> bytes:
        """Send the read request and return the 504-byte read frame."""

    def write(self, frame: bytes) -> None:
        """Send one 504-byte write frame."""

    def close(self) -> None:
        """Release the device (idempotent)."""


# ---------------------------------------------------------------------- memory
class _Datagrams:
    """Read and write as request/answer datagrams (``_ask``): the memory and UDP backends."""

    counters: LinkCounters

    def _ask(self, payload: bytes) -> bytes:
        raise NotImplementedError

    def read(self) -> bytes:
        """Read request -> read frame."""
        self.counters.reads += 1
        frame = self._ask(READ_REQUEST)
        if len(frame) != FRAME_BYTES:
            raise FrameError("length", f"read frame has {len(frame)} bytes, not {FRAME_BYTES}")
        return frame

    def write(self, frame: bytes) -> None:
        """One write frame, acknowledged by the board."""
        _check_write(frame)
        self.counters.writes += 1
        self._ask(bytes(frame))


class MemoryBackend(_Datagrams):
    """In-process: ``handle(payload) -> reply`` of a board object (e.g. a SimBoard)."""

    name = "memory"

    def __init__(self, handle: Callable[[bytes], bytes | None]) -> None:
        self.handle = handle
        self.counters = LinkCounters()
        self.is_open = False
        self._seq = 0

    def open(self) -> None:
        """Nothing to connect."""
        self.is_open = True

    def _ask(self, payload: bytes) -> bytes:
        if not self.is_open:
            raise TransportError("memory backend is not open")
        self._seq = (self._seq + 1) & 0xFFFF
        reply = self.handle(SEQ.pack(self._seq) + payload)
        if reply is None:
            raise TransportError("the board did not answer")
        return reply[SEQ.size:]

    def close(self) -> None:
        """Nothing to release."""
        self.is_open = False


# ---------------------------------------------------------------------- UDP
class UdpBackend(_Datagrams):
    """A board served over UDP (see the module docstring).

    Parameters
    ----------
    host, port : str, int
        The board's address (127.0.0.1 for the simulated board).
    timeout : float
        How long one reply is awaited before the datagram is sent again [s].
    retries : int
        Datagrams sent again before the board is given up.
    local_port : int, optional
        Send from this port (a board serving only a named client); default: any.
    """

    name = "udp"

    def __init__(self, host: str = "127.0.0.1", port: int = 0, timeout: float = 0.05,
                 retries: int = 5, local_port: int | None = None) -> None:
        if not (0 < port < 65536):
            raise TransportError(f"udp backend needs a port 1..65535, got {port}")
        if local_port is not None and not (0 < local_port < 65536):
            raise TransportError(f"udp local port must be 1..65535, got {local_port}")
        self.local_port = local_port
        self.address = (host, int(port))
        self.timeout = float(timeout)
        self.retries = int(retries)
        self.counters = LinkCounters()
        self._sock: socket.socket | None = None
        self._seq = 0

    def open(self) -> None:
        """Open a socket connected to the board."""
        try:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            if self.local_port is not None:  # on the address that reaches the board only
                with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
                    probe.connect(self.address)
                    sock.bind((probe.getsockname()[0], self.local_port))
            sock.connect(self.address)
        except OSError as exc:
            raise TransportError(f"udp {self.address[0]}:{self.address[1]}: "
                                 f"{exc.strerror or exc}") from None
        self._sock = sock

    def _ask(self, payload: bytes) -> bytes:
        sock = self._sock
        if sock is None:
            raise TransportError("udp backend is not open")
        self._seq = seq = (self._seq + 1) & 0xFFFF
        datagram = SEQ.pack(seq) + payload
        for attempt in range(self.retries + 1):
            if attempt:
                self.counters.retries += 1
            try:
                sock.send(datagram)
            except OSError as exc:
                raise TransportError(f"udp send: {exc.strerror or exc}") from None
            deadline = time.perf_counter() + self.timeout
            while True:
                # past the deadline, still look once (non-blocking): a process that was
                # preempted while waiting finds the reply that came meanwhile
                left = max(0.0, deadline - time.perf_counter())
                sock.settimeout(left)
                try:
                    reply = sock.recv(FRAME_BYTES + 64)
                except (socket.timeout, BlockingIOError):
                    break
                except OSError as exc:  # ICMP port unreachable: no board there
                    raise TransportError(f"udp {self.address[0]}:{self.address[1]}: "
                                         f"{exc.strerror or exc}") from None
                if len(reply) >= SEQ.size and SEQ.unpack_from(reply)[0] == seq:
                    return reply[SEQ.size:]
                self.counters.stale += 1  # a late reply to an earlier datagram
        raise TransportError(f"the board at udp {self.address[0]}:{self.address[1]} did not "
                             f"answer ({self.retries + 1} tries, {self.timeout * 1e3:g} ms "
                             f"each)")

    def close(self) -> None:
        """Close the socket."""
        if self._sock is not None:
            self._sock.close()
            self._sock = None


# ---------------------------------------------------------------------- USB
def _usb() -> Any:
    try:
        import usb.core
        import usb.util
    except ImportError:  # pragma: no cover - a dependency of the package
        raise TransportError("the usb backend needs pyusb (pip install pyusb)") from None
    return usb


@dataclass
class Candidate:
    """A USB device that could be the board (``crane-servo rtdac --list``).

    Attributes
    ----------
    vendor_id, product_id : int
        Its USB IDs.
    bus, address : object
        Where it is on the bus.
    endpoints : list of int
        Its bulk endpoint addresses.
    matches_profile : bool
        Its IDs are the profile's.
    """

    vendor_id: int
    product_id: int
    bus: Any
    address: Any
    endpoints: list[int] = field(default_factory=list)
    matches_profile: bool = False

    @property
    def line(self) -> str:
        """One line for the list."""
        eps = " ".join(f"0x{e:02x}" for e in self.endpoints) or "-"
        mark = "  <- the profile's IDs" if self.matches_profile else ""
        return (f"{self.vendor_id:04x}:{self.product_id:04x} bus {self.bus} address "
                f"{self.address}, bulk endpoints {eps}{mark}")


def _bulk_endpoints(dev: Any) -> list[int]:
    out = []
    try:
        for cfg in dev:
            for intf in cfg:
                for ep in intf:
                    if ep.bmAttributes & 0x3 == 0x2:  # transfer type bulk
                        out.append(int(ep.bEndpointAddress))
    except Exception:  # noqa: BLE001 - a device that cannot be described is still listed
        pass
    return sorted(set(out))


def list_candidates(settings: UsbSettings,
                    find: Callable[..., Any] | None = None) -> list[Candidate]:
    """USB devices that could be the board: the profile's IDs, or bulk EPs 0x02 and 0x84.

    Parameters
    ----------
    settings : UsbSettings
        The profile's IDs and endpoints.
    find : callable, optional
        ``usb.core.find`` (tests pass a fake).
    """
    try:
        devices = list((find or _usb().core.find)(find_all=True) or [])
    except TransportError:
        raise
    except Exception as exc:  # noqa: BLE001 - NoBackendError: no libusb
        raise TransportError(f"usb: cannot list the devices: {exc} (is libusb-1.0 "
                             f"installed?)") from None
    out = []
    for dev in devices:
        eps = _bulk_endpoints(dev)
        ids = (dev.idVendor, dev.idProduct) == (settings.vendor_id, settings.product_id)
        if ids or {settings.out_endpoint, settings.in_endpoint} <= set(eps):
            out.append(Candidate(int(dev.idVendor), int(dev.idProduct),
                                 getattr(dev, "bus", None), getattr(dev, "address", None),
                                 eps, ids))
    return out


class UsbBackend:
    """The real board through pyusb: bulk transfers on the profile's endpoints.

    Parameters
    ----------
    settings : UsbSettings
        IDs, endpoints, interface and timeout of the profile.
    find : callable, optional
        ``usb.core.find`` (tests pass a fake that returns a recording device).
    """

    name = "usb"

    def __init__(self, settings: UsbSettings, find: Callable[..., Any] | None = None) -> None:
        self.settings = settings
        self._find = find
        self.counters = LinkCounters()
        self.device: Any = None

    def open(self) -> None:
        """Find the device by the profile's IDs, configure it and claim the interface."""
        s = self.settings
        find = self._find
        if find is None:
            find = _usb().core.find
        try:
            dev = find(idVendor=s.vendor_id, idProduct=s.product_id)
        except Exception as exc:  # noqa: BLE001 - NoBackendError, USBError
            raise TransportError(f"usb: cannot search the bus: {exc}") from None
        if dev is None:
            raise TransportError(f"usb: no device {s.vendor_id:04x}:{s.product_id:04x} (the "
                                 f"profile's usb IDs); `crane-servo rtdac --list` shows "
                                 f"the candidates")
        try:
            dev.set_configuration()
            _claim(dev, s.interface)
        except Exception as exc:  # noqa: BLE001 - USBError (permissions, busy)
            raise TransportError(f"usb {s.vendor_id:04x}:{s.product_id:04x}: cannot claim "
                                 f"interface {s.interface}: {exc} (permissions: a udev rule, "
                                 f"see docs/guides/rtdac.md)") from None
        self.device = dev

    def _dev(self) -> Any:
        if self.device is None:
            raise TransportError("usb backend is not open")
        return self.device

    def read(self) -> bytes:
        """Write ``FF 8F 00 00`` to the OUT endpoint, read 504 bytes from the IN endpoint."""
        dev, s = self._dev(), self.settings
        self.counters.reads += 1
        try:
            n = dev.write(s.out_endpoint, READ_REQUEST, s.timeout_ms)
            if n != len(READ_REQUEST):
                raise TransportError(f"usb: read request took {n} of 4 bytes")
            data = bytes(dev.read(s.in_endpoint, FRAME_BYTES, s.timeout_ms))
        except TransportError:
            raise
        except Exception as exc:  # noqa: BLE001 - USBError / USBTimeoutError
            raise TransportError(f"usb read: {exc}") from None
        if len(data) != FRAME_BYTES:
            raise FrameError("length", f"read frame has {len(data)} bytes, not {FRAME_BYTES}")
        return data

    def write(self, frame: bytes) -> None:
        """Send one 504-byte write frame to the OUT endpoint."""
        _check_write(frame)
        dev, s = self._dev(), self.settings
        self.counters.writes += 1
        try:
            n = dev.write(s.out_endpoint, bytes(frame), s.timeout_ms)
        except Exception as exc:  # noqa: BLE001
            raise TransportError(f"usb write: {exc}") from None
        if n != FRAME_BYTES:
            raise TransportError(f"usb: write frame took {n} of {FRAME_BYTES} bytes")

    def close(self) -> None:
        """Release the interface and the device."""
        dev, self.device = self.device, None
        if dev is None:
            return
        try:
            _usb().util.dispose_resources(dev)
        except Exception:  # noqa: BLE001 - closing a device that went away (or a fake)
            pass


def _claim(dev: Any, interface: int) -> None:
    """Detach a kernel driver from the interface; pyusb claims it on the first transfer."""
    try:
        if dev.is_kernel_driver_active(interface):
            dev.detach_kernel_driver(interface)
    except (NotImplementedError, AttributeError):  # not on every platform / fake
        pass
