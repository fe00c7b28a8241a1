"""Gain design: discretization, state feedback, observer and feedforward, with their checks.

The design follows the paper's Section III as ``docs/paper_readings.md`` reads it:

* the velocity loop of eqs (7)-(8) is discretized by zero-order hold
  (``scipy.signal.cont2discrete``), the position row as the paper writes it,
  ``x(k+1) = x(k) + Ts v(k)`` (eq 12);
* ``K_i`` by ``scipy.signal.place_poles`` at the paper's poles, per axis;
* ``L_i`` as the steady-state *predictor* Kalman gain (``scipy.linalg.solve_discrete_are``),
  because eq (16) corrects the prediction ``x_hat(k+1)`` with the innovation at ``k``;
* the feedforward matrices of eq (20).

Noise choices of the Kalman design (per axis):

* measurement noise ``R = q^2 / 12``, the variance of encoder quantization with resolution
  ``q = 2 pi R_p / counts``;
* process noise only on the velocity state, ``Q = diag(0, (bd * sigma_fd)^2)``: the computed
  disturbance is uncertain by about one Coulomb-friction level (its sign near zero speed and
  its size are the least known part of the model), so ``sigma_fd = max(alpha1, alpha2)``
  unless given. With Table I this puts the observer poles near 0.35 (travel) and 0.25
  (hoist), faster than the loop's 0.62 / 0.73 as the paper requires.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal

from ..types.config import AxisConfig, ControllerConfig
from ..errors import ConfigError, DesignError
from ..validation import finite, flag, positive
from ..model.params import AxisParams, AxisTrajectory, CraneParams, Trajectories, paper_crane, \
    paper_trajectories

__all__ = ["DesignSettings", "AxisGains", "Gains", "design", "discretize_axis",
           "predictor_kalman_gain"]

#: Tolerance on ``eig(A - B K)`` against the requested poles.
POLE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class DesignSettings:
    """Choices of the designer that are not crane parameters.

    Attributes
    ----------
    travel_poles, hoist_poles : tuple of float
        Closed-loop poles of ``A_i - B_i K_i`` (paper: [0.62 0.88], [0.73 0.74]).
    k_theta : float
        Swing-damping gain [m/s] (paper: 0.2).
    enforce_passivity : bool
        Refuse ``k_theta < 1.5 |v_l|max`` (theorem condition iv).
    sigma_fd : tuple of float or None
        Disturbance uncertainty of the Kalman design per axis; ``None`` takes
        ``max(alpha1, alpha2)`` of the axis.
    rope_min, rope_max : float
        Valid rope-length range [m].
    swing_limit : float
        Fault threshold on ``|theta|`` [rad]; default 0.35 (about 20 deg), the C++
        ``crane_servo::kDefaultSwingLimit`` (``config.hpp`` says why): 4x the largest swing of
        normal work, where ``1 / cos`` is still 1.065, and covered by the fixed-point formats.
    """

    travel_poles: tuple[float, float] = (0.62, 0.88)
    hoist_poles: tuple[float, float] = (0.73, 0.74)
    k_theta: float = 0.2
    enforce_passivity: bool = True
    sigma_fd: tuple[float, float] | None = None
    rope_min: float = 0.02
    rope_max: float = 0.60
    swing_limit: float = 0.35

    def __post_init__(self) -> None:
        for name in ("travel_poles", "hoist_poles"):
            poles = getattr(self, name)
            if not isinstance(poles, (tuple, list)) or len(poles) != 2:
                raise ConfigError(f"DesignSettings.{name} must be two poles, got {poles!r:.60}")
            for i, p in enumerate(poles):  # inside the unit circle: design() checks
                finite(f"DesignSettings.{name}[{i}]", p)
        positive("DesignSettings.k_theta", self.k_theta, allow_zero=True)
        flag("DesignSettings.enforce_passivity", self.enforce_passivity)
        if self.sigma_fd is not None:
            if not isinstance(self.sigma_fd, (tuple, list)) or len(self.sigma_fd) != 2:
                raise ConfigError(f"DesignSettings.sigma_fd must be None or two numbers, got "
                                  f"{self.sigma_fd!r:.60}")
            for i, v in enumerate(self.sigma_fd):
                positive(f"DesignSettings.sigma_fd[{i}]", v)
        rope_min = positive("DesignSettings.rope_min", self.rope_min)
        if not positive("DesignSettings.rope_max", self.rope_max) > rope_min:
            raise ConfigError(f"DesignSettings.rope_max must be > rope_min, got "
                              f"{self.rope_max} <= {self.rope_min}")
        if not 0 < positive("DesignSettings.swing_limit", self.swing_limit) <= np.pi / 2:
            raise ConfigError(f"DesignSettings.swing_limit must be in (0, pi/2], got "
                              f"{self.swing_limit}")


@dataclass(frozen=True)
class AxisGains:
    """Designed matrices of one axis (eqs 12, 13, 16, 20).

    Attributes
    ----------
    name : str
        ``"travel"`` or ``"hoist"``.
    a, b, bd : float
        ZOH velocity model coefficients.
    A, B, Wd, C : numpy.ndarray
        Eq (12): 2x2, 2x1, 2x1, 1x2.
    K : numpy.ndarray
        1x2 state-feedback gain.
    L : numpy.ndarray
        2x1 predictor observer gain.
    Phi : numpy.ndarray
        1x2 feedforward row of eq (20).
    gamma, lam : float
        Feedforward scalars of eq (20).
    poles, closed_loop_poles, observer_poles : numpy.ndarray
        Requested and achieved eigenvalues of ``A - B K``, and of ``A - L C``.
    Q, R : numpy.ndarray
        Noise covariances of the Kalman design.
    """

    name: str
    a: float
    b: float
    bd: float
    A: np.ndarray
    B: np.ndarray
    Wd: np.ndarray
    C: np.ndarray
    K: np.ndarray
    L: np.ndarray
    Phi: np.ndarray
    gamma: float
    lam: float
    poles: np.ndarray
    closed_loop_poles: np.ndarray
    observer_poles: np.ndarray
    Q: np.ndarray
    R: np.ndarray

    def to_dict(self) -> dict[str, Any]:
        """Return the gains as JSON-ready data (complex poles as [re, im] pairs)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                if np.iscomplexobj(value):
                    value = [[float(z.real), float(z.imag)] for z in value.ravel()]
                else:
                    value = value.tolist()
            out[f.name] = value
        return out


@dataclass(frozen=True)
class Gains:
    """The whole design: both axes, the constants, and the controller configuration.

    Attributes
    ----------
    ts : float
        Sample time [s].
    travel, hoist : AxisGains
        Per-axis matrices.
    k_theta : float
        Swing-damping gain.
    config : ControllerConfig
        What the controller (library, twin, firmware) is configured with.
    crane : CraneParams
        The crane model the design used.
    trajectories : Trajectories
        Table III values the limits and timing came from.
    settings : DesignSettings
        The designer's choices.
    provenance : dict or None
        Where the model came from (``crane_file``, ``crane_sha256``) when it was read from a
        crane file (:mod:`crane_servo.files.crane`); recorded in gains.json and the header.
    """

    ts: float
    travel: AxisGains
    hoist: AxisGains
    k_theta: float
    config: ControllerConfig
    crane: CraneParams
    trajectories: Trajectories
    settings: DesignSettings = field(default_factory=DesignSettings)
    provenance: dict[str, str] | None = None

    def axes(self) -> tuple[AxisGains, AxisGains]:
        """Return ``(travel, hoist)``."""
        return (self.travel, self.hoist)

    def block_diag(self, name: str) -> np.ndarray:
        """Return a block-diagonal matrix of the paper, e.g. ``"K"`` or ``"A"`` (4x4 / 2x4)."""
        return scipy.linalg.block_diag(getattr(self.travel, name), getattr(self.hoist, name))

    def to_dict(self) -> dict[str, Any]:
        """Return everything as JSON-ready data."""
        return {
            "ts": self.ts,
            "k_theta": self.k_theta,
            "travel": self.travel.to_dict(),
            "hoist": self.hoist.to_dict(),
            "config": self.config.to_dict(),
            "crane": dataclasses.asdict(self.crane),
            "trajectories": dataclasses.asdict(self.trajectories),
            "settings": dataclasses.asdict(self.settings),
            **({"provenance": dict(self.provenance)} if self.provenance else {}),
        }

    def to_json(self, path: str | Path | None = None) -> str:
        """Return the design as JSON text, and write it to ``path`` if given.

        Raises
        ------
        DesignError
            If a value is not finite (JSON has no NaN or infinity).
        """
        try:
            text = json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"
        except ValueError:
            raise DesignError(f"{_nonfinite_path(self.to_dict())} is not finite: the design "
                              f"is not written as JSON") from None
        if path is not None:
            Path(path).write_text(text)
        return text

    def summary(self) -> str:
        """Return a short human-readable table of gains and poles."""
        lines = [f"Ts = {self.ts:g} s, k_theta = {self.k_theta:g} m/s"]
        for g in self.axes():
            lines += [
                f"{g.name:>6}: a = {g.a:.6f}  b = {g.b:.6e}  bd = {g.bd:.6f}",
                f"        K = [{g.K[0, 0]:.4f}, {g.K[0, 1]:.4f}]"
                f"   L = [{g.L[0, 0]:.6f}, {g.L[1, 0]:.4f}]",
                f"        Phi = [0, {g.Phi[0, 1]:.4f}]  gamma = {g.gamma:.4f}"
                f"  lambda = {g.lam:.4f}",
                f"        eig(A-BK) = {_fmt_poles(g.closed_loop_poles)}"
                f"   eig(A-LC) = {_fmt_poles(g.observer_poles)}",
            ]
        return "\n".join(lines)


def _nonfinite_path(data: Any, path: str = "") -> str:
    """Return the dotted path of the first non-finite number in nested JSON-ready data."""
    items = data.items() if isinstance(data, dict) else enumerate(data) \
        if isinstance(data, (list, tuple)) else ()
    for key, value in items:
        sub = f"{path}.{key}" if isinstance(key, str) else f"{path}[{key}]"
        if isinstance(value, float) and not np.isfinite(value):
            return sub.lstrip(".")
        found = _nonfinite_path(value, sub)
        if found:
            return found
    return "" if path else "a value"


def _fmt_poles(poles: np.ndarray) -> str:
    return "[" + ", ".join(f"{complex(p).real:.4f}" + (f"{complex(p).imag:+.4f}j"
                                                       if abs(complex(p).imag) > 1e-12 else "")
                           for p in poles) + "]"


def discretize_axis(axis: AxisParams, ts: float) -> tuple[float, float, float]:
    """Zero-order-hold discretization of the velocity loop ``J v' + B v = K u - f_d``.

    Parameters
    ----------
    axis : AxisParams
        Table I row.
    ts : float
        Sample time [s].

    Returns
    -------
    a, b, bd : float
        ``v(k+1) = a v(k) + b u(k) - bd f_d(k)``.
    """
    ad, bd_mat, _, _, _ = scipy.signal.cont2discrete(
        (np.array([[-axis.B / axis.J]]), np.array([[axis.K / axis.J, -1.0 / axis.J]]),
         np.array([[1.0]]), np.zeros((1, 2))), ts, method="zoh")
    return float(ad[0, 0]), float(bd_mat[0, 0]), float(-bd_mat[0, 1])


def predictor_kalman_gain(A: np.ndarray, C: np.ndarray, Q: np.ndarray,
                          R: np.ndarray) -> np.ndarray:
    """Steady-state Kalman gain of the predictor form ``x(k+1) = A x + ... + L (y - C x)``.

    Parameters
    ----------
    A, C : numpy.ndarray
        System and output matrices.
    Q, R : numpy.ndarray
        Process and measurement noise covariances.

    Returns
    -------
    numpy.ndarray
        ``L = A P C^T (C P C^T + R)^-1`` with ``P`` the stabilizing DARE solution.

    Notes
    -----
    The last bits of scipy's DARE solution depend on the BLAS kernel the machine picks (the
    pencil is badly scaled: R is the encoder's q^2/12). With one output, the solution is
    refined by the Riccati recursion in ``numpy.longdouble`` (numpy's own loops, no BLAS)
    until it stops changing, so the gain is the DARE's to within long double rounding and
    rounds to the same double on every machine (:func:`_refine_filter_dare`).
    """
    A = np.array(A, ndmin=2, dtype=float)
    C = np.array(C, ndmin=2, dtype=float)
    Q = np.array(Q, ndmin=2, dtype=float)
    R = np.array(R, ndmin=2, dtype=float)
    P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R)
    if C.shape[0] == 1:
        return _refine_filter_dare(A, C, Q, R, P)
    S = C @ P @ C.T + R
    return A @ P @ C.T @ scipy.linalg.inv(S)


def _refine_filter_dare(A: np.ndarray, C: np.ndarray, Q: np.ndarray, R: np.ndarray,
                        P: np.ndarray, max_steps: int = 200) -> np.ndarray:
    """The predictor gain of one output, the DARE solution ``P`` refined in long double.

    ``P <- A P A^T - A P C^T (C P C^T + R)^-1 C P A^T + Q`` contracts near the stabilizing
    solution with the observer poles' squared modulus (0.13 for the paper's travel), so a
    start within 1e-13 reaches long double's 1e-19 in a few steps; the loop stops when a step
    changes nothing beyond a few long double ulps.
    """
    ld = np.longdouble
    A_, C_, Q_, R_ = (np.asarray(m, dtype=ld) for m in (A, C, Q, R))
    P_ = np.asarray(P, dtype=ld)
    tiny = 8 * np.finfo(ld).eps
    for _ in range(max_steps):
        APC = A_ @ P_ @ C_.T
        S = (C_ @ P_ @ C_.T + R_)[0, 0]
        nxt = A_ @ P_ @ A_.T - (APC @ APC.T) / S + Q_
        nxt = (nxt + nxt.T) / 2
        done = np.max(np.abs(nxt - P_)) <= tiny * np.max(np.abs(nxt))
        P_ = nxt
        if done:
            break
    L = (A_ @ P_ @ C_.T) / (C_ @ P_ @ C_.T + R_)[0, 0]
    return np.asarray(L, dtype=float)


def _design_axis(name: str, axis: AxisParams, ts: float, poles: tuple[float, float],
                 resolution: float, sigma_fd: float) -> AxisGains:
    a, b, bd = discretize_axis(axis, ts)
    A = np.array([[1.0, ts], [0.0, a]])
    B = np.array([[0.0], [b]])
    Wd = np.array([[0.0], [-bd]])
    C = np.array([[1.0, 0.0]])

    requested = np.array(poles, dtype=float)
    if np.any(np.abs(requested) >= 1.0):
        raise DesignError(f"{name}: requested poles {poles} are not inside the unit circle")
    K = scipy.signal.place_poles(A, B, requested).gain_matrix
    achieved = np.linalg.eigvals(A - B @ K)
    if not np.allclose(np.sort_complex(achieved), np.sort_complex(requested.astype(complex)),
                       atol=POLE_TOLERANCE, rtol=0.0):
        raise DesignError(f"{name}: eig(A - B K) = {achieved} differs from {requested}")

    R = np.array([[resolution ** 2 / 12.0]])
    Q = np.diag([0.0, (bd * sigma_fd) ** 2])
    L = predictor_kalman_gain(A, C, Q, R)
    observer = np.linalg.eigvals(A - L @ C)
    slowest_observer = float(np.max(np.abs(observer)))
    fastest_loop = float(np.min(np.abs(achieved)))
    if slowest_observer >= fastest_loop:
        raise DesignError(
            f"{name}: observer poles |{slowest_observer:.4f}| are not faster than the "
            f"closed-loop poles (smallest modulus {fastest_loop:.4f}); raise sigma_fd")

    Phi = np.array([[0.0, (1.0 - a) / b]])
    return AxisGains(name=name, a=a, b=b, bd=bd, A=A, B=B, Wd=Wd, C=C, K=K, L=L, Phi=Phi,
                     gamma=ts / b, lam=bd / b, poles=requested, closed_loop_poles=achieved,
                     observer_poles=observer, Q=Q, R=R)


def _axis_config(g: AxisGains, axis: AxisParams, traj: AxisTrajectory,
                 u_max: float) -> AxisConfig:
    return AxisConfig(a=g.a, b=g.b, bd=g.bd, k_pos=float(g.K[0, 0]), k_vel=float(g.K[0, 1]),
                      l_pos=float(g.L[0, 0]), l_vel=float(g.L[1, 0]), c=axis.c,
                      alpha1=axis.alpha1, alpha2=axis.alpha2, u_max=u_max,
                      accel_max=traj.accel, speed_max=traj.speed)


def design(crane: CraneParams | None = None, trajectories: Trajectories | None = None,
           settings: DesignSettings | None = None) -> Gains:
    """Design the servo controller for a crane.

    Parameters
    ----------
    crane : CraneParams, optional
        The controller's model of the crane; Table I by default.
    trajectories : Trajectories, optional
        Trajectory limits and timing; Table III by default.
    settings : DesignSettings, optional
        Poles, k_theta and the other choices; the paper's by default.

    Returns
    -------
    Gains
        Matrices, poles and the :class:`ControllerConfig` to run.

    Raises
    ------
    DesignError
        If ``eig(A - B K)`` misses the requested poles, the observer is not faster than the
        loop, or ``k_theta < 1.5 |v_l|max`` while ``settings.enforce_passivity``.
    """
    crane = paper_crane() if crane is None else crane
    trajectories = paper_trajectories() if trajectories is None else trajectories
    settings = DesignSettings() if settings is None else settings
    for name, value, cls in (("crane", crane, CraneParams),
                             ("trajectories", trajectories, Trajectories),
                             ("settings", settings, DesignSettings)):
        if not isinstance(value, cls):
            raise ConfigError(f"design(): {name} must be {cls.__name__}, got "
                              f"{type(value).__name__}")
    try:
        return _design(crane, trajectories, settings)
    except (np.linalg.LinAlgError, ValueError, ZeroDivisionError, OverflowError) as exc:
        if isinstance(exc, ConfigError):
            raise
        # An extreme but finite parameter set that scipy cannot design for.
        raise DesignError(f"the design failed for these parameters: {exc}") from None


def _design(crane: CraneParams, trajectories: Trajectories,
            settings: DesignSettings) -> Gains:
    ts = trajectories.timing.ts

    v_l_max = trajectories.hoist.speed
    if settings.enforce_passivity and settings.k_theta < 1.5 * v_l_max:
        raise DesignError(
            f"k_theta = {settings.k_theta} breaks theorem condition iv: it must be >= "
            f"1.5 |v_l|max = {1.5 * v_l_max!r} (set enforce_passivity=False to allow it)")

    sigmas = settings.sigma_fd or tuple(max(ax.alpha1, ax.alpha2) for ax in crane.axes())
    res_x, res_l, _ = crane.resolution
    travel = _design_axis("travel", crane.travel, ts, settings.travel_poles, res_x, sigmas[0])
    hoist = _design_axis("hoist", crane.hoist, ts, settings.hoist_poles, res_l, sigmas[1])

    config = ControllerConfig(
        ts=ts, mass=crane.mass, gravity=crane.gravity, k_theta=settings.k_theta,
        rope_min=settings.rope_min, rope_max=settings.rope_max,
        swing_limit=settings.swing_limit, n_final=trajectories.timing.n_final,
        n_correction=trajectories.timing.n_correction,
        enforce_passivity=settings.enforce_passivity,
        travel=_axis_config(travel, crane.travel, trajectories.travel, crane.u_max),
        hoist=_axis_config(hoist, crane.hoist, trajectories.hoist, crane.u_max),
    )
    from ..types.config_rules import validate_config  # the controller's own rules
    try:
        validate_config(config)
    except ConfigError as exc:
        raise DesignError(f"the designed configuration is not valid: {exc}") from None
    return Gains(ts=ts, travel=travel, hoist=hoist, k_theta=settings.k_theta, config=config,
                 crane=crane, trajectories=trajectories, settings=settings)
