"""Design of the enhanced mode (docs/enhanced_mode.md): swing observer, swing regulator and
disturbance-augmented axis observers, from the same crane model as the paper's design.

* Swing observer: the linearised pendulum ``l theta'' = -g theta - a_x - 2 l' theta'``
  driven by the commanded trolley acceleration and the measured rope length, in
  current-estimator form; its gain is the steady-state Kalman gain at the nominal rope length
  with the angle encoder's quantisation as measurement noise (``q^2 / 12``) and an
  uncertain trolley acceleration as process noise.
* Swing regulator: a discrete LQR on ``[excursion, excursion rate, theta, omega]`` with the
  added trolley acceleration as input, at the nominal rope length (the excursion is the
  reference model's distance from the planned trajectory, so the regulator always returns the
  reference to the plan: damping can stay on through t_p without spoiling the final position).
* Axis observers with a constant-disturbance state: ``v(k+1) = a v + b u - bd (f_d + d)``,
  ``d(k+1) = d``; predictor Kalman gain with process noise on ``d``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..types.config import ControllerMode, CorrectionMode, EnhancedConfig
from ..errors import ConfigError, DesignError
from ..validation import positive
from .gains import AxisGains, Gains, predictor_kalman_gain

__all__ = ["EnhancedSettings", "enhance", "enhanced_config", "swing_observer_gain",
           "swing_regulator_gain", "regulator_poles", "disturbance_observer_gain",
           "swing_model", "ROPE_RANGE"]

#: Rope lengths [m] over which the design is checked (the paper's trips: 0.05 - 0.25 m).
ROPE_RANGE = (0.05, 0.25)


@dataclass(frozen=True)
class EnhancedSettings:
    """The designer's choices of the enhanced mode.

    Attributes
    ----------
    rope_nominal : float
        Rope length the swing observer and regulator are designed at [m].
    sigma_accel : float
        Process noise of the swing observer: uncertainty of the trolley acceleration
        [m/s^2 per sample].
    q_excursion, q_excursion_rate, q_angle, q_rate : float
        LQR state weights (per unit squared: m, m/s, rad, rad/s).
    r_accel : float
        LQR input weight on the added trolley acceleration [(m/s^2)^-2].
    sigma_dist : tuple of float
        Process noise of the disturbance states (travel, hoist) [force units per sample].
    fd_scale : float
        Process noise on the velocity state, as a fraction of the paper design's
        ``sigma_fd`` (the disturbance state takes the constant part, so the velocity row can
        trust the model more and pass less encoder noise into the voltage).
    dist_max : float
        Bound on the disturbance estimates [force units].
    """

    rope_nominal: float = 0.15
    sigma_accel: float = 0.005
    q_excursion: float = 4.0e4
    q_excursion_rate: float = 0.0
    q_angle: float = 2.0e4
    q_rate: float = 0.0
    r_accel: float = 1.0e3
    sigma_dist: tuple[float, float] = (1.0e-5, 1.0e-5)
    fd_scale: float = 0.3
    dist_max: float = 0.05

    def __post_init__(self) -> None:
        positive("EnhancedSettings.rope_nominal", self.rope_nominal)
        positive("EnhancedSettings.sigma_accel", self.sigma_accel)
        for name in ("q_excursion", "q_excursion_rate", "q_angle", "q_rate"):
            positive(f"EnhancedSettings.{name}", getattr(self, name), allow_zero=True)
        positive("EnhancedSettings.r_accel", self.r_accel)
        if len(self.sigma_dist) != 2:
            raise ConfigError("EnhancedSettings.sigma_dist must be (travel, hoist)")
        for value in self.sigma_dist:
            positive("EnhancedSettings.sigma_dist", value)
        positive("EnhancedSettings.fd_scale", self.fd_scale)
        positive("EnhancedSettings.dist_max", self.dist_max)


def swing_model(rope: float, gravity: float, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(A, B)`` of the pendulum sampled at ``ts`` as the swing observer predicts it.

    Parameters
    ----------
    rope, gravity, ts : float
        Rope length [m], g [m/s^2], sample time [s].

    Returns
    -------
    A : numpy.ndarray
        2x2: ``theta+ = theta + Ts omega + Ts^2/2 alpha``, ``omega+ = omega + Ts alpha`` with
        ``alpha = -(g theta + a_x) / l``.
    B : numpy.ndarray
        2x1, the trolley acceleration's column.
    """
    w2 = gravity / rope
    A = np.array([[1.0 - 0.5 * ts * ts * w2, ts], [-ts * w2, 1.0]])  # noqa: N806
    B = np.array([[-0.5 * ts * ts / rope], [-ts / rope]])  # noqa: N806
    return A, B


def swing_observer_gain(rope: float, gravity: float, ts: float, resolution: float,
                        sigma_accel: float) -> np.ndarray:
    """Return the current-estimator Kalman gain ``[obs_theta, obs_omega]`` (2x1).

    The estimate is corrected with the innovation of the angle measured in the same step:
    ``x = x_pred + M (y - theta_pred)``; error dynamics ``(I - M C) A``.

    Parameters
    ----------
    rope, gravity, ts : float
        Design rope length [m], g [m/s^2], sample time [s].
    resolution : float
        Angle encoder resolution [rad]; measurement noise ``resolution^2 / 12``.
    sigma_accel : float
        Uncertainty of the trolley acceleration per sample [m/s^2] (process noise).

    Returns
    -------
    numpy.ndarray
        The gain, 2x1.
    """
    A, B = swing_model(rope, gravity, ts)  # noqa: N806
    C = np.array([[1.0, 0.0]])  # noqa: N806
    Q = (B @ B.T) * sigma_accel ** 2  # noqa: N806
    R = np.array([[resolution ** 2 / 12.0]])  # noqa: N806
    P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R)  # prediction covariance  # noqa: N806
    return P @ C.T @ np.linalg.inv(C @ P @ C.T + R)


def _regulator_model(rope: float, gravity: float, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """State ``[dx, dv, theta, omega]``, input the added trolley acceleration (ZOH)."""
    a, b = swing_model(rope, gravity, ts)
    A = np.zeros((4, 4))  # noqa: N806
    A[0, 0] = A[1, 1] = 1.0
    A[0, 1] = ts
    A[2:, 2:] = a
    B = np.array([[0.5 * ts * ts], [ts], [b[0, 0]], [b[1, 0]]])  # noqa: N806
    return A, B


def swing_regulator_gain(rope: float, gravity: float, ts: float,
                         settings: EnhancedSettings) -> np.ndarray:
    """Return the LQR gain ``K`` (1x4) with ``a_added = -K [dx, dv, theta, omega]``.

    Parameters
    ----------
    rope, gravity, ts : float
        Design rope length [m], g [m/s^2], sample time [s].
    settings : EnhancedSettings
        The weights ``q_*`` and ``r_accel``.

    Returns
    -------
    numpy.ndarray
        The gain, 1x4 (excursion, its rate, angle, rate).
    """
    A, B = _regulator_model(rope, gravity, ts)  # noqa: N806
    Q = np.diag([settings.q_excursion, settings.q_excursion_rate, settings.q_angle,  # noqa: N806
                 settings.q_rate])
    R = np.array([[settings.r_accel]])  # noqa: N806
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)  # noqa: N806
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def regulator_poles(k: np.ndarray, rope: float, gravity: float, ts: float) -> np.ndarray:
    """Return the eigenvalues of ``A - B K`` of the regulator at one rope length.

    Parameters
    ----------
    k : numpy.ndarray
        The gain of :func:`swing_regulator_gain`.
    rope, gravity, ts : float
        Rope length [m], g [m/s^2], sample time [s].

    Returns
    -------
    numpy.ndarray
        The four closed-loop eigenvalues.
    """
    A, B = _regulator_model(rope, gravity, ts)  # noqa: N806
    return np.linalg.eigvals(A - B @ np.atleast_2d(k))


def disturbance_observer_gain(g: AxisGains, ts: float, resolution: float,
                              sigma_fd: float, sigma_dist: float) -> np.ndarray:
    """Return the predictor Kalman gain ``[l_pos, l_vel, l_dist]`` (3x1) of one axis.

    Model ``[p, v, d]``: ``p+ = p + Ts v``, ``v+ = a v + b u - bd (f_d + d)``, ``d+ = d``.

    Parameters
    ----------
    g : AxisGains
        The axis of the paper's design (``a``, ``bd``).
    ts, resolution : float
        Sample time [s], the axis encoder's resolution [m].
    sigma_fd, sigma_dist : float
        Process noise of the velocity (as a force) and of the disturbance per sample.

    Returns
    -------
    numpy.ndarray
        The gain, 3x1.
    """
    A = np.array([[1.0, ts, 0.0], [0.0, g.a, -g.bd], [0.0, 0.0, 1.0]])  # noqa: N806
    C = np.array([[1.0, 0.0, 0.0]])  # noqa: N806
    Q = np.diag([0.0, (g.bd * sigma_fd) ** 2, sigma_dist ** 2])  # noqa: N806
    R = np.array([[resolution ** 2 / 12.0]])  # noqa: N806
    return predictor_kalman_gain(A, C, Q, R)


def enhanced_config(gains: Gains, settings: EnhancedSettings | None = None) -> EnhancedConfig:
    """Design the enhanced mode's gains for a design.

    Parameters
    ----------
    gains : Gains
        The paper's design (model, axes, sample time).
    settings : EnhancedSettings, optional
        Tuning; the defaults are the documented ones.

    Returns
    -------
    EnhancedConfig
        The gains the controller runs with.

    Raises
    ------
    DesignError
        If the swing observer or regulator is not stable over :data:`ROPE_RANGE`, or an
        augmented axis observer is not stable.
    """
    settings = EnhancedSettings() if settings is None else settings
    if not isinstance(gains, Gains):
        raise ConfigError(f"enhance(): gains must be Gains, got {type(gains).__name__}")
    if not isinstance(settings, EnhancedSettings):
        raise ConfigError(f"enhance(): settings must be EnhancedSettings, got "
                          f"{type(settings).__name__}")
    crane = gains.crane
    ts, g0 = gains.ts, crane.gravity
    res_x, res_l, res_theta = crane.resolution
    m = swing_observer_gain(settings.rope_nominal, g0, ts, res_theta, settings.sigma_accel)
    k = swing_regulator_gain(settings.rope_nominal, g0, ts, settings)
    for rope in np.linspace(*ROPE_RANGE, 9):
        a, _ = swing_model(float(rope), g0, ts)
        obs = np.max(np.abs(np.linalg.eigvals((np.eye(2) - m @ np.array([[1.0, 0.0]])) @ a)))
        reg = np.max(np.abs(regulator_poles(k, float(rope), g0, ts)))
        if not (obs < 1.0 and reg < 1.0):
            raise DesignError(f"enhanced mode: unstable at rope length {rope:.3f} m "
                              f"(observer {obs:.4f}, regulator {reg:.4f})")
    sig_fd = gains.settings.sigma_fd or tuple(max(a.alpha1, a.alpha2) for a in crane.axes())
    rows = []
    for axis, res, sfd, sd in ((gains.travel, res_x, sig_fd[0], settings.sigma_dist[0]),
                               (gains.hoist, res_l, sig_fd[1], settings.sigma_dist[1])):
        gain = disturbance_observer_gain(axis, ts, res, sfd * settings.fd_scale, sd)
        a3 = np.array([[1.0, ts, 0.0], [0.0, axis.a, -axis.bd], [0.0, 0.0, 1.0]])
        radius = np.max(np.abs(np.linalg.eigvals(a3 - gain @ np.array([[1.0, 0.0, 0.0]]))))
        if not radius < 1.0:
            raise DesignError(f"enhanced mode: {axis.name} disturbance observer unstable "
                              f"(spectral radius {radius:.4f})")
        rows.append(gain[:, 0])
    return EnhancedConfig(
        obs_theta=float(m[0, 0]), obs_omega=float(m[1, 0]),
        k_angle=float(-k[0, 2]), k_rate=float(-k[0, 3]),
        k_excursion=float(k[0, 0]), k_excursion_rate=float(k[0, 1]),
        travel_l_pos=float(rows[0][0]), travel_l_vel=float(rows[0][1]),
        travel_l_dist=float(rows[0][2]),
        hoist_l_pos=float(rows[1][0]), hoist_l_vel=float(rows[1][1]),
        hoist_l_dist=float(rows[1][2]), dist_max=float(settings.dist_max))


def enhance(gains: Gains, settings: EnhancedSettings | None = None) -> Gains:
    """Return the design with its configuration switched to the enhanced mode.

    Parameters
    ----------
    gains : Gains
        The paper's design; only ``gains.config`` changes.
    settings : EnhancedSettings, optional
        Tuning of the enhanced parts.

    Returns
    -------
    Gains
        ``config.mode = ENHANCED``, ``config.correction = SMOOTH``, ``config.enhanced`` the
        designed gains.

    Examples
    --------
    >>> from crane_servo.design.gains import design
    >>> enhance(design()).config.mode.name
    'ENHANCED'
    """
    if not isinstance(gains, Gains):
        raise ConfigError(f"enhance(): gains must be Gains, got {type(gains).__name__}")
    config = gains.config.replace(mode=ControllerMode.ENHANCED,
                                  correction=CorrectionMode.SMOOTH,
                                  enhanced=enhanced_config(gains, settings))
    return dataclasses.replace(gains, config=config)
