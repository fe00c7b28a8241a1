"""The plausibility rules of docs/algorithm.md, the same in the twin and the library: a huge
finite travel measurement faults on that sample (CS_FAULT_TRAVEL_POSITION), a reset or a target
outside the workspace is refused, and the state never holds inf."""

from __future__ import annotations

import numpy as np
import pytest

from crane_servo.controller.binding import LibraryController
from crane_servo.types.config import TRAVEL_LIMIT_M, Fault, Status
from crane_servo.controller.twin import TwinController
from crane_servo.errors import CraneServoError

BACKENDS = {
    "twin": TwinController,
    "double": lambda c: LibraryController(c, "double"),
    "float": lambda c: LibraryController(c, "float"),
}


@pytest.fixture(params=sorted(BACKENDS))
def controller(request, gains):
    ctl = BACKENDS[request.param](gains.config)
    ctl.reset(0.05, 0.25)
    return ctl


@pytest.mark.parametrize("y_x", [3.0e38, -3.0e38, 2 * TRAVEL_LIMIT_M])  # all finite in float
def test_a_huge_finite_travel_measurement_faults_on_that_sample(controller, y_x):
    controller.step(0.05, 0.25, 0.0)
    u, status = controller.step_voltages(y_x, 0.25, 0.0)
    assert status == Status.FAULT and np.array_equal(u, [0.0, 0.0])
    controller.reset(0.05, 0.25)
    u, signals = controller.step(y_x, 0.25, 0.0)
    assert np.array_equal(u, [0.0, 0.0])
    assert signals["faults"] & Fault.TRAVEL_POSITION
    assert not signals["faults"] & Fault.NONFINITE  # the right cause
    # nothing reached the state: after a reset good samples step again, all finite
    controller.reset(0.05, 0.25)
    u, status = controller.step_voltages(0.05, 0.25, 0.0)
    assert status == Status.OK and np.all(np.isfinite(u))


@pytest.mark.parametrize("x0, l0", [(0.05, 10.0), (0.05, 0.0), (2 * TRAVEL_LIMIT_M, 0.25)])
def test_a_reset_outside_the_workspace_is_refused(controller, x0, l0):
    with pytest.raises(CraneServoError, match="x0" if l0 == 0.25 else "l0"):
        controller.reset(x0, l0)


def test_a_target_beyond_the_travel_limit_is_refused(controller):
    with pytest.raises(CraneServoError, match="x_target"):
        controller.start_move(2 * TRAVEL_LIMIT_M, 0.25)
