"""Fixed-point formats of the controller, derived from the signal ranges of an experiment.

The fixed-point controller (``ServoController<FixedPoint<Formats>>``, C ABI ``cs_*_q``) keeps
every quantity in its own signed Q format on an int32 (``include/crane_servo/numerics.hpp``).
:func:`derive_formats` picks the fractional bits of each quantity: the integer bits cover
``max |value| * margin`` over the double runs of the experiment (every signal, every product
the step forms), over the configuration constants and over the realistic extremes of the
configuration's limits (:func:`realistic_extremes`: any swing below the fault limit at any
admitted rope length, which the paper's small swings do not reach); the rest of the 31 bits
is fraction. A value beyond its format saturates and the step reports it
(``Flag.FIXED_SATURATED``).
Ranges are rounded up to powers of two (``2^I > max * margin``), so the derivation is
deterministic: numeric noise in the run does not change a format.

:func:`render_formats_header` writes the C++ header; the checked-in
``include/crane_servo/fixed_formats_paper.hpp`` (the formats the shared library and the
firmware compile with) is ``python -m crane_servo.experiments.paper_formats`` on the paper's
experiment, and a test keeps it up to date.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from ..errors import DesignError
from ..types.config import ControllerConfig
from .gains import Gains

#: Bound on |u_fixed - u_double| [V] on the paper's recorded stream, asserted by the tests and
#: by the PIL comparison of the fixed-point images (measured: 3.1e-4 V travel, 1.0e-4 V hoist;
#: the images vs the host double library 3.0e-4 V). Where it comes from: the reference model
#: rounds its velocity to Velocity (0.5 LSB = 2.3e-10 m/s) every sample and integrates it into
#: the position the feedback sees (k_pos = 2603 V/m) over the n = 900 samples of a motion phase
#: (the t_p correction then re-targets it): k_pos Ts 2.3e-10 n^1.5 / sqrt(3) = 9.4e-5 V as a
#: random walk, k_pos Ts 2.3e-10 n^2 / 2 = 2.4e-3 V if every rounding had one sign; the
#: measured 3.1e-4 V lies between. Bound: 3x the measured value.
FIXED_VS_DOUBLE_BOUND_V = 1e-3

__all__ = ["FIXED_VS_DOUBLE_BOUND_V", "FixedFormats", "QuantityRange", "derive_formats",
           "realistic_extremes", "render_formats_header", "DEFAULT_HEADER"]

#: The checked-in header, relative to the repository root (where
#: ``python -m crane_servo.experiments.paper_formats`` runs).
DEFAULT_HEADER = Path("include") / "crane_servo" / "fixed_formats_paper.hpp"

# Quantities in the order of the header, with a description (see numerics.hpp).
_QUANTITIES: dict[str, str] = {
    "position": "x, l, reference / estimated positions, targets, rope_min/max [m]",
    "velocity": "reference / estimated / end-of-sample velocities, speed_max [m/s]",
    "acceleration": "a_r, u_c, k_theta dtheta (/cos), accel_max [m/s^2]",
    "angle": "y_theta, swing_limit [rad]",
    "angle_rate": "dtheta [rad/s]",
    "angle_rate2": "dtheta^2 [rad^2/s^2]",
    "trig": "sin, cos (|.| <= 1, no margin)",
    "specific_force": "bracket of eqs 4-5 and its terms, gravity [m/s^2]",
    "force": "computed disturbance f_d, friction alpha1/2",
    "voltage": "u_ff, u_fb, u_raw, u and each of their terms, u_max [V]",
    "time": "Ts [s]",
    "inv_time": "1/Ts, 1/(t_p/2) [1/s]",
    "mass": "load mass [kg]",
    "force_scale": "c = r_g R_p [m]",
    "mass_c": "c m",
    "gain_pos": "k_pos [V/m]",
    "gain_vel": "k_vel [V s/m]",
    "observer_pos": "l_pos",
    "observer_vel": "l_vel [1/s]",
    "model_a": "a",
    "model_b": "b [m/s/V]",
    "model_bd": "bd",
    "ff_phi": "phi = (1 - a)/b",
    "ff_gamma": "gamma = Ts/b",
    "ff_lambda": "lambda = bd/b",
    "k_theta": "swing damping gain [m/s]",
}
# Bounded by mathematics, not by the run: no margin.
_EXACT = {"trig": 1.0}


@dataclass(frozen=True)
class QuantityRange:
    """The range one quantity needs and the format that covers it."""

    max_abs: float
    frac_bits: int

    @property
    def limit(self) -> float:
        """Largest magnitude the format holds, ``(2^31 - 1) / 2^F``."""
        return (2 ** 31 - 1) / 2.0 ** self.frac_bits


@dataclass(frozen=True)
class FixedFormats:
    """Fractional bits per quantity (Q(31-F).F) and the ranges they were derived from."""

    position: QuantityRange
    velocity: QuantityRange
    acceleration: QuantityRange
    angle: QuantityRange
    angle_rate: QuantityRange
    angle_rate2: QuantityRange
    trig: QuantityRange
    specific_force: QuantityRange
    force: QuantityRange
    voltage: QuantityRange
    time: QuantityRange
    inv_time: QuantityRange
    mass: QuantityRange
    force_scale: QuantityRange
    mass_c: QuantityRange
    gain_pos: QuantityRange
    gain_vel: QuantityRange
    observer_pos: QuantityRange
    observer_vel: QuantityRange
    model_a: QuantityRange
    model_b: QuantityRange
    model_bd: QuantityRange
    ff_phi: QuantityRange
    ff_gamma: QuantityRange
    ff_lambda: QuantityRange
    k_theta: QuantityRange
    margin: float = 4.0

    def bits(self) -> dict[str, int]:
        """Return ``{quantity: fractional bits}``."""
        return {name: getattr(self, name).frac_bits for name in _QUANTITIES}


def _frac_bits(max_abs: float, margin: float) -> int:
    """Fraction bits so that ``2^I > max_abs * margin`` with I integer bits (0 <= F <= 31)."""
    need = max_abs * margin
    if not math.isfinite(need):
        raise ValueError("a signal range is not finite")
    if need <= 0.0:
        return 31
    int_bits = math.floor(math.log2(need)) + 1
    return int(min(31, max(0, 31 - int_bits)))


def _absmax(values: Iterable[Any]) -> float:
    out = 0.0
    for v in values:
        arr = np.abs(np.asarray(v, dtype=float))
        if arr.size:
            out = max(out, float(np.max(arr)))
    return out


def _runs(runs_or_trace: Any) -> list[Any]:
    if isinstance(runs_or_trace, Mapping):
        return list(runs_or_trace.values())
    if isinstance(runs_or_trace, (list, tuple)):
        return list(runs_or_trace)
    return [runs_or_trace]


def _trace_of(run: Any) -> Any:
    return getattr(run, "trace", run)


def realistic_extremes(config: ControllerConfig, k_theta: float) -> dict[str, list[float]]:
    """Ranges of a realistic scenario that the paper's runs do not reach.

    Any swing below the fault limit (``swing_limit``) at any admitted rope length
    (``[rope_min, rope_max]``): a swing of amplitude ``th`` on a rope ``l`` peaks at
    ``dtheta = 2 sqrt(g / l) sin(th / 2)`` (energy of the pendulum), fastest at ``rope_min``,
    and ``l dtheta^2 <= 2 g (1 - cos th)`` at every length (the same energy). The damping
    term ``k_theta dtheta / cos theta`` then reaches ``k_theta dtheta / cos th`` on top of
    the acceleration limit, and the computed disturbance, the feedforward and its terms follow
    from these bounds term by term. (Default limit 0.35 rad, rope_min 0.02 m: 7.7 rad/s,
    1.7 m/s^2.)

    Parameters
    ----------
    config : ControllerConfig
        Limits and constants (swing_limit, rope range, gravity, axes).
    k_theta : float
        The largest swing-damping gain the formats must cover.

    Returns
    -------
    dict
        ``{quantity: [bounds]}`` for the quantities these extremes reach.

    Raises
    ------
    DesignError
        If ``swing_limit`` leaves ``1 / cos theta`` unbounded (``cos(swing_limit) <= 0``).
    """
    th, g = config.swing_limit, config.gravity
    s_lim, c_lim = math.sin(th), math.cos(th)
    if not c_lim > 1e-9:
        raise DesignError(f"swing_limit = {th} leaves 1/cos(theta) unbounded: no fixed-point "
                          "format covers the swing damping term; choose a physical limit "
                          "(default 0.35 rad)")
    rate = 2.0 * math.sqrt(g / config.rope_min) * math.sin(th / 2.0)
    l_rate2 = 2.0 * g * (1.0 - c_lim)
    travel, hoist = config.travel, config.hoist
    u_c = (travel.accel_max + k_theta * rate / c_lim, hoist.accel_max)
    # Eqs 4-5 term by term, |g C S| <= g |S|.
    bx_terms = [s_lim ** 2 * u_c[0], s_lim * u_c[1], s_lim * l_rate2, g * s_lim]
    bl_terms = [u_c[1], s_lim * u_c[0], l_rate2, g]
    out: dict[str, list[float]] = {
        "angle_rate": [rate],
        "acceleration": list(u_c) + [u_c[0] - travel.accel_max],
        "specific_force": bx_terms + bl_terms + [sum(bx_terms), sum(bl_terms)],
        "position": [config.rope_max * s_lim],
        "force": [], "velocity": [], "voltage": [],
    }
    for axis, u, bracket in ((travel, u_c[0], sum(bx_terms)), (hoist, u_c[1], sum(bl_terms))):
        fd = axis.c * config.mass * bracket + max(axis.alpha1, axis.alpha2)
        v = axis.speed_max + config.ts * u
        phi, gamma, lam = (1 - axis.a) / axis.b, config.ts / axis.b, axis.bd / axis.b
        out["force"].append(fd)
        out["velocity"] += [v, config.ts * u, axis.bd * fd]
        out["voltage"] += [phi * axis.speed_max, gamma * u, lam * fd,
                           phi * axis.speed_max + gamma * u + lam * fd]
    return out


def derive_formats(gains: Gains, runs_or_trace: Any, margin: float = 4.0) -> FixedFormats:
    """Derive the formats from double runs of an experiment.

    Parameters
    ----------
    gains : Gains
        The design (its configuration constants count too).
    runs_or_trace : dict of Run, list of Run, Run or Trace
        Double-precision runs (``paper_experiment(gains, "library", "double")``): every
        signal of every step, and every product the step forms from them.
    margin : float
        Headroom factor on every range.
    """
    runs = _runs(runs_or_trace)
    configs = [r.scenario.controller_config(gains) if hasattr(r, "scenario") else gains.config
               for r in runs]
    config = gains.config
    axes = (config.travel, config.hoist)
    ranges: dict[str, list[Any]] = {name: [] for name in _QUANTITIES}

    for run in runs:
        t = _trace_of(run)
        col = {name: np.asarray(t[name], dtype=float) for name in (
            "y_x", "y_l", "y_theta", "dtheta", "a_xr", "a_lr", "u_cx", "u_cl", "x_rm",
            "v_xrm", "l_rm", "v_lrm", "xhat_x", "xhat_vx", "xhat_l", "xhat_vl", "fd_hat_x",
            "fd_hat_l", "u_ff_x", "u_ff_l", "u_fb_x", "u_fb_l", "u_raw_x", "u_raw_l", "u_x",
            "u_l")}
        s, c = np.sin(col["y_theta"]), np.cos(col["y_theta"])
        rate, rate2 = col["dtheta"], col["dtheta"] ** 2
        per_axis = [
            ("x", axes[0], col["y_x"], col["x_rm"], col["v_xrm"], col["xhat_x"],
             col["xhat_vx"], col["u_cx"], col["fd_hat_x"], col["u_x"]),
            ("l", axes[1], col["y_l"], col["l_rm"], col["v_lrm"], col["xhat_l"],
             col["xhat_vl"], col["u_cl"], col["fd_hat_l"], col["u_l"]),
        ]
        ranges["angle"].append(col["y_theta"])
        ranges["angle_rate"].append(rate)
        ranges["acceleration"] += [col["a_xr"], col["a_lr"], col["u_cx"], col["u_cl"],
                                   col["u_cx"] - col["a_xr"]]
        ranges["force"] += [col["fd_hat_x"], col["fd_hat_l"]]
        ranges["voltage"] += [col[k] for k in ("u_ff_x", "u_ff_l", "u_fb_x", "u_fb_l",
                                               "u_raw_x", "u_raw_l", "u_x", "u_l")]
        g = config.gravity
        # Eqs 4-5: every term and partial sum of the brackets.
        bx_terms = [s * s * col["u_cx"], s * col["u_cl"], col["y_l"] * s * rate2, g * c * s]
        bl_terms = [col["u_cl"], s * col["u_cx"], col["y_l"] * rate2, g * c]
        bx = bx_terms[0] + bx_terms[1] - bx_terms[2] - bx_terms[3]
        bl = bl_terms[0] + bl_terms[1] - bl_terms[2] - bl_terms[3]
        ranges["specific_force"] += bx_terms + bl_terms + [bx, bl, bx_terms[0] + bx_terms[1],
                                                           bl_terms[0] + bl_terms[1]]
        ranges["position"].append(col["y_l"] * s)
        for _, axis, y, p_rm, v_rm, p_hat, v_hat, u_c, fd, u in per_axis:
            e = y - p_hat
            ranges["position"] += [y, p_rm, p_hat, e, p_rm - p_hat, config.ts * v_hat,
                                   axis.l_pos * e]
            ranges["velocity"] += [v_rm, v_hat, v_rm + config.ts * u_c, v_rm - v_hat,
                                   axis.a * v_hat, axis.b * u, axis.bd * fd, axis.l_vel * e,
                                   config.ts * u_c]
            phi, gamma, lam = (1 - axis.a) / axis.b, config.ts / axis.b, axis.bd / axis.b
            ranges["voltage"] += [axis.k_pos * (p_rm - p_hat), axis.k_vel * (v_rm - v_hat),
                                  phi * v_rm, gamma * u_c, lam * fd]

    # Configuration constants and the coefficients derived from them.
    k_theta = max(cfg.k_theta for cfg in configs) if configs else config.k_theta
    # What a realistic scenario reaches beyond the runs (swings up to the fault limit).
    for name, bounds in realistic_extremes(config, k_theta).items():
        ranges[name].append(np.asarray(bounds, dtype=float))
    # dtheta^2 follows the margin of dtheta (the square of the covered rate).
    rate_max = _absmax(ranges["angle_rate"])
    ranges["position"] += [config.rope_min, config.rope_max]
    ranges["velocity"] += [a.speed_max for a in axes]
    ranges["acceleration"] += [a.accel_max for a in axes]
    ranges["angle"].append(config.swing_limit)
    ranges["specific_force"].append(config.gravity)
    ranges["force"] += [v for a in axes for v in (a.alpha1, a.alpha2)]
    ranges["voltage"] += [a.u_max for a in axes]
    ranges["time"].append(config.ts)
    ranges["inv_time"] += [1.0 / config.ts, 1.0 / (config.n_correction // 2 * config.ts)]
    ranges["mass"].append(config.mass)
    ranges["force_scale"] += [a.c for a in axes]
    ranges["mass_c"] += [a.c * config.mass for a in axes]
    ranges["gain_pos"] += [a.k_pos for a in axes]
    ranges["gain_vel"] += [a.k_vel for a in axes]
    ranges["observer_pos"] += [a.l_pos for a in axes]
    ranges["observer_vel"] += [a.l_vel for a in axes]
    ranges["model_a"] += [a.a for a in axes]
    ranges["model_b"] += [a.b for a in axes]
    ranges["model_bd"] += [a.bd for a in axes]
    ranges["ff_phi"] += [(1 - a.a) / a.b for a in axes]
    ranges["ff_gamma"] += [config.ts / a.b for a in axes]
    ranges["ff_lambda"] += [a.bd / a.b for a in axes]
    ranges["k_theta"].append(k_theta)

    out: dict[str, QuantityRange] = {}
    for name in _QUANTITIES:
        if name in _EXACT:
            out[name] = QuantityRange(_EXACT[name], _frac_bits(_EXACT[name], 1.0))
        elif name == "angle_rate2":
            covered = (rate_max * margin) ** 2
            out[name] = QuantityRange(rate_max ** 2, _frac_bits(covered, 1.0))
        else:
            m = _absmax(ranges[name])
            out[name] = QuantityRange(m, _frac_bits(m, margin))
    return FixedFormats(margin=margin, **out)


def _camel(name: str) -> str:
    return "k" + "".join(part.capitalize() for part in name.split("_"))


# Header names of the quantities (numerics.hpp spells KTheta, FfPhi, ...).
_CPP_NAME = {name: _camel(name) for name in _QUANTITIES}
_CPP_NAME["k_theta"] = "kKTheta"


def render_formats_header(formats: FixedFormats, name: str = "PaperFormats",
                          alias: str = "PaperFixed",
                          guard: str = "CRANE_SERVO_FIXED_FORMATS_PAPER_HPP") -> str:
    """Return the C++ header defining ``struct <name>`` and ``using <alias> = FixedPoint<...>``.

    Only the bits and the power-of-two ranges are written (no raw maxima), so the text does
    not change with numeric noise in the run it was derived from.
    """
    rows = []
    for q in _QUANTITIES:
        r: QuantityRange = getattr(formats, q)
        bits = r.frac_bits
        covered = 2.0 ** (31 - bits)
        rows.append(f"    // {_QUANTITIES[q]}\n"
                    f"    // Q{31 - bits}.{bits}: |x| < 2^{31 - bits} = {covered:g}, "
                    f"LSB 2^-{bits} = {2.0 ** -bits:.3g}\n"
                    f"    static constexpr int {_CPP_NAME[q]} = {bits};")
    body = "\n".join(rows)
    return f"""// Generated by crane_servo.design.fixed_formats. Do not edit: run
// `python -m crane_servo.experiments.paper_formats` (tests/python/test_fixed.py checks it).
//
// Fixed-point formats of the controller per quantity (numerics.hpp), derived from the double
// runs of the paper's experiment (k_theta = 0.2 and 0, four trips each), the configuration
// constants and the realistic extremes of its limits (any swing below swing_limit at any rope
// length, fixed_formats.realistic_extremes): integer bits I with
// 2^I > max|value| * {formats.margin:g} (margin), fraction F = 31 - I (at most 31).
#ifndef {guard}
#define {guard}

#include "crane_servo/numerics.hpp"

namespace crane_servo {{

struct {name} {{
{body}
}};

// The controller type: ServoController<{alias}>; the C ABI's cs_*_q functions.
using {alias} = FixedPoint<{name}>;

}}  // namespace crane_servo

#endif  // {guard}
"""
