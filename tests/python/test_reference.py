"""Tests of the pure-Python twin of the controller (crane_servo.controller.twin).

They check the twin against the paper (eqs 11-20, 28, 32, Steps 1-4, Table III) and the
contract docs/algorithm.md, not against the C++ library. The LSPB planner's tests are in
controller/twin/test_lspb.py.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np
import pytest
from scipy.signal import place_poles

from crane_servo.types.config import (AxisConfig, ControllerConfig, CorrectionMode, Fault,
                                      Flag, HoistZone, Phase, Status)
from crane_servo.errors import ConfigError, CraneServoError
from crane_servo.controller.twin import SIGNAL_NAMES, TwinController
from crane_servo.types.config_rules import validate_config

TS = 0.01
X0, L0 = 0.05, 0.25          # Table III start
X1, L1 = 0.50, 0.05          # Table III end


# ------------------------------------------------------------------------------------------
# The paper's configuration, built locally (independent of crane_servo.design.gains)
# ------------------------------------------------------------------------------------------

def _axis_config(J: float, B: float, K: float, r_g: float, R_p: float, alpha1: float,
                 alpha2: float, poles: tuple[float, float], observer_poles: tuple[float, float],
                 accel: float, speed: float) -> AxisConfig:
    a = math.exp(-B * TS / J)
    b = K * (1 - a) / B
    bd = (1 - a) / B
    A = np.array([[1.0, TS], [0.0, a]], dtype=float)
    Bm = np.array([[0.0], [b]], dtype=float)
    C = np.array([[1.0, 0.0]], dtype=float)
    k = place_poles(A, Bm, poles).gain_matrix
    l_gain = place_poles(A.T, C.T, observer_poles).gain_matrix.T
    return AxisConfig(a=a, b=b, bd=bd, k_pos=float(k[0, 0]), k_vel=float(k[0, 1]),
                      l_pos=float(l_gain[0, 0]), l_vel=float(l_gain[1, 0]), c=r_g * R_p,
                      alpha1=alpha1, alpha2=alpha2, u_max=24.0, accel_max=accel,
                      speed_max=speed)


def paper_config() -> ControllerConfig:
    """The paper's controller: Table I model, poles of Section V, Table III limits."""
    travel = _axis_config(75e-4, 96.3e-3, 14e-4, 13e-3, 37.5e-3, 23e-4, 21e-4,
                          (0.62, 0.88), (0.3, 0.35), 0.0225, 0.09)
    hoist = _axis_config(66e-4, 24.55e-2, 14e-4, 13e-3, 13.5e-3, 13e-4, 14e-4,
                         (0.73, 0.74), (0.3, 0.35), 0.05, 0.1)
    return ControllerConfig(ts=TS, mass=0.8, gravity=9.81, k_theta=0.2, rope_min=0.02,
                            rope_max=0.6, swing_limit=math.pi / 2, n_final=900,
                            n_correction=500, enforce_passivity=True, travel=travel,
                            hoist=hoist, correction=CorrectionMode.PAPER)


@pytest.fixture(scope="module")
def config() -> ControllerConfig:
    return paper_config()


@pytest.fixture()
def ctl(config: ControllerConfig) -> TwinController:
    controller = TwinController(config)
    controller.reset(X0, L0)
    return controller


def axis_matrices(axis: AxisConfig) -> dict[str, np.ndarray]:
    """Eq (12) matrices of one axis and its gains."""
    return {
        "A": np.array([[1.0, TS], [0.0, axis.a]], dtype=float),
        "B": np.array([[0.0], [axis.b]], dtype=float),
        "Wd": np.array([[0.0], [-axis.bd]], dtype=float),
        "C": np.array([[1.0, 0.0]], dtype=float),
        "K": np.array([[axis.k_pos, axis.k_vel]], dtype=float),
        "L": np.array([[axis.l_pos], [axis.l_vel]], dtype=float),
    }


def decaying_swing(k: int) -> float:
    """A swing-angle measurement stream: 0.05 rad, 1.3 s period, decaying in 3 s."""
    t = k * TS
    return 0.05 * math.sin(2 * math.pi * t / 1.3) * math.exp(-t / 3.0)


def run_ideal_loop(ctl: TwinController, n: int,
                   theta: Callable[[int], float] = lambda k: 0.0,
                   mismatch: tuple[float, float] = (0.0, 0.0)
                   ) -> tuple[list[dict[str, float]], np.ndarray]:
    """Close the loop around the ideal discrete model of eq (11).

    The plant's disturbance is the controller's computed disturbance plus ``mismatch``, so
    ``f_d - f_d_hat = mismatch``. The plant starts at the controller's reference state.

    Returns
    -------
    signals : list of dict
        The signals of every step.
    plant : ndarray, shape (n, 4)
        The plant state ``[x, v_x, l, v_l]`` when each step began.
    """
    cfg = ctl.config
    state = ctl.reference_state.copy()
    plant = np.empty((n, 4))
    trace = []
    for k in range(n):
        plant[k] = state
        u, sig = ctl.step(state[0], state[2], theta(k))
        assert sig["faults"] == 0
        trace.append(sig)
        for i, (axis, fd) in enumerate(((cfg.travel, sig["fd_hat_x"] + mismatch[0]),
                                        (cfg.hoist, sig["fd_hat_l"] + mismatch[1]))):
            p, v = state[2 * i], state[2 * i + 1]
            state[2 * i] = p + TS * v
            state[2 * i + 1] = axis.a * v + axis.b * u[i] - axis.bd * fd
    return trace, plant


def column(trace: list[dict[str, float]], name: str) -> np.ndarray:
    return np.array([s[name] for s in trace], dtype=float)


# ------------------------------------------------------------------------------------------
# Reference model and moves
# ------------------------------------------------------------------------------------------

def test_signals_have_exactly_the_c_binding_names(ctl: TwinController) -> None:
    u, sig = ctl.step(X0, L0, 0.0)
    assert u.shape == (2,) and u.dtype == float
    assert tuple(sig) == SIGNAL_NAMES
    assert set(sig) == {
        "sample", "phase", "faults", "flags", "y_x", "y_l", "y_theta", "dtheta", "a_xr",
        "a_lr", "u_cx", "u_cl", "x_rm", "v_xrm", "l_rm", "v_lrm", "xhat_x", "xhat_vx",
        "xhat_l", "xhat_vl", "fd_hat_x", "fd_hat_l", "u_ff_x", "u_ff_l", "u_fb_x", "u_fb_l",
        "u_raw_x", "u_raw_l", "u_x", "u_l"}
    for name in ("sample", "phase", "faults", "flags"):
        assert type(sig[name]) is int
    for name in SIGNAL_NAMES[4:]:
        assert type(sig[name]) is float
    assert (sig["u_x"], sig["u_l"]) == (u[0], u[1])


@pytest.mark.parametrize("zone", [HoistZone.ACCELERATING, HoistZone.DECELERATING])
def test_reference_lands_exactly_on_targets(ctl: TwinController, zone: HoistZone) -> None:
    cfg = ctl.config
    ctl.start_move(X1, L1, zone)
    trace, _ = run_ideal_loop(ctl, cfg.n_final + cfg.n_correction + 50)
    end = trace[cfg.n_final]                      # reference state at t_f
    assert end["x_rm"] == pytest.approx(X1, abs=1e-12)
    assert end["l_rm"] == pytest.approx(L1, abs=1e-12)
    assert abs(end["v_xrm"]) < 1e-12 and abs(end["v_lrm"]) < 1e-12
    assert not ctl.moving
    state = ctl.reference_state
    np.testing.assert_allclose(state, [X1, 0.0, L1, 0.0], atol=1e-12)


def test_hoist_profile_in_decelerating_zone_ends_at_n_final(ctl: TwinController) -> None:
    cfg = ctl.config
    ctl.start_move(X1, L1, HoistZone.DECELERATING)
    trace, _ = run_ideal_loop(ctl, cfg.n_final + 10)
    a_lr = column(trace, "a_lr")
    nonzero = np.flatnonzero(a_lr)
    assert nonzero[0] == cfg.n_final - 400 and nonzero[-1] == cfg.n_final - 1
    assert np.all(column(trace, "l_rm")[:cfg.n_final - 400 + 1] == L0)
    assert trace[cfg.n_final]["l_rm"] == pytest.approx(L1, abs=1e-12)
    # travel profile starts at sample 0 whatever the hoist zone
    assert trace[0]["a_xr"] == pytest.approx(0.0225)


def test_four_trips_repeat_on_targets(ctl: TwinController) -> None:
    cfg = ctl.config
    trips = [(X1, L1, HoistZone.ACCELERATING), (X0, L0, HoistZone.DECELERATING)] * 2
    for x_t, l_t, zone in trips:
        ctl.start_move(x_t, l_t, zone)
        run_ideal_loop(ctl, cfg.n_final + cfg.n_correction, theta=decaying_swing)
        assert not ctl.moving
        state = ctl.reference_state
        assert state[0] == pytest.approx(x_t, abs=1e-12)
        assert state[2] == pytest.approx(l_t, abs=1e-12)


def test_tp_correction_brings_reference_back_to_target(ctl: TwinController) -> None:
    cfg = ctl.config
    half = cfg.n_correction // 2
    ctl.start_move(X1, L1)
    trace, _ = run_ideal_loop(ctl, cfg.n_final + cfg.n_correction + 100, theta=decaying_swing)
    x_rm, v_xrm = column(trace, "x_rm"), column(trace, "v_xrm")
    x_rmfd = x_rm[cfg.n_final]
    assert abs(x_rmfd - X1) > 1e-4                         # swing damping deviated x_rm
    # Steps 1-2: v_xrc = 2 (x_rmf - x_rmfd) / t_p from t_f on
    v_xrc = 2 * (X1 - x_rmfd) / cfg.t_correction
    assert v_xrm[cfg.n_final] == pytest.approx(v_xrc, rel=1e-12)
    assert np.all(v_xrm[cfg.n_final:cfg.n_final + half] == v_xrm[cfg.n_final])
    # Step 3: on target with zero velocity at t_f + t_p/2 and stays (Step 4, then idle)
    np.testing.assert_allclose(x_rm[cfg.n_final + half:], X1, rtol=0, atol=1e-12)
    assert np.all(v_xrm[cfg.n_final + half:] == 0.0)
    phases = column(trace, "phase")
    assert np.all(phases[:cfg.n_final] == Phase.MOTION)
    assert np.all(phases[cfg.n_final:cfg.n_final + cfg.n_correction] == Phase.CORRECTION)
    assert np.all(phases[cfg.n_final + cfg.n_correction:] == Phase.IDLE)


def test_start_move_refuses_busy_and_bad_targets(config: ControllerConfig) -> None:
    ctl = TwinController(config)
    ctl.reset(X0, L0)
    for x_t, l_t in [(math.nan, L1), (X1, math.inf), (X1, 0.01), (X1, 0.61)]:
        with pytest.raises(ConfigError):
            ctl.start_move(x_t, l_t)
        assert not ctl.moving
    short = TwinController(config.replace(n_final=500))
    short.reset(X0, L0)
    with pytest.raises(ConfigError, match="travel profile needs 900 samples"):
        short.start_move(X1, L0)
    ctl.start_move(X1, L1)
    with pytest.raises(CraneServoError, match="move in progress") as info:
        ctl.start_move(X0, L0)
    assert not isinstance(info.value, ConfigError)
    assert ctl.moving


def test_move_is_planned_from_current_reference(ctl: TwinController) -> None:
    cfg = ctl.config
    ctl.start_move(X1, L1)
    run_ideal_loop(ctl, cfg.n_final + cfg.n_correction)
    ctl.start_move(X0, L0, HoistZone.DECELERATING)
    u, sig = ctl.step(X1, L1, 0.0)
    assert sig["a_xr"] == pytest.approx(-0.0225, rel=1e-9)
    assert sig["sample"] == 0


# ------------------------------------------------------------------------------------------
# Closed loop against the ideal model (eqs 11, 28, 32)
# ------------------------------------------------------------------------------------------

def test_ideal_model_tracks_exactly(ctl: TwinController) -> None:
    """f_d = f_d_hat and e(0) = 0: eq (28) has zero excitation, so e stays at rounding level."""
    cfg = ctl.config
    ctl.start_move(X1, L1)
    trace, plant = run_ideal_loop(ctl, cfg.n_final + cfg.n_correction + 100)
    x_rm = np.column_stack([column(trace, n) for n in ("x_rm", "v_xrm", "l_rm", "v_lrm")])
    x_hat = np.column_stack([column(trace, n) for n in ("xhat_x", "xhat_vx", "xhat_l",
                                                          "xhat_vl")])
    assert np.max(np.abs(x_rm - plant)) < 1e-12
    assert np.max(np.abs(x_hat - plant)) < 1e-12
    assert np.max(np.abs(column(trace, "u_fb_x"))) < 1e-8
    # the loop actually moved and needed voltage
    assert np.max(np.abs(column(trace, "u_x"))) > 1.0


def test_ideal_model_error_follows_eq_28_with_swing(ctl: TwinController) -> None:
    """With swing damping the reference is modified, the error still obeys e+ = (A-BK) e.

    The t_p correction resets the reference velocity: that jump is the only excitation.
    """
    cfg = ctl.config
    ctl.start_move(X1, L1)
    n = cfg.n_final + cfg.n_correction
    trace, plant = run_ideal_loop(ctl, n, theta=decaying_swing)
    x_rm = np.column_stack([column(trace, n) for n in ("x_rm", "v_xrm", "l_rm", "v_lrm")])
    e = x_rm - plant
    assert np.max(np.abs(e[:cfg.n_final])) < 1e-12          # motion phase: exact
    m = axis_matrices(cfg.travel)
    a_bk = m["A"] - m["B"] @ m["K"]
    u_cx = column(trace, "u_cx")
    for k in range(n - 1):
        model_next = np.array([x_rm[k, 0] + TS * x_rm[k, 1], x_rm[k, 1] + TS * u_cx[k]])
        jump = x_rm[k + 1, :2] - model_next
        np.testing.assert_allclose(e[k + 1, :2], a_bk @ e[k, :2] + jump, rtol=0, atol=1e-12)
    assert np.max(np.abs(e[:, 0])) > 1e-5        # the correction jump did excite the error


def test_constant_mismatch_gives_predicted_bounded_error(ctl: TwinController) -> None:
    """f_d - f_d_hat = delta: eqs (28), (32) predict e(k) and its steady state."""
    cfg = ctl.config
    delta = (2e-3, -1e-3)
    ctl.start_move(X1, L1)
    n = cfg.n_final + cfg.n_correction + 1500
    trace, plant = run_ideal_loop(ctl, n, mismatch=delta)
    names = (("x_rm", "v_xrm", "xhat_x", "xhat_vx"), ("l_rm", "v_lrm", "xhat_l", "xhat_vl"))
    for i, (axis, d) in enumerate(((cfg.travel, delta[0]), (cfg.hoist, delta[1]))):
        m = axis_matrices(axis)
        a_bk = m["A"] - m["B"] @ m["K"]
        a_lc = m["A"] - m["L"] @ m["C"]
        wd = m["Wd"][:, 0] * d
        # predicted by the error dynamics with eps = x - x_hat, f_d - f_d_hat = delta
        e_pred = np.zeros((n, 2))
        eps_pred = np.zeros((n, 2))
        for k in range(n - 1):
            e_pred[k + 1] = a_bk @ e_pred[k] - (m["B"] @ m["K"] @ eps_pred[k]) - wd
            eps_pred[k + 1] = a_lc @ eps_pred[k] + wd
        ref = np.column_stack([column(trace, names[i][0]), column(trace, names[i][1])])
        hat = np.column_stack([column(trace, names[i][2]), column(trace, names[i][3])])
        e = ref - plant[:, 2 * i:2 * i + 2]
        eps = plant[:, 2 * i:2 * i + 2] - hat
        np.testing.assert_allclose(e, e_pred, rtol=0, atol=1e-11)
        np.testing.assert_allclose(eps, eps_pred, rtol=0, atol=1e-11)
        # steady state: eps = (I - A + LC)^-1 Wd delta, e = (I - A + BK)^-1 (-BK eps - Wd delta)
        eye = np.eye(2)
        eps_ss = np.linalg.solve(eye - a_lc, wd)
        e_ss = np.linalg.solve(eye - a_bk, -(m["B"] @ m["K"] @ eps_ss) - wd)
        assert np.linalg.norm(e_ss) > 1e-4                  # a visible offset ...
        np.testing.assert_allclose(e[-1], e_ss, rtol=1e-8, atol=1e-12)
        assert np.max(np.abs(e[:, 0])) < 5 * abs(e_ss[0])  # ... and bounded all along


# ------------------------------------------------------------------------------------------
# Feedforward, feedback, swing damping
# ------------------------------------------------------------------------------------------

def test_feedforward_drives_model_from_v_rm_k_to_v_rm_k1(ctl: TwinController) -> None:
    """Eq (18): a v_rm(k) + b u_ff(k) - bd fd_hat(k) = v_rm(k+1) = v_rm(k) + Ts u_c(k)."""
    cfg = ctl.config
    ctl.start_move(X1, L1)
    trace, _ = run_ideal_loop(ctl, cfg.n_final + cfg.n_correction, theta=decaying_swing)
    half = cfg.n_correction // 2
    jumps = {cfg.n_final, cfg.n_final + half}
    for axis, sfx, v_name, uc_name in ((cfg.travel, "x", "v_xrm", "u_cx"),
                                       (cfg.hoist, "l", "v_lrm", "u_cl")):
        for k in range(len(trace) - 1):
            s = trace[k]
            v_next = axis.a * s[v_name] + axis.b * s[f"u_ff_{sfx}"] - axis.bd * s[f"fd_hat_{sfx}"]
            assert v_next == pytest.approx(s[v_name] + TS * s[uc_name], abs=1e-13)
            if k + 1 not in jumps or sfx == "l":
                assert v_next == pytest.approx(trace[k + 1][v_name], abs=1e-13)


def test_computed_disturbance_formula_and_friction_sign(ctl: TwinController) -> None:
    cfg = ctl.config
    ctl.start_move(X1, L1)
    ctl.step(X0, L0, 0.1)
    _, s = ctl.step(X0, L0, 0.12)
    th, dth, m, g = 0.12, (0.12 - 0.1) / TS, cfg.mass, cfg.gravity
    S, C = math.sin(th), math.cos(th)
    # first samples of the move: v_ref = v_rm + Ts u_c > 0 on travel, < 0 on hoist
    fd_x = cfg.travel.c * m * (S * S * s["u_cx"] + S * s["u_cl"] - L0 * S * dth ** 2
                               - g * C * S) + cfg.travel.alpha1
    fd_l = cfg.hoist.c * m * (s["u_cl"] + S * s["u_cx"] - L0 * dth ** 2 - g * C) \
        - cfg.hoist.alpha2
    assert s["fd_hat_x"] == pytest.approx(fd_x, rel=1e-12)
    assert s["fd_hat_l"] == pytest.approx(fd_l, rel=1e-12)


def test_friction_compensated_from_first_sample(ctl: TwinController) -> None:
    """v_ref = v_rm + Ts u_c: on the very first step (v_rm = 0) friction is already included."""
    cfg = ctl.config
    ctl.start_move(X1, L1)
    _, s = ctl.step(X0, L0, 0.0)
    assert s["v_xrm"] == 0.0
    assert s["fd_hat_x"] == pytest.approx(cfg.travel.alpha1, rel=1e-12)   # theta = 0: only friction
    assert s["fd_hat_l"] == pytest.approx(
        -cfg.hoist.c * cfg.mass * cfg.gravity + cfg.hoist.c * cfg.mass * s["u_cl"]
        - cfg.hoist.alpha2, rel=1e-12)


@pytest.mark.parametrize("theta1", [0.01, -0.01])
def test_swing_damping_sign(ctl: TwinController, theta1: float) -> None:
    """u_cx = a_xr + k_theta dtheta / cos(theta): positive dtheta increases u_cx (theorem iv)."""
    cfg = ctl.config
    ctl.start_move(X1, L1)
    _, s0 = ctl.step(X0, L0, 0.0)
    assert s0["dtheta"] == 0.0                      # first step after reset
    _, s1 = ctl.step(X0, L0, theta1)
    dtheta = theta1 / TS
    assert s1["dtheta"] == pytest.approx(dtheta, rel=1e-12)
    assert s1["u_cx"] == pytest.approx(s1["a_xr"] + cfg.k_theta * dtheta / math.cos(theta1),
                                       rel=1e-12)
    assert np.sign(s1["u_cx"] - s1["a_xr"]) == np.sign(theta1)
    # eq (23): the damping term contributes -k_theta dtheta^2 <= 0 to dV/dt
    assert -math.cos(theta1) * dtheta * (s1["u_cx"] - s1["a_xr"]) < 0
    assert s1["flags"] & Flag.SWING_DAMPING
    assert s1["u_cl"] == s1["a_lr"]


def test_swing_damping_off_during_tp_and_idle(ctl: TwinController) -> None:
    cfg = ctl.config
    ctl.start_move(X1, L1)
    run_ideal_loop(ctl, cfg.n_final)
    ref = ctl.reference_state
    _, s0 = ctl.step(ref[0], ref[2], 0.0)
    _, s1 = ctl.step(ref[0], ref[2], 0.05)            # dtheta = 5 rad/s in t_p
    assert s1["phase"] == Phase.CORRECTION
    assert s1["dtheta"] == pytest.approx(5.0)
    assert s1["u_cx"] == s1["a_xr"] == 0.0
    assert not s1["flags"] & Flag.SWING_DAMPING
    assert s1["flags"] & Flag.CORRECTION and s1["flags"] & Flag.MOVING
    idle = TwinController(cfg)
    idle.reset(X0, L0)
    idle.step(X0, L0, 0.0)
    _, s2 = idle.step(X0, L0, 0.05)
    assert s2["phase"] == Phase.IDLE and s2["u_cx"] == 0.0 and s2["flags"] == 0


def test_feedback_and_feedforward_sum(ctl: TwinController) -> None:
    cfg = ctl.config
    ctl.start_move(X1, L1)
    ctl.step(X0 + 1e-3, L0 - 1e-3, 0.0)
    _, s = ctl.step(X0 + 2e-3, L0 - 2e-3, 0.0)
    ax = cfg.travel
    assert s["u_fb_x"] == pytest.approx(ax.k_pos * (s["x_rm"] - s["xhat_x"])
                                        + ax.k_vel * (s["v_xrm"] - s["xhat_vx"]), rel=1e-12)
    phi, gamma, lam = (1 - ax.a) / ax.b, TS / ax.b, ax.bd / ax.b
    assert s["u_ff_x"] == pytest.approx(phi * s["v_xrm"] + gamma * s["u_cx"]
                                        + lam * s["fd_hat_x"], rel=1e-12)
    assert s["u_raw_x"] == s["u_fb_x"] + s["u_ff_x"]


# ------------------------------------------------------------------------------------------
# Saturation
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("offset", [0.1, -0.1])
def test_saturation_clips_and_observer_uses_clipped_voltage(ctl: TwinController,
                                                           offset: float) -> None:
    cfg = ctl.config
    ax = cfg.travel
    ctl.step(X0 + offset, L0, 0.0)              # the observer picks the offset up
    _, s = ctl.step(X0 + offset, L0, 0.0)
    assert abs(s["u_raw_x"]) > ax.u_max
    assert s["u_x"] == -math.copysign(ax.u_max, offset)
    assert s["flags"] & Flag.SAT_X and not s["flags"] & Flag.SAT_L
    _, s_next = ctl.step(X0 + offset, L0, 0.0)
    e = s["y_x"] - s["xhat_x"]
    v_clipped = ax.a * s["xhat_vx"] + ax.b * s["u_x"] - ax.bd * s["fd_hat_x"] + ax.l_vel * e
    v_raw = ax.a * s["xhat_vx"] + ax.b * s["u_raw_x"] - ax.bd * s["fd_hat_x"] + ax.l_vel * e
    assert s_next["xhat_vx"] == pytest.approx(v_clipped, rel=1e-12)
    assert abs(s_next["xhat_vx"] - v_raw) > 1e-3


def test_hoist_saturation_flag(ctl: TwinController) -> None:
    ctl.step(X0, L0 + 0.1, 0.0)
    u, s = ctl.step(X0, L0 + 0.1, 0.0)
    assert abs(u[1]) == ctl.config.hoist.u_max
    assert s["flags"] & Flag.SAT_L


# ------------------------------------------------------------------------------------------
# Configuration rules
# ------------------------------------------------------------------------------------------

def _axis(name: str, **changes: float) -> Callable[[ControllerConfig], ControllerConfig]:
    return lambda c: c.replace(**{name: dataclasses.replace(getattr(c, name), **changes)})


def _top(**changes: object) -> Callable[[ControllerConfig], ControllerConfig]:
    return lambda c: c.replace(**changes)


REFUSED = [
    ("ts_zero", _top(ts=0.0), "ts must be > 0"),
    ("ts_nan", _top(ts=math.nan), "ts must be finite"),
    ("mass_zero", _top(mass=0.0), "mass must be > 0"),
    ("mass_inf", _top(mass=math.inf), "mass must be finite"),
    ("gravity_negative", _top(gravity=-9.81), "gravity must be > 0"),
    ("k_theta_negative", _top(k_theta=-0.1, enforce_passivity=False), "k_theta must be >= 0"),
    ("rope_min_zero", _top(rope_min=0.0), "rope_min must be > 0"),
    ("rope_max_not_above_min", _top(rope_max=0.02), "rope_max must be > rope_min"),
    ("swing_limit_zero", _top(swing_limit=0.0), "swing_limit"),
    ("swing_limit_above_half_pi", _top(swing_limit=math.pi / 2 + 1e-9), "swing_limit"),
    ("n_final_zero", _top(n_final=0), "n_final must be >= 1"),
    ("n_correction_one", _top(n_correction=1), "n_correction must be >= 2 and even"),
    ("n_correction_odd", _top(n_correction=501), "n_correction must be >= 2 and even"),
    ("a_one", _axis("travel", a=1.0), "travel.a must satisfy 0 < a < 1"),
    ("a_zero", _axis("hoist", a=0.0), "hoist.a must satisfy 0 < a < 1"),
    ("b_zero", _axis("travel", b=0.0), "travel.b must be > 0"),
    ("bd_negative", _axis("hoist", bd=-1.0), "hoist.bd must be > 0"),
    ("alpha1_negative", _axis("travel", alpha1=-1e-3), "alpha1/alpha2 must be >= 0"),
    ("alpha2_negative", _axis("hoist", alpha2=-1e-3), "alpha1/alpha2 must be >= 0"),
    ("u_max_zero", _axis("travel", u_max=0.0), "travel.u_max must be > 0"),
    ("accel_max_zero", _axis("hoist", accel_max=0.0), "hoist.accel_max must be > 0"),
    ("speed_max_negative", _axis("travel", speed_max=-0.09), "travel.speed_max must be > 0"),
    ("c_nan", _axis("travel", c=math.nan), "travel.c must be finite"),
    ("k_inf", _axis("hoist", k_vel=math.inf), "hoist.k_vel must be finite"),
    ("controller_unstable", _axis("travel", k_pos=0.0), "travel: eigenvalues of A - B K"),
    ("controller_unstable_hoist", _axis("hoist", k_vel=-1000.0), "hoist: eigenvalues of A - B K"),
    ("observer_unstable", _axis("travel", l_pos=3.0), "travel: eigenvalues of A - L C"),
    ("observer_marginal", _axis("hoist", l_pos=0.0, l_vel=0.0), "hoist: eigenvalues of A - L C"),
    ("passivity", _top(k_theta=0.1), "passivity"),
]


def test_configuration_of_the_wrong_type_is_refused_when_built(config: ControllerConfig) -> None:
    # A type error is refused where it is made, before any controller sees it.
    with pytest.raises(ConfigError, match="n_correction must be an integer"):
        config.replace(n_correction=500.5)


@pytest.mark.parametrize("change, message", [(c, m) for _, c, m in REFUSED],
                         ids=[i for i, _, _ in REFUSED])
def test_configuration_rule_refused(config: ControllerConfig,
                                    change: Callable[[ControllerConfig], ControllerConfig],
                                    message: str) -> None:
    bad = change(config)
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        validate_config(bad)
    with pytest.raises(ConfigError):
        TwinController(bad)


@pytest.mark.parametrize("change", [
    _top(k_theta=0.0, enforce_passivity=False),        # Fig. 8: swing control off
    lambda c: c.replace(k_theta=1.5 * c.hoist.speed_max),   # exactly 1.5 |v_l|max
    _top(swing_limit=0.3),
    _top(n_correction=2),
], ids=["k_theta_off", "k_theta_limit", "small_swing_limit", "min_correction"])
def test_configuration_accepted(config: ControllerConfig,
                                change: Callable[[ControllerConfig], ControllerConfig]) -> None:
    TwinController(change(config))


def test_paper_config_is_accepted(config: ControllerConfig) -> None:
    ctl = TwinController(config)
    assert ctl.config is config
    assert not ctl.moving and not ctl.faulted and ctl.last_status == Status.OK


# ------------------------------------------------------------------------------------------
# Faults
# ------------------------------------------------------------------------------------------

FAULTS = [
    ("nan_x", (math.nan, 0.3, 0.0), Fault.NONFINITE),
    ("nan_l", (0.1, math.nan, 0.0), Fault.NONFINITE),
    ("nan_theta", (0.1, 0.3, math.nan), Fault.NONFINITE),
    ("inf_x", (math.inf, 0.3, 0.0), Fault.NONFINITE),
    ("minus_inf_l", (0.1, -math.inf, 0.0), Fault.NONFINITE),
    ("inf_theta", (0.1, 0.3, math.inf), Fault.NONFINITE),
    ("rope_zero", (0.1, 0.0, 0.0), Fault.ROPE_LENGTH),
    ("rope_negative", (0.1, -0.2, 0.0), Fault.ROPE_LENGTH),
    ("rope_below_min", (0.1, 0.019, 0.0), Fault.ROPE_LENGTH),
    ("rope_above_max", (0.1, 0.601, 0.0), Fault.ROPE_LENGTH),
    ("swing_at_limit", (0.1, 0.3, math.pi / 2), Fault.SWING_ANGLE),
    ("swing_beyond_negative", (0.1, 0.3, -1.6), Fault.SWING_ANGLE),
    ("rope_and_swing", (0.1, 0.7, 2.0), Fault.ROPE_LENGTH | Fault.SWING_ANGLE),
]

STATE_SIGNALS = ("x_rm", "v_xrm", "l_rm", "v_lrm", "xhat_x", "xhat_vx", "xhat_l", "xhat_vl")


def _snapshot(ctl: TwinController) -> tuple:
    return (tuple(ctl.reference_state), tuple(ctl.estimate), ctl.sample, ctl.moving)


@pytest.mark.parametrize("y, bits", [(y, b) for _, y, b in FAULTS], ids=[i for i, _, _ in FAULTS])
def test_measurement_fault_is_safe_latched_and_changes_nothing(
        config: ControllerConfig, y: tuple[float, float, float], bits: Fault) -> None:
    ctl = TwinController(config)
    ctl.reset(X0, L0)
    ctl.start_move(X1, L1)
    run_ideal_loop(ctl, 150, theta=decaying_swing)
    before = _snapshot(ctl)
    state_before = dict(zip(STATE_SIGNALS, [*before[0], *before[1]]))

    u, s = ctl.step(*y)
    assert np.array_equal(u, [0.0, 0.0])
    assert s["faults"] == int(bits)
    # a faulted step keeps the state flags (a move is active), none of a computed step
    assert s["flags"] == Flag.MOVING and s["sample"] == 150 and s["phase"] == Phase.MOTION
    assert {k: s[k] for k in STATE_SIGNALS} == state_before
    computed = set(SIGNAL_NAMES) - set(STATE_SIGNALS) - {"sample", "phase", "faults", "flags",
                                                         "y_x", "y_l", "y_theta"}
    assert all(s[k] == 0.0 for k in computed)
    assert ctl.faulted and ctl.last_status == Status.FAULT
    assert _snapshot(ctl) == before

    # latched: valid measurements still give 0 V until reset
    for _ in range(3):
        u, s = ctl.step(0.1, 0.3, 0.0)
        assert np.array_equal(u, [0.0, 0.0])
        assert s["faults"] == int(bits | Fault.LATCHED)
        assert ctl.last_status == Status.FAULT
    assert _snapshot(ctl) == before

    # reset: equal to a fresh controller
    ctl.reset(X0, L0)
    fresh = TwinController(config)
    fresh.reset(X0, L0)
    assert not ctl.faulted and _snapshot(ctl) == _snapshot(fresh)
    for c in (ctl, fresh):
        c.start_move(X1, L1, HoistZone.DECELERATING)
    a, _ = run_ideal_loop(ctl, 60, theta=decaying_swing)
    b, _ = run_ideal_loop(fresh, 60, theta=decaying_swing)
    assert a == b
    assert a[0]["dtheta"] == 0.0        # previous swing measurement forgotten


def test_swing_limit_boundary(config: ControllerConfig) -> None:
    ctl = TwinController(config.replace(swing_limit=0.3))
    ctl.reset(X0, L0)
    _, s = ctl.step(X0, L0, -0.2999)
    assert s["faults"] == 0
    u, s = ctl.step(X0, L0, 0.3)
    assert s["faults"] == Fault.SWING_ANGLE and np.array_equal(u, [0.0, 0.0])


def test_reset_refuses_nonfinite(ctl: TwinController) -> None:
    with pytest.raises(ConfigError):
        ctl.reset(math.nan, L0)


def test_reset_cancels_move(ctl: TwinController) -> None:
    ctl.start_move(X1, L1)
    ctl.step(X0, L0, 0.0)
    ctl.reset(X0, L0)
    assert not ctl.moving and ctl.sample == 0
    np.testing.assert_array_equal(ctl.reference_state, [X0, 0.0, L0, 0.0])
    np.testing.assert_array_equal(ctl.estimate, [X0, 0.0, L0, 0.0])


# ------------------------------------------------------------------------------------------
# With the project's own gain design
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("mode", list(CorrectionMode), ids=lambda m: m.name.lower())
def test_with_designed_gains_trip_lands_on_target(mode: CorrectionMode) -> None:
    from crane_servo.design.gains import design

    config = design().config.replace(correction=mode)
    ctl = TwinController(config)
    ctl.reset(X0, L0)
    ctl.start_move(X1, L1)
    trace, plant = run_ideal_loop(ctl, config.n_final + config.n_correction,
                                  theta=decaying_swing)
    # paper: the reference is on the target from t_f + t_p/2, the plant converges to 1e-9;
    # smooth: the reference lands at the last sample, the plant is one sample behind (measured
    # 3.6e-9 m; bound ~3x)
    tol = 1e-9 if mode == CorrectionMode.PAPER else 1e-8
    assert plant[-1, 0] == pytest.approx(X1, abs=tol)
    assert plant[-1, 2] == pytest.approx(L1, abs=1e-9)
    assert np.max(np.abs(column(trace, "u_x"))) < config.travel.u_max


# ------------------------------------------------------------------------------------------
# A user's reference source (step_with_reference) and the idle index
# ------------------------------------------------------------------------------------------

def test_external_reference_is_tracked_as_given(config: ControllerConfig) -> None:
    from crane_servo.controller.twin import ReferenceSample

    ctl = TwinController(config)
    ctl.reset(X0, L0)
    ref = ReferenceSample(X0 + 1e-3, 0.01, L0, 0.0, 0.05, 0.0, phase=Phase.MOTION,
                          swing_damping=False)
    u, s = ctl.step_with_reference(ref, X0, L0, 0.0)
    assert (s["x_rm"], s["v_xrm"], s["a_xr"], s["u_cx"]) == (X0 + 1e-3, 0.01, 0.05, 0.05)
    assert s["flags"] == Flag.MOVING and s["sample"] == 0
    # eq 13 and 19 on the given sample: K (x_r - x_hat) + phi v_r + gamma a_r + lambda f_d
    tx = config.travel
    fd = tx.c * config.mass * 0.0 + tx.alpha1           # theta = 0, v_r + Ts a_r > 0
    expected = (tx.k_pos * 1e-3 + tx.k_vel * 0.01 + (1 - tx.a) / tx.b * 0.01
                + config.ts / tx.b * 0.05 + tx.bd / tx.b * fd)
    assert u[0] == pytest.approx(expected, rel=1e-12)
    # the planned reference follows it: the sample advanced by the step
    assert ctl.reference_state[0] == X0 + 1e-3 + config.ts * 0.01
    assert ctl.reference_state[1] == pytest.approx(0.01 + config.ts * 0.05, rel=1e-15)


def test_external_reference_refused_while_moving_or_not_finite(config: ControllerConfig) -> None:
    from crane_servo.controller.twin import ReferenceSample

    ctl = TwinController(config)
    ctl.reset(X0, L0)
    with pytest.raises(ConfigError):
        ctl.step_with_reference(ReferenceSample(math.nan, 0, L0, 0), X0, L0, 0.0)
    assert ctl.sample == 0                                # nothing changed
    ctl.start_move(X1, L1)
    with pytest.raises(CraneServoError, match="move in progress"):
        ctl.step_with_reference(ReferenceSample(X0, 0, L0, 0), X0, L0, 0.0)


def test_sample_index_counts_while_idle(config: ControllerConfig) -> None:
    ctl = TwinController(config)
    ctl.reset(X0, L0)
    assert [ctl.step(X0, L0, 0.0)[1]["sample"] for _ in range(3)] == [0, 1, 2]
