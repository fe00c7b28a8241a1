"""One client per board session, and read frames that are not the board's.

``rtdac-sim`` serves the first client (or the one named) and ignores, and counts, every other
peer; a flood from another socket does not starve the run. The client checks every read
frame's identification (logic version, application name, date, configuration words) against
the board's on connect and stops with the motors at 0 on a change: a garbage frame is never
read as limit switches.
"""

from __future__ import annotations

import socket
import subprocess
import sys

import numpy as np
import pytest

from crane_servo.design.gains import design
from crane_servo.errors import TransportError
from crane_servo.experiments.paper import paper_scenarios
from crane_servo.links.rtdac.backends import SEQ, MemoryBackend, UdpBackend
from crane_servo.links.rtdac.bench import _port_line
from crane_servo.links.rtdac.codec import FRAME_BYTES, READ_REQUEST, encode_write
from crane_servo.experiments.rtdac_run import run_rtdac
from crane_servo.links.rtdac.profile import default_profile
from crane_servo.links.rtdac.sim_board import UdpBoardServer, paper_board

GAINS = design()
PROFILE = default_profile()
SCENARIO = paper_scenarios()[0]
#: A frame that drives both motors at full scale (24 V): what a second client must not apply.
FULL = encode_write(PROFILE.command(PROFILE.base_command(), (24.0, 24.0)))

#: A separate process sends junk to the board's port as fast as it can, until killed: random
#: bytes of random lengths, and well-formed read requests and 24 V write frames (another
#: client's). It prints a line when it starts and the count when terminated.
FLOOD = r"""
import os, signal, socket, sys
port, full = int(sys.argv[1]), bytes.fromhex(sys.argv[2])
n = 0
def done(s, f):
    print(n, flush=True); os._exit(0)
signal.signal(signal.SIGTERM, done)
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
junk = [os.urandom(k) for k in (0, 1, 2, 3, 6, 100, 506, 507, 1000)]
junk += [bytes((i, 0)) + bytes((0xFF, 0x8F, 0, 0)) for i in range(5)]
junk += [bytes((i, 0)) + full for i in range(5)]
print("flooding", flush=True)
while True:
    for d in junk:
        try:
            s.sendto(d, ("127.0.0.1", port)); n += 1
        except OSError:
            pass
"""


def test_a_junk_flood_from_another_socket_does_not_starve_the_run() -> None:
    board = subprocess.Popen([sys.executable, "-m", "crane_servo", "rtdac-sim", "--port", "0"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    flood: list[subprocess.Popen] = []
    try:
        port = _port_line(board)

        def start_flood(name: str, done: int, total: int) -> None:
            if done == 200 and not flood:  # the run holds the session: now the flood
                flood.append(subprocess.Popen([sys.executable, "-c", FLOOD, str(port),
                                               FULL.hex()], stdout=subprocess.PIPE,
                                              text=True))
                assert flood[0].stdout.readline().strip() == "flooding"

        result = run_rtdac(GAINS, SCENARIO, UdpBackend(port=port, timeout=0.05, retries=3),
                           PROFILE, max_samples=1400, progress=start_flood)
        assert flood, "the flood did not start"
        flood[0].terminate()
        sent = int(flood[0].communicate(timeout=30)[0])
        board.terminate()
        _, err = board.communicate(timeout=30)
    finally:
        for p in flood + [board]:
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)
    assert result.completed, result.stopped
    assert result.last_command.all_pwm_zero
    ignored = int(err.split("ignored ")[1].split()[0])
    assert sent > 10_000 and 0 < ignored <= sent, (sent, err)
    # the 24 V frames moved nothing: the run is the one without the flood
    clean = run_rtdac(GAINS, SCENARIO, MemoryBackend(paper_board(PROFILE).handle), PROFILE,
                      max_samples=1400)
    assert np.array_equal(clean.run.trace["u_x"], result.run.trace["u_x"])


def test_a_second_client_is_ignored_and_counted() -> None:
    board = paper_board(PROFILE, record=True)
    with UdpBoardServer(board) as server:
        first, second = (UdpBackend(port=server.port, timeout=0.05, retries=1)
                         for _ in range(2))
        first.open()
        second.open()
        first.read()  # the session's client
        with pytest.raises(TransportError, match="did not answer"):
            second.write(FULL)
        assert board.writes == [] and board.samples == 0  # the 24 V frame did nothing
        assert len(first.read()) == FRAME_BYTES  # the first one is still served
        first.close()
        second.close()
    assert server.ignored == 2 and server.ignored_peers == 1  # the write, sent twice


def test_a_named_client_is_served_and_the_first_other_is_not() -> None:
    named = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    named.bind(("127.0.0.1", 0))
    named.settimeout(1.0)
    board = paper_board(PROFILE)
    try:
        with UdpBoardServer(board, client=named.getsockname()) as server:
            other = UdpBackend(port=server.port, timeout=0.05, retries=0)
            other.open()
            with pytest.raises(TransportError):
                other.read()  # first, but not the one named
            other.close()
            named.sendto(SEQ.pack(1) + READ_REQUEST, ("127.0.0.1", server.port))
            reply = named.recv(FRAME_BYTES + 64)
            assert reply[:SEQ.size] == SEQ.pack(1) and len(reply) == SEQ.size + FRAME_BYTES
    finally:
        named.close()
    assert server.ignored == 1


def _altered(handle, from_read: int, change):
    """``handle`` whose read frames from the ``from_read``-th on are ``change(frame)``."""
    reads = {"n": 0}

    def altered(datagram: bytes) -> bytes | None:
        reply = handle(datagram)
        if datagram[SEQ.size:] == READ_REQUEST and reply is not None:
            reads["n"] += 1
            if reads["n"] >= from_read:
                return reply[:SEQ.size] + change(reply[SEQ.size:])
        return reply
    return altered


def _word(index: int, value: int):
    return lambda f: f[:2 * index] + value.to_bytes(2, "little") + f[2 * index + 2:]


@pytest.mark.parametrize("change, what", [
    (_word(0, 0x0104), "logic version 0x0104"),
    (_word(1, 0x4142), "application"),
    (_word(6, 0x0008), "configuration"),
])
def test_a_change_of_the_boards_identification_mid_run_stops_with_pwm_zero(change, what):
    board = paper_board(PROFILE, record=True)
    result = run_rtdac(GAINS, SCENARIO, MemoryBackend(_altered(board.handle, 50, change)),
                       PROFILE, max_samples=300)
    assert result.stopped and what in result.stopped and "\n" not in result.stopped
    assert result.summary()["ended"] == "board fault"
    assert len(result.run.trace) == 50 - 2  # read 1 was connect's; read 50 is not driven
    assert board.last_write.all_pwm_zero and result.stop_error is None


@pytest.mark.parametrize("seed", range(20))
def test_garbage_read_frames_are_never_taken_for_limit_switches(seed: int) -> None:
    rng = np.random.default_rng(seed)
    garbage = bytearray(rng.bytes(FRAME_BYTES))
    garbage[32:36] = b"\xff\xff\xff\xff"  # digital inputs (words 16-17): every switch "on"
    board = paper_board(PROFILE, record=True)
    reads = {"n": 0}
    handle = board.handle

    def once(datagram: bytes) -> bytes | None:  # one garbage frame, at read 30
        reply = handle(datagram)
        if datagram[SEQ.size:] == READ_REQUEST:
            reads["n"] += 1
            if reads["n"] == 30:
                return reply[:SEQ.size] + bytes(garbage)
        return reply

    result = run_rtdac(GAINS, SCENARIO, MemoryBackend(once), PROFILE, max_samples=100)
    assert result.stopped and "not the board's" in result.stopped
    assert "switch" not in result.stopped
    assert board.last_write.all_pwm_zero and result.stop_error is None


def test_a_run_from_a_named_local_port_is_served(tmp_path) -> None:
    from crane_servo.cli import main

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a port free a moment ago
        s.bind(("127.0.0.1", 0))
        local = s.getsockname()[1]
    board = paper_board(PROFILE, record=True)
    with UdpBoardServer(board, client=("127.0.0.1", local)) as server:
        assert main(["rtdac", "--backend", "udp", "--port", str(server.port), "--local-port",
                     str(local), "--max-samples", "30", "--out", str(tmp_path / "o")]) == 0
    assert len(board.writes) == 1 + 30 + 1  # setup, the samples, the stop frame
    assert board.last_write.all_pwm_zero and server.ignored == 0


@pytest.mark.parametrize("bad", ["5555", "host:", "127.0.0.1:0", "127.0.0.1:70000"])
def test_a_bad_client_address_is_refused_in_one_line(bad: str, capsys) -> None:
    from crane_servo.cli import main

    assert main(["rtdac-sim", "--client", bad, "--seconds", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--client wants HOST:PORT" in err
