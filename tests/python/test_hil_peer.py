"""The HIL harness against the in-process Python board (no firmware): the loop, the
retransmissions over a damaged link, a cut link, the hello's checks.

One trip (1400 samples) per run keeps each test to a second or two.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from crane_servo.errors import ConfigError, TransportError
from crane_servo.experiments.hil import run_hil
from crane_servo.experiments.paper import paper_scenarios
from crane_servo.links.serial.faults import CutPort, FaultRates, FaultyPort
from crane_servo.links.serial.peer import PeerPort
from crane_servo.links.serial.session import SerialController
from crane_servo.links.serial.transport import FrameStream
from crane_servo.model.trips import paper_trips


@pytest.fixture(scope="module")
def scenario(gains):
    paper = next(s for s in paper_scenarios() if s.name == "swing_control")
    return dataclasses.replace(paper, trips=tuple(paper_trips(gains.trajectories))[:1])


def _peer(gains, scenario, scalar="float"):
    return PeerPort(scenario.controller_config(gains), scalar, gains.crane.resolution)


@pytest.fixture(scope="module")
def clean(gains, scenario):
    return run_hil(gains, scenario, _peer(gains, scenario), target="python")


def test_clean_run_is_the_in_process_run_and_meets_the_paper(clean) -> None:
    assert clean.error is None and len(clean.run.trace) == 1400
    assert clean.identical and clean.comparison.passed
    trip = clean.run.trips[0]
    # README "What make demo shows" bounds, asserted for the in-process runs too
    assert trip.final_error_x_mm <= 0.2 and trip.final_error_l_mm <= 0.1
    assert trip.max_tracking_error_x_mm <= 2 and trip.max_tracking_error_l_mm <= 2
    assert max(trip.max_abs_voltage_x_v, trip.max_abs_voltage_l_v) <= 24
    s = clean.stats
    assert s.retransmits == 0 and s.crc_errors == 0 and s.seq_gaps == 0
    # one measurement and one command per sample, plus hello, reset, move, telemetry and
    # the stop frame (a reset, acknowledged)
    assert s.frames_sent == 1400 + 5 and s.frames_received == 1400 + 5
    assert s.bytes_sent == 1400 * 22 + 10 + 26 + 22 + 10 + 26  # docs/serial_protocol.md sizes
    assert clean.stop == "confirmed" and clean.ended == "completed"
    assert s.repeated_replies == s.out_of_order == s.stale_answers == 0


@pytest.mark.parametrize("scalar", ["fixed"])
def test_fixed_point_board_is_the_in_process_fixed_run(gains, scenario, scalar) -> None:
    result = run_hil(gains, scenario, _peer(gains, scenario, scalar), target="python")
    assert result.run.scalar == "fixed" and result.identical


def test_one_percent_corrupted_frames_lockstep_matches_the_clean_run(gains, scenario,
                                                                   clean) -> None:
    rates = FaultRates(flip=0.01, flip_bits=3, drop=0.003, duplicate=0.003, truncate=0.003)
    port = FaultyPort(_peer(gains, scenario), out=rates, inbound=rates, seed=8)
    result = run_hil(gains, scenario, port, target="python")
    assert result.error is None
    hits = port.counts()
    assert hits.get("out.flip", 0) + hits.get("in.flip", 0) > 10  # ~28 at 1 % of 2800
    s = result.stats
    assert s.retransmits > 0 and s.crc_errors + s.cobs_errors + s.malformed > 0
    for col in ("u_x", "u_l", "x", "l", "theta"):
        np.testing.assert_array_equal(result.run.trace[col], clean.run.trace[col])
    # a retransmitted measurement is answered, not stepped again: one step per sample
    assert port.port.steps == 1400


def test_cut_link_ends_the_run_with_one_line(gains, scenario) -> None:
    port = CutPort(_peer(gains, scenario), after_frames=300)
    started = time.perf_counter()
    result = run_hil(gains, scenario, port, target="python")
    elapsed = time.perf_counter() - started
    assert result.error is not None and "\n" not in result.error
    assert "link lost at sample" in result.error
    assert len(result.run.trace) < 300
    # 21 tries of 5 ms, plus the in-process reference run (~0.3 s): no hang
    assert elapsed < 5.0


def test_hello_refuses_another_configuration(gains, scenario) -> None:
    other = scenario.controller_config(gains).replace(k_theta=0.0, enforce_passivity=False)
    board = PeerPort(other, "float", gains.crane.resolution)
    with pytest.raises(ConfigError, match="another configuration"):
        SerialController(FrameStream(board), _plant_encoders(gains),
                         expect_config=scenario.controller_config(gains))


def test_no_board_is_a_transport_error_in_bounded_time(gains) -> None:
    class Silent:
        timeout = 0.001
        in_waiting = 0

        def read(self, size: int = 1) -> bytes:
            time.sleep(self.timeout)
            return b""

        def write(self, data: bytes) -> int:
            return len(data)

        def flush(self) -> None:
            pass

        def close(self) -> None:
            pass

    started = time.perf_counter()
    with pytest.raises(TransportError, match="no answer to hello"):
        SerialController(FrameStream(Silent()), _plant_encoders(gains), hello_timeout=0.3)
    assert time.perf_counter() - started < 1.0


def _plant_encoders(gains):
    from crane_servo.sim.encoders import Encoders
    return Encoders(gains.crane.resolution)


def test_hil_command_writes_the_paper_outputs_and_the_link(tmp_path, capsys) -> None:
    import json

    from crane_servo.cli import main
    from crane_servo.experiments.trace import TRACE_COLUMNS, Trace

    assert main(["hil", "--firmware", "python", "--trips", "1", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "max |du| vs in-process library float: 0 V (identical)" in printed
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["swing_control"]["trips"][0]["trip"] == 1  # the paper's keys
    hil = summary["hil"]
    assert hil["comparison"]["identical_u"] is True and hil["samples"] == 1400
    assert hil["link"]["frames_received"] == 1405 and hil["link"]["crc_errors"] == 0
    assert hil["ended"] == "completed" and hil["stop"] == "confirmed" and hil["error"] is None
    assert hil["link"]["latency"]["n"] == 1400
    trace = Trace.load(tmp_path / "trace_swing_control.csv")
    assert trace.columns == TRACE_COLUMNS and len(trace) == 1400
    assert (tmp_path / "comparison.txt").read_text().rstrip().endswith("rows)")


def test_replayed_and_reordered_frames_never_step_the_python_board(gains, scenario,
                                                                   clean) -> None:
    """The Python board follows the firmware's rule (docs/serial_protocol.md, "Sequence
    numbers"): 100 old measurements replayed and 5 % of the frames duplicated or reordered
    both ways: one step per sample, the clean run's voltages, every extra frame counted."""
    from crane_servo.links.serial.faults import ReplayPort, frame_type
    from crane_servo.links.serial.protocol import MsgType

    rates = FaultRates(duplicate=0.05, reorder=0.05)
    board = _peer(gains, scenario)
    replay = ReplayPort(board, start=600, count=100, lag=300,
                        counts=lambda f: frame_type(f) == MsgType.MEASUREMENT)
    port = FaultyPort(replay, out=rates, inbound=rates, seed=24)
    result = run_hil(gains, scenario, port, target="python")
    assert result.error is None and board.steps == 1400
    for col in ("u_x", "u_l", "x", "l", "theta", "faults"):
        np.testing.assert_array_equal(result.run.trace[col], clean.run.trace[col])
    hits, s = port.counts(), result.summary()["link"]
    assert board.stale >= 100 and s["stale_answers"] >= 100  # the replays, and late copies
    assert board.duplicates >= 1 and s["repeated_replies"] >= hits["in.duplicate"]
    assert s["board"]["duplicates"] == board.duplicates + board.stale


def test_a_replay_from_an_earlier_session_fails_the_run_on_the_python_board(gains,
                                                                           scenario) -> None:
    """Frames of an earlier run, numbered ahead of this one, reach the controller: the run
    fails with one line."""
    from crane_servo.links.serial.faults import ReplayPort, frame_type
    from crane_servo.links.serial.protocol import MsgType

    def meas(f: bytes) -> bool:
        return frame_type(f) == MsgType.MEASUREMENT

    first = ReplayPort(_peer(gains, scenario), start=1, count=0, counts=meas)
    assert run_hil(gains, scenario, first, target="python").error is None
    board = _peer(gains, scenario)
    port = ReplayPort(board, start=200, count=100, frames=first.recorded[700:800], counts=meas)
    result = run_hil(gains, scenario, port, target="python")
    assert result.error is not None and "\n" not in result.error
    assert "did not send" in result.error or "stale" in result.error, result.error
    assert result.ended == "error" and result.stop == "confirmed"


def test_python_board_steps_through_the_sequence_wrap(gains, scenario) -> None:
    """Numbers 65533 .. 2 (through 65535 -> 0, a long real-time run's wrap) each step once;
    the repeat of the newest is answered again, one from before the wrap as stale."""
    from crane_servo.links.serial.protocol import (STATUS_STALE, Ack, Command, FrameReader,
                                                   HelloRequest, Measurement, Reset, StartMove,
                                                   encode_frame)

    board = _peer(gains, scenario)
    reader = FrameReader()

    def ask(message, seq: int):
        board.write(encode_frame(message, seq & 0xFFFF))
        return [f.message for f in reader.feed(board.read(1 << 16))]

    ask(HelloRequest(), 65530)
    assert ask(Reset(0.05, 0.25), 65531) == [Ack(0x02, 0, 65531, 0)]
    assert ask(StartMove(0.5, 0.05, 0), 65532)[0].status == 0
    answers = [ask(Measurement((0, 0, 0)), seq)[0] for seq in range(65533, 65539)]
    assert [a.echo_seq for a in answers] == [65533, 65534, 65535, 0, 1, 2]
    assert all(isinstance(a, Command) and a.status == 0 for a in answers)
    assert board.steps == 6
    assert ask(Measurement((0, 0, 0)), 2) == [answers[-1]]  # the newest again: same answer
    stale = ask(Measurement((9, 9, 9)), 65535)[0]  # from before the wrap
    assert stale.status == STATUS_STALE and stale.echo_seq == 65535 and stale.u == (0.0, 0.0)
    assert ask(Reset(0.0, 0.0), 65534)[0].status == STATUS_STALE  # not executed either
    assert board.steps == 6 and board.duplicates == 1 and board.stale == 1
