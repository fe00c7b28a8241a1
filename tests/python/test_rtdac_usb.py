"""The usb backend against a fake pyusb device that records every transfer."""

from __future__ import annotations

import pytest

from crane_servo.design.gains import design
from crane_servo.errors import TransportError
from crane_servo.experiments.paper import paper_scenarios
from crane_servo.links.rtdac.backends import SEQ, UsbBackend, list_candidates
from crane_servo.links.rtdac.codec import FRAME_BYTES, READ_REQUEST, decode_write
from crane_servo.links.rtdac.loop import run_rtdac
from crane_servo.links.rtdac.profile import default_profile
from crane_servo.links.rtdac.sim_board import paper_board

PROFILE = default_profile()


class FakeEndpoint:
    def __init__(self, address: int) -> None:
        self.bEndpointAddress, self.bmAttributes = address, 0x02  # bulk


class FakeDevice:
    """pyusb's Device as the backend uses it; transfers go to a simulated board."""

    def __init__(self, board) -> None:
        self.board = board
        self.idVendor, self.idProduct = PROFILE.usb.vendor_id, PROFILE.usb.product_id
        self.bus, self.address = 1, 7
        self.transfers: list[tuple[str, int, bytes | int, int]] = []
        self.configured = False
        self._pending: bytes | None = None
        self._seq = 0

    def __iter__(self):  # configurations -> interfaces -> endpoints
        return iter([[[FakeEndpoint(0x02), FakeEndpoint(0x84), FakeEndpoint(0x86)]]])

    def set_configuration(self) -> None:
        self.configured = True

    def is_kernel_driver_active(self, interface: int) -> bool:
        return False

    def _ask(self, payload: bytes) -> bytes:
        self._seq += 1
        return self.board.handle(SEQ.pack(self._seq) + payload)[SEQ.size:]

    def write(self, endpoint: int, data: bytes, timeout: int) -> int:
        data = bytes(data)
        self.transfers.append(("write", endpoint, data, timeout))
        if data == READ_REQUEST:
            self._pending = self._ask(data)
        else:
            self._ask(data)
        return len(data)

    def read(self, endpoint: int, size: int, timeout: int) -> bytes:
        self.transfers.append(("read", endpoint, size, timeout))
        assert self._pending is not None, "a read without the read request first"
        data, self._pending = self._pending, None
        return data


def test_a_short_run_does_exactly_the_described_transfers():
    board = paper_board(PROFILE, record=True)
    dev = FakeDevice(board)

    def find(idVendor, idProduct):  # noqa: N803 - pyusb's keyword names
        return dev if (idVendor, idProduct) == (dev.idVendor, dev.idProduct) else None

    result = run_rtdac(design(), paper_scenarios()[0], UsbBackend(PROFILE.usb, find=find),
                       PROFILE, max_samples=25)
    assert result.completed and dev.configured
    t, timeout = dev.transfers, PROFILE.usb.timeout_ms
    # identify: request + read; setup write (encoder resets held); 25 samples of read and
    # write; the final read; the stop frame
    assert len(t) == 2 + 1 + 25 * 3 + 2 + 1
    reads = [i for i, x in enumerate(t) if x[0] == "read"]
    for i in reads:  # every read: FF 8F 00 00 to EP 0x02, then 504 bytes from EP 0x84
        assert t[i - 1] == ("write", 0x02, READ_REQUEST, timeout)
        assert t[i] == ("read", 0x84, FRAME_BYTES, timeout)
    frames = [x for x in t if x[0] == "write" and x[2] != READ_REQUEST]
    assert len(frames) == 1 + 25 + 1
    for _, ep, data, to in frames:
        assert ep == 0x02 and to == timeout and len(data) == FRAME_BYTES
        assert data[:2] == b"\x0f\x8f"
        assert all(data[2 * i + 1] < 0x80 for i in range(1, FRAME_BYTES // 2))  # 15 bits
    setup = decode_write(frames[0][2])
    assert setup.all_pwm_zero and setup.encoder_reset == 0b1101  # encoders 0, 2, 3 held
    assert decode_write(frames[1][2]).encoder_reset == 0           # released on sample 0
    assert any(decode_write(f[2]).pwm_width[0] for f in frames[1:-1])  # it drove
    last = decode_write(frames[-1][2])
    assert last.all_pwm_zero and last == PROFILE.base_command()


def test_no_device_is_a_clear_error_and_list_shows_candidates():
    with pytest.raises(TransportError, match="rtdac --list"):
        UsbBackend(PROFILE.usb, find=lambda **kw: None).open()
    board = paper_board(PROFILE)
    ours, other = FakeDevice(board), FakeDevice(board)
    other.idVendor, other.idProduct = 0x1234, 0x5678  # bulk 0x02/0x84: still a candidate
    found = list_candidates(PROFILE.usb, find=lambda find_all: [ours, other])
    assert [(c.vendor_id, c.matches_profile) for c in found] == [(0x04B4, True),
                                                                  (0x1234, False)]
    assert "0x02 0x84 0x86" in found[0].line and "profile's IDs" in found[0].line
