"""`crane-servo hil` ended by SIGINT, SIGTERM, SIGHUP or SIGQUIT (issue 24): the board is
stopped and the run ends cleanly.

The host firmware (``crane_servo_fw --hil``) runs in this process's :func:`launch`; the CLI
child reaches it with ``--port`` through a pty this test relays, counting the measurements:
the signal goes to the child as the relay passes measurement N (seeded random). Then: exit
code 128 + N, one line on stderr naming the signal and no traceback; the last frame the
harness sent is the stop frame (a Reset: 0 V at once) and the board acknowledged it; the
board, asked afterwards, has stepped nothing since (0 V held) and latched no fault; the
summary says how the run ended, and nothing else is left beside ``--out``. One more run
starts the firmware itself (``--firmware host``) and gets SIGTERM at a random time.
"""

from __future__ import annotations

import json
import os
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable, ContextManager

import numpy as np
import pytest

from crane_servo.experiments.hil_launch import launch
from crane_servo.experiments.paper import paper_scenarios
from crane_servo.links.serial.protocol import (Ack, FrameReader, Measurement, Reset,
                                               Telemetry, TelemetryRequest, encode_frame)
from crane_servo.target.image_gains import image_for
from crane_servo.target.tools import source_dir

IMAGE = "posix-float"


@pytest.fixture(scope="module")
def build_root(require_tool, gains) -> Path:
    require_tool("cmake")
    root = source_dir() / "build" / "pytest-hil"
    paper = next(s for s in paper_scenarios() if s.name == "swing_control")
    image_for(IMAGE, gains, paper.controller_config(gains), root)
    return root


def _cli(dispositions: Callable[[], ContextManager[None]], *args: str) -> subprocess.Popen[str]:
    with dispositions():  # the stop signals at their default action, as from a terminal
        return subprocess.Popen([sys.executable, "-m", "crane_servo", "hil", *args],
                                env=dict(os.environ), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)


class _Relay(threading.Thread):
    """Bytes between a pty (the child's ``--port``) and the firmware's port; calls
    ``at(n)`` as the n-th measurement passes (retransmissions not counted), keeps every
    frame of both directions."""

    def __init__(self, board, at) -> None:
        super().__init__(daemon=True)
        self.board, self.at = board, at
        self.master, slave = os.openpty()
        self.path = os.ttyname(slave)
        os.close(slave)  # the child opens it by name; its close is our end of input
        self.to_board: list = []
        self.to_host: list = []
        self._seqs: set[int] = set()
        self.done = threading.Event()

    def run(self) -> None:
        up, down = FrameReader(), FrameReader()
        opened = False
        deadline = time.monotonic() + 120.0  # bounded: the child's run is ~1 s to 15 s
        while time.monotonic() < deadline and not self.done.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.001)
            if ready:
                try:
                    data = os.read(self.master, 4096)
                except OSError:  # EIO: the child closed the pty
                    if opened:
                        break
                    time.sleep(0.005)  # not opened yet
                    continue
                opened = True
                self.board.write(data)
                for f in up.feed(data):
                    self.to_board.append(f)
                    if isinstance(f.message, Measurement) and f.seq not in self._seqs:
                        self._seqs.add(f.seq)  # (1400 samples: the numbers do not wrap)
                        self.at(self.measurements)
            waiting = self.board.in_waiting
            if waiting:
                data = self.board.read(waiting)
                self.to_host.extend(down.feed(data))
                if opened:
                    try:
                        os.write(self.master, data)
                    except OSError:
                        break
        os.close(self.master)

    @property
    def measurements(self) -> int:
        """Measurements passed, each sample once."""
        return len(self._seqs)


def _ask_board(board, seq: int) -> Telemetry:
    """The board's counters, asked by this test after the child is gone."""
    board.write(encode_frame(TelemetryRequest(), seq))
    reader, deadline = FrameReader(), time.monotonic() + 2.0
    while time.monotonic() < deadline:
        for f in reader.feed(board.read(max(1, board.in_waiting))):
            if isinstance(f.message, Telemetry):
                return f.message
    raise AssertionError("the board did not answer a telemetry request")


def _check_one_line(proc, err: str, sig: signal.Signals) -> None:
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if "crane-servo: error:" in line]
    assert len(lines) == 1 and sig.name in lines[0], err


def _signalled_run(image, sig: signal.Signals, at: int, out: Path, realtime: bool,
                   dispositions: Callable[[], ContextManager[None]]):
    """One CLI run through the relay, ``sig`` sent as measurement ``at`` passes; returns
    (child, stdout, stderr, relay, whether the signal was sent, the board's Telemetry
    asked after the child exited)."""
    child: list[subprocess.Popen[str]] = []
    sent: list[int] = []

    def kill_at(n: int) -> None:
        if n == at and child:
            child[0].send_signal(sig)
            sent.append(n)

    with launch(image) as board:
        relay = _Relay(board, kill_at)
        relay.start()
        proc = _cli(dispositions, "--port", relay.path, "--trips", "1", "--out", str(out),
                    *(["--realtime"] if realtime else []))
        child.append(proc)
        try:
            stdout, err = proc.communicate(timeout=90)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=10)
        relay.join(timeout=10)
        relay.done.set()
        last = relay.to_board[-1] if relay.to_board else None
        telemetry = _ask_board(board, (last.seq + 1) & 0xFFFF if last else 0)
    return proc, stdout, err, relay, bool(sent), telemetry


@pytest.mark.parametrize("sig, realtime", [(signal.SIGINT, False), (signal.SIGTERM, False),
                                           (signal.SIGHUP, True), (signal.SIGQUIT, False)],
                         ids=["SIGINT", "SIGTERM", "SIGHUP-realtime", "SIGQUIT"])
def test_signal_mid_run_stops_the_board_and_ends_cleanly(build_root, gains, tmp_path, sig,
                                                         realtime, default_dispositions) -> None:
    paper = next(s for s in paper_scenarios() if s.name == "swing_control")
    image = image_for(IMAGE, gains, paper.controller_config(gains), build_root)
    # a seeded random sample of the 1400; real time: of the first 0.4 s, and up to three
    # runs, because on a loaded 2-core machine the board's 1.5 Ts watchdog can stop a
    # real-time run first (it then ends with the link watchdog, before the signal)
    rng = np.random.default_rng(int(sig))
    out = tmp_path / "out"
    for _ in range(3 if realtime else 1):
        at = int(rng.integers(5, 40) if realtime else rng.integers(50, 1300))
        proc, stdout, err, relay, sent, t = _signalled_run(image, sig, at, out, realtime,
                                                           default_dispositions)
        if sent or not (realtime and "link watchdog tripped" in stdout):
            break
        shutil.rmtree(out, ignore_errors=True)
    assert sent, (stdout, err)
    _check_one_line(proc, err, sig)
    assert at <= relay.measurements < 1400  # stopped mid-run
    # the harness's last frame: the stop frame, acknowledged with status 0
    last = relay.to_board[-1]
    assert isinstance(last.message, Reset), last
    acks = [f.message for f in relay.to_host if isinstance(f.message, Ack)
            and f.message.acked_seq == last.seq]
    assert acks and acks[-1].status == 0
    # the board since: no step (the Reset's 0 V held), no watchdog trip, no fault
    assert t.steps == 0 and t.faults == 0 and t.watchdog_trips == 0, t
    assert (out / "summary.json").is_file(), err
    hil = json.loads((out / "summary.json").read_text())["hil"]
    assert hil["ended"] == f"signal {sig.name}" and hil["stop"] == "confirmed"
    assert hil["error"].startswith(f"interrupted by {sig.name} at sample ")
    assert at - 1 <= hil["samples"] <= relay.measurements
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no stage left beside it


def _firmware_child(pid: int) -> int:
    """The process id of ``crane_servo_fw`` among ``pid``'s children (0: not yet)."""
    for child in Path(f"/proc/{pid}/task/{pid}/children").read_text().split():
        try:
            if b"crane_servo_fw" in Path(f"/proc/{child}/cmdline").read_bytes():
                return int(child)
        except OSError:  # ended meanwhile (cmake)
            continue
    return 0


def test_sigterm_on_a_started_firmware(build_root, tmp_path, default_dispositions) -> None:
    """``--firmware host``: the harness starts the firmware; SIGTERM at a seeded random time
    of the lockstep run of the four trips (5600 samples, 2 s or more): the run ends as above,
    and the firmware exits (its link closed: 0 V)."""
    out = tmp_path / "out"
    proc = _cli(default_dispositions, "--firmware", "host", "--build-root", str(build_root),
                "--out", str(out))
    try:
        firmware = 0
        deadline = time.monotonic() + 60.0
        while not firmware and time.monotonic() < deadline and proc.poll() is None:
            firmware = _firmware_child(proc.pid)  # (after the image's cmake check)
            time.sleep(0.005)
        assert firmware, "the firmware did not start"
        time.sleep(float(np.random.default_rng(15).uniform(0.3, 1.0)))
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    _check_one_line(proc, err, signal.SIGTERM)
    assert (out / "summary.json").is_file(), err
    hil = json.loads((out / "summary.json").read_text())["hil"]
    assert hil["ended"] == "signal SIGTERM" and hil["stop"] == "confirmed"
    assert 0 < hil["samples"] < 5600
    assert not Path(f"/proc/{firmware}").exists()  # the firmware saw the hang-up and exited
