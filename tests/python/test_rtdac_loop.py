"""The PC loop against the simulated RT-DAC board: the paper's run over UDP, faults, safe stop."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from crane_servo.design.gains import design
from crane_servo.experiments.acceptance import PAPER_CRITERIA, check_trips, passed
from crane_servo.experiments.compare import compare_traces
from crane_servo.experiments.paper import paper_scenarios, run_scenario
from crane_servo.experiments.trace import TRACE_COLUMNS
from crane_servo.links.rtdac.backends import MemoryBackend, UdpBackend
from crane_servo.experiments.rtdac_run import run_rtdac
from crane_servo.links.rtdac.profile import default_profile
from crane_servo.links.rtdac.sim_board import BoardFaults, UdpBoardServer, paper_board
from crane_servo.sim.options import PlantOptions
from crane_servo.sim.plant import STATE_NAMES

GAINS = design()
PROFILE = default_profile()
SCENARIO = paper_scenarios()[0]  # swing control, the paper's t_p correction
Q = 24.0 / 4095  # volts per PWM step: 12 bits, 24 V full scale (the profile)
#: The columns both runs have by construction: the controller's signals and the measurement
#: (the RT-DAC trace's plant columns are the PC's knowledge: measured positions, NaN speeds).
SIGNALS = tuple(c for c in TRACE_COLUMNS if c not in STATE_NAMES)


@pytest.fixture(scope="module")
def udp_run():
    board = paper_board(PROFILE, record=True)
    with UdpBoardServer(board) as server:
        result = run_rtdac(GAINS, SCENARIO, UdpBackend(port=server.port, timeout=0.2), PROFILE)
    return result, board


def _applied(result) -> np.ndarray:
    """The voltages the widths and direction bits of the trace apply (the board's view)."""
    t = result.run.trace
    out = np.empty((len(t), 2))
    for i, (wx, wl, dio) in enumerate(zip(t["pwm_x"], t["pwm_l"], t["dio_out"])):
        mx, ml = PROFILE.motors["x"], PROFILE.motors["l"]
        out[i] = (mx.decode(int(wx), bool(int(dio) >> mx.direction_bit & 1)),
                  ml.decode(int(wl), bool(int(dio) >> ml.direction_bit & 1)))
    return out


def test_four_trips_over_udp_identical_to_paper_with_the_boards_pwm_step(udp_run):
    result, board = udp_run
    assert result.completed and len(result.run.trace) == 5600
    # `crane-servo paper`'s run with the plant quantising as the board does (pwm_step = q):
    # the only thing the board changes is the 12-bit quantisation, so nothing may differ
    exact = run_scenario(GAINS, dataclasses.replace(
        SCENARIO, plant_options=PlantOptions(pwm_step=Q)))
    c = compare_traces(exact.trace, result.run.trace, columns=SIGNALS)
    assert c.passed and c.same_length, "\n".join(c.lines())
    assert board.last_write.all_pwm_zero and result.last_command.all_pwm_zero
    assert passed(check_trips(result.run.trips)) and passed(check_trips(exact.trips))
    # raw counters: the hoist moves l down from home, so its counter wraps below zero
    assert result.run.trace["count_l"].max() > 2 ** 31


def test_difference_to_the_unquantised_paper_run_is_the_quantisation_bound(udp_run):
    result, _ = udp_run
    u = np.column_stack([result.run.trace["u_x"], result.run.trace["u_l"]])
    # what the board applied differs from the command by at most half a step, q / 2
    assert np.abs(_applied(result) - np.clip(u, -24, 24)).max() <= Q / 2 * (1 + 1e-12)
    paper = run_scenario(GAINS, SCENARIO)
    assert passed(check_trips(paper.trips))  # both runs meet the paper's numbers
    # Without swing control the reference model does not see the measurements, so the two
    # runs share it (with swing control, k_theta * dtheta of a theta count that flips is
    # integrated into the reference: a difference of the reference, not of the servo).
    # Bound on the measured positions: the two loops differ by the linear closed loop
    # (plant, predictor observer, -K) driven by the input difference d, |d| <= q/2, and by
    # the encoders' rounding difference n, |n| <= 1 count:
    #   |dy| <= ||h_d||_1 q/2 + (||h_n||_1 + 1) count
    # (h_d, h_n the impulse responses from d and n to the position; friction is outside
    # this linear reading -- the run shows it does not break it).
    plain = paper_scenarios()[1]
    board = run_rtdac(GAINS, plain, MemoryBackend(paper_board(PROFILE).handle), PROFILE)
    ref = run_scenario(GAINS, plain)
    no_swing = [c for c in PAPER_CRITERIA if c.name != "swing"]
    assert board.completed and passed(check_trips(board.run.trips, no_swing))
    assert passed(check_trips(ref.trips, no_swing))
    assert np.array_equal(board.run.trace["x_rm"], ref.trace["x_rm"])
    for axis, gains, col, res in (("x", GAINS.travel, "y_x", PROFILE.resolution()[0]),
                                  ("l", GAINS.hoist, "y_l", PROFILE.resolution()[1])):
        h_d, h_n = _l1_gains(gains)
        bound = h_d * Q / 2 + (h_n + 1) * res
        dy = np.abs(board.run.trace[col] - ref.trace[col]).max()
        assert dy <= bound, (axis, dy, bound)
        assert bound <= 3 * res, (axis, bound)  # a few counts: not a loose bound


def _l1_gains(ax) -> tuple[float, float]:
    A, B, C = ax.A, ax.B.reshape(2, 1), ax.C.reshape(1, 2)
    K, L = ax.K.reshape(1, 2), ax.L.reshape(2, 1)
    M = np.block([[A, -B @ K], [L @ C, A - B @ K - L @ C]])
    out = np.hstack([C, np.zeros((1, 2))])
    sums = []
    for z in (np.vstack([B, np.zeros((2, 1))]), np.vstack([np.zeros((2, 1)), L])):
        s = 0.0
        for _ in range(3000):  # poles <= 0.88: 0.88^3000 is nothing
            s += abs((out @ z).item())
            z = M @ z
        sums.append(s)
    return sums[0], sums[1]


def _short(board, n=120, **kw):
    backend = MemoryBackend(board.handle)
    return run_rtdac(GAINS, SCENARIO, backend, PROFILE, max_samples=n, **kw)


def test_dropped_replies_are_asked_again_and_change_nothing():
    clean = _short(paper_board(PROFILE))
    board = paper_board(PROFILE, faults=BoardFaults(drop=frozenset({3, 4, 60})), record=True)
    with UdpBoardServer(board) as server:
        backend = UdpBackend(port=server.port, timeout=0.02, retries=3)
        result = run_rtdac(GAINS, SCENARIO, backend, PROFILE, max_samples=120)
    assert result.completed and result.link["retries"] == 3
    c = compare_traces(clean.run.trace, result.run.trace, columns=SIGNALS)
    assert c.passed, "\n".join(c.lines())
    assert board.last_write.all_pwm_zero


def test_limit_switch_stops_the_run_with_pwm_zero():
    bit = PROFILE.switches[0].bit
    board = paper_board(PROFILE, faults=BoardFaults(switch_bit=bit, switch_from=40), record=True)
    result = _short(board, 200)
    assert result.stopped and "x_limit" in result.stopped
    assert len(result.run.trace) == 40  # the sample that saw it was not driven
    assert board.last_write.all_pwm_zero and result.stop_error is None


def test_stuck_encoder_trips_the_tracking_guard_with_pwm_zero():
    ch = PROFILE.encoders["x"].channel
    board = paper_board(PROFILE, faults=BoardFaults(stuck_channel=ch, stuck_from=30),
                        record=True)
    result = _short(board, 1400, max_tracking_error=0.002)
    assert result.stopped and "tracking error" in result.stopped
    assert 30 < len(result.run.trace) < 1400
    assert board.last_write.all_pwm_zero


def test_an_exception_mid_run_still_writes_pwm_zero():
    board = paper_board(PROFILE, record=True)
    calls = {"n": 0}

    def handle(datagram):
        calls["n"] += 1
        if calls["n"] == 61:
            raise RuntimeError("boom")
        return board.handle(datagram)

    with pytest.raises(RuntimeError, match="boom"):
        run_rtdac(GAINS, SCENARIO, MemoryBackend(handle), PROFILE, max_samples=200)
    assert board.samples > 10 and board.last_write.all_pwm_zero


def test_late_replies_in_real_time_stop_the_run_with_pwm_zero():
    board = paper_board(PROFILE, realtime=True, record=True,
                        faults=BoardFaults(late_from=20, late_count=5, late_s=0.025))
    with UdpBoardServer(board) as server:
        result = run_rtdac(GAINS, SCENARIO, UdpBackend(port=server.port, timeout=0.05),
                           PROFILE, realtime=True, max_samples=150)
    assert result.stopped and "late samples in a row" in result.stopped
    assert result.timing.late >= PROFILE.max_late_in_row
    assert board.last_write.all_pwm_zero


def test_real_time_run_ends_safely():
    board = paper_board(PROFILE, realtime=True, record=True)
    with UdpBoardServer(board) as server:
        result = run_rtdac(GAINS, SCENARIO, UdpBackend(port=server.port, timeout=0.005),
                           PROFILE, realtime=True, max_samples=100)
    # a loaded test machine may stall the board thread or this one: the run must end
    # safely either way (the timing figures are `crane-servo rtdac --bench`'s)
    assert result.completed or any(w in (result.stopped or "") for w in ("late", "link"))
    assert board.last_write.all_pwm_zero and result.stop_error is None
    periods = result.run.trace["period_s"][1:]
    assert abs(np.median(periods) - 0.01) < 1e-3  # paced at Ts


def test_sigint_mid_run_leaves_pwm_zero(tmp_path: Path, default_dispositions):
    board = paper_board(PROFILE, record=True)
    # the board itself sends the Ctrl-C, as it applies write 300 and before it answers: the
    # run is interrupted at that write however fast it goes (lockstep, ~5 s in all)
    child: list[subprocess.Popen] = []
    handle = board.handle

    def handle_and_interrupt(data: bytes) -> bytes | None:
        reply = handle(data)
        if board.samples == 300 and child:
            child.pop().send_signal(signal.SIGINT)
        return reply

    board.handle = handle_and_interrupt  # type: ignore[method-assign]
    env = dict(os.environ)  # the same crane_servo as this process imports
    with UdpBoardServer(board) as server:
        with default_dispositions():  # the child gets a terminal's Ctrl-C
            proc = subprocess.Popen(
                [sys.executable, "-m", "crane_servo", "rtdac", "--backend", "udp", "--port",
                 str(server.port), "--out", str(tmp_path / "out")], env=env,
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        child.append(proc)
        try:
            out, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=10)
    assert not child, "the run ended before its 300th write"
    assert proc.returncode == 1, (out, err)
    assert "interrupted" in out
    assert 300 <= board.samples < 5600  # stopped mid-run
    assert board.last_write.all_pwm_zero
    assert (tmp_path / "out" / "summary.json").is_file()


def test_command_writes_the_papers_outputs_plus_the_boards(tmp_path: Path, capsys):
    import json

    from crane_servo.cli import main
    from crane_servo.experiments.trace import Trace

    assert main(["rtdac", "--backend", "sim", "--max-samples", "60",
                 "--out", str(tmp_path / "o")]) == 0  # the samples asked for: complete
    out = capsys.readouterr().out
    assert "motors stopped" in out
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["rtdac"]["samples"] == 60 and summary["rtdac"]["last_frame_safe"] is True
    assert "swing_control" in summary and summary["backend"].startswith("library via rtdac")
    trace = Trace.load(tmp_path / "o" / "trace_swing_control.csv")
    assert set(TRACE_COLUMNS) < set(trace.columns) and "count_theta" in trace.columns


def test_command_refusals_are_one_line(tmp_path: Path, capsys):
    from crane_servo.cli import main

    assert main(["rtdac", "--backend", "udp", "--out", str(tmp_path / "o")]) == 2
    assert "needs --port" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text(PROFILE.source and Path(PROFILE.source).read_text().replace(
        "channel = 2", "channel = 0", 1))
    assert main(["rtdac", "--profile", str(bad), "--backend", "sim", "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.toml: encoders.l.channel" in err
    assert not (tmp_path / "o").exists()


def test_a_board_that_is_not_the_profiles_is_refused_before_any_write():
    from crane_servo.errors import ConfigError

    expect = dataclasses.replace(PROFILE, application="XYZ")
    board = paper_board(PROFILE, record=True)
    with pytest.raises(ConfigError, match="application 'CRANE ', the profile expects 'XYZ'"):
        run_rtdac(GAINS, SCENARIO, MemoryBackend(board.handle), expect, max_samples=5)
    newer = dataclasses.replace(PROFILE, logic_version=0x0104)
    with pytest.raises(ConfigError, match="logic version 0x0103, the profile expects 0x0104"):
        run_rtdac(GAINS, SCENARIO, MemoryBackend(board.handle), newer, max_samples=5)
    assert board.writes == [] and board.samples == 0
