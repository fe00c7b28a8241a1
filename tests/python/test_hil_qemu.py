"""HIL with the Cortex-M images under QEMU (``-icount shift=0``, the UART on a TCP socket on
127.0.0.1): lockstep, the first of the paper's trips (1400 samples; QEMU's UART makes a
sample take ~5 ms of wall time, so the four trips are `crane-servo hil --firmware ...`'s),
identical to the in-process library of the same scalar: the M4F float image to ``cs_*_f``,
the M3 fixed-point image to ``cs_*_q``; and a cut link on the M4F image (0 V and the
latched link fault in the first command after the board's watchdog).
"""

from __future__ import annotations

import dataclasses

import pytest

from crane_servo.experiments.hil import TARGETS, run_hil
from crane_servo.experiments.hil_launch import LaunchInfo, launch
from crane_servo.experiments.paper import paper_scenarios
from crane_servo.links.serial.pacing import Lockstep
from crane_servo.model.trips import paper_trips
from crane_servo.target.image_gains import image_config, image_for
from crane_servo.target.tools import source_dir


@pytest.mark.parametrize("target", ["mps2-an386", "mps2-an385"])
def test_qemu_image_lockstep_identical_to_the_same_scalar_in_process(gains, require_tool,
                                                                   target) -> None:
    require_tool("qemu-system-arm")
    root = source_dir() / "build" / "pytest-hil"
    paper = next(s for s in paper_scenarios() if s.name == "swing_control")
    scenario = dataclasses.replace(paper, trips=tuple(paper_trips(gains.trajectories))[:1])
    image = image_for(str(TARGETS[target].image), gains, scenario.controller_config(gains), root)
    info = LaunchInfo()
    with launch(image, info=info) as port:
        # 200 ms before a retransmission: QEMU's round trip is ms (kick: see SerialController)
        result = run_hil(gains, scenario, port, Lockstep(0.2, 20), target=target, kick=5e-4,
                         config=image_config(image))
    assert result.error is None, info.log
    assert result.run.scalar == TARGETS[target].scalar
    assert len(result.run.trace) == 1400
    assert result.identical, "\n".join(result.comparison.lines())
    assert result.comparison.passed
    assert result.stats.crc_errors == 0 and result.stats.resyncs == 0


def test_qemu_cut_link_zero_volts_and_the_link_fault(gains, require_tool) -> None:
    import numpy as np

    from crane_servo.links.serial.faults import CutPort, frame_type
    from crane_servo.links.serial.protocol import FAULT_LINK_WATCHDOG, MsgType

    require_tool("qemu-system-arm")
    root = source_dir() / "build" / "pytest-hil"
    paper = next(s for s in paper_scenarios() if s.name == "swing_control")
    scenario = dataclasses.replace(paper, trips=tuple(paper_trips(gains.trajectories))[:1])
    image = image_for("an386-float", gains, scenario.controller_config(gains), root)
    with launch(image) as port:
        # measurements stop after the 300th for 0.8 s of wall time; the board's watchdog,
        # 1.5 Ts of its own (virtual, -icount) clock, trips meanwhile. 0.3 s was too short
        # once in a few runs (the watchdog never tripped: QEMU's virtual clock had not
        # reached 15 ms); 10 retransmissions 0.2 s apart outlast the cut, so the harness sees
        # the board's fault, not a lost link
        cut = CutPort(port, after_frames=300, direction="out", duration=0.8,
                      counts=lambda f: frame_type(f) == MsgType.MEASUREMENT)
        result = run_hil(gains, scenario, cut, Lockstep(0.2, 10, watchdog=None),
                         target="mps2-an386", kick=5e-4)
    assert result.error is not None and "link watchdog" in result.error
    assert "\n" not in result.error
    trace = result.run.trace
    assert len(trace) == 301 and np.all(trace["faults"][:300] == 0)
    assert trace["u_x"][300] == 0.0 and trace["u_l"][300] == 0.0
    assert int(trace["faults"][300]) & FAULT_LINK_WATCHDOG
    ctl = result.controller
    assert ctl is not None and ctl.fault_reports
    report = ctl.fault_reports[0][2]
    assert report.watchdog_trips == 1 and report.steps == 300  # no step after the trip
