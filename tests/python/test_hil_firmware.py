"""HIL with the host firmware (``crane_servo_fw --hil`` on a pty): the paper's four trips in
lockstep identical to the in-process float library, the same with 1 % of the frames
corrupted, and a cut link (the board's watchdog: 0 V within 1.5 samples, a one-line report).

The firmware is built in ``build/pytest-hil/fw-posix-float``; each test starts and stops its
own process (:func:`crane_servo.experiments.hil_launch.launch`).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from crane_servo.experiments.hil import run_hil
from crane_servo.experiments.hil_launch import LaunchInfo, launch
from crane_servo.experiments.paper import paper_scenarios
from crane_servo.links.serial.faults import CutPort, FaultRates, FaultyPort, frame_type
from crane_servo.links.serial.pacing import Lockstep
from crane_servo.links.serial.protocol import FAULT_LINK_WATCHDOG, MsgType
from crane_servo.model.trips import paper_trips
from crane_servo.target.image_gains import image_config, image_for
from crane_servo.target.tools import source_dir

IMAGE = "posix-float"


@pytest.fixture(scope="module")
def paper(gains):
    return next(s for s in paper_scenarios() if s.name == "swing_control")


@pytest.fixture(scope="module")
def build_root(require_tool, gains, paper):
    """The image of the paper's configuration, built (or found) once for the module."""
    require_tool("cmake")
    root = source_dir() / "build" / "pytest-hil"
    image_for(IMAGE, gains, paper.controller_config(gains), root)
    return root


def _run(gains, scenario, build_root, wrap=None, info=None, pacing=None):
    info = info if info is not None else LaunchInfo()
    image = image_for(IMAGE, gains, scenario.controller_config(gains), build_root)
    with launch(image, info=info) as port:
        return run_hil(gains, scenario, wrap(port) if wrap else port, pacing, target="host",
                       pids=[info.pid], config=image_config(image))


@pytest.fixture(scope="module")
def clean(gains, paper, build_root):
    info = LaunchInfo()
    result = _run(gains, paper, build_root, info=info)
    assert info.status == 0, info.log  # the firmware exits cleanly on the harness's hang-up
    return result


def test_lockstep_four_trips_identical_to_the_in_process_float_library(clean) -> None:
    assert clean.error is None
    assert len(clean.run.trace) == 5600
    assert clean.run.scalar == "float" and clean.board["board"] == "posix"
    assert clean.identical, "\n".join(clean.comparison.lines())
    assert clean.comparison.passed  # voltages, flags, phase, measurement, plant: all equal
    s, board = clean.stats, clean.stats.board
    assert s.crc_errors == 0 and s.resyncs == 0 and board is not None
    # a harness paused past the 5 ms timeout (a loaded machine) resends; the board answers
    # each repeat without stepping: one step per sample, one duplicate per retransmission
    assert board["steps"] == 5600 and board["duplicates"] == s.retransmits


def test_one_percent_corrupted_frames_still_complete_and_match(gains, paper, build_root,
                                                            clean) -> None:
    rates = FaultRates(flip=0.01, flip_bits=2)
    holder = {}

    def wrap(port):
        holder["port"] = FaultyPort(port, out=rates, inbound=rates, seed=21)
        return holder["port"]

    result = _run(gains, paper, build_root, wrap)
    assert result.error is None
    hits = holder["port"].counts()
    assert hits.get("out.flip", 0) > 20 and hits.get("in.flip", 0) > 20  # ~56 each at 1 %
    assert result.stats.retransmits > 0
    board = result.stats.board or {}
    assert board.get("crc_errors", 0) + board.get("cobs_errors", 0) + \
        board.get("malformed", 0) > 0  # the board saw the damaged measurements, and dropped them
    for col in ("u_x", "u_l", "x", "l", "theta"):
        np.testing.assert_array_equal(result.run.trace[col], clean.run.trace[col])
    assert result.identical


def _one_trip(gains, paper):
    return dataclasses.replace(paper, trips=tuple(paper_trips(gains.trajectories))[:1])


def _measurements(frame: bytes) -> bool:
    return frame_type(frame) == MsgType.MEASUREMENT


def test_cut_link_zero_volts_within_one_and_a_half_samples(gains, paper, build_root) -> None:
    ts = paper.controller_config(gains).ts
    holder = {}

    def wrap(port):  # measurements stop after the 300th; the link comes back after 50 ms
        holder["cut"] = CutPort(port, after_frames=300, direction="out", counts=_measurements,
                                duration=0.05)
        return holder["cut"]

    started = time.perf_counter()
    # the board's own watchdog, 1.5 Ts (lockstep's default is 1 s: lockstep has no deadline)
    result = _run(gains, _one_trip(gains, paper), build_root, wrap,
                  pacing=Lockstep(watchdog=None))
    assert time.perf_counter() - started < 10.0  # no hang (build done; a run is ~1 s)
    # the report: one line, naming the watchdog
    assert result.error is not None and "\n" not in result.error
    assert "link watchdog" in result.error
    trace = result.run.trace
    faults = trace["faults"].astype(int)
    tripped = np.flatnonzero(faults & FAULT_LINK_WATCHDOG)
    assert tripped.size == 1 and tripped[0] == len(trace) - 1
    first = int(tripped[0])
    # normally sample 300 (the retransmitted measurement after the cut); earlier only if the
    # harness itself paused > 1.5 Ts before the cut (a loaded machine)
    assert 250 <= first <= 300
    assert np.all(faults[:first] == 0) and abs(trace["u_x"][first - 1]) > 0
    # the first command after the trip: 0 V and the latched link fault, in frame and trace
    assert trace["u_x"][first] == 0.0 and trace["u_l"][first] == 0.0
    # the board's fault report came 1.5 Ts after the last measurement it got
    ctl = result.controller
    assert ctl is not None and ctl.fault_reports
    _, t_report, report = ctl.fault_reports[0]
    assert report.faults & FAULT_LINK_WATCHDOG
    delay = t_report - ctl.sent_times[first - 1]
    # the board trips 1.5 Ts after it got that measurement (sent ~0.3 ms before), the
    # report crosses the pty and the harness's 2 ms read slice: measured 15.5 to 15.8 ms;
    # + 5 ms for a loaded 2-core machine
    assert 1.5 * ts - 2e-3 < delay < 1.5 * ts + 5e-3, delay


def test_cut_for_good_ends_with_link_lost(gains, paper, build_root) -> None:
    def wrap(port):
        return CutPort(port, after_frames=200, counts=_measurements)

    started = time.perf_counter()
    result = _run(gains, _one_trip(gains, paper), build_root, wrap)
    assert time.perf_counter() - started < 10.0
    assert result.error is not None and "\n" not in result.error
    # the 200th measurement went out, its command came back to a cut cable
    assert "link lost at sample 199" in result.error
    assert len(result.run.trace) == 199


def test_real_time_with_one_percent_corrupted_frames_tracks_or_stops_safely(gains, paper,
                                                                           build_root) -> None:
    """Real time at Ts with 1 % of the frames corrupted both ways: a damaged measurement or
    command costs that sample (a retransmission if it still fits, else a deadline miss); the
    counts are reported, and the crane either tracks within the acceptance bound (2 mm,
    README) or the board's watchdog stopped it (0 V and the latched link fault)."""
    from crane_servo.links.serial.pacing import RealTime

    ts = paper.controller_config(gains).ts
    rates = FaultRates(flip=0.01, flip_bits=2)
    holder = {}

    def wrap(port):
        holder["port"] = FaultyPort(port, out=rates, inbound=rates, seed=5)
        return holder["port"]

    trip = _one_trip(gains, paper)
    result = _run(gains, trip, build_root, wrap, pacing=RealTime(ts))
    assert result.scheduling  # a real-time run reports its scheduling (SCHED_FIFO as root)
    hits = holder["port"].counts()
    s = result.stats
    # a round trip per sample (but the last, when the watchdog's fault report ended the run)
    assert len(result.run.trace) - 1 <= s.latency.as_dict()["n"] <= len(result.run.trace)
    if result.error is None:  # the whole trip ran: every damaged frame was resent in time
        assert len(result.run.trace) == 1400
        assert hits.get("out.flip", 0) > 3 and hits.get("in.flip", 0) > 3  # ~14 each at 1 %
        assert s.retransmits + s.deadline_misses > 0
        t = result.run.trips[0]
        assert t.max_tracking_error_x_mm <= 2.0 and t.max_tracking_error_l_mm <= 2.0, t
    else:  # stopped safely: the last command is 0 V with the link fault latched
        trace = result.run.trace
        assert "link watchdog" in result.error and "\n" not in result.error
        assert int(trace["faults"][-1]) & FAULT_LINK_WATCHDOG
        assert trace["u_x"][-1] == 0.0 and trace["u_l"][-1] == 0.0
        assert np.all(trace["faults"][:-1].astype(int) == 0)  # nothing before the trip
