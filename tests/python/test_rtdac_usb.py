"""The usb backend against a fake pyusb device that records every transfer."""

from __future__ import annotations

import json
import sys
import types

import pytest

from crane_servo.design.gains import design
from crane_servo.errors import TransportError
from crane_servo.experiments.paper import paper_scenarios
from crane_servo.links.rtdac.backends import SEQ, UsbBackend, list_candidates
from crane_servo.links.rtdac.codec import FRAME_BYTES, READ_REQUEST, decode_write
from crane_servo.experiments.rtdac_run import run_rtdac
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
    # write; the final read; the stop frame and its read-back
    assert len(t) == 2 + 1 + 25 * 3 + 2 + 1 + 2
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


#: Word 6 of a board with logic 0103 (the public driver of that logic): 8 PWM (bits 0-3),
#: 0 plain encoders (bits 4-7), 8 encoders with index (bits 8-11; their counters are the ones
#: at words 53 + 2i), 0 timers (bits 12-15).
W6_LOGIC_0103 = 8 | 0 << 4 | 8 << 8


class Logic0103Device(FakeDevice):
    """A board whose read frames carry logic 0103's configuration word 6 (words 7-8: 0)."""

    def read(self, endpoint: int, size: int, timeout: int) -> bytes:
        data = bytearray(super().read(endpoint, size, timeout))
        data[12:18] = W6_LOGIC_0103.to_bytes(2, "little") + bytes(4)  # words 6, 7, 8
        return bytes(data)


def _fake_pyusb(monkeypatch, dev) -> None:
    """Put a stand-in for pyusb (``usb.core.find``, ``usb.util``) where the backend imports it."""
    core, util, usb = (types.ModuleType(n) for n in ("usb.core", "usb.util", "usb"))
    core.find = lambda idVendor=None, idProduct=None, find_all=False: (  # noqa: N803
        [dev] if find_all else dev if (idVendor, idProduct) == (dev.idVendor, dev.idProduct)
        else None)
    util.dispose_resources = lambda device: None
    usb.core, usb.util = core, util
    for name, module in (("usb", usb), ("usb.core", core), ("usb.util", util)):
        monkeypatch.setitem(sys.modules, name, module)


def test_the_command_drives_a_board_with_logic_0103s_configuration(tmp_path, monkeypatch,
                                                                   capsys):
    from crane_servo.cli import main

    dev = Logic0103Device(paper_board(PROFILE, record=True))
    _fake_pyusb(monkeypatch, dev)
    code = main(["rtdac", "--backend", "usb", "--max-samples", "40", "--out",
                 str(tmp_path / "o")])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "8 encoders with index" in out and "motors stopped" in out
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())["rtdac"]
    assert summary["board"]["config"]["encoder"] == 0
    assert summary["board"]["config"]["encoder_index"] == 8
    assert summary["samples"] == 40 and summary["last_frame_safe"] is True
    assert dev.board.last_write.all_pwm_zero and any(  # it drove the travel motor (PWM 0)
        decode_write(w).pwm_width[0] for w in dev.board.writes)


def test_the_simulated_board_reports_what_logic_0103_reports():
    frame = paper_board(PROFILE).read_frame()
    assert int.from_bytes(frame[12:14], "little") == W6_LOGIC_0103
    assert frame[14:18] == bytes(4)  # words 7, 8: not in the public description, 0


def test_a_board_with_too_few_encoders_of_both_kinds_is_refused_before_any_write():
    from crane_servo.errors import ConfigError

    board = paper_board(PROFILE, record=True)
    board.config_counts = (8, 1, 2, 0, 0, 0, 0, 0, 0)  # 1 plain + 2 with index: 3 < 4
    dev = FakeDevice(board)
    with pytest.raises(ConfigError, match=r"8 PWM and 3 encoders \(1 plain, 2 with index\)"):
        run_rtdac(design(), paper_scenarios()[0],
                  UsbBackend(PROFILE.usb, find=lambda **kw: dev), PROFILE, max_samples=5)
    assert board.writes == []
