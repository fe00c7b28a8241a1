"""Discrete LQR on the linearised travel + swing model: the ``lqr`` baseline.

Model (travel axis of eq 7 with the swing force of eq 4 linearised, ``f_dx ~ -c m g theta``
plus Coulomb friction, and the pendulum of eq 6 linearised at rest with the trolley as pivot,
``l theta'' = -(x'' + g theta)``), state ``[x, v_x, theta, omega]``, input the travel voltage::

    x' = v,   v' = (-B v + K u + c m g theta) / J,   theta' = omega,
    omega' = -(v' + g theta) / l

taken from the controller's own discrete model (``a, b, bd`` give ``B/J, K/J, 1/J``) and
discretised with a zero-order hold for a table of rope lengths. The gain is
``K = dlqr(A, B, Q, R)`` with Bryson's rule: ``Q = diag(1/e_i^2)``, ``R = 1/u_e^2`` for the
errors one accepts (:class:`LqrSettings`); the state comes from a steady-state predictor
Kalman filter on the same model fed the trolley encoder and the measured swing. Gains and
matrices are interpolated linearly in the measured rope length. The control is
``u_x = u_ff + K [x_rm - x_hat, v_xrm - v_hat, -theta_hat, -omega_hat]`` with the paper's
feedforward of the reference (eq 19, friction only); the hoist stays on the paper's loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from ...types.config import ControllerConfig, Fault, Status
from ...design.gains import predictor_kalman_gain
from ...errors import ConfigError, DesignError
from .common import MovingController, PaperAxis, measurement_faults, signals_dict, state_flags
from .reference import MoveReference

__all__ = ["LqrSettings", "LqrDesign", "travel_swing_model", "design_lqr", "LqrTravel",
           "LqrController"]


@dataclass(frozen=True)
class LqrSettings:
    """Bryson's-rule weights and the observer's noise (all > 0).

    Attributes
    ----------
    x_err, v_err : float
        Accepted trolley position [m] and speed [m/s] errors (x: one encoder count).
    theta_err, omega_err : float
        Accepted swing [rad] and swing rate [rad/s] (theta: one encoder count).
    u_err : float
        Accepted voltage [V].
    v_noise, omega_noise : float
        Process noise per sample on the trolley speed [m/s] and the swing rate [rad/s].
    lengths : int
        Rope lengths of the gain table (uniform in sqrt(l) over [rope_min, rope_max]).
    x_resolution, theta_resolution : float
        Encoder quanta of x [m] and theta [rad] (measurement noise ``q^2 / 12``); default
        the paper's 4096 counts per revolution (``CraneParams.resolution``).
    """

    x_err: float = 2 * math.pi * 37.5e-3 / 4096
    v_err: float = 0.01
    theta_err: float = 2 * math.pi / 4096
    omega_err: float = 0.01
    u_err: float = 10.0
    v_noise: float = 2.0e-4
    omega_noise: float = 2.0e-3
    lengths: int = 16
    x_resolution: float = 2 * math.pi * 37.5e-3 / 4096
    theta_resolution: float = 2 * math.pi / 4096

    def __post_init__(self) -> None:
        for f in ("x_err", "v_err", "theta_err", "omega_err", "u_err", "v_noise",
                  "omega_noise", "x_resolution", "theta_resolution"):
            value = getattr(self, f)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ConfigError(f"LqrSettings.{f} must be > 0, got {value!r:.60}")
        if not isinstance(self.lengths, int) or self.lengths < 2:
            raise ConfigError(f"LqrSettings.lengths must be an int >= 2, got {self.lengths!r}")


@dataclass(frozen=True)
class LqrDesign:
    """Gain table of the LQR baseline, one row per rope length.

    Attributes
    ----------
    lengths : numpy.ndarray
        Rope lengths [m], increasing, shape (n,).
    A, B : numpy.ndarray
        Discrete model per length, shapes (n, 4, 4), (n, 4).
    K : numpy.ndarray
        LQR gains, shape (n, 4): ``u = -K x`` on the model.
    L : numpy.ndarray
        Predictor observer gains, shape (n, 4, 2), measurements ``[x, theta]``.
    settings : LqrSettings
        The weights used.
    """

    lengths: np.ndarray
    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    L: np.ndarray
    settings: LqrSettings = field(default_factory=LqrSettings)

    def at(self, rope: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(A, B, K, L)`` interpolated at rope length ``rope`` (clamped to the table)."""
        lengths = self.lengths
        i = int(np.clip(np.searchsorted(lengths, rope) - 1, 0, len(lengths) - 2))
        s = float(np.clip((rope - lengths[i]) / (lengths[i + 1] - lengths[i]), 0.0, 1.0))
        return tuple((1.0 - s) * m[i] + s * m[i + 1]  # type: ignore[return-value]
                     for m in (self.A, self.B, self.K, self.L))


def travel_swing_model(config: ControllerConfig, rope: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete (ZOH) travel + swing model ``(A, B)`` at rope length ``rope`` [m]."""
    ax, ts = config.travel, float(config.ts)
    damping = -math.log(ax.a) / ts            # B/J
    per_volt = ax.b * damping / (1.0 - ax.a)  # K/J
    inv_j = ax.bd * damping / (1.0 - ax.a)    # 1/J
    swing_force = inv_j * ax.c * config.mass * config.gravity  # c m g / J
    g = float(config.gravity)
    a_c = np.array([[0.0, 1.0, 0.0, 0.0],
                    [0.0, -damping, swing_force, 0.0],
                    [0.0, 0.0, 0.0, 1.0],
                    [0.0, damping / rope, -(swing_force + g) / rope, 0.0]])
    b_c = np.array([0.0, per_volt, 0.0, -per_volt / rope])
    # ZOH through the block exponential of [[A, B], [0, 0]]
    block = np.zeros((5, 5))
    block[:4, :4], block[:4, 4] = a_c * ts, b_c * ts
    e = scipy.linalg.expm(block)
    return e[:4, :4], e[:4, 4]


def design_lqr(config: ControllerConfig, settings: LqrSettings | None = None) -> LqrDesign:
    """Design the LQR gain table for a controller configuration.

    Raises
    ------
    DesignError
        If a closed loop or an observer of the table is not stable.
    """
    s = settings or LqrSettings()
    q = np.diag([1 / s.x_err ** 2, 1 / s.v_err ** 2, 1 / s.theta_err ** 2, 1 / s.omega_err ** 2])
    r = np.array([[1 / s.u_err ** 2]])
    roots = np.linspace(math.sqrt(config.rope_min), math.sqrt(config.rope_max), s.lengths)
    lengths = roots ** 2
    c_out = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    qn = np.diag([0.0, s.v_noise ** 2, 0.0, s.omega_noise ** 2])
    rn = np.diag([s.x_resolution ** 2 / 12, s.theta_resolution ** 2 / 12])
    mats: dict[str, list[np.ndarray]] = {"A": [], "B": [], "K": [], "L": []}
    for rope in lengths:
        a, b = travel_swing_model(config, float(rope))
        p = scipy.linalg.solve_discrete_are(a, b[:, None], q, r)
        k = np.linalg.solve(r + b[None, :] @ p @ b[:, None], b[None, :] @ p @ a)[0]
        obs = predictor_kalman_gain(a, c_out, qn, rn)
        for name, m in (("closed loop", a - np.outer(b, k)), ("observer", a - obs @ c_out)):
            radius = float(np.abs(np.linalg.eigvals(m)).max())
            if not radius < 1.0:
                raise DesignError(f"LQR design: {name} at l = {rope:.3f} m not stable "
                                  f"(spectral radius {radius:.6f})")
        for name, m in (("A", a), ("B", b), ("K", k), ("L", obs)):
            mats[name].append(m)
    return LqrDesign(lengths, np.array(mats["A"]), np.array(mats["B"]), np.array(mats["K"]),
                     np.array(mats["L"]), settings=s)


class LqrTravel:
    """The travel law of the LQR baseline in Python (the twin of ``lqr_travel.hpp``).

    Parameters
    ----------
    design : LqrDesign
        Gain table.
    axis : PaperAxis
        The travel axis's feedforward constants and friction model.
    """

    def __init__(self, design: LqrDesign, axis: PaperAxis) -> None:
        self.design, self.axis = design, axis
        self.estimate = np.zeros(4)

    def reset(self, x0: float) -> None:
        """Estimate ``[x0, 0, 0, 0]``."""
        self.estimate = np.array([float(x0), 0.0, 0.0, 0.0])

    def step(self, x_r: float, v_r: float, a_r: float, y_x: float, y_l: float,
             y_theta: float) -> tuple[float, float, float, float, float]:
        """``(u_ff, u_fb, u_raw, u, friction)`` of one step; the estimate advances."""
        tx, x_hat = self.axis, self.estimate
        a, b, k, obs = self.design.at(y_l)
        fric = tx.friction(v_r + tx.ts * a_r)
        u_ff = tx.phi * v_r + tx.gamma * a_r + tx.lam * fric
        error = np.array([x_r - x_hat[0], v_r - x_hat[1], -x_hat[2], -x_hat[3]])
        u_fb = float(k @ error)
        u_raw = u_ff + u_fb
        u = tx.saturate(u_raw)
        # the travel + swing model fed the applied voltage less the friction
        innovation = np.array([y_x - x_hat[0], y_theta - x_hat[2]])
        self.estimate = a @ x_hat + b * (u - tx.lam * fric) + obs @ innovation
        return u_ff, u_fb, u_raw, u, fric


class LqrController(MovingController):
    """The LQR baseline as a closed-loop Controller (Python).

    Parameters
    ----------
    config : ControllerConfig
        The paper's design: its travel model and limits, its hoist loop.
    design : LqrDesign, optional
        Gain table; default :func:`design_lqr` of ``config``.
    backend : {"python", "library"}
        The travel law in Python (:class:`LqrTravel`) or in C++ (``lqr_travel.hpp``); the
        hoist's paper loop runs in Python either way.
    """

    def __init__(self, config: ControllerConfig, design: LqrDesign | None = None,
                 backend: str = "python") -> None:
        self._config = config
        self.design = design or design_lqr(config)
        tx = PaperAxis(config.travel, config.ts)
        if backend == "python":
            self._law: Any = LqrTravel(self.design, tx)
        elif backend == "library":
            from .binding import LibraryLqrTravel
            self._law = LibraryLqrTravel(self.design, phi=tx.phi, gamma=tx.gamma, lam=tx.lam,
                                         alpha1=config.travel.alpha1,
                                         alpha2=config.travel.alpha2,
                                         u_max=config.travel.u_max, ts=config.ts)
        else:
            raise ConfigError(f"unknown backend {backend!r:.60} (library or python)")
        self._hl = PaperAxis(config.hoist, config.ts)
        self._reference = MoveReference(config)
        self.reset(0.0, 0.0)

    def reset(self, x0: float, l0: float) -> None:
        """Estimates and reference at ``(x0, l0)``, no swing, faults cleared."""
        self._law.reset(x0)
        self._hl.reset(l0)
        self._reference.reset(x0, l0)
        self._faults = 0
        self._status = Status.OK

    def step(self, y_x: float, y_l: float, y_theta: float) -> tuple[np.ndarray, dict[str, Any]]:
        """One step: LQR on the travel, the paper's loop on the hoist."""
        cfg, hl = self._config, self._hl
        y_x, y_l, y_theta = float(y_x), float(y_l), float(y_theta)
        r = self._reference.sample()
        faults = self._faults | measurement_faults(cfg, y_x, y_l, y_theta)
        if faults:
            self._faults = faults | (int(Fault.LATCHED) if self._faults else 0)
            self._status = Status.FAULT
            return np.zeros(2), signals_dict(
                sample=r.sample, phase=int(r.phase), faults=self._faults,
                flags=state_flags(r.phase, False, False), y_x=y_x, y_l=y_l, y_theta=y_theta,
                x_rm=r.x_rm, v_xrm=r.v_xrm, l_rm=r.l_rm, v_lrm=r.v_lrm)
        x_hat = np.array(self._law.estimate)  # the estimate this step uses
        u_ff_x, u_fb_x, u_raw_x, u_x, fric_x = self._law.step(r.x_rm, r.v_xrm, r.a_xr, y_x, y_l,
                                                              y_theta)
        # hoist: the paper's loop, computed disturbance with the observer's swing rate
        s, c = math.sin(y_theta), math.cos(y_theta)
        omega = float(x_hat[3])
        fd_l = (hl.axis.c * cfg.mass * (r.a_lr + s * r.a_xr - y_l * omega * omega
                                        - cfg.gravity * c)
                + hl.friction(r.v_lrm + cfg.ts * r.a_lr))
        u_ff_l, u_fb_l, u_raw_l = hl.voltages(r.l_rm, r.v_lrm, r.a_lr, fd_l)
        u_l = hl.saturate(u_raw_l)
        signals = signals_dict(
            sample=r.sample, phase=int(r.phase), faults=0,
            flags=state_flags(r.phase, u_x != u_raw_x, u_l != u_raw_l),
            y_x=y_x, y_l=y_l, y_theta=y_theta, dtheta=omega,
            a_xr=r.a_xr, a_lr=r.a_lr, u_cx=r.a_xr, u_cl=r.a_lr,
            x_rm=r.x_rm, v_xrm=r.v_xrm, l_rm=r.l_rm, v_lrm=r.v_lrm,
            xhat_x=float(x_hat[0]), xhat_vx=float(x_hat[1]), xhat_l=hl.p_hat,
            xhat_vl=hl.v_hat, fd_hat_x=fric_x, fd_hat_l=fd_l,
            u_ff_x=u_ff_x, u_ff_l=u_ff_l, u_fb_x=u_fb_x, u_fb_l=u_fb_l,
            u_raw_x=u_raw_x, u_raw_l=u_raw_l, u_x=u_x, u_l=u_l)
        hl.update(y_l, u_l, fd_l)
        self._reference.advance()
        self._status = Status.OK
        return np.array([u_x, u_l]), signals
