"""Stale, repeated, reordered and replayed frames against the host firmware (issue 24, item 2).

The board steps once per new measurement sequence number (docs/serial_protocol.md,
"Sequence numbers"): a repeat of the last measurement gets the same Command again, an older
one a Command with status ``STATUS_STALE``, neither steps the controller. So a lockstep run
over a link that delays, duplicates and reorders frames, or that replays 100 old
measurements, steps exactly once per sample and applies the clean run's voltages bit for bit,
and the harness counts what it saw. Frames replayed from an earlier session (numbered ahead
of this one) do reach the controller: the harness fails the run with one line.

One trip (1400 samples) per run, ``crane_servo_fw --hil`` on a pty, built as
test_hil_firmware.py builds it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from crane_servo.experiments.hil import run_hil
from crane_servo.experiments.hil_launch import LaunchInfo, launch
from crane_servo.experiments.paper import paper_scenarios
from crane_servo.links.serial.faults import FaultRates, FaultyPort, ReplayPort, frame_type
from crane_servo.links.serial.protocol import MsgType
from crane_servo.model.trips import paper_trips
from crane_servo.target.image_gains import image_config, image_for
from crane_servo.target.tools import source_dir

IMAGE = "posix-float"
SAMPLES = 1400


@pytest.fixture(scope="module")
def trip(gains):
    paper = next(s for s in paper_scenarios() if s.name == "swing_control")
    return dataclasses.replace(paper, trips=tuple(paper_trips(gains.trajectories))[:1])


@pytest.fixture(scope="module")
def build_root(require_tool, gains, trip):
    require_tool("cmake")
    root = source_dir() / "build" / "pytest-hil"
    image_for(IMAGE, gains, trip.controller_config(gains), root)
    return root


def _measurements(frame: bytes) -> bool:
    return frame_type(frame) == MsgType.MEASUREMENT


def _run(gains, scenario, build_root, wrap):
    info = LaunchInfo()
    image = image_for(IMAGE, gains, scenario.controller_config(gains), build_root)
    with launch(image, info=info) as port:
        result = run_hil(gains, scenario, wrap(port), target="host", pids=[info.pid],
                         config=image_config(image))
    return result


@pytest.fixture(scope="module")
def clean(gains, trip, build_root):
    """The clean run, its measurement frames recorded (the earlier session replayed below)."""
    holder = {}

    def wrap(port):
        holder["port"] = ReplayPort(port, start=1, count=0, counts=_measurements)
        return holder["port"]

    result = _run(gains, trip, build_root, wrap)
    assert result.error is None and len(result.run.trace) == SAMPLES
    assert result.stats.board is not None and result.stats.board["steps"] == SAMPLES
    return result, holder["port"].recorded


def _same_voltages(result, clean) -> None:
    assert result.error is None, result.error
    assert result.ended == "completed" and result.stop == "confirmed"
    assert len(result.run.trace) == SAMPLES
    for col in ("u_x", "u_l", "x", "l", "theta", "faults"):
        np.testing.assert_array_equal(result.run.trace[col], clean.run.trace[col], err_msg=col)


def test_delayed_duplicated_and_reordered_frames_step_once_per_sample(gains, trip, build_root,
                                                                      clean) -> None:
    # the finding: 10 % of the measurements delayed 5 ms (the lockstep timeout) gave 1,434
    # steps for 1,400 samples; duplicates and reorders both ways on top
    out = FaultRates(delay=0.10, delay_s=0.005, duplicate=0.05, reorder=0.05)
    inbound = FaultRates(duplicate=0.05, reorder=0.02)
    holder = {}

    def wrap(port):
        holder["port"] = FaultyPort(port, out=out, inbound=inbound, seed=24)
        return holder["port"]

    result = _run(gains, trip, build_root, wrap)
    hits = holder["port"].counts()
    assert hits.get("out.delay", 0) > 100 and hits.get("out.duplicate", 0) > 50  # ~140, ~70
    board = result.stats.board or {}
    assert board.get("steps") == SAMPLES, board  # exactly one step per sample
    _same_voltages(result, clean[0])
    s = result.summary()["link"]
    # every extra copy the board got was answered without a step, and counted
    assert board["duplicates"] >= hits["out.duplicate"]
    assert s["retransmits"] > 0 and s["repeated_replies"] > 0  # inbound duplicates
    for key in ("stale_replies", "stale_answers", "out_of_order", "repeated_replies"):
        assert key in s


def test_replayed_old_measurements_are_answered_without_a_step(gains, trip, build_root,
                                                               clean) -> None:
    # the finding: 100 replayed old frames gave 100 extra steps, a swing fault and 1,064 of
    # 1,400 samples at 0 V, and no error
    holder = {}

    def wrap(port):  # after each of measurements 600..699, the one sent 300 samples before
        holder["port"] = ReplayPort(port, start=600, count=100, lag=300, counts=_measurements)
        return holder["port"]

    result = _run(gains, trip, build_root, wrap)
    assert len(holder["port"].replayed) == 100
    board = result.stats.board or {}
    assert board.get("steps") == SAMPLES, board
    _same_voltages(result, clean[0])
    s = result.summary()["link"]
    # answered without a step: the 100 old ones (status stale), and any retransmission (a
    # harness paused past its 5 ms timeout on a loaded machine)
    assert board["duplicates"] == 100 + s["retransmits"]
    assert s["stale_answers"] == 100 and s["stale_replies"] >= 100


def test_replay_from_an_earlier_session_fails_the_run_in_one_line(gains, trip, build_root,
                                                                  clean) -> None:
    # measurements 700..799 of the clean run, replayed from sample 200 of a new session:
    # numbered ahead of it, so they are new to the board, which steps on them
    old = clean[1][700:800]

    def wrap(port):
        return ReplayPort(port, start=200, count=100, frames=old, counts=_measurements)

    result = _run(gains, trip, build_root, wrap)
    assert result.error is not None and "\n" not in result.error
    assert "stale" in result.error or "stepped" in result.error, result.error
    assert len(result.run.trace) < SAMPLES
    summary = result.summary()
    assert summary["error"] == result.error and summary["ended"] == "error"
    # the stop frame still reaches the board (a Hello restarts its numbering first): 0 V
    assert summary["stop"] == "confirmed"


def test_sequence_order_through_the_wrap() -> None:
    """The rule both boards apply (and firmware_sim/tests/test_seq_order.cpp checks in C++):
    newer is (seq - newest) mod 2^16 in [1, 2^15), so 0 follows 65535."""
    from crane_servo.links.serial.seq_order import SeqOrder, Verdict, seq_newer

    assert seq_newer(0, 65535) and not seq_newer(65535, 0) and not seq_newer(7, 7)
    assert seq_newer(0x7FFF, 0) and not seq_newer(0x8000, 0)
    order = SeqOrder()
    assert order.take(65000) is Verdict.NEW
    seq = 65000
    for k in range(3000):
        seq = (seq + 1) & 0xFFFF
        assert order.take(seq) is Verdict.NEW and order.take(seq) is Verdict.REPEAT
        for back in range(1, min(1000, k + 1) + 1, 37):
            assert order.take((seq - back) & 0xFFFF) is Verdict.STALE
        assert order.newest == seq
    assert seq == (65000 + 3000) % 65536 and order.take(65535) is Verdict.STALE
    order.restart()
    assert order.take(0) is Verdict.NEW
