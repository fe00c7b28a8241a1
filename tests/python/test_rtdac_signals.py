"""`crane-servo rtdac` ended by a signal: the last frame the board gets has every PWM width at
0 and the summary names the signal; after a SIGKILL (which no process can see) the simulated
board's host-loss timeout puts the PWM at 0.

The board is ``crane-servo rtdac-sim`` (its own process, lockstep); between it and the client a
relay in this process forwards every datagram, so the test knows the sample at which it sends
the signal and the last frame the board acknowledged.
"""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable, ContextManager

import numpy as np
import pytest

from crane_servo.links.rtdac.backends import SEQ
from crane_servo.links.rtdac.bench import board_process
from crane_servo.links.rtdac.codec import FRAME_BYTES, READ_REQUEST, ReadFrame, decode_write
from crane_servo.links.rtdac.profile import default_profile

PROFILE = default_profile()
#: The run: the paper's first trip (--trips 1).
TOTAL = 1400
SIGNALS = ("SIGTERM", "SIGHUP", "SIGQUIT", "SIGINT")
#: The sample each signal is sent at: random, seeded with the run's length.
AT = dict(zip(SIGNALS + ("SIGKILL",),
              (int(k) for k in np.random.default_rng(TOTAL).integers(5, TOTAL - 5, 5))))
#: The setup write (encoder resets held) is write 1, sample s's write is write s + 2.
FIRST_SAMPLE_WRITE = 2


class Relay:
    """Forward datagrams between the client (``port``) and the board; the board's side is one
    socket, so the board sees one client (this relay) for the whole test.

    ``at_write(n, frame)`` is called when the board has acknowledged the n-th new write frame,
    before the client gets the acknowledgement.
    """

    def __init__(self, board_port: int) -> None:
        self.down = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.down.bind(("127.0.0.1", 0))
        self.down.settimeout(0.05)
        self.port = self.down.getsockname()[1]
        self.up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.up.connect(("127.0.0.1", board_port))
        self.lock = threading.Lock()
        self.writes = 0
        self.last_write: bytes | None = None
        self.last_write_at = 0.0
        self.last_kind = ""
        self.at_write: Callable[[int, bytes], None] | None = None
        self._seq = 0x8000  # the relay's own reads: numbers the client does not reach soon
        self._last_seq: bytes | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def __enter__(self) -> "Relay":
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.down.close()
        self.up.close()

    def _ask(self, datagram: bytes, timeout: float) -> bytes | None:
        self.up.send(datagram)
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            self.up.settimeout(left)
            try:
                reply = self.up.recv(FRAME_BYTES + 64)
            except socket.timeout:
                break
            if reply[:SEQ.size] == datagram[:SEQ.size]:
                return reply
        return None  # dropped: the client asks again

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                data, peer = self.down.recvfrom(FRAME_BYTES + 64)
            except socket.timeout:
                continue
            with self.lock:
                reply = self._ask(data, 0.5)
            if reply is None:
                continue
            is_write = len(data) == SEQ.size + FRAME_BYTES
            self.last_kind = "write" if is_write else "read"
            if is_write and data[:SEQ.size] != self._last_seq:
                self._last_seq = data[:SEQ.size]
                self.writes += 1
                self.last_write, self.last_write_at = data[SEQ.size:], time.perf_counter()
                if self.at_write is not None:
                    self.at_write(self.writes, self.last_write)
            self.down.sendto(reply, peer)

    def read_board(self) -> ReadFrame:
        """The board's read frame, asked by the relay itself."""
        self._seq += 1
        with self.lock:
            reply = self._ask(SEQ.pack(self._seq) + READ_REQUEST, 2.0)
        assert reply is not None, "the board did not answer the relay"
        return ReadFrame.parse(reply[SEQ.size:])


def _client(port: int, out: Path, dispositions: Callable[[], ContextManager[None]]
            ) -> subprocess.Popen:
    with dispositions():
        return subprocess.Popen(
            [sys.executable, "-m", "crane_servo", "rtdac", "--backend", "udp", "--port",
             str(port), "--trips", "1", "--out", str(out)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


@pytest.mark.parametrize("name", SIGNALS)
def test_a_signal_mid_run_stops_the_motors_and_the_summary_names_it(
        name: str, tmp_path: Path, default_dispositions) -> None:
    k = AT[name]
    child: list[subprocess.Popen] = []

    def at_write(n: int, frame: bytes) -> None:
        if n == k + FIRST_SAMPLE_WRITE and child:  # sample k's write is at the board
            child.pop().send_signal(getattr(signal, name))

    with board_process(PROFILE) as port, Relay(port) as relay:
        relay.at_write = at_write
        proc = _client(relay.port, tmp_path / "out", default_dispositions)
        child.append(proc)
        out, err = _finish(proc)
        board = relay.read_board()
    assert not child, f"the run ended before sample {k}: {out} {err}"
    assert proc.returncode == 1, (out, err)
    assert "Traceback" not in err, err
    # the last frame the board got is the stop frame, and the board reads it back
    assert relay.last_write is not None and decode_write(relay.last_write).all_pwm_zero
    assert relay.last_kind == "read"  # the client confirmed it
    assert not board.pwm_width.any()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())["rtdac"]
    assert summary["ended"] == f"signal {name}", summary
    assert summary["stop_confirmed"] is True and summary["last_frame_safe"] is True
    assert k <= summary["samples"] <= k + 1  # stopped at the sample it came in
    assert f"signal {name}" in out


def test_sigkill_leaves_the_crane_to_the_boards_host_loss_timeout(
        tmp_path: Path, default_dispositions) -> None:
    timeout = 0.3
    k = AT["SIGKILL"]
    child: list[subprocess.Popen] = []

    def at_write(n: int, frame: bytes) -> None:
        # the first write from sample k on that drives a motor
        if n >= k + FIRST_SAMPLE_WRITE and any(decode_write(frame).pwm_width) and child:
            child.pop().kill()

    with board_process(PROFILE, extra=("--host-timeout-ms", f"{timeout * 1e3:g}")) as port, \
            Relay(port) as relay:
        relay.at_write = at_write
        proc = _client(relay.port, tmp_path / "out", default_dispositions)
        child.append(proc)
        _finish(proc)
        assert proc.returncode == -signal.SIGKILL
        assert any(relay.read_board().pwm_width)  # no stop frame: the motors still driven
        deadline = time.perf_counter() + timeout + 5.0
        while time.perf_counter() < deadline and relay.read_board().pwm_width.any():
            time.sleep(0.01)
        zero_at = time.perf_counter()
        assert not relay.read_board().pwm_width.any(), "the board kept driving"
    assert relay.last_write is not None and any(decode_write(relay.last_write).pwm_width)
    # not before the timeout; after it within the board's 50 ms look and a loaded machine's
    # scheduling (the polls above: one every 10 ms)
    assert timeout <= zero_at - relay.last_write_at <= timeout + 0.5


def _signalling_board(when: Callable[[int, bytes], bool]):
    """A board in this process that sends this process SIGTERM at the datagram ``when``
    picks (``when(n, datagram)``, n counting datagrams from 1)."""
    import os

    from crane_servo.links.rtdac.sim_board import paper_board

    board = paper_board(PROFILE, record=True)
    handle, count = board.handle, {"n": 0}

    def handle_and_signal(datagram: bytes) -> bytes | None:
        count["n"] += 1
        if when(count["n"], datagram):
            os.kill(os.getpid(), signal.SIGTERM)
        return handle(datagram)
    return board, handle_and_signal


def test_a_signal_while_connecting_is_held_then_stops_the_run_before_any_sample() -> None:
    from crane_servo.design.gains import design
    from crane_servo.experiments.paper import paper_scenarios
    from crane_servo.links.rtdac.backends import MemoryBackend
    from crane_servo.experiments.rtdac_run import run_rtdac

    board, handle = _signalling_board(lambda n, d: n == 1)  # connect's first read
    result = run_rtdac(design(), paper_scenarios()[0], MemoryBackend(handle), PROFILE,
                       max_samples=50)
    assert result.ended == "signal SIGTERM" and len(result.run.trace) == 0
    assert board.last_write.all_pwm_zero and result.stop_error is None


def test_a_signal_while_the_stop_frame_is_written_waits_for_its_read_back() -> None:
    from crane_servo.design.gains import design
    from crane_servo.experiments.paper import paper_scenarios
    from crane_servo.links.rtdac.backends import MemoryBackend
    from crane_servo.experiments.rtdac_run import run_rtdac

    writes = {"n": 0}

    def stop_frame(n: int, datagram: bytes) -> bool:
        writes["n"] += len(datagram) == SEQ.size + FRAME_BYTES
        return writes["n"] == 1 + 20 + 1 and len(datagram) > SEQ.size + 4  # the stop frame

    board, handle = _signalling_board(stop_frame)
    result = run_rtdac(design(), paper_scenarios()[0], MemoryBackend(handle), PROFILE,
                       max_samples=20)
    assert len(result.run.trace) == 20 and result.stop_error is None  # read back
    assert result.ended == "signal SIGTERM" and board.last_write.all_pwm_zero
