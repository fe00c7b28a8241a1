"""The C library from Python: cffi (the binding) and plain ctypes (a smoke test)."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from crane_servo.controller.binding import LibraryController, header_path, library_path, version
from crane_servo.types.config import CorrectionMode, Fault, HoistZone, Status
from crane_servo.errors import LibraryError


def test_ctypes_can_load_the_library_and_call_it():
    lib = ctypes.CDLL(str(library_path()))
    lib.cs_version.restype = ctypes.c_char_p
    lib.cs_status_name.restype = ctypes.c_char_p
    lib.cs_storage_size_d.restype = ctypes.c_size_t
    lib.cs_validate_d.argtypes = [ctypes.c_void_p]
    assert lib.cs_version().decode() == version()
    assert lib.cs_status_name(Status.ERR_CONFIG) == b"CS_ERR_CONFIG"
    assert lib.cs_storage_size_d() > 0
    assert lib.cs_validate_d(None) == Status.ERR_NULL


def test_header_is_shipped_with_the_library():
    assert header_path().read_text().count("cffi:begin") == 1


@pytest.mark.parametrize("scalar", ["double", "float"])
def test_bad_configuration_is_refused_with_status_and_message(gains, scalar):
    bad = gains.config.replace(ts=-0.01)
    with pytest.raises(LibraryError) as err:
        LibraryController(bad, scalar)
    assert err.value.name == "CS_ERR_CONFIG"
    assert err.value.message.startswith("ts "), err.value.message  # the message names the field


def test_busy_and_bad_move_are_refused(gains):
    ctl = LibraryController(gains.config)
    ctl.reset(0.05, 0.25)
    with pytest.raises(LibraryError, match="CS_ERR_MOVE"):
        ctl.start_move(0.5, 10.0)
    ctl.start_move(0.5, 0.05, HoistZone.ACCELERATING)
    with pytest.raises(LibraryError, match="CS_ERR_BUSY"):
        ctl.start_move(0.05, 0.25)


@pytest.mark.parametrize("y", [(math.nan, 0.25, 0.0), (0.05, 0.0, 0.0),
                               (0.05, 0.25, math.pi / 2)])
def test_fault_commands_zero_volts_and_latches(gains, y):
    ctl = LibraryController(gains.config)
    ctl.reset(0.05, 0.25)
    u, sig = ctl.step(*y)
    assert ctl.last_status == Status.FAULT and np.all(u == 0) and sig["faults"]
    u, sig = ctl.step(0.05, 0.25, 0.0)
    assert ctl.faulted and np.all(u == 0) and sig["faults"] & Fault.LATCHED
    ctl.reset(0.05, 0.25)
    ctl.step(0.05, 0.25, 0.0)
    assert ctl.last_status == Status.OK


def _config(gains, scalar):
    """The design's configuration; the fixed-point build runs the paper's t_p correction."""
    if scalar == "fixed":
        return gains.config.replace(correction=CorrectionMode.PAPER)
    return gains.config


@pytest.mark.parametrize("scalar", ["double", "float", "fixed"])
def test_signals_are_exactly_the_trace_columns(gains, scalar):
    from crane_servo.experiments.trace import SIGNAL_COLUMNS

    ctl = LibraryController(_config(gains, scalar), scalar)
    ctl.reset(0.05, 0.25)
    _, sig = ctl.step(0.05, 0.25, 0.0)
    assert sorted(sig) == sorted(SIGNAL_COLUMNS)
    # At rest, the hoist holds the load: u_l balances gravity through the computed disturbance
    # (c_l m g / K_l with the paper's m = 0.8 kg, g = 9.81, K_l = 14e-4; rel 1e-9 in double,
    # float's 6e-8 and the fixed formats' LSBs (1e-5 V) above that)
    rel = {"double": 1e-9, "float": 1e-6, "fixed": 1e-4}[scalar]
    assert sig["u_l"] == pytest.approx(-gains.config.hoist.c * 0.8 * 9.81 / 14e-4, rel=rel)


@pytest.mark.parametrize("scalar", ["double", "float", "fixed"])
def test_fast_step_gives_the_full_steps_voltages_and_status(gains, scalar):
    """step_voltages is step without the signals: the same voltages, bit for bit, on a move
    (travel and hoist under way), and the same fault status."""
    config = _config(gains, scalar)
    full, fast = LibraryController(config, scalar), LibraryController(config, scalar)
    rng = np.random.default_rng(11)
    for ctl in (full, fast):
        ctl.reset(0.05, 0.25)
        ctl.start_move(0.5, 0.05, HoistZone.ACCELERATING)
    moved = 0.0
    for k in range(300):
        y = (0.05 + 2e-4 * k + 1e-5 * rng.standard_normal(), 0.25 - 5e-5 * k,
             0.002 * math.sin(k / 20))
        u_full, sig = full.step(*y)
        u_fast, status = fast.step_voltages(*y)
        assert np.array_equal(u_full, u_fast) and status == full.last_status == Status.OK
        assert [sig["u_x"], sig["u_l"]] == u_full.tolist()
        moved = max(moved, abs(u_full[0]))
    assert moved > 1.0  # the controller really drives the trolley (volts, not idle zeros)
    u_full, _ = full.step(math.nan, 0.25, 0.0)
    u_fast, status = fast.step_voltages(math.nan, 0.25, 0.0)
    assert status == Status.FAULT == full.last_status and fast.faulted
    assert np.all(u_fast == 0.0) and np.all(u_full == 0.0)
