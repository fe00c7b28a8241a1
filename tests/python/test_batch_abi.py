"""cs_step_batch_d through the binding: a batch step equals N single steps bit for bit."""

from __future__ import annotations

import numpy as np

from crane_servo.controller.binding import LibraryController, load
from crane_servo.types.config import HoistZone, Status


def test_batch_step_equals_single_steps(gains) -> None:
    ffi, lib = load()
    configs = [gains.config, gains.config.replace(k_theta=0.0, enforce_passivity=False)] * 3
    batch = [LibraryController(c) for c in configs]
    single = [LibraryController(c) for c in configs]
    for c in batch + single:
        c.reset(0.05, 0.25)
        c.start_move(0.5, 0.05, HoistZone.ACCELERATING)
    n = len(configs)
    handles = ffi.new("cs_controller_d *[]", [c._handle for c in batch])
    y = np.zeros((n, 3))
    u = np.zeros((n, 2))
    status = ffi.new("int32_t[]", n)
    first = ffi.new("size_t *")
    rng = np.random.default_rng(5)
    moved = 0.0
    for k in range(400):
        y[:] = [0.05 + 1e-4 * k, 0.25 - 5e-5 * k, 0.0] + rng.normal(0, 1e-3, (n, 3))
        assert lib.cs_step_batch_d(handles, ffi.cast("double *", ffi.from_buffer(y)), n,
                                   ffi.cast("double *", ffi.from_buffer(u)), status,
                                   first) == Status.OK
        assert first[0] == n
        for i, c in enumerate(single):
            want, _ = c.step_voltages(*map(float, y[i]))
            assert want.tobytes() == u[i].tobytes()
            assert batch[i].signals() == c.signals()
        moved = max(moved, float(np.abs(u).max()))
    assert moved > 0.1  # the moves ran: the voltages compared are not all zero
