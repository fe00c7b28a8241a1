"""The fixed-point controller at the edges of its formats, and the safe swing limit.

Every format a measurement stream can fill is driven just inside (no saturation flag, the
value within a bound derived from the formats' LSBs of the double controller's) and just
outside (``Flag.FIXED_SATURATED`` at that very step, the step still returns OK: the value is
clamped to its format and the controller goes on, docs/algorithm.md "Fixed-point
saturation"). The formats the streams cannot fill first: Force (``|f_d| <= c m 64 + alpha <
0.03``, far below 1, because SpecificForce saturates first), AngleRate2 (fills together with
AngleRate, 32^2 = 1024), Trig (``|sin|, |cos| <= 1`` in Q1.30), and the configuration
constants (refused at configuration, tests/python/test_fixed.py).

A realistic extreme, a swing just below the fault limit on the shortest rope, runs through
without a flag (the formats are derived to cover it: ``fixed_formats.realistic_extremes``).
"""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from crane_servo.controller import binding
from crane_servo.types.config import ControllerConfig, CorrectionMode, Flag, HoistZone, Status
from crane_servo.design.fixed_formats import FIXED_VS_DOUBLE_BOUND_V, realistic_extremes
from crane_servo.design.gains import DesignSettings, Gains

REPO = Path(__file__).resolve().parents[2]
SAT = int(Flag.FIXED_SATURATED)


def _frac_bits() -> dict[str, int]:
    text = (REPO / "include" / "crane_servo" / "fixed_formats_paper.hpp").read_text()
    return {m[1]: int(m[2]) for m in re.finditer(r"static constexpr int k(\w+) = (\d+);", text)}


BITS = _frac_bits()


def limit(q: str) -> float:
    """Largest magnitude of format ``q`` (e.g. ``"AngleRate"``)."""
    return (2 ** 31 - 1) / 2.0 ** BITS[q]


def half(q: str) -> float:
    """Half an LSB of format ``q``: the rounding of one value to it."""
    return 0.5 / 2.0 ** BITS[q]


def _fixed_config(gains: Gains) -> ControllerConfig:
    """The design's configuration with the paper's t_p correction (the one fixed point runs)."""
    return gains.config.replace(correction=CorrectionMode.PAPER)


def _pair(config: ControllerConfig, x0: float, l0: float,
          move: tuple[float, float] | None = None) -> list[binding.LibraryController]:
    ctls = [binding.LibraryController(config, s) for s in ("double", "fixed")]
    for c in ctls:
        c.reset(x0, l0)
        if move is not None:
            c.start_move(move[0], move[1], HoistZone.ACCELERATING)
    return ctls


def _steps(ctls: list[binding.LibraryController],
           ys: list[tuple[float, float, float]]) -> list[list[dict[str, Any]]]:
    """Signals per controller per step; every step must return OK (no fault)."""
    out: list[list[dict[str, Any]]] = [[] for _ in ctls]
    for y in ys:
        for c, sig in zip(ctls, out):
            _, s = c.step(*y)
            assert c.last_status == Status.OK and s["faults"] == 0, (c.scalar, y)
            sig.append(s)
    return out


# ---- one scenario per format: (config, x0, l0, move, measurements, edge step, signal, bound) --
# `factor` scales the quantity at the edge step relative to its format's limit.

def _angle_rate(gains: Gains, factor: float) -> tuple:
    # A jump of theta at the experiment's shortest rope (0.05 m): dtheta = theta1 / Ts is the
    # first format to fill (l dtheta^2 = 51 at the limit stays below SpecificForce's 64).
    cfg, l0 = _fixed_config(gains), 0.05
    theta1 = factor * limit("AngleRate") * cfg.ts
    dtheta = theta1 / cfg.ts
    rel_inv_ts = half("Time") / cfg.ts + half("InvTime") * cfg.ts  # 1/Ts as held, rounded
    # theta rounded to its format over Ts, 1/Ts as held, the product rounded: 8e-7 rad/s.
    bound = half("Angle") / cfg.ts + rel_inv_ts * dtheta + half("AngleRate")
    return cfg, 0.05, l0, None, [(0.05, l0, 0.0), (0.05, l0, theta1)], 1, "dtheta", bound


def _specific_force(gains: Gains, factor: float) -> tuple:
    # The same on the longest rope: the hoist bracket -(l dtheta^2 + g cos theta) of eq 5
    # fills SpecificForce at dtheta = 9.5 rad/s.
    cfg, l0 = _fixed_config(gains), 0.59
    g = cfg.gravity
    theta1 = brentq(lambda t: l0 * (t / cfg.ts) ** 2 + g * math.cos(t)
                    - factor * limit("SpecificForce"), 0.0, 0.3)
    dtheta = theta1 / cfg.ts
    cm = cfg.hoist.c * cfg.mass
    fd = cm * factor * limit("SpecificForce")
    rel_inv_ts = half("Time") / cfg.ts + half("InvTime") * cfg.ts
    # c and c m held in Q formats (relative), the bracket's l dtheta^2 from dtheta's errors
    # (1/Ts as held, theta's rounding), dtheta^2 and three products rounded, f_d rounded:
    # 3e-8 of f_d = 8.7e-3.
    bracket = (2 * l0 * dtheta * (half("Angle") / cfg.ts + rel_inv_ts * dtheta)
               + l0 * half("AngleRate2") + 4 * half("SpecificForce"))
    bound = ((half("ForceScale") / cfg.hoist.c + half("MassC") / cm) * fd + cm * bracket
             + 2 * half("Force"))
    return cfg, 0.05, l0, None, [(0.05, l0, 0.0), (0.05, l0, theta1)], 1, "fd_hat_l", bound


def _acceleration(gains: Gains, factor: float) -> tuple:
    # Swing damping k_theta dtheta / cos theta during a move, with a stronger gain (0.8 m/s)
    # than the paper's: u_cx fills Acceleration (8 m/s^2) at dtheta = 10 rad/s.
    cfg, x0, l0 = _fixed_config(gains).replace(k_theta=0.8), 0.05, 0.05
    a_xr = cfg.travel.accel_max  # the first samples of the travel LSPB
    theta1 = brentq(lambda t: a_xr + cfg.k_theta * t / cfg.ts / math.cos(t)
                    - factor * limit("Acceleration"), 0.0, 0.3)
    dtheta = theta1 / cfg.ts
    rel_inv_ts = half("Time") / cfg.ts + half("InvTime") * cfg.ts
    rate_err = half("Angle") / cfg.ts + rel_inv_ts * dtheta + half("AngleRate")
    # k_theta times dtheta's error over cos, k_theta's rounding, the product rounded, the Newton
    # division (<= 5 LSB, numerics.hpp), a_r within 1 LSB (docs/algorithm.md "A move").
    bound = ((cfg.k_theta * rate_err + half("KTheta") * dtheta) / math.cos(theta1)
             + (1 + 10 + 2) * half("Acceleration"))
    ys = [(x0, l0, 0.0), (x0, l0, theta1)]
    return cfg, x0, l0, (0.5, l0), ys, 1, "u_cx", bound


def _velocity(gains: Gains, factor: float) -> tuple:
    # An innovation e (the trolley is not where reset() said): the observer's l_vel e fills the
    # estimated velocity's Q0.31 (1 m/s) at e = 2 cm.
    cfg, x0, l0 = _fixed_config(gains), 0.05, 0.25
    e = factor * limit("Velocity") / cfg.travel.l_vel
    # y and x0 rounded to Position (their difference e), l_vel rounded, the product rounded.
    bound = (2 * half("Position") * cfg.travel.l_vel + half("ObserverVel") * e
             + 2 * half("Velocity"))
    ys = [(x0 + e, l0, 0.0), (x0 + e, l0, 0.0)]
    return cfg, x0, l0, None, ys, 0, "xhat_vx", bound


def _position(gains: Gains, factor: float) -> tuple:
    # The estimate p + l_pos e overshoots the measurement (l_pos = 1.42): near the end of the
    # position range (4 m) it leaves the format while y is inside. factor scales the step of
    # the estimate from x0 = 3.985 to the limit (outside: 4.0005 m with y = 3.996 m, and
    # v_hat = l_vel e = 0.54 m/s inside its format).
    cfg, x0, l0 = _fixed_config(gains), 3.985, 0.25
    e = factor * (limit("Position") - x0) / cfg.travel.l_pos
    # x0 + l_pos (y - x0): x0's rounding times |1 - l_pos|, y's times l_pos, l_pos's times e,
    # the product rounded (the sums are exact): 2.7e-9 m.
    l_pos = cfg.travel.l_pos
    bound = half("Position") * (abs(1 - l_pos) + l_pos + 1) + half("ObserverPos") * e
    ys = [(x0 + e, l0, 0.0), (x0 + e, l0, 0.0)]
    return cfg, x0, l0, None, ys, 0, "xhat_x", bound


def _voltage(gains: Gains, factor: float) -> tuple:
    # The next step's feedback on that innovation: u_fb = -(k_pos l_pos + k_vel l_vel) e fills
    # the voltage format (128 V, before the 24 V clip) at e = 8.9 mm.
    cfg, x0, l0 = _fixed_config(gains), 0.05, 0.25
    t = cfg.travel
    gain = t.k_pos * t.l_pos + t.k_vel * t.l_vel
    e = factor * limit("Voltage") / gain
    # e from y and x0 rounded to Position times the loop gain, every gain's rounding times its
    # signal, the estimate's roundings times k, the voltage terms rounded.
    bound = (2 * half("Position") * gain
             + half("GainPos") * t.l_pos * e + half("ObserverPos") * t.k_pos * e
             + half("GainVel") * t.l_vel * e + half("ObserverVel") * t.k_vel * e
             + half("Position") * t.k_pos + 2 * half("Velocity") * t.k_vel + 4 * half("Voltage"))
    ys = [(x0 + e, l0, 0.0), (x0 + e, l0, 0.0)]
    return cfg, x0, l0, None, ys, 1, "u_raw_x", bound


SCENARIOS: dict[str, Callable[[Gains, float], tuple]] = {
    "AngleRate": _angle_rate,
    "SpecificForce": _specific_force,
    "Acceleration": _acceleration,
    "Velocity": _velocity,
    "Position": _position,
    "Voltage": _voltage,
}

# Where the compared signal is read: the estimate of step k is reported by step k + 1.
_READ_NEXT = {"xhat_vx", "xhat_x"}


@pytest.mark.parametrize("fmt", list(SCENARIOS))
def test_just_inside_a_format_is_not_flagged_and_matches_double(gains, fmt):
    cfg, x0, l0, move, ys, k, key, bound = SCENARIOS[fmt](gains, 0.97)
    sig_d, sig_q = _steps(_pair(cfg, x0, l0, move), ys)
    for j in range(k + 1):
        assert sig_q[j]["flags"] & SAT == 0, (fmt, j)
    read = k + 1 if key in _READ_NEXT else k
    got, want = sig_q[read][key], sig_d[read][key]
    print(f"{fmt}: {key} = {want:.6g}, fixed - double = {got - want:.2e} (bound {bound:.2e})")
    assert abs(want) >= 0.5 * 0.97 * limit(fmt) or fmt in ("SpecificForce", "Position")
    assert abs(got - want) <= bound


@pytest.mark.parametrize("fmt", list(SCENARIOS))
def test_just_outside_a_format_is_flagged_at_that_step_and_the_step_stands(gains, fmt):
    cfg, x0, l0, move, ys, k, key, _ = SCENARIOS[fmt](gains, 1.03)
    ctls = _pair(cfg, x0, l0, move)
    sig_d, sig_q = _steps(ctls, ys)
    flagged = [bool(s["flags"] & SAT) for s in sig_q]
    assert flagged[k] and not any(flagged[:k]), (fmt, flagged)
    assert not any(s["flags"] & SAT for s in sig_d)  # double never clamps
    assert not ctls[1].faulted
    # What the step then does: the value is the end of its format, with the double's sign
    # (the hoist disturbance is c m times the clamped bracket), and the step goes on.
    read = k + 1 if key in _READ_NEXT else k
    got, want = sig_q[read][key], sig_d[read][key]
    end = limit(fmt) * (cfg.hoist.c * cfg.mass if fmt == "SpecificForce" else 1.0)
    assert abs(got) == pytest.approx(end, rel=1e-5) and abs(want) > end and got * want > 0
    assert abs(sig_q[k]["u_x"]) <= cfg.travel.u_max and abs(sig_q[k]["u_l"]) <= cfg.hoist.u_max


def test_flag_mirrors_the_c_header():
    _, lib = binding.load()
    assert int(lib.CS_FLAG_FIXED_SATURATED) == int(Flag.FIXED_SATURATED) == 32


# ---- the realistic extreme: a swing just below the fault limit on the shortest rope ----------

def _pendulum(theta0: float, rope: float, g: float, ts: float, n: int) -> np.ndarray:
    """theta(k Ts) of the free nonlinear pendulum theta'' = -(g / l) sin theta."""
    sol = solve_ivp(lambda _, s: [s[1], -g / rope * math.sin(s[0])], (0.0, n * ts),
                    [theta0, 0.0], t_eval=np.arange(n) * ts, rtol=1e-10, atol=1e-12)
    return sol.y[0]


def test_realistic_extremes_agree_with_a_simulated_pendulum(gains):
    cfg = gains.config
    ext = realistic_extremes(cfg, cfg.k_theta)
    t = np.arange(0, 2000) * 1e-4
    sol = solve_ivp(lambda _, s: [s[1], -cfg.gravity / cfg.rope_min * math.sin(s[0])],
                    (0.0, t[-1]), [cfg.swing_limit, 0.0], t_eval=t, rtol=1e-11, atol=1e-13)
    peak_rate = float(np.max(np.abs(sol.y[1])))
    # The energy formula is exact; the sampled simulation misses the peak by < 1e-4 s of it.
    assert ext["angle_rate"][0] == pytest.approx(peak_rate, rel=1e-5)
    l_rate2 = cfg.rope_min * peak_rate ** 2
    assert max(ext["specific_force"]) >= l_rate2


def test_a_swing_at_the_fault_limit_on_the_shortest_rope_is_not_flagged(gains):
    """A trip with the load swinging at 98 % of swing_limit on rope_min (peak 7.5 rad/s, which
    the former Q0.31 swing rate clamped at 1 rad/s): no flag, voltages near the double's."""
    cfg = _fixed_config(gains)
    res_theta = 2 * math.pi / gains.crane.encoder_counts
    n = 400  # 4 s of the motion phase: swing damping on, 17 periods of the pendulum
    theta = np.round(_pendulum(0.98 * cfg.swing_limit, cfg.rope_min, cfg.gravity, cfg.ts, n)
                     / res_theta) * res_theta
    x0, l0 = 0.05, cfg.rope_min
    ctl_d = binding.LibraryController(cfg, "double")
    ctl_d.reset(x0, l0)
    ctl_d.start_move(0.5, l0, HoistZone.ACCELERATING)
    # The trolley where its reference was (ideal tracking, one sample late).
    ys, y_x = [], x0
    for k in range(n):
        ys.append((y_x, l0, float(theta[k])))
        _, s = ctl_d.step(*ys[-1])
        assert ctl_d.last_status == Status.OK
        y_x = s["x_rm"]
    ctls = _pair(cfg, x0, l0, (0.5, l0))
    sig_d, sig_q = _steps(ctls, ys)
    rate = max(abs(s["dtheta"]) for s in sig_d)
    assert rate > 0.9 * realistic_extremes(cfg, cfg.k_theta)["angle_rate"][0]
    assert not any(s["flags"] & SAT for s in sig_q)
    du = max(max(abs(a["u_x"] - b["u_x"]), abs(a["u_l"] - b["u_l"]))
             for a, b in zip(sig_d, sig_q))
    print(f"swing at the limit: peak dtheta {rate:.2f} rad/s, fixed vs double {du:.2e} V")
    # Measured 5.0e-5 V. Per step, c and c m held in Q0.31 put a relative 1.1e-6 (travel) on
    # the c m part of lambda f_d (below 1 V here): 1.1e-6 V. The rest is the reference model
    # integrating u_c's rounding (Newton division <= 5 LSB of Acceleration, 1.9e-8 m/s^2)
    # twice: as a random walk
    # over n = 400 samples k_pos Ts^2 n^1.5 / sqrt(3) 1.9e-8 = 2.3e-5 V. Bound: 4x measured,
    # 10x below the paper stream's FIXED_VS_DOUBLE_BOUND_V.
    assert du <= 2e-4 < FIXED_VS_DOUBLE_BOUND_V


def test_closed_loop_from_a_5_degree_swing_is_not_flagged_in_the_trace(gains):
    """The paper's trips on the simulated crane from a 5 deg initial swing, fixed point: the
    swing rate passes the former Q0.31 limit (1 rad/s) as the rope shortens to 0.05 m, and no
    step of the trace carries the flag (nor counts an event)."""
    from crane_servo.experiments.paper import Scenario, run_scenario
    g = dataclasses.replace(gains, config=_fixed_config(gains))
    binding.reset_fixed_saturations()
    run = run_scenario(g, Scenario("swing_5deg", initial_swing=(math.radians(5.0), 0.0)),
                       backend="library", scalar="fixed")
    flags = np.asarray(run.trace["flags"], dtype=np.int64)
    rate = float(np.max(np.abs(np.asarray(run.trace["dtheta"], dtype=float))))
    print(f"5 deg initial swing, fixed point: peak dtheta {rate:.2f} rad/s")
    assert run.faults == 0 and rate > 1.0
    assert not np.any(flags & SAT) and binding.fixed_saturations() == 0


# ---- the default swing fault limit ---------------------------------------------------------

def test_default_swing_limit_is_physical_and_the_same_everywhere(gains):
    text = (REPO / "include" / "crane_servo" / "config.hpp").read_text()
    cpp = float(re.search(r"kDefaultSwingLimit = ([0-9.]+);", text)[1])
    assert DesignSettings().swing_limit == cpp == gains.config.swing_limit
    header = (REPO / "firmware_sim" / "config" / "crane_servo_gains.h").read_text()
    assert float(re.search(r"([0-9.]+), /\* swing_limit \*/", header)[1]) == cpp
    # Well inside where 1/cos is bounded, and far beyond the paper's 0.7 deg swings.
    assert 1.0 / math.cos(cpp) < 1.1 and math.degrees(cpp) > 4 * 5.0
