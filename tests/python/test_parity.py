"""Parity: the C++ library and the Python twin, fed the same commands and measurements, agree on
every signal, over the four trips and the idle, fault, reset and external-reference paths
around them (crane_servo.experiments.parity.full_script)."""

from __future__ import annotations

import numpy as np
import pytest

from crane_servo.types.config import CorrectionMode, Fault, Flag, Phase, Status
from crane_servo.controller.twin import SIGNAL_NAMES
from crane_servo.design.fixed_formats import FIXED_VS_DOUBLE_BOUND_V
from crane_servo.experiments.parity import (INT_SIGNALS, full_script, replay, replay_signals,
                                            signal_differences)

#: Float vs twin on the voltages: measured 4.7e-3 V (README "Parity"; the reference model's
#: position rounding in float times k_pos), bound 2x that.
FLOAT_BOUND_V = 1e-2
#: Fixed point vs double on the voltages: the bound derived from the formats' LSBs and the
#: gains (design/fixed_formats.py; measured here 3.5e-4 V with the paper's correction,
#: 4.4e-4 V with the smooth one).
FIXED_BOUND_V = FIXED_VS_DOUBLE_BOUND_V

MODES = (CorrectionMode.PAPER, CorrectionMode.SMOOTH)


def _friction_sign_flips(a: dict, b: dict) -> np.ndarray:
    """Samples where two implementations chose a different Coulomb friction sign.

    A smooth reference velocity crosses the friction deadband gradually, so rounding can put
    one implementation's v_ref inside it and the other's outside on one sample (1.6 V of
    feedforward; docs/algorithm.md "The t_p correction"). The computed disturbance then differs
    by a friction level (>= 1.3e-3), far above its rounding (1e-9).
    """
    return (np.abs(a["fd_hat_x"] - b["fd_hat_x"]) > 1e-3) | \
        (np.abs(a["fd_hat_l"] - b["fd_hat_l"]) > 1e-3)


def _bounded_voltages(config, a: dict, b: dict) -> float:
    """Largest |du| outside friction-sign flips; at most 2 flips in smooth mode, none else."""
    flips = _friction_sign_flips(a, b)
    allowed = 2 if config.correction == CorrectionMode.SMOOTH else 0
    assert flips.sum() <= allowed, np.flatnonzero(flips)
    du = np.maximum(np.abs(a["u_x"] - b["u_x"]), np.abs(a["u_l"] - b["u_l"]))
    return float(du[~flips].max())


@pytest.fixture(scope="module", params=MODES, ids=lambda m: m.name.lower())
def script(request, gains, stream):
    config = gains.config.replace(correction=request.param)
    return config, full_script(config, stream)


@pytest.fixture(scope="module")
def twin_signals(script):
    config, events = script
    return replay_signals(config, events, "python")


def test_stream_covers_the_four_trips(stream, gains):
    n_trip = gains.config.n_final + gains.config.n_correction
    assert stream.y.shape == (4 * n_trip, 3) and len(stream.trips) == 4


def test_double_library_is_bit_identical_to_the_twin_on_every_signal(script, twin_signals):
    config, events = script
    lib = replay_signals(config, events, "library", "double")
    assert set(lib) == {"status", *SIGNAL_NAMES}
    diff = signal_differences(lib, twin_signals)
    print({k: v for k, v in diff.items() if v})
    assert all(v == 0.0 for v in diff.values()), {k: v for k, v in diff.items() if v}


def test_float_library_stays_within_its_bound_and_agrees_on_every_state(script, twin_signals):
    config, events = script
    lib = replay_signals(config, events, "library", "float")
    diff = signal_differences(lib, twin_signals)
    worst = _bounded_voltages(config, lib, twin_signals)
    print(f"float vs twin: max |du| = {worst:.3e} V")
    assert 0 < worst <= FLOAT_BOUND_V  # > 0: it really is single precision
    assert all(diff[name] == 0 for name in INT_SIGNALS)


def test_fixed_library_stays_within_its_bound(script):
    config, events = script
    fixed = replay_signals(config, events, "library", "fixed")
    double = replay_signals(config, events, "library", "double")
    diff = signal_differences(fixed, double)
    worst = _bounded_voltages(config, fixed, double)
    print(f"fixed vs double: max |du| = {worst:.3e} V")
    assert worst <= FIXED_BOUND_V
    # flags may differ by the fixed-point saturation bit; the rest of the state agrees
    assert all(diff[name] == 0 for name in ("status", "sample", "phase", "faults"))


def test_the_script_takes_every_path_the_contract_names(script, twin_signals):
    """What docs/algorithm.md says of each path, checked on the twin's side of the parity."""
    config, _ = script
    s = twin_signals
    n_trip = config.n_final + config.n_correction
    idle = s["phase"] == Phase.IDLE
    # the index counts while idle after a reset (0, 1, 2, ...) and after a finished move
    assert list(s["sample"][:25]) == list(range(25)) and idle[:25].all()
    after_trip = slice(25 + n_trip, 25 + n_trip + 7)
    assert list(s["sample"][after_trip]) == list(range(n_trip, n_trip + 7))
    assert (s["phase"][after_trip] == Phase.IDLE).all()
    # every fault kind, latched, 0 V, the index frozen, and the state flags kept
    faulted = s["status"] == Status.FAULT
    kinds = set(np.unique(s["faults"][faulted]))
    assert {Fault.NONFINITE, Fault.ROPE_LENGTH, Fault.SWING_ANGLE} <= kinds
    assert any(k & Fault.LATCHED for k in kinds)
    assert (s["u_x"][faulted] == 0).all() and (s["u_l"][faulted] == 0).all()
    nan_step = int(np.flatnonzero(np.isnan(s["y_l"]))[0])
    assert s["flags"][nan_step] == Flag.MOVING and s["phase"][nan_step] == Phase.MOTION
    assert s["sample"][nan_step + 1] == s["sample"][nan_step]   # a faulted step does not count
    rope = int(np.flatnonzero(s["y_l"] > config.rope_max)[0])
    assert s["phase"][rope] == Phase.CORRECTION
    assert s["flags"][rope] == Flag.MOVING | Flag.CORRECTION
    # resets in the middle: after each, a fresh index from 0
    starts = np.flatnonzero(s["sample"] == 0)
    assert len(starts) >= 8
    # the external segment: the samples used as given, damping where they said, the index
    # counting on from the idle one; the move after it starts from where it left the reference
    config, events = script
    stepping = [e for e in events if e.kind in ("step", "reference")]
    ext = [i for i, e in enumerate(stepping) if e.kind == "reference"]
    refs = [stepping[i].reference for i in ext]
    assert np.array_equal(s["x_rm"][ext], [r.x_rm for r in refs])
    assert np.array_equal(s["a_xr"][ext], [r.a_xr for r in refs])
    damped = (s["flags"][ext] & Flag.SWING_DAMPING) > 0
    assert list(damped) == [bool(r.swing_damping) for r in refs] and 0 < damped.sum() < len(ext)
    assert np.all(np.diff(s["sample"][ext]) == 1)
    first_move_step = ext[-1] + 1
    assert s["sample"][first_move_step] == 0 and s["phase"][first_move_step] == Phase.MOTION
    last = refs[-1]
    assert s["x_rm"][first_move_step] == pytest.approx(
        last.x_rm + config.ts * last.v_xrm, abs=1e-12)

def test_replay_of_the_recorded_stream_matches_the_twin(gains, stream):
    twin = replay(gains.config, stream, "python")
    lib = replay(gains.config, stream, "library", "double")
    assert np.array_equal(lib, twin)
